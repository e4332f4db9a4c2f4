//! `vfad bench face`: the face front-end's per-frame cost on this machine, stage by stage, and the three
//! graphs' pure inference time beside onnxruntime-python on the same files and the same input tensors
//! (`benches/onnxruntime_face.py`, Python from `VFAD_BENCH_PYTHON`, default `python3`).
//!
//! Input: the astronaut photograph (scripts/setup-test-images) as a 512² still and pasted into a 1280×720
//! frame; alignment also needs the real Azure Kinect calibration and a depth frame from ../shared/data.

use std::path::Path;

use anyhow::Context;

use super::bench::time_ms;
use super::landmarks::read_rgb_image;
use crate::cli::InferenceArgs;
use crate::color::RgbImage;
use crate::face::{
    find_face, roi_from_detection, sample_rect, AlignParams, Aligner, Border, DetectorParams, FaceModelFiles,
    FaceModels, FaceTracker, RotatedRect, BLENDSHAPE_LANDMARKS, DETECTOR_INPUT_SIZE, FACE_BLENDSHAPES_CONTRACT,
    FACE_BLENDSHAPES_FILE, FACE_DETECTOR_CONTRACT, FACE_DETECTOR_FILE, FACE_LANDMARKER_CONTRACT,
    FACE_LANDMARKER_FILE, LANDMARKER_INPUT_SIZE,
};
use crate::inference::{Graph, GraphInput, Runtime};

fn paste(photo: &RgbImage, width: u32, height: u32, at: (u32, u32)) -> RgbImage {
    let mut data = vec![128u8; (width * height * 3) as usize];
    for y in 0..photo.height.min(height - at.1) {
        let src = (y * photo.width * 3) as usize;
        let dst = (((y + at.1) * width + at.0) * 3) as usize;
        let n = (photo.width.min(width - at.0) * 3) as usize;
        data[dst..dst + n].copy_from_slice(&photo.data[src..src + n]);
    }
    RgbImage { width, height, data }
}

struct PureRun {
    name: &'static str,
    file: &'static str,
    input: &'static str,
    shape: Vec<usize>,
    data: Vec<f32>,
    ours_ms: f64,
    output_sums: Vec<f64>,
}

fn time_graph(graph: &mut Graph, run: &mut PureRun, iterations: u32) -> anyhow::Result<()> {
    let outputs = graph.run(&[GraphInput { name: run.input, shape: &run.shape, data: &run.data }])?;
    let contract = match run.name {
        "detector" => &FACE_DETECTOR_CONTRACT,
        "landmarker" => &FACE_LANDMARKER_CONTRACT,
        _ => &FACE_BLENDSHAPES_CONTRACT,
    };
    run.output_sums = contract
        .outputs
        .iter()
        .map(|o| outputs.values(o.name).unwrap_or_default().iter().map(|&v| f64::from(v)).sum())
        .collect();
    let (median, _) = time_ms(iterations, || {
        let _ = graph.run(&[GraphInput { name: run.input, shape: &run.shape, data: &run.data }]);
    });
    run.ours_ms = median;
    Ok(())
}

fn onnxruntime_reference(runs: &[PureRun], models_dir: &Path, iterations: u32, threads: usize) -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let mut listing = String::new();
    for run in runs {
        let bytes: Vec<u8> = run.data.iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(dir.path().join(format!("{}.f32", run.name)), bytes)?;
        let shape: Vec<String> = run.shape.iter().map(ToString::to_string).collect();
        listing += &format!("{} {} {} {}\n", run.name, models_dir.join(run.file).display(), run.input, shape.join(","));
    }
    std::fs::write(dir.path().join("graphs.txt"), listing)?;
    let (iterations, thread_count) = (iterations.to_string(), threads.to_string());
    let args = [dir.path().as_os_str(), iterations.as_ref(), thread_count.as_ref()];
    let needs = "onnxruntime==1.32.0 numpy";
    let Some(stdout) = super::bench::python_reference("benches/onnxruntime_face.py", &args, threads, needs) else {
        return Ok(());
    };
    let json: serde_json::Value = serde_json::from_slice(&stdout).context("reference output is not JSON")?;
    println!("onnxruntime-python {} on the same graphs and input tensors:", json["onnxruntime"].as_str().unwrap_or("?"));
    for run in runs {
        let theirs = json[run.name]["median_ms"].as_f64().unwrap_or(f64::NAN);
        let sums: Vec<f64> = json[run.name]["output_sums"].as_array().map(|a| a.iter().filter_map(|v| v.as_f64()).collect()).unwrap_or_default();
        let max_rel = run
            .output_sums
            .iter()
            .zip(&sums)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1e-9))
            .fold(0.0f64, f64::max);
        println!(
            "  {:<11} vfad {:7.3} ms   python {:7.3} ms   ratio python/vfad {:.2}x   output sums agree to {:.1e} (relative)",
            run.name, run.ours_ms, theirs, theirs / run.ours_ms, max_rel
        );
    }
    Ok(())
}

pub fn bench_face(iterations: u32, inference: &InferenceArgs) -> anyhow::Result<()> {
    let runtime: Runtime = super::open_runtime(inference)?;
    let photo_path = crate::inference::default_test_images_dir().join("astronaut.png");
    let photo = read_rgb_image(&photo_path).context("the face benchmark needs the test photographs: run scripts/setup-test-images")?;
    let mut models = FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default())?;
    println!(
        "face front-end, {} intra-op thread(s), {} iterations, onnxruntime at {}",
        runtime.config().intra_threads,
        iterations,
        runtime.library().display()
    );

    // ---- stages on the 512² photograph and in a 720p frame -------------------------------------------------
    let still = find_face(&mut models, &photo)?;
    let detection = still.detections.first().context("no face on the astronaut: models broken?")?.clone();
    let (detect_ms, _) = time_ms(iterations, || {
        let _ = models.detector.detect(&photo);
    });
    println!("detect, 512² photo (one detector run, letterboxed):        {detect_ms:7.2} ms");
    let frame = paste(&photo, 1280, 720, (384, 104));
    let (detect_720_ms, _) = time_ms(iterations.min(10), || {
        let _ = models.detector.detect(&frame);
    });
    println!("detect, 1280×720 frame, 92 px face (windowed search):      {detect_720_ms:7.2} ms  (only when the face is lost)");
    let roi = roi_from_detection(&detection);
    let (landmark_ms, _) = time_ms(iterations, || {
        let _ = models.landmarker.landmarks(&photo, &roi);
    });
    println!("landmarks (crop 256² + model + map back):                  {landmark_ms:7.2} ms");
    let landmarks = models.landmarker.landmarks(&photo, &roi)?;
    let (blend_ms, _) = time_ms(iterations, || {
        let _ = models.blendshapes.scores(&landmarks);
    });
    println!("blendshapes:                                               {blend_ms:7.2} ms");
    let mut tracker = FaceTracker::new(models);
    tracker.observe(&frame)?;
    let (tracked_ms, _) = time_ms(iterations, || {
        let _ = tracker.observe(&frame);
    });
    println!("tracked 720p frame (landmarks + blendshapes, no detector): {tracked_ms:7.2} ms  ({:.0} fps)", 1e3 / tracked_ms);

    // ---- pure inference beside onnxruntime-python -----------------------------------------------------------
    let mut detector_input = Vec::new();
    sample_rect(&photo, &RotatedRect::letterbox(photo.width, photo.height), DETECTOR_INPUT_SIZE, (-1.0, 1.0), Border::Black, &mut detector_input);
    let mut landmarker_input = Vec::new();
    sample_rect(&photo, &roi, LANDMARKER_INPUT_SIZE, (0.0, 1.0), Border::Replicate, &mut landmarker_input);
    let blend_input: Vec<f32> = BLENDSHAPE_LANDMARKS.iter().flat_map(|&i| [landmarks.points[i].x, landmarks.points[i].y]).collect();
    let mut runs = vec![
        PureRun { name: "detector", file: FACE_DETECTOR_FILE, input: "input", shape: vec![1, 128, 128, 3], data: detector_input, ours_ms: 0.0, output_sums: vec![] },
        PureRun { name: "landmarker", file: FACE_LANDMARKER_FILE, input: "input_12", shape: vec![1, 256, 256, 3], data: landmarker_input, ours_ms: 0.0, output_sums: vec![] },
        PureRun { name: "blendshapes", file: FACE_BLENDSHAPES_FILE, input: "serving_default_input_points:0", shape: vec![1, 146, 2], data: blend_input, ours_ms: 0.0, output_sums: vec![] },
    ];
    for run in &mut runs {
        let contract = match run.name {
            "detector" => &FACE_DETECTOR_CONTRACT,
            "landmarker" => &FACE_LANDMARKER_CONTRACT,
            _ => &FACE_BLENDSHAPES_CONTRACT,
        };
        let mut graph = runtime.open(Path::new(run.file), contract)?;
        time_graph(&mut graph, run, iterations)?;
    }
    onnxruntime_reference(&runs, runtime.models_dir(), iterations, runtime.config().intra_threads)?;

    // ---- alignment: 1280×720 colour + NFOV depth, real calibration ------------------------------------------
    let recording = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/k4a/pyk4a-recording/recording.mkv");
    let Ok(mut reader) = vfa_replay::open_recording(&recording) else {
        println!("alignment skipped: needs {} (real calibration and depth)", recording.display());
        return Ok(());
    };
    let calibration = reader.calibration().clone();
    let depth = loop {
        match reader.next_capture()? {
            Some(capture) => {
                if let Some(d) = capture.depth.as_ref().and_then(|d| d.as_u16()) {
                    break d.into_owned();
                }
            }
            None => anyhow::bail!("{}: no depth frame", recording.display()),
        }
    };
    let models = FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default())?;
    let mut aligner = Aligner::new(&calibration, FaceTracker::new(models), AlignParams::default());
    aligner.align(0, 0, &frame, Some(&depth))?;
    let mut id = 1;
    let (align_ms, _) = time_ms(iterations, || {
        let _ = aligner.align(id, 0, &frame, Some(&depth));
        id += 1;
    });
    let registration = vfa_backend::calibration::DepthToColor::new(&calibration)?;
    let mut registered = Vec::new();
    let (register_ms, _) = time_ms(iterations, || {
        let _ = registration.register_into(&depth, &mut registered);
    });
    println!(
        "align 1280×720 + NFOV depth (tracked face, registration, crop, normalise): {align_ms:7.2} ms/frame ({:.0} fps); full-frame registration alone {register_ms:.2} ms",
        1e3 / align_ms
    );
    Ok(())
}

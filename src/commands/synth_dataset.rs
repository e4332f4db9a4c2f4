//! `vfad synth-dataset`: training data from the synthetic actor, through the real capture path — each frame
//! is simulated as the Kinect delivers it (MJPEG colour, raw depth), decoded, and aligned by the face
//! front-end exactly as a live capture is; the actor's ground truth is written beside what the front-end saw.
//! Format: docs/synth-dataset.md.

use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;
use vfa_backend::Calibration;
use vfa_synth::actor::ActorModel;
use vfa_synth::backend::VISIBILITY_TOLERANCE_M;
use vfa_synth::canonical::{load_canonical_face, CanonicalFace};
use vfa_synth::entry::CANONICAL_FACE_FILE;
use vfa_synth::ground_truth::row_major;
use vfa_synth::performance::Performance;
use vfa_synth::sensor::{synthetic_calibration, synthetic_calibration_json, KinectSimulator, SensorOptions};
use vfa_synth::Identity;

use crate::cli::SynthDatasetArgs;
use crate::color::{ColorDecoder, RgbImage};
use crate::dataset::{self, FrameGroundTruth, FrameRecord, NpyF16Writer};
use crate::face::{AlignParams, Aligner, DetectorParams, FaceModelFiles, FaceModels, FaceTracker, BLENDSHAPE_NAMES};

/// Version of the dataset layout written (docs/synth-dataset.md); bump when a reader must change.
pub const DATASET_FORMAT_VERSION: u32 = 1;
/// Crops smaller than this carry too little face for the front-end's landmarks to mean anything.
const MIN_SIZE: u32 = 16;
const MAX_SIZE: u32 = 2048;

/// What one clip came to, for `dataset.json` and the final line.
#[derive(Debug, Clone, serde::Serialize)]
struct ClipSummary {
    dir: String,
    identity_index: u64,
    clip_index: u64,
    identity_seed: u64,
    performance_seed: u64,
    held_out: bool,
    frames: u64,
    frames_with_face: u64,
    mean_landmark_error_px: Option<f64>,
    bytes: u64,
    #[serde(skip)]
    error_sum_px: f64,
    #[serde(skip)]
    error_frames: u64,
}

/// Everything shared by the clips of one run.
struct Generator<'a> {
    args: &'a SynthDatasetArgs,
    calibration: Calibration,
    calibration_json: serde_json::Value,
    face: CanonicalFace,
    aligner: Aligner,
    decoder: ColorDecoder,
    rgb: RgbImage,
    frame_period_us: u64,
    bar: ProgressBar,
}

fn check_args(args: &SynthDatasetArgs) -> anyhow::Result<()> {
    for (name, value) in [("--identities", args.identities), ("--clips", args.clips), ("--frames-per-clip", args.frames_per_clip)] {
        if value == 0 {
            bail!("{name} 0: at least 1 is needed");
        }
    }
    if !(MIN_SIZE..=MAX_SIZE).contains(&args.size) {
        bail!("--size {}: expected {MIN_SIZE}..={MAX_SIZE} pixels", args.size);
    }
    if ![5, 15, 30].contains(&args.fps) {
        bail!("--fps {}: the Azure Kinect runs at 5, 15 or 30", args.fps);
    }
    Ok(())
}

/// Refuses a non-empty output directory unless `force`; a file there is always refused.
fn check_out_dir(out: &Path, force: bool) -> anyhow::Result<()> {
    match std::fs::read_dir(out) {
        Ok(mut entries) => {
            if entries.next().is_some() && !force {
                bail!("{} exists and is not empty; pass --force to write into it", out.display());
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) if out.exists() && !out.is_dir() => bail!("--out {}: not a directory ({e})", out.display()),
        Err(e) => Err(e).with_context(|| format!("cannot read --out {}", out.display())),
    }
}

fn progress_bar(total: u64) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    if let Ok(style) = ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} frames, {per_sec} ({elapsed}, eta {eta})") {
        bar.set_style(style);
    }
    bar
}

fn write_json(path: &Path, value: &serde_json::Value) -> anyhow::Result<u64> {
    let mut text = serde_json::to_string_pretty(value).context("cannot serialise JSON")?;
    text.push('\n');
    std::fs::write(path, &text).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(text.len() as u64)
}

impl Generator<'_> {
    fn clip(&mut self, actor: &ActorModel, identity: &Identity, identity_index: u64, clip_index: u64) -> anyhow::Result<ClipSummary> {
        let args = self.args;
        let name = format!("id{identity_index:04}_clip{clip_index:03}");
        let dir = args.out.join(&name);
        super::create_dir(&dir)?;
        let performance_seed = dataset::performance_seed(args.seed, identity_index, clip_index);
        let performance = Performance::from_seed(performance_seed);
        // The sensor seed is the performance seed (as the synth backend does): every clip gets its own
        // room, light and noise.
        let options = SensorOptions { frame_period_us: self.frame_period_us, with_ir: false, ..SensorOptions::default() };
        let mut simulator = KinectSimulator::with_options(self.calibration.clone(), performance_seed, options)
            .with_context(|| format!("{name}: cannot build the sensor simulation"))?;
        // A clip is a new take: forget the tracked face and the locked crop.
        self.aligner.relock();
        self.aligner.tracker_mut().reset();

        let size = args.size as usize;
        let frames = args.frames_per_clip;
        let frame_count = usize::try_from(frames).context("--frames-per-clip is too large")?;
        let npy_path = dir.join("rgbd.npy");
        let mut npy = NpyF16Writer::create(&npy_path, &[frame_count, 4, size, size])?;
        let jsonl_path = dir.join("frames.jsonl");
        let mut jsonl = BufWriter::new(File::create(&jsonl_path).with_context(|| format!("cannot create {}", jsonl_path.display()))?);
        let mut jsonl_bytes = 0u64;
        let mut summary = ClipSummary {
            dir: name.clone(),
            identity_index,
            clip_index,
            identity_seed: identity.seed,
            performance_seed,
            held_out: identity.held_out,
            frames,
            frames_with_face: 0,
            mean_landmark_error_px: None,
            bytes: 0,
            error_sum_px: 0.0,
            error_frames: 0,
        };
        for index in 0..frames {
            let t_seconds = index as f64 * self.frame_period_us as f64 * 1e-6;
            let (expression, pose) = performance.at(t_seconds);
            let posed = actor.pose(&expression, pose);
            let capture = simulator.capture(&posed, index).with_context(|| format!("{name} frame {index}: simulated capture"))?;
            let landmarks_camera_m: Vec<_> = posed.landmarks.iter().map(|&p| posed.to_camera(p)).collect();
            let landmarks_visible = simulator.color_visibility(&landmarks_camera_m, VISIBILITY_TOLERANCE_M);
            let color = capture.color.as_ref().with_context(|| format!("{name} frame {index}: the capture has no colour image"))?;
            self.decoder.decode_into(color, &mut self.rgb).with_context(|| format!("{name} frame {index}: colour"))?;
            let depth = capture.depth.as_ref().with_context(|| format!("{name} frame {index}: the capture has no depth image"))?;
            let depth_mm = depth.as_u16().with_context(|| format!("{name} frame {index}: depth image is not 16-bit"))?;
            let aligned = self
                .aligner
                .align(index, color.timestamp.device_ns, &self.rgb, Some(&depth_mm))
                .with_context(|| format!("{name} frame {index}: alignment"))?;
            if aligned.rgbd.len() != 4 * size * size {
                bail!("{name} frame {index}: aligned planes hold {} values, expected 4·{size}²", aligned.rgbd.len());
            }
            npy.write(&aligned.rgbd)?;
            let truth = FrameGroundTruth {
                expression: serde_json::to_value(expression).context("cannot serialise the expression")?,
                camera_from_head: row_major(&pose.camera_from_head),
                landmarks_camera_m,
                landmarks_visible,
            };
            let record = FrameRecord::new(&aligned, &self.calibration.color.intrinsics, truth);
            summary.frames_with_face += u64::from(record.face_found);
            if let Some(e) = record.landmark_error_px {
                summary.error_sum_px += f64::from(e);
                summary.error_frames += 1;
            }
            let mut line = serde_json::to_string(&record).context("cannot serialise a frame record")?;
            line.push('\n');
            jsonl.write_all(line.as_bytes()).with_context(|| format!("cannot write {}", jsonl_path.display()))?;
            jsonl_bytes += line.len() as u64;
            self.bar.inc(1);
        }
        jsonl.flush().with_context(|| format!("cannot write {}", jsonl_path.display()))?;
        let npy_bytes = npy.finish()?;
        summary.mean_landmark_error_px = (summary.error_frames > 0).then(|| summary.error_sum_px / summary.error_frames as f64);
        let clip = json!({
            "format_version": DATASET_FORMAT_VERSION,
            "name": name,
            "identity_index": identity_index,
            "clip_index": clip_index,
            "identity_seed": identity.seed,
            "identity": identity,
            "held_out": identity.held_out,
            "performance_seed": performance_seed,
            "performance": { "seed": performance.seed, "base_distance_m": performance.base_distance_m },
            "sensor_seed": performance_seed,
            "size": args.size,
            "fps": args.fps,
            "frame_period_us": self.frame_period_us,
            "frames": frames,
            "frames_with_face": summary.frames_with_face,
            "frames_with_landmark_error": summary.error_frames,
            "mean_landmark_error_px": summary.mean_landmark_error_px,
            "rgbd": { "file": "rgbd.npy", "dtype": "<f2", "shape": [frames, 4, args.size, args.size], "channels": ["R", "G", "B", "D"] },
            "calibration": self.calibration_json,
        });
        let clip_bytes = write_json(&dir.join("clip.json"), &clip)?;
        summary.bytes = npy_bytes + jsonl_bytes + clip_bytes;
        Ok(summary)
    }
}

pub fn synth_dataset(args: &SynthDatasetArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    check_args(args)?;
    let held_out = dataset::held_out_count(args.identities, args.held_out)?;
    if held_out == args.identities {
        log::warn!("all {} identities are held out: the dataset has no training split", args.identities);
    }
    check_out_dir(&args.out, args.force)?;
    // The runtime first: a missing models directory is reported before anything is written.
    let runtime = super::open_runtime(&args.inference)?;
    let models = FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default())?;
    let models_dir: PathBuf = args.inference.models_dir.clone().unwrap_or_else(crate::inference::default_models_dir);
    let face_path = models_dir.join(CANONICAL_FACE_FILE);
    let face = load_canonical_face(&face_path)
        .with_context(|| format!("the synthetic actor needs the canonical face {} (run scripts/setup-models)", face_path.display()))?;
    let calibration = synthetic_calibration();
    let calibration_json: serde_json::Value =
        serde_json::from_str(&synthetic_calibration_json()).context("the synthetic calibration JSON does not parse")?;
    super::create_dir(&args.out)?;

    let total = args.identities.saturating_mul(args.clips).saturating_mul(args.frames_per_clip);
    let params = AlignParams { size: args.size, ..AlignParams::default() };
    let frame_period_us = (1_000_000 + u64::from(args.fps) / 2) / u64::from(args.fps);
    let mut generator = Generator {
        args,
        aligner: Aligner::new(&calibration, FaceTracker::new(models), params),
        calibration,
        calibration_json,
        face,
        decoder: ColorDecoder::new(),
        rgb: RgbImage::default(),
        frame_period_us,
        bar: progress_bar(total),
    };
    let mut clips = Vec::new();
    for identity_index in 0..args.identities {
        let held = dataset::is_held_out(identity_index, held_out);
        let identity = Identity::from_seed(dataset::identity_seed(args.seed, identity_index), held);
        generator.bar.set_message(format!("identity {}/{}", identity_index + 1, args.identities));
        let actor = ActorModel::new(&generator.face, &identity);
        for clip_index in 0..args.clips {
            clips.push(generator.clip(&actor, &identity, identity_index, clip_index)?);
        }
    }
    generator.bar.finish_and_clear();

    let frames: u64 = clips.iter().map(|c| c.frames).sum();
    let with_face: u64 = clips.iter().map(|c| c.frames_with_face).sum();
    let error_frames: u64 = clips.iter().map(|c| c.error_frames).sum();
    let error_sum: f64 = clips.iter().map(|c| c.error_sum_px).sum();
    let mean_error = (error_frames > 0).then(|| error_sum / error_frames as f64);
    let clip_bytes: u64 = clips.iter().map(|c| c.bytes).sum();
    let held_out_clips = clips.iter().filter(|c| c.held_out).count();
    // No timings in here: the same command must give the same file.
    let manifest = json!({
        "format": "vfad-synth-dataset",
        "format_version": DATASET_FORMAT_VERSION,
        "generator": {
            "program": "vfad synth-dataset",
            "version": env!("CARGO_PKG_VERSION"),
            "params": {
                "identities": args.identities,
                "clips": args.clips,
                "frames_per_clip": args.frames_per_clip,
                "size": args.size,
                "seed": args.seed,
                "held_out": held_out,
                "fps": args.fps,
            },
            "align": {
                "crop_scale": params.crop_scale,
                "depth_half_range_mm": params.depth_half_range_mm,
                "min_inside": params.min_inside,
                "relock_after": params.relock_after,
            },
        },
        "held_out_rule": "identities with identity_index < held_out",
        "blendshape_names": BLENDSHAPE_NAMES.to_vec(),
        "clips": clips,
        "totals": {
            "clips": clips.len(),
            "held_out_clips": held_out_clips,
            "frames": frames,
            "frames_with_face": with_face,
            "detection_rate": if frames > 0 { with_face as f64 / frames as f64 } else { 0.0 },
            "frames_with_landmark_error": error_frames,
            "mean_landmark_error_px": mean_error,
            "bytes": clip_bytes,
        },
    });
    let manifest_bytes = write_json(&args.out.join("dataset.json"), &manifest)?;

    let seconds = started.elapsed().as_secs_f64();
    let bytes = clip_bytes + manifest_bytes;
    println!(
        "wrote {} clips ({} identities, {} held out) of {} frames to {}: face found in {with_face}/{frames} frames, mean landmark error {}",
        clips.len(),
        args.identities,
        held_out,
        args.frames_per_clip,
        args.out.display(),
        mean_error.map_or_else(|| "n/a".to_string(), |e| format!("{e:.2} px")),
    );
    println!(
        "{:.1} MB on disk ({:.0} bytes/frame), {:.1} s, {:.2} frames/s",
        bytes as f64 / 1e6,
        bytes as f64 / frames.max(1) as f64,
        seconds,
        frames as f64 / seconds.max(1e-9)
    );
    Ok(())
}

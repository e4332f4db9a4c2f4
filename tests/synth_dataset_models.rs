//! `vfad synth-dataset` end to end on a tiny run: files, shapes, the .npy header, determinism, the face found
//! and the held-out flags. Needs the installed face models (skipped without them, failed with
//! VFAD_REQUIRE_MODELS=1).

mod common;

use std::path::Path;

use serde_json::Value;

const SIZE: usize = 64;
const FRAMES: usize = 3;

fn generate(out: &Path) {
    let out = out.to_str().unwrap();
    let args = ["synth-dataset", "--identities", "2", "--clips", "1", "--frames-per-clip", "3", "--size", "64", "--out", out];
    let run = common::vfad(&args);
    assert!(run.status.success(), "synth-dataset failed: {}", common::stderr(&run));
    let text = common::stdout(&run);
    assert!(text.contains("frames/s") && text.contains("MB on disk"), "no final line: {text}");
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Reads the .npy v1.0 preamble by the format's definition (not with the writer's code); returns the
/// header text and the data offset.
fn npy_header(bytes: &[u8]) -> (String, usize) {
    assert_eq!(&bytes[..6], b"\x93NUMPY", "magic");
    assert_eq!(&bytes[6..8], &[1, 0], "version 1.0");
    let length = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let offset = 10 + length;
    assert_eq!(offset % 64, 0, "data must start at a multiple of 64");
    let text = std::str::from_utf8(&bytes[10..offset]).unwrap().to_string();
    assert!(text.ends_with('\n'));
    (text.trim_end().to_string(), offset)
}

fn half(bytes: &[u8], i: usize) -> f32 {
    let h = u16::from_le_bytes([bytes[2 * i], bytes[2 * i + 1]]);
    let sign = if h & 0x8000 != 0 { -1.0f32 } else { 1.0 };
    let (e, m) = (i32::from((h >> 10) & 0x1f), f32::from(h & 0x3ff));
    assert!(e != 0x1f, "inf/NaN in the planes");
    if e == 0 { sign * m * 2f32.powi(-24) } else { sign * (1.0 + m / 1024.0) * 2f32.powi(e - 15) }
}

#[test]
fn synth_dataset_writes_a_deterministic_dataset_models() {
    if common::models_dir().is_none() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    generate(&a);
    generate(&b);

    let manifest = json(&a.join("dataset.json"));
    assert_eq!(manifest["format"], "vfad-synth-dataset");
    assert_eq!(manifest["generator"]["params"]["held_out"], 1);
    let clips = manifest["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 2);
    // The first identity of two is held out (max(1, 2/5) = 1).
    assert_eq!(clips[0]["held_out"], true);
    assert_eq!(clips[1]["held_out"], false);
    assert_eq!(manifest["totals"]["frames"], 6);
    assert_ne!(clips[0]["identity_seed"], clips[1]["identity_seed"]);
    assert_ne!(clips[0]["performance_seed"], clips[1]["performance_seed"]);

    let mut faces = 0;
    let mut planes = Vec::new();
    for clip in clips {
        let name = clip["dir"].as_str().unwrap();
        let dir = a.join(name);
        for file in ["rgbd.npy", "frames.jsonl", "clip.json"] {
            let (x, y) = (std::fs::read(dir.join(file)).unwrap(), std::fs::read(b.join(name).join(file)).unwrap());
            assert!(x == y, "{name}/{file} differs between two runs of the same command");
        }
        let meta = json(&dir.join("clip.json"));
        assert_eq!(meta["held_out"], clip["held_out"]);
        assert_eq!(meta["identity"]["held_out"], clip["held_out"]);
        assert_eq!(meta["identity"]["seed"], clip["identity_seed"]);
        assert_eq!(meta["size"], 64);
        assert_eq!(meta["fps"], 30);
        assert!(meta["calibration"]["CalibrationInformation"].is_object(), "calibration JSON embedded");

        let bytes = std::fs::read(dir.join("rgbd.npy")).unwrap();
        let (header, offset) = npy_header(&bytes);
        assert_eq!(header, "{'descr': '<f2', 'fortran_order': False, 'shape': (3, 4, 64, 64), }");
        let data = &bytes[offset..];
        assert_eq!(data.len(), FRAMES * 4 * SIZE * SIZE * 2);
        let values: Vec<f32> = (0..data.len() / 2).map(|i| half(data, i)).collect();
        assert!(values.iter().all(|v| (-1.0..=1.0).contains(v)), "planes outside [-1, 1]");

        let lines: Vec<Value> =
            std::fs::read_to_string(dir.join("frames.jsonl")).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        assert_eq!(lines.len(), FRAMES);
        let n = SIZE * SIZE;
        for (k, line) in lines.iter().enumerate() {
            assert_eq!(line["index"], k);
            assert_eq!(line["device_timestamp_ns"].as_u64().unwrap(), k as u64 * 33_333_000);
            assert_eq!(line["ground_truth"]["camera_from_head"].as_array().unwrap().len(), 16);
            assert!(line["ground_truth"]["expression"]["jaw_open"].is_number());
            let frame = &values[k * 4 * n..(k + 1) * 4 * n];
            if line["face_found"] == true {
                faces += 1;
                assert_eq!(line["landmarks"].as_array().unwrap().len(), 478);
                assert_eq!(line["landmarks"][0].as_array().unwrap().len(), 3);
                assert_eq!(line["blendshapes"].as_array().unwrap().len(), 52);
                let gt = line["ground_truth"]["landmarks_crop_px"].as_array().unwrap();
                assert_eq!(gt.len(), 478);
                let error = line["landmark_error_px"].as_f64().unwrap();
                // The front-end's landmarks agree with the actor's to a few crop pixels (0.4 px measured at 64²).
                assert!(error < 2.0, "{name} frame {k}: landmark error {error} px");
                let depth = &line["depth"];
                assert!(depth["far_mm"].as_f64().unwrap() - depth["near_mm"].as_f64().unwrap() == 300.0);
                // A face in the crop: foreground pixels with depth inside the window, and background at −1.
                assert!(frame[3 * n..].iter().any(|&d| d > 0.0), "no near depth in frame {k}");
                assert!(frame.iter().any(|&v| v == -1.0), "no background in frame {k}");
            } else {
                assert!(line["landmarks"].is_null() && line["landmark_error_px"].is_null());
            }
            if line["crop"].is_null() {
                assert!(frame.iter().all(|&v| v == -1.0), "planes before the first face must be background");
            }
        }
        planes.push(values);
    }
    assert!(faces >= FRAMES, "the face was found in only {faces} of {} frames", 2 * FRAMES);
    assert_eq!(manifest["totals"]["frames_with_face"], faces);
    assert!(planes[0] != planes[1] || faces == 0, "two identities gave the same planes");
}

#[test]
fn synth_dataset_refuses_a_non_empty_out_dir_models() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("keep.txt"), "mine").unwrap();
    let out = tmp.path().to_str().unwrap();
    let run = common::vfad(&["synth-dataset", "--identities", "1", "--clips", "1", "--out", out]);
    assert!(!run.status.success());
    assert!(common::stderr(&run).contains("not empty; pass --force"), "{}", common::stderr(&run));
    assert_eq!(std::fs::read_to_string(tmp.path().join("keep.txt")).unwrap(), "mine");
}

#[test]
fn synth_dataset_without_models_names_the_missing_runtime_models() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let models = tmp.path().join("no-models");
    let run = common::vfad(&[
        "synth-dataset", "--identities", "1", "--clips", "1", "--out", out.to_str().unwrap(),
        "--models-dir", models.to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    let err = common::stderr(&run);
    assert!(err.contains("no-models") && err.contains("setup-models"), "{err}");
    assert!(!out.exists(), "nothing is written when the runtime cannot open");
}

/// The realism bar of the synthetic actor: the face front-end must find it in ≥ 98 % of frames, with its
/// landmarks a few pixels from the ground truth. Three identities (light to dark skin comes with the seeds),
/// ten frames each at 30 fps, crops of 256².
#[test]
fn face_front_end_finds_the_synthetic_actor_and_its_landmarks_models() {
    let Some(_) = common::models_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ds");
    let run = common::vfad(&[
        "synth-dataset", "--identities", "3", "--clips", "1", "--frames-per-clip", "10", "--size", "256", "--seed", "7",
        "--out", out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", common::stderr(&run));
    let totals = &json(&out.join("dataset.json"))["totals"];
    let frames = totals["frames"].as_u64().unwrap();
    let found = totals["frames_with_face"].as_u64().unwrap();
    let error = totals["mean_landmark_error_px"].as_f64().unwrap();
    eprintln!("face found in {found}/{frames} frames, mean landmark error {error:.2} px at 256²");
    assert_eq!(frames, 30);
    assert!(found as f64 >= 0.98 * frames as f64, "face found in {found} of {frames} frames");
    // ~1.9 px measured over 240 frames; 4 px at 256² is about 1.5 % of the crop.
    assert!(error < 4.0, "mean landmark error {error} px");
}

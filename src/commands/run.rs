//! `vfad [run]`: open the backend and run the pipeline, printing what each capture held and a summary.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::Context;

use crate::capture_facts::CaptureFacts;
use crate::cli::RunArgs;
use crate::face::{AlignParams, FaceFacts, FaceStage};
use crate::pipeline::{self, RunOptions, RunSummary};

pub fn run(args: &RunArgs) -> anyhow::Result<RunSummary> {
    let backend = super::open_source(&args.source, "realtime")?;
    let info = backend.info().clone();
    if !args.json {
        println!(
            "vfad: {} `{}` (serial {}), streams: {}",
            info.backend,
            info.name,
            if info.serial.is_empty() { "-" } else { &info.serial },
            info.streams
                .iter()
                .map(|s| match s.format {
                    Some(f) => format!("{} {} {}x{}", s.kind.name(), f.name(), s.width, s.height),
                    None => s.kind.name().to_string(),
                })
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let shutdown = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, shutdown.clone()).context("cannot install signal handler")?;
    }
    let options = RunOptions {
        live: args.source.backend != "replay",
        max_captures: args.frames,
        shutdown,
        ..RunOptions::default()
    };
    let mut face = open_face_stage(args, backend.calibration())?;
    let json = args.json;
    let summary = pipeline::run(backend, &options, |facts, capture, rgb| {
        let face_facts = face.as_mut().map(|stage| stage.process(facts.index, capture, rgb));
        if json {
            let mut value = serde_json::to_value(facts).unwrap_or_default();
            if let (Some(object), Some(f)) = (value.as_object_mut(), &face_facts) {
                object.insert("face".into(), serde_json::to_value(f).unwrap_or_default());
            }
            println!("{value}");
        } else {
            let mut line = describe(facts);
            if let Some(f) = &face_facts {
                line += &describe_face(f);
            }
            println!("{line}");
        }
    })?;
    if let (Some(stage), false) = (&face, json) {
        let (frames, faces, mean_ms) = stage.totals();
        println!("face: found in {faces} of {frames} frames, mean {mean_ms:.2} ms/frame");
    }
    if json {
        println!("{}", serde_json::json!({ "summary": summary }));
    } else {
        println!(
            "summary: {} captures ({} dropped, {} retried) over {:.3} s of device time in {:.3} s; mean processing {:.2} ms/capture{}",
            summary.captures_processed,
            summary.captures_dropped,
            summary.retried_errors,
            summary.device_duration_ns as f64 / 1e9,
            summary.wall_seconds,
            summary.mean_process_ms,
            summary.stopped_by_error.as_deref().map(|e| format!("; stopped by error: {e}")).unwrap_or_default()
        );
    }
    Ok(summary)
}

/// The face stage, as `--face` asks: `auto` runs without it (saying why) when the runtime or models are
/// missing, `on` makes that an error.
fn open_face_stage(args: &RunArgs, calibration: &vfa_backend::Calibration) -> anyhow::Result<Option<FaceStage>> {
    if args.face == "off" {
        return Ok(None);
    }
    let opened = super::open_runtime(&args.inference)
        .and_then(|runtime| Ok(FaceStage::new(&runtime, calibration, AlignParams::default())?));
    match opened {
        Ok(stage) => Ok(Some(stage)),
        Err(e) if args.face == "auto" => {
            eprintln!("vfad: face front-end off: {e:#} (run scripts/setup-models, or pass --face off)");
            Ok(None)
        }
        Err(e) => Err(e.context("--face on")),
    }
}

fn describe_face(f: &FaceFacts) -> String {
    if let Some(e) = &f.error {
        return format!(" | face: not aligned ({e})");
    }
    let mut text = if f.face_found { " | face".to_string() } else { " | no face".to_string() };
    if let Some([x, y, side]) = f.crop {
        text += &format!(" crop ({x:.0},{y:.0}) {side:.0}px");
    }
    if let Some([near, far]) = f.depth_window_mm {
        text += &format!(" depth {near:.0}-{far:.0}mm fg {:.0}%", 100.0 * f.foreground);
    }
    if f.locked_here {
        text += " LOCKED";
    }
    if !f.top_blendshapes.is_empty() {
        let top: Vec<String> = f.top_blendshapes.iter().map(|(n, s)| format!("{n} {s:.2}")).collect();
        text += &format!(" [{}]", top.join(", "));
    }
    text + &format!(" {:.1}ms", f.align_ms)
}

/// One human line per capture.
fn describe(facts: &CaptureFacts) -> String {
    let mut parts = vec![format!(
        "#{:<4} t={:>12}",
        facts.index,
        facts.device_timestamp_ns.map_or("-".to_string(), |ns| format!("{:.6}s", ns as f64 / 1e9))
    )];
    if let Some(c) = &facts.color {
        let mean = c.mean_rgb.map_or(String::new(), |m| format!(" mean rgb ({:.0},{:.0},{:.0})", m[0], m[1], m[2]));
        parts.push(format!("color {} {}x{} {} B{}", c.format, c.width, c.height, c.bytes, mean));
    }
    if let Some(d) = &facts.depth {
        parts.push(format!(
            "depth {}x{} valid {:.1}% {}..{} mm median {} centre {}",
            d.width,
            d.height,
            d.valid_fraction * 100.0,
            d.min_mm,
            d.max_mm,
            d.median_mm,
            d.centre_mm
        ));
    }
    if let Some(ir) = &facts.ir {
        parts.push(format!("ir {}x{}", ir.width, ir.height));
    }
    if facts.imu_samples > 0 {
        parts.push(format!("imu {}", facts.imu_samples));
    }
    if let Some(e) = &facts.color_error {
        parts.push(format!("COLOR DECODE FAILED: {e}"));
    }
    parts.join(" | ")
}

//! `vfad [run]`: open the backend and run the pipeline, printing what each capture held and a summary.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::Context;

use crate::capture_facts::CaptureFacts;
use crate::cli::RunArgs;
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
    let json = args.json;
    let summary = pipeline::run(backend, &options, |facts| {
        if json {
            println!("{}", serde_json::to_string(facts).unwrap_or_default());
        } else {
            println!("{}", describe(facts));
        }
    })?;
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

//! Times `KinectSimulator::capture` per stage on the real head model following the seeded performance
//! (falls back to failing with a message when the canonical face is not installed).
//!
//! cargo run -p vfa-synth --release --example sensor_timing -- [FRAMES] [CANONICAL.binarypb]

use std::path::PathBuf;

use vfa_synth::actor::ActorModel;
use vfa_synth::canonical::load_canonical_face;
use vfa_synth::performance::Performance;
use vfa_synth::sensor::{synthetic_calibration, CaptureTimings, KinectSimulator};
use vfa_synth::Identity;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let frames: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(20);
    let canonical = args.next().map(PathBuf::from).unwrap_or_else(|| {
        let home = std::env::var_os("HOME").unwrap_or_default();
        PathBuf::from(home).join(".cache/vfad/models/geometry_pipeline_metadata_landmarks.binarypb")
    });
    let face = load_canonical_face(&canonical)?;
    let actor = ActorModel::new(&face, &Identity::from_seed(1, false));
    let performance = Performance::from_seed(1);
    let mut sim = KinectSimulator::new(synthetic_calibration(), 1)?;
    // Pose the frames first so only the simulator is timed.
    let posed: Vec<_> = (0..=frames)
        .map(|i| {
            let (expression, pose) = performance.at(i as f64 / 30.0);
            actor.pose(&expression, pose)
        })
        .collect();
    sim.capture(&posed[0], 0)?; // warm-up (first-frame setup)
    let mut sum = CaptureTimings::default();
    let mut bytes = 0usize;
    let mut last = None;
    let start = std::time::Instant::now();
    for (i, frame) in posed.iter().enumerate().skip(1) {
        let capture = sim.capture(frame, i as u64)?;
        bytes += capture.color.as_ref().map_or(0, |c| c.data.len());
        last = Some(capture);
        let t = sim.last_timings();
        sum.render_ms += t.render_ms;
        sum.shade_ms += t.shade_ms;
        sum.resample_ms += t.resample_ms;
        sum.jpeg_ms += t.jpeg_ms;
        sum.depth_ms += t.depth_ms;
    }
    let total_ms = start.elapsed().as_secs_f64() * 1000.0 / frames as f64;
    let n = frames as f64;
    println!(
        "{frames} captures: total {total_ms:.1} ms/capture | colour: render {:.1} shade {:.1} resample {:.1} jpeg {:.1} | depth thread {:.1} | jpeg {:.0} KiB",
        sum.render_ms / n,
        sum.shade_ms / n,
        sum.resample_ms / n,
        sum.jpeg_ms / n,
        sum.depth_ms / n,
        bytes as f64 / n / 1024.0
    );
    if let (Ok(dir), Some(capture)) = (std::env::var("VFA_TIMING_DUMP"), last) {
        compare_or_write(&PathBuf::from(dir), &capture)?;
    }
    Ok(())
}

/// With `$VFA_TIMING_DUMP=DIR`: the first run writes the last capture there, later runs compare with it
/// (mean and max absolute differences of decoded colour, depth and IR), to check a change is noise-level.
fn compare_or_write(
    dir: &std::path::Path,
    capture: &vfa_backend::Capture,
) -> Result<(), Box<dyn std::error::Error>> {
    let rgb = image::load_from_memory(&capture.color.as_ref().ok_or("no colour")?.data)?
        .into_rgb8()
        .into_raw();
    let planes = [
        ("color.rgb", rgb),
        (
            "depth.raw",
            capture.depth.as_ref().ok_or("no depth")?.data.clone(),
        ),
        ("ir.raw", capture.ir.as_ref().ok_or("no ir")?.data.clone()),
    ];
    std::fs::create_dir_all(dir)?;
    for (name, data) in planes {
        let path = dir.join(name);
        let Ok(reference) = std::fs::read(&path) else {
            std::fs::write(&path, &data)?;
            println!("wrote {}", path.display());
            continue;
        };
        let values = |b: &[u8]| -> Vec<i64> {
            if name == "color.rgb" {
                b.iter().map(|&v| i64::from(v)).collect()
            } else {
                b.chunks_exact(2)
                    .map(|c| i64::from(u16::from_le_bytes([c[0], c[1]])))
                    .collect()
            }
        };
        let (a, b) = (values(&reference), values(&data));
        let diffs: Vec<i64> = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).collect();
        let mean = diffs.iter().sum::<i64>() as f64 / diffs.len().max(1) as f64;
        let big = diffs.iter().filter(|&&d| d > 10).count();
        let zero_changed = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| (**x == 0) != (**y == 0))
            .count();
        let signed =
            a.iter().zip(&b).map(|(x, y)| y - x).sum::<i64>() as f64 / diffs.len().max(1) as f64;
        println!(
            "{name}: mean |diff| {mean:.3}, mean diff {signed:.3}, >10: {big}, zero/non-zero flips {zero_changed} of {}",
            diffs.len()
        );
    }
    Ok(())
}

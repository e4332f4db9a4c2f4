//! Depth → colour registration and point clouds with the real Azure Kinect calibration (NFOV unbinned
//! depth 640×576 into 720p colour), the per-frame cost the face front-end pays. Needs
//! `../shared/data` beside the repository; prints a notice and measures nothing without it.
//!
//! Each registration is timed twice in the same run: `fast` is [`DepthToColor::register_into`], `reference`
//! the original implementation kept behind the hidden [`DepthToColor::register_reference`], on the same
//! inputs, so the before/after figure comes from one machine state. `region_400x400` and `region_256x256`
//! are [`DepthToColor::register_region_into`] for a face-crop-sized window around the colour centre, in
//! the same run as the full-frame figures. Two depth images: a synthetic face in
//! front of a wall (every pixel valid) and the real frame of the pyk4a recording (76 % valid).

use criterion::{criterion_group, criterion_main, Criterion};
use vfa_backend::calibration::{ColorRegion, ColorResolution, DepthMode, DepthToColor};
use vfa_backend::Calibration;

const CALIBRATION: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/k4a/pyk4a-recording/calibration.json");
const RECORDING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/k4a/pyk4a-recording/recording.mkv");

/// A depth image like a face at arm's length in front of a wall: a sphere cap at ~600 mm over 1500 mm.
fn synthetic_depth(width: usize, height: usize) -> Vec<u16> {
    let (cx, cy, r) = (width as f32 / 2.0, height as f32 / 2.0, height as f32 / 3.0);
    (0..width * height)
        .map(|i| {
            let (x, y) = ((i % width) as f32 - cx, (i / width) as f32 - cy);
            let d2 = (x * x + y * y) / (r * r);
            if d2 < 1.0 { (600.0 - 80.0 * (1.0 - d2).sqrt()) as u16 } else { 1500 }
        })
        .collect()
}

/// The recording's one NFOV-unbinned depth frame: the payload of the Matroska SimpleBlock (ID 0xA3,
/// 3-byte size 737,284 = 4-byte block header + 640·576·2) of track 2, big-endian u16 (data.md §1.1–1.2).
/// A byte scan is enough for this one known file; the crate has no Matroska reader of its own.
fn recording_depth(mkv: &[u8]) -> Option<Vec<u16>> {
    const HEADER: [u8; 8] = [0xA3, 0x2B, 0x40, 0x04, 0x82, 0x00, 0x00, 0x80];
    let at = mkv.windows(HEADER.len()).position(|w| w == HEADER)? + HEADER.len();
    let payload = mkv.get(at..at + 640 * 576 * 2)?;
    Some(payload.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect())
}

fn benches(c: &mut Criterion) {
    let Ok(json) = std::fs::read(CALIBRATION) else {
        eprintln!("registration bench skipped: {CALIBRATION} not found");
        return;
    };
    let calibration = Calibration::from_factory_json(&json, DepthMode::NfovUnbinned, ColorResolution::R720p).expect("real calibration");
    let started = std::time::Instant::now();
    let registration = DepthToColor::new(&calibration).expect("registration");
    eprintln!("ray table for NFOV unbinned: {:.1} ms (once per calibration)", started.elapsed().as_secs_f64() * 1e3);
    let mut inputs = vec![("synthetic", synthetic_depth(640, 576))];
    match std::fs::read(RECORDING).ok().and_then(|mkv| recording_depth(&mkv)) {
        Some(depth) => inputs.push(("recording", depth)),
        None => eprintln!("registration bench: no depth frame from {RECORDING}; synthetic input only"),
    }
    let mut out = Vec::new();
    for (name, depth) in &inputs {
        let mut group = c.benchmark_group(format!("register_nfov_unbinned_to_720p/{name}"));
        group.bench_function("fast", |b| b.iter(|| registration.register_into(depth, &mut out).expect("registers")));
        group.bench_function("reference", |b| b.iter(|| registration.register_reference(depth, &mut out).expect("registers")));
        let (color_width, color_height) = registration.color_size();
        for side in [400, 256] {
            let region = ColorRegion { x0: (color_width - side) / 2, y0: (color_height - side) / 2, width: side, height: side };
            group.bench_function(format!("region_{side}x{side}"), |b| {
                b.iter(|| registration.register_region_into(depth, region, &mut out).expect("registers"))
            });
        }
        group.finish();
    }
    let mut cloud = Vec::new();
    let depth = &inputs[0].1;
    c.bench_function("point_cloud_nfov_unbinned", |b| b.iter(|| registration.point_cloud_into(depth, &mut cloud).expect("points")));
}

criterion_group! {
    name = registration;
    config = Criterion::default().sample_size(20);
    targets = benches
}
criterion_main!(registration);

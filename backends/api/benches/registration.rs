//! Depth → colour registration and point clouds with the real Azure Kinect calibration (NFOV unbinned
//! depth 640×576 into 720p colour), the per-frame cost the face front-end pays. Needs
//! `../shared/data` beside the repository; prints a notice and measures nothing without it.

use criterion::{criterion_group, criterion_main, Criterion};
use vfa_backend::calibration::{ColorResolution, DepthMode, DepthToColor};
use vfa_backend::Calibration;

const CALIBRATION: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/k4a/pyk4a-recording/calibration.json");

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

fn benches(c: &mut Criterion) {
    let Ok(json) = std::fs::read(CALIBRATION) else {
        eprintln!("registration bench skipped: {CALIBRATION} not found");
        return;
    };
    let calibration = Calibration::from_factory_json(&json, DepthMode::NfovUnbinned, ColorResolution::R720p).expect("real calibration");
    let started = std::time::Instant::now();
    let registration = DepthToColor::new(&calibration).expect("registration");
    eprintln!("ray table for NFOV unbinned: {:.1} ms (once per calibration)", started.elapsed().as_secs_f64() * 1e3);
    let depth = synthetic_depth(640, 576);
    let mut out = Vec::new();
    let mut cloud = Vec::new();
    c.bench_function("register_nfov_unbinned_to_720p", |b| b.iter(|| registration.register_into(&depth, &mut out).expect("registers")));
    c.bench_function("point_cloud_nfov_unbinned", |b| b.iter(|| registration.point_cloud_into(&depth, &mut cloud).expect("points")));
}

criterion_group! {
    name = registration;
    config = Criterion::default().sample_size(20);
    targets = benches
}
criterion_main!(registration);

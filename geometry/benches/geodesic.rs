//! Heat-method geodesics: the rig-bake cost (468 controller fields on a 10k-vertex sphere) and one
//! per-source solve on a 100k-vertex sphere. Kept short: few samples, short measurement windows.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use vfa_geometry::geodesic::{HeatGeodesics, HeatParams};

#[path = "../tests/geodesic_fixtures.rs"]
mod fixtures;

/// 468 distinct, spread-out source vertices (the MediaPipe landmark count).
fn sources(vertex_count: usize) -> Vec<u32> {
    (0..468u64).map(|k| ((k * 7919 * vertex_count as u64 / 468 / 7919) % vertex_count as u64) as u32).collect()
}

fn bench(c: &mut Criterion) {
    let small = fixtures::icosphere(32); // 10 242 vertices
    let large = fixtures::icosphere(100); // 100 002 vertices
    let mut group = c.benchmark_group("heat_geodesics");
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3));
    group.bench_function("factor_10k", |b| b.iter(|| HeatGeodesics::new(&small, HeatParams::default())));
    let geo = HeatGeodesics::new(&small, HeatParams::default()).expect("factor 10k sphere");
    let src = sources(small.positions.len());
    group.bench_function("bake_468_sources_10k", |b| b.iter(|| geo.distances_from_each(&src)));
    let geo = HeatGeodesics::new(&large, HeatParams::default()).expect("factor 100k sphere");
    group.bench_function("one_source_100k", |b| b.iter(|| geo.distances_from(&[0])));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

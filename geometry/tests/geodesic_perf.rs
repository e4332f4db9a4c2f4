//! Timing of the rig-bake workload (run explicitly, in release):
//! `cargo test -p vfa-geometry --release --test geodesic_perf -- --ignored --nocapture`.
//! With `VFAD_GEODESIC_OBJ_DIR=DIR` it also writes the spheres as `DIR/icosphere_{n}.obj` for
//! `benches/potpourri3d_heat.py`.
#![allow(clippy::unwrap_used)]

#[path = "geodesic_fixtures.rs"]
mod fixtures;

use std::time::Instant;

use vfa_geometry::geodesic::{HeatGeodesics, HeatParams};

#[test]
#[ignore = "timing run, not a check"]
fn rig_bake_timings() {
    for n in [32u32, 100] {
        let mesh = fixtures::icosphere(n);
        let v = mesh.positions.len();
        if let Ok(dir) = std::env::var("VFAD_GEODESIC_OBJ_DIR") {
            let path = std::path::Path::new(&dir).join(format!("icosphere_{v}.obj"));
            fixtures::write_obj(&mesh, &path).unwrap();
        }
        let started = Instant::now();
        let geo = HeatGeodesics::new(&mesh, HeatParams::default()).unwrap();
        let factor_s = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let reps = 10;
        for k in 0..reps {
            let d = geo.distances_from(&[k * 97]).unwrap();
            assert!(d.iter().all(|x| x.is_finite()));
        }
        let single_ms = started.elapsed().as_secs_f64() * 1e3 / f64::from(reps);
        let sources: Vec<u32> = (0..468u64).map(|k| (k * v as u64 / 468) as u32).collect();
        for threads in [1usize, 2] {
            let geo = HeatGeodesics::new(&mesh, HeatParams { threads, ..HeatParams::default() }).unwrap();
            let started = Instant::now();
            let fields = geo.distances_from_each(&sources).unwrap();
            let bake_s = started.elapsed().as_secs_f64();
            assert_eq!(fields.len(), 468);
            println!(
                "icosphere {v} v: factor {factor_s:.3} s, one source {single_ms:.2} ms, 468 sources ({threads} thread(s)) \
                 {bake_s:.3} s = {:.2} ms/source",
                bake_s * 1e3 / 468.0
            );
        }
    }
}

//! Per-frame retarget time on synthetic rigs with 468 controllers (k = 10, the rig default of 0 smoothing
//! passes), 10 k and 100 k vertices, single-threaded.

use criterion::{criterion_group, criterion_main, Criterion};
use vfad::frames::MeshFrame;
use vfad::retarget::synthetic::{synthetic_frame, synthetic_rig};
use vfad::retarget::{RetargetConfig, Retargeter};

fn bench_retarget(c: &mut Criterion) {
    for vertices in [10_000usize, 100_000] {
        let rig = synthetic_rig(vertices, 468, 10, 256).expect("synthetic rig");
        let frame = synthetic_frame(256, 1);
        let mut retargeter = Retargeter::new(&rig, RetargetConfig::default());
        let mut out: MeshFrame = retargeter.retarget(&rig, &frame);
        c.bench_function(&format!("retarget {}k vertices, 468 controllers", vertices / 1000), |b| {
            b.iter(|| retargeter.retarget_into(&rig, &frame, &mut out))
        });
    }
}

criterion_group!(benches, bench_retarget);
criterion_main!(benches);

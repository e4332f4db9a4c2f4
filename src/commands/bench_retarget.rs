//! `vfad bench retarget`: per-frame retarget time on synthetic 10 k / 100 k-vertex rigs, and the oracle
//! error table (geodesic vs Euclidean × jaw open / smile / head turn) on the canonical face.

use std::path::Path;
use std::time::Instant;

use vfa_geometry::io::{load_avatar, LoadOptions};

use crate::avatar::{bake_rig, ControllerSet, RigParams, WeightMetric};
use crate::retarget::oracle::{run_case, Deformation, FaceLayout};
use crate::retarget::synthetic::{synthetic_frame, synthetic_rig};
use crate::retarget::{RetargetConfig, Retargeter};

const CANONICAL: &str = "../shared/data/avatars/mediapipe-canonical-face/canonical_face_model.obj";

pub fn bench_retarget(iterations: u32) -> anyhow::Result<()> {
    for vertices in [10_000usize, 100_000] {
        let rig = synthetic_rig(vertices, 468, 10, 256).ok_or_else(|| anyhow::anyhow!("cannot build the synthetic rig"))?;
        let frame = synthetic_frame(256, 1);
        let mut retargeter = Retargeter::new(&rig, RetargetConfig::default());
        let mut out = retargeter.retarget(&rig, &frame);
        let mut samples: Vec<f64> = (0..iterations)
            .map(|_| {
                let t = Instant::now();
                retargeter.retarget_into(&rig, &frame, &mut out);
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        samples.sort_by(f64::total_cmp);
        println!(
            "retarget {} vertices, {} controllers, k = 10, {} smoothing passes: median {:.3} ms, best {:.3} ms per frame (single thread)",
            rig.vertex_count,
            rig.controllers.len(),
            rig.params.smoothing_passes,
            samples[samples.len() / 2],
            samples[0]
        );
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(CANONICAL);
    if !path.exists() {
        println!("oracle table skipped: {} not found (../shared/data is not beside this checkout)", path.display());
        return Ok(());
    }
    let avatar = load_avatar(&path, &LoadOptions { load_texture: false, ..LoadOptions::default() })?;
    let layout = FaceLayout::canonical_face(&avatar.source.positions)
        .ok_or_else(|| anyhow::anyhow!("{} is not the 468-vertex canonical face", path.display()))?;
    let set = ControllerSet::identity(avatar.source.vertex_count());
    println!("oracle on the canonical face (468 controllers, rig defaults; error over front-visible vertices, avatar units = cm):");
    println!("{:<10} {:<10} {:>9} {:>9} {:>10} {:>9}", "weights", "case", "mean", "max", "magnitude", "relative");
    for metric in [WeightMetric::Geodesic, WeightMetric::Euclidean] {
        let rig = bake_rig(&avatar, &set, &RigParams { metric, ..RigParams::default() }, &|_, _| {})?;
        for d in Deformation::STANDARD {
            let case = run_case(&avatar, &rig, &layout, d, &RetargetConfig::default())?;
            let e = case.error;
            println!(
                "{:<10} {:<10} {:>9.4} {:>9.4} {:>10.4} {:>8.1}%",
                format!("{metric:?}").to_lowercase(),
                d.name(),
                e.mean_error,
                e.max_error,
                e.mean_magnitude,
                100.0 * e.relative
            );
        }
    }
    Ok(())
}

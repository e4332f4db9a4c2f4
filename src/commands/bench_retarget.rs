//! `vfad bench retarget`: per-frame retarget time on synthetic 10 k / 100 k-vertex rigs, and the oracle
//! error table (interpolation × geodesic vs Euclidean × jaw open / smile / head turn) on the canonical face
//! and on Suzanne.

use std::path::Path;

use vfa_geometry::io::{load_avatar, LoadOptions};
use vfa_geometry::AvatarMesh;

use super::bench::time_ms;
use crate::avatar::linear_precision::apply_linear_precision;
use crate::avatar::{bake_rig, ControllerSet, Interpolation, RigParams};
use crate::retarget::oracle::{render_pose, standard_table, true_frame, Deformation, FaceLayout};
use crate::retarget::source_surface::SourceSurface;
use crate::retarget::synthetic::{synthetic_frame, synthetic_rig};
use crate::retarget::{RetargetConfig, Retargeter};

const CANONICAL: &str = "../shared/data/avatars/mediapipe-canonical-face/canonical_face_model.obj";
const SUZANNE: &str = "../shared/data/avatars/suzanne/glTF/Suzanne.gltf";
const SUZANNE_CONTROLLERS: &str = "fixtures/avatars/suzanne.controllers.json";

pub fn bench_retarget(iterations: u32) -> anyhow::Result<()> {
    for vertices in [10_000usize, 100_000] {
        let rig = synthetic_rig(vertices, 468, 10, 256).ok_or_else(|| anyhow::anyhow!("cannot build the synthetic rig"))?;
        // The same rig with linear-precision coefficients: signed tables take the floored division.
        let mut mls = rig.clone();
        let controller_positions: Vec<_> = mls.controllers.iter().map(|c| c.rest_position).collect();
        if let Interpolation::LinearMls { ridge, max_negative_mass, .. } = Interpolation::LINEAR_MLS {
            apply_linear_precision(&mut mls.weights, &mls.rest_positions, &controller_positions, f64::from(ridge), f64::from(max_negative_mass), &[]);
        }
        mls.key.push_str("-mls");
        for (name, rig) in [("inverse-square", &rig), ("linear-mls", &mls)] {
            let frame = synthetic_frame(256, 1);
            let mut retargeter = Retargeter::new(rig, RetargetConfig::default());
            let mut out = retargeter.retarget(rig, &frame);
            let (median, best) = time_ms(iterations, || retargeter.retarget_into(rig, &frame, &mut out));
            println!(
                "retarget {} vertices, {} controllers, k = 10, {name}, {} smoothing passes: median {median:.3} ms, best {best:.3} ms per frame (single thread)",
                rig.vertex_count,
                rig.controllers.len(),
                rig.params.smoothing_passes,
            );
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (canonical, suzanne) = (root.join(CANONICAL), root.join(SUZANNE));
    if !canonical.exists() || !suzanne.exists() {
        println!("oracle table skipped: {} or {} not found (../shared/data is not beside this checkout)", canonical.display(), suzanne.display());
        return Ok(());
    }
    let options = LoadOptions { load_texture: false, ..LoadOptions::default() };
    let face = load_avatar(&canonical, &options)?;
    let face_layout = FaceLayout::canonical_face(&face.source.positions)
        .ok_or_else(|| anyhow::anyhow!("{} is not the 468-vertex canonical face", canonical.display()))?;
    let face_set = ControllerSet::identity(face.source.vertex_count());
    let monkey = load_avatar(&suzanne, &options)?;
    let monkey_layout = FaceLayout::from_mesh(&monkey.source.positions);
    let monkey_set = ControllerSet::load(&root.join(SUZANNE_CONTROLLERS))?;
    println!("oracle (rig defaults but the interpolation; error over front-visible vertices, and over those facing the camera, cos ≥ 0.3):");
    println!("{:<10} {:<15} {:<10} {:<10} {:>9} {:>9} {:>10} {:>9} {:>8}", "avatar", "interpolation", "weights", "case", "mean", "max", "magnitude", "relative", "facing");
    let meshes = [("canonical", &face, &face_set, &face_layout), ("suzanne", &monkey, &monkey_set, &monkey_layout)];
    for (name, avatar, set, layout) in meshes {
        for (interpolation_name, interpolation) in [("inverse-square", Interpolation::InverseSquare), ("linear-mls", Interpolation::LINEAR_MLS)] {
            for (metric, case) in standard_table(avatar, set, layout, interpolation)? {
                let e = case.error;
                println!(
                    "{name:<10} {interpolation_name:<15} {:<10} {:<10} {:>9.4} {:>9.4} {:>10.4} {:>8.1}% {:>7.1}%",
                    format!("{metric:?}").to_lowercase(),
                    case.deformation.name(),
                    e.mean_error,
                    e.max_error,
                    e.mean_magnitude,
                    100.0 * e.relative,
                    100.0 * case.facing_error.relative
                );
            }
        }
    }
    time_tracking("suzanne", &monkey, &monkey_set, &monkey_layout, iterations)
}

/// Per-frame retarget time on a real avatar's oracle frame (the smile), with the controllers' translations
/// from sampled depth and from the source surface (`retarget/source_surface.rs`): the surface costs
/// 9 pixels per controller.
fn time_tracking(name: &str, avatar: &AvatarMesh, set: &ControllerSet, layout: &FaceLayout, iterations: u32) -> anyhow::Result<()> {
    let rig = bake_rig(avatar, set, &RigParams::default(), &|_, _| {})?;
    let rest = render_pose(avatar, &rig, &avatar.source.positions)?;
    let smile = layout.deform(&avatar.source.positions, Deformation::Smile { amount: 0.03 });
    let frame = true_frame(avatar, &rig, &render_pose(avatar, &rig, &smile)?, 1);
    for surface in [false, true] {
        let mut retargeter = Retargeter::new(&rig, RetargetConfig::default());
        match SourceSurface::new(avatar, &rig, &rest) {
            Some(s) if surface => retargeter.use_source_surface(&rig, s),
            _ => retargeter.use_source_render(&rig, &rest),
        }
        let mut out = retargeter.retarget(&rig, &frame);
        let (median, best) = time_ms(iterations, || retargeter.retarget_into(&rig, &frame, &mut out));
        println!(
            "retarget {name} ({} vertices, {} controllers), translations from {}: median {median:.3} ms, best {best:.3} ms per frame (single thread)",
            rig.vertex_count,
            rig.controllers.len(),
            if surface { "the source surface" } else { "sampled depth" },
        );
    }
    Ok(())
}

//! The retarget oracle on real avatars: known deformations rendered, their true flow and depth fed to the
//! retarget, per-vertex error measured (src/retarget/oracle.rs explains the harness).

mod common;

use std::path::Path;

use vfa_geometry::io::{load_avatar, LoadOptions};
use vfa_geometry::AvatarMesh;
use vfad::avatar::sampling::sample_front_controllers;
use vfad::avatar::{bake_rig, ControllerBinding, ControllerSet, Interpolation, RigParams, WeightMetric};
use vfad::retarget::oracle::{
    render_pose,
    cut_mouth, mean_downward, run_case, share_edge, standard_table, Deformation, FaceLayout, CANONICAL_LOWER_INNER_LIP, CANONICAL_UPPER_INNER_LIP,
};
use vfad::retarget::RetargetConfig;

const CANONICAL: &str = "avatars/mediapipe-canonical-face/canonical_face_model.obj";
/// MediaPipe outer-lip landmarks (upper 61 … 291, lower 146 … 375), always controllers in VFA.
const OUTER_LIPS: [u32; 20] = [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 146, 91, 181, 84, 17, 314, 405, 321, 375];
const SUZANNE: &str = "avatars/suzanne/glTF/Suzanne.gltf";
const SUZANNE_CONTROLLERS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/avatars/suzanne.controllers.json");

fn load(relative: &str) -> Option<AvatarMesh> {
    let path = common::shared_data(relative)?;
    Some(load_avatar(&path, &LoadOptions { load_texture: false, ..LoadOptions::default() }).unwrap())
}

/// Runs the three standard deformations for both metrics; returns the relative errors, in the order
/// (geodesic, euclidean) × [`Deformation::STANDARD`].
fn run_table(name: &str, avatar: &AvatarMesh, set: &ControllerSet, layout: &FaceLayout, interpolation: Interpolation) -> Vec<(WeightMetric, Deformation, f32)> {
    let mut table = Vec::new();
    for (metric, case) in standard_table(avatar, set, layout, interpolation).unwrap() {
        let (d, e) = (case.deformation, case.error);
        println!(
            "{name:<10} {interpolation:?} {metric:<9?} {:<9} mean {:.4} max {:.4} magnitude {:.4} relative {:5.1} % (facing {:5.1} %; {} vertices, {} of {} controllers untracked)",
            d.name(),
            e.mean_error,
            e.max_error,
            e.mean_magnitude,
            100.0 * e.relative,
            100.0 * case.facing_error.relative,
            e.measured_vertices,
            case.mesh.quality.untracked_controllers,
            case.mesh.quality.total_controllers
        );
        assert!(!case.mesh.quality.face_lost);
        assert!(e.measured_vertices > avatar.source.vertex_count() / 4);
        assert!(case.facing_error.measured_vertices > 0 && case.facing_error.measured_vertices <= e.measured_vertices);
        table.push((metric, d, e.relative));
    }
    table
}

/// Checks a table against the goal, < 10 % of the deformation's mean magnitude, except where `misses`
/// names a measured shortfall and its regression bound.
fn check_table(name: &str, table: &[(WeightMetric, Deformation, f32)], misses: &[(Deformation, f32)]) {
    for &(metric, d, relative) in table {
        let bound = misses.iter().find(|(m, _)| *m == d).map_or(0.10, |(_, b)| *b);
        assert!(relative < bound, "{name} {metric:?} {}: relative error {relative:.3} ≥ {bound}", d.name());
    }
}

fn smile_of(table: &[(WeightMetric, Deformation, f32)], metric: WeightMetric) -> f32 {
    table.iter().find(|(m, d, _)| *m == metric && matches!(d, Deformation::Smile { .. })).map(|t| t.2).unwrap()
}

#[test]
fn oracle_canonical_face_shared_data() {
    let Some(avatar) = load(CANONICAL) else { return };
    let layout = FaceLayout::canonical_face(&avatar.source.positions).unwrap();
    let set = ControllerSet::identity(avatar.source.vertex_count());
    // Measured (k = 10, ε = 0.05 h, no smoothing passes, robust rigid fit; docs/retarget.md): the default
    // MLS (untracked controllers imputed) jaw open 1.6 %, smile 1.6 %, head turn 0.8 %; the paper's
    // inverse-square weights 2.1 / 1.5 / 0.7 %.
    check_table("canonical", &run_table("canonical", &avatar, &set, &layout, Interpolation::LINEAR_MLS), &[]);
    check_table("canonical", &run_table("canonical", &avatar, &set, &layout, Interpolation::InverseSquare), &[]);
}

#[test]
fn oracle_suzanne_shared_data() {
    let Some(avatar) = load(SUZANNE) else { return };
    let layout = FaceLayout::from_mesh(&avatar.source.positions);
    // The shipped controller file (docs/controllers.md), so the oracle measures the rig users get.
    let set = ControllerSet::load(Path::new(SUZANNE_CONTROLLERS)).unwrap();
    assert_eq!(set.controllers.len(), 468);
    // The default (linear-precision MLS over the geodesic weights) meets the goal everywhere: jaw open
    // 1.5 %, smile 7.7 % (4.5 % over the camera-facing vertices), head turn 1.7 %.
    let mls = run_table("suzanne", &avatar, &set, &layout, Interpolation::LINEAR_MLS);
    check_table("suzanne", &mls, &[]);
    // The paper's inverse-square weights miss it on the smile: jaw open 1.7 %, smile 12.0 % (6.7 %
    // facing), head turn 1.6 %. The smile's Gaussian (σ = 0.19) is centred on the muzzle's sides, which
    // the source camera sees at grazing angles (cos < 0.2) and where no controller is placed (flow and
    // depth there are unreliable): inverse-square weights hold the nearest controllers' motion flat
    // across them, MLS carries its gradient on. The bound is the measured value × 1.2, a regression
    // guard, not the goal.
    let shepard = run_table("suzanne", &avatar, &set, &layout, Interpolation::InverseSquare);
    check_table("suzanne", &shepard, &[(Deformation::Smile { amount: 0.03 }, 0.145)]);
    for metric in [WeightMetric::Geodesic, WeightMetric::Euclidean] {
        let (a, b) = (smile_of(&shepard, metric), smile_of(&mls, metric));
        assert!(b < 0.8 * a, "{metric:?}: MLS smile {b:.3} is not well below inverse-square {a:.3}");
    }
}

#[test]
fn wave_lip_euclidean_not_geodesic_shared_data() {
    let Some(avatar) = load(CANONICAL) else { return };
    assert!(share_edge(&avatar.source, 13, 14));
    let cut = cut_mouth(&avatar).unwrap();
    assert!(!share_edge(&cut.source, 13, 14), "the mouth cut must separate landmarks 13 and 14");
    let layout = FaceLayout::canonical_face(&cut.source.positions).unwrap();
    // Sparse controllers, as VFA's (MediaPipe landmarks ≥ 10 px apart plus all outer-lip landmarks): with
    // every vertex a controller the inner lips are their own controllers and no weights can move them.
    let sampled = sample_front_controllers(&cut, 150, 256, "wave-lip test").unwrap();
    let mut vertices: Vec<u32> = sampled.controllers.iter().map(|b| b.vertex).collect();
    for v in OUTER_LIPS {
        if !vertices.contains(&v) {
            vertices.push(v);
        }
    }
    let bindings = vertices.iter().map(|&v| ControllerBinding { landmark: v, vertex: v }).collect();
    let set = ControllerSet::new(cut.source.vertex_count(), "wave-lip test", bindings);
    let upper: Vec<u32> = CANONICAL_UPPER_INNER_LIP[1..10].to_vec();
    let lower: Vec<u32> = CANONICAL_LOWER_INNER_LIP[1..10].to_vec();
    let rest = &cut.source.positions;
    println!("wave lip (canonical face, mouth cut, jaw open 0.2 rad): mean downward motion of the inner lips");
    for interpolation in [Interpolation::LINEAR_MLS, Interpolation::InverseSquare] {
        let mut ratios = Vec::new();
        for metric in [WeightMetric::Geodesic, WeightMetric::Euclidean] {
            let rig = bake_rig(&cut, &set, &RigParams { metric, interpolation, ..RigParams::default() }, &|_, _| {}).unwrap();
            let case = run_case(&cut, &rig, &layout, Deformation::JawOpen { angle_rad: 0.2 }, &RetargetConfig::default()).unwrap();
            let (true_up, true_low) = (mean_downward(rest, &case.truth, &upper), mean_downward(rest, &case.truth, &lower));
            let (up, low) = (mean_downward(rest, &case.mesh.positions, &upper), mean_downward(rest, &case.mesh.positions, &lower));
            let ratio = up / true_low;
            println!(
                "  {interpolation:?} {metric:<9?} upper {up:.4} lower {low:.4} (truth upper {true_up:.4} lower {true_low:.4}) upper/lower-truth {:5.1} %, mesh error {:.1} %",
                100.0 * ratio,
                100.0 * case.error.relative
            );
            ratios.push(ratio);
        }
        // Goal: Euclidean > 30 % (the artefact is there), geodesic < 10 % (truth 2.2 %). Measured: the
        // default (MLS giving way to inverse-square at the mouth gap) geodesic 11.8 %, Euclidean 32.1 %;
        // inverse-square 10.8 / 35.9 % (plain MLS, not giving way: 16.5 %). What is left comes from the
        // ring vertices beside the mouth corners, whose geodesically nearest controllers include the
        // corner (truth: it moves 1.25 cm) and the lower lip just around it; kernels that cut those off (a
        // Franke–Little falloff: 8.6 %) cut the Euclidean artefact as much (19 %), see docs/retarget.md.
        // The geodesic bound is the measured value × 1.1, a regression guard, not the goal.
        assert!(ratios[1] > 0.30, "{interpolation:?} euclidean: upper lip follows the lower lip by only {:.1} %", 100.0 * ratios[1]);
        assert!(ratios[0] < 0.13, "{interpolation:?} geodesic: upper lip follows the lower lip by {:.1} %", 100.0 * ratios[0]);
        assert!(ratios[0] < 0.5 * ratios[1], "{interpolation:?}: geodesic {:.1} % is not well below euclidean {:.1} %", 100.0 * ratios[0], 100.0 * ratios[1]);
    }
}

/// Renders each standard case of the default rig side by side — the known deformed mesh, the retarget's
/// mesh, the retarget's mesh coloured by per-vertex error (blue none, red ≥ 20 % of the deformation's
/// largest motion) — into target/renders/oracle_<avatar>_<case>.png, and checks that the retargeted
/// depth is closer to the truth's than the rest pose's is.
#[test]
fn oracle_renders_shared_data() {
    let (Some(face), Some(monkey)) = (load(CANONICAL), load(SUZANNE)) else { return };
    let dir = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/target/renders"));
    std::fs::create_dir_all(&dir).unwrap();
    let face_layout = FaceLayout::canonical_face(&face.source.positions).unwrap();
    let face_set = ControllerSet::identity(face.source.vertex_count());
    let monkey_layout = FaceLayout::from_mesh(&monkey.source.positions);
    let monkey_set = ControllerSet::load(Path::new(SUZANNE_CONTROLLERS)).unwrap();
    for (name, avatar, set, layout) in [("canonical", &face, &face_set, &face_layout), ("suzanne", &monkey, &monkey_set, &monkey_layout)] {
        let rig = bake_rig(avatar, set, &RigParams::default(), &|_, _| {}).unwrap();
        let rest = render_pose(avatar, &rig, &avatar.source.positions).unwrap();
        for d in Deformation::STANDARD {
            let case = run_case(avatar, &rig, layout, d, &RetargetConfig::default()).unwrap();
            let truth = render_pose(avatar, &rig, &case.truth).unwrap();
            let got = render_pose(avatar, &rig, &case.mesh.positions).unwrap();
            // Error heat: per source vertex, carried to the render vertices.
            let rest_positions = &avatar.source.positions;
            let peak = case.truth.iter().zip(rest_positions).map(|(t, r)| (*t - *r).length()).fold(0.0f32, f32::max);
            let heat: Vec<[f32; 3]> = avatar
                .render_to_source
                .iter()
                .map(|&s| {
                    let e = ((case.mesh.positions[s as usize] - case.truth[s as usize]).length() / (0.2 * peak)).min(1.0);
                    [e, 0.15, 1.0 - e]
                })
                .collect();
            let mut heated = avatar.clone();
            heated.vertex_colors = heat;
            heated.base_color = None;
            let heat_render = render_pose(&heated, &rig, &case.mesh.positions).unwrap();
            let size = rig.camera.width;
            let mut png = image::RgbImage::new(3 * size, size);
            for (panel, r) in [&truth, &got, &heat_render].into_iter().enumerate() {
                for (i, c) in r.color.iter().enumerate() {
                    png.put_pixel(panel as u32 * size + i as u32 % size, i as u32 / size, image::Rgb(*c));
                }
            }
            let file = dir.join(format!("oracle_{name}_{}.png", d.name().replace(' ', "_")));
            png.save(&file).unwrap();
            // Foreground-depth mismatch against the truth, over pixels where both show the avatar.
            let mismatch = |a: &vfa_geometry::render::RenderOutput| {
                let (mut sum, mut n) = (0.0f64, 0usize);
                for (x, y) in a.depth.iter().zip(&truth.depth) {
                    if *x > 0.0 && *y > 0.0 {
                        sum += f64::from((x - y).abs());
                        n += 1;
                    }
                }
                sum / n.max(1) as f64
            };
            let (moved, still) = (mismatch(&got), mismatch(&rest));
            println!("{name} {}: depth mismatch to the truth {moved:.5} (rest pose {still:.5}); {}", d.name(), file.display());
            assert!(moved < 0.5 * still, "{name} {}: retargeted depth {moved:.5} is not well closer to the truth than the rest pose {still:.5}", d.name());
        }
    }
}

//! Baking a rig: source view, controllers on it, controller weights and smoothing neighbours.
//!
//! Order: check params and controllers → frame and render the avatar ([`SourceView`]) → place each
//! controller (rest position = its vertex, source pixel = its projection; hidden ones are dropped and
//! reported) → distance fields from the visible controllers (one heat-method solve each, or Euclidean) →
//! k nearest with inverse-square weights, the rigid fallback for unreached components → smoothing
//! neighbours → the cache key.

use std::time::Instant;

use glam::Vec3;
use vfa_geometry::geodesic::{GeodesicError, HeatGeodesics, HeatParams};
use vfa_geometry::AvatarMesh;

use super::cache::rig_key;
use super::controllers::{ControllerError, ControllerSet};
use super::detour::{detour_ratios, mls_share};
use super::linear_precision::{apply_linear_precision, LinearPrecisionReport};
use super::rig::{Controller, Interpolation, Rig, RigParams, VertexWeights, WeightMetric, RIG_FORMAT_VERSION};
use super::smoothing::smoothing_neighbours;
use super::view::{Hidden, SourceView, ViewError};
use super::weights::{euclidean_fields, nearest_controllers, regulariser_sq, rigid_component_fallback};

/// Heat-method sources solved per progress step (a multiple of the solver's block of 16 on 2 threads).
const PROGRESS_CHUNK: usize = 32;

#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    #[error("rig parameter {what} = {value} is invalid ({expected})")]
    Param { what: &'static str, value: String, expected: &'static str },
    #[error(transparent)]
    Controllers(#[from] ControllerError),
    #[error(transparent)]
    View(#[from] ViewError),
    #[error("geodesic distances: {0}")]
    Geodesic(#[from] GeodesicError),
    #[error("none of the {count} controllers is visible in the source render ({size}×{size})")]
    NoVisibleController { count: usize, size: u32 },
    #[error("the avatar's source mesh has no edge of positive length")]
    NoScale,
}

/// A controller of the set that the rig does not use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct RejectedController {
    pub landmark: u32,
    pub vertex: u32,
    pub reason: Hidden,
}

/// What a bake found besides the rig.
#[derive(Debug, Clone, PartialEq)]
pub struct BakeReport {
    pub rejected: Vec<RejectedController>,
    pub bake_seconds: f64,
}

/// Checks the parameters a bake depends on.
pub fn check_params(params: &RigParams) -> Result<(), BakeError> {
    let bad = |what, value: String, expected| Err(BakeError::Param { what, value, expected });
    if params.controllers_per_vertex == 0 {
        return bad("controllers_per_vertex", "0".into(), ">= 1");
    }
    if params.smoothing_neighbours == 0 {
        return bad("smoothing_neighbours", "0".into(), ">= 1");
    }
    if !(params.epsilon_in_edge_lengths.is_finite() && params.epsilon_in_edge_lengths > 0.0) {
        return bad("epsilon_in_edge_lengths", params.epsilon_in_edge_lengths.to_string(), "finite and > 0");
    }
    if !(params.smoothing_epsilon_in_edge_lengths.is_finite() && params.smoothing_epsilon_in_edge_lengths > 0.0) {
        return bad("smoothing_epsilon_in_edge_lengths", params.smoothing_epsilon_in_edge_lengths.to_string(), "finite and > 0");
    }
    if let Interpolation::LinearMls { ridge, max_negative_mass, detour_start, detour_end } = params.interpolation {
        if !(detour_start.is_finite() && detour_start >= 1.0) {
            return bad("interpolation.detour_start", detour_start.to_string(), "finite and >= 1");
        }
        if !(detour_end.is_finite() && detour_end > detour_start) {
            return bad("interpolation.detour_end", detour_end.to_string(), "finite and > detour_start");
        }
        if !(ridge.is_finite() && ridge > 0.0) {
            return bad("interpolation.ridge", ridge.to_string(), "finite and > 0");
        }
        if !(max_negative_mass.is_finite() && max_negative_mass >= 0.0) {
            return bad("interpolation.max_negative_mass", max_negative_mass.to_string(), "finite and >= 0");
        }
    }
    if !(params.heat_time_factor.is_finite() && params.heat_time_factor > 0.0) {
        return bad("heat_time_factor", params.heat_time_factor.to_string(), "finite and > 0");
    }
    if !(16..=4096).contains(&params.render_size) {
        return bad("render_size", params.render_size.to_string(), "in 16..=4096");
    }
    Ok(())
}

/// Turns the inverse-square `weights` into `interpolation`'s coefficients: for linear MLS, each vertex's
/// share of the MLS fit from its detour ratio over the distance `fields` (`detour.rs`), none for the
/// `fallback` vertices (they get one shared weight set afterwards; MLS would give them an affine field).
/// `None` for inverse-square, which keeps the weights.
pub fn apply_interpolation(
    interpolation: Interpolation,
    weights: &mut VertexWeights,
    fields: &[Vec<f64>],
    positions: &[Vec3],
    controller_positions: &[Vec3],
    fallback: &[u32],
) -> Option<LinearPrecisionReport> {
    let Interpolation::LinearMls { ridge, max_negative_mass, detour_start, detour_end } = interpolation else { return None };
    let ratios = detour_ratios(fields, positions, controller_positions, weights);
    let mut share: Vec<f32> = ratios.iter().map(|&r| mls_share(r, detour_start, detour_end)).collect();
    fallback.iter().for_each(|&v| share[v as usize] = 0.0);
    Some(apply_linear_precision(weights, positions, controller_positions, f64::from(ridge), f64::from(max_negative_mass), &share))
}

/// Places the set's controllers on the source view: visible ones in set order, and the hidden ones.
/// The set must be validated against the avatar.
pub fn place_controllers(avatar: &AvatarMesh, set: &ControllerSet, view: &SourceView) -> (Vec<Controller>, Vec<RejectedController>) {
    let mut used = Vec::new();
    let mut rejected = Vec::new();
    for binding in &set.controllers {
        let Some(&rest_position) = avatar.source.positions.get(binding.vertex as usize) else {
            // Unreachable after `validate`; treated as off screen rather than trusted.
            rejected.push(RejectedController { landmark: binding.landmark, vertex: binding.vertex, reason: Hidden::OffScreen });
            continue;
        };
        match view.locate(rest_position) {
            Ok(pixel) => used.push(Controller {
                landmark: binding.landmark,
                vertex: binding.vertex,
                rest_position,
                source_pixel: pixel.to_array(),
            }),
            Err(reason) => rejected.push(RejectedController { landmark: binding.landmark, vertex: binding.vertex, reason }),
        }
    }
    (used, rejected)
}

/// Bakes a rig; `progress(done, total)` is called as controllers' distance fields are solved.
pub fn bake_rig(avatar: &AvatarMesh, controllers: &ControllerSet, params: &RigParams, progress: &dyn Fn(usize, usize)) -> Result<Rig, BakeError> {
    bake_rig_with_report(avatar, controllers, params, progress).map(|(rig, _)| rig)
}

/// [`bake_rig`], also returning the rejected controllers and the time taken.
pub fn bake_rig_with_report(
    avatar: &AvatarMesh,
    controllers: &ControllerSet,
    params: &RigParams,
    progress: &dyn Fn(usize, usize),
) -> Result<(Rig, BakeReport), BakeError> {
    let started = Instant::now();
    check_params(params)?;
    let mesh = &avatar.source;
    let n = mesh.vertex_count();
    controllers.validate(n, "controller set")?;
    let h = mesh.mean_edge_length();
    if !(h.is_finite() && h > 0.0) {
        return Err(BakeError::NoScale);
    }
    let view = SourceView::new(avatar, params.render_size)?;
    let (placed, rejected) = place_controllers(avatar, controllers, &view);
    if placed.is_empty() {
        return Err(BakeError::NoVisibleController { count: controllers.controllers.len(), size: params.render_size });
    }
    for r in &rejected {
        log::info!("controller landmark {} (vertex {}) is {} in the source render; not used", r.landmark, r.vertex, r.reason);
    }
    let controller_positions: Vec<Vec3> = placed.iter().map(|c| c.rest_position).collect();
    let total = placed.len();
    progress(0, total);
    let (fields, component) = match params.metric {
        WeightMetric::Geodesic => {
            let heat = HeatGeodesics::new(mesh, HeatParams { time_factor: params.heat_time_factor, ..HeatParams::default() })?;
            let sources: Vec<u32> = placed.iter().map(|c| c.vertex).collect();
            let mut fields = Vec::with_capacity(total);
            for chunk in sources.chunks(PROGRESS_CHUNK) {
                fields.extend(heat.distances_from_each(chunk)?);
                progress(fields.len(), total);
            }
            (fields, heat.components().to_vec())
        }
        WeightMetric::Euclidean => {
            let fields = euclidean_fields(&mesh.positions, &controller_positions);
            progress(total, total);
            (fields, vec![0; n])
        }
    };
    let reg_sq = regulariser_sq(params.epsilon_in_edge_lengths, h);
    let (mut weights, fallback_vertices) = nearest_controllers(&fields, n, params.controllers_per_vertex, reg_sq);
    if let Some(report) = apply_interpolation(params.interpolation, &mut weights, &fields, &mesh.positions, &controller_positions, &fallback_vertices) {
        log::info!(
            "linear-precision weights on {} vertices ({} with a raised ridge, {} kept inverse-square, {} giving way at surface gaps or the fallback)",
            report.vertices,
            report.raised_ridge,
            report.kept_inverse_square,
            report.gave_way
        );
    }
    drop(fields);
    rigid_component_fallback(&mut weights, &fallback_vertices, &component, &mesh.positions, &controller_positions, reg_sq);
    if !fallback_vertices.is_empty() {
        log::info!("{} vertices on components no controller reaches use the rigid Euclidean fallback", fallback_vertices.len());
    }
    let smoothing_reg_sq = regulariser_sq(params.smoothing_epsilon_in_edge_lengths, h);
    let smoothing = smoothing_neighbours(&mesh.positions, &mesh.triangles, params.smoothing_neighbours, smoothing_reg_sq);
    let rig = Rig {
        format_version: RIG_FORMAT_VERSION,
        key: rig_key(mesh, controllers, params),
        params: params.clone(),
        vertex_count: n,
        rest_positions: mesh.positions.clone(),
        controllers: placed,
        weights,
        smoothing,
        fallback_vertices,
        camera: view.camera,
        depth_range: view.depth_range,
    };
    Ok((rig, BakeReport { rejected, bake_seconds: started.elapsed().as_secs_f64() }))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::avatar::controllers::ControllerBinding;
    use crate::avatar::weights::UNUSED;
    use vfa_geometry::TriMesh;

    pub const GRID: u32 = 21;

    /// A GRID×GRID unit grid in the z = 0 plane (facing +Z) with a slot cut between x = 10 and x = 11 for
    /// y < 14 (those quads are left out); `offset` shifts it.
    pub fn slit_grid(offset: Vec3, first: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut positions = Vec::new();
        for y in 0..GRID {
            for x in 0..GRID {
                positions.push(offset + Vec3::new(x as f32, y as f32, 0.0));
            }
        }
        let mut triangles = Vec::new();
        for y in 0..GRID - 1 {
            for x in 0..GRID - 1 {
                if x == 10 && y < 14 {
                    continue;
                }
                let v = |dx, dy| first + (y + dy) * GRID + x + dx;
                triangles.push([v(0, 0), v(1, 0), v(1, 1)]);
                triangles.push([v(0, 0), v(1, 1), v(0, 1)]);
            }
        }
        (positions, triangles)
    }

    pub fn avatar(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> AvatarMesh {
        let n = positions.len();
        let source = TriMesh::new(positions.clone(), triangles.clone());
        AvatarMesh::from_parts(source, positions, vec![], vec![], vec![], triangles, (0..n as u32).collect()).unwrap()
    }

    pub fn at(x: u32, y: u32) -> u32 {
        y * GRID + x
    }

    /// Controllers: one just across the slot from (10, 5), three on its own side, two farther right.
    pub fn slit_controllers(vertex_count: usize) -> ControllerSet {
        let vertices = [at(11, 5), at(8, 2), at(8, 8), at(5, 5), at(16, 5), at(15, 12)];
        let bindings = vertices.iter().enumerate().map(|(i, &v)| ControllerBinding { landmark: i as u32, vertex: v }).collect();
        ControllerSet::new(vertex_count, "test", bindings)
    }

    /// The paper's inverse-square weights, whose formula the tests below check.
    fn params(metric: WeightMetric) -> RigParams {
        RigParams { controllers_per_vertex: 3, metric, render_size: 64, interpolation: Interpolation::InverseSquare, ..RigParams::default() }
    }

    fn weight_of(rig: &Rig, v: u32, landmark: u32) -> f32 {
        let k = rig.weights.k;
        let c = rig.controllers.iter().position(|c| c.landmark == landmark).unwrap() as u32;
        (0..k).filter(|&s| rig.weights.controller[v as usize * k + s] == c).map(|s| rig.weights.weight[v as usize * k + s]).sum()
    }

    #[test]
    fn slit_separates_under_geodesic_but_not_euclidean() {
        let (p, t) = slit_grid(Vec3::ZERO, 0);
        let a = avatar(p, t);
        let set = slit_controllers(a.source.vertex_count());
        let geo = bake_rig(&a, &set, &params(WeightMetric::Geodesic), &|_, _| {}).unwrap();
        let euc = bake_rig(&a, &set, &params(WeightMetric::Euclidean), &|_, _| {}).unwrap();
        assert_eq!(geo.controllers.len(), 6, "all controllers visible on a plane facing the camera");
        let v = at(10, 5);
        assert_eq!(weight_of(&geo, v, 0), 0.0, "the controller across the slot is ~19 away geodesically");
        assert!(weight_of(&euc, v, 0) > 0.5, "but 1 away in a straight line: {}", weight_of(&euc, v, 0));
        // Far from the slot both metrics agree on the nearest controller.
        assert_eq!(geo.weights.controller[at(16, 6) as usize * 3], euc.weights.controller[at(16, 6) as usize * 3]);
        assert!(geo.fallback_vertices.is_empty());
    }

    #[test]
    fn weights_sum_to_one_and_follow_distance() {
        let (p, t) = slit_grid(Vec3::ZERO, 0);
        let a = avatar(p, t);
        let set = slit_controllers(a.source.vertex_count());
        let prm = params(WeightMetric::Euclidean);
        let rig = bake_rig(&a, &set, &prm, &|_, _| {}).unwrap();
        let h = a.source.mean_edge_length();
        let r2 = (prm.epsilon_in_edge_lengths * h).powi(2);
        let k = rig.weights.k;
        for v in 0..rig.vertex_count {
            let slots = &rig.weights.controller[v * k..v * k + k];
            let w = &rig.weights.weight[v * k..v * k + k];
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5, "vertex {v}: {w:?}");
            let d: Vec<f32> = slots.iter().map(|&c| rig.controllers[c as usize].rest_position.distance(rig.rest_positions[v])).collect();
            for s in 1..k {
                assert!(d[s - 1] <= d[s] && w[s - 1] >= w[s], "vertex {v}: d {d:?} w {w:?}");
                // Independent check of the formula: w_a / w_b = (d_b² + r²) / (d_a² + r²).
                let ratio = (d[s] * d[s] + r2) / (d[s - 1] * d[s - 1] + r2);
                assert!((w[s - 1] / w[s] - ratio).abs() < 1e-3 * ratio, "vertex {v}");
            }
            // No other controller is nearer than the farthest chosen one.
            let far = d[k - 1];
            let nearer = rig.controllers.iter().filter(|c| c.rest_position.distance(rig.rest_positions[v]) < far - 1e-5).count();
            assert!(nearer < k);
        }
        // Smoothing: the vertex itself first, weights sum to 1. By hand with ε_s = 0.1 and h ≈ 1.14 (unit
        // grid edges and √2 diagonals): self 1/(0.013) ≈ 77 against 4 at distance 1 (≈ 0.99 each), 2 at √2
        // (≈ 0.50) and 3 at 2 (≈ 0.25): self ≈ 77/82.7 ≈ 0.93 — nearly the identity, like VFA's.
        let ks = rig.smoothing.k;
        let v = at(5, 5) as usize;
        assert_eq!(rig.smoothing.controller[v * ks], v as u32);
        let s: f32 = rig.smoothing.weight[v * ks..v * ks + ks].iter().sum();
        let own = rig.smoothing.weight[v * ks];
        assert!((s - 1.0).abs() < 1e-5 && (own - 0.93).abs() < 0.02, "self weight {own}");
    }

    #[test]
    fn linear_mls_keeps_the_controller_sets_and_reproduces_a_linear_field() {
        let (p, t) = slit_grid(Vec3::ZERO, 0);
        let a = avatar(p, t);
        let set = slit_controllers(a.source.vertex_count());
        let shepard = bake_rig(&a, &set, &params(WeightMetric::Geodesic), &|_, _| {}).unwrap();
        // No giving way at the slit here (detour ramp out of reach): this checks the fit itself.
        let never = Interpolation::LinearMls { ridge: 1e-4, max_negative_mass: 0.25, detour_start: 1e6, detour_end: 2e6 };
        let mls_params = RigParams { controllers_per_vertex: 4, interpolation: never, ..params(WeightMetric::Geodesic) };
        let mls = bake_rig(&a, &set, &mls_params, &|_, _| {}).unwrap();
        let shepard4 = bake_rig(&a, &set, &RigParams { controllers_per_vertex: 4, ..params(WeightMetric::Geodesic) }, &|_, _| {}).unwrap();
        // Same slots (the metric picks them; only the coefficients change), so the slit still separates.
        assert_eq!(mls.weights.controller, shepard4.weights.controller);
        assert_eq!(weight_of(&mls, at(10, 5), 0), 0.0);
        assert_ne!(mls.key, shepard4.key, "the interpolation is part of the cache key");
        // A linear translation field t(c) = (0.1·c.x, −0.05·c.y, 0) blended at vertices between the
        // controllers of the left part: MLS is exact up to the ridge and the bounded-negative-mass rule,
        // the inverse-square blend is not.
        let field = |p: Vec3| Vec3::new(0.1 * p.x, -0.05 * p.y, 0.0);
        let blend = |rig: &Rig, v: usize| -> Vec3 {
            let k = rig.weights.k;
            (0..k)
                .filter(|&s| rig.weights.controller[v * k + s] != UNUSED)
                .map(|s| field(rig.controllers[rig.weights.controller[v * k + s] as usize].rest_position) * rig.weights.weight[v * k + s])
                .sum()
        };
        let (mut exact, mut err_mls, mut err_shepard) = (0, 0.0f32, 0.0f32);
        for v in [at(6, 4), at(7, 5), at(6, 6), at(7, 3), at(7, 7)] {
            let truth = field(mls.rest_positions[v as usize]);
            let e = (blend(&mls, v as usize) - truth).length();
            exact += usize::from(e < 1e-3);
            err_mls += e;
            err_shepard += (blend(&shepard, v as usize) - truth).length();
        }
        assert!(exact >= 4 && err_mls < 0.2 * err_shepard, "MLS {err_mls} ({exact} exact) vs inverse-square {err_shepard}");
        let k = mls.weights.k;
        for v in 0..mls.vertex_count {
            let w = &mls.weights.weight[v * k..v * k + k];
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-4, "vertex {v}: {w:?}");
        }
        // With the default ramp, vertices beside the slit see the controller across it (4 away in space,
        // ≈ 19 around the slit's end) and give way to the inverse-square weights; far from the slit
        // (the top rows, above the slit's end, whose neighbourhoods do not reach across it) MLS stays.
        let gap_aware = bake_rig(&a, &set, &RigParams { interpolation: Interpolation::linear_mls(1e-4), ..mls_params }, &|_, _| {}).unwrap();
        let row = |rig: &Rig, v: u32| rig.weights.weight[v as usize * k..v as usize * k + k].to_vec();
        for v in [at(7, 5), at(9, 5), at(9, 3)] {
            assert_eq!(row(&gap_aware, v), row(&shepard4, v), "vertex {v} beside the slit");
        }
        let kept: Vec<u32> = (0..mls.vertex_count as u32).filter(|&v| row(&gap_aware, v) == row(&mls, v) && row(&mls, v) != row(&shepard4, v)).collect();
        assert!(kept.len() > 50 && kept.iter().all(|&v| v / GRID >= 14), "{kept:?}");
    }

    #[test]
    fn disconnected_component_gets_the_rigid_fallback() {
        let (mut p, mut t) = slit_grid(Vec3::ZERO, 0);
        // A 2×2-quad patch beside the grid, sharing no vertex with it.
        let first = p.len() as u32;
        for y in 0..3 {
            for x in 0..3 {
                p.push(Vec3::new(24.0 + x as f32, 8.0 + y as f32, 0.0));
            }
        }
        for y in 0..2 {
            for x in 0..2 {
                let v = |dx: u32, dy: u32| first + (y + dy) * 3 + x + dx;
                t.push([v(0, 0), v(1, 0), v(1, 1)]);
                t.push([v(0, 0), v(1, 1), v(0, 1)]);
            }
        }
        let a = avatar(p, t);
        let set = slit_controllers(a.source.vertex_count());
        let rig = bake_rig(&a, &set, &params(WeightMetric::Geodesic), &|_, _| {}).unwrap();
        let expected: Vec<u32> = (first..first + 9).collect();
        assert_eq!(rig.fallback_vertices, expected);
        let k = rig.weights.k;
        let shared = &rig.weights.controller[first as usize * k..first as usize * k + k];
        // Patch centroid (25, 9): nearest controllers (16, 5) ≈ 9.85, (15, 12) ≈ 10.44, (11, 5) ≈ 14.56.
        let landmarks: Vec<u32> = shared.iter().map(|&c| rig.controllers[c as usize].landmark).collect();
        assert_eq!(landmarks, vec![4, 5, 0]);
        for v in first..first + 9 {
            let v = v as usize;
            assert_eq!(&rig.weights.controller[v * k..v * k + k], shared);
            assert!((rig.weights.weight[v * k..v * k + k].iter().sum::<f32>() - 1.0).abs() < 1e-5);
        }
        assert!(!rig.weights.controller[..first as usize * k].contains(&UNUSED));
    }

    #[test]
    fn hidden_controllers_are_dropped_and_bad_params_rejected() {
        // Two parallel grids, the second 5 units behind the first (−Z): its vertices are occluded.
        let (mut p, mut t) = slit_grid(Vec3::ZERO, 0);
        let (p2, t2) = slit_grid(Vec3::new(0.0, 0.0, -5.0), p.len() as u32);
        let behind = p.len() as u32 + at(5, 5);
        p.extend(p2);
        t.extend(t2);
        let a = avatar(p, t);
        let mut set = slit_controllers(a.source.vertex_count());
        set.controllers.push(ControllerBinding { landmark: 99, vertex: behind });
        let view = SourceView::new(&a, 64).unwrap();
        let (used, rejected) = place_controllers(&a, &set, &view);
        assert_eq!(used.len(), 6);
        assert_eq!(rejected, vec![RejectedController { landmark: 99, vertex: behind, reason: Hidden::Occluded }]);
        // The controller's source pixel is its projection.
        let expected = view.camera.project(used[0].rest_position).unwrap().pixel;
        assert_eq!(used[0].source_pixel, expected.to_array());
        let bad = RigParams { controllers_per_vertex: 0, ..RigParams::default() };
        assert!(matches!(bake_rig(&a, &set, &bad, &|_, _| {}).unwrap_err(), BakeError::Param { what: "controllers_per_vertex", .. }));
        let bad = RigParams { interpolation: Interpolation::linear_mls(-1.0), ..RigParams::default() };
        assert!(matches!(bake_rig(&a, &set, &bad, &|_, _| {}).unwrap_err(), BakeError::Param { what: "interpolation.ridge", .. }));
    }
}

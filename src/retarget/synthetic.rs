//! A synthetic rig and animated frame of any size, for the retarget benchmarks (`benches/retarget.rs`,
//! `vfad bench retarget`): a gently curved square sheet of `side²` vertices facing +Z, controllers on a
//! regular sub-grid, weights over the k nearest controllers (Euclidean, inverse-square with the baker's
//! default ε·h) and 10 grid smoothing neighbours (with the baker's default smoothing ε). Timing does not depend on the weights' values,
//! only on the layout, which is the baked rig's.

use glam::{Vec2, Vec3};
use vfa_geometry::camera::Camera;
use vfa_geometry::{Aabb, FaceFraming};

use crate::avatar::rig::RIG_FORMAT_VERSION;
use crate::avatar::{Controller, DepthRange, Rig, RigParams, VertexWeights, WeightMetric};
use crate::frames::AnimatedFrame;

/// Builds the synthetic rig: about `vertex_count` vertices (rounded to a square), `controller_count`
/// controllers, `k` controllers per vertex.
pub fn synthetic_rig(vertex_count: usize, controller_count: usize, k: usize, render_size: u32) -> Option<Rig> {
    let side = (vertex_count as f64).sqrt().round().max(2.0) as usize;
    let n = side * side;
    let h = 2.0 / (side - 1) as f32;
    let positions: Vec<Vec3> = (0..n)
        .map(|i| {
            let (x, y) = ((i % side) as f32 * h - 1.0, (i / side) as f32 * h - 1.0);
            Vec3::new(x, y, -0.3 * (x * x + y * y))
        })
        .collect();
    let camera = Camera::frame_face(&Aabb::from_points(&positions), Vec3::Z, render_size, render_size, &FaceFraming::default()).ok()?;
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for p in &positions {
        let d = camera.project(*p)?.view_depth;
        lo = lo.min(d);
        hi = hi.max(d);
    }
    let margin = 0.1 * (hi - lo);
    let depth_range = DepthRange { near: lo - margin, far: hi + margin };
    // Controllers on a ⌈√C⌉² sub-grid, the first C of it.
    let sub = (controller_count as f64).sqrt().ceil().max(1.0) as usize;
    let controllers: Vec<Controller> = (0..controller_count.min(sub * sub))
        .map(|c| {
            let (gx, gy) = (c % sub, c / sub);
            let v = ((gy * (side - 1)) / sub.max(2).saturating_sub(1).max(1)).min(side - 1) * side
                + ((gx * (side - 1)) / sub.max(2).saturating_sub(1).max(1)).min(side - 1);
            let p = positions[v];
            let pixel = camera.project(p).map(|q| q.pixel).unwrap_or(Vec2::ZERO);
            Controller { landmark: c as u32, vertex: v as u32, rest_position: p, source_pixel: pixel.to_array() }
        })
        .collect();
    let defaults = RigParams::default();
    let reg_sq = (defaults.epsilon_in_edge_lengths * h).powi(2);
    let smoothing_reg_sq = (defaults.smoothing_epsilon_in_edge_lengths * h).powi(2);
    let mut weights = VertexWeights { k, controller: vec![u32::MAX; n * k], weight: vec![0.0; n * k] };
    let mut best: Vec<(f32, u32)> = Vec::with_capacity(k + 1);
    for (v, p) in positions.iter().enumerate() {
        best.clear();
        for (c, ctl) in controllers.iter().enumerate() {
            let d2 = p.distance_squared(ctl.rest_position);
            if best.len() < k || d2 < best[best.len() - 1].0 {
                let at = best.partition_point(|&(d, _)| d <= d2);
                best.insert(at, (d2, c as u32));
                best.truncate(k);
            }
        }
        let sum: f32 = best.iter().map(|&(d2, _)| 1.0 / (d2 + reg_sq)).sum();
        for (slot, &(d2, c)) in best.iter().enumerate() {
            weights.controller[v * k + slot] = c;
            weights.weight[v * k + slot] = 1.0 / (d2 + reg_sq) / sum;
        }
    }
    // Smoothing: itself, 4 axis and 4 diagonal neighbours, and the one two steps right (10 slots).
    const OFFSETS: [(i64, i64); 10] = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1), (2, 0)];
    let ks = OFFSETS.len();
    let mut smoothing = VertexWeights { k: ks, controller: vec![u32::MAX; n * ks], weight: vec![0.0; n * ks] };
    for v in 0..n {
        let (x, y) = ((v % side) as i64, (v / side) as i64);
        let mut sum = 0.0;
        for (slot, &(dx, dy)) in OFFSETS.iter().enumerate() {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= side as i64 || ny >= side as i64 {
                continue;
            }
            let d2 = ((dx * dx + dy * dy) as f32) * h * h;
            let w = 1.0 / (d2 + smoothing_reg_sq);
            smoothing.controller[v * ks + slot] = (ny as usize * side + nx as usize) as u32;
            smoothing.weight[v * ks + slot] = w;
            sum += w;
        }
        smoothing.weight[v * ks..v * ks + ks].iter_mut().for_each(|w| *w /= sum);
    }
    Some(Rig {
        format_version: RIG_FORMAT_VERSION,
        key: format!("synthetic-{n}-{controller_count}-{k}"),
        params: RigParams { controllers_per_vertex: k, metric: WeightMetric::Euclidean, render_size, ..RigParams::default() },
        vertex_count: n,
        rest_positions: positions,
        controllers,
        weights,
        smoothing,
        fallback_vertices: Vec::new(),
        camera,
        depth_range,
    })
}

/// An animated frame with a smooth warp of a few pixels and mid-range foreground depth everywhere.
pub fn synthetic_frame(size: u32, frame_id: u64) -> AnimatedFrame {
    let mut frame = AnimatedFrame::identity(frame_id, size);
    let s = size as f32;
    for (i, f) in frame.flow_source_px.iter_mut().enumerate() {
        let (x, y) = ((i % size as usize) as f32 / s, (i / size as usize) as f32 / s);
        f[0] -= 2.0 * (6.0 * y).sin();
        f[1] -= 1.5 * (5.0 * x).cos();
        frame.depth[i] = 0.2 * (3.0 * x).sin();
    }
    frame.capture_timestamp_ns = frame_id * 33_333_333;
    frame
}

//! The depth camera: exact ray–triangle depth through the lens, and the Azure Kinect's artefacts — range
//! noise, no return at grazing angles or from dark surfaces, flying pixels invalidated at depth
//! discontinuities, the NFOV illumination hexagon, the operating range — plus an active-IR image.

use glam::{Vec2, Vec3};
use vfa_geometry::render::RenderOutput;

use super::rng::{unit, Rng};
use super::scene::{albedo, Room, Scene};
use super::view::LensView;
use crate::frame::ActorFrame;

/// The depth artefact model (defaults: NFOV unbinned).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthModel {
    /// Range noise σ = `noise_base_mm` + `noise_relative`·z.
    pub noise_base_mm: f32,
    pub noise_relative: f32,
    /// No return beyond this angle between the surface normal and the ray.
    pub max_incidence_deg: f32,
    /// Operating range (NFOV unbinned: 0.5–3.86 m).
    pub min_range_mm: f32,
    pub max_range_mm: f32,
    /// A pixel whose 8-neighbourhood spans a depth step above `edge_step_m + edge_step_relative·z` is a
    /// mixed ("flying") pixel and invalidated.
    pub edge_step_m: f32,
    pub edge_step_relative: f32,
    /// Active brightness below this (albedo·cos θ / z², z in m) gives no depth.
    pub min_signal: f32,
    /// IR16 value of a white, frontal surface at 1 m.
    pub ir_gain: f32,
}

impl Default for DepthModel {
    fn default() -> Self {
        DepthModel {
            // Fitted to the single-frame spatial noise of the real NFOV recording in shared/data (residual to the
            // 4-neighbour mean, rounding removed: 0.26 mm at 0.75 m, 0.55 at 1.25, 0.81 at 1.75, 1.18 at 2.25 —
            // about 0.05 % of z; tests/synth_realism_shared_data_models.rs measures both the same way). The
            // device's temporal noise is larger, but its depth engine filters spatially and the simulator does
            // not model that filter, so independent per-pixel noise of the filtered size is the closer match.
            noise_base_mm: 0.0,
            noise_relative: 0.0005,
            max_incidence_deg: 78.0,
            min_range_mm: 500.0,
            max_range_mm: 3860.0,
            edge_step_m: 0.025,
            edge_step_relative: 0.02,
            min_signal: 0.02,
            ir_gain: 1500.0,
        }
    }
}

/// The NFOV valid region: a hexagon with flat top and bottom beyond the image and points at the left
/// and right edges, fitted to the invalid-pixel pattern of the real recording in shared/data (row extents
/// of valid pixels: x ≈ 152..498 at the top row, 0..639 around row 290, 131..532 at the bottom row).
/// Expressed as fractions of the 640×576 image so it scales with the mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hexagon {
    pub centre_x: f32,
    pub vertex_y: f32,
    /// Half width at `vertex_y`, as a fraction of the image width.
    pub half_width: f32,
    /// How fast the half width shrinks per row away from `vertex_y` (pixels per pixel).
    pub slope: f32,
    /// Per-row jitter of the boundary, pixels.
    pub ragged_px: f32,
}

impl Default for Hexagon {
    fn default() -> Self {
        Hexagon {
            centre_x: 330.0 / 640.0,
            vertex_y: 295.0 / 576.0,
            half_width: 340.0 / 640.0,
            slope: 0.57,
            ragged_px: 2.0,
        }
    }
}

impl Hexagon {
    /// Whether pixel (u, v) of a `width`×`height` image lies inside (the jitter is fixed per device row).
    pub fn contains(&self, u: u32, v: u32, width: u32, height: u32) -> bool {
        let scale = width as f32 / 640.0;
        let half = self.half_width * width as f32
            - self.slope * (v as f32 - self.vertex_y * height as f32).abs();
        let jitter =
            self.ragged_px * scale * (2.0 * unit(&[0x0048_4558, u64::from(v)]) as f32 - 1.0);
        (u as f32 + 0.5 - self.centre_x * width as f32).abs() < half + jitter
    }
}

/// Per-camera tables and per-frame scratch of the depth pipeline.
#[derive(Debug, Clone)]
pub struct DepthPipeline {
    pub view: LensView,
    /// Nearest pinhole pixel per output pixel; `u32::MAX` = no ray or outside the hexagon.
    nearest: Vec<u32>,
    pub model: DepthModel,
    positions_depth: Vec<Vec3>,
    surface_z_m: Vec<f32>,
    valid: Vec<bool>,
}

/// One depth frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthFrame {
    pub depth_mm: Vec<u16>,
    pub ir: Vec<u16>,
}

impl DepthPipeline {
    pub fn new(view: LensView, model: DepthModel, hexagon: Hexagon) -> DepthPipeline {
        let (w, h) = (view.width, view.height);
        let nearest = view
            .rays
            .iter()
            .enumerate()
            .map(|(i, &ray)| {
                let (u, v) = (i as u32 % w, i as u32 / w);
                match view.nearest_index(ray) {
                    Some(k) if hexagon.contains(u, v, w, h) => k as u32,
                    _ => u32::MAX,
                }
            })
            .collect();
        let n = (w * h) as usize;
        DepthPipeline {
            view,
            nearest,
            model,
            positions_depth: Vec::new(),
            surface_z_m: vec![0.0; n],
            valid: vec![false; n],
        }
    }

    /// Depth and IR of one frame from the depth pinhole render of `scene`.
    pub fn measure(
        &mut self,
        render: &RenderOutput,
        scene: &Scene,
        frame: &ActorFrame,
        room: &Room,
        rng: &mut Rng,
    ) -> DepthFrame {
        let m = self.model;
        let (w, h) = (self.view.width as usize, self.view.height as usize);
        self.positions_depth.clear();
        self.positions_depth
            .extend(scene.positions.iter().map(|&p| self.view.to_camera(p)));
        let cos_max = m.max_incidence_deg.to_radians().cos();
        let mut ir = vec![0u16; w * h];
        #[allow(clippy::needless_range_loop)] // four parallel per-pixel arrays
        for i in 0..w * h {
            self.surface_z_m[i] = 0.0;
            self.valid[i] = false;
            let k = self.nearest[i];
            if k == u32::MAX {
                continue;
            }
            let k = k as usize;
            let t = render.triangle.get(k).copied().unwrap_or(u32::MAX) as usize;
            let Some(tri) = scene.triangles.get(t) else {
                continue;
            };
            let [a, b, c] = tri.map(|v| self.positions_depth[v as usize]);
            let ray = self.view.rays[i];
            let d = Vec3::new(ray[0], ray[1], 1.0);
            let n = (b - a).cross(c - a);
            let denom = n.dot(d);
            if denom.abs() <= f32::EPSILON * n.length() {
                continue;
            }
            // The ray p = z·d meets the triangle's plane n·(p − a) = 0 at z = n·a / n·d: exact, not sampled.
            let z = n.dot(a) / denom;
            if !(z.is_finite() && z > 0.0) {
                continue;
            }
            self.surface_z_m[i] = z;
            let cos = denom.abs() / (n.length() * d.length());
            let bary = Vec3::from(render.bary.get(k).copied().unwrap_or([0.0; 3]));
            let [i0, i1, i2] = tri.map(|v| v as usize);
            let uv: Vec2 = scene.uvs[i0] * bary.x + scene.uvs[i1] * bary.y + scene.uvs[i2] * bary.z;
            let reflectance =
                albedo(scene.material(t, room), uv, frame, room).dot(Vec3::new(0.3, 0.4, 0.3));
            let signal = reflectance * cos / (z * z);
            let ir_sigma = 2.0 + 0.03 * m.ir_gain * signal;
            ir[i] = (m.ir_gain * signal + ir_sigma * rng.normal_fast())
                .round()
                .clamp(0.0, 65535.0) as u16;
            self.valid[i] = cos >= cos_max && signal >= m.min_signal;
        }
        let mut depth_mm = vec![0u16; w * h];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if !self.valid[i] {
                    continue;
                }
                let z = self.surface_z_m[i];
                let step = m.edge_step_m + m.edge_step_relative * z;
                let mut flying = false;
                for (dx, dy) in [
                    (-1i32, -1i32),
                    (0, -1),
                    (1, -1),
                    (-1, 0),
                    (1, 0),
                    (-1, 1),
                    (0, 1),
                    (1, 1),
                ] {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx < 0 || ny < 0 || nx >= w as i32 || ny >= h as i32 {
                        continue;
                    }
                    let zn = self.surface_z_m[ny as usize * w + nx as usize];
                    if zn > 0.0 && (zn - z).abs() > step {
                        flying = true;
                        break;
                    }
                }
                if flying {
                    continue;
                }
                let z_mm = z * 1000.0;
                let sigma = m.noise_base_mm + m.noise_relative * z_mm;
                let noisy = (z_mm + sigma * rng.normal() as f32).round();
                if noisy >= m.min_range_mm && noisy <= m.max_range_mm {
                    depth_mm[i] = noisy as u16;
                }
            }
        }
        DepthFrame { depth_mm, ir }
    }
}

//! The depth camera: exact ray–triangle depth through the lens, and the Azure Kinect's artefacts — range
//! noise, no return at grazing angles or from dark surfaces, flying pixels invalidated at depth
//! discontinuities, the NFOV illumination hexagon, the operating range — plus an active-IR image.

use glam::{Vec2, Vec3};
use vfa_geometry::render::RenderSettings;

use super::layers::{Hit, Layers};
use super::rng::{unit, Rng};
use super::scene::{albedo, room_albedo, Material, Room, Scene};
use super::view::LensView;
use super::SensorError;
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

/// What one depth pixel's ray meets, before noise: range, incidence and active brightness.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Surface {
    /// Range along the optical axis, metres; 0 = no surface (no return, no IR).
    z_m: f32,
    /// Cosine of the angle between the surface normal and the ray.
    cos: f32,
    /// Active brightness: albedo·cos θ / z².
    signal: f32,
}

impl Surface {
    /// The ray (x, y, 1) against the plane of triangle (a, b, c) (depth camera frame), with the
    /// reflectance of the point seen; `None` where the ray is parallel to the plane or meets it behind.
    fn cast(
        ray: [f32; 2],
        [a, b, c]: [Vec3; 3],
        reflectance: impl FnOnce() -> f32,
    ) -> Option<Surface> {
        let d = Vec3::new(ray[0], ray[1], 1.0);
        let n = (b - a).cross(c - a);
        let denom = n.dot(d);
        if denom.abs() <= f32::EPSILON * n.length() {
            return None;
        }
        // The ray p = z·d meets the triangle's plane n·(p − a) = 0 at z = n·a / n·d: exact, not sampled.
        let z = n.dot(a) / denom;
        if !(z.is_finite() && z > 0.0) {
            return None;
        }
        let cos = denom.abs() / (n.length() * d.length());
        Some(Surface {
            z_m: z,
            cos,
            signal: reflectance() * cos / (z * z),
        })
    }
}

/// IR reflectance weights of the albedo's channels.
const IR_FROM_RGB: Vec3 = Vec3::new(0.3, 0.4, 0.3);

fn interpolate_uv(uvs: &[Vec2], tri: [u32; 3], bary: [f32; 3]) -> Vec2 {
    let at = |k: u32| uvs.get(k as usize).copied().unwrap_or(Vec2::ZERO);
    at(tri[0]) * bary[0] + at(tri[1]) * bary[1] + at(tri[2]) * bary[2]
}

/// `v.round()` for the non-negative values here without the libm call (`f32::round` is one on
/// baseline x86-64); negative values keep `round`.
#[inline]
pub fn round_non_negative(v: f32) -> f32 {
    if v >= 0.0 {
        (v + 0.5) as u32 as f32
    } else {
        v.round()
    }
}

/// Per-camera tables and per-frame scratch of the depth pipeline.
#[derive(Debug, Clone)]
pub struct DepthPipeline {
    pub view: LensView,
    /// The room rendered once, the actor per frame.
    pub layers: Layers,
    /// Nearest pinhole pixel per output pixel; `u32::MAX` = no ray or outside the hexagon.
    nearest: Vec<u32>,
    pub model: DepthModel,
    /// The room's surface per output pixel (the room is static), used where the actor does not cover it.
    room_surface: Vec<Surface>,
    positions_depth: Vec<Vec3>,
    surface_z_m: Vec<f32>,
    valid: Vec<bool>,
    /// The last [`Self::measure`]'s images.
    pub depth_mm: Vec<u16>,
    pub ir: Vec<u16>,
}

impl DepthPipeline {
    pub fn new(
        view: LensView,
        model: DepthModel,
        hexagon: Hexagon,
        room: &Room,
        settings: &RenderSettings,
    ) -> Result<DepthPipeline, SensorError> {
        let (w, h) = (view.width, view.height);
        let nearest: Vec<u32> = view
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
        let layers = Layers::new(room, &view.pinhole, settings)?;
        let room_depth: Vec<Vec3> = room.positions.iter().map(|&p| view.to_camera(p)).collect();
        let room_surface = nearest
            .iter()
            .zip(&view.rays)
            .map(|(&k, &ray)| {
                let Hit::Room(t, bary) = layers.hit(k as usize) else {
                    return Surface::default();
                };
                let Some(&tri) = room.triangles.get(t as usize) else {
                    return Surface::default();
                };
                let corner = |v: u32| room_depth.get(v as usize).copied().unwrap_or(Vec3::ZERO);
                let material = room
                    .materials
                    .get(t as usize)
                    .copied()
                    .unwrap_or(Material::Wall);
                Surface::cast(ray, tri.map(corner), || {
                    room_albedo(material, interpolate_uv(&room.uvs, tri, bary), room)
                        .dot(IR_FROM_RGB)
                })
                .unwrap_or_default()
            })
            .collect();
        let n = (w * h) as usize;
        Ok(DepthPipeline {
            view,
            layers,
            nearest,
            model,
            room_surface,
            positions_depth: Vec::new(),
            surface_z_m: vec![0.0; n],
            valid: vec![false; n],
            depth_mm: vec![0; n],
            ir: vec![0; n],
        })
    }

    /// Depth and IR of one frame into [`Self::depth_mm`] and [`Self::ir`], from the layers (the actor
    /// rendered by [`Layers::render_actor`] for this frame's `scene`).
    pub fn measure(&mut self, scene: &Scene, frame: &ActorFrame, room: &Room, rng: &mut Rng) {
        let m = self.model;
        let (w, h) = (self.view.width as usize, self.view.height as usize);
        self.positions_depth.clear();
        self.positions_depth.extend(
            scene
                .positions
                .iter()
                .take(scene.head_vertices)
                .map(|&p| self.view.to_camera(p)),
        );
        let cos_max = m.max_incidence_deg.to_radians().cos();
        self.ir.clear();
        self.ir.resize(w * h, 0);
        #[allow(clippy::needless_range_loop)] // parallel per-pixel arrays
        for i in 0..w * h {
            self.surface_z_m[i] = 0.0;
            self.valid[i] = false;
            let k = self.nearest[i];
            if k == u32::MAX {
                continue;
            }
            let surface = match self.layers.hit(k as usize) {
                Hit::Actor(t, bary) => {
                    let Some(&tri) = scene.triangles.get(t as usize) else {
                        continue;
                    };
                    let positions = &self.positions_depth;
                    let corner = |v: u32| positions.get(v as usize).copied().unwrap_or(Vec3::ZERO);
                    let cast = Surface::cast(self.view.rays[i], tri.map(corner), || {
                        albedo(
                            Material::Head,
                            interpolate_uv(&scene.uvs, tri, bary),
                            frame,
                            room,
                        )
                        .dot(IR_FROM_RGB)
                    });
                    let Some(surface) = cast else {
                        continue;
                    };
                    surface
                }
                Hit::Room(..) => self.room_surface[i],
                Hit::Nothing => continue,
            };
            if surface.z_m <= 0.0 {
                continue;
            }
            self.surface_z_m[i] = surface.z_m;
            let signal = surface.signal;
            let ir_sigma = 2.0 + 0.03 * m.ir_gain * signal;
            self.ir[i] = round_non_negative(
                (m.ir_gain * signal + ir_sigma * rng.normal_fast()).clamp(0.0, 65535.0),
            ) as u16;
            self.valid[i] = surface.cos >= cos_max && signal >= m.min_signal;
        }
        self.depth_mm.clear();
        self.depth_mm.resize(w * h, 0);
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
                let noisy = round_non_negative(z_mm + sigma * rng.normal() as f32);
                if noisy >= m.min_range_mm && noisy <= m.max_range_mm {
                    self.depth_mm[i] = noisy as u16;
                }
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    #[test]
    fn rounding_without_libm_matches_round() {
        for v in [
            0.0f32, 0.49, 0.5, 0.51, 1.5, 2.5, 1234.4999, 65534.6, -0.4, -0.5, -3.7,
        ] {
            assert_eq!(round_non_negative(v), v.round(), "{v}");
        }
    }

    #[test]
    fn ray_meets_the_plane_at_the_analytic_range() {
        // The plane z = 2 + 0.5·x, seen along the ray (0.2, 0.1, 1): z = 2 / (1 − 0.5·0.2) = 2.2222…
        let tri = [
            Vec3::new(0.0, -1.0, 2.0),
            Vec3::new(1.0, 0.0, 2.5),
            Vec3::new(0.0, 1.0, 2.0),
        ];
        let s = Surface::cast([0.2, 0.1], tri, || 0.5).unwrap();
        let z = 2.0 / (1.0 - 0.5 * 0.2);
        assert!((s.z_m - z).abs() < 1e-5, "{}", s.z_m);
        // cos between the normal (−0.5, 0, 1)/|·| and the ray (0.2, 0.1, 1)/|·|.
        let n = Vec3::new(-0.5, 0.0, 1.0).normalize();
        let d = Vec3::new(0.2, 0.1, 1.0).normalize();
        assert!((s.cos - n.dot(d)).abs() < 1e-5);
        assert!((s.signal - 0.5 * s.cos / (z * z)).abs() < 1e-6);
        assert!(
            Surface::cast([0.2, 0.1], tri.map(|p| -p), || 0.5).is_none(),
            "behind"
        );
    }
}

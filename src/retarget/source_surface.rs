//! The source render as geometry: the exact avatar surface point seen at any continuous pixel of the
//! rig's source view, for the "old" end of a tracked translation.
//!
//! Why not the source render's depth, sampled bilinearly (`lift.rs`)? The surface is piecewise planar
//! and controllers sit on mesh vertices, where it has a kink: bilinear depth there is off by a fraction
//! of a pixel's depth slope that depends on where the vertex falls between pixel centres (measured on
//! Suzanne at 256²: median 0.004 avatar units at vertex pixels, against 1e-6 for the renderer's own
//! depth). The animated end carries the same kind of bias, and the two only cancel while the surface
//! keeps its sub-pixel phase. Here the old point is the ray's intersection with the triangle the render
//! saw there, so it has no interpolation error at all.

use glam::{Vec2, Vec3};
use vfa_geometry::render::{RenderOutput, BACKGROUND};
use vfa_geometry::AvatarMesh;

use super::lift::{Lifter, BACKGROUND_DEPTH_MAX};
use crate::avatar::{DepthRange, Rig};
use crate::frames::AnimatedFrame;

/// The pixels [`SourceSurface::point_at`] looks at, the centre first.
const NEIGHBOURHOOD: [(i64, i64); 9] = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)];

/// Per pixel of the source render, the triangle it saw, and the triangles in the avatar frame.
#[derive(Debug, Clone)]
pub struct SourceSurface {
    size: u32,
    triangle: Vec<u32>,
    triangles: Vec<Triangle>,
    lifter: Lifter,
}

/// A triangle as its corner a, edges e₁ = b − a and e₂ = c − a, normal n = e₁ × e₂ and 1/|n|²: what a
/// ray hit and its barycentrics need, computed once.
#[derive(Debug, Clone, Copy)]
struct Triangle {
    a: Vec3,
    e1: Vec3,
    e2: Vec3,
    normal: Vec3,
    inv_area2: f32,
    /// 1/|n| (0 for a degenerate triangle).
    inv_normal_length: f32,
}

impl Triangle {
    fn new([a, b, c]: [Vec3; 3]) -> Triangle {
        let (e1, e2) = (b - a, c - a);
        let normal = e1.cross(e2);
        let area2 = normal.length_squared();
        let (inv_area2, inv_normal_length) = if area2 > 0.0 { (1.0 / area2, 1.0 / area2.sqrt()) } else { (0.0, 0.0) };
        Triangle { a, e1, e2, normal, inv_area2, inv_normal_length }
    }

    /// The ray's hit on the triangle's plane and how far outside the triangle it is (the most negative
    /// barycentric, 0 inside). `direction` must be a unit vector. `None` for a ray parallel to the plane
    /// or a degenerate triangle.
    fn intersect(&self, origin: Vec3, direction: Vec3) -> Option<(f32, Vec3)> {
        let along = self.normal.dot(direction);
        if self.inv_area2 == 0.0 || along.abs() * self.inv_normal_length <= 1e-6 {
            return None;
        }
        let p = origin + (self.normal.dot(self.a - origin) / along) * direction;
        let d = p - self.a;
        let beta = d.cross(self.e2).dot(self.normal) * self.inv_area2;
        let gamma = self.e1.cross(d).dot(self.normal) * self.inv_area2;
        let alpha = 1.0 - beta - gamma;
        Some(((-alpha).max(-beta).max(-gamma).max(0.0), p))
    }
}

impl SourceSurface {
    /// `None` when `render` is not the rig camera's square size or its triangle ids do not index
    /// `avatar`'s render triangles (a render of another mesh).
    pub fn new(avatar: &AvatarMesh, rig: &Rig, render: &RenderOutput) -> Option<SourceSurface> {
        let size = render.width;
        if size != render.height || size != rig.camera.width || size != rig.camera.height || render.triangle.len() != (size * size) as usize {
            return None;
        }
        let corner = |i: u32| avatar.render_positions.get(i as usize).copied();
        let triangles: Option<Vec<Triangle>> =
            avatar.render_triangles.iter().map(|t| Some(Triangle::new([corner(t[0])?, corner(t[1])?, corner(t[2])?]))).collect();
        let triangles = triangles?;
        if render.triangle.iter().any(|&t| t != BACKGROUND && t as usize >= triangles.len()) {
            return None;
        }
        Some(SourceSurface { size, triangle: render.triangle.clone(), triangles, lifter: Lifter::new(&rig.camera, size) })
    }

    /// The surface point at image pixel `s`: the ray through `s` met with the triangle of the pixel that
    /// contains `s`, or, where `s` lies within a pixel of a triangle edge, with whichever triangle among
    /// the 3×3 pixels around it contains the hit (the least outside it when none does). `None` on
    /// background.
    pub fn point_at(&self, s: Vec2) -> Option<Vec3> {
        let n = self.size as i64;
        let (cx, cy) = (s.x.floor() as i64, s.y.floor() as i64);
        // The pixel's ray from its near to its far point, which holds for any projection P.
        let origin = self.lifter.at_ndc_depth(s, -1.0);
        let direction = (self.lifter.at_ndc_depth(s, 1.0) - origin).normalize_or_zero();
        let mut best: Option<(f32, Vec3)> = None;
        let mut tried = [BACKGROUND; 9];
        // The centre pixel first: its triangle usually contains s, and then no other is tried.
        for (i, (dx, dy)) in NEIGHBOURHOOD.into_iter().enumerate() {
            let (x, y) = (cx + dx, cy + dy);
            if x < 0 || y < 0 || x >= n || y >= n {
                continue;
            }
            let t = self.triangle[(y * n + x) as usize];
            // Neighbouring pixels mostly saw the same triangle: test each one once.
            if t == BACKGROUND || tried[..i].contains(&t) {
                continue;
            }
            tried[i] = t;
            let Some((outside, p)) = self.triangles[t as usize].intersect(origin, direction) else { continue };
            if best.is_none_or(|(b, _)| outside < b) {
                best = Some((outside, p));
            }
            if outside == 0.0 {
                break;
            }
        }
        best.map(|(_, p)| p)
    }

    /// The 3-D translation at frame pixel `p` of the animated frame: at each pixel centre q of the 3×3
    /// pixels around the one containing `p`, the point the frame shows (q unprojected with its predicted
    /// depth) minus the source point its flow Φ(q) names ([`SourceSurface::point_at`]); no depth is
    /// interpolated, so creases and vertices carry no sampling bias. Those translations are interpolated
    /// bilinearly at `p` over the four centres around it, leaving out any farther than `tolerance`
    /// (avatar units) from the block's component-wise median: a pixel across an occlusion edge, or one
    /// showing surface that was hidden in the source view (Φ then names the occluder), moves with another
    /// part of the face. With every inner centre left out, the median. `None` when no centre of the block
    /// has both ends.
    pub fn translation_at(&self, frame: &AnimatedFrame, lifter: &Lifter, range: &DepthRange, p: Vec2, tolerance: f32) -> Option<Vec3> {
        let size = frame.size as i64;
        if frame.depth.len() != (size * size) as usize || frame.flow_source_px.len() != frame.depth.len() {
            return None;
        }
        let scale = lifter.image_from_frame;
        let at = |x: i64, y: i64| -> Option<Vec3> {
            if x < 0 || y < 0 || x >= size || y >= size {
                return None;
            }
            let i = (y * size + x) as usize;
            let d = frame.depth[i];
            if d <= BACKGROUND_DEPTH_MAX {
                return None;
            }
            let shown = lifter.unproject(Vec2::new(x as f32 + 0.5, y as f32 + 0.5) * scale, range.view_from_normalized(d));
            Some(shown - self.point_at(Vec2::from(frame.flow_source_px[i]) * scale)?)
        };
        let u = p - Vec2::splat(0.5);
        let (x0, y0) = (u.x.floor() as i64, u.y.floor() as i64);
        let (fx, fy) = (u.x - x0 as f32, u.y - y0 as f32);
        // The 3×3 pixels around the one containing p; the four centres around p are among them.
        let (cx, cy) = (p.x.floor() as i64, p.y.floor() as i64);
        let (mut block, mut valid, mut count) = ([None; 9], [Vec3::ZERO; 9], 0);
        for j in 0..3 {
            for i in 0..3 {
                block[j * 3 + i] = at(cx - 1 + i as i64, cy - 1 + j as i64);
                if let Some(t) = block[j * 3 + i] {
                    valid[count] = t;
                    count += 1;
                }
            }
        }
        if count == 0 {
            return None;
        }
        let median = component_median(&mut valid[..count]);
        let slot = |x: i64, y: i64| ((y - cy + 1) * 3 + (x - cx + 1)) as usize;
        let inner = [
            (slot(x0, y0), (1.0 - fx) * (1.0 - fy)),
            (slot(x0 + 1, y0), fx * (1.0 - fy)),
            (slot(x0, y0 + 1), (1.0 - fx) * fy),
            (slot(x0 + 1, y0 + 1), fx * fy),
        ];
        let (mut sum, mut weight) = (Vec3::ZERO, 0.0);
        for (slot, w) in inner {
            if let Some(t) = block[slot].filter(|t| t.distance(median) <= tolerance) {
                sum += w * t;
                weight += w;
            }
        }
        Some(if weight > 0.0 { sum / weight } else { median })
    }
}

/// Per-component median (upper median for an even count) of a non-empty set; reorders `values`.
fn component_median(values: &mut [Vec3]) -> Vec3 {
    let mid = values.len() / 2;
    let mut out = Vec3::ZERO;
    for axis in 0..3 {
        values.select_nth_unstable_by(mid, |a, b| a[axis].total_cmp(&b[axis]));
        out[axis] = values[mid][axis];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfa_geometry::render::{render, RenderMesh, RenderSettings};

    use crate::avatar::{bake_rig, ControllerSet, RigParams};

    fn bumpy_grid() -> AvatarMesh {
        let side = 12;
        let positions: Vec<Vec3> = (0..side * side)
            .map(|i| {
                let (x, y) = ((i % side) as f32 / (side - 1) as f32 - 0.5, (i / side) as f32 / (side - 1) as f32 - 0.5);
                Vec3::new(x, y, 0.1 * (6.0 * x).sin() * (5.0 * y).cos())
            })
            .collect();
        let mut triangles = Vec::new();
        for y in 0..side - 1 {
            for x in 0..side - 1 {
                let i = (y * side + x) as u32;
                triangles.push([i, i + 1, i + side as u32 + 1]);
                triangles.push([i, i + side as u32 + 1, i + side as u32]);
            }
        }
        AvatarMesh::from_render_data(positions, vec![], vec![], vec![], triangles, &vfa_geometry::WeldOptions::default()).unwrap()
    }

    #[test]
    fn points_lie_on_the_surface_and_vertices_come_back_exactly() {
        let avatar = bumpy_grid();
        let set = ControllerSet::identity(avatar.source.vertex_count());
        let rig = bake_rig(&avatar, &set, &RigParams { render_size: 64, ..RigParams::default() }, &|_, _| {}).unwrap();
        let out = render(&RenderMesh::from_avatar(&avatar), &rig.camera, &RenderSettings::default()).unwrap();
        let surface = SourceSurface::new(&avatar, &rig, &out).unwrap();
        let mut checked = 0;
        for &p in &avatar.source.positions {
            let pixel = rig.camera.project(p).unwrap().pixel;
            if let Some(q) = surface.point_at(pixel) {
                // A vertex, wherever it falls between pixel centres, comes back as itself.
                assert!((q - p).length() < 1e-4, "{q} vs {p}");
                checked += 1;
            }
        }
        assert!(checked > avatar.source.vertex_count() / 2, "{checked}");
        // Background and a render of another size are refused, not guessed.
        assert!(surface.point_at(Vec2::new(0.5, 0.5)).is_none());
        let mut small = out.clone();
        small.width = 32;
        assert!(SourceSurface::new(&avatar, &rig, &small).is_none());
    }

    #[test]
    fn translations_are_exact_for_a_shift_and_survive_an_outlier_pixel() {
        use crate::retarget::oracle::{render_pose, true_frame};
        let avatar = bumpy_grid();
        let set = ControllerSet::identity(avatar.source.vertex_count());
        let rig = bake_rig(&avatar, &set, &RigParams { render_size: 64, ..RigParams::default() }, &|_, _| {}).unwrap();
        let rest = render_pose(&avatar, &rig, &avatar.source.positions).unwrap();
        let surface = SourceSurface::new(&avatar, &rig, &rest).unwrap();
        let lifter = Lifter::new(&rig.camera, 64);
        let tolerance = 0.05;
        let shift = Vec3::new(0.02, -0.01, 0.015);
        let moved: Vec<Vec3> = avatar.source.positions.iter().map(|&p| p + shift).collect();
        let mut frame = true_frame(&avatar, &rig, &render_pose(&avatar, &rig, &moved).unwrap(), 1);
        // Controllers well inside the sheet (the border's blocks reach the background).
        let inner: Vec<_> = rig.controllers.iter().filter(|c| c.rest_position.x.abs() < 0.35 && c.rest_position.y.abs() < 0.35).collect();
        assert!(inner.len() > 20);
        for c in &inner {
            let p = rig.camera.project(c.rest_position + shift).unwrap().pixel;
            let t = surface.translation_at(&frame, &lifter, &rig.depth_range, p, tolerance).unwrap();
            assert!((t - shift).length() < 2e-3, "controller {}: {t} vs {shift}", c.vertex);
        }
        // One pixel that shows another surface half the depth range away (an occluder, or what it hid):
        // left out against the block's median.
        let c = inner[inner.len() / 2];
        let p = rig.camera.project(c.rest_position + shift).unwrap().pixel;
        let corner = (p - Vec2::splat(0.5)).floor();
        let d = &mut frame.depth[corner.y as usize * 64 + corner.x as usize];
        *d = if *d < 0.0 { *d + 1.0 } else { *d - 1.0 };
        let t = surface.translation_at(&frame, &lifter, &rig.depth_range, p, tolerance).unwrap();
        assert!((t - shift).length() < 2e-3, "with an outlier: {t} vs {shift}");
        // Background all round: no translation.
        assert!(surface.translation_at(&frame, &lifter, &rig.depth_range, Vec2::new(1.0, 1.0), tolerance).is_none());
    }
}

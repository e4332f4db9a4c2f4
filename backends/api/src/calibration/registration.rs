//! Depth → colour registration and point clouds, the way libk4a's CPU path does it (azure-kinect.md §6.5,
//! `rgbz.c`): a per-pixel ray table of the depth camera is built once; each frame, every depth pixel
//! becomes a 3D point (ray × depth), moves into the colour frame and is projected; each 2×2 block of depth
//! pixels is drawn as two triangles into the colour image with a z-buffer so the nearest surface wins.
//!
//! The per-frame path is tuned for the face front-end's budget (≈1.5× faster than the original, kept as
//! `reference`): a whole row of depth pixels is projected at once with a branch-free f32 lens model the
//! compiler vectorises (the f64 `Projector` differs from it by < 1e-3 px on the real calibration, see
//! the tests), and a quad whose triangles cover at most 2×2 colour pixel centres (the usual case at 720p)
//! is rasterised over that fixed window without per-pixel branches. The triangle arithmetic (bounding
//! boxes, edge functions, tolerances, z interpolation and rounding) is the original's operation for
//! operation, so for the same vertices the output is identical.

mod reference;

use std::sync::{Mutex, TryLockError};

use super::camera::Projector;
use super::types::{CalibrationError, DistortionModel, Extrinsics, Intrinsics};
use super::{Calibration, CameraId};

/// libk4a's depth-discontinuity rule: a quad whose depth spread exceeds this fraction of its nearest depth
/// is a jump between surfaces (sin 0.234° / cos 85°), not a slanted surface, and is not drawn.
const SKIP_INTERPOLATION_RATIO: f32 = 0.046_934_42;
/// A quad whose projection spans more colour pixels than this is folded or degenerate (a 2×2 depth block
/// covers a few colour pixels in every Azure Kinect mode); skipping it bounds the per-quad cost.
const MAX_TRIANGLE_SPAN_PX: f32 = 256.0;
/// Barycentric slack so a pixel centre exactly on a shared edge or vertex is not lost to rounding in both
/// triangles (drawing it twice is harmless: the z-test keeps the nearer value).
const EDGE_TOLERANCE: f32 = 1e-4;
/// Ray tables larger than this are refused rather than allocated (64 Mpx ≈ 512 MB of rays).
const MAX_TABLE_PIXELS: u64 = 1 << 26;
/// A registered pixel with no depth yet, in the "depth − 1" encoding the z-test works in: 0 (no depth)
/// wraps to the largest value, so "keep the nearer" is a plain `min` with no special case for empty.
const NO_DEPTH_MINUS_1: u16 = u16::MAX;

/// Per-pixel normalised rays (x/z, y/z) of one camera, row-major; invalid pixels are `[NaN, NaN]`.
#[derive(Debug, Clone, PartialEq)]
pub struct RayTable {
    pub width: u32,
    pub height: u32,
    pub rays: Vec<[f32; 2]>,
}

impl RayTable {
    /// Unproject every pixel centre once (the iterative solve is the expensive part of unprojection).
    pub fn new(intrinsics: &Intrinsics) -> Result<RayTable, CalibrationError> {
        let (width, height) = (intrinsics.width, intrinsics.height);
        let pixels = u64::from(width) * u64::from(height);
        if pixels == 0 || pixels > MAX_TABLE_PIXELS || !intrinsics.can_project() {
            return Err(CalibrationError::Unsupported(format!(
                "no ray table for a {width}×{height} {:?} camera (fx {}, fy {})",
                intrinsics.model, intrinsics.fx, intrinsics.fy
            )));
        }
        let mut rays = Vec::with_capacity(pixels as usize);
        for v in 0..height {
            for u in 0..width {
                rays.push(intrinsics.unproject_to_ray([u as f32, v as f32]).unwrap_or([f32::NAN; 2]));
            }
        }
        Ok(RayTable { width, height, rays })
    }

    /// The 3D point (mm) of pixel `index` at `depth_mm`, or `None` when the depth is 0 or the ray invalid.
    #[inline]
    fn point(&self, index: usize, depth_mm: u16) -> Option<[f32; 3]> {
        let ray = self.rays.get(index)?;
        if depth_mm == 0 || ray[0].is_nan() {
            return None;
        }
        let z = f32::from(depth_mm);
        Some([ray[0] * z, ray[1] * z, z])
    }

    fn check_len(&self, what: &'static str, got: usize) -> Result<(), CalibrationError> {
        if got == self.rays.len() {
            Ok(())
        } else {
            Err(CalibrationError::ImageSize {
                what,
                expected: self.rays.len(),
                got,
                width: self.width,
                height: self.height,
            })
        }
    }
}

/// The colour lens in f32 for the per-row projection (same formulas as `camera.rs`'s f64 `Lens`).
#[derive(Debug, Clone, Copy)]
struct LensF32 {
    cx: f32,
    cy: f32,
    fx: f32,
    fy: f32,
    k: [f32; 6],
    codx: f32,
    cody: f32,
    p1: f32,
    p2: f32,
    metric_radius_sq: f32,
    /// Brown–Conrady doubles the xp·yp tangential terms that Rational6KT takes once.
    cross: f32,
}

impl LensF32 {
    fn new(i: &Intrinsics) -> LensF32 {
        LensF32 {
            cx: i.cx,
            cy: i.cy,
            fx: i.fx,
            fy: i.fy,
            k: [i.k1, i.k2, i.k3, i.k4, i.k5, i.k6],
            codx: i.codx,
            cody: i.cody,
            p1: i.p1,
            p2: i.p2,
            metric_radius_sq: i.metric_radius * i.metric_radius,
            cross: if i.model == DistortionModel::Rational6KT { 1.0 } else { 2.0 },
        }
    }
}

/// Two rows (previous, current) of projected depth pixels, structure-of-arrays so the projection loop
/// vectorises; `z_mm` 0 marks a pixel that did not project (a valid one is always in front, z > 0).
#[derive(Debug, Default)]
struct RowScratch {
    u: Vec<f32>,
    v: Vec<f32>,
    z_mm: Vec<f32>,
}

/// One projected depth pixel: colour pixel (u, v) and colour-frame z.
#[derive(Debug, Clone, Copy)]
struct Corner {
    u: f32,
    v: f32,
    z_mm: f32,
}

/// A triangle that survived the original per-triangle rejections, with its pixel-centre box.
#[derive(Debug, Clone, Copy)]
struct Setup {
    a: Corner,
    b: Corner,
    c: Corner,
    inv_area: f32,
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
}

/// Registers depth images into the colour camera and makes point clouds, for one calibration.
pub struct DepthToColor {
    rays: RayTable,
    color: Intrinsics,
    /// `color`'s lens prepared once, f64 (the reference path and the tests).
    color_projector: Projector,
    /// `color`'s lens prepared once, f32 (the per-frame path).
    color_lens: LensF32,
    color_from_depth: Extrinsics,
    /// Two rows of vertices, reused across frames so steady-state registration does not allocate.
    scratch: Mutex<RowScratch>,
}

impl std::fmt::Debug for DepthToColor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DepthToColor")
            .field("depth_size", &(self.rays.width, self.rays.height))
            .field("color_size", &(self.color.width, self.color.height))
            .field("color_from_depth", &self.color_from_depth)
            .finish_non_exhaustive()
    }
}

impl DepthToColor {
    /// Build the depth ray table. Fails when either camera cannot project (e.g. its mode is OFF).
    pub fn new(calibration: &Calibration) -> Result<DepthToColor, CalibrationError> {
        let color = calibration.color.intrinsics;
        if color.width == 0 || color.height == 0 || !color.can_project() {
            return Err(CalibrationError::Unsupported(format!(
                "cannot register into a {}×{} colour camera",
                color.width, color.height
            )));
        }
        let rays = RayTable::new(&calibration.depth.intrinsics)?;
        Ok(DepthToColor {
            rays,
            color,
            color_projector: Projector::new(&color),
            color_lens: LensF32::new(&color),
            color_from_depth: calibration.extrinsics(CameraId::Depth, CameraId::Color),
            scratch: Mutex::new(RowScratch::default()),
        })
    }

    /// The depth camera's ray table.
    pub fn rays(&self) -> &RayTable {
        &self.rays
    }

    /// (width, height) of the registered image.
    pub fn color_size(&self) -> (u32, u32) {
        (self.color.width, self.color.height)
    }

    /// (width, height) the depth images must have.
    pub fn depth_size(&self) -> (u32, u32) {
        (self.rays.width, self.rays.height)
    }

    /// `depth_mm` (depth-camera size, row-major, 0 = invalid) as a colour-sized image of colour-frame z in
    /// mm (0 where no depth landed).
    pub fn register(&self, depth_mm: &[u16]) -> Result<Vec<u16>, CalibrationError> {
        let mut out = Vec::new();
        self.register_into(depth_mm, &mut out)?;
        Ok(out)
    }

    /// Like [`DepthToColor::register`], into `out` (resized to colour width × height; no allocation once
    /// it has that capacity).
    pub fn register_into(&self, depth_mm: &[u16], out: &mut Vec<u16>) -> Result<(), CalibrationError> {
        self.rays.check_len("depth image", depth_mm.len())?;
        let (cw, ch) = (self.color.width as usize, self.color.height as usize);
        out.clear();
        out.resize(cw * ch, 0);
        match self.scratch.try_lock() {
            Ok(mut rows) => self.rasterise(depth_mm, out, &mut rows),
            Err(TryLockError::Poisoned(poisoned)) => self.rasterise(depth_mm, out, &mut poisoned.into_inner()),
            // Another thread is registering with this instance; use a private buffer rather than wait.
            Err(TryLockError::WouldBlock) => self.rasterise(depth_mm, out, &mut RowScratch::default()),
        }
        Ok(())
    }

    /// The original (pre-optimisation) registration, for the agreement tests and the benchmark's
    /// before/after figure. Not part of the API: it is slower and may go away.
    #[doc(hidden)]
    pub fn register_reference(&self, depth_mm: &[u16], out: &mut Vec<u16>) -> Result<(), CalibrationError> {
        self.rays.check_len("depth image", depth_mm.len())?;
        out.clear();
        out.resize(self.color.width as usize * self.color.height as usize, 0);
        reference::rasterise(self, depth_mm, out);
        Ok(())
    }

    /// Depth-frame points (mm), one per depth pixel; pixels with depth 0 or no valid ray are `[0, 0, 0]`
    /// (z = 0 marks them, as in libk4a's point clouds).
    pub fn point_cloud(&self, depth_mm: &[u16]) -> Result<Vec<[f32; 3]>, CalibrationError> {
        let mut out = Vec::new();
        self.point_cloud_into(depth_mm, &mut out)?;
        Ok(out)
    }

    /// Like [`DepthToColor::point_cloud`], into `out`.
    pub fn point_cloud_into(&self, depth_mm: &[u16], out: &mut Vec<[f32; 3]>) -> Result<(), CalibrationError> {
        self.rays.check_len("depth image", depth_mm.len())?;
        out.clear();
        out.extend(depth_mm.iter().enumerate().map(|(i, &d)| self.rays.point(i, d).unwrap_or([0.0; 3])));
        Ok(())
    }

    /// Walk the depth image a row at a time: project the row, then draw the quads between it and the
    /// previous one.
    fn rasterise(&self, depth_mm: &[u16], out: &mut [u16], scratch: &mut RowScratch) {
        let width = self.rays.width as usize;
        for buffer in [&mut scratch.u, &mut scratch.v, &mut scratch.z_mm] {
            buffer.clear();
            buffer.resize(2 * width, 0.0);
        }
        let (mut prev_u, mut cur_u) = scratch.u.split_at_mut(width);
        let (mut prev_v, mut cur_v) = scratch.v.split_at_mut(width);
        let (mut prev_z, mut cur_z) = scratch.z_mm.split_at_mut(width);
        let mut rows = self.rays.rays.chunks_exact(width).zip(depth_mm.chunks_exact(width));
        let Some((rays, depth)) = rows.next() else { return };
        self.project_row(rays, depth, prev_u, prev_v, prev_z);
        for (rays, depth) in rows {
            self.project_row(rays, depth, cur_u, cur_v, cur_z);
            self.draw_row([&*prev_u, &*prev_v, &*prev_z], [&*cur_u, &*cur_v, &*cur_z], out);
            std::mem::swap(&mut prev_u, &mut cur_u);
            std::mem::swap(&mut prev_v, &mut cur_v);
            std::mem::swap(&mut prev_z, &mut cur_z);
        }
    }

    /// Project one row of depth pixels into the colour image. Branch-free so it vectorises: every pixel
    /// is computed and the invalid ones (depth 0, no ray, behind the camera, outside the metric radius,
    /// non-finite) get z 0. The colour-frame point is the reference's f32 arithmetic exactly (ray × depth,
    /// then R·p + t); only the lens model is f32 here where the reference uses f64.
    #[inline(never)]
    fn project_row(&self, rays: &[[f32; 2]], depth: &[u16], us: &mut [f32], vs: &mut [f32], zs: &mut [f32]) {
        let r = self.color_from_depth.rotation;
        let t = self.color_from_depth.translation_mm;
        let l = self.color_lens;
        let pixels = rays.iter().zip(depth).zip(us.iter_mut().zip(vs.iter_mut()).zip(zs.iter_mut()));
        for ((ray, &depth_mm), ((u_out, v_out), z_out)) in pixels {
            let d = f32::from(depth_mm);
            let p = [ray[0] * d, ray[1] * d, d];
            let x = r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + t[0];
            let y = r[3] * p[0] + r[4] * p[1] + r[5] * p[2] + t[1];
            let z = r[6] * p[0] + r[7] * p[1] + r[8] * p[2] + t[2];
            let inv_z = 1.0 / z;
            let xp = x * inv_z - l.codx;
            let yp = y * inv_z - l.cody;
            let (xp2, yp2, xyp) = (xp * xp, yp * yp, xp * yp);
            let rs = xp2 + yp2;
            let (rss, rsc) = (rs * rs, rs * rs * rs);
            let num = 1.0 + l.k[0] * rs + l.k[1] * rss + l.k[2] * rsc;
            let den = 1.0 + l.k[3] * rs + l.k[4] * rss + l.k[5] * rsc;
            // A zero denominator would mean a pole; libk4a then ignores the denominator.
            let radial = num / if den != 0.0 { den } else { 1.0 };
            let xd = xp * radial + (rs + 2.0 * xp2) * l.p2 + l.cross * xyp * l.p1;
            let yd = yp * radial + (rs + 2.0 * yp2) * l.p1 + l.cross * xyp * l.p2;
            let u = (xd + l.codx) * l.fx + l.cx;
            let v = (yd + l.cody) * l.fy + l.cy;
            // `&` rather than `&&`: no branches, and NaN (no ray) fails every comparison.
            let valid = (depth_mm != 0) & (z > 0.0) & (rs <= l.metric_radius_sq) & (u.abs() < f32::INFINITY) & (v.abs() < f32::INFINITY);
            *u_out = u;
            *v_out = v;
            *z_out = if valid { z } else { 0.0 };
        }
    }

    /// Draw the quads between two projected rows. Corners in the order top-left, top-right, bottom-right,
    /// bottom-left. All four valid: two triangles split along TL–BR; one invalid: the triangle of the other
    /// three; more: nothing. A depth jump across the quad (libk4a's rule) draws nothing.
    #[inline(never)]
    fn draw_row(&self, prev: [&[f32]; 3], cur: [&[f32]; 3], out: &mut [u16]) {
        let [pu, pv, pz] = prev;
        let [cu, cv, cz] = cur;
        let width = pz.len().min(pu.len()).min(pv.len()).min(cz.len()).min(cu.len()).min(cv.len());
        let (pu, pv, pz, cu, cv, cz) = (&pu[..width], &pv[..width], &pz[..width], &cu[..width], &cv[..width], &cz[..width]);
        for x in 1..width {
            let valid = [pz[x - 1] > 0.0, pz[x] > 0.0, cz[x] > 0.0, cz[x - 1] > 0.0];
            let valid_count = valid.iter().filter(|&&ok| ok).count();
            if valid_count < 3 {
                continue;
            }
            let corners = [
                Corner { u: pu[x - 1], v: pv[x - 1], z_mm: pz[x - 1] },
                Corner { u: pu[x], v: pv[x], z_mm: pz[x] },
                Corner { u: cu[x], v: cv[x], z_mm: cz[x] },
                Corner { u: cu[x - 1], v: cv[x - 1], z_mm: cz[x - 1] },
            ];
            let [tl, tr, br, bl] = corners;
            let triangles = if valid_count == 4 {
                [[tl, tr, br], [tl, br, bl]]
            } else {
                let mut three = [tl; 3];
                let mut n = 0;
                for (c, ok) in corners.iter().zip(valid) {
                    if ok {
                        three[n.min(2)] = *c;
                        n += 1;
                    }
                }
                [three, three]
            };
            let used = if valid_count == 4 { &corners[..] } else { &triangles[0][..] };
            let (mut z_min, mut z_max) = (f32::MAX, f32::MIN);
            let (mut u_min, mut u_max, mut v_min, mut v_max) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
            for c in used {
                (z_min, z_max) = (z_min.min(c.z_mm), z_max.max(c.z_mm));
                (u_min, u_max) = (u_min.min(c.u), u_max.max(c.u));
                (v_min, v_max) = (v_min.min(c.v), v_max.max(c.v));
            }
            if z_max - z_min > SKIP_INTERPOLATION_RATIO * z_min {
                continue;
            }
            // The union of the triangles' pixel-centre boxes (each triangle is still held to its own box).
            let (x0, x1) = pixel_span(u_min - EDGE_TOLERANCE, u_max + EDGE_TOLERANCE, self.color.width);
            let (y0, y1) = pixel_span(v_min - EDGE_TOLERANCE, v_max + EDGE_TOLERANCE, self.color.height);
            if x0 >= x1 || y0 >= y1 {
                continue;
            }
            let count = if valid_count == 4 { 2 } else { 1 };
            if x1 - x0 > 2 || y1 - y0 > 2 {
                for triangle in &triangles[..count] {
                    if let Some(setup) = self.setup_triangle(*triangle) {
                        draw_triangle_box(&setup, self.color.width as usize, out);
                    }
                }
                continue;
            }
            self.draw_window(&triangles, count, [x0, x1, y0, y1], out);
        }
    }

    /// Rasterise `triangles[..count]` inside the ≤ 2×2 window of pixel centres `[x0, x1, y0, y1]` (the
    /// union of their boxes): each triangle runs the original per-pixel test on the window's 4 centres as
    /// 4 independent lanes, written as array loops the compiler turns into SIMD without branches. The
    /// nearest depth is kept as the unrounded `z + 0.5`: rounding is monotone, so the minimum of rounded
    /// values is the rounded minimum, and one conversion per pixel replaces one per lane.
    #[inline(always)]
    fn draw_window(&self, triangles: &[[Corner; 3]; 2], count: usize, [x0, x1, y0, y1]: [usize; 4], out: &mut [u16]) {
        let (fx, fy) = (x0 as f32, y0 as f32);
        let px = [fx, fx + 1.0, fx, fx + 1.0];
        let py = [fy, fy, fy + 1.0, fy + 1.0];
        let in_window = [true, x0 + 1 < x1, y0 + 1 < y1, x0 + 1 < x1 && y0 + 1 < y1];
        let mut nearest = [f32::INFINITY; 4];
        for &[a, b, c] in &triangles[..count.min(2)] {
            let (u_min, u_max) = (a.u.min(b.u).min(c.u), a.u.max(b.u).max(c.u));
            let (v_min, v_max) = (a.v.min(b.v).min(c.v), a.v.max(b.v).max(c.v));
            let area = edge(a, b, c.u, c.v);
            // The original's per-triangle rejections: too large, degenerate.
            if u_max - u_min > MAX_TRIANGLE_SPAN_PX || v_max - v_min > MAX_TRIANGLE_SPAN_PX || area.abs() < 1e-12 {
                continue;
            }
            let inv_area = 1.0 / area;
            // The triangle's own box, as `pixel_span` would clip it (the window already lies in the image).
            let (box_u0, box_u1) = (u_min - EDGE_TOLERANCE, u_max + EDGE_TOLERANCE);
            let (box_v0, box_v1) = (v_min - EDGE_TOLERANCE, v_max + EDGE_TOLERANCE);
            for k in 0..4 {
                let in_box = (px[k] >= box_u0) & (px[k] <= box_u1) & (py[k] >= box_v0) & (py[k] <= box_v1);
                let wa = edge(b, c, px[k], py[k]) * inv_area;
                let wb = edge(c, a, px[k], py[k]) * inv_area;
                let wc = edge(a, b, px[k], py[k]) * inv_area;
                let inside = !((wa < -EDGE_TOLERANCE) | (wb < -EDGE_TOLERANCE) | (wc < -EDGE_TOLERANCE));
                let z_plus_half = wa * a.z_mm + wb * b.z_mm + wc * c.z_mm + 0.5;
                // Below 1 it rounds to 0, "no depth", which never replaces anything (NaN fails too).
                let drawn = in_window[k] & in_box & inside & (z_plus_half >= 1.0);
                nearest[k] = if drawn { nearest[k].min(z_plus_half) } else { nearest[k] };
            }
        }
        let stride = self.color.width as usize;
        for (k, &z_plus_half) in nearest.iter().enumerate() {
            // `as` saturates like the original (beyond 65535 mm stays 65535).
            let z_minus_1 = if z_plus_half < f32::INFINITY { (z_plus_half as u16).wrapping_sub(1) } else { NO_DEPTH_MINUS_1 };
            // A window column/row past the image edge wraps to another pixel (or off the end), but it
            // holds no depth and min() with "none" rewrites that pixel unchanged.
            if let Some(slot) = out.get_mut((y0 + k / 2) * stride + x0 + k % 2) {
                *slot = slot.wrapping_sub(1).min(z_minus_1).wrapping_add(1);
            }
        }
    }

    /// The original per-triangle rejections (too large, no pixel centre in the box, degenerate) and the
    /// reciprocal area, operation for operation.
    #[inline]
    fn setup_triangle(&self, [a, b, c]: [Corner; 3]) -> Option<Setup> {
        let (u_min, u_max) = (a.u.min(b.u).min(c.u), a.u.max(b.u).max(c.u));
        let (v_min, v_max) = (a.v.min(b.v).min(c.v), a.v.max(b.v).max(c.v));
        if u_max - u_min > MAX_TRIANGLE_SPAN_PX || v_max - v_min > MAX_TRIANGLE_SPAN_PX {
            return None;
        }
        // Pixel centres are at integer coordinates. The box is widened by the same slack as the edge test
        // so a vertex a hair off a pixel centre still covers it.
        let (x0, x1) = pixel_span(u_min - EDGE_TOLERANCE, u_max + EDGE_TOLERANCE, self.color.width);
        let (y0, y1) = pixel_span(v_min - EDGE_TOLERANCE, v_max + EDGE_TOLERANCE, self.color.height);
        if x0 >= x1 || y0 >= y1 {
            return None;
        }
        let area = edge(a, b, c.u, c.v);
        if area.abs() < 1e-12 {
            return None;
        }
        Some(Setup { a, b, c, inv_area: 1.0 / area, x0, x1, y0, y1 })
    }
}

/// The interpolated depth (mm, rounded; 0 for none) of triangle `s` at pixel centre (px, py), or 0 when
/// the centre is outside the triangle (barycentric weights below −[`EDGE_TOLERANCE`]).
#[inline(always)]
fn triangle_depth(s: &Setup, px: f32, py: f32) -> u16 {
    let (a, b, c) = (s.a, s.b, s.c);
    // Barycentric weights, normalised so they are all ≥ 0 inside whatever the winding.
    let wa = edge(b, c, px, py) * s.inv_area;
    let wb = edge(c, a, px, py) * s.inv_area;
    let wc = edge(a, b, px, py) * s.inv_area;
    let outside = (wa < -EDGE_TOLERANCE) | (wb < -EDGE_TOLERANCE) | (wc < -EDGE_TOLERANCE);
    let z = wa * a.z_mm + wb * b.z_mm + wc * c.z_mm;
    // `as` saturates: beyond 65535 mm stays 65535, below 0.5 mm becomes 0 (no depth).
    let z_mm = (z + 0.5) as u16;
    if outside {
        0
    } else {
        z_mm
    }
}

/// The general case: every pixel centre of the triangle's own box.
fn draw_triangle_box(s: &Setup, stride: usize, out: &mut [u16]) {
    for y in s.y0..s.y1 {
        for x in s.x0..s.x1 {
            let z_mm = triangle_depth(s, x as f32, y as f32);
            if let Some(slot) = out.get_mut(y * stride + x) {
                *slot = slot.wrapping_sub(1).min(z_mm.wrapping_sub(1)).wrapping_add(1);
            }
        }
    }
}

/// The integer coordinates in [lo, hi] ∩ [0, size), as a half-open range. Clamping first makes plain
/// truncation a floor, which avoids a libm call per triangle on baseline x86-64.
#[inline]
fn pixel_span(lo: f32, hi: f32, size: u32) -> (usize, usize) {
    let size_f = size as f32;
    if !(hi >= 0.0 && lo < size_f) {
        return (0, 0);
    }
    let lo = lo.max(0.0);
    let lo_floor = lo as u32;
    let first = if (lo_floor as f32) < lo { lo_floor + 1 } else { lo_floor };
    let end = (hi.min(size_f - 1.0) as u32) + 1;
    (first as usize, end as usize)
}

/// Twice the signed area of (p, q, (x, y)).
#[inline(always)]
fn edge(p: Corner, q: Corner, x: f32, y: f32) -> f32 {
    (q.u - p.u) * (y - p.v) - (q.v - p.v) * (x - p.u)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::test_support::real_calibration_json;
    use super::super::types::{ColorResolution, DepthMode};
    use super::*;

    fn real_calibration(depth_mode: DepthMode) -> Option<Calibration> {
        let json = real_calibration_json()?;
        Some(Calibration::from_factory_json(&json, depth_mode, ColorResolution::R720p).unwrap())
    }

    /// Where the colour camera sees depth pixel (x, y) at `depth_mm`: (colour pixel, colour-frame z).
    fn expected(cal: &Calibration, x: usize, y: usize, depth_mm: f32) -> ([f32; 2], f32) {
        let p = cal.depth.intrinsics.unproject([x as f32, y as f32], depth_mm).unwrap();
        let q = cal.extrinsics(CameraId::Depth, CameraId::Color).apply(p);
        (cal.color.intrinsics.project(q).unwrap(), q[2])
    }

    fn at(out: &[u16], cal: &Calibration, uv: [f32; 2]) -> u16 {
        let (u, v) = (uv[0].round() as usize, uv[1].round() as usize);
        out[v * cal.color.intrinsics.width as usize + u]
    }

    #[test]
    fn shared_data_all_zero_depth_gives_all_zero_output() {
        let Some(cal) = real_calibration(DepthMode::NfovUnbinned) else { return };
        let reg = DepthToColor::new(&cal).unwrap();
        let out = reg.register(&vec![0; 640 * 576]).unwrap();
        assert_eq!(out.len(), 1280 * 720);
        assert!(out.iter().all(|&d| d == 0));
        assert!(reg.point_cloud(&vec![0; 640 * 576]).unwrap().iter().all(|p| *p == [0.0; 3]));
        let err = reg.register(&[0; 10]);
        assert!(matches!(err, Err(CalibrationError::ImageSize { expected: 368_640, got: 10, .. })), "{err:?}");
    }

    #[test]
    fn shared_data_plane_lands_where_the_colour_projection_predicts() {
        let Some(cal) = real_calibration(DepthMode::NfovUnbinned) else { return };
        let reg = DepthToColor::new(&cal).unwrap();
        let depth = vec![1000_u16; 640 * 576];
        let mut out = Vec::new();
        reg.register_into(&depth, &mut out).unwrap();
        for (x, y) in [(320, 288), (200, 150), (450, 400), (100, 300), (560, 200)] {
            let (uv, z) = expected(&cal, x, y, 1000.0);
            let got = at(&out, &cal, uv);
            assert!((f32::from(got) - z).abs() <= 1.0, "depth ({x},{y}) → colour {uv:?}: {got} vs z {z}");
        }
        // Every filled colour pixel, unprojected at its registered z and moved back, lies on the plane.
        let depth_from_color = cal.extrinsics(CameraId::Color, CameraId::Depth);
        let mut filled = 0;
        for (i, &z) in out.iter().enumerate().step_by(97) {
            if z == 0 {
                continue;
            }
            filled += 1;
            let uv = [(i % 1280) as f32, (i / 1280) as f32];
            let q = cal.color.intrinsics.unproject(uv, f32::from(z)).unwrap();
            let p = depth_from_color.apply(q);
            assert!((p[2] - 1000.0).abs() < 1.5, "colour {uv:?} at {z} mm → depth-frame z {}", p[2]);
        }
        // At 1 m, NFOV (75°×65°) covers most of the 90°×59° colour view.
        assert!(filled > out.len() / 97 / 2, "{filled}");
        // The same buffer is reused without reallocating.
        let capacity = out.capacity();
        reg.register_into(&depth, &mut out).unwrap();
        assert_eq!(out.capacity(), capacity);
    }

    #[test]
    fn shared_data_near_square_occludes_far_plane() {
        let Some(cal) = real_calibration(DepthMode::NfovUnbinned) else { return };
        let reg = DepthToColor::new(&cal).unwrap();
        let (near, far) = (700_u16, 2000_u16);
        let in_square = |x: usize, y: usize| (290..350).contains(&x) && (258..318).contains(&y);
        let depth: Vec<u16> = (0..640 * 576).map(|i| if in_square(i % 640, i / 640) { near } else { far }).collect();
        let out = reg.register(&depth).unwrap();

        // Colour-image box of the square's interior.
        let interior: Vec<_> = (292..348)
            .flat_map(|x| (260..316).map(move |y| (x, y)))
            .map(|(x, y)| expected(&cal, x, y, f32::from(near)))
            .collect();
        let (u_lo, u_hi) = interior.iter().fold((f32::MAX, f32::MIN), |(l, h), (uv, _)| (l.min(uv[0]), h.max(uv[0])));
        let (v_lo, v_hi) = interior.iter().fold((f32::MAX, f32::MIN), |(l, h), (uv, _)| (l.min(uv[1]), h.max(uv[1])));
        // Parallax puts some far-plane pixels inside that box, so the z-test has work to do.
        let hidden_far = (0..640 * 576)
            .filter(|&i| !in_square(i % 640, i / 640))
            .filter(|&i| {
                let (uv, _) = expected(&cal, i % 640, i / 640, f32::from(far));
                (u_lo..=u_hi).contains(&uv[0]) && (v_lo..=v_hi).contains(&uv[1])
            })
            .count();
        assert!(hidden_far > 100, "{hidden_far}");
        for (uv, z) in interior.iter().step_by(7) {
            let got = at(&out, &cal, *uv);
            assert!((f32::from(got) - z).abs() <= 1.5, "colour {uv:?}: {got} vs near z {z}");
        }
        // The far plane is still visible away from the square.
        let (uv, z) = expected(&cal, 100, 100, f32::from(far));
        assert!((f32::from(at(&out, &cal, uv)) - z).abs() <= 1.5);
    }

    /// The recording's one NFOV-unbinned depth frame (data.md §1.1–1.2): the payload of the Matroska
    /// SimpleBlock (ID 0xA3, 3-byte size 737,284 = 4-byte block header + 640·576·2) of track 2, keyframe,
    /// relative timecode 0; big-endian u16. A byte scan suffices for this one known file.
    fn recording_depth_shared_data() -> Option<Vec<u16>> {
        let mkv = crate::testing::shared_data_bytes("k4a/pyk4a-recording/recording.mkv")?;
        const HEADER: [u8; 8] = [0xA3, 0x2B, 0x40, 0x04, 0x82, 0x00, 0x00, 0x80];
        let at = mkv.windows(HEADER.len()).position(|w| w == HEADER).unwrap() + HEADER.len();
        let depth: Vec<u16> =
            mkv[at..at + 640 * 576 * 2].chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect();
        // data.md §1.2: the byte-order anchor and the valid-pixel count.
        assert_eq!(depth[288 * 640 + 320], 1939);
        assert_eq!(depth.iter().filter(|&&d| d != 0).count(), 281_945);
        Some(depth)
    }

    #[test]
    fn shared_data_f32_projection_is_within_a_thousandth_of_a_pixel_of_f64() {
        let Some(cal) = real_calibration(DepthMode::NfovUnbinned) else { return };
        let Some(depth) = recording_depth_shared_data() else { return };
        let reg = DepthToColor::new(&cal).unwrap();
        let (w, h) = (640, 576);
        let (mut u, mut v, mut z) = (vec![0.0; w], vec![0.0; w], vec![0.0; w]);
        let (mut worst_px, mut compared, mut validity_mismatch) = (0.0_f64, 0, 0);
        for y in 0..h {
            let rows = y * w..(y + 1) * w;
            reg.project_row(&reg.rays.rays[rows.clone()], &depth[rows.clone()], &mut u, &mut v, &mut z);
            for (x, i) in rows.enumerate() {
                let f64_path = reg.rays.point(i, depth[i]).and_then(|p| {
                    let q = reg.color_from_depth.apply(p);
                    reg.color_projector.project(q).map(|uv| (uv, q[2]))
                });
                match f64_path {
                    Some((uv, zc)) if z[x] > 0.0 => {
                        assert_eq!(z[x], zc, "colour-frame z is the same f32 arithmetic");
                        let err = f64::from(u[x] - uv[0]).hypot(f64::from(v[x] - uv[1]));
                        worst_px = worst_px.max(err);
                        compared += 1;
                    }
                    None if z[x] == 0.0 => {}
                    _ => validity_mismatch += 1,
                }
            }
        }
        eprintln!("f32 vs f64 projection over {compared} real depth pixels: max {worst_px:.2e} px");
        assert_eq!(validity_mismatch, 0);
        assert!(compared > 250_000, "{compared}");
        // Measured 3.1e-4 px here (rounding of the rational polynomial in f32); 0.05 px would be visible.
        assert!(worst_px < 2e-3, "{worst_px}");
    }

    /// Compare the fast path with the reference on one depth image: (pixels valid in either, identical,
    /// largest difference where both are valid, pixels valid in only one).
    fn agreement(reg: &DepthToColor, depth: &[u16]) -> (usize, usize, u16, usize) {
        let fast = reg.register(depth).unwrap();
        let mut reference = Vec::new();
        reg.register_reference(depth, &mut reference).unwrap();
        assert_eq!(fast.len(), reference.len());
        let (mut valid, mut same, mut worst, mut one_sided) = (0, 0, 0, 0);
        for (&a, &b) in fast.iter().zip(&reference) {
            if a == 0 && b == 0 {
                continue;
            }
            valid += 1;
            if a == b {
                same += 1;
            } else if a == 0 || b == 0 {
                one_sided += 1;
            } else {
                worst = worst.max(a.abs_diff(b));
            }
        }
        (valid, same, worst, one_sided)
    }

    /// The fast path against the original on the real calibration and the real frame. The colour-frame
    /// points are bit-identical and the triangle arithmetic is the original's, so differences can only
    /// come from the f32 lens moving a vertex by < 1e-3 px: a pixel centre that close to a triangle edge
    /// (within the 1e-4 barycentric slack) can flip in or out — a 0 ↔ depth difference at a silhouette or
    /// the other surface's depth at an occlusion edge — and an interpolated z that close to a .5 boundary
    /// can round the other way (±1 mm). Bound: ≥ 99.9 % identical, and elsewhere ±1 mm on a surface; the
    /// few one-sided pixels (≤ 0.05 %) are the flipped edge centres.
    #[test]
    fn shared_data_fast_registration_agrees_with_the_reference() {
        let Some(cal) = real_calibration(DepthMode::NfovUnbinned) else { return };
        let Some(depth) = recording_depth_shared_data() else { return };
        let reg = DepthToColor::new(&cal).unwrap();
        let (valid, same, worst, one_sided) = agreement(&reg, &depth);
        eprintln!("real frame: {valid} registered pixels, {same} identical, {one_sided} one-sided, worst both-valid Δ {worst} mm");
        assert!(valid > 400_000, "{valid}");
        assert!(same as f64 >= 0.999 * valid as f64, "{same} of {valid}");
        assert!(one_sided as f64 <= 5e-4 * valid as f64, "{one_sided} of {valid}");
        // Both valid but different: rounding (±1 mm) or an occlusion edge pixel taking the other surface.
        let differing_both_valid = valid - same - one_sided;
        assert!(differing_both_valid as f64 <= 5e-4 * valid as f64, "{differing_both_valid}");
        // The frame with every depth doubled (far surfaces, other sub-pixel phases) and one with holes.
        let far: Vec<u16> = depth.iter().map(|&d| d.saturating_mul(2)).collect();
        let holed: Vec<u16> = depth.iter().enumerate().map(|(i, &d)| if i % 7 == 0 { 0 } else { d }).collect();
        for (name, image) in [("far", far), ("holed", holed)] {
            let (valid, same, _, one_sided) = agreement(&reg, &image);
            eprintln!("{name}: {valid} registered, {same} identical, {one_sided} one-sided");
            assert!(valid > 100_000 && same as f64 >= 0.999 * valid as f64, "{name}: {same} of {valid}");
        }
    }

    #[test]
    fn pinhole_registration_is_identical_to_the_reference() {
        // A pinhole lens is exact in f32 up to rounding of the same products, so fast == reference here
        // except where a vertex's last bit differs; a translated camera exercises occlusion and edges.
        let k = Intrinsics::pinhole(96, 64, 70.0, 70.0, 47.5, 31.5);
        let e = Extrinsics { rotation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], translation_mm: [-30.0, 2.0, 4.0] };
        let reg = DepthToColor::new(&Calibration::pinhole(k, Intrinsics::pinhole(192, 128, 140.0, 140.0, 95.5, 63.5), e)).unwrap();
        let depth: Vec<u16> = (0..96 * 64)
            .map(|i| {
                let (x, y) = (i % 96, i / 96);
                if (30..60).contains(&x) && (20..40).contains(&y) { 600 } else if x % 17 == 0 { 0 } else { 1500 + (y as u16) }
            })
            .collect();
        let (valid, same, worst, one_sided) = agreement(&reg, &depth);
        assert!(valid > 10_000, "{valid}");
        assert!(same as f64 >= 0.999 * valid as f64, "{same} of {valid} (worst {worst}, one-sided {one_sided})");
    }

    #[test]
    fn identical_pinhole_cameras_reproduce_the_depth_image() {
        let k = Intrinsics::pinhole(64, 48, 60.0, 60.0, 31.5, 23.5);
        let cal = Calibration::pinhole(k, k, Extrinsics::IDENTITY);
        let reg = DepthToColor::new(&cal).unwrap();
        // A gently slanted plane is linear in both depth and screen space, so interpolation is exact.
        let depth: Vec<u16> = (0..64 * 48).map(|i| 1000 + (i % 64) as u16 + 2 * (i / 64) as u16).collect();
        let out = reg.register(&depth).unwrap();
        for (i, (&got, &want)) in out.iter().zip(&depth).enumerate() {
            assert!(got.abs_diff(want) <= 1, "pixel {i}: {got} vs {want}");
        }
        // Holes (depth 0) punch out the quads around them but nothing else.
        let mut holed = depth.clone();
        holed[20 * 64 + 30] = 0;
        let out = reg.register(&holed).unwrap();
        assert_eq!(out[20 * 64 + 30], 0);
        assert_eq!(out[10 * 64 + 10], depth[10 * 64 + 10]);
    }

    #[test]
    fn pixel_span_is_ceil_to_floor_clamped() {
        assert_eq!(pixel_span(0.2, 2.9, 10), (1, 3));
        assert_eq!(pixel_span(-3.5, 1.0, 10), (0, 2));
        assert_eq!(pixel_span(2.0, 2.0, 10), (2, 3));
        assert_eq!(pixel_span(2.1, 2.9, 10), (3, 3));
        assert_eq!(pixel_span(8.5, 40.0, 10), (9, 10));
        assert_eq!(pixel_span(-5.0, -0.1, 10), (0, 0));
        assert_eq!(pixel_span(10.0, 12.0, 10), (0, 0));
        assert_eq!(pixel_span(f32::NAN, 1.0, 10), (0, 0));
    }

    #[test]
    fn point_cloud_is_ray_times_depth() {
        let k = Intrinsics::pinhole(8, 6, 10.0, 10.0, 3.5, 2.5);
        let reg = DepthToColor::new(&Calibration::pinhole(k, k, Extrinsics::IDENTITY)).unwrap();
        let mut depth = vec![500_u16; 48];
        depth[0] = 0;
        let cloud = reg.point_cloud(&depth).unwrap();
        assert_eq!(cloud[0], [0.0; 3]);
        // Pixel (7, 5): ray ((7 − 3.5)/10, (5 − 2.5)/10).
        let p = cloud[5 * 8 + 7];
        assert!((p[0] - 175.0).abs() < 1e-3 && (p[1] - 125.0).abs() < 1e-3 && p[2] == 500.0, "{p:?}");
    }

    #[test]
    fn shared_data_ray_table_matches_unprojection() {
        let Some(cal) = real_calibration(DepthMode::Wfov2x2Binned) else { return };
        let table = RayTable::new(&cal.depth.intrinsics).unwrap();
        assert_eq!(table.rays.len(), 512 * 512);
        let invalid = table.rays.iter().filter(|r| r[0].is_nan()).count();
        // The WFOV corners lie beyond the lens's valid field; the centre is fine.
        assert!(invalid > 0 && invalid < 512 * 512 / 4, "{invalid}");
        assert!(table.rays[0][0].is_nan());
        let centre = table.rays[256 * 512 + 256];
        assert_eq!(Some(centre), cal.depth.intrinsics.unproject_to_ray([256.0, 256.0]));
        let off = Calibration::from_factory_json(
            &real_calibration_json().unwrap(),
            DepthMode::NfovUnbinned,
            ColorResolution::Off,
        )
        .unwrap();
        assert!(DepthToColor::new(&off).is_err());
    }
}

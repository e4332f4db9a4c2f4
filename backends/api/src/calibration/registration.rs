//! Depth → colour registration and point clouds, the way libk4a's CPU path does it (azure-kinect.md §6.5,
//! `rgbz.c`): a per-pixel ray table of the depth camera is built once; each frame, every depth pixel
//! becomes a 3D point (ray × depth), moves into the colour frame and is projected; each 2×2 block of depth
//! pixels is drawn as two triangles into the colour image with a z-buffer so the nearest surface wins.
//!
//! The per-frame path is tuned for the face front-end's budget (≈2.5× faster than the original, kept as
//! `reference`): a whole row of depth pixels is projected at once with a branch-free f32 lens model the
//! compiler vectorises (the f64 `Projector` differs from it by < 1e-3 px on the real calibration, see
//! the tests), and the quads between two rows are decided in one branch-free pass the compiler also
//! vectorises, across quads: a quad whose triangles cover at most 2×2 colour pixel centres (the usual
//! case at 720p) gets the nearest depth at each of those 4 centres, then a plain pass writes them
//! (larger quads take the general per-triangle path). The triangle arithmetic (bounding boxes, edge
//! functions, tolerances, z interpolation and rounding) is the original's operation for operation, so
//! for the same vertices the output is identical.
//!
//! [`DepthToColor::register_region_into`] registers only a window of the colour image (a face crop):
//! all depth pixels are still projected, but a row pair whose vertices all land above or below the
//! window, and the quads of a row left or right of it, are not rasterised. Every pixel's value is a min
//! over the triangles covering it, each judged on its own, so clipping to the window gives exactly the
//! full frame's values there.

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
    /// Per pixel of the two rows, where it lies against the output window (see [`side_codes`]).
    sides: Vec<u32>,
    quads: QuadScratch,
}

/// What the branch-free pass over one row pair decided for each quad, structure-of-arrays so that pass
/// vectorises across quads; the write pass then only applies it.
#[derive(Debug, Default)]
struct QuadScratch {
    /// Per pixel centre of the quad's 2×2 window (left-to-right, top-to-bottom): the nearest drawn depth
    /// in the "depth − 1" encoding, [`NO_DEPTH_MINUS_1`] where nothing is drawn.
    z_minus_1: [Vec<u16>; 4],
    /// The window's top-left pixel centre; the output window's origin where nothing is drawn.
    x0: Vec<u32>,
    y0: Vec<u32>,
    /// 1 when the quad's pixel-centre box is larger than 2×2 and the general path must draw it.
    general: Vec<u8>,
}

impl QuadScratch {
    fn resize(&mut self, n: usize) {
        for lane in &mut self.z_minus_1 {
            lane.resize(n, NO_DEPTH_MINUS_1);
        }
        self.x0.resize(n, 0);
        self.y0.resize(n, 0);
        self.general.resize(n, 0);
    }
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

/// A window of the colour image in colour pixels: columns `x0..x0 + width`, rows `y0..y0 + height`.
/// [`DepthToColor::register_region_into`] requires it to be non-empty and inside the colour image;
/// [`ColorRegion::clamped`] cuts a crop that may stick out (a face near the frame edge) down to that.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ColorRegion {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
}

impl ColorRegion {
    /// The part of this region inside a `color_width`×`color_height` image, or `None` when nothing is.
    pub fn clamped(self, color_width: u32, color_height: u32) -> Option<ColorRegion> {
        let x1 = (u64::from(self.x0) + u64::from(self.width)).min(u64::from(color_width));
        let y1 = (u64::from(self.y0) + u64::from(self.height)).min(u64::from(color_height));
        let (x0, y0) = (u64::from(self.x0), u64::from(self.y0));
        if x0 >= x1 || y0 >= y1 {
            return None;
        }
        // x1 ≤ color_width and y1 ≤ color_height, so the differences fit in u32.
        Some(ColorRegion { x0: self.x0, y0: self.y0, width: (x1 - x0) as u32, height: (y1 - y0) as u32 })
    }
}

/// The part of the colour image being rasterised, half-open in colour pixels; the output buffer holds
/// exactly it, row-major with stride `x1 - x0`. The full frame is `0..width × 0..height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Window {
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
}

impl Window {
    #[inline(always)]
    fn stride(&self) -> usize {
        self.x1 - self.x0
    }

    /// Index of colour pixel (x, y) in the window's buffer; (x, y) must not lie left of or above it.
    #[inline(always)]
    fn index(&self, x: usize, y: usize) -> usize {
        (y - self.y0) * self.stride() + (x - self.x0)
    }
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
        self.rasterise_with_scratch(depth_mm, out, Window { x0: 0, x1: cw, y0: 0, y1: ch });
        Ok(())
    }

    /// The `region` of what [`DepthToColor::register_into`] would produce, into `out` (resized to
    /// `region.width × region.height`, row-major; 0 = no depth), bit for bit the same values. Every depth
    /// pixel is still projected, but depth rows and columns whose quads cannot reach the region are not
    /// rasterised, so the cost falls with the region's share of the frame. The region must be non-empty
    /// and inside the colour image (see [`ColorRegion::clamped`]).
    pub fn register_region_into(
        &self,
        depth_mm: &[u16],
        region: ColorRegion,
        out: &mut Vec<u16>,
    ) -> Result<(), CalibrationError> {
        self.rays.check_len("depth image", depth_mm.len())?;
        let window = self.region_window(region)?;
        out.clear();
        out.resize(window.stride() * (window.y1 - window.y0), 0);
        self.rasterise_with_scratch(depth_mm, out, window);
        Ok(())
    }

    /// `region` as a window, or an error naming it and the colour size when it is empty or not inside.
    fn region_window(&self, region: ColorRegion) -> Result<Window, CalibrationError> {
        let (cw, ch) = (u64::from(self.color.width), u64::from(self.color.height));
        let x1 = u64::from(region.x0) + u64::from(region.width);
        let y1 = u64::from(region.y0) + u64::from(region.height);
        if region.width == 0 || region.height == 0 || x1 > cw || y1 > ch {
            return Err(CalibrationError::InvalidArgument(format!(
                "colour region {}×{} at ({}, {}) must be non-empty and inside the {cw}×{ch} colour image",
                region.width, region.height, region.x0, region.y0
            )));
        }
        // Both ends are ≤ the colour size, a u32, so they fit in usize.
        Ok(Window { x0: region.x0 as usize, x1: x1 as usize, y0: region.y0 as usize, y1: y1 as usize })
    }

    fn rasterise_with_scratch(&self, depth_mm: &[u16], out: &mut [u16], window: Window) {
        match self.scratch.try_lock() {
            Ok(mut rows) => self.rasterise(depth_mm, out, &mut rows, window),
            Err(TryLockError::Poisoned(poisoned)) => self.rasterise(depth_mm, out, &mut poisoned.into_inner(), window),
            // Another thread is registering with this instance; use a private buffer rather than wait.
            Err(TryLockError::WouldBlock) => self.rasterise(depth_mm, out, &mut RowScratch::default(), window),
        }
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
    /// previous one into `window` (`out` holds exactly the window). A pair of rows whose valid vertices'
    /// colour rows all lie above or all below the window is not drawn: every quad's pixel span would be
    /// empty (the test is the per-quad one of `pixel_span_in`, with the same widening, over the rows).
    fn rasterise(&self, depth_mm: &[u16], out: &mut [u16], scratch: &mut RowScratch, window: Window) {
        let width = self.rays.width as usize;
        let RowScratch { u, v, z_mm, sides, quads } = scratch;
        for buffer in [&mut *u, &mut *v, &mut *z_mm] {
            buffer.clear();
            buffer.resize(2 * width, 0.0);
        }
        sides.clear();
        sides.resize(2 * width, 0);
        let (mut prev_u, mut cur_u) = u.split_at_mut(width);
        let (mut prev_v, mut cur_v) = v.split_at_mut(width);
        let (mut prev_z, mut cur_z) = z_mm.split_at_mut(width);
        let (mut prev_sides, mut cur_sides) = sides.split_at_mut(width);
        let mut rows = self.rays.rays.chunks_exact(width).zip(depth_mm.chunks_exact(width));
        let Some((rays, depth)) = rows.next() else { return };
        self.project_row(rays, depth, prev_u, prev_v, prev_z);
        let mut prev_row_side = side_codes([&*prev_u, &*prev_v, &*prev_z], window, prev_sides);
        for (rays, depth) in rows {
            self.project_row(rays, depth, cur_u, cur_v, cur_z);
            let cur_row_side = side_codes([&*cur_u, &*cur_v, &*cur_z], window, cur_sides);
            // A bit set in both: every valid vertex of both rows is above (or below) the window.
            if prev_row_side & cur_row_side == 0 {
                let rows = [&*prev_u, &*prev_v, &*prev_z, &*cur_u, &*cur_v, &*cur_z];
                draw_row(rows, [&*prev_sides, &*cur_sides], out, window, quads);
            }
            prev_row_side = cur_row_side;
            std::mem::swap(&mut prev_sides, &mut cur_sides);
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

}

/// Draw the quads between two projected rows into `window`. Corners in the order top-left, top-right,
/// bottom-right, bottom-left. All four valid: two triangles split along TL–BR; one invalid: the triangle
/// of the other three; more: nothing. A depth jump across the quad (libk4a's rule) draws nothing.
///
/// Only the quads from the first to the last whose valid corners are not all left or all right of the
/// window (`sides`, see [`side_codes`]) are visited: the others would be rejected by their empty span.
/// They are done in two passes: [`classify_quads`] decides every quad without branches, so it runs
/// several quads per SIMD instruction, and the write pass applies the decisions (a ≤ 2×2 window of
/// min-writes each, the general path for the rare larger quad).
#[inline(never)]
fn draw_row(rows: [&[f32]; 6], sides: [&[u32]; 2], out: &mut [u16], window: Window, quads: &mut QuadScratch) {
    let width = rows.iter().map(|r| r.len()).chain(sides.iter().map(|s| s.len())).min().unwrap_or(0);
    let [pu, pv, pz, cu, cv, cz] = rows.map(|r| &r[..width]);
    let [ps, cs] = sides.map(|s| &s[..width]);
    // A bit set in all four corners' codes: every valid corner is on that side (or none is valid).
    let may_reach = |x: usize| ps[x - 1] & ps[x] & cs[x - 1] & cs[x] == 0;
    let Some(first) = (1..width).find(|&x| may_reach(x)) else { return };
    let last = (first..width).rev().find(|&x| may_reach(x)).unwrap_or(first);
    // Quad x has its left corners at x − 1 and its right corners at x.
    let left = first - 1..last;
    let right = first..last + 1;
    let n = right.len();
    quads.resize(n);
    classify_quads(
        [&pu[left.clone()], &pv[left.clone()], &pz[left.clone()], &cu[left.clone()], &cv[left.clone()], &cz[left]],
        [&pu[right.clone()], &pv[right.clone()], &pz[right.clone()], &cu[right.clone()], &cv[right.clone()], &cz[right]],
        window,
        quads,
    );
    let QuadScratch { z_minus_1: [z00, z10, z01, z11], x0, y0, general } = quads;
    let lanes = z00.iter().zip(z10.iter()).zip(z01.iter().zip(z11.iter())).zip(x0.iter().zip(y0.iter()));
    for (i, (((&z00, &z10), (&z01, &z11)), (&x0, &y0))) in lanes.enumerate() {
        let (x0, y0) = (x0 as usize, y0 as usize);
        for (k, z_minus_1) in [z00, z10, z01, z11].into_iter().enumerate() {
            // A lane past the window's right or bottom edge wraps to another pixel (or off the end), but
            // it holds no depth and min() with "none" rewrites that pixel unchanged.
            if let Some(slot) = out.get_mut(window.index(x0 + k % 2, y0 + k / 2)) {
                *slot = slot.wrapping_sub(1).min(z_minus_1).wrapping_add(1);
            }
        }
        if general.get(i).is_some_and(|&g| g != 0) {
            let x = first + i;
            let corners = [
                Corner { u: pu[x - 1], v: pv[x - 1], z_mm: pz[x - 1] },
                Corner { u: pu[x], v: pv[x], z_mm: pz[x] },
                Corner { u: cu[x], v: cv[x], z_mm: cz[x] },
                Corner { u: cu[x - 1], v: cv[x - 1], z_mm: cz[x - 1] },
            ];
            let (triangles, count) = quad_triangles(corners);
            for triangle in &triangles[..count] {
                if let Some(setup) = setup_triangle(*triangle, window) {
                    draw_triangle_box(&setup, window, out);
                }
            }
        }
    }
}

/// The quad's triangles and how many to draw (2 when all corners are valid, 1 when three are): the
/// first triangle is the first three valid corners in TL, TR, BR, BL order, the second TL–BR–BL. Written
/// as selects so [`classify_quads`] vectorises; with fewer than three valid corners the result is unused.
#[inline(always)]
fn quad_triangles([tl, tr, br, bl]: [Corner; 4]) -> ([[Corner; 3]; 2], usize) {
    let ok = [tl.z_mm > 0.0, tr.z_mm > 0.0, br.z_mm > 0.0, bl.z_mm > 0.0];
    let all4 = ok[0] & ok[1] & ok[2] & ok[3];
    // TL missing: TR BR BL; TR missing: TL BR BL; BR missing: TL TR BL; BL missing (or none): TL TR BR.
    let a = if ok[0] { tl } else { tr };
    let b = if ok[0] & ok[1] { tr } else { br };
    let c = if all4 | !ok[3] { br } else { bl };
    ([[a, b, c], [tl, br, bl]], if all4 { 2 } else { 1 })
}

/// [`pixel_span_in`] in i32 for the vectorised pass: the same operations (for the in-range values that
/// decide anything, truncation to i32 and to u32 agree), wrapping where a rejected quad's garbage could
/// overflow.
#[inline(always)]
fn pixel_span_lanes(lo: f32, hi: f32, start: f32, end: f32) -> (i32, i32) {
    let nonempty = (hi >= start) & (lo < end);
    let lo = lo.max(start);
    let lo_floor = lo as i32;
    let first = if (lo_floor as f32) < lo { lo_floor.wrapping_add(1) } else { lo_floor };
    let last_plus_1 = (hi.min(end - 1.0) as i32).wrapping_add(1);
    if nonempty { (first, last_plus_1) } else { (0, 0) }
}

/// One triangle's original per-pixel test on the 4 centres `px`, `py` of a 2×2 window (`wanted` false or
/// a lane outside the window: no effect), folded into `nearest` (`z + 0.5`, ∞ for none).
#[inline(always)]
fn triangle_lanes([a, b, c]: [Corner; 3], wanted: bool, px: [f32; 4], py: [f32; 4], in_window: [bool; 4], nearest: &mut [f32; 4]) {
    let (u_min, u_max) = (a.u.min(b.u).min(c.u), a.u.max(b.u).max(c.u));
    let (v_min, v_max) = (a.v.min(b.v).min(c.v), a.v.max(b.v).max(c.v));
    let area = edge(a, b, c.u, c.v);
    // The original's per-triangle rejections: too large, degenerate.
    let rejected = (u_max - u_min > MAX_TRIANGLE_SPAN_PX) | (v_max - v_min > MAX_TRIANGLE_SPAN_PX) | (area.abs() < 1e-12);
    let wanted = wanted & !rejected;
    let inv_area = 1.0 / area;
    // The triangle's own box, as `pixel_span_in` would clip it (the 2×2 window lies in `window`).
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
        let hit = wanted & in_window[k] & in_box & inside & (z_plus_half >= 1.0);
        nearest[k] = if hit { nearest[k].min(z_plus_half) } else { nearest[k] };
    }
}

/// The branch-free pass: for quad i (left corners `left[..][i]`, right corners `right[..][i]`, each
/// `[u_prev, v_prev, z_prev, u_cur, v_cur, z_cur]`) the rejections of libk4a's rasteriser (fewer than
/// three valid corners, a depth jump, no pixel centre in the window), and for a quad whose pixel-centre
/// box is at most 2×2 the original per-pixel test of each triangle on that box's 4 centres, reduced to
/// the nearest depth per centre. The nearest depth is kept as the unrounded `z + 0.5`: rounding is
/// monotone, so the minimum of rounded values is the rounded minimum. The arithmetic is the original's
/// operation for operation (min/max are exact, so their order does not matter).
#[inline(never)]
fn classify_quads(left: [&[f32]; 6], right: [&[f32]; 6], window: Window, quads: &mut QuadScratch) {
    let n = left.iter().chain(&right).map(|s| s.len()).min().unwrap_or(0).min(quads.x0.len());
    let [lpu, lpv, lpz, lcu, lcv, lcz] = left.map(|s| &s[..n]);
    let [rpu, rpv, rpz, rcu, rcv, rcz] = right.map(|s| &s[..n]);
    let QuadScratch { z_minus_1: [z00, z10, z01, z11], x0: out_x0, y0: out_y0, general } = quads;
    let (z00, z10, z01, z11) = (&mut z00[..n], &mut z10[..n], &mut z01[..n], &mut z11[..n]);
    let (out_x0, out_y0, general) = (&mut out_x0[..n], &mut out_y0[..n], &mut general[..n]);
    let (wx0, wx1, wy0, wy1) = (window.x0 as f32, window.x1 as f32, window.y0 as f32, window.y1 as f32);
    for i in 0..n {
        let tl = Corner { u: lpu[i], v: lpv[i], z_mm: lpz[i] };
        let tr = Corner { u: rpu[i], v: rpv[i], z_mm: rpz[i] };
        let br = Corner { u: rcu[i], v: rcv[i], z_mm: rcz[i] };
        let bl = Corner { u: lcu[i], v: lcv[i], z_mm: lcz[i] };
        let valid_count =
            u32::from(tl.z_mm > 0.0) + u32::from(tr.z_mm > 0.0) + u32::from(br.z_mm > 0.0) + u32::from(bl.z_mm > 0.0);
        let ([[a, b, c], second], count) = quad_triangles([tl, tr, br, bl]);
        // The corners the quad uses: all four, or the first triangle's three (`d` repeats `a` then).
        let d = if count == 2 { bl } else { a };
        let z_min = a.z_mm.min(b.z_mm).min(c.z_mm).min(d.z_mm);
        let z_max = a.z_mm.max(b.z_mm).max(c.z_mm).max(d.z_mm);
        let (u_min, u_max) = (a.u.min(b.u).min(c.u).min(d.u), a.u.max(b.u).max(c.u).max(d.u));
        let (v_min, v_max) = (a.v.min(b.v).min(c.v).min(d.v), a.v.max(b.v).max(c.v).max(d.v));
        // The union of the triangles' pixel-centre boxes (each triangle is still held to its own box).
        let (x0, x1) = pixel_span_lanes(u_min - EDGE_TOLERANCE, u_max + EDGE_TOLERANCE, wx0, wx1);
        let (y0, y1) = pixel_span_lanes(v_min - EDGE_TOLERANCE, v_max + EDGE_TOLERANCE, wy0, wy1);
        // libk4a's depth-jump rule, negated: with three valid (finite) corners `<=` is exactly `!(>)`.
        let no_jump = z_max - z_min <= SKIP_INTERPOLATION_RATIO * z_min;
        let drawn = (valid_count >= 3) & no_jump & (x0 < x1) & (y0 < y1);
        let small = (x1.wrapping_sub(x0) <= 2) & (y1.wrapping_sub(y0) <= 2);
        let windowed = drawn & small;
        let (fx, fy) = (x0 as f32, y0 as f32);
        let px = [fx, fx + 1.0, fx, fx + 1.0];
        let py = [fy, fy, fy + 1.0, fy + 1.0];
        let in_window = [true, x0.wrapping_add(1) < x1, y0.wrapping_add(1) < y1, (x0.wrapping_add(1) < x1) & (y0.wrapping_add(1) < y1)];
        let mut nearest = [f32::INFINITY; 4];
        // Called twice rather than looped so the per-quad body is straight-line code the loop vectoriser
        // accepts (it only vectorises innermost loops).
        triangle_lanes([a, b, c], windowed, px, py, in_window, &mut nearest);
        triangle_lanes(second, windowed & (count == 2), px, py, in_window, &mut nearest);
        // `as` saturates like the original (beyond 65535 mm stays 65535).
        let encode = |z: f32| if z < f32::INFINITY { (z as u16).wrapping_sub(1) } else { NO_DEPTH_MINUS_1 };
        (z00[i], z10[i], z01[i], z11[i]) = (encode(nearest[0]), encode(nearest[1]), encode(nearest[2]), encode(nearest[3]));
        // Where nothing is windowed the writes go to the window's origin and change nothing.
        out_x0[i] = if windowed { x0 as u32 } else { window.x0 as u32 };
        out_y0[i] = if windowed { y0 as u32 } else { window.y0 as u32 };
        general[i] = u8::from(drawn & !small);
    }
}

/// The original per-triangle rejections (too large, no pixel centre in the box, degenerate) and the
/// reciprocal area, operation for operation.
#[inline]
fn setup_triangle([a, b, c]: [Corner; 3], window: Window) -> Option<Setup> {
    let (u_min, u_max) = (a.u.min(b.u).min(c.u), a.u.max(b.u).max(c.u));
    let (v_min, v_max) = (a.v.min(b.v).min(c.v), a.v.max(b.v).max(c.v));
    if u_max - u_min > MAX_TRIANGLE_SPAN_PX || v_max - v_min > MAX_TRIANGLE_SPAN_PX {
        return None;
    }
    // Pixel centres are at integer coordinates. The box is widened by the same slack as the edge test
    // so a vertex a hair off a pixel centre still covers it.
    let (x0, x1) = pixel_span_in(u_min - EDGE_TOLERANCE, u_max + EDGE_TOLERANCE, window.x0, window.x1);
    let (y0, y1) = pixel_span_in(v_min - EDGE_TOLERANCE, v_max + EDGE_TOLERANCE, window.y0, window.y1);
    if x0 >= x1 || y0 >= y1 {
        return None;
    }
    let area = edge(a, b, c.u, c.v);
    if area.abs() < 1e-12 {
        return None;
    }
    Some(Setup { a, b, c, inv_area: 1.0 / area, x0, x1, y0, y1 })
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

/// The general case: every pixel centre of the triangle's own box (already clipped to `window`).
fn draw_triangle_box(s: &Setup, window: Window, out: &mut [u16]) {
    for y in s.y0..s.y1 {
        for x in s.x0..s.x1 {
            let z_mm = triangle_depth(s, x as f32, y as f32);
            if let Some(slot) = out.get_mut(window.index(x, y)) {
                *slot = slot.wrapping_sub(1).min(z_mm.wrapping_sub(1)).wrapping_add(1);
            }
        }
    }
}

/// The integer coordinates in [lo, hi] ∩ [0, size), as a half-open range.
#[inline]
fn pixel_span(lo: f32, hi: f32, size: u32) -> (usize, usize) {
    pixel_span_in(lo, hi, 0, size as usize)
}

/// The integer coordinates in [lo, hi] ∩ [start, end), as a half-open range (empty as (0, 0)). For
/// integer bounds this is exactly `pixel_span`'s range intersected with [start, end), which is why a
/// region's output equals the full frame's window. Clamping first makes plain truncation a floor, which
/// avoids a libm call per triangle on baseline x86-64.
#[inline]
fn pixel_span_in(lo: f32, hi: f32, start: usize, end: usize) -> (usize, usize) {
    // Image sizes are far below 2^24, so these conversions are exact.
    let (start_f, end_f) = (start as f32, end as f32);
    if !(hi >= start_f && lo < end_f) {
        return (0, 0);
    }
    let lo = lo.max(start_f);
    let lo_floor = lo as u32;
    let first = if (lo_floor as f32) < lo { lo_floor + 1 } else { lo_floor };
    let end = (hi.min(end_f - 1.0) as u32) + 1;
    (first as usize, end as usize)
}

/// Where each pixel of a projected row (`[u, v, z]`, z > 0 where it projected) lies against `window`,
/// into `sides`: bit 0 when its column u is left of the window, bit 1 when right of it, both when it did
/// not project. "Left" is `pixel_span_in`'s rejection `u + EDGE_TOLERANCE < x0` and "right" is
/// `u − EDGE_TOLERANCE ≥ x1`, so a quad whose four codes share a bit is one whose pixel span is empty
/// (max(u) + tol < x0 exactly when every u + tol < x0: rounding is monotone). Returns the same for the
/// whole row in v: bit 0 when every pixel is above the window (or did not project), bit 1 when below.
#[inline(never)]
fn side_codes([us, vs, zs]: [&[f32]; 3], window: Window, sides: &mut [u32]) -> u32 {
    let (x0, x1, y0, y1) = (window.x0 as f32, window.x1 as f32, window.y0 as f32, window.y1 as f32);
    let n = us.len().min(vs.len()).min(zs.len()).min(sides.len());
    let (us, vs, zs, sides) = (&us[..n], &vs[..n], &zs[..n], &mut sides[..n]);
    // Counts rather than `&=` of flags, and u32 codes the width of the f32 lanes: both keep the loop in
    // the shapes the vectoriser takes.
    let (mut not_above, mut not_below) = (0_u32, 0_u32);
    for i in 0..n {
        let (u, v, z) = (us[i], vs[i], zs[i]);
        let valid = z > 0.0;
        sides[i] = u32::from(!valid | (u + EDGE_TOLERANCE < x0)) | (u32::from(!valid | (u - EDGE_TOLERANCE >= x1)) << 1);
        // A valid v is finite, so these are exactly the negated "above" / "below" tests.
        not_above += u32::from(valid & (v + EDGE_TOLERANCE >= y0));
        not_below += u32::from(valid & (v - EDGE_TOLERANCE < y1));
    }
    u32::from(not_above == 0) | (u32::from(not_below == 0) << 1)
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

    /// A pinhole depth camera 30 mm beside a 2× colour camera, looking at a wall with an occluding box and
    /// holes every 17 columns: occlusion, edges and quads straddling every window edge.
    fn pinhole_scene() -> (DepthToColor, Vec<u16>) {
        let k = Intrinsics::pinhole(96, 64, 70.0, 70.0, 47.5, 31.5);
        let e = Extrinsics { rotation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], translation_mm: [-30.0, 2.0, 4.0] };
        let reg = DepthToColor::new(&Calibration::pinhole(k, Intrinsics::pinhole(192, 128, 140.0, 140.0, 95.5, 63.5), e)).unwrap();
        let depth: Vec<u16> = (0..96 * 64)
            .map(|i| {
                let (x, y) = (i % 96, i / 96);
                if (30..60).contains(&x) && (20..40).contains(&y) { 600 } else if x % 17 == 0 { 0 } else { 1500 + (y as u16) }
            })
            .collect();
        (reg, depth)
    }

    #[test]
    fn pinhole_registration_is_identical_to_the_reference() {
        // A pinhole lens is exact in f32 up to rounding of the same products, so fast == reference here
        // except where a vertex's last bit differs; a translated camera exercises occlusion and edges.
        let (reg, depth) = pinhole_scene();
        let (valid, same, worst, one_sided) = agreement(&reg, &depth);
        assert!(valid > 10_000, "{valid}");
        assert!(same as f64 >= 0.999 * valid as f64, "{same} of {valid} (worst {worst}, one-sided {one_sided})");
    }

    /// `region` cut out of a full colour-sized image of width `color_width`.
    fn cut(full: &[u16], color_width: u32, region: ColorRegion) -> Vec<u16> {
        let (x0, w) = (region.x0 as usize, region.width as usize);
        (region.y0..region.y0 + region.height)
            .flat_map(|y| full[y as usize * color_width as usize + x0..][..w].iter().copied())
            .collect()
    }

    /// Region output against the full frame's window, exactly; returns the region's registered pixels.
    fn assert_region_is_window(reg: &DepthToColor, depth: &[u16], full: &[u16], region: ColorRegion) -> usize {
        let mut out = vec![7; 3];
        reg.register_region_into(depth, region, &mut out).unwrap();
        assert_eq!(out.len(), (region.width * region.height) as usize, "{region:?}");
        let want = cut(full, reg.color_size().0, region);
        let differing = out.iter().zip(&want).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "{region:?}: {differing} pixels differ from the full frame's window");
        out.iter().filter(|&&d| d != 0).count()
    }

    #[test]
    fn shared_data_region_equals_the_full_frame_window() {
        let Some(cal) = real_calibration(DepthMode::NfovUnbinned) else { return };
        let Some(depth) = recording_depth_shared_data() else { return };
        let reg = DepthToColor::new(&cal).unwrap();
        let holed: Vec<u16> = depth.iter().enumerate().map(|(i, &d)| if i % 7 == 0 { 0 } else { d }).collect();
        let regions = [
            ColorRegion { x0: 440, y0: 160, width: 400, height: 400 },
            ColorRegion { x0: 512, y0: 232, width: 256, height: 256 },
            // Touching the top-left corner, the bottom-right corner, and a one-pixel column at the right edge.
            ColorRegion { x0: 0, y0: 0, width: 300, height: 250 },
            ColorRegion { x0: 1280 - 333, y0: 720 - 271, width: 333, height: 271 },
            ColorRegion { x0: 1279, y0: 0, width: 1, height: 720 },
            ColorRegion { x0: 1280 - 250, y0: 235, width: 250, height: 250 },
            ColorRegion { x0: 0, y0: 235, width: 250, height: 250 },
            ColorRegion { x0: 0, y0: 719, width: 1280, height: 1 },
            ColorRegion { x0: 601, y0: 377, width: 1, height: 1 },
            ColorRegion { x0: 0, y0: 0, width: 1280, height: 720 },
        ];
        for (name, image) in [("recording", &depth), ("holed", &holed)] {
            let full = reg.register(image).unwrap();
            for region in regions {
                let filled = assert_region_is_window(&reg, image, &full, region);
                eprintln!("{name} {region:?}: {filled} registered pixels");
                if region.width * region.height >= 250 * 250 {
                    // Not a vacuous comparison: the recording (holed: ~30 % fewer) covers 13 % (bottom-right
                    // corner) to 88 % (centre) of these windows.
                    assert!(filled > (region.width * region.height / 20) as usize, "{name} {region:?}: {filled}");
                }
            }
        }
    }

    #[test]
    fn pinhole_region_equals_the_full_frame_window() {
        let (reg, depth) = pinhole_scene();
        let full = reg.register(&depth).unwrap();
        // A fixed linear congruential sequence of regions, plus every 1-pixel-wide column and row.
        let mut state = 12_345_u32;
        let mut next = |n: u32| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) % n
        };
        let mut filled = 0;
        for _ in 0..300 {
            let (x0, y0) = (next(192), next(128));
            let region = ColorRegion { x0, y0, width: 1 + next(192 - x0), height: 1 + next(128 - y0) };
            filled += assert_region_is_window(&reg, &depth, &full, region);
        }
        for x0 in 0..192 {
            filled += assert_region_is_window(&reg, &depth, &full, ColorRegion { x0, y0: 0, width: 1, height: 128 });
        }
        for y0 in 0..128 {
            filled += assert_region_is_window(&reg, &depth, &full, ColorRegion { x0: 0, y0, width: 192, height: 1 });
        }
        assert!(filled > 2 * 10_000, "{filled}");
        // The whole frame as a region is the full frame.
        let mut whole = Vec::new();
        reg.register_region_into(&depth, ColorRegion { x0: 0, y0: 0, width: 192, height: 128 }, &mut whole).unwrap();
        assert_eq!(whole, full);
    }

    #[test]
    fn bad_regions_are_errors_naming_the_region_and_the_colour_size() {
        let k = Intrinsics::pinhole(8, 6, 10.0, 10.0, 3.5, 2.5);
        let reg = DepthToColor::new(&Calibration::pinhole(k, Intrinsics::pinhole(20, 10, 20.0, 20.0, 9.5, 4.5), Extrinsics::IDENTITY)).unwrap();
        let depth = vec![500_u16; 48];
        let mut out = vec![1, 2, 3];
        for region in [
            ColorRegion { x0: 0, y0: 0, width: 0, height: 5 },
            ColorRegion { x0: 3, y0: 2, width: 4, height: 0 },
            ColorRegion { x0: 20, y0: 0, width: 1, height: 1 },
            ColorRegion { x0: 0, y0: 10, width: 1, height: 1 },
            ColorRegion { x0: 15, y0: 2, width: 6, height: 3 },
            ColorRegion { x0: 1, y0: 1, width: u32::MAX, height: u32::MAX },
        ] {
            let err = reg.register_region_into(&depth, region, &mut out).unwrap_err();
            let message = err.to_string();
            let named = format!("{}×{} at ({}, {})", region.width, region.height, region.x0, region.y0);
            assert!(matches!(err, CalibrationError::InvalidArgument(_)), "{err:?}");
            assert!(message.contains(&named) && message.contains("20×10"), "{message}");
        }
        let err = reg.register_region_into(&[0; 5], ColorRegion { x0: 0, y0: 0, width: 2, height: 2 }, &mut out);
        assert!(matches!(err, Err(CalibrationError::ImageSize { expected: 48, got: 5, .. })), "{err:?}");
        // The largest region is the whole image.
        reg.register_region_into(&depth, ColorRegion { x0: 0, y0: 0, width: 20, height: 10 }, &mut out).unwrap();
        assert_eq!(out, reg.register(&depth).unwrap());
    }

    #[test]
    fn clamped_region_is_the_part_inside_the_image() {
        let r = |x0, y0, width, height| ColorRegion { x0, y0, width, height };
        assert_eq!(r(10, 20, 30, 40).clamped(100, 100), Some(r(10, 20, 30, 40)));
        assert_eq!(r(90, 80, 30, 40).clamped(100, 100), Some(r(90, 80, 10, 20)));
        assert_eq!(r(5, 5, u32::MAX, u32::MAX).clamped(100, 50), Some(r(5, 5, 95, 45)));
        assert_eq!(r(100, 0, 5, 5).clamped(100, 100), None);
        assert_eq!(r(0, 0, 0, 5).clamped(100, 100), None);
        assert_eq!(r(0, 0, 5, 5).clamped(0, 0), None);
    }

    #[test]
    fn pixel_span_in_is_pixel_span_cut_to_the_bounds() {
        // For integer bounds the clipped span is the unclipped one intersected with [start, end).
        for (lo, hi) in [(0.2, 2.9), (-3.5, 1.0), (2.0, 2.0), (2.1, 2.9), (8.5, 40.0), (3.0, 7.0), (4.9999, 5.0001), (6.5, 6.7)] {
            let (a, b) = pixel_span(lo, hi, 10);
            for (start, end) in [(0, 10), (3, 7), (5, 6), (0, 1), (9, 10), (4, 5)] {
                let (c, d) = pixel_span_in(lo, hi, start, end);
                let want: Vec<usize> = (a..b).filter(|x| (start..end).contains(x)).collect();
                let got: Vec<usize> = (c..d).collect();
                assert_eq!(got, want, "[{lo}, {hi}] in {start}..{end}");
            }
        }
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

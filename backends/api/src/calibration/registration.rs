//! Depth → colour registration and point clouds, the way libk4a's CPU path does it (azure-kinect.md §6.5,
//! `rgbz.c`): a per-pixel ray table of the depth camera is built once; each frame, every depth pixel
//! becomes a 3D point (ray × depth), moves into the colour frame and is projected; each 2×2 block of depth
//! pixels is drawn as two triangles into the colour image with a z-buffer so the nearest surface wins.

use std::sync::{Mutex, TryLockError};

use super::camera::Projector;
use super::types::{CalibrationError, Extrinsics, Intrinsics};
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

/// A depth pixel seen from the colour camera: where it lands and its colour-frame z.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    u: f32,
    v: f32,
    z_mm: f32,
    valid: bool,
}

impl Vertex {
    const INVALID: Vertex = Vertex { u: 0.0, v: 0.0, z_mm: 0.0, valid: false };
}

/// Registers depth images into the colour camera and makes point clouds, for one calibration.
pub struct DepthToColor {
    rays: RayTable,
    color: Intrinsics,
    /// `color`'s lens prepared once: projection runs for every depth pixel of every frame.
    color_projector: Projector,
    color_from_depth: Extrinsics,
    /// Two rows of vertices, reused across frames so steady-state registration does not allocate.
    scratch: Mutex<Vec<Vertex>>,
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
            color_from_depth: calibration.extrinsics(CameraId::Depth, CameraId::Color),
            scratch: Mutex::new(Vec::new()),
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
            Err(TryLockError::WouldBlock) => self.rasterise(depth_mm, out, &mut Vec::new()),
        }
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

    fn vertex(&self, index: usize, depth_mm: u16) -> Vertex {
        let Some(point) = self.rays.point(index, depth_mm) else { return Vertex::INVALID };
        let in_color = self.color_from_depth.apply(point);
        match self.color_projector.project(in_color) {
            Some([u, v]) => Vertex { u, v, z_mm: in_color[2], valid: true },
            None => Vertex::INVALID,
        }
    }

    /// Walk the depth image two rows at a time, drawing each 2×2 quad (`rows` holds the previous and the
    /// current row of vertices).
    fn rasterise(&self, depth_mm: &[u16], out: &mut [u16], rows: &mut Vec<Vertex>) {
        let width = self.rays.width as usize;
        rows.clear();
        rows.resize(2 * width, Vertex::INVALID);
        let (mut prev, mut cur) = rows.split_at_mut(width);
        for (x, slot) in prev.iter_mut().enumerate() {
            *slot = self.vertex(x, depth_mm.get(x).copied().unwrap_or(0));
        }
        for y in 1..self.rays.height as usize {
            let row_start = y * width;
            for x in 0..width {
                let i = row_start + x;
                cur[x] = self.vertex(i, depth_mm.get(i).copied().unwrap_or(0));
                if x > 0 {
                    self.draw_quad([prev[x - 1], prev[x], cur[x], cur[x - 1]], out);
                }
            }
            std::mem::swap(&mut prev, &mut cur);
        }
    }

    /// Corners in the order top-left, top-right, bottom-right, bottom-left. All four valid: two triangles
    /// split along TL–BR; one invalid: the triangle of the other three; more: nothing.
    fn draw_quad(&self, corners: [Vertex; 4], out: &mut [u16]) {
        let valid_count = corners.iter().filter(|c| c.valid).count();
        if valid_count < 3 {
            return;
        }
        let (z_min, z_max) = corners
            .iter()
            .filter(|c| c.valid)
            .fold((f32::MAX, f32::MIN), |(lo, hi), c| (lo.min(c.z_mm), hi.max(c.z_mm)));
        if z_max - z_min > SKIP_INTERPOLATION_RATIO * z_min {
            return;
        }
        let [tl, tr, br, bl] = corners;
        if valid_count == 4 {
            self.draw_triangle([tl, tr, br], out);
            self.draw_triangle([tl, br, bl], out);
        } else {
            let mut three = [Vertex::INVALID; 3];
            for (slot, c) in three.iter_mut().zip(corners.iter().filter(|c| c.valid)) {
                *slot = *c;
            }
            self.draw_triangle(three, out);
        }
    }

    /// Fill the colour pixels whose centres lie inside the triangle (edges inclusive) with the
    /// screen-space linear interpolation of z, keeping the nearer value where one is already set.
    fn draw_triangle(&self, [a, b, c]: [Vertex; 3], out: &mut [u16]) {
        let (u_min, u_max) = (a.u.min(b.u).min(c.u), a.u.max(b.u).max(c.u));
        let (v_min, v_max) = (a.v.min(b.v).min(c.v), a.v.max(b.v).max(c.v));
        if u_max - u_min > MAX_TRIANGLE_SPAN_PX || v_max - v_min > MAX_TRIANGLE_SPAN_PX {
            return;
        }
        // Pixel centres are at integer coordinates. The box is widened by the same slack as the edge test
        // so a vertex a hair off a pixel centre still covers it. Most triangles (a 2×2 depth block covers
        // about one colour pixel) hold no pixel centre at all, so this comes before any other work.
        let (x0, x1) = pixel_span(u_min - EDGE_TOLERANCE, u_max + EDGE_TOLERANCE, self.color.width);
        let (y0, y1) = pixel_span(v_min - EDGE_TOLERANCE, v_max + EDGE_TOLERANCE, self.color.height);
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let area = edge(a, b, c.u, c.v);
        if area.abs() < 1e-12 {
            return;
        }
        let inv_area = 1.0 / area;
        let stride = self.color.width as usize;
        for y in y0..y1 {
            let py = y as f32;
            for x in x0..x1 {
                let px = x as f32;
                // Barycentric weights, normalised so they are all ≥ 0 inside whatever the winding.
                let wa = edge(b, c, px, py) * inv_area;
                let wb = edge(c, a, px, py) * inv_area;
                let wc = edge(a, b, px, py) * inv_area;
                if wa < -EDGE_TOLERANCE || wb < -EDGE_TOLERANCE || wc < -EDGE_TOLERANCE {
                    continue;
                }
                let z = wa * a.z_mm + wb * b.z_mm + wc * c.z_mm;
                // `as` saturates: beyond 65535 mm stays 65535, below 0.5 mm becomes 0 (no depth).
                let z_mm = (z + 0.5) as u16;
                if let Some(slot) = out.get_mut(y * stride + x) {
                    if *slot == 0 || (z_mm != 0 && z_mm < *slot) {
                        *slot = z_mm;
                    }
                }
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
#[inline]
fn edge(p: Vertex, q: Vertex, x: f32, y: f32) -> f32 {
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

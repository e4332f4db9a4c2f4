//! A distorted camera of the calibration rendered through a pinhole: every output pixel's ray (libk4a's
//! iterative unprojection, so the Brown–Conrady model is applied exactly) and where that ray lands in a
//! pinhole render slightly wider than the lens. Built once per camera; per frame only the lookups run.

use glam::{Mat4, Vec3};
use vfa_backend::calibration::{Extrinsics, Intrinsics};
use vfa_geometry::camera::{Camera, CameraError};

use super::SensorError;

/// Pinhole renders larger than this many times the output pixel count mean the calibration is unusable.
const MAX_RENDER_SCALE: f32 = 4.0;
/// Extra pinhole pixels around the rays' extent, so bilinear taps stay inside.
const MARGIN_PX: f32 = 3.0;
pub const NEAR_M: f32 = 0.1;
pub const FAR_M: f32 = 20.0;

/// One output pixel: its normalised ray, or NaN where the lens model has none.
#[derive(Debug, Clone)]
pub struct LensView {
    pub width: u32,
    pub height: u32,
    /// (x/z, y/z) per output pixel, row-major; NaN = no ray.
    pub rays: Vec<[f32; 2]>,
    /// The pinhole render camera (geometry convention: looks down −Z, +Y up), placed at this camera.
    pub pinhole: Camera,
    /// Pinhole focal lengths and principal point in *array index* coordinates: a ray (x, y) lands at
    /// continuous index (fx·x + cx, fy·y + cy), pixel centres at integers.
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    /// This camera's frame from the colour camera frame (OpenCV axes, metres).
    pub camera_from_color: Mat4,
}

/// OpenCV (x right, y down, z forward) → the renderer's camera (x right, y up, looks down −Z).
pub const GL_FROM_CV: Mat4 = Mat4::from_cols_array(&[
    1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
]);

/// A calibration transform (row-major R, t in mm) as a 4×4 in metres.
pub fn extrinsics_to_mat4_m(e: &Extrinsics) -> Mat4 {
    let r = e.rotation;
    let t = e.translation_mm.map(|v| v / 1000.0);
    Mat4::from_cols_array(&[
        r[0], r[3], r[6], 0.0, r[1], r[4], r[7], 0.0, r[2], r[5], r[8], 0.0, t[0], t[1], t[2], 1.0,
    ])
}

impl LensView {
    pub fn new(
        intrinsics: &Intrinsics,
        camera_from_color: Mat4,
        what: &'static str,
    ) -> Result<LensView, SensorError> {
        let (width, height) = (intrinsics.width, intrinsics.height);
        if width == 0 || height == 0 || !intrinsics.can_project() {
            return Err(SensorError::Calibration(format!(
                "{what} camera has no usable intrinsics ({width}×{height})"
            )));
        }
        let mut rays = Vec::with_capacity(width as usize * height as usize);
        let (mut min, mut max) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for v in 0..height {
            for u in 0..width {
                match intrinsics.unproject_to_ray([u as f32, v as f32]) {
                    Some(ray) if ray[0].is_finite() && ray[1].is_finite() => {
                        for k in 0..2 {
                            min[k] = min[k].min(ray[k]);
                            max[k] = max[k].max(ray[k]);
                        }
                        rays.push(ray);
                    }
                    _ => rays.push([f32::NAN; 2]),
                }
            }
        }
        if !(min[0] < max[0] && min[1] < max[1]) {
            return Err(SensorError::Calibration(format!(
                "{what} camera: no pixel unprojects to a ray"
            )));
        }
        let (fx, fy) = (intrinsics.fx, intrinsics.fy);
        let render_w = (fx * (max[0] - min[0]) + 2.0 * MARGIN_PX).ceil();
        let render_h = (fy * (max[1] - min[1]) + 2.0 * MARGIN_PX).ceil();
        if render_w * render_h > MAX_RENDER_SCALE * (width * height) as f32 {
            return Err(SensorError::Calibration(format!(
                "{what} camera: its rays span a {render_w}×{render_h} pinhole image, too wide for {width}×{height}"
            )));
        }
        let cx = MARGIN_PX - fx * min[0];
        let cy = MARGIN_PX - fy * min[1];
        // The renderer puts pixel centres at i + 0.5, so its principal point is the index one + 0.5.
        let pinhole = Camera::from_intrinsics(
            fx,
            fy,
            cx + 0.5,
            cy + 0.5,
            render_w as u32,
            render_h as u32,
            NEAR_M,
            FAR_M,
            GL_FROM_CV * camera_from_color,
        )
        .map_err(|e: CameraError| {
            SensorError::Calibration(format!("{what} pinhole camera: {e}"))
        })?;
        Ok(LensView {
            width,
            height,
            rays,
            pinhole,
            fx,
            fy,
            cx,
            cy,
            camera_from_color,
        })
    }

    /// Continuous pinhole index coordinates of a ray.
    pub fn pinhole_coords(&self, ray: [f32; 2]) -> [f32; 2] {
        [self.fx * ray[0] + self.cx, self.fy * ray[1] + self.cy]
    }

    /// The nearest pinhole pixel's index for a ray, `None` outside the render.
    pub fn nearest_index(&self, ray: [f32; 2]) -> Option<usize> {
        let [x, y] = self.pinhole_coords(ray);
        let (xi, yi) = (x.round(), y.round());
        let (w, h) = (self.pinhole.width as f32, self.pinhole.height as f32);
        if !(xi >= 0.0 && yi >= 0.0 && xi < w && yi < h) {
            return None;
        }
        Some(yi as usize * self.pinhole.width as usize + xi as usize)
    }

    /// A colour-frame point in this camera's frame.
    pub fn to_camera(&self, p_color: Vec3) -> Vec3 {
        self.camera_from_color.transform_point3(p_color)
    }
}

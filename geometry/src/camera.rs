//! A perspective render camera with an explicit OpenGL-style projection matrix.
//!
//! Conventions (DESIGN.md): right-handed, +Y up, the camera looks down its −Z axis. Clip space is
//! OpenGL's: NDC x, y, z in [−1, 1], z = −1 at the near plane. Pixels: (0, 0) is the top-left corner of
//! the top-left pixel, x right, y down, pixel (i, j) has its centre at (i + 0.5, j + 0.5); NDC x = −1
//! is pixel x 0 and NDC y = +1 is pixel y 0. "View depth" is the distance along the camera's −Z axis
//! (positive in front), which for this projection equals clip w.

use glam::{Mat4, Vec2, Vec3, Vec4};
use serde::{Deserialize, Serialize};

use crate::mesh::Aabb;

/// A pinhole camera: `clip_from_camera` (P) · `camera_from_world` (view) and a W×H viewport.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub width: u32,
    pub height: u32,
    /// The view matrix: world → camera (rigid).
    pub camera_from_world: Mat4,
    /// The projection matrix P: camera → clip.
    pub clip_from_camera: Mat4,
    pub near: f32,
    pub far: f32,
}

/// A projected point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projected {
    /// Pixel coordinates (see the module doc).
    pub pixel: Vec2,
    /// NDC z in [−1, 1] between the near and far planes.
    pub ndc_depth: f32,
    /// Distance along the camera's −Z axis.
    pub view_depth: f32,
}

/// How [`Camera::frame_face`] frames a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaceFraming {
    /// Fraction of the image height (or width, whichever is limiting) the box's cross-section spans.
    pub fill: f32,
    /// Vertical field of view. The default 14.6° is VFA's render camera (focal 1000 px at 256²).
    pub fov_y_deg: f32,
}

impl Default for FaceFraming {
    fn default() -> Self {
        FaceFraming {
            fill: 0.8,
            fov_y_deg: 2.0 * (128.0f32 / 1000.0).atan().to_degrees(),
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CameraError {
    #[error("camera parameter {what} = {value} is invalid ({expected})")]
    Invalid {
        what: &'static str,
        value: f32,
        expected: &'static str,
    },
    #[error("cannot frame an empty or non-finite bounding box")]
    EmptyBox,
}

fn check(
    what: &'static str,
    value: f32,
    ok: bool,
    expected: &'static str,
) -> Result<(), CameraError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(CameraError::Invalid {
            what,
            value,
            expected,
        })
    }
}

/// The view matrix of a camera at `eye` looking at `target` (its −Z axis points there), `up` giving
/// +Y (made perpendicular to the view axis; must not be parallel to it).
pub fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Mat4 {
    let back = (eye - target).normalize();
    let right = up.cross(back).normalize();
    let true_up = back.cross(right);
    let world_from_camera = Mat4::from_cols(
        right.extend(0.0),
        true_up.extend(0.0),
        back.extend(0.0),
        eye.extend(1.0),
    );
    world_from_camera.inverse()
}

impl Camera {
    /// OpenGL projection from pinhole intrinsics in pixels (fx, fy focal lengths, cx, cy principal
    /// point, pixel convention of the module doc). A camera-space point (x, y, z), d = −z, lands at
    /// pixel (fx·x/d + cx, cy − fy·y/d).
    #[allow(clippy::too_many_arguments)]
    pub fn projection_from_intrinsics(
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        width: u32,
        height: u32,
        near: f32,
        far: f32,
    ) -> Mat4 {
        let (w, h) = (width as f32, height as f32);
        Mat4::from_cols(
            Vec4::new(2.0 * fx / w, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 2.0 * fy / h, 0.0, 0.0),
            Vec4::new(
                (w - 2.0 * cx) / w,
                (2.0 * cy - h) / h,
                -(far + near) / (far - near),
                -1.0,
            ),
            Vec4::new(0.0, 0.0, -2.0 * far * near / (far - near), 0.0),
        )
    }

    /// A camera from intrinsics and a view matrix.
    #[allow(clippy::too_many_arguments)]
    pub fn from_intrinsics(
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        width: u32,
        height: u32,
        near: f32,
        far: f32,
        camera_from_world: Mat4,
    ) -> Result<Camera, CameraError> {
        check("width", width as f32, width > 0, "> 0")?;
        check("height", height as f32, height > 0, "> 0")?;
        check("fx", fx, fx > 0.0, "> 0")?;
        check("fy", fy, fy > 0.0, "> 0")?;
        check("cx", cx, true, "finite")?;
        check("cy", cy, true, "finite")?;
        check("near", near, near > 0.0, "> 0")?;
        check("far", far, far > near, "> near")?;
        Ok(Camera {
            width,
            height,
            camera_from_world,
            clip_from_camera: Camera::projection_from_intrinsics(
                fx, fy, cx, cy, width, height, near, far,
            ),
            near,
            far,
        })
    }

    /// A centred camera with vertical field of view `fov_y_rad` and square pixels.
    pub fn perspective(
        fov_y_rad: f32,
        width: u32,
        height: u32,
        near: f32,
        far: f32,
        camera_from_world: Mat4,
    ) -> Result<Camera, CameraError> {
        check(
            "fov_y",
            fov_y_rad,
            fov_y_rad > 0.0 && fov_y_rad < std::f32::consts::PI,
            "in (0, π)",
        )?;
        let f = 0.5 * height as f32 / (0.5 * fov_y_rad).tan();
        Camera::from_intrinsics(
            f,
            f,
            0.5 * width as f32,
            0.5 * height as f32,
            width,
            height,
            near,
            far,
            camera_from_world,
        )
    }

    /// Places a camera in front of a face-like mesh, the way a face crop of a driving video frames a
    /// face. Rule: the camera looks at the box centre along −`front` (default use: `front` = +Z, the
    /// direction the face looks), with +Y as up (the world axis most perpendicular to `front` if Y is
    /// parallel); its distance is chosen so the box's cross-section through its centre, perpendicular
    /// to the view axis, spans exactly `fill` of the image height — or of the width when that is the
    /// tighter fit — and is centred. Parts of the mesh nearer than the centre appear slightly larger.
    /// Near/far planes enclose the box's bounding sphere with margin.
    pub fn frame_face(
        bbox: &Aabb,
        front: Vec3,
        width: u32,
        height: u32,
        framing: &FaceFraming,
    ) -> Result<Camera, CameraError> {
        if bbox.is_empty()
            || !bbox.min.is_finite()
            || !bbox.max.is_finite()
            || bbox.diagonal() <= 0.0
        {
            return Err(CameraError::EmptyBox);
        }
        check(
            "fill",
            framing.fill,
            framing.fill > 0.0 && framing.fill <= 1.0,
            "in (0, 1]",
        )?;
        check("front", front.length(), front.length() > 0.0, "non-zero")?;
        let back = front.normalize();
        let up_hint = if back.cross(Vec3::Y).length() > 1e-3 {
            Vec3::Y
        } else {
            Vec3::Z
        };
        let right = up_hint.cross(back).normalize();
        let up = back.cross(right);
        let center = bbox.center();
        let (mut half_w, mut half_h) = (0.0f32, 0.0f32);
        for c in bbox.corners() {
            half_w = half_w.max((c - center).dot(right).abs());
            half_h = half_h.max((c - center).dot(up).abs());
        }
        let fov = framing.fov_y_deg.to_radians();
        check(
            "fov_y_deg",
            framing.fov_y_deg,
            fov > 0.0 && fov < std::f32::consts::PI,
            "in (0, 180)",
        )?;
        let focal = 0.5 * height as f32 / (0.5 * fov).tan();
        // Projected half extent = focal·half/distance; want fill·(size/2).
        let distance_h = focal * half_h / (framing.fill * 0.5 * height as f32);
        let distance_w = focal * half_w / (framing.fill * 0.5 * width.max(1) as f32);
        let radius = 0.5 * bbox.diagonal();
        let distance = distance_h.max(distance_w).max(1.01 * radius);
        let eye = center + back * distance;
        let camera_from_world = look_at(eye, center, up);
        let near = (distance - radius) * 0.5;
        let far = (distance + radius) * 2.0;
        Camera::perspective(fov, width, height, near, far, camera_from_world)
    }

    pub fn world_from_camera(&self) -> Mat4 {
        self.camera_from_world.inverse()
    }

    /// P⁻¹: clip → camera.
    pub fn camera_from_clip(&self) -> Mat4 {
        self.clip_from_camera.inverse()
    }

    pub fn clip_from_world(&self) -> Mat4 {
        self.clip_from_camera * self.camera_from_world
    }

    /// Camera position in world space.
    pub fn eye(&self) -> Vec3 {
        self.world_from_camera().w_axis.truncate()
    }

    pub fn ndc_to_pixel(&self, ndc: Vec2) -> Vec2 {
        Vec2::new(
            (ndc.x + 1.0) * 0.5 * self.width as f32,
            (1.0 - ndc.y) * 0.5 * self.height as f32,
        )
    }

    pub fn pixel_to_ndc(&self, pixel: Vec2) -> Vec2 {
        Vec2::new(
            2.0 * pixel.x / self.width as f32 - 1.0,
            1.0 - 2.0 * pixel.y / self.height as f32,
        )
    }

    /// Projects a world point; `None` when it is not in front of the camera (clip w ≤ 0).
    pub fn project(&self, world: Vec3) -> Option<Projected> {
        let camera = self.camera_from_world.transform_point3(world);
        let clip = self.clip_from_camera * camera.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        Some(Projected {
            pixel: self.ndc_to_pixel(ndc.truncate()),
            ndc_depth: ndc.z,
            view_depth: -camera.z,
        })
    }

    /// The camera-space point at `pixel` and `view_depth`, through P⁻¹: the NDC depth of that view
    /// depth is found by projecting (0, 0, −d), then (ndc x, ndc y, ndc z, 1) goes through P⁻¹ and
    /// the homogeneous divide.
    pub fn camera_from_image(&self, pixel: Vec2, view_depth: f32) -> Vec3 {
        let on_axis = self.clip_from_camera * Vec4::new(0.0, 0.0, -view_depth, 1.0);
        let ndc_z = on_axis.z / on_axis.w;
        let ndc = self.pixel_to_ndc(pixel);
        let h = self.camera_from_clip() * Vec4::new(ndc.x, ndc.y, ndc_z, 1.0);
        h.truncate() / h.w
    }

    /// The world point at `pixel` and `view_depth` (inverse of [`Camera::project`]).
    pub fn unproject(&self, pixel: Vec2, view_depth: f32) -> Vec3 {
        self.world_from_camera()
            .transform_point3(self.camera_from_image(pixel, view_depth))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    #[test]
    fn projection_matches_pinhole_formula() {
        // fx=100, fy=120, cx=30, cy=20 on 64×48; camera at the origin looking down −Z.
        let cam =
            Camera::from_intrinsics(100.0, 120.0, 30.0, 20.0, 64, 48, 0.1, 100.0, Mat4::IDENTITY)
                .unwrap();
        let p = Vec3::new(0.5, -0.25, -2.0);
        let got = cam.project(p).unwrap();
        // u = 100·0.5/2 + 30 = 55, v = 20 − 120·(−0.25)/2 = 35.
        assert!(
            (got.pixel - Vec2::new(55.0, 35.0)).length() < 1e-4,
            "{:?}",
            got.pixel
        );
        assert!((got.view_depth - 2.0).abs() < 1e-6);
        // OpenGL depth: (f+n)/(f−n) − 2fn/((f−n)·d).
        let expect_ndc = (100.1 / 99.9) - 2.0 * 100.0 * 0.1 / (99.9 * 2.0);
        assert!((got.ndc_depth - expect_ndc).abs() < 1e-5);
        assert!(cam.project(Vec3::new(0.0, 0.0, 1.0)).is_none());
        assert!((cam.project(Vec3::new(0.0, 0.0, -0.1)).unwrap().ndc_depth + 1.0).abs() < 1e-5);
    }

    #[test]
    fn unproject_inverts_project() {
        let view = look_at(Vec3::new(1.0, 2.0, 5.0), Vec3::new(0.0, 0.5, 0.0), Vec3::Y);
        let cam = Camera::perspective(0.7, 320, 240, 0.5, 50.0, view).unwrap();
        for p in [
            Vec3::ZERO,
            Vec3::new(0.3, -0.2, 0.4),
            Vec3::new(-1.0, 1.0, -1.0),
        ] {
            let q = cam.project(p).unwrap();
            let back = cam.unproject(q.pixel, q.view_depth);
            assert!((back - p).length() < 1e-4, "{p} -> {back}");
        }
        assert!((cam.eye() - Vec3::new(1.0, 2.0, 5.0)).length() < 1e-5);
    }

    #[test]
    fn frame_face_centres_and_fills() {
        let bbox = Aabb {
            min: Vec3::new(-7.7, -9.4, -2.4),
            max: Vec3::new(7.7, 8.3, 7.6),
        };
        let framing = FaceFraming::default();
        let cam = Camera::frame_face(&bbox, Vec3::Z, 256, 256, &framing).unwrap();
        let c = bbox.center();
        let centre = cam.project(c).unwrap();
        assert!((centre.pixel - Vec2::splat(128.0)).length() < 1e-3);
        // The centre cross-section's top and bottom edges land at fill·H apart, top above bottom.
        let top = cam.project(Vec3::new(c.x, bbox.max.y, c.z)).unwrap().pixel;
        let bottom = cam.project(Vec3::new(c.x, bbox.min.y, c.z)).unwrap().pixel;
        assert!(
            ((bottom.y - top.y) - 0.8 * 256.0).abs() < 1e-2,
            "{top} {bottom}"
        );
        assert!(cam.eye().z > bbox.max.z);
        let json = serde_json::to_string(&cam).unwrap();
        let back: Camera = serde_json::from_str(&json).unwrap();
        assert_eq!(back, cam);
        assert_eq!(
            Camera::frame_face(&Aabb::EMPTY, Vec3::Z, 8, 8, &framing),
            Err(CameraError::EmptyBox)
        );
    }

    #[test]
    fn frame_face_wide_box_limited_by_width() {
        let bbox = Aabb {
            min: Vec3::new(-4.0, -1.0, -1.0),
            max: Vec3::new(4.0, 1.0, 1.0),
        };
        let cam = Camera::frame_face(
            &bbox,
            Vec3::Z,
            100,
            200,
            &FaceFraming {
                fill: 0.5,
                fov_y_deg: 30.0,
            },
        )
        .unwrap();
        let left = cam.project(Vec3::new(-4.0, 0.0, 0.0)).unwrap().pixel;
        let right = cam.project(Vec3::new(4.0, 0.0, 0.0)).unwrap().pixel;
        assert!(((right.x - left.x) - 50.0).abs() < 1e-2, "{left} {right}");
    }
}

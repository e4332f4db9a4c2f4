//! The landmarker's region of interest: from a detection on the first frame, from the previous landmarks after.
//!
//! Both follow MediaPipe's face-landmarker (tasks) graph: the region is the face box, turned so the eyes are
//! level (rotation from the subject's right eye to the left eye) and enlarged 1.5× so the whole face and some
//! margin are in the 256×256 input. The landmark region is also made square on its long side; the detection
//! region is not (BlazeFace boxes are square already), as in MediaPipe.

use glam::Vec2;

use super::crop::RotatedRect;
use super::detector::{DetectorKeypoint, FaceDetection};
use super::landmarker::FaceLandmarks;
use super::landmarks::{LEFT_EYE_OUTER_CORNER, RIGHT_EYE_OUTER_CORNER};

/// Enlargement of the face box into the landmarker's region.
pub const ROI_SCALE: f32 = 1.5;

/// Angle that turns the line `from → to` (subject's right eye → left eye, left to right on a frontal image)
/// level, wrapped to [-π, π).
fn level_rotation(from: Vec2, to: Vec2) -> f32 {
    let d = to - from;
    // Image y points down, so the on-screen angle of d is atan2(-d.y, d.x); the rect turns the other way.
    let angle = -(-d.y).atan2(d.x);
    let tau = std::f32::consts::TAU;
    (angle + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI
}

fn square_scaled(center: Vec2, size: Vec2, rotation: f32) -> RotatedRect {
    let side = size.x.max(size.y) * ROI_SCALE;
    RotatedRect { center, width: side, height: side, rotation }
}

fn scaled(center: Vec2, size: Vec2, rotation: f32) -> RotatedRect {
    RotatedRect { center, width: size.x * ROI_SCALE, height: size.y * ROI_SCALE, rotation }
}

pub fn roi_from_detection(detection: &FaceDetection) -> RotatedRect {
    let rotation = level_rotation(
        detection.keypoint(DetectorKeypoint::RightEye),
        detection.keypoint(DetectorKeypoint::LeftEye),
    );
    scaled(detection.center(), detection.size(), rotation)
}

/// The next frame's region from this frame's landmarks: their box in the eye-levelled frame.
pub fn roi_from_landmarks(landmarks: &FaceLandmarks) -> Option<RotatedRect> {
    let right = landmarks.point_2d(RIGHT_EYE_OUTER_CORNER)?;
    let left = landmarks.point_2d(LEFT_EYE_OUTER_CORNER)?;
    let rotation = level_rotation(right, left);
    // Box of the points in the rotated frame, so a tilted head does not inflate it.
    let (sin, cos) = rotation.sin_cos();
    let mut min = Vec2::splat(f32::INFINITY);
    let mut max = Vec2::splat(f32::NEG_INFINITY);
    for p in &landmarks.points {
        let q = Vec2::new(cos * p.x + sin * p.y, -sin * p.x + cos * p.y);
        min = min.min(q);
        max = max.max(q);
    }
    if !(min.x.is_finite() && max.x > min.x && max.y > min.y) {
        return None;
    }
    let mid = (min + max) * 0.5;
    let center = Vec2::new(cos * mid.x - sin * mid.y, sin * mid.x + cos * mid.y);
    Some(square_scaled(center, max - min, rotation))
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;

    #[test]
    fn level_eyes_give_no_rotation_and_a_tilted_head_is_turned_back() {
        assert!(level_rotation(Vec2::new(10.0, 50.0), Vec2::new(30.0, 50.0)).abs() < 1e-6);
        // Left eye lower on screen than the right: the head is tilted clockwise on screen, the rect turns
        // clockwise too (positive) so that sampling along its +x axis follows the eye line.
        let r = level_rotation(Vec2::new(10.0, 50.0), Vec2::new(30.0, 70.0));
        assert!((r - std::f32::consts::FRAC_PI_4).abs() < 1e-6, "{r}");
        let rect = RotatedRect { center: Vec2::ZERO, width: 2.0, height: 2.0, rotation: r };
        let along = rect.to_image(Vec2::new(1.0, 0.5)) - rect.center;
        assert!((along.normalize() - Vec2::new(1.0, 1.0).normalize()).length() < 1e-5);
    }

    #[test]
    fn detection_roi_is_scaled_box() {
        let mut keypoints = [Vec2::ZERO; 6];
        keypoints[0] = Vec2::new(90.0, 100.0);
        keypoints[1] = Vec2::new(110.0, 100.0);
        let detection = FaceDetection { score: 0.9, box_min: Vec2::new(80.0, 90.0), box_max: Vec2::new(120.0, 150.0), keypoints };
        let roi = roi_from_detection(&detection);
        assert_eq!(roi.center, Vec2::new(100.0, 120.0));
        assert_eq!((roi.width, roi.height), (60.0, 90.0));
        assert!(roi.rotation.abs() < 1e-6);
    }

    #[test]
    fn landmark_roi_of_a_rotated_square_face_recovers_its_frame() {
        // 478 points on a 40×40 square centred at (200, 100), turned by 30°, eye corners on its top edge.
        let angle = 30f32.to_radians();
        let (s, c) = angle.sin_cos();
        let turn = |x: f32, y: f32| Vec3::new(200.0 + c * x - s * y, 100.0 + s * x + c * y, 0.0);
        let mut points = vec![turn(0.0, 0.0); 478];
        points[0] = turn(-20.0, -20.0);
        points[1] = turn(20.0, 20.0);
        points[RIGHT_EYE_OUTER_CORNER] = turn(-15.0, -10.0);
        points[LEFT_EYE_OUTER_CORNER] = turn(15.0, -10.0);
        let landmarks = FaceLandmarks { points, presence: 1.0, roi: RotatedRect::letterbox(1, 1) };
        let roi = roi_from_landmarks(&landmarks).unwrap();
        assert!((roi.rotation - angle).abs() < 1e-5, "{}", roi.rotation);
        assert!((roi.center - Vec2::new(200.0, 100.0)).length() < 1e-3, "{}", roi.center);
        assert!((roi.width - 60.0).abs() < 1e-3);
    }
}

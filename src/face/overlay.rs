//! Drawing a found face for people to check: box, region of interest, landmarks (lips, face oval, irises in
//! their own colours so a mirrored or upside-down result is obvious at a glance).

use glam::{Vec2, Vec3};

use super::detector::FaceDetection;
use super::landmarker::FaceLandmarks;
use super::landmarks::{FACE_OVAL, LIPS_OUTER, RIGHT_IRIS_CENTER};
use crate::viz::Canvas;

const BOX: [u8; 3] = [255, 255, 0];
const ROI: [u8; 3] = [0, 160, 255];
const MESH: [u8; 3] = [0, 255, 0];
const OVAL: [u8; 3] = [255, 160, 0];
const LIPS: [u8; 3] = [255, 0, 60];
/// The subject's right iris in cyan, the left in magenta: if they swap sides on a frontal image, the image
/// (or the model input) is mirrored.
const RIGHT_IRIS: [u8; 3] = [0, 255, 255];
const LEFT_IRIS: [u8; 3] = [255, 0, 255];

pub fn draw_detection(canvas: &mut Canvas<'_>, detection: &FaceDetection) {
    let (a, b) = (detection.box_min, detection.box_max);
    canvas.polygon(&[a, Vec2::new(b.x, a.y), b, Vec2::new(a.x, b.y)], BOX);
    for k in detection.keypoints {
        canvas.dot(k, 2, BOX);
    }
}

pub fn draw_landmarks(canvas: &mut Canvas<'_>, landmarks: &FaceLandmarks, radius: i64) {
    canvas.polygon(&landmarks.roi.corners(), ROI);
    draw_landmark_points(canvas, &landmarks.points, radius);
}

/// The 478 points (x, y in the canvas's pixels): mesh dots, face oval, outer lips, both irises.
pub fn draw_landmark_points(canvas: &mut Canvas<'_>, points: &[Vec3], radius: i64) {
    let point = |i: usize| points.get(i).map_or(Vec2::NAN, |p| p.truncate());
    for i in 0..RIGHT_IRIS_CENTER {
        canvas.dot(point(i), radius - 1, MESH);
    }
    canvas.polygon(&FACE_OVAL.map(point), OVAL);
    canvas.polygon(&LIPS_OUTER.map(point), LIPS);
    for i in 468..473 {
        canvas.dot(point(i), radius, RIGHT_IRIS);
    }
    for i in 473..478 {
        canvas.dot(point(i), radius, LEFT_IRIS);
    }
}

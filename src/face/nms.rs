//! Weighted non-maximum suppression, as MediaPipe's face detector applies it.
//!
//! Candidates are visited by descending score; every remaining candidate overlapping the best one by IoU above
//! the threshold joins its cluster, and the cluster's box and keypoints are the score-weighted mean of its
//! members (the score stays the best one's). Averaging, rather than keeping only the best box, steadies the box
//! from frame to frame, which the crop stabiliser downstream relies on.

use super::detector::FaceDetection;

/// Intersection over union of two axis-aligned boxes given as (min, max) corners.
fn iou(a: &FaceDetection, b: &FaceDetection) -> f32 {
    let (a0, a1) = (a.box_min, a.box_max);
    let (b0, b1) = (b.box_min, b.box_max);
    let w = (a1.x.min(b1.x) - a0.x.max(b0.x)).max(0.0);
    let h = (a1.y.min(b1.y) - a0.y.max(b0.y)).max(0.0);
    let inter = w * h;
    let union = (a1 - a0).element_product() + (b1 - b0).element_product() - inter;
    if union <= 0.0 {
        0.0
    } else {
        inter / union
    }
}

/// Clusters overlapping detections (IoU > `iou_threshold`) and returns one weighted detection per cluster,
/// best first.
pub fn weighted_nms(mut candidates: Vec<FaceDetection>, iou_threshold: f32) -> Vec<FaceDetection> {
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut kept = Vec::new();
    while !candidates.is_empty() {
        let best = candidates[0].clone();
        let (cluster, rest): (Vec<FaceDetection>, Vec<FaceDetection>) =
            candidates.into_iter().partition(|c| iou(&best, c) > iou_threshold);
        candidates = rest;
        // `best` overlaps itself with IoU 1, so the cluster is never empty (unless the box is degenerate).
        let members = if cluster.is_empty() { vec![best.clone()] } else { cluster };
        let total: f32 = members.iter().map(|m| m.score).sum();
        let mut merged = best.clone();
        if total > 0.0 {
            merged.box_min = members.iter().map(|m| m.box_min * m.score).sum::<glam::Vec2>() / total;
            merged.box_max = members.iter().map(|m| m.box_max * m.score).sum::<glam::Vec2>() / total;
            for k in 0..merged.keypoints.len() {
                merged.keypoints[k] = members.iter().map(|m| m.keypoints[k] * m.score).sum::<glam::Vec2>() / total;
            }
        }
        kept.push(merged);
    }
    kept
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::*;

    fn detection(min: (f32, f32), max: (f32, f32), score: f32) -> FaceDetection {
        FaceDetection {
            score,
            box_min: Vec2::new(min.0, min.1),
            box_max: Vec2::new(max.0, max.1),
            keypoints: [Vec2::new(min.0, min.1); 6],
        }
    }

    #[test]
    fn overlapping_boxes_merge_by_score_weight_and_separate_ones_stay() {
        let a = detection((0.0, 0.0), (10.0, 10.0), 0.9);
        let b = detection((1.0, 0.0), (11.0, 10.0), 0.3);
        let far = detection((50.0, 50.0), (60.0, 60.0), 0.6);
        let out = weighted_nms(vec![b, far.clone(), a], 0.3);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].score, 0.9);
        // x_min = (0·0.9 + 1·0.3) / 1.2 = 0.25
        assert!((out[0].box_min.x - 0.25).abs() < 1e-6);
        assert!((out[0].box_max.x - 10.25).abs() < 1e-6);
        assert!((out[0].keypoints[0].x - 0.25).abs() < 1e-6);
        // A cluster of one is its own weighted mean (up to rounding of x·s/s).
        assert_eq!(out[1].score, far.score);
        assert!((out[1].box_min - far.box_min).length() < 1e-5 && (out[1].box_max - far.box_max).length() < 1e-5);
    }

    #[test]
    fn iou_of_known_boxes() {
        let a = detection((0.0, 0.0), (2.0, 2.0), 1.0);
        let b = detection((1.0, 0.0), (3.0, 2.0), 1.0);
        assert!((iou(&a, &b) - 2.0 / 6.0).abs() < 1e-6);
        let c = detection((5.0, 5.0), (6.0, 6.0), 1.0);
        assert_eq!(iou(&a, &c), 0.0);
    }
}

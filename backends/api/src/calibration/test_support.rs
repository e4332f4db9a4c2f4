//! Test helpers shared by the calibration module's tests: the real calibration fixture and independent
//! f64 re-implementations of the camera model to check the f32 code against.
#![allow(clippy::unwrap_used)]

use serde_json::Value;

use super::types::{DistortionModel, Intrinsics};

/// The real pyk4a calibration.json, or `None` when the shared data is absent (see [`crate::testing`]).
pub(crate) fn real_calibration_json() -> Option<Vec<u8>> {
    crate::testing::shared_data_bytes("k4a/pyk4a-recording/calibration.json")
}

/// Parse `json`, let `edit` change the value, and serialise it again.
pub(crate) fn with_json_edit(json: &[u8], edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut value: Value = serde_json::from_slice(json).unwrap();
    edit(&mut value);
    serde_json::to_vec_pretty(&value).unwrap()
}

pub(crate) fn assert_close(actual: f32, expected: f32) {
    let tolerance = 1e-6 * expected.abs().max(1e-3);
    assert!((actual - expected).abs() <= tolerance, "{actual} != {expected} (±{tolerance})");
}

/// The distortion model written out again in f64 straight from azure-kinect.md §6.5, without sharing
/// code with `camera.rs`: normalised (x, y) → pixel.
pub(crate) fn reference_distort(k: &Intrinsics, x: f64, y: f64) -> Option<[f64; 2]> {
    let f = |v: f32| f64::from(v);
    let (xp, yp) = (x - f(k.codx), y - f(k.cody));
    let r2 = xp * xp + yp * yp;
    if r2 > f(k.metric_radius) * f(k.metric_radius) {
        return None;
    }
    let num = 1.0 + f(k.k1) * r2 + f(k.k2) * r2.powi(2) + f(k.k3) * r2.powi(3);
    let den = 1.0 + f(k.k4) * r2 + f(k.k5) * r2.powi(2) + f(k.k6) * r2.powi(3);
    let d = if den == 0.0 { num } else { num / den };
    let cross = if k.model == DistortionModel::Rational6KT { 1.0 } else { 2.0 };
    let xd = xp * d + (r2 + 2.0 * xp * xp) * f(k.p2) + cross * xp * yp * f(k.p1);
    let yd = yp * d + (r2 + 2.0 * yp * yp) * f(k.p1) + cross * xp * yp * f(k.p2);
    Some([(xd + f(k.codx)) * f(k.fx) + f(k.cx), (yd + f(k.cody)) * f(k.fy) + f(k.cy)])
}

/// Pixel → normalised ray by plain Newton iteration with a numerical Jacobian, in f64 (independent of the
/// analytic-Jacobian f32 solver under test).
pub(crate) fn reference_undistort(k: &Intrinsics, u: f64, v: f64) -> Option<[f64; 2]> {
    let mut x = (u - f64::from(k.cx)) / f64::from(k.fx);
    let mut y = (v - f64::from(k.cy)) / f64::from(k.fy);
    for _ in 0..100 {
        let p = reference_distort(k, x, y)?;
        let (ex, ey) = (u - p[0], v - p[1]);
        if ex * ex + ey * ey < 1e-20 {
            return Some([x, y]);
        }
        let h = 1e-7;
        let px = reference_distort(k, x + h, y)?;
        let py = reference_distort(k, x, y + h)?;
        let (j00, j10) = ((px[0] - p[0]) / h, (px[1] - p[1]) / h);
        let (j01, j11) = ((py[0] - p[0]) / h, (py[1] - p[1]) / h);
        let det = j00 * j11 - j01 * j10;
        x += (j11 * ex - j01 * ey) / det;
        y += (-j10 * ex + j00 * ey) / det;
    }
    let p = reference_distort(k, x, y)?;
    ((u - p[0]).powi(2) + (v - p[1]).powi(2) < 1e-12).then_some([x, y])
}

//! The Azure Kinect lens model on [`Intrinsics`]: projection of camera-frame points to pixels and its
//! iterative inverse, with libk4a's validity rules (azure-kinect.md §6.5, `intrinsic_transformation.c`).
//!
//! The rules are libk4a's (z ≤ 0, the metric radius, 20 passes, the 1e-6 px² residual); the arithmetic
//! is f64 inside, where libk4a uses f32: near the colour corners the f32 evaluation of the rational
//! polynomial is noisy at ~5e-4 px, which would make unproject∘project miss by up to ~1e-3 px.

use super::types::{DistortionModel, Intrinsics};

/// libk4a's Gauss–Newton budget for undistortion.
const MAX_UNDISTORT_PASSES: usize = 20;
/// Residual (px²) below which the solver stops early.
const CONVERGED_ERROR_PX2: f64 = 1e-22;
/// Residual (px²) above which the unprojection is declared invalid.
const VALID_ERROR_PX2: f64 = 1e-6;

/// Distorted pixel and, when asked for, d(u, v)/d(x, y) row-major.
struct Distorted {
    pixel: [f64; 2],
    jacobian: [f64; 4],
}

/// The lens parameters widened to f64: once per call, or once per camera for callers that project many
/// points ([`Projector`]).
struct Lens {
    rational_6kt: bool,
    cx: f64,
    cy: f64,
    fx: f64,
    fy: f64,
    k: [f64; 6],
    codx: f64,
    cody: f64,
    p1: f64,
    p2: f64,
    metric_radius: f64,
}

impl Lens {
    fn new(i: &Intrinsics) -> Lens {
        let f = f64::from;
        Lens {
            rational_6kt: i.model == DistortionModel::Rational6KT,
            cx: f(i.cx),
            cy: f(i.cy),
            fx: f(i.fx),
            fy: f(i.fy),
            k: [f(i.k1), f(i.k2), f(i.k3), f(i.k4), f(i.k5), f(i.k6)],
            codx: f(i.codx),
            cody: f(i.cody),
            p1: f(i.p1),
            p2: f(i.p2),
            metric_radius: f(i.metric_radius),
        }
    }

    /// (1 + k1·r² + k2·r⁴ + k3·r⁶, 1 + k4·r² + k5·r⁴ + k6·r⁶).
    fn radial_terms(&self, rs: f64) -> (f64, f64) {
        let (rss, rsc) = (rs * rs, rs * rs * rs);
        let k = &self.k;
        (1.0 + k[0] * rs + k[1] * rss + k[2] * rsc, 1.0 + k[3] * rs + k[4] * rss + k[5] * rsc)
    }

    /// libk4a's closed-form first guess: invert the rational radial factor at the distorted radius
    /// (guarding a zero numerator as libk4a does), then subtract a first-order tangential correction.
    fn initial_ray_guess(&self, pixel: [f64; 2]) -> [f64; 2] {
        let xd = (pixel[0] - self.cx) / self.fx - self.codx;
        let yd = (pixel[1] - self.cy) / self.fy - self.cody;
        let (num, den) = self.radial_terms(xd * xd + yd * yd);
        let scale = if num != 0.0 { den / num } else { den };
        let (x, y) = (xd * scale, yd * scale);
        let (two_xy, xx, yy) = (2.0 * x * y, x * x, y * y);
        let x = x - ((yy + 3.0 * xx) * self.p2 + two_xy * self.p1);
        let y = y - ((xx + 3.0 * yy) * self.p1 + two_xy * self.p2);
        [x + self.codx, y + self.cody]
    }

    /// Normalised (x, y) → pixel; `None` outside the metric radius. Brown–Conrady doubles the xp·yp
    /// tangential terms that Rational6KT takes once.
    fn distort(&self, xy: [f64; 2], with_jacobian: bool) -> Option<Distorted> {
        let xp = xy[0] - self.codx;
        let yp = xy[1] - self.cody;
        let (xp2, yp2, xyp) = (xp * xp, yp * yp, xp * yp);
        let rs = xp2 + yp2;
        if rs > self.metric_radius * self.metric_radius {
            return None;
        }
        let (a, b) = self.radial_terms(rs);
        // A zero denominator would mean a pole; libk4a then ignores the denominator.
        let bi = if b != 0.0 { 1.0 / b } else { 1.0 };
        let d = a * bi;
        let cross = if self.rational_6kt { 1.0 } else { 2.0 };
        let (p1, p2) = (self.p1, self.p2);
        let xp_d = xp * d + (rs + 2.0 * xp2) * p2 + cross * xyp * p1;
        let yp_d = yp * d + (rs + 2.0 * yp2) * p1 + cross * xyp * p2;
        let pixel = [(xp_d + self.codx) * self.fx + self.cx, (yp_d + self.cody) * self.fy + self.cy];
        if !with_jacobian {
            return Some(Distorted { pixel, jacobian: [0.0; 4] });
        }
        // d(d)/d(r²) by the quotient rule, then the chain rule through r² = xp² + yp².
        let k = &self.k;
        let rss = rs * rs;
        let dadrs = k[0] + 2.0 * k[1] * rs + 3.0 * k[2] * rss;
        let dbdrs = k[3] + 2.0 * k[4] * rs + 3.0 * k[5] * rss;
        let dddrs_2 = 2.0 * (dadrs * b - a * dbdrs) * bi * bi;
        let jacobian = [
            self.fx * (d + xp * xp * dddrs_2 + 6.0 * xp * p2 + cross * yp * p1),
            self.fx * (xyp * dddrs_2 + 2.0 * yp * p2 + cross * xp * p1),
            self.fy * (xyp * dddrs_2 + 2.0 * xp * p1 + cross * yp * p2),
            self.fy * (d + yp * yp * dddrs_2 + 6.0 * yp * p1 + cross * xp * p2),
        ];
        Some(Distorted { pixel, jacobian })
    }
}

fn project_with(lens: &Lens, point_mm: [f32; 3]) -> Option<[f32; 2]> {
    let [x, y, z] = point_mm.map(f64::from);
    if z.is_nan() || z <= 0.0 {
        return None;
    }
    let [u, v] = lens.distort([x / z, y / z], false)?.pixel;
    let pixel = [u as f32, v as f32];
    (pixel[0].is_finite() && pixel[1].is_finite()).then_some(pixel)
}

/// [`Intrinsics::project`] with the lens prepared once, for per-pixel loops (registration).
pub(crate) struct Projector {
    lens: Option<Lens>,
}

impl Projector {
    pub(crate) fn new(intrinsics: &Intrinsics) -> Projector {
        Projector { lens: intrinsics.can_project().then(|| Lens::new(intrinsics)) }
    }

    /// Exactly [`Intrinsics::project`] of the intrinsics it was made from.
    #[inline]
    pub(crate) fn project(&self, point_mm: [f32; 3]) -> Option<[f32; 2]> {
        project_with(self.lens.as_ref()?, point_mm)
    }
}

impl Intrinsics {
    /// A distortion-free pinhole camera (Brown–Conrady with every coefficient 0). Its metric radius covers
    /// twice the normalised radius of the farthest image corner, so every pixel unprojects and points a bit
    /// outside the image still project (useful when registering into it).
    pub fn pinhole(width: u32, height: u32, fx: f32, fy: f32, cx: f32, cy: f32) -> Intrinsics {
        let corner_radius = [(0.0, 0.0), (width as f32, 0.0), (0.0, height as f32), (width as f32, height as f32)]
            .iter()
            .map(|&(u, v)| (((u - 0.5 - cx) / fx).powi(2) + ((v - 0.5 - cy) / fy).powi(2)).sqrt())
            .fold(0.0_f32, f32::max);
        Intrinsics {
            model: DistortionModel::BrownConrady,
            width,
            height,
            cx,
            cy,
            fx,
            fy,
            k1: 0.0,
            k2: 0.0,
            k3: 0.0,
            k4: 0.0,
            k5: 0.0,
            k6: 0.0,
            codx: 0.0,
            cody: 0.0,
            p1: 0.0,
            p2: 0.0,
            metric_radius: if corner_radius.is_finite() { 2.0 * corner_radius.max(1.0) } else { 1.7 },
        }
    }

    /// Whether this model can project at all: libk4a supports Brown–Conrady and Rational6KT with positive
    /// focal lengths.
    pub fn can_project(&self) -> bool {
        matches!(self.model, DistortionModel::BrownConrady | DistortionModel::Rational6KT)
            && self.fx > 0.0
            && self.fy > 0.0
    }

    /// Camera-frame point (mm, or any unit) → pixel. `None` when z ≤ 0, the point lies outside the metric
    /// radius, or the model cannot project. The pixel may lie outside the image.
    pub fn project(&self, point_mm: [f32; 3]) -> Option<[f32; 2]> {
        if !self.can_project() {
            return None;
        }
        project_with(&Lens::new(self), point_mm)
    }

    /// Pixel + depth (the point's z, mm) → camera-frame point. `None` when depth is not positive and finite
    /// (libk4a: depth 0 is invalid) or the ray cannot be found (see [`Intrinsics::unproject_to_ray`]).
    pub fn unproject(&self, pixel: [f32; 2], depth_mm: f32) -> Option<[f32; 3]> {
        if !depth_mm.is_finite() || depth_mm <= 0.0 {
            return None;
        }
        let [x, y] = self.unproject_to_ray(pixel)?;
        Some([x * depth_mm, y * depth_mm, depth_mm])
    }

    /// Pixel → normalised ray (x/z, y/z). libk4a's method: a closed-form first guess, then up to 20
    /// Gauss–Newton passes on the forward model with its analytic Jacobian, keeping the best iterate and
    /// stopping as soon as the residual stops shrinking (or drops below 1e-22 px²). Invalid if any iterate
    /// leaves the metric radius or the best squared residual exceeds 1e-6 px².
    pub fn unproject_to_ray(&self, pixel: [f32; 2]) -> Option<[f32; 2]> {
        if !self.can_project() || !pixel[0].is_finite() || !pixel[1].is_finite() {
            return None;
        }
        let lens = Lens::new(self);
        let pixel = pixel.map(f64::from);
        let mut xy = lens.initial_ray_guess(pixel);
        let mut best_xy = xy;
        let mut best_err = f64::MAX;
        for pass in 0..MAX_UNDISTORT_PASSES {
            let Distorted { pixel: p, jacobian: j } = lens.distort(xy, true)?;
            let (err_x, err_y) = (pixel[0] - p[0], pixel[1] - p[1]);
            let err = err_x * err_x + err_y * err_y;
            if !err.is_finite() {
                return None;
            }
            if err >= best_err {
                // Diverging or stalled: fall back to the best iterate so far.
                break;
            }
            best_err = err;
            best_xy = xy;
            if pass + 1 == MAX_UNDISTORT_PASSES || best_err < CONVERGED_ERROR_PX2 {
                break;
            }
            let inv_det = 1.0 / (j[0] * j[3] - j[1] * j[2]);
            xy[0] += inv_det * (j[3] * err_x - j[1] * err_y);
            xy[1] += inv_det * (-j[2] * err_x + j[0] * err_y);
        }
        let ray = [best_xy[0] as f32, best_xy[1] as f32];
        (best_err <= VALID_ERROR_PX2 && ray[0].is_finite() && ray[1].is_finite()).then_some(ray)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::json::{parse_factory_json, LOCATION_COLOR, LOCATION_DEPTH};
    use super::super::test_support::{real_calibration_json, reference_distort, reference_undistort};
    use super::super::types::{ColorResolution, DepthMode};
    use super::*;

    fn real_cameras() -> Option<Vec<(&'static str, Intrinsics)>> {
        let json = real_calibration_json()?;
        let cal = parse_factory_json(&json).unwrap();
        let depth = cal.camera(LOCATION_DEPTH).unwrap().intrinsics;
        let color = cal.camera(LOCATION_COLOR).unwrap().intrinsics;
        Some(vec![
            ("depth NFOV unbinned", DepthMode::NfovUnbinned.intrinsics(&depth).unwrap()),
            ("depth WFOV 2x2", DepthMode::Wfov2x2Binned.intrinsics(&depth).unwrap()),
            ("colour 720P", ColorResolution::R720p.intrinsics(&color).unwrap()),
            ("colour 3072P", ColorResolution::R3072p.intrinsics(&color).unwrap()),
        ])
    }

    /// A pixel grid over the whole image, edges included.
    fn grid(k: &Intrinsics, steps: u32) -> impl Iterator<Item = [f32; 2]> + '_ {
        let (w, h) = (k.width as f32 - 1.0, k.height as f32 - 1.0);
        (0..=steps)
            .flat_map(move |i| (0..=steps).map(move |j| [w * i as f32 / steps as f32, h * j as f32 / steps as f32]))
    }

    #[test]
    fn shared_data_round_trip_unproject_then_project_within_1e3_px() {
        let Some(cameras) = real_cameras() else { return };
        for (name, k) in cameras {
            let (mut valid, mut total) = (0, 0);
            for pixel in grid(&k, 40) {
                total += 1;
                let Some(point) = k.unproject(pixel, 1234.0) else { continue };
                valid += 1;
                assert_eq!(point[2], 1234.0);
                let back = k.project(point).unwrap();
                let err = ((back[0] - pixel[0]).powi(2) + (back[1] - pixel[1]).powi(2)).sqrt();
                assert!(err < 1e-3, "{name}: {pixel:?} → {back:?} ({err} px)");
            }
            // NFOV and the colour modes are valid everywhere; WFOV loses only its far corners.
            let min_fraction = if name.contains("WFOV") { 0.7 } else { 0.99 };
            assert!(valid as f32 >= min_fraction * total as f32, "{name}: only {valid}/{total} valid");
        }
    }

    #[test]
    fn shared_data_project_matches_f64_reference() {
        let Some(cameras) = real_cameras() else { return };
        for (name, k) in cameras {
            for &(x, y, z) in
                &[(0.0, 0.0, 1000.0), (250.0, -120.0, 800.0), (-400.0, 300.0, 700.0), (10.0, 500.0, 1500.0)]
            {
                let got = k.project([x, y, z]);
                let want = reference_distort(&k, f64::from(x) / f64::from(z), f64::from(y) / f64::from(z));
                match (got, want) {
                    (Some(g), Some(w)) => {
                        for c in 0..2 {
                            assert!((f64::from(g[c]) - w[c]).abs() < 2e-3, "{name}: {g:?} vs {w:?}");
                        }
                    }
                    (None, None) => {}
                    other => panic!("{name}: validity differs for ({x},{y},{z}): {other:?}"),
                }
            }
        }
    }

    #[test]
    fn shared_data_unproject_matches_f64_newton() {
        let Some(cameras) = real_cameras() else { return };
        for (name, k) in cameras {
            for pixel in grid(&k, 9) {
                let (Some(ray), Some(want)) =
                    (k.unproject_to_ray(pixel), reference_undistort(&k, f64::from(pixel[0]), f64::from(pixel[1])))
                else {
                    continue;
                };
                for c in 0..2 {
                    assert!((f64::from(ray[c]) - want[c]).abs() < 1e-5, "{name} {pixel:?}: {ray:?} vs {want:?}");
                }
            }
        }
    }

    #[test]
    fn shared_data_principal_point_and_known_point() {
        let Some(cameras) = real_cameras() else { return };
        let (_, k) = &cameras[0];
        // The optical axis lands on (cx, cy) — the Brown–Conrady model has no distortion at r = 0.
        assert_eq!(k.project([0.0, 0.0, 500.0]), Some([k.cx, k.cy]));
        let ray = k.unproject_to_ray([k.cx, k.cy]).unwrap();
        assert!(ray[0].abs() < 1e-7 && ray[1].abs() < 1e-7);
    }

    fn synthetic(model: DistortionModel) -> Intrinsics {
        Intrinsics {
            model,
            width: 640,
            height: 480,
            cx: 320.0,
            cy: 240.0,
            fx: 500.0,
            fy: 505.0,
            k1: 0.3,
            k2: -0.05,
            k3: 0.01,
            k4: 0.6,
            k5: 0.02,
            k6: 0.0,
            codx: 0.0,
            cody: 0.0,
            p1: 2e-3,
            p2: -3e-3,
            metric_radius: 1.2,
        }
    }

    #[test]
    fn rational_6kt_differs_only_in_the_cross_terms() {
        let bc = synthetic(DistortionModel::BrownConrady);
        let r6 = Intrinsics { codx: 0.01, cody: -0.02, ..synthetic(DistortionModel::Rational6KT) };
        for k in [bc, r6] {
            for &(x, y) in &[(0.3_f32, -0.2_f32), (-0.5, 0.4), (0.05, 0.7)] {
                let got = k.project([x * 900.0, y * 900.0, 900.0]).unwrap();
                let want = reference_distort(&k, f64::from(x), f64::from(y)).unwrap();
                assert!((f64::from(got[0]) - want[0]).abs() < 1e-3 && (f64::from(got[1]) - want[1]).abs() < 1e-3);
                let ray = k.unproject_to_ray(got).unwrap();
                assert!((ray[0] - x).abs() < 1e-5 && (ray[1] - y).abs() < 1e-5, "{:?} {ray:?}", k.model);
            }
        }
        let p_bc = bc.project([300.0, -200.0, 1000.0]).unwrap();
        let p_r6 = Intrinsics { model: DistortionModel::Rational6KT, ..bc }.project([300.0, -200.0, 1000.0]).unwrap();
        // u differs by fx·xp·yp·p1, v by fy·xp·yp·p2.
        assert!((p_bc[0] - p_r6[0] - 500.0 * 0.3 * -0.2 * 2e-3).abs() < 1e-4);
        assert!((p_bc[1] - p_r6[1] - 505.0 * 0.3 * -0.2 * -3e-3).abs() < 1e-4);
    }

    #[test]
    fn invalid_inputs_are_rejected() {
        let k = synthetic(DistortionModel::BrownConrady);
        assert_eq!(k.project([0.0, 0.0, 0.0]), None);
        assert_eq!(k.project([1.0, 1.0, -5.0]), None);
        assert_eq!(k.project([f32::NAN, 0.0, 1.0]), None);
        // Outside the metric radius 1.2 (r = 1.3).
        assert_eq!(k.project([1300.0, 0.0, 1000.0]), None);
        assert!(k.project([1100.0, 0.0, 1000.0]).is_some());
        assert_eq!(k.unproject([320.0, 240.0], 0.0), None);
        assert_eq!(k.unproject([320.0, 240.0], -1.0), None);
        assert_eq!(k.unproject([f32::NAN, 240.0], 100.0), None);
        // A pixel whose ray would need r > metric radius.
        assert_eq!(k.unproject_to_ray([320.0 + 5000.0, 240.0]), None);
        let theta = Intrinsics { model: DistortionModel::Theta, ..k };
        assert_eq!(theta.project([0.0, 0.0, 1.0]), None);
        assert_eq!(theta.unproject_to_ray([1.0, 1.0]), None);
        let zero_f = Intrinsics { fx: 0.0, ..k };
        assert_eq!(zero_f.project([0.0, 0.0, 1.0]), None);
    }

    #[test]
    fn pinhole_is_exact_and_covers_the_image() {
        let k = Intrinsics::pinhole(640, 480, 600.0, 610.0, 319.5, 239.5);
        let p = k.project([100.0, -50.0, 1000.0]).unwrap();
        assert!((p[0] - 379.5).abs() < 1e-4 && (p[1] - 209.0).abs() < 1e-4, "{p:?}");
        for pixel in grid(&k, 8) {
            let p = k.unproject(pixel, 2000.0).unwrap();
            let expect = [(pixel[0] - 319.5) / 600.0 * 2000.0, (pixel[1] - 239.5) / 610.0 * 2000.0];
            assert!((p[0] - expect[0]).abs() < 1e-3 && (p[1] - expect[1]).abs() < 1e-3);
        }
        assert!(k.metric_radius > 1.0 && k.metric_radius.is_finite());
    }
}

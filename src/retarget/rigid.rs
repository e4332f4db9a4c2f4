//! The global rigid head motion: the least-squares rotation and translation taking the tracked
//! controllers' rest positions to their moved positions (the Kabsch problem), solved with Horn's unit
//! quaternion method (Horn, "Closed-form solution of absolute orientation using unit quaternions",
//! JOSA A 4(4), 1987): the rotation is the eigenvector of the largest eigenvalue of a symmetric 4×4
//! matrix built from the cross-covariance. Unlike an SVD-based Kabsch it can never return a reflection.

use glam::{DMat3, DQuat, DVec3, Quat, Vec3, Vec3A};

/// x ↦ rotation·x + translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidMotion {
    pub rotation: Quat,
    pub translation: Vec3,
}

impl Default for RigidMotion {
    fn default() -> Self {
        RigidMotion::IDENTITY
    }
}

impl RigidMotion {
    pub const IDENTITY: RigidMotion = RigidMotion { rotation: Quat::IDENTITY, translation: Vec3::ZERO };

    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }

    /// The inverse motion.
    pub fn inverse(&self) -> RigidMotion {
        let r = self.rotation.conjugate();
        RigidMotion { rotation: r, translation: -(r * self.translation) }
    }
}

/// [`fit_rigid`], then refitted (up to 5 rounds, until it stops changing) on the inliers: the points whose
/// residual |moved − fit(rest)| is at most `inlier_factor` × the median residual (and at least `floor`, so
/// an exact rigid motion keeps every point).
///
/// Why: a plain least-squares fit takes part of a local motion as head motion — an open jaw (a third
/// of the face's controllers moving 2 cm) tilts the fitted head, and the static upper face then carries
/// a residual rotation field that the weights interpolate with their own error. The refit ignores the
/// moving part when it is a minority, so the residual is ≈ 0 where the face is still.
pub fn fit_rigid_robust(
    rest: &[Vec3],
    moved: &[Vec3A],
    use_it: impl Fn(usize) -> bool,
    inlier_factor: f32,
    floor: f32,
    residuals: &mut Vec<f32>,
) -> Option<RigidMotion> {
    let mut fit = fit_rigid(rest, moved, &use_it)?;
    // A polluted first fit spreads the local motion over all residuals, so one refit may keep some of
    // the moving points; a few rounds (each thresholding the current fit's residuals) settle it.
    for _ in 0..ROBUST_ROUNDS {
        residuals.clear();
        residuals.extend(rest.iter().zip(moved).enumerate().filter(|(i, _)| use_it(*i)).map(|(_, (&r, &m))| (Vec3::from(m) - fit.apply(r)).length()));
        if residuals.is_empty() {
            break;
        }
        let mid = residuals.len() / 2;
        let median = *residuals.select_nth_unstable_by(mid, f32::total_cmp).1;
        let threshold = (inlier_factor * median).max(floor);
        let current = fit;
        let inlier = |i: usize| use_it(i) && (Vec3::from(moved[i]) - current.apply(rest[i])).length() <= threshold;
        match fit_rigid(rest, moved, inlier) {
            Some(next) => fit = next,
            None => break,
        }
        if next_is_same(&current, &fit) {
            break;
        }
    }
    Some(fit)
}

/// Refit rounds of [`fit_rigid_robust`].
const ROBUST_ROUNDS: usize = 5;

fn next_is_same(a: &RigidMotion, b: &RigidMotion) -> bool {
    a.rotation.angle_between(b.rotation) < 1e-6 && (a.translation - b.translation).length() < 1e-6 * (1.0 + a.translation.length())
}

/// The rigid motion best mapping `rest[i]` to `moved[i]` over the indices where `use_it[i]`; `None` with
/// fewer than 3 points or when they are (nearly) collinear so the rotation is not determined.
pub fn fit_rigid(rest: &[Vec3], moved: &[Vec3A], use_it: impl Fn(usize) -> bool) -> Option<RigidMotion> {
    let (mut n, mut cr, mut cm) = (0usize, DVec3::ZERO, DVec3::ZERO);
    for (i, (r, m)) in rest.iter().zip(moved).enumerate() {
        if use_it(i) {
            n += 1;
            cr += r.as_dvec3();
            cm += Vec3::from(*m).as_dvec3();
        }
    }
    if n < 3 {
        return None;
    }
    cr /= n as f64;
    cm /= n as f64;
    // S = Σ (r − r̄)(m − m̄)ᵀ, S[a][b] = Σ r_a m_b; also the spread of r to test degeneracy.
    let mut s = [[0.0f64; 3]; 3];
    let mut spread = DMat3::ZERO;
    for (i, (r, m)) in rest.iter().zip(moved).enumerate() {
        if use_it(i) {
            let a = r.as_dvec3() - cr;
            let b = Vec3::from(*m).as_dvec3() - cm;
            let (a3, b3) = (a.to_array(), b.to_array());
            for (row, &ai) in s.iter_mut().zip(&a3) {
                for (x, &bj) in row.iter_mut().zip(&b3) {
                    *x += ai * bj;
                }
            }
            spread += DMat3::from_cols(a * a.x, a * a.y, a * a.z);
        }
    }
    // Collinear or coincident points: the second-largest spread eigenvalue vanishes. Cheap test: the
    // spread's invariant Σ of 2×2 principal minors (= λ1λ2 + λ1λ3 + λ2λ3) against its trace².
    let tr = spread.x_axis.x + spread.y_axis.y + spread.z_axis.z;
    let m2 = spread.x_axis.x * spread.y_axis.y - spread.y_axis.x * spread.x_axis.y
        + spread.x_axis.x * spread.z_axis.z - spread.z_axis.x * spread.x_axis.z
        + spread.y_axis.y * spread.z_axis.z - spread.z_axis.y * spread.y_axis.z;
    if tr.is_nan() || tr <= 0.0 || m2 <= 1e-9 * tr * tr {
        return None;
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    let nmat = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let q = largest_eigenvector(nmat);
    let rotation = DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize();
    if !rotation.is_finite() {
        return None;
    }
    let translation = cm - rotation * cr;
    Some(RigidMotion { rotation: rotation.as_quat(), translation: translation.as_vec3() })
}

/// Cyclic Jacobi eigen-decomposition of a symmetric 4×4 matrix; the eigenvector of the largest
/// eigenvalue.
// Index loops: each rotation updates entries (k, p) and (k, q) together.
#[allow(clippy::needless_range_loop)]
fn largest_eigenvector(mut a: [[f64; 4]; 4]) -> [f64; 4] {
    let mut v = [[0.0f64; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4).flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j))).map(|(i, j)| a[i][j] * a[i][j]).sum();
        let scale: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum::<f64>() + off;
        if off <= 1e-30 * scale.max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..3 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                // Rotation angle zeroing a[p][q] (Golub & Van Loan, Algorithm 8.4.1).
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let best = (0..4).fold(0, |b, i| if a[i][i] > a[b][b] { i } else { b });
    [v[0][best], v[1][best], v[2][best], v[3][best]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_known_motion() {
        let rest: Vec<Vec3> = (0..30)
            .map(|i| {
                let f = i as f32;
                Vec3::new((f * 1.3).sin() * 5.0, (f * 0.7).cos() * 6.0, (f * 2.1).sin() * 2.0 + 0.1 * f)
            })
            .collect();
        for (axis, angle) in [(Vec3::Y, 0.4f32), (Vec3::new(1.0, 2.0, -0.5).normalize(), 2.5), (Vec3::X, 3.1)] {
            let truth = RigidMotion { rotation: Quat::from_axis_angle(axis, angle), translation: Vec3::new(1.0, -2.0, 0.5) };
            let moved: Vec<Vec3A> = rest.iter().map(|&p| truth.apply(p).into()).collect();
            let fit = fit_rigid(&rest, &moved, |_| true).unwrap();
            assert!(fit.rotation.angle_between(truth.rotation) < 1e-4, "{axis} {angle}: {fit:?}");
            assert!((fit.translation - truth.translation).length() < 1e-4);
            let back = fit.inverse().apply(truth.apply(rest[3]));
            assert!((back - rest[3]).length() < 1e-4);
        }
        // Outliers excluded by the mask do not matter.
        let truth = RigidMotion { rotation: Quat::from_rotation_y(0.2), translation: Vec3::ZERO };
        let mut moved: Vec<Vec3A> = rest.iter().map(|&p| truth.apply(p).into()).collect();
        moved[5] += Vec3A::splat(50.0);
        let fit = fit_rigid(&rest, &moved, |i| i != 5).unwrap();
        assert!(fit.rotation.angle_between(truth.rotation) < 1e-4);
    }

    #[test]
    fn robust_fit_ignores_a_moving_minority() {
        // 40 points on a head-sized blob; a "jaw" (the 8 lowest) also moves 2 units down and forward on
        // top of the head motion.
        let rest: Vec<Vec3> = (0..40)
            .map(|i| {
                let f = i as f32;
                Vec3::new((f * 1.3).sin() * 5.0, (f * 0.37).cos() * 6.0, (f * 2.1).sin() * 2.0)
            })
            .collect();
        let mut order: Vec<usize> = (0..rest.len()).collect();
        order.sort_by(|&a, &b| rest[a].y.total_cmp(&rest[b].y));
        let jaw = &order[..8];
        let truth = RigidMotion { rotation: Quat::from_rotation_y(0.3), translation: Vec3::new(0.5, 0.0, -1.0) };
        let mut moved: Vec<Vec3A> = rest.iter().map(|&p| truth.apply(p).into()).collect();
        for &j in jaw {
            moved[j] += Vec3A::new(0.0, -2.0, 1.0);
        }
        let plain = fit_rigid(&rest, &moved, |_| true).unwrap();
        let mut scratch = Vec::new();
        let robust = fit_rigid_robust(&rest, &moved, |_| true, 3.0, 1e-3, &mut scratch).unwrap();
        // The plain fit absorbs part of the jaw (its translation is off by ≈ 8/40 of (0, −2, 1)); the
        // refit on the inliers recovers the head motion.
        assert!((plain.translation - truth.translation).length() > 0.3, "{plain:?}");
        assert!(robust.rotation.angle_between(truth.rotation) < 1e-4, "{robust:?}");
        assert!((robust.translation - truth.translation).length() < 1e-4, "{robust:?}");
        // An exact rigid motion keeps every point (the floor): same result as the plain fit.
        let exact: Vec<Vec3A> = rest.iter().map(|&p| truth.apply(p).into()).collect();
        let r = fit_rigid_robust(&rest, &exact, |_| true, 3.0, 1e-3, &mut scratch).unwrap();
        assert!(r.rotation.angle_between(truth.rotation) < 1e-4 && (r.translation - truth.translation).length() < 1e-4);
    }

    #[test]
    fn degenerate_sets_give_none() {
        let line: Vec<Vec3> = (0..5).map(|i| Vec3::X * i as f32).collect();
        let moved: Vec<Vec3A> = line.iter().map(|&p| p.into()).collect();
        assert!(fit_rigid(&line, &moved, |_| true).is_none());
        assert!(fit_rigid(&line[..2], &moved[..2], |_| true).is_none());
        // Identity on a non-degenerate set is the identity.
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let same: Vec<Vec3A> = tri.iter().map(|&p| p.into()).collect();
        let fit = fit_rigid(&tri, &same, |_| true).unwrap();
        assert!(fit.rotation.angle_between(Quat::IDENTITY) < 1e-5 && fit.translation.length() < 1e-6);
    }
}

//! Linear-precision blend coefficients: moving least squares (MLS) with a linear basis over a vertex's
//! own controllers and inverse-square weights.
//!
//! The paper blends controller translations with the normalised inverse-square weights themselves
//! (Shepard's method). That reproduces a constant field only: between controllers a smooth field sags
//! toward their weighted mean, and beside the last controller of a region it stays flat. On Suzanne (300
//! controllers, ≈ 1 per 4 vertices) blending even the *true* controller motion of the oracle's smile
//! that way leaves 14 % mean error.
//!
//! MLS fits, per vertex x, a translation field t(y) = t₀ + G·(y − x) to its k controllers by weighted
//! least squares with the same weights w_i, a ridge λ on the gradient G, and takes t₀:
//!
//! ```text
//!   min Σ w_i |t₀ + G·d_i − t_i|² + λ·s²|G|²,   d_i = c_i − x,   s² = Σ w_i |d_i|²
//! ```
//!
//! t₀ is linear in the t_i, so the bake stores t₀'s coefficients a_i = w_i · e₀ᵀ M⁻¹ b_i (b_i = (1, d_i/s),
//! M = Σ w_i b_i b_iᵀ + diag(0, λ, λ, λ)) in place of the weights, and the per-frame blend is unchanged:
//! same slots, same cost. The a_i sum to 1 (constants are reproduced) and, for λ → 0, linear fields too;
//! λ → ∞ gives back the inverse-square weights. s makes λ scale-free. The ridge keeps M positive
//! definite and tames the direction normal to the surface, which controllers on a surface barely span.
//!
//! The a_i may be negative. Where their negative mass Σ max(−a_i, 0) exceeds the rig's bound N the
//! ridge is raised (×4, up to [`MAX_RIDGE_STEPS`] times, then the inverse-square weights are kept), so
//! that no vertex relies on cancellation between large coefficients: controller noise is amplified at
//! most by Σ|a_i| ≤ 1 + 2N.
//!
//! Only the controller *set* of a vertex comes from the metric, so with geodesic weights a lip vertex
//! still never sees the other lip's controllers. The fit can still extrapolate the mouth corners'
//! motion onto the lips beside them, so at surface gaps the bake blends the coefficients back toward
//! the weights (`detour.rs`; the share per vertex is [`apply_linear_precision`]'s `share`).

use glam::{DMat4, DVec3, DVec4, Vec3};

use super::rig::VertexWeights;
use super::weights::UNUSED;

/// How many times the ridge is quadrupled before a vertex keeps its inverse-square weights.
pub const MAX_RIDGE_STEPS: u32 = 6;

/// What [`apply_linear_precision`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinearPrecisionReport {
    /// Vertices given MLS coefficients.
    pub vertices: usize,
    /// Of those, vertices that needed a larger ridge than asked for.
    pub raised_ridge: usize,
    /// Vertices that kept their inverse-square weights (ridge steps exhausted).
    pub kept_inverse_square: usize,
    /// Vertices whose share was below 1 (partly or wholly inverse-square: gaps and the rigid fallback).
    pub gave_way: usize,
}

/// The MLS coefficients of a vertex at `x` with controllers at `offsets[i] = c_i − x` and normalised
/// weights `w` (same length), for ridge λ = `ridge`; `None` when the weights carry no mass.
pub fn mls_coefficients(offsets: &[DVec3], w: &[f64], ridge: f64) -> Option<Vec<f64>> {
    let mass: f64 = w.iter().sum();
    if mass.is_nan() || mass <= 0.0 {
        return None;
    }
    let s2: f64 = offsets.iter().zip(w).map(|(d, &w)| w * d.length_squared()).sum::<f64>() / mass;
    if s2.is_nan() || s2 <= 0.0 {
        // Every controller on the vertex itself: nothing to fit a gradient to.
        return Some(w.iter().map(|&w| w / mass).collect());
    }
    let s = s2.sqrt();
    let basis: Vec<DVec4> = offsets.iter().map(|d| DVec4::new(1.0, d.x / s, d.y / s, d.z / s)).collect();
    let mut m = DMat4::from_diagonal(DVec4::new(0.0, ridge, ridge, ridge));
    for (b, &w) in basis.iter().zip(w) {
        m += DMat4::from_cols(*b * b.x, *b * b.y, *b * b.z, *b * b.w) * (w / mass);
    }
    let row = m.inverse().row(0);
    let a: Vec<f64> = basis.iter().zip(w).map(|(b, &w)| (w / mass) * row.dot(*b)).collect();
    a.iter().all(|x| x.is_finite()).then_some(a)
}

fn negative_mass(a: &[f64]) -> f64 {
    a.iter().map(|&x| (-x).max(0.0)).sum()
}

/// Replaces the inverse-square weights w of every vertex that has controllers with β·a + (1 − β)·w, a its
/// MLS coefficients (module doc) for ridge λ and negative-mass bound N, β its `share` (missing: 1).
/// β < 1 where MLS must give way (surface gaps, `detour.rs`); β = 0 keeps the weights (the rigid
/// per-component fallback, whose vertices must share one weight set). The blend still sums to 1, and its
/// negative mass is β times a's.
pub fn apply_linear_precision(
    weights: &mut VertexWeights,
    positions: &[Vec3],
    controller_positions: &[Vec3],
    ridge: f64,
    max_negative_mass: f64,
    share: &[f32],
) -> LinearPrecisionReport {
    let k = weights.k;
    let mut report = LinearPrecisionReport::default();
    let (mut offsets, mut w) = (Vec::with_capacity(k), Vec::with_capacity(k));
    for (v, x) in positions.iter().enumerate() {
        let beta = f64::from(share.get(v).copied().unwrap_or(1.0));
        if beta <= 0.0 {
            report.gave_way += 1;
            continue;
        }
        let slots = v * k..v * k + k;
        offsets.clear();
        w.clear();
        for (&c, &wt) in weights.controller[slots.clone()].iter().zip(&weights.weight[slots.clone()]) {
            if c == UNUSED {
                continue;
            }
            let Some(p) = controller_positions.get(c as usize) else { continue };
            offsets.push((*p - *x).as_dvec3());
            w.push(f64::from(wt));
        }
        if offsets.is_empty() {
            continue;
        }
        let mut lambda = ridge;
        let mut chosen = None;
        for step in 0..=MAX_RIDGE_STEPS {
            match mls_coefficients(&offsets, &w, lambda) {
                Some(a) if negative_mass(&a) <= max_negative_mass => {
                    chosen = Some((a, step > 0));
                    break;
                }
                _ => lambda *= 4.0,
            }
        }
        let Some((a, raised)) = chosen else {
            report.kept_inverse_square += 1;
            continue;
        };
        report.vertices += 1;
        report.raised_ridge += usize::from(raised);
        report.gave_way += usize::from(beta < 1.0);
        // Used slots come first (fill_slots), so the coefficients line up with them.
        let mut used = a.into_iter();
        for slot in slots {
            if weights.controller[slot] != UNUSED {
                let a = used.next().unwrap_or(0.0);
                weights.weight[slot] = (beta * a + (1.0 - beta) * f64::from(weights.weight[slot])) as f32;
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offsets(points: &[Vec3], x: Vec3) -> Vec<DVec3> {
        points.iter().map(|p| (*p - x).as_dvec3()).collect()
    }

    #[test]
    fn reproduces_linear_fields_where_shepard_sags() {
        // Controllers on a line at 0, 1, 3 with t(y) = y (a linear field); the vertex at 2 must get 2.
        let c = [Vec3::ZERO, Vec3::X, 3.0 * Vec3::X];
        let x = 2.0 * Vec3::X;
        let raw: Vec<f64> = c.iter().map(|p| 1.0 / f64::from(p.distance_squared(x))).collect();
        let sum: f64 = raw.iter().sum();
        let w: Vec<f64> = raw.iter().map(|r| r / sum).collect();
        let t = [0.0, 1.0, 3.0];
        let shepard: f64 = w.iter().zip(&t).map(|(w, t)| w * t).sum();
        assert!((shepard - 2.0).abs() > 0.1, "the inverse-square blend sags: {shepard}");
        let a = mls_coefficients(&offsets(&c, x), &w, 1e-9).unwrap();
        let mls: f64 = a.iter().zip(&t).map(|(a, t)| a * t).sum();
        assert!((mls - 2.0).abs() < 1e-6, "{mls}");
        assert!((a.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn large_ridge_gives_back_the_weights() {
        let c = [Vec3::ZERO, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let w = [0.5, 0.3, 0.2];
        let a = mls_coefficients(&offsets(&c, Vec3::splat(0.3)), &w, 1e9).unwrap();
        for (a, w) in a.iter().zip(w) {
            assert!((a - w).abs() < 1e-6, "{a} vs {w}");
        }
    }

    #[test]
    fn negative_mass_is_bounded_and_skipped_vertices_kept() {
        // A vertex far outside its controllers: pure extrapolation would need large opposite coefficients.
        let controllers = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let positions = vec![Vec3::new(10.0, 10.0, 0.0), Vec3::new(0.3, 0.3, 0.0)];
        let mut weights = VertexWeights { k: 3, controller: vec![0, 1, 2, 0, 1, 2], weight: vec![0.2, 0.4, 0.4, 0.5, 0.25, 0.25] };
        let report = apply_linear_precision(&mut weights, &positions, &controllers, 1e-6, 0.25, &[1.0, 0.0]);
        assert_eq!(report.vertices + report.kept_inverse_square, 1);
        assert_eq!(report.gave_way, 1);
        let a: Vec<f64> = weights.weight[0..3].iter().map(|&x| f64::from(x)).collect();
        assert!(negative_mass(&a) <= 0.25 + 1e-6, "{a:?}");
        assert!((a.iter().sum::<f64>() - 1.0).abs() < 1e-5);
        assert_eq!(&weights.weight[3..6], &[0.5, 0.25, 0.25]);
    }

    #[test]
    fn a_partial_share_blends_toward_the_weights() {
        let controllers = vec![Vec3::ZERO, Vec3::X, 3.0 * Vec3::X];
        let positions = vec![2.0 * Vec3::X];
        let w = vec![0.1, 0.6, 0.3];
        let full = {
            let mut weights = VertexWeights { k: 3, controller: vec![0, 1, 2], weight: w.clone() };
            apply_linear_precision(&mut weights, &positions, &controllers, 1e-6, 1.0, &[1.0]);
            weights.weight
        };
        let mut weights = VertexWeights { k: 3, controller: vec![0, 1, 2], weight: w.clone() };
        apply_linear_precision(&mut weights, &positions, &controllers, 1e-6, 1.0, &[0.25]);
        for i in 0..3 {
            let expected = 0.25 * full[i] + 0.75 * w[i];
            assert!((weights.weight[i] - expected).abs() < 1e-6, "{:?} vs {full:?}", weights.weight);
        }
        assert!((weights.weight.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }
}

//! Inverting the backward flow at a controller: the network gives Φ(p), the source pixel that animated
//! pixel p samples; the retarget needs the animated pixel p* where a controller's source pixel s went,
//! i.e. Φ(p*) = s. Fixed-point iteration p ← p + (s − Φ(p)) from p = s (network.md §2.3: K controllers
//! cost a few bilinear samples each instead of VFA's O(H·W) forward splat). It converges when Φ is close
//! to a translation locally (its Jacobian J has ‖I − J‖ < 1), which holds for face motion away from
//! occlusion boundaries; where it does not converge the controller is untracked.

use glam::Vec2;

use super::config::FlowInversionConfig;

/// A borrowed square flow field at pixel centres (see `AnimatedFrame`).
#[derive(Debug, Clone, Copy)]
pub struct FlowField<'a> {
    pub size: u32,
    pub flow_source_px: &'a [[f32; 2]],
}

/// The result of one inversion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inversion {
    /// Where the controller is in the animated image (pixels, centres at +0.5).
    pub pixel: Vec2,
    /// |s − Φ(pixel)| at the end, pixels.
    pub residual_px: f32,
    pub iterations: u32,
    pub converged: bool,
}

impl<'a> FlowField<'a> {
    /// `None` when the buffer length is not `size²` or the size is 0.
    pub fn new(size: u32, flow_source_px: &'a [[f32; 2]]) -> Option<FlowField<'a>> {
        (size > 0 && flow_source_px.len() == size as usize * size as usize).then_some(FlowField { size, flow_source_px })
    }

    /// Φ at a continuous pixel position, bilinear between pixel centres; positions beyond the outer
    /// centres use the border values (clamped), so the iteration can step outside and come back.
    pub fn sample(&self, p: Vec2) -> Vec2 {
        let n = self.size as usize;
        let max = (self.size - 1) as f32;
        let u = (p.x - 0.5).clamp(0.0, max);
        let v = (p.y - 0.5).clamp(0.0, max);
        let (x0, y0) = (u.floor() as usize, v.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(n - 1), (y0 + 1).min(n - 1));
        let (fx, fy) = (u - x0 as f32, v - y0 as f32);
        let at = |x: usize, y: usize| Vec2::from(self.flow_source_px.get(y * n + x).copied().unwrap_or([0.0; 2]));
        let top = at(x0, y0).lerp(at(x1, y0), fx);
        let bottom = at(x0, y1).lerp(at(x1, y1), fx);
        top.lerp(bottom, fy)
    }

    /// Solves Φ(p) = `source_px` by fixed-point iteration from `start`.
    pub fn invert(&self, source_px: Vec2, start: Vec2, config: &FlowInversionConfig) -> Inversion {
        let mut p = start;
        let mut residual = source_px - self.sample(p);
        let mut iterations = 0;
        while residual.length() > config.tolerance_px && iterations < config.max_iterations {
            p += residual;
            residual = source_px - self.sample(p);
            iterations += 1;
        }
        let residual_px = residual.length();
        Inversion { pixel: p, residual_px, iterations, converged: residual_px <= config.tolerance_px }
    }

    /// Whether a pixel position lies inside the image.
    pub fn contains(&self, p: Vec2) -> bool {
        let s = self.size as f32;
        p.x >= 0.0 && p.y >= 0.0 && p.x < s && p.y < s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(size: u32, f: impl Fn(Vec2) -> Vec2) -> Vec<[f32; 2]> {
        (0..size * size)
            .map(|i| f(Vec2::new((i % size) as f32 + 0.5, (i / size) as f32 + 0.5)).to_array())
            .collect()
    }

    #[test]
    fn identity_and_translation() {
        let cfg = FlowInversionConfig::default();
        let id = field(32, |p| p);
        let flow = FlowField::new(32, &id).unwrap();
        let s = Vec2::new(10.3, 20.7);
        assert!((flow.sample(s) - s).length() < 1e-5);
        let inv = flow.invert(s, s, &cfg);
        assert!(inv.converged && inv.iterations == 0 && inv.pixel == s);
        // Animated pixel p samples p − (3, −2): the content moved by (+3, −2).
        let shifted = field(32, |p| p - Vec2::new(3.0, -2.0));
        let flow = FlowField::new(32, &shifted).unwrap();
        let inv = flow.invert(s, s, &cfg);
        assert!(inv.converged && inv.iterations == 1, "{inv:?}");
        assert!((inv.pixel - (s + Vec2::new(3.0, -2.0))).length() < 1e-4);
        assert!(FlowField::new(31, &shifted).is_none());
    }

    #[test]
    fn converges_for_smooth_nonlinear_warp() {
        // Forward map q = F(p) = p + a·(sin(p.y/8), cos(p.x/11)) + b·(p − c); Φ = F⁻¹ is not closed form,
        // so build Φ numerically at pixel centres by Newton on F (independent of the fixed-point code),
        // then check that inverting Φ at s gives back F(s) — the analytic inverse of Φ.
        let (a, b, c) = (2.5f32, 0.04f32, Vec2::splat(48.0));
        let forward = |p: Vec2| p + a * Vec2::new((p.y / 8.0).sin(), (p.x / 11.0).cos()) + b * (p - c);
        let jac = |p: Vec2| {
            // dF/dp as columns (∂/∂x, ∂/∂y).
            (Vec2::new(1.0 + b, -a / 11.0 * (p.x / 11.0).sin()), Vec2::new(a / 8.0 * (p.y / 8.0).cos(), 1.0 + b))
        };
        let backward = |q: Vec2| {
            let mut p = q;
            for _ in 0..50 {
                let r = forward(p) - q;
                let (cx, cy) = jac(p);
                let m = glam::Mat2::from_cols(cx, cy);
                p -= m.inverse() * r;
            }
            p
        };
        let size = 96;
        let phi = field(size, backward);
        let flow = FlowField::new(size, &phi).unwrap();
        let cfg = FlowInversionConfig { max_iterations: 50, tolerance_px: 1e-3 };
        let mut worst = 0.0f32;
        for s in [Vec2::new(30.2, 40.9), Vec2::new(50.0, 50.0), Vec2::new(61.7, 33.3), Vec2::new(40.5, 62.25)] {
            let inv = flow.invert(s, s, &cfg);
            assert!(inv.converged, "{s}: {inv:?}");
            // Error is the bilinear interpolation error of Φ, a small fraction of a pixel.
            worst = worst.max((inv.pixel - forward(s)).length());
        }
        assert!(worst < 0.05, "worst inversion error {worst} px");
    }

    #[test]
    fn folded_flow_does_not_converge() {
        // Φ(p) = c − (p − c)·2: Jacobian −2, fixed-point iteration diverges.
        let c = Vec2::splat(16.0);
        let phi = field(32, |p| c - 2.0 * (p - c));
        let flow = FlowField::new(32, &phi).unwrap();
        let inv = flow.invert(Vec2::new(17.0, 15.0), Vec2::new(17.0, 15.0), &FlowInversionConfig::default());
        assert!(!inv.converged);
    }
}

//! Which controllers' motion can be trusted this frame.

use glam::Vec3A;

use super::config::JumpConfig;

/// Why a controller is (not) tracked this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControllerStatus {
    #[default]
    Tracked,
    /// The flow carried it outside the animated image.
    LeftImage,
    /// It landed on background (normalised depth −1): no depth to lift it with.
    OnBackground,
    /// The fixed-point flow inversion did not converge (fold or occlusion in Φ).
    NotConverged,
    /// Its translation is implausible next to the others (see [`mark_jumps`]).
    Jumped,
}

impl ControllerStatus {
    pub fn is_tracked(self) -> bool {
        self == ControllerStatus::Tracked
    }
}

/// Marks tracked controllers whose translation magnitude is an implausible jump: above
/// mean + k·σ over the tracked controllers *and* above the floor `min_fraction_of_head`·head size, or
/// above `max_fraction_of_head`·head size outright. One pass (statistics include the outliers, which
/// makes the test conservative). Returns how many were marked.
pub fn mark_jumps(translations: &[Vec3A], status: &mut [ControllerStatus], head_size: f32, config: &JumpConfig) -> usize {
    let (mut n, mut sum, mut sum_sq) = (0usize, 0.0f64, 0.0f64);
    for (t, s) in translations.iter().zip(status.iter()) {
        if s.is_tracked() {
            let m = f64::from(t.length());
            n += 1;
            sum += m;
            sum_sq += m * m;
        }
    }
    if n == 0 {
        return 0;
    }
    let mean = sum / n as f64;
    let sigma = (sum_sq / n as f64 - mean * mean).max(0.0).sqrt();
    let statistical = (mean + f64::from(config.sigma_factor) * sigma) as f32;
    let floor = config.min_fraction_of_head * head_size;
    let ceiling = config.max_fraction_of_head * head_size;
    let mut marked = 0;
    for (t, s) in translations.iter().zip(status.iter_mut()) {
        let m = t.length();
        if s.is_tracked() && ((m > statistical && m > floor) || m > ceiling) {
            *s = ControllerStatus::Jumped;
            marked += 1;
        }
    }
    marked
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outlier_marked_moving_region_kept() {
        let cfg = JumpConfig { sigma_factor: 3.0, min_fraction_of_head: 0.05, max_fraction_of_head: 0.3 };
        // 40 still controllers, 3 moving by 2 (a jaw: rare but plausible), one jumping by 9; head 20.
        let mut t = vec![Vec3A::ZERO; 40];
        t.extend([Vec3A::new(0.0, -2.0, 0.0); 3]);
        t.push(Vec3A::new(9.0, 0.0, 0.0));
        let mut status = vec![ControllerStatus::Tracked; t.len()];
        // The jumping one is also beyond the ceiling (0.3·20 = 6).
        assert_eq!(mark_jumps(&t, &mut status, 20.0, &cfg), 1);
        assert_eq!(status[43], ControllerStatus::Jumped);
        assert!(status[..43].iter().all(|s| s.is_tracked()));
        // Statistics alone: with 5.5 (below the ceiling) instead of 9, mean ≈ 0.26 and σ ≈ 0.94, so the
        // threshold is ≈ 3.1: the jaw's 2 stays, 5.5 is marked.
        let mut t2 = t.clone();
        t2[43] = Vec3A::new(5.5, 0.0, 0.0);
        let mut status = vec![ControllerStatus::Tracked; t.len()];
        assert_eq!(mark_jumps(&t2, &mut status, 20.0, &cfg), 1);
        assert_eq!(status[43], ControllerStatus::Jumped);
        // A uniform motion (σ = 0) is never a jump below the floor.
        let same = vec![Vec3A::splat(0.3); 10];
        let mut status = vec![ControllerStatus::Tracked; 10];
        assert_eq!(mark_jumps(&same, &mut status, 20.0, &cfg), 0);
        // Untracked controllers are ignored.
        let mut status = vec![ControllerStatus::LeftImage; 10];
        assert_eq!(mark_jumps(&same, &mut status, 0.1, &cfg), 0);
    }
}

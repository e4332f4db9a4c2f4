//! One-Euro filter (Casiez, Roussel & Vogel, "1€ Filter", CHI 2012) on controller translations: a
//! low-pass whose cutoff rises with speed, so a still face does not jitter and a fast mouth does not lag.
//!
//! Per sample: α(f_c) = 1/(1 + τ/Δt) with τ = 1/(2π f_c); the derivative is low-passed at
//! `derivative_cutoff_hz`; the value at f_c = min_cutoff + β·|ẋ|.

use glam::Vec3A;

use super::config::OneEuroConfig;

fn alpha(cutoff_hz: f32, dt_s: f32) -> f32 {
    let tau = 1.0 / (2.0 * std::f32::consts::PI * cutoff_hz);
    1.0 / (1.0 + tau / dt_s)
}

/// One filter per controller, flat arrays (no allocation per frame once sized).
#[derive(Debug, Clone, Default)]
pub struct OneEuroBank {
    value: Vec<Vec3A>,
    derivative: Vec<Vec3A>,
    primed: Vec<bool>,
    last_timestamp_ns: Option<u64>,
}

impl OneEuroBank {
    pub fn new(count: usize) -> OneEuroBank {
        OneEuroBank { value: vec![Vec3A::ZERO; count], derivative: vec![Vec3A::ZERO; count], primed: vec![false; count], last_timestamp_ns: None }
    }

    /// Forgets all history (face lost, or a new take).
    pub fn reset(&mut self) {
        self.primed.iter_mut().for_each(|p| *p = false);
        self.derivative.iter_mut().for_each(|d| *d = Vec3A::ZERO);
        self.last_timestamp_ns = None;
    }

    /// The frame interval in seconds from the timestamps, or the fallback rate when they do not advance.
    pub fn step_seconds(&mut self, timestamp_ns: u64, config: &OneEuroConfig) -> f32 {
        let fallback = 1.0 / config.fallback_rate_hz;
        let dt = match self.last_timestamp_ns {
            Some(last) if timestamp_ns > last => ((timestamp_ns - last) as f64 * 1e-9) as f32,
            _ => fallback,
        };
        self.last_timestamp_ns = Some(timestamp_ns);
        dt
    }

    /// Filters `values` in place where `update(i)`; other controllers keep their filter state (an
    /// untracked controller is not fed its untrusted motion). A controller's first sample passes through.
    pub fn filter(&mut self, values: &mut [Vec3A], dt_s: f32, config: &OneEuroConfig, update: impl Fn(usize) -> bool) {
        let a_d = alpha(config.derivative_cutoff_hz, dt_s);
        for (i, x) in values.iter_mut().enumerate().take(self.value.len()) {
            if !update(i) {
                continue;
            }
            if !self.primed[i] {
                self.primed[i] = true;
                self.value[i] = *x;
                self.derivative[i] = Vec3A::ZERO;
                continue;
            }
            let raw_derivative = (*x - self.value[i]) / dt_s;
            self.derivative[i] = self.derivative[i].lerp(raw_derivative, a_d);
            let cutoff = config.min_cutoff_hz + config.beta * self.derivative[i].length();
            self.value[i] = self.value[i].lerp(*x, alpha(cutoff, dt_s));
            *x = self.value[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_hand_computed_steps() {
        let cfg = OneEuroConfig { enabled: true, min_cutoff_hz: 1.0, beta: 0.0, derivative_cutoff_hz: 1.0, fallback_rate_hz: 10.0 };
        let mut bank = OneEuroBank::new(1);
        let dt = bank.step_seconds(0, &cfg);
        assert!((dt - 0.1).abs() < 1e-7);
        let mut x = [Vec3A::new(1.0, 0.0, 0.0)];
        bank.filter(&mut x, dt, &cfg, |_| true);
        assert_eq!(x[0].x, 1.0); // first sample passes
        // Step to 2 at Δt = 0.1 s, f_c = 1 Hz: α = 1/(1 + 1/(2π·0.1)) = 0.385869…
        let dt = bank.step_seconds(100_000_000, &cfg);
        let mut x = [Vec3A::new(2.0, 0.0, 0.0)];
        bank.filter(&mut x, dt, &cfg, |_| true);
        let a = 1.0 / (1.0 + 1.0 / (2.0 * std::f64::consts::PI * 0.1));
        assert!((f64::from(x[0].x) - (1.0 + a)).abs() < 1e-5, "{}", x[0].x);
    }

    #[test]
    fn speed_raises_cutoff_and_reset_forgets() {
        let slow = OneEuroConfig { beta: 0.0, ..OneEuroConfig::default() };
        let fast = OneEuroConfig { beta: 5.0, ..OneEuroConfig::default() };
        let run = |cfg: &OneEuroConfig| {
            let mut bank = OneEuroBank::new(1);
            let mut out = 0.0;
            for k in 0..10u64 {
                let dt = bank.step_seconds(k * 33_000_000, cfg);
                let mut x = [Vec3A::new(k as f32, 0.0, 0.0)];
                bank.filter(&mut x, dt, cfg, |_| true);
                out = x[0].x;
            }
            out
        };
        let (lag_slow, lag_fast) = (9.0 - run(&slow), 9.0 - run(&fast));
        assert!(lag_fast < 0.5 * lag_slow, "{lag_fast} vs {lag_slow}");
        let mut bank = OneEuroBank::new(2);
        let mut x = [Vec3A::ONE, Vec3A::ONE];
        bank.filter(&mut x, 0.03, &slow, |i| i == 0);
        bank.reset();
        let mut y = [Vec3A::splat(5.0), Vec3A::splat(5.0)];
        bank.filter(&mut y, 0.03, &slow, |_| true);
        assert_eq!(y[0], Vec3A::splat(5.0));
    }
}

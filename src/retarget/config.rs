//! The retarget's serde configuration (phase 1 of the two-phase config: parsed and checked, touches
//! nothing). [`RetargetConfig::validate`] reports every bad field at once.

use serde::{Deserialize, Serialize};

/// How the retarget tracks, filters and blends controller motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RetargetConfig {
    /// Remove the global rigid head motion (Kabsch on the tracked controllers) before the local blend
    /// and re-apply it after, so head turns move the whole head instead of smearing the face.
    pub rigid: bool,
    /// The rigid fit is redone on the controllers whose residual is at most this × the median residual
    /// (`rigid::fit_rigid_robust`); 0 = one plain least-squares fit. Measured on the Suzanne oracle's jaw
    /// open: 9.7 % → 6.5 % mean vertex error with 3 (the jaw no longer tilts the fitted head).
    pub rigid_inlier_factor: f32,
    pub flow: FlowInversionConfig,
    pub jump: JumpConfig,
    pub one_euro: OneEuroConfig,
    /// Smoothing passes; `None` uses the rig's (paper: 5).
    pub smoothing_passes: Option<u32>,
    /// Smoothing λ in δ ← λ·Σ w δ_j + (1 − λ)·δ; `None` uses the rig's (paper: 0.6).
    pub smoothing_lambda: Option<f32>,
    /// Below this fraction of tracked controllers the face counts as lost: the mesh holds its last
    /// good pose and the filter resets.
    pub min_tracked_fraction: f32,
}

impl Default for RetargetConfig {
    fn default() -> Self {
        RetargetConfig {
            rigid: true,
            rigid_inlier_factor: 3.0,
            flow: FlowInversionConfig::default(),
            jump: JumpConfig::default(),
            one_euro: OneEuroConfig::default(),
            smoothing_passes: None,
            smoothing_lambda: None,
            min_tracked_fraction: 0.25,
        }
    }
}

/// Fixed-point inversion of the backward flow at each controller (see `flow.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlowInversionConfig {
    pub max_iterations: u32,
    /// Converged when |s − Φ(p)| is below this many pixels.
    pub tolerance_px: f32,
}

impl Default for FlowInversionConfig {
    fn default() -> Self {
        FlowInversionConfig { max_iterations: 30, tolerance_px: 0.05 }
    }
}

/// When a controller's motion is an implausible jump (see `tracking.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JumpConfig {
    /// A controller jumped when its translation exceeds mean + `sigma_factor`·σ over the tracked
    /// controllers *and* `min_fraction_of_head` of the head size (the floor keeps a small moving region,
    /// such as the jaw alone, from being rejected by the statistic) …
    pub sigma_factor: f32,
    pub min_fraction_of_head: f32,
    /// … or when it exceeds `max_fraction_of_head` of the head size outright.
    pub max_fraction_of_head: f32,
}

impl Default for JumpConfig {
    fn default() -> Self {
        JumpConfig { sigma_factor: 3.0, min_fraction_of_head: 0.05, max_fraction_of_head: 0.3 }
    }
}

/// One-Euro filter (Casiez, Roussel & Vogel, CHI 2012) on controller translations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OneEuroConfig {
    pub enabled: bool,
    /// Cutoff at rest, Hz: lower = less jitter, more lag when still.
    pub min_cutoff_hz: f32,
    /// Speed coefficient, per avatar unit: higher = less lag in fast motion.
    pub beta: f32,
    /// Cutoff of the derivative estimate, Hz.
    pub derivative_cutoff_hz: f32,
    /// Frame interval used when timestamps do not advance (replays without timestamps), Hz.
    pub fallback_rate_hz: f32,
}

impl Default for OneEuroConfig {
    fn default() -> Self {
        OneEuroConfig { enabled: true, min_cutoff_hz: 1.5, beta: 0.5, derivative_cutoff_hz: 1.0, fallback_rate_hz: 30.0 }
    }
}

/// One bad field of a [`RetargetConfig`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("retarget.{field} = {value} is invalid ({expected})")]
pub struct ConfigProblem {
    pub field: &'static str,
    pub value: String,
    pub expected: &'static str,
}

impl RetargetConfig {
    /// Every problem of the config (empty when it is valid).
    pub fn validate(&self) -> Vec<ConfigProblem> {
        let mut problems = Vec::new();
        let mut check = |field, value: f32, ok: bool, expected| {
            if !(ok && value.is_finite()) {
                problems.push(ConfigProblem { field, value: value.to_string(), expected });
            }
        };
        check("flow.max_iterations", self.flow.max_iterations as f32, self.flow.max_iterations >= 1, ">= 1");
        check("flow.tolerance_px", self.flow.tolerance_px, self.flow.tolerance_px > 0.0, "> 0");
        check("jump.sigma_factor", self.jump.sigma_factor, self.jump.sigma_factor > 0.0, "> 0");
        check("jump.min_fraction_of_head", self.jump.min_fraction_of_head, self.jump.min_fraction_of_head >= 0.0, ">= 0");
        check(
            "jump.max_fraction_of_head",
            self.jump.max_fraction_of_head,
            self.jump.max_fraction_of_head > self.jump.min_fraction_of_head,
            "> jump.min_fraction_of_head",
        );
        let f = self.rigid_inlier_factor;
        check("rigid_inlier_factor", f, f == 0.0 || f >= 1.0, "0 (off) or >= 1");
        let e = &self.one_euro;
        check("one_euro.min_cutoff_hz", e.min_cutoff_hz, e.min_cutoff_hz > 0.0, "> 0");
        check("one_euro.beta", e.beta, e.beta >= 0.0, ">= 0");
        check("one_euro.derivative_cutoff_hz", e.derivative_cutoff_hz, e.derivative_cutoff_hz > 0.0, "> 0");
        check("one_euro.fallback_rate_hz", e.fallback_rate_hz, e.fallback_rate_hz > 0.0, "> 0");
        if let Some(l) = self.smoothing_lambda {
            check("smoothing_lambda", l, (0.0..=1.0).contains(&l), "in [0, 1]");
        }
        check(
            "min_tracked_fraction",
            self.min_tracked_fraction,
            (0.0..=1.0).contains(&self.min_tracked_fraction),
            "in [0, 1]",
        );
        problems
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_round_trips() {
        let c = RetargetConfig::default();
        assert!(c.validate().is_empty());
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<RetargetConfig>(&json).unwrap(), c);
        let partial: RetargetConfig = serde_json::from_str(r#"{"rigid": false, "one_euro": {"beta": 2.0}}"#).unwrap();
        assert!(!partial.rigid);
        assert_eq!(partial.one_euro.beta, 2.0);
        assert_eq!(partial.one_euro.min_cutoff_hz, OneEuroConfig::default().min_cutoff_hz);
        assert!(serde_json::from_str::<RetargetConfig>(r#"{"rigidd": true}"#).is_err());
    }

    #[test]
    fn all_problems_reported_at_once() {
        let mut c = RetargetConfig::default();
        c.flow.tolerance_px = 0.0;
        c.one_euro.beta = f32::NAN;
        c.smoothing_lambda = Some(1.5);
        let fields: Vec<_> = c.validate().iter().map(|p| p.field).collect();
        assert_eq!(fields, vec!["flow.tolerance_px", "one_euro.beta", "smoothing_lambda"]);
        assert!(c.validate()[0].to_string().contains("retarget.flow.tolerance_px = 0"));
    }
}

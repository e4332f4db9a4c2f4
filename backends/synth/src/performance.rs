//! Seeded, speech-like performances: what the actor does at time t, as a pure function of (seed, t).
//!
//! Every channel is built from smooth pieces so the result is continuous in t (no jumps at any time):
//! - speech: phrases of 1.5–3.5 s in 5 s slots separated by pauses; inside a phrase the jaw opens once per
//!   syllable at a slowly varying 3.3–4.7 Hz, each syllable with its own amplitude (amplitudes change only
//!   where the syllable's opening is zero), the phrase envelope ramping in and out over 150 ms;
//! - blinks: one per 4 s slot at a random time, so intervals are 2–6 s; 150 ms each (fast close, slower
//!   open), the eyes slightly asymmetric;
//! - smiles: episodes of 1.5–4 s in 40 % of 8 s slots, 0.4 s ramps;
//! - brows: a raise for emphasis in half of the phrases (0.6 s bump), rare furrows;
//! - gaze: a fixation per 1 s slot, reached by a 40 ms saccade; mostly near the camera, sometimes away;
//! - pucker / cheek puff: rare 0.8–1.5 s events (20 s slots);
//! - head pose: sums of slow value noise — yaw ±20°, pitch ±12°, roll ±6°, translation ±40 mm — around a
//!   base distance of 0.6–0.9 m, facing the colour camera (head +Y → camera −y, +Z → camera −z).

use glam::{Affine3A, Mat3, Vec2, Vec3};

use crate::frame::{Expression, HeadPose};
use crate::sensor::rng::unit;

/// Amplitudes of the head motion.
pub const MAX_YAW_DEG: f64 = 20.0;
pub const MAX_PITCH_DEG: f64 = 12.0;
pub const MAX_ROLL_DEG: f64 = 6.0;
pub const MAX_TRANSLATION_M: f64 = 0.040;

/// One seeded performance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Performance {
    pub seed: u64,
    /// Distance of the head frame's origin in front of the colour camera, metres (0.6–0.9).
    pub base_distance_m: f64,
}

// Channel ids keep the hash streams of different features apart.
const PHRASE: u64 = 1;
const SYLLABLE: u64 = 2;
const BLINK: u64 = 3;
const SMILE: u64 = 4;
const BROW: u64 = 5;
const FURROW: u64 = 6;
const GAZE: u64 = 7;
const PUCKER: u64 = 8;
const PUFF: u64 = 9;
const POSE: u64 = 10;
const RATE: u64 = 11;
const PRESS: u64 = 12;

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// 1 inside [start, end], 0 outside, with smooth ramps of `ramp` seconds inside the interval.
fn window(t: f64, start: f64, end: f64, ramp: f64) -> f64 {
    smoothstep((t - start) / ramp) * smoothstep((end - t) / ramp)
}

/// Smooth 1-D value noise in [−1, 1] (quintic interpolation of hashed lattice values, C² continuous).
fn noise(seed: u64, channel: u64, t: f64) -> f64 {
    let i = t.floor();
    let f = t - i;
    let s = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    let at = |k: f64| 2.0 * unit(&[seed, channel, k as i64 as u64]) - 1.0;
    at(i) + (at(i + 1.0) - at(i)) * s
}

/// Octaves of [`noise`] normalised to stay within [−1, 1]; `frequency` in Hz of the first octave.
fn drift(seed: u64, channel: u64, t: f64, frequency: f64) -> f64 {
    let (mut sum, mut norm, mut amplitude, mut f) = (0.0, 0.0, 1.0, frequency);
    for octave in 0..3u64 {
        sum += amplitude * noise(seed, channel * 16 + octave, t * f + 17.0 * octave as f64);
        norm += amplitude;
        amplitude *= 0.45;
        f *= 2.3;
    }
    sum / norm
}

/// An event in slot `k` of length `slot`: (start, duration, amplitude) or None.
fn slot_event(
    seed: u64,
    channel: u64,
    k: i64,
    probability: f64,
    slot: f64,
    duration: (f64, f64),
) -> Option<(f64, f64, f64)> {
    let key = k as u64;
    if unit(&[seed, channel, key, 0]) >= probability {
        return None;
    }
    let length = duration.0 + (duration.1 - duration.0) * unit(&[seed, channel, key, 1]);
    // The event fits inside its slot, so slots never overlap.
    let start = k as f64 * slot + (slot - length).max(0.0) * unit(&[seed, channel, key, 2]);
    Some((start, length, unit(&[seed, channel, key, 3])))
}

impl Performance {
    pub fn from_seed(seed: u64) -> Performance {
        Performance {
            seed,
            base_distance_m: 0.6 + 0.3 * unit(&[seed, 0xD157]),
        }
    }

    /// The expression and head pose at `t_seconds` (any real t; negative times are fine too).
    pub fn at(&self, t_seconds: f64) -> (Expression, HeadPose) {
        let t = if t_seconds.is_finite() {
            t_seconds
        } else {
            0.0
        };
        (self.expression(t), self.pose(t))
    }

    /// The speech envelope (0 in pauses, 1 mid-phrase) and the phrase slot, if inside one.
    fn phrase(&self, t: f64) -> (f64, Option<(i64, f64, f64)>) {
        const SLOT: f64 = 5.0;
        let k = (t / SLOT).floor() as i64;
        match slot_event(self.seed, PHRASE, k, 0.85, SLOT, (1.5, 3.5)) {
            Some((start, length, _)) => (
                window(t, start, start + length, 0.15),
                Some((k, start, length)),
            ),
            None => (0.0, None),
        }
    }

    fn expression(&self, t: f64) -> Expression {
        let seed = self.seed;
        let (speech, phrase) = self.phrase(t);

        // Syllables: phase of a 4 Hz oscillator whose rate wanders: the quintic noise's slope is at most
        // 1.875·2 per unit, so 0.35·noise(0.5·t) shifts the rate by at most ±0.66 Hz (3.34–4.66 Hz).
        let phase = 4.0 * t + 0.35 * noise(seed, RATE, 0.5 * t);
        let syllable = phase.floor();
        let opening = 0.5 * (1.0 - (std::f64::consts::TAU * phase).cos());
        let amplitude = 0.35 + 0.65 * unit(&[seed, SYLLABLE, syllable as i64 as u64]);
        let jaw_open = (0.03 + speech * 0.6 * amplitude * opening).clamp(0.0, 1.0);

        // Blinks: one per 4 s slot at 1–3 s into it ⇒ 2–6 s apart; close 50 ms, open 100 ms.
        let blink_shape = |t: f64| -> f64 {
            let k = (t / 4.0).floor();
            let mut v: f64 = 0.0;
            for slot in [k - 1.0, k] {
                let start = slot * 4.0 + 1.0 + 2.0 * unit(&[seed, BLINK, slot as i64 as u64]);
                let dt = t - start;
                let closing = smoothstep(dt / 0.05);
                let opening = smoothstep((0.15 - dt) / 0.10);
                v = v.max(closing.min(opening));
            }
            v
        };
        let blink = blink_shape(t);
        let asymmetry = 0.08 * unit(&[seed, BLINK, 0xA5]);

        let smile = episode(seed, SMILE, t, 8.0, 0.4, (1.5, 4.0), 0.4, (0.3, 0.9));
        let brow_raise = match phrase {
            Some((k, start, length)) if unit(&[seed, BROW, k as u64]) < 0.5 => {
                // The bump stays inside the phrase, hence inside its slot: no jump at slot boundaries.
                let centre =
                    start + 0.3 + (length - 0.6).max(0.0) * unit(&[seed, BROW, k as u64, 1]);
                let amplitude = 0.3 + 0.5 * unit(&[seed, BROW, k as u64, 2]);
                amplitude * window(t, centre - 0.3, centre + 0.3, 0.25)
            }
            _ => 0.0,
        } + 0.08 * (0.5 + 0.5 * drift(seed, BROW, t, 0.2));
        let brow_furrow = episode(seed, FURROW, t, 15.0, 0.2, (1.0, 2.5), 0.3, (0.2, 0.6));
        let pucker = episode(seed, PUCKER, t, 20.0, 0.25, (0.8, 1.5), 0.25, (0.4, 0.9));
        let cheek_puff = episode(seed, PUFF, t, 20.0, 0.25, (0.8, 1.5), 0.25, (0.4, 0.9));
        let lip_press =
            (1.0 - speech) * episode(seed, PRESS, t, 6.0, 0.3, (0.5, 1.5), 0.2, (0.2, 0.6));

        Expression {
            jaw_open: jaw_open as f32,
            smile: smile.clamp(0.0, 1.0) as f32,
            pucker: pucker.clamp(0.0, 1.0) as f32,
            lip_press: lip_press.clamp(0.0, 1.0) as f32,
            brow_raise: brow_raise.clamp(0.0, 1.0) as f32,
            brow_furrow: brow_furrow.clamp(0.0, 1.0) as f32,
            blink_left: (blink * (1.0 - asymmetry)).clamp(0.0, 1.0) as f32,
            blink_right: blink.clamp(0.0, 1.0) as f32,
            cheek_puff: cheek_puff.clamp(0.0, 1.0) as f32,
            gaze: self.gaze(t),
        }
    }

    /// A fixation per 1 s slot, reached by a 40 ms saccade somewhere in the slot's first 0.9 s.
    fn gaze(&self, t: f64) -> Vec2 {
        let seed = self.seed;
        let target = |k: i64| -> Vec2 {
            let key = k as u64;
            let (spread_x, spread_y) = if unit(&[seed, GAZE, key, 0]) < 0.6 {
                (0.06, 0.04)
            } else {
                (0.35, 0.22)
            };
            Vec2::new(
                (spread_x * (2.0 * unit(&[seed, GAZE, key, 1]) - 1.0)) as f32,
                (spread_y * (2.0 * unit(&[seed, GAZE, key, 2]) - 1.0)) as f32,
            )
        };
        let k = t.floor() as i64;
        let saccade = k as f64 + 0.86 * unit(&[seed, GAZE, k as u64, 3]);
        let s = smoothstep((t - saccade) / 0.04) as f32;
        let micro = Vec2::new(
            0.008 * drift(seed, GAZE, t, 1.5) as f32,
            0.008 * drift(seed, GAZE + 100, t, 1.5) as f32,
        );
        target(k - 1).lerp(target(k), s) + micro
    }

    fn pose(&self, t: f64) -> HeadPose {
        let seed = self.seed;
        let yaw = MAX_YAW_DEG.to_radians() * drift(seed, POSE, t, 0.07);
        let pitch = MAX_PITCH_DEG.to_radians() * drift(seed, POSE + 1, t, 0.09);
        let roll = MAX_ROLL_DEG.to_radians() * drift(seed, POSE + 2, t, 0.08);
        let translation = Vec3::new(
            (MAX_TRANSLATION_M * drift(seed, POSE + 3, t, 0.06)) as f32,
            (MAX_TRANSLATION_M * drift(seed, POSE + 4, t, 0.06)) as f32,
            (self.base_distance_m + MAX_TRANSLATION_M * drift(seed, POSE + 5, t, 0.05)) as f32,
        );
        // Head axes: yaw about +Y, pitch about +X, roll about +Z; then the frontal flip into camera axes.
        let head = Mat3::from_rotation_y(yaw as f32)
            * Mat3::from_rotation_x(pitch as f32)
            * Mat3::from_rotation_z(roll as f32);
        let frontal = Mat3::from_diagonal(Vec3::new(1.0, -1.0, -1.0));
        HeadPose {
            camera_from_head: Affine3A::from_mat3_translation(frontal * head, translation),
        }
    }
}

/// Episodic feature: in a `probability` share of `slot`-second slots, one episode with smooth ramps.
#[allow(clippy::too_many_arguments)]
fn episode(
    seed: u64,
    channel: u64,
    t: f64,
    slot: f64,
    probability: f64,
    duration: (f64, f64),
    ramp: f64,
    amplitude: (f64, f64),
) -> f64 {
    let k = (t / slot).floor() as i64;
    match slot_event(seed, channel, k, probability, slot, duration) {
        Some((start, length, a)) => {
            (amplitude.0 + (amplitude.1 - amplitude.0) * a)
                * window(t, start, start + length, ramp.min(0.5 * length))
        }
        None => 0.0,
    }
}

/// The yaw, pitch, roll (radians) of a pose's head rotation, undoing the frontal flip (for tests and
/// ground truth readers): `camera_from_head = frontal · Ry(yaw) · Rx(pitch) · Rz(roll)`.
pub fn head_angles(pose: &HeadPose) -> (f32, f32, f32) {
    let frontal = Mat3::from_diagonal(Vec3::new(1.0, -1.0, -1.0));
    let head = frontal * Mat3::from(pose.camera_from_head.matrix3);
    let (yaw, pitch, roll) = head.to_euler(glam::EulerRot::YXZ);
    (yaw, pitch, roll)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    fn fields(e: &Expression) -> [f32; 9] {
        [
            e.jaw_open,
            e.smile,
            e.pucker,
            e.lip_press,
            e.brow_raise,
            e.brow_furrow,
            e.blink_left,
            e.blink_right,
            e.cheek_puff,
        ]
    }

    const DT: f64 = 1.0 / 1000.0;

    #[test]
    fn deterministic_per_seed_and_different_across_seeds() {
        let (a, b, c) = (
            Performance::from_seed(4),
            Performance::from_seed(4),
            Performance::from_seed(5),
        );
        for i in 0..200 {
            let t = i as f64 * 0.173;
            assert_eq!(a.at(t), b.at(t));
        }
        let differs = (0..200)
            .filter(|&i| a.at(i as f64 * 0.173) != c.at(i as f64 * 0.173))
            .count();
        assert!(differs > 190);
        assert!((0.6..=0.9).contains(&a.base_distance_m));
    }

    #[test]
    fn values_stay_in_range_and_change_continuously() {
        for seed in [1, 2, 3] {
            let p = Performance::from_seed(seed);
            let (mut prev_e, mut prev_pose) = p.at(0.0);
            // 1 ms steps over 60 s: every channel moves less than its max slope × 1 ms.
            for i in 1..60_000 {
                let t = i as f64 * DT;
                let (e, pose) = p.at(t);
                for (k, (now, before)) in fields(&e).iter().zip(fields(&prev_e)).enumerate() {
                    assert!(
                        (0.0..=1.0).contains(now),
                        "seed {seed} t {t} field {k} = {now}"
                    );
                    // Steepest designed slope: a blink closing over 50 ms (smoothstep slope 1.5/0.05 = 30/s).
                    assert!(
                        (now - before).abs() <= 0.035,
                        "seed {seed} t {t} field {k} jumped {before} → {now}"
                    );
                }
                // A 40 ms saccade across at most 0.7 rad: smoothstep slope 1.5·0.7/0.04 ≈ 26 rad/s.
                assert!((e.gaze - prev_e.gaze).length() <= 0.03, "gaze jump at {t}");
                assert!(e.gaze.x.abs() <= 0.4 && e.gaze.y.abs() <= 0.3);
                let (yaw, pitch, roll) = head_angles(&pose);
                assert!(
                    yaw.abs() <= 20f32.to_radians() + 1e-4
                        && pitch.abs() <= 12f32.to_radians() + 1e-4
                        && roll.abs() <= 6f32.to_radians() + 1e-4
                );
                let trans = pose.camera_from_head.translation;
                let base = p.base_distance_m as f32;
                assert!(
                    trans.x.abs() <= 0.0401
                        && trans.y.abs() <= 0.0401
                        && (trans.z - base).abs() <= 0.0401
                );
                let step = (pose.camera_from_head.translation
                    - prev_pose.camera_from_head.translation)
                    .length();
                let turn = (Mat3::from(pose.camera_from_head.matrix3)
                    - Mat3::from(prev_pose.camera_from_head.matrix3))
                .abs()
                .to_cols_array()
                .iter()
                .fold(0f32, |a, &b| a.max(b));
                assert!(
                    step < 1e-3 && turn < 2e-3,
                    "pose jump at {t}: {step} m, {turn}"
                );
                prev_e = e;
                prev_pose = pose;
            }
        }
    }

    #[test]
    fn the_head_faces_the_camera() {
        let p = Performance::from_seed(8);
        for i in 0..300 {
            let (_, pose) = p.at(i as f64 * 0.2);
            let r = Mat3::from(pose.camera_from_head.matrix3);
            // Head +Z (out of the face) points towards the camera (camera −z) within the pose ranges, and
            // head +Y (up) points up in the image (camera −y).
            assert!(r.z_axis.z < -0.85, "{:?}", r.z_axis);
            assert!(r.y_axis.y < -0.85, "{:?}", r.y_axis);
        }
    }

    #[test]
    fn speech_blinks_and_syllables_have_the_designed_timing() {
        let p = Performance::from_seed(21);
        let duration = 300.0;
        let samples: Vec<Expression> = (0..(duration / DT) as usize)
            .map(|i| p.at(i as f64 * DT).0)
            .collect();
        // Blinks: rising crossings of 0.5; intervals 2–6 s, each closed (> 0.5) for 50–150 ms.
        let mut starts = Vec::new();
        let mut closed_ms = Vec::new();
        let mut run = 0;
        for (i, e) in samples.iter().enumerate() {
            if e.blink_right > 0.5 {
                if run == 0 {
                    starts.push(i as f64 * DT);
                }
                run += 1;
            } else if run > 0 {
                closed_ms.push(run as f64);
                run = 0;
            }
        }
        assert!(
            starts.len() > 300 / 6 && starts.len() < 300 / 2 + 2,
            "{} blinks",
            starts.len()
        );
        for w in starts.windows(2) {
            assert!(
                (1.95..=6.05).contains(&(w[1] - w[0])),
                "blink interval {}",
                w[1] - w[0]
            );
        }
        assert!(
            closed_ms.iter().all(|&ms| (50.0..=150.0).contains(&ms)),
            "{closed_ms:?}"
        );
        // Syllables: jaw-open peaks while speaking; their rate is 3–5 Hz.
        let jaw: Vec<f32> = samples.iter().map(|e| e.jaw_open).collect();
        let peaks: Vec<usize> = (1..jaw.len() - 1)
            .filter(|&i| jaw[i] > 0.15 && jaw[i] >= jaw[i - 1] && jaw[i] > jaw[i + 1])
            .collect();
        let gaps: Vec<f64> = peaks
            .windows(2)
            .map(|w| (w[1] - w[0]) as f64 * DT)
            .filter(|&g| g < 0.5)
            .collect();
        let mean_gap = gaps.iter().sum::<f64>() / gaps.len() as f64;
        assert!(
            (0.2..=0.333).contains(&mean_gap),
            "mean syllable period {mean_gap}"
        );
        assert!(
            gaps.iter().all(|&g| g >= 0.19),
            "a syllable faster than 5 Hz"
        );
        // Pauses exist: at least 15 % of the time the jaw rests.
        let resting = jaw.iter().filter(|&&j| j < 0.05).count() as f64 / jaw.len() as f64;
        assert!(resting > 0.15, "{resting}");
        // Smiles and rare events happen.
        assert!(samples.iter().any(|e| e.smile > 0.3));
        assert!(samples.iter().any(|e| e.brow_raise > 0.3));
        assert!(samples.iter().any(|e| e.pucker > 0.3 || e.cheek_puff > 0.3));
    }
}

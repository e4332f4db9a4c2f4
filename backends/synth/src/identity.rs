//! Identities drawn from a seed: face shape offsets and colours in plausible human ranges.
//!
//! Colours are chosen in sRGB (where human ranges are usually quoted) and stored in linear RGB, which is
//! what [`Identity`]'s fields hold. Skin tones interpolate along a light → dark ramp of real-skin sRGB
//! values, so every seed lands somewhere on it and the whole range is covered.

use crate::frame::Identity;

/// splitmix64 (Steele, Lea, Flood 2014): a tiny, well-mixed deterministic generator; our own code so the
/// identity drawn from a seed never changes with a dependency.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) from the top 24 bits (exactly representable in f32).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// Roughly normal (sum of three uniforms), mean 0, standard deviation `sigma`, clamped to ±3σ.
    pub fn gaussian(&mut self, sigma: f32) -> f32 {
        let s = self.unit() + self.unit() + self.unit() - 1.5;
        (s * 2.0 * sigma).clamp(-3.0 * sigma, 3.0 * sigma)
    }

    /// One entry of `items`, uniformly.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> Option<T> {
        if items.is_empty() {
            return None;
        }
        let i = (self.next_u64() % items.len() as u64) as usize;
        items.get(i).copied()
    }
}

/// sRGB transfer function, per channel: encoded [0, 1] → linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear [0, 1] → sRGB encoded.
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

fn srgb8_to_linear(rgb: [u8; 3]) -> [f32; 3] {
    rgb.map(|c| srgb_to_linear(f32::from(c) / 255.0))
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn scale3(a: [f32; 3], k: [f32; 3]) -> [f32; 3] {
    [
        (a[0] * k[0]).clamp(0.0, 1.0),
        (a[1] * k[1]).clamp(0.0, 1.0),
        (a[2] * k[2]).clamp(0.0, 1.0),
    ]
}

/// Skin tones from very light to very dark (sRGB), roughly the Monk skin-tone scale's span.
const SKIN_RAMP_SRGB: [[u8; 3]; 6] = [
    [246, 222, 204],
    [232, 190, 160],
    [205, 155, 120],
    [165, 115, 80],
    [115, 75, 50],
    [70, 45, 32],
];

const HAIR_SRGB: [[u8; 3]; 7] = [
    [25, 20, 18],    // black
    [55, 38, 28],    // dark brown
    [95, 65, 40],    // brown
    [160, 120, 70],  // dark blonde
    [215, 180, 120], // blonde
    [140, 60, 30],   // auburn / red
    [150, 145, 140], // grey
];

const IRIS_SRGB: [[u8; 3]; 6] = [
    [60, 35, 20],    // dark brown
    [100, 60, 30],   // brown
    [120, 100, 50],  // hazel
    [80, 110, 70],   // green
    [80, 120, 160],  // blue
    [110, 120, 130], // grey
];

fn skin_tone(t: f32) -> [f32; 3] {
    let x = t.clamp(0.0, 1.0) * (SKIN_RAMP_SRGB.len() - 1) as f32;
    let i = (x.floor() as usize).min(SKIN_RAMP_SRGB.len() - 2);
    let f = x - i as f32;
    let a = SKIN_RAMP_SRGB[i].map(|c| f32::from(c) / 255.0);
    let b = SKIN_RAMP_SRGB[i + 1].map(|c| f32::from(c) / 255.0);
    lerp3(a, b, f).map(srgb_to_linear)
}

impl Identity {
    /// The canonical face itself: every shape offset 0, a mid skin tone, brown hair and eyes.
    pub fn neutral() -> Identity {
        let skin = skin_tone(0.3);
        let hair = srgb8_to_linear(HAIR_SRGB[1]);
        Identity {
            seed: 0,
            scale: 1.0,
            width: 1.0,
            jaw_width: 0.0,
            chin_length: 0.0,
            nose_length: 0.0,
            nose_width: 0.0,
            eye_spacing: 0.0,
            lip_fullness: 0.0,
            brow_height: 0.0,
            skin_rgb: skin,
            lip_rgb: scale3(skin, [0.85, 0.55, 0.58]),
            iris_rgb: srgb8_to_linear(IRIS_SRGB[1]),
            hair_rgb: hair,
            brow_rgb: scale3(hair, [0.8, 0.8, 0.8]),
            hairline: 0.5,
            skin_detail: 0.5,
            held_out: false,
        }
    }

    /// A deterministic identity for `seed`. `held_out` only sets the flag: the look does not depend on it,
    /// so a seed means the same person in every split.
    pub fn from_seed(seed: u64, held_out: bool) -> Identity {
        let mut rng = SplitMix64::new(seed ^ 0x5EED_1DE7_0000_0000);
        let scale = 1.0 + rng.gaussian(0.04);
        let width = 1.0 + rng.gaussian(0.035);
        let mut offset = || rng.gaussian(0.4).clamp(-1.0, 1.0);
        let jaw_width = offset();
        let chin_length = offset();
        let nose_length = offset();
        let nose_width = offset();
        let eye_spacing = offset();
        let lip_fullness = offset();
        let brow_height = offset();
        let skin_t = rng.unit();
        let skin = skin_tone(skin_t);
        // Darker skin goes with darker hair and eyes more often; light skin draws from all colours.
        let dark = skin_t > 0.55;
        let hair_srgb = if dark {
            rng.pick(&HAIR_SRGB[..3]).unwrap_or(HAIR_SRGB[0])
        } else {
            rng.pick(&HAIR_SRGB).unwrap_or(HAIR_SRGB[1])
        };
        let iris_srgb = if dark {
            rng.pick(&IRIS_SRGB[..2]).unwrap_or(IRIS_SRGB[0])
        } else {
            rng.pick(&IRIS_SRGB).unwrap_or(IRIS_SRGB[1])
        };
        let hair = srgb8_to_linear(hair_srgb);
        // Lips: redder and a little darker than the skin; the ratio varies per person.
        let lip_k = [
            rng.range(0.78, 0.92),
            rng.range(0.45, 0.60),
            rng.range(0.48, 0.62),
        ];
        // Brows: darker than the hair, clearly darker for blond or grey hair.
        let brow_k = rng.range(0.45, 0.8);
        Identity {
            seed,
            scale,
            width,
            jaw_width,
            chin_length,
            nose_length,
            nose_width,
            eye_spacing,
            lip_fullness,
            brow_height,
            skin_rgb: skin,
            lip_rgb: scale3(skin, lip_k),
            iris_rgb: srgb8_to_linear(iris_srgb),
            hair_rgb: hair,
            brow_rgb: scale3(hair, [brow_k; 3]),
            hairline: rng.range(0.2, 0.9),
            skin_detail: rng.range(0.2, 0.8),
            held_out,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // Reference values of splitmix64 seeded with 0 (the published first outputs).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn from_seed_is_deterministic_and_seeds_differ() {
        assert_eq!(Identity::from_seed(7, false), Identity::from_seed(7, false));
        assert_ne!(Identity::from_seed(7, false), Identity::from_seed(8, false));
        let held = Identity::from_seed(7, true);
        assert!(held.held_out);
        assert_eq!(
            Identity {
                held_out: false,
                ..held
            },
            Identity::from_seed(7, false)
        );
    }

    #[test]
    fn identities_stay_in_human_ranges_and_span_skin_tones() {
        let mut max_luma = f32::NEG_INFINITY;
        let mut min_luma = f32::INFINITY;
        for seed in 0..300 {
            let id = Identity::from_seed(seed, false);
            assert!((0.85..1.15).contains(&id.scale), "{id:?}");
            assert!((0.88..1.12).contains(&id.width), "{id:?}");
            for v in [
                id.jaw_width,
                id.chin_length,
                id.nose_length,
                id.nose_width,
                id.eye_spacing,
                id.lip_fullness,
                id.brow_height,
            ] {
                assert!((-1.0..=1.0).contains(&v));
            }
            for c in [
                id.skin_rgb,
                id.lip_rgb,
                id.iris_rgb,
                id.hair_rgb,
                id.brow_rgb,
            ] {
                assert!(c.iter().all(|x| (0.0..=1.0).contains(x)));
            }
            // Lips are redder than the skin relative to green.
            assert!(id.lip_rgb[0] / id.lip_rgb[1] > id.skin_rgb[0] / id.skin_rgb[1]);
            let luma = 0.2126 * id.skin_rgb[0] + 0.7152 * id.skin_rgb[1] + 0.0722 * id.skin_rgb[2];
            max_luma = max_luma.max(luma);
            min_luma = min_luma.min(luma);
        }
        // Linear luminance spans from very light (> 0.5) to dark (< 0.08).
        assert!(max_luma > 0.5 && min_luma < 0.08, "{max_luma} {min_luma}");
    }

    #[test]
    fn srgb_round_trip() {
        for i in 0..=20 {
            let c = i as f32 / 20.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5);
        }
        // 0.5 sRGB is 0.214 linear (standard value).
        assert!((srgb_to_linear(0.5) - 0.214_04).abs() < 1e-4);
    }
}

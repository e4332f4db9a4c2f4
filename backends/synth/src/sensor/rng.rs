//! A small seeded random source (SplitMix64) and hashing helpers, so every synthetic frame is a pure
//! function of (seed, frame index) without an external RNG crate.

/// SplitMix64's finaliser: a bijective 64-bit mix, good enough to turn counters into random bits.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A hash of several words (order matters).
pub fn hash(words: &[u64]) -> u64 {
    words
        .iter()
        .fold(0x51_7C_C1_B7_27_22_0A_95, |h, &w| mix64(h ^ mix64(w)))
}

/// A uniform in [0, 1) from a hash of `words`.
pub fn unit(words: &[u64]) -> f64 {
    (hash(words) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A sequential generator (SplitMix64).
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
}

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng { state: mix64(seed) }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.state)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal by Box–Muller (exact distribution; used for depth noise).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1], so ln is finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// An approximate standard normal from one 64-bit draw: the sum of four 16-bit uniforms (Irwin–Hall,
    /// n = 4) rescaled to unit variance. Bounded at ±3.46σ; cheap enough for per-pixel colour noise.
    pub fn normal_fast(&mut self) -> f32 {
        let r = self.next_u64();
        let sum = (r & 0xFFFF) + ((r >> 16) & 0xFFFF) + ((r >> 32) & 0xFFFF) + (r >> 48);
        // Mean of the sum is 4·(65535/2), variance 4·65536²/12.
        const MEAN: f32 = 2.0 * 65535.0;
        const INV_SD: f32 = 1.0 / (65536.0 * 0.577_350_26 * 1.0);
        (sum as f32 - MEAN) * INV_SD
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    fn moments(samples: impl Iterator<Item = f64>) -> (f64, f64) {
        let v: Vec<f64> = samples.collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        (mean, var.sqrt())
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut rng = Rng::new(7);
        let (m, s) = moments((0..200_000).map(|_| rng.normal()));
        assert!(m.abs() < 0.01 && (s - 1.0).abs() < 0.01, "{m} {s}");
        let (m, s) = moments((0..200_000).map(|_| f64::from(rng.normal_fast())));
        assert!(m.abs() < 0.01 && (s - 1.0).abs() < 0.01, "{m} {s}");
    }

    #[test]
    fn uniform_and_hash_are_deterministic_and_in_range() {
        let a: Vec<u64> = {
            let mut r = Rng::new(3);
            (0..5).map(|_| r.next_u64()).collect()
        };
        let b: Vec<u64> = {
            let mut r = Rng::new(3);
            (0..5).map(|_| r.next_u64()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(hash(&[1, 2]), hash(&[2, 1]));
        let mut r = Rng::new(9);
        let (m, _) = moments((0..100_000).map(|_| r.uniform()));
        assert!((m - 0.5).abs() < 0.005);
        assert!((0..1000).all(|i| (0.0..1.0).contains(&unit(&[i]))));
    }
}

//! Summary statistics of a depth image, the per-capture facts the replay run prints.

use serde::Serialize;

/// Statistics of the valid (non-zero) pixels of a depth image in millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DepthStats {
    pub width: u32,
    pub height: u32,
    /// Fraction of pixels with a measurement (depth > 0).
    pub valid_fraction: f64,
    pub min_mm: u16,
    pub max_mm: u16,
    pub median_mm: u16,
    /// The pixel at (width/2, height/2); 0 = no measurement.
    pub centre_mm: u16,
}

/// Computes [`DepthStats`] with a reusable histogram, so a per-frame call does not allocate.
#[derive(Debug)]
pub struct DepthStatsCalculator {
    histogram: Vec<u32>,
}

impl Default for DepthStatsCalculator {
    fn default() -> Self {
        DepthStatsCalculator { histogram: vec![0; 1 << 16] }
    }
}

impl DepthStatsCalculator {
    pub fn compute(&mut self, depth_mm: &[u16], width: u32, height: u32) -> DepthStats {
        self.histogram.iter_mut().for_each(|c| *c = 0);
        let mut valid = 0u64;
        for &d in depth_mm {
            self.histogram[d as usize] += 1;
        }
        let (mut min_mm, mut max_mm) = (0u16, 0u16);
        for (value, &count) in self.histogram.iter().enumerate().skip(1) {
            if count > 0 {
                if min_mm == 0 {
                    min_mm = value as u16;
                }
                max_mm = value as u16;
                valid += u64::from(count);
            }
        }
        // Lower median of the valid pixels.
        let mut median_mm = 0u16;
        if valid > 0 {
            let rank = (valid - 1) / 2;
            let mut seen = 0u64;
            for (value, &count) in self.histogram.iter().enumerate().skip(1) {
                seen += u64::from(count);
                if seen > rank {
                    median_mm = value as u16;
                    break;
                }
            }
        }
        let centre = (height / 2) as usize * width as usize + (width / 2) as usize;
        DepthStats {
            width,
            height,
            valid_fraction: if depth_mm.is_empty() { 0.0 } else { valid as f64 / depth_mm.len() as f64 },
            min_mm,
            max_mm,
            median_mm,
            centre_mm: depth_mm.get(centre).copied().unwrap_or(0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_against_sorting() {
        let depth: Vec<u16> = (0..1000u32).map(|i| if i % 4 == 0 { 0 } else { ((i * 7919) % 4000) as u16 }).collect();
        let stats = DepthStatsCalculator::default().compute(&depth, 40, 25);
        let mut valid: Vec<u16> = depth.iter().copied().filter(|&d| d > 0).collect();
        valid.sort_unstable();
        assert_eq!(stats.min_mm, valid[0]);
        assert_eq!(stats.max_mm, *valid.last().expect("non-empty"));
        assert_eq!(stats.median_mm, valid[(valid.len() - 1) / 2]);
        assert!((stats.valid_fraction - valid.len() as f64 / 1000.0).abs() < 1e-12);
        assert_eq!(stats.centre_mm, depth[12 * 40 + 20]);
    }

    #[test]
    fn empty_and_all_invalid() {
        let mut calc = DepthStatsCalculator::default();
        let s = calc.compute(&[0; 16], 4, 4);
        assert_eq!((s.valid_fraction, s.min_mm, s.max_mm, s.median_mm), (0.0, 0, 0, 0));
    }
}

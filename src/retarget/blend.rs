//! Per-vertex blending of controller translations and the smoothing passes (network.md §2.3 steps 6–7).
//!
//! Layout: the rig's flat k-slot arrays, sanitised once so the per-frame loops have no branches — an
//! unused or out-of-range slot points at entry 0 with weight 0 — and renormalised to sum 1. Translations
//! are `Vec3A` (16-byte, SIMD lanes) so a slot is one load and one fused multiply-add.

use glam::Vec3A;

use crate::avatar::VertexWeights;

/// A rig's weight table ready for the per-frame loops.
#[derive(Debug, Clone, Default)]
pub struct WeightTable {
    pub k: usize,
    pub index: Vec<u32>,
    pub weight: Vec<f32>,
    /// Slots that were unusable (out of range) in the rig's table, for the log.
    pub dropped_slots: usize,
}

impl WeightTable {
    /// Sanitises `w` for `rows` rows whose indices must be `< targets`. `self_index` gives the index an
    /// unused slot points at (weight 0, so any in-range index would do; the row's own vertex keeps the
    /// smoothing gather local in memory).
    pub fn new(w: &VertexWeights, rows: usize, targets: usize, self_index: impl Fn(usize) -> u32) -> WeightTable {
        let k = w.k.max(1);
        let mut index = vec![0u32; rows * k];
        let mut weight = vec![0.0f32; rows * k];
        let mut dropped_slots = 0;
        for row in 0..rows {
            let mut sum = 0.0f32;
            for slot in 0..k {
                let i = row * k + slot;
                let (c, wt) = (w.controller.get(i).copied(), w.weight.get(i).copied());
                index[i] = self_index(row).min(targets.saturating_sub(1) as u32);
                match (c, wt) {
                    (Some(c), Some(wt)) if (c as usize) < targets && wt.is_finite() && wt > 0.0 => {
                        index[i] = c;
                        weight[i] = wt;
                        sum += wt;
                    }
                    (Some(c), _) if c != u32::MAX && c as usize >= targets => dropped_slots += 1,
                    (None, _) | (_, None) if w.k > 0 => dropped_slots += 1,
                    _ => {}
                }
            }
            if sum > 0.0 {
                weight[row * k..row * k + k].iter_mut().for_each(|x| *x /= sum);
            }
        }
        WeightTable { k, index, weight, dropped_slots }
    }

    pub fn rows(&self) -> usize {
        self.index.len() / self.k
    }
}

/// δ_v = Σ w·a_c·t_c / Σ w·a_c over the vertex's controllers, `a_c` = 1 for tracked and 0 for untracked
/// controllers (`active`), i.e. the weights renormalised over the tracked ones. A vertex with no tracked
/// controller gets 0. `all_active` skips the renormalisation (the table already sums to 1).
pub fn blend(table: &WeightTable, translations: &[Vec3A], active: &[f32], all_active: bool, out: &mut [Vec3A]) {
    let k = table.k;
    let rows = table.index.chunks_exact(k).zip(table.weight.chunks_exact(k));
    if all_active {
        for (o, (idx, w)) in out.iter_mut().zip(rows) {
            let mut acc = Vec3A::ZERO;
            for (&c, &wt) in idx.iter().zip(w) {
                acc += translations[c as usize] * wt;
            }
            *o = acc;
        }
    } else {
        for (o, (idx, w)) in out.iter_mut().zip(rows) {
            let (mut acc, mut sum) = (Vec3A::ZERO, 0.0f32);
            for (&c, &wt) in idx.iter().zip(w) {
                let wa = wt * active[c as usize];
                acc += translations[c as usize] * wa;
                sum += wa;
            }
            *o = if sum > 0.0 { acc / sum } else { Vec3A::ZERO };
        }
    }
}

/// `passes` of δ ← λ·Σ_j w_ij δ_j + (1 − λ)·δ over the smoothing neighbours; `scratch` is the other
/// ping-pong buffer (same length), the result ends in `delta`.
pub fn smooth(table: &WeightTable, delta: &mut Vec<Vec3A>, scratch: &mut Vec<Vec3A>, passes: u32, lambda: f32) {
    let k = table.k;
    scratch.resize(delta.len(), Vec3A::ZERO);
    for _ in 0..passes {
        let rows = table.index.chunks_exact(k).zip(table.weight.chunks_exact(k));
        for ((o, &own), (idx, w)) in scratch.iter_mut().zip(delta.iter()).zip(rows) {
            let mut acc = Vec3A::ZERO;
            for (&j, &wt) in idx.iter().zip(w) {
                acc += delta[j as usize] * wt;
            }
            *o = acc * lambda + own * (1.0 - lambda);
        }
        std::mem::swap(delta, scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(k: usize, controller: Vec<u32>, weight: Vec<f32>, rows: usize, targets: usize) -> WeightTable {
        WeightTable::new(&VertexWeights { k, controller, weight }, rows, targets, |r| r as u32)
    }

    #[test]
    fn blend_renormalises_over_tracked() {
        // Vertex 0: controllers 0 (0.5), 1 (0.3), unused; vertex 1: controller 2 only.
        let t = table(3, vec![0, 1, u32::MAX, 2, u32::MAX, u32::MAX], vec![0.5, 0.3, 0.0, 1.0, 0.0, 0.0], 2, 3);
        assert_eq!(t.dropped_slots, 0);
        assert!((t.weight[0] - 0.625).abs() < 1e-6); // renormalised 0.5/0.8
        let tr = [Vec3A::X, Vec3A::Y, Vec3A::Z];
        let mut out = [Vec3A::ZERO; 2];
        blend(&t, &tr, &[1.0; 3], true, &mut out);
        assert!((out[0] - Vec3A::new(0.625, 0.375, 0.0)).length() < 1e-6);
        assert_eq!(out[1], Vec3A::Z);
        // Controller 1 untracked: vertex 0 follows controller 0 alone; vertex 1 loses its only one.
        blend(&t, &tr, &[1.0, 0.0, 0.0], false, &mut out);
        assert!((out[0] - Vec3A::X).length() < 1e-6);
        assert_eq!(out[1], Vec3A::ZERO);
        // Out-of-range slots are dropped, not trusted.
        let bad = table(1, vec![7], vec![1.0], 1, 3);
        assert_eq!((bad.dropped_slots, bad.weight[0]), (1, 0.0));
    }

    #[test]
    fn smoothing_pass_by_hand() {
        // Path 0-1-2, each vertex averages itself and its neighbours equally.
        let t = table(3, vec![0, 1, u32::MAX, 1, 0, 2, 2, 1, u32::MAX], vec![0.5, 0.5, 0.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.0], 3, 3);
        let mut delta = vec![Vec3A::ZERO, Vec3A::splat(3.0), Vec3A::ZERO];
        let mut scratch = Vec::new();
        smooth(&t, &mut delta, &mut scratch, 1, 0.6);
        // v0: 0.6·1.5 + 0.4·0 = 0.9; v1: 0.6·1 + 0.4·3 = 1.8.
        assert!((delta[0].x - 0.9).abs() < 1e-6 && (delta[1].x - 1.8).abs() < 1e-6 && (delta[2].x - 0.9).abs() < 1e-6);
        // A constant field is a fixed point.
        let mut c = vec![Vec3A::ONE; 3];
        smooth(&t, &mut c, &mut scratch, 5, 0.6);
        assert!(c.iter().all(|v| (*v - Vec3A::ONE).length() < 1e-6));
    }
}

//! Motion for untracked controllers, imputed from the tracked controllers around them, for rigs whose
//! blend coefficients are signed (linear-precision MLS, `avatar::linear_precision`).
//!
//! An inverse-square blend simply renormalises each vertex over its tracked controllers: a convex
//! combination, safe whatever is lost. MLS coefficients are not convex; renormalising them over a subset
//! that lost the large positive ones divides a sum of cancelling terms by a small number. Measured on the
//! oracle (MLS, canonical face; 17 of 468 controllers untracked in the head turn, 2 in jaw open): plain
//! renormalisation head turn 3.8 %, jaw open 2.3 %; renormalisation floored at half the weight 2.2 % and
//! 3.5 % (the floor damps lips whose own controller is lost); imputation below 2.7 % and 2.3 %.
//!
//! Each controller's neighbours are the controllers of its own vertex's weight row (the k nearest under
//! the rig's metric, so the mouth's other lip is never used under geodesic weights), with the row's
//! positive coefficients as weights; an untracked controller takes their weighted mean over the tracked
//! ones, and stays untracked when none is.

use glam::Vec3A;

use crate::avatar::{Rig, VertexWeights};

/// Per-controller neighbour lists, flat: controller c's `k` entries at `c*k .. c*k + k`, weight 0 for
/// unused slots.
#[derive(Debug, Clone, Default)]
pub struct ControllerNeighbours {
    k: usize,
    index: Vec<u32>,
    weight: Vec<f32>,
}

impl ControllerNeighbours {
    /// From the rig's weight rows at each controller's vertex (itself and out-of-range entries left out).
    pub fn new(rig: &Rig) -> ControllerNeighbours {
        let VertexWeights { k, controller, weight } = &rig.weights;
        let (k, count) = (*k, rig.controllers.len());
        let mut out = ControllerNeighbours { k, index: vec![0; count * k], weight: vec![0.0; count * k] };
        for (c, bound) in rig.controllers.iter().enumerate() {
            let row = bound.vertex as usize * k;
            for slot in 0..k {
                let (Some(&j), Some(&w)) = (controller.get(row + slot), weight.get(row + slot)) else { continue };
                if (j as usize) < count && j as usize != c && w.is_finite() && w > 0.0 {
                    out.index[c * k + slot] = j;
                    out.weight[c * k + slot] = w;
                }
            }
        }
        out
    }

    /// Fills `translation` of every controller with `active == 0` from its tracked neighbours and marks
    /// it active; returns how many were imputed. Neighbours are read from the tracked set as it was on
    /// entry, so the result does not depend on the order.
    pub fn impute(&self, translation: &mut [Vec3A], active: &mut [f32]) -> usize {
        let k = self.k.max(1);
        let mut imputed = Vec::new();
        for c in 0..active.len().min(translation.len()) {
            if active[c] > 0.0 {
                continue;
            }
            let (mut sum, mut mass) = (Vec3A::ZERO, 0.0f32);
            for slot in c * k..(c * k + k).min(self.index.len()) {
                let j = self.index[slot] as usize;
                let w = self.weight[slot] * active.get(j).copied().unwrap_or(0.0);
                if w > 0.0 {
                    sum += translation[j] * w;
                    mass += w;
                }
            }
            if mass > 0.0 {
                imputed.push((c, sum / mass));
            }
        }
        for &(c, t) in &imputed {
            translation[c] = t;
            active[c] = 1.0;
        }
        imputed.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn untracked_controller_takes_its_tracked_neighbours_mean() {
        // Three controllers, k = 3: controller 0's row names itself, 1 (0.3) and 2 (0.1).
        let n = ControllerNeighbours { k: 3, index: vec![0, 1, 2, 0, 0, 0, 1, 0, 0], weight: vec![0.0, 0.3, 0.1, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0] };
        let mut t = vec![Vec3A::splat(9.0), Vec3A::X, Vec3A::Y];
        let mut active = vec![0.0, 1.0, 1.0];
        assert_eq!(n.impute(&mut t, &mut active), 1);
        assert!((t[0] - (Vec3A::X * 0.3 + Vec3A::Y * 0.1) / 0.4).length() < 1e-6);
        assert_eq!(active, vec![1.0, 1.0, 1.0]);
        // Controller 1 has no neighbours: it stays untracked. Controller 2's only neighbour is untracked too.
        let mut active = vec![1.0, 0.0, 0.0];
        assert_eq!(n.impute(&mut t, &mut active), 0);
        assert_eq!(active, vec![1.0, 0.0, 0.0]);
    }
}

//! Controller weights per vertex: the k nearest controllers, inverse-square weights (paper §3.2).
//!
//! `w = 1/(d² + (ε·h)²)` over the k nearest controllers, normalised to sum 1, with h the mean edge length:
//! the regulariser is scale-free (VFA adds a raw 1e-3, which depends on the mesh's units) and keeps a
//! vertex that sits exactly on a controller finite (it gets most, not all, of its weight from it).
//!
//! Slots of a vertex are ordered by distance, nearest first, so weights are non-increasing along them.
//!
//! **Fallback** for vertices no controller reaches (geodesic distance ∞: components without a controller,
//! such as separate eyeballs): every such vertex of one component gets the *same* weights, those of the
//! component's centroid over its k Euclidean-nearest controllers. With translation-only controllers the
//! component then moves rigidly (one shared displacement) instead of being stretched.

use glam::Vec3;

use super::rig::VertexWeights;

/// Unused slot marker in [`VertexWeights`].
pub const UNUSED: u32 = u32::MAX;

/// The squared regulariser `(ε·h)²`.
pub fn regulariser_sq(epsilon_in_edge_lengths: f32, mean_edge_length: f32) -> f64 {
    let r = f64::from(epsilon_in_edge_lengths) * f64::from(mean_edge_length);
    r * r
}

/// Normalised inverse-square weights of `distances` (all finite): `w_i ∝ 1/(d_i² + reg_sq)`.
pub fn inverse_square(distances: &[f64], reg_sq: f64) -> Vec<f64> {
    let raw: Vec<f64> = distances.iter().map(|d| 1.0 / (d * d + reg_sq)).collect();
    let sum: f64 = raw.iter().sum();
    raw.into_iter().map(|w| w / sum).collect()
}

/// Fills vertex `v`'s k slots from `(distance, index)` candidates (any order; non-finite ones ignored).
/// Returns false when no candidate is finite (the slots stay unused).
pub fn fill_slots(weights: &mut VertexWeights, v: usize, candidates: &mut Vec<(f64, u32)>, reg_sq: f64) -> bool {
    let k = weights.k;
    candidates.retain(|(d, _)| d.is_finite());
    if candidates.is_empty() {
        return false;
    }
    // Ties broken by index so bakes are deterministic. Only the k nearest are sorted: a full sort of
    // every controller per vertex was 1.4 of a 6.7 s bake (100 k vertices, 468 controllers).
    let order = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    if k > 0 && candidates.len() > k {
        candidates.select_nth_unstable_by(k - 1, order);
    }
    candidates.truncate(k);
    candidates.sort_by(order);
    let distances: Vec<f64> = candidates.iter().map(|c| c.0).collect();
    let w = inverse_square(&distances, reg_sq);
    for (slot, ((_, index), w)) in candidates.iter().zip(w).enumerate() {
        weights.controller[v * k + slot] = *index;
        weights.weight[v * k + slot] = w as f32;
    }
    true
}

/// Empty weights for `vertex_count` vertices with `k` slots each.
pub fn unused_weights(vertex_count: usize, k: usize) -> VertexWeights {
    VertexWeights { k, controller: vec![UNUSED; vertex_count * k], weight: vec![0.0; vertex_count * k] }
}

/// Weights from per-controller distance fields: `fields[c][v]` is the distance from controller c to
/// vertex v (∞ where unreached). Returns the weights and the vertices no controller reaches (their
/// slots unused). Every field must have `vertex_count` entries.
pub fn nearest_controllers(fields: &[Vec<f64>], vertex_count: usize, k: usize, reg_sq: f64) -> (VertexWeights, Vec<u32>) {
    let mut weights = unused_weights(vertex_count, k);
    let mut unreached = Vec::new();
    let mut candidates = Vec::with_capacity(fields.len());
    for v in 0..vertex_count {
        candidates.clear();
        candidates.extend(fields.iter().enumerate().map(|(c, f)| (f.get(v).copied().unwrap_or(f64::INFINITY), c as u32)));
        if !fill_slots(&mut weights, v, &mut candidates, reg_sq) {
            unreached.push(v as u32);
        }
    }
    (weights, unreached)
}

/// Euclidean distance fields from controller positions to every vertex.
pub fn euclidean_fields(positions: &[Vec3], controller_positions: &[Vec3]) -> Vec<Vec<f64>> {
    controller_positions
        .iter()
        .map(|c| positions.iter().map(|p| f64::from(p.distance(*c))).collect())
        .collect()
}

/// The documented fallback (module doc): `unreached` vertices, grouped by `component[v]`, each group
/// weighted like its centroid over the k Euclidean-nearest controllers.
pub fn rigid_component_fallback(
    weights: &mut VertexWeights,
    unreached: &[u32],
    component: &[u32],
    positions: &[Vec3],
    controller_positions: &[Vec3],
    reg_sq: f64,
) {
    let k = weights.k;
    let mut groups: std::collections::BTreeMap<u32, Vec<u32>> = std::collections::BTreeMap::new();
    for &v in unreached {
        let c = component.get(v as usize).copied().unwrap_or(u32::MAX);
        groups.entry(c).or_default().push(v);
    }
    let mut candidates = Vec::with_capacity(controller_positions.len());
    for members in groups.values() {
        let centroid = members.iter().map(|&v| positions[v as usize]).sum::<Vec3>() / members.len() as f32;
        candidates.clear();
        candidates.extend(controller_positions.iter().enumerate().map(|(c, p)| (f64::from(centroid.distance(*p)), c as u32)));
        let first = members[0] as usize;
        if fill_slots(weights, first, &mut candidates, reg_sq) {
            let (ids, ws) = (weights.controller[first * k..first * k + k].to_vec(), weights.weight[first * k..first * k + k].to_vec());
            for &v in &members[1..] {
                let v = v as usize;
                weights.controller[v * k..v * k + k].copy_from_slice(&ids);
                weights.weight[v * k..v * k + k].copy_from_slice(&ws);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_square_matches_hand_values() {
        // d = 1, 2, reg² = 0.25: raw 1/1.25 = 0.8 and 1/4.25; normalised 0.8/(0.8 + 0.235294) = 0.772727.
        let w = inverse_square(&[1.0, 2.0], 0.25);
        assert!((w[0] - 0.772_727_27).abs() < 1e-6, "{w:?}");
        assert!((w[0] + w[1] - 1.0).abs() < 1e-12);
        assert!((regulariser_sq(0.5, 2.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn nearest_k_sorted_and_unreached_listed() {
        // Three controllers, four vertices; vertex 3 unreached by all.
        let inf = f64::INFINITY;
        let fields = vec![vec![0.0, 1.0, 3.0, inf], vec![2.0, 0.0, 1.0, inf], vec![5.0, 4.0, 0.5, inf]];
        let (w, unreached) = nearest_controllers(&fields, 4, 2, 0.01);
        assert_eq!(unreached, vec![3]);
        assert_eq!(&w.controller[0..2], &[0, 1]);
        assert_eq!(&w.controller[4..6], &[2, 1]);
        assert_eq!(&w.controller[6..8], &[UNUSED, UNUSED]);
        let expected0 = (1.0 / 0.01) / (1.0 / 0.01 + 1.0 / 4.01);
        assert!((f64::from(w.weight[0]) - expected0).abs() < 1e-6);
        for v in 0..3 {
            let s: f32 = w.weight[v * 2..v * 2 + 2].iter().sum();
            assert!((s - 1.0).abs() < 1e-6);
            assert!(w.weight[v * 2] >= w.weight[v * 2 + 1]);
        }
    }

    #[test]
    fn fallback_gives_a_component_one_shared_weight_set() {
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::new(10.0, 0.0, 0.0), Vec3::new(10.0, 1.0, 0.0)];
        let controllers = vec![Vec3::new(9.0, 0.5, 0.0), Vec3::new(0.0, 0.5, 0.0)];
        let mut w = unused_weights(4, 1);
        rigid_component_fallback(&mut w, &[2, 3], &[0, 0, 1, 1], &positions, &controllers, 0.0);
        assert_eq!(w.controller, vec![UNUSED, UNUSED, 0, 0]);
        assert_eq!(w.weight, vec![0.0, 0.0, 1.0, 1.0]);
    }
}

//! Smoothing neighbours: per vertex, its k nearest vertices along the mesh's edge graph (itself first, at
//! distance 0), weighted like the controllers: `w = 1/(d² + (ε·h)²)`, normalised.
//!
//! VFA takes the 10 geodesically nearest vertices, the vertex itself included, with `1/(d² + 1e-3)`; in its
//! raw units the self weight (1000) swamps the neighbours and the smoothing is nearly the identity. Here ε
//! is scale-free, ε_s·h (`RigParams::smoothing_epsilon_in_edge_lengths`, default 0.1): the self weight is
//! 1/(0.01 h²) against ≈ 1/h² for a neighbour one edge away, so a vertex keeps ≈ 90 % of its own value per
//! pass — close to VFA's behaviour. ε_s = 0.5 (a 40 % self weight) measurably blurred the controllers'
//! motion: canonical jaw open 12 % → 28 % error over 5 passes. Passes default to 0 (see `RigParams`).
//!
//! Distances are shortest edge paths (Dijkstra), not heat geodesics: one heat solve per vertex would cost
//! V solves, and for the k ≈ 10 nearest vertices (within ~2 edges) edge paths are a close upper bound.
//! Vertices whose component has fewer than k vertices leave the rest of their slots unused.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glam::Vec3;

use super::rig::VertexWeights;
use super::weights::{fill_slots, unused_weights};

/// Undirected edge graph in compressed rows: `neighbours[offsets[v]..offsets[v + 1]]` with lengths.
pub struct EdgeGraph {
    offsets: Vec<usize>,
    neighbours: Vec<(u32, f64)>,
}

impl EdgeGraph {
    /// Edges of all triangles whose indices are in range (others are skipped).
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> EdgeGraph {
        let n = positions.len();
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(triangles.len() * 6);
        for t in triangles {
            if t.iter().any(|&i| i as usize >= n) {
                continue;
            }
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a != b {
                    edges.push((a, b));
                    edges.push((b, a));
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mut offsets = vec![0usize; n + 1];
        for &(a, _) in &edges {
            offsets[a as usize + 1] += 1;
        }
        for v in 0..n {
            offsets[v + 1] += offsets[v];
        }
        let neighbours =
            edges.iter().map(|&(a, b)| (b, f64::from(positions[a as usize].distance(positions[b as usize])))).collect();
        EdgeGraph { offsets, neighbours }
    }

    /// The `k` nearest vertices of `source` (itself first) with their edge-path distances, nearest first.
    pub fn nearest(&self, source: u32, k: usize, out: &mut Vec<(f64, u32)>, heap: &mut BinaryHeap<Reverse<(Dist, u32)>>) {
        out.clear();
        heap.clear();
        heap.push(Reverse((Dist(0.0), source)));
        while let Some(Reverse((Dist(d), v))) = heap.pop() {
            if out.len() >= k {
                break;
            }
            if out.iter().any(|&(_, u)| u == v) {
                continue;
            }
            out.push((d, v));
            let (lo, hi) = (self.offsets[v as usize], self.offsets[v as usize + 1]);
            for &(u, len) in &self.neighbours[lo..hi] {
                if !out.iter().any(|&(_, w)| w == u) {
                    heap.push(Reverse((Dist(d + len), u)));
                }
            }
        }
    }
}

/// A totally ordered distance for the Dijkstra heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dist(pub f64);
impl Eq for Dist {}
impl PartialOrd for Dist {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Dist {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The smoothing neighbours of every vertex (module doc), `k` slots each; slot indices are vertices.
pub fn smoothing_neighbours(positions: &[Vec3], triangles: &[[u32; 3]], k: usize, reg_sq: f64) -> VertexWeights {
    let graph = EdgeGraph::new(positions, triangles);
    let mut weights = unused_weights(positions.len(), k);
    let (mut near, mut heap) = (Vec::with_capacity(k), BinaryHeap::new());
    for v in 0..positions.len() {
        graph.nearest(v as u32, k, &mut near, &mut heap);
        fill_slots(&mut weights, v, &mut near, reg_sq);
    }
    weights
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avatar::weights::UNUSED;

    #[test]
    fn path_neighbours_and_weights_by_hand() {
        // A strip 0-1-2-3 along x with unit spacing, plus an isolated triangle 4-5-6.
        let positions = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(0.0, 5.0, 0.0),
            Vec3::new(1.0, 5.0, 0.0),
            Vec3::new(0.0, 6.0, 0.0),
        ];
        let triangles = vec![[0, 1, 0], [1, 2, 1], [2, 3, 2], [4, 5, 6]];
        let w = smoothing_neighbours(&positions, &triangles, 4, 0.25);
        // Vertex 1: itself (0), 0 and 2 (1), 3 (2).
        assert_eq!(&w.controller[4..8], &[1, 0, 2, 3]);
        let raw = [4.0, 0.8, 0.8, 1.0 / 4.25];
        let sum: f64 = raw.iter().sum();
        for (slot, r) in raw.iter().enumerate() {
            assert!((f64::from(w.weight[4 + slot]) - r / sum).abs() < 1e-6);
        }
        // The self weight is far from 1: smoothing is not the identity.
        assert!(w.weight[4] < 0.7);
        // The 3-vertex component fills three slots only.
        assert_eq!(w.controller[4 * 4 + 3], UNUSED);
        assert_eq!(w.controller[4 * 4], 4);
    }
}

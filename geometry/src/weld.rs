//! Welding: merging render vertices that sit at the same surface point into one source vertex.

use std::collections::HashMap;

use glam::Vec3;

use crate::mesh::Aabb;

/// How close two positions must be to merge.
///
/// Positions always merge when they are bit-for-bit equal (after treating −0.0 as 0.0). In addition,
/// positions closer than `relative_tolerance × bounding-box diagonal` merge, so exporters that write
/// seam copies with rounding noise still weld. The default 1e-6 is far below any real edge length
/// (Suzanne's shortest edges are ~1e-2 of its diagonal) and above f32 rounding of coordinates of
/// order 1. Set 0 for exact welding only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeldOptions {
    pub relative_tolerance: f32,
}

impl Default for WeldOptions {
    fn default() -> Self {
        WeldOptions {
            relative_tolerance: 1e-6,
        }
    }
}

/// The result of [`weld_positions`].
#[derive(Debug, Clone, PartialEq)]
pub struct Welded {
    /// One position per source vertex: the first input position of each cluster.
    pub positions: Vec<Vec3>,
    /// Source vertex of each input position.
    pub map: Vec<u32>,
}

fn exact_key(p: Vec3) -> [u32; 3] {
    // +0.0 makes −0.0 equal to 0.0; NaN never reaches here (callers check finiteness).
    [
        (p.x + 0.0).to_bits(),
        (p.y + 0.0).to_bits(),
        (p.z + 0.0).to_bits(),
    ]
}

/// Merges equal and near-equal positions (see [`WeldOptions`]). Source vertices are numbered in
/// order of first occurrence, so input without duplicates maps to itself (`map[i] == i`).
/// Clustering is greedy: a position joins the first earlier cluster representative within the
/// tolerance, so chains of points each just within tolerance of the next do not all merge.
pub fn weld_positions(positions: &[Vec3], options: &WeldOptions) -> Welded {
    let tolerance = options.relative_tolerance.max(0.0) * Aabb::from_points(positions).diagonal();
    let mut out = Welded {
        positions: Vec::new(),
        map: Vec::with_capacity(positions.len()),
    };
    let mut exact: HashMap<[u32; 3], u32> = HashMap::with_capacity(positions.len());
    // Grid of cell size `tolerance`: a point within tolerance of p lies in p's cell or a neighbour.
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    let use_grid = tolerance > 0.0 && tolerance.is_finite();
    let cell = |p: Vec3| -> [i64; 3] {
        let c = (p / tolerance).floor();
        [c.x as i64, c.y as i64, c.z as i64]
    };
    for &p in positions {
        if let Some(&s) = exact.get(&exact_key(p)) {
            out.map.push(s);
            continue;
        }
        let mut found = None;
        if use_grid {
            let c = cell(p);
            'search: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                            if let Some(&s) = list
                                .iter()
                                .find(|&&s| out.positions[s as usize].distance(p) <= tolerance)
                            {
                                found = Some(s);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        let s = match found {
            Some(s) => s,
            None => {
                let s = out.positions.len() as u32;
                out.positions.push(p);
                if use_grid {
                    grid.entry(cell(p)).or_default().push(s);
                }
                s
            }
        };
        exact.insert(exact_key(p), s);
        out.map.push(s);
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    #[test]
    fn exact_duplicates_merge_in_first_occurrence_order() {
        let p = vec![
            Vec3::X,
            Vec3::Y,
            Vec3::X,
            Vec3::new(-0.0, 1.0, 0.0),
            Vec3::Z,
        ];
        let w = weld_positions(
            &p,
            &WeldOptions {
                relative_tolerance: 0.0,
            },
        );
        assert_eq!(w.positions, vec![Vec3::X, Vec3::Y, Vec3::Z]);
        assert_eq!(w.map, vec![0, 1, 0, 1, 2]);
    }

    #[test]
    fn near_duplicates_merge_within_relative_tolerance_only() {
        // Diagonal of the box is 10·√3 ≈ 17.32; tolerance 1e-3 relative → 0.01732.
        let p = vec![
            Vec3::ZERO,
            Vec3::splat(10.0),
            Vec3::new(0.017, 0.0, 0.0),  // within 0.01732 of vertex 0
            Vec3::new(0.0, 0.0175, 0.0), // just outside
        ];
        let w = weld_positions(
            &p,
            &WeldOptions {
                relative_tolerance: 1e-3,
            },
        );
        assert_eq!(w.map, vec![0, 1, 0, 2]);
        let exact = weld_positions(
            &p,
            &WeldOptions {
                relative_tolerance: 0.0,
            },
        );
        assert_eq!(exact.map, vec![0, 1, 2, 3]);
    }

    #[test]
    fn no_duplicates_is_identity() {
        let p: Vec<Vec3> = (0..100)
            .map(|i| Vec3::new(i as f32, (i * i) as f32 * 0.01, 0.0))
            .collect();
        let w = weld_positions(&p, &WeldOptions::default());
        assert_eq!(w.map, (0..100).collect::<Vec<u32>>());
        assert_eq!(w.positions, p);
    }
}

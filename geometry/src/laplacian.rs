//! Cotangent Laplacian (stiffness form) and lumped mass matrix of a triangle mesh, in f64.
//!
//! Conventions (the heat-method paper, Crane, Weischedel & Wardetzky 2013, §3.2, uses `L_C = −L`):
//! - `L` is symmetric positive semi-definite: `L_ij = −½ (cot α_ij + cot β_ij)` for an edge `ij`,
//!   `L_ii = −Σ_j L_ij`. Every triangle adds its cotangent terms, so a boundary edge gets one term and a
//!   non-manifold edge the sum of all its triangles' terms.
//! - `M` is the barycentric lumped mass: `M_ii` = one third of the area of the triangles around `i`.
//!
//! Degenerate triangles: a triangle is skipped entirely (adds nothing to `L`, `M` or the per-triangle
//! geometry) when its shape quality `q = 4√3·A / (a² + b² + c²)` (1 for an equilateral triangle, 0 for a
//! collapsed one) is below [`MIN_TRIANGLE_QUALITY`], or when it repeats a vertex. Skipping rather than
//! clamping cotangents keeps every triangle's contribution positive semi-definite (a clamped
//! cotangent can break that) and bounds |cot| by √3/q ≈ 1.7·10⁶, so no entry is NaN or infinite.

use faer::sparse::{SparseColMat, Triplet};
use glam::DVec3;

use crate::TriMesh;

/// Triangles with shape quality `4√3·A / (a² + b² + c²)` below this are skipped (see the module doc).
pub const MIN_TRIANGLE_QUALITY: f64 = 1e-6;

/// Bad mesh input.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LaplacianError {
    #[error("triangles[{triangle}][{corner}] = {index} is out of range: the mesh has {vertex_count} positions")]
    VertexIndexOutOfRange { triangle: usize, corner: usize, index: u32, vertex_count: usize },
    #[error("positions[{vertex}] is not finite: {position:?}")]
    NonFinitePosition { vertex: usize, position: [f32; 3] },
    #[error("building the sparse {matrix} matrix failed: {reason}")]
    Sparse { matrix: &'static str, reason: String },
}

/// The geometry of one non-degenerate triangle that the Laplacian and the heat method's gradient and
/// divergence share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleGeometry {
    pub area: f64,
    /// Cotangent of the interior angle at each corner.
    pub cot: [f64; 3],
    /// Gradient of each corner's hat function, `N × e_k / (2A)` with `e_k` the opposite edge taken
    /// counter-clockwise; the gradient of a linear field is `Σ_k u_k · grad_basis[k]`.
    pub grad_basis: [DVec3; 3],
}

impl TriangleGeometry {
    /// `None` for a degenerate triangle (see the module doc).
    pub fn new(p: [DVec3; 3]) -> Option<TriangleGeometry> {
        // Edge opposite corner k, running counter-clockwise.
        let e = [p[2] - p[1], p[0] - p[2], p[1] - p[0]];
        let cross = e[2].cross(-e[1]); // (p1 − p0) × (p2 − p0)
        let double_area = cross.length();
        let sum_sq = e.iter().map(|v| v.length_squared()).sum::<f64>();
        if !(double_area.is_finite() && sum_sq > 0.0) {
            return None;
        }
        let area = 0.5 * double_area;
        if 4.0 * 3f64.sqrt() * area < MIN_TRIANGLE_QUALITY * sum_sq {
            return None;
        }
        let normal = cross / double_area;
        // cot at corner k = (adjacent edges dot) / |cross|; adjacent edges of corner k are −e[k+1] and e[k+2].
        let mut cot = [0.0; 3];
        for (k, c) in cot.iter_mut().enumerate() {
            let a = -e[(k + 1) % 3];
            let b = e[(k + 2) % 3];
            *c = a.dot(b) / double_area;
        }
        let grad_basis = [0, 1, 2].map(|k| normal.cross(e[k]) / double_area);
        Some(TriangleGeometry { area, cot, grad_basis })
    }
}

/// The cotangent Laplacian and lumped mass of a mesh, plus the per-triangle geometry they came from.
#[derive(Debug, Clone)]
pub struct MeshLaplacian {
    vertex_count: usize,
    /// Summed `−L_ij > 0`-ish weights `½ Σ cot` per undirected edge `(i, j)`, `i < j`, sorted.
    edge_weights: Vec<(u32, u32, f64)>,
    /// `L_ii`.
    diagonal: Vec<f64>,
    /// Lumped (barycentric) mass `M_ii`.
    mass: Vec<f64>,
    /// Per input triangle; `None` where it was skipped as degenerate.
    triangles: Vec<Option<TriangleGeometry>>,
}

impl MeshLaplacian {
    /// Checks indices and positions and accumulates the cotangent terms of every non-degenerate triangle.
    pub fn new(mesh: &TriMesh) -> Result<MeshLaplacian, LaplacianError> {
        let vertex_count = mesh.positions.len();
        for (vertex, p) in mesh.positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(LaplacianError::NonFinitePosition { vertex, position: p.to_array() });
            }
        }
        let mut edges = Vec::with_capacity(mesh.triangles.len() * 3);
        let mut diagonal = vec![0.0; vertex_count];
        let mut mass = vec![0.0; vertex_count];
        let mut triangles = Vec::with_capacity(mesh.triangles.len());
        let mut skipped = 0usize;
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for (corner, &index) in tri.iter().enumerate() {
                if index as usize >= vertex_count {
                    return Err(LaplacianError::VertexIndexOutOfRange { triangle: t, corner, index, vertex_count });
                }
            }
            let repeats = tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2];
            let p = tri.map(|i| mesh.positions[i as usize].as_dvec3());
            let geometry = if repeats { None } else { TriangleGeometry::new(p) };
            let Some(g) = geometry else {
                skipped += 1;
                triangles.push(None);
                continue;
            };
            for k in 0..3 {
                // Edge opposite corner k joins the other two corners; its weight is ½ cot(angle at k).
                let (i, j) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let w = 0.5 * g.cot[k];
                edges.push((i.min(j), i.max(j), w));
                diagonal[i as usize] += w;
                diagonal[j as usize] += w;
                mass[tri[k] as usize] += g.area / 3.0;
            }
            triangles.push(Some(g));
        }
        if skipped > 0 {
            log::debug!("cotan Laplacian: skipped {skipped} degenerate triangles of {}", mesh.triangles.len());
        }
        edges.sort_unstable_by_key(|&(i, j, _)| (i, j));
        let mut edge_weights: Vec<(u32, u32, f64)> = Vec::with_capacity(edges.len() / 2 + 1);
        for (i, j, w) in edges {
            match edge_weights.last_mut() {
                Some(last) if last.0 == i && last.1 == j => last.2 += w,
                _ => edge_weights.push((i, j, w)),
            }
        }
        Ok(MeshLaplacian { vertex_count, edge_weights, diagonal, mass, triangles })
    }

    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Undirected edges `(i, j, ½ Σ cot)` with `i < j`, sorted; `L_ij = −weight`.
    pub fn edge_weights(&self) -> &[(u32, u32, f64)] {
        &self.edge_weights
    }

    /// `L_ii` per vertex.
    pub fn diagonal(&self) -> &[f64] {
        &self.diagonal
    }

    /// Lumped mass `M_ii` per vertex; 0 for a vertex in no non-degenerate triangle.
    pub fn mass(&self) -> &[f64] {
        &self.mass
    }

    /// Per input triangle, `None` where it was skipped as degenerate.
    pub fn triangles(&self) -> &[Option<TriangleGeometry>] {
        &self.triangles
    }

    /// `L` as a column-compressed matrix (both triangles stored).
    pub fn stiffness(&self) -> Result<SparseColMat<usize, f64>, LaplacianError> {
        self.combined("stiffness", 0.0, 1.0)
    }

    /// `M` as a column-compressed diagonal matrix.
    pub fn mass_matrix(&self) -> Result<SparseColMat<usize, f64>, LaplacianError> {
        let triplets: Vec<_> = self.mass.iter().enumerate().map(|(i, &m)| Triplet::new(i, i, m)).collect();
        SparseColMat::try_new_from_triplets(self.vertex_count, self.vertex_count, &triplets)
            .map_err(|e| LaplacianError::Sparse { matrix: "mass", reason: format!("{e:?}") })
    }

    /// `mass_scale·M + stiffness_scale·L`, e.g. the heat operator `M + t·L`.
    pub fn combined(
        &self,
        matrix: &'static str,
        mass_scale: f64,
        stiffness_scale: f64,
    ) -> Result<SparseColMat<usize, f64>, LaplacianError> {
        let mut triplets = Vec::with_capacity(self.vertex_count + 2 * self.edge_weights.len());
        for i in 0..self.vertex_count {
            triplets.push(Triplet::new(i, i, mass_scale * self.mass[i] + stiffness_scale * self.diagonal[i]));
        }
        for &(i, j, w) in &self.edge_weights {
            let v = -stiffness_scale * w;
            triplets.push(Triplet::new(i as usize, j as usize, v));
            triplets.push(Triplet::new(j as usize, i as usize, v));
        }
        SparseColMat::try_new_from_triplets(self.vertex_count, self.vertex_count, &triplets)
            .map_err(|e| LaplacianError::Sparse { matrix, reason: format!("{e:?}") })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort
mod tests {
    use super::*;
    use glam::Vec3;

    fn dense(m: &SparseColMat<usize, f64>) -> Vec<Vec<f64>> {
        let n = m.nrows();
        let mut d = vec![vec![0.0; n]; n];
        for t in m.triplet_iter() {
            d[t.row][t.col] += *t.val;
        }
        d
    }

    #[test]
    fn equilateral_triangle_has_cot60_weights_and_third_area_mass() {
        let s = 3f32.sqrt() / 2.0;
        let mesh = TriMesh::new(
            vec![Vec3::ZERO, Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.5, s, 0.0)],
            vec![[0, 1, 2]],
        );
        let lap = MeshLaplacian::new(&mesh).unwrap();
        let l = dense(&lap.stiffness().unwrap());
        let w = 0.5 / 3f64.sqrt(); // ½ cot 60°, one triangle: boundary edges get one term
        for (i, row) in l.iter().enumerate() {
            for (j, &value) in row.iter().enumerate() {
                let expected = if i == j { 2.0 * w } else { -w };
                assert!((value - expected).abs() < 1e-6, "L[{i}][{j}] = {value}");
            }
        }
        let area = 3f64.sqrt() / 4.0;
        for &m in lap.mass() {
            assert!((m - area / 3.0).abs() < 1e-6);
        }
    }

    #[test]
    fn stiffness_equals_hat_function_gradient_products_and_annihilates_constants() {
        // A small irregular fan, some obtuse angles, in 3-D.
        let p = vec![
            Vec3::new(0.0, 0.0, 0.1),
            Vec3::new(1.0, 0.1, 0.0),
            Vec3::new(0.3, 1.2, 0.2),
            Vec3::new(-0.9, 0.4, -0.1),
            Vec3::new(-0.5, -0.8, 0.3),
            Vec3::new(0.7, -0.9, -0.2),
        ];
        let tris = vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5], [0, 5, 1]];
        let mesh = TriMesh::new(p, tris.clone());
        let lap = MeshLaplacian::new(&mesh).unwrap();
        let l = dense(&lap.stiffness().unwrap());
        // Independent formula: L_ij = Σ_f A_f ∇φ_i·∇φ_j (linear FEM stiffness).
        let mut reference = vec![vec![0.0; 6]; 6];
        for (t, g) in tris.iter().zip(lap.triangles()) {
            let g = g.unwrap();
            for a in 0..3 {
                for b in 0..3 {
                    reference[t[a] as usize][t[b] as usize] += g.area * g.grad_basis[a].dot(g.grad_basis[b]);
                }
            }
        }
        for i in 0..6 {
            let row_sum: f64 = l[i].iter().sum();
            assert!(row_sum.abs() < 1e-12, "row {i} sums to {row_sum}");
            for j in 0..6 {
                assert!((l[i][j] - l[j][i]).abs() < 1e-12);
                assert!((l[i][j] - reference[i][j]).abs() < 1e-9, "L[{i}][{j}] {} vs {}", l[i][j], reference[i][j]);
            }
        }
        // Lumped mass sums to the total area.
        let total: f64 = lap.triangles().iter().map(|g| g.unwrap().area).sum();
        assert!((lap.mass().iter().sum::<f64>() - total).abs() < 1e-12);
        // Gradient of a linear function is exact: f(x) = 2x − 3y + z.
        let f = |v: Vec3| 2.0 * f64::from(v.x) - 3.0 * f64::from(v.y) + f64::from(v.z);
        let g = lap.triangles()[1].unwrap();
        let grad: DVec3 = (0..3).map(|k| f(mesh.positions[tris[1][k] as usize]) * g.grad_basis[k]).sum();
        let p = tris[1].map(|i| mesh.positions[i as usize].as_dvec3());
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        let tangential = DVec3::new(2.0, -3.0, 1.0) - n * n.dot(DVec3::new(2.0, -3.0, 1.0));
        assert!((grad - tangential).length() < 1e-9);
    }

    #[test]
    fn non_manifold_edge_sums_all_triangle_terms() {
        // Three triangles share edge (0, 1): apexes 2 and 4 see it at 90° (cot 0), apex 3 at cot 0.75.
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),  // apex: 90° opposite edge 01 → cot 0
            Vec3::new(1.0, 0.0, 2.0),  // apex: angle atan(1/2)*2 → cot = (4−1)/4 = 0.75
            Vec3::new(1.0, -1.0, 0.0), // 90° again
        ];
        let mesh = TriMesh::new(p, vec![[0, 1, 2], [1, 0, 3], [1, 0, 4]]);
        let lap = MeshLaplacian::new(&mesh).unwrap();
        let w01 = lap.edge_weights().iter().find(|e| e.0 == 0 && e.1 == 1).unwrap().2;
        // Apex 3: vectors (−1,0,−2),(1,0,−2): dot = 3, |cross| = 4 → cot = 0.75.
        assert!((w01 - 0.5 * (0.0 + 0.75 + 0.0)).abs() < 1e-6, "{w01}");
    }

    #[test]
    fn degenerate_triangles_are_skipped_without_nan() {
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),  // collinear with 0 and 1
            Vec3::new(1.0, 1e-9, 0.0), // sliver
        ];
        let mesh = TriMesh::new(p, vec![[0, 1, 2], [0, 1, 3], [0, 3, 4], [2, 2, 1]]);
        let lap = MeshLaplacian::new(&mesh).unwrap();
        assert!(lap.triangles()[0].is_some());
        assert!(lap.triangles()[1..].iter().all(Option::is_none));
        let l = lap.stiffness().unwrap();
        assert!(l.val().iter().all(|v| v.is_finite()));
        assert_eq!(lap.mass()[3], 0.0);
        assert_eq!(lap.diagonal()[4], 0.0);
    }

    #[test]
    fn bad_input_is_reported_with_its_location() {
        let mesh = TriMesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2], [0, 1, 7]]);
        assert_eq!(
            MeshLaplacian::new(&mesh).unwrap_err(),
            LaplacianError::VertexIndexOutOfRange { triangle: 1, corner: 2, index: 7, vertex_count: 3 }
        );
        let mesh = TriMesh::new(vec![Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y], vec![[0, 1, 2]]);
        assert!(matches!(MeshLaplacian::new(&mesh), Err(LaplacianError::NonFinitePosition { vertex: 1, .. })));
    }
}

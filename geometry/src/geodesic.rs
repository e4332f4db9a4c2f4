//! Geodesic distances by the heat method (Crane, Weischedel & Wardetzky, "Geodesics in Heat", ACM TOG
//! 32(5), 2013), factored once per mesh and solved per source set.
//!
//! Algorithm 1 of the paper, with `L` the positive semi-definite cotan Laplacian and `M` the lumped mass
//! ([`crate::laplacian`]):
//! 1. heat: `(M + t·L) u = δ_γ` (eq. 7 with `L_C = −L`), `t = m·h²`, `h` the mean edge length;
//! 2. `X = −∇u / |∇u|` per triangle;
//! 3. integrated divergence `b_i = Σ_f A_f ∇B_i·X_f` (eq. 8, written with hat-function gradients `∇B_i`);
//! 4. Poisson `L φ = b`, then φ shifted so its minimum over the sources is 0 (per connected component).
//!
//! `L` is singular (constants, one per connected component). We **pin one vertex per component** (its row
//! and column become the identity, its right-hand side 0) instead of adding `ε·M`: pinning is exact here
//! because `b` sums to zero over each component (`Σ_i ∇B_i = 0` in every triangle), and it needs no
//! scale-dependent ε. Vertices in no non-degenerate triangle get identity rows in every matrix and are
//! components of their own.
//!
//! Boundaries: [`HeatBoundary::Averaged`] (the paper's §3.3 recommendation) averages the heat solutions with
//! zero-Neumann and zero-Dirichlet boundary conditions; it needs a second factorization on meshes with
//! boundary. All three matrices share one sparsity pattern and one symbolic Cholesky.

use std::time::Instant;

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::SparseColMat;
use faer::{Mat, Side};

use crate::laplacian::{LaplacianError, MeshLaplacian, TriangleGeometry};
use crate::TriMesh;

/// Sources are solved this many at a time in [`HeatGeodesics::distances_from_each`]: multi-column
/// back-substitution reuses each factor entry for many right-hand sides.
const SOURCE_BLOCK: usize = 16;

/// A block of source sets and the output fields they fill.
type Block<'s, 'o> = (&'s [&'s [u32]], &'o mut [Vec<f64>]);

/// Boundary condition of the heat step on meshes with boundary (the Poisson step is always Neumann).
///
/// Measured on a jittered 101² plane, source 0.05 from an edge, m = 5: mean/max relative error
/// Neumann 1.9/28 %, Dirichlet 6.0/22 %, averaged 0.5/6.2 % (`tests/geodesic.rs`). A Dirichlet solution is
/// zero for a source *on* the boundary, so there `Averaged` equals `Neumann` and `Dirichlet` alone gives
/// no distance at all (all zeros); use `Dirichlet` only for interior sources.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeatBoundary {
    Neumann,
    Dirichlet,
    /// Mean of the Neumann and Dirichlet heat solutions (paper §3.3).
    Averaged,
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeatParams {
    /// `m` in the heat time `t = m·h²`, `h` = mean edge length. The paper's `m = 1` loses the far field
    /// to round-off on fine meshes (u spans ~47 orders of magnitude at 36 k vertices,
    /// `shared/notes/network.md` §6.2); 4–10 is accurate there (10 k-vertex sphere, this code: mean/max
    /// 0.65/4.1 % at m = 1, 0.42/3.9 % at m = 5). Larger t smooths more near boundaries, slits and where
    /// fronts meet (bias O(√t)): on the coarse 468-vertex face with its mouth cut, m = 1–2 is more
    /// accurate than 5.
    pub time_factor: f64,
    pub boundary: HeatBoundary,
    /// Worker threads for [`HeatGeodesics::distances_from_each`] (1 = the caller's thread only).
    pub threads: usize,
}

impl Default for HeatParams {
    fn default() -> HeatParams {
        HeatParams { time_factor: 5.0, boundary: HeatBoundary::Averaged, threads: 2 }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum GeodesicError {
    #[error(transparent)]
    Mesh(#[from] LaplacianError),
    #[error("HeatParams.time_factor must be finite and > 0, got {0}")]
    BadTimeFactor(f64),
    #[error("the mesh has no non-degenerate triangle, so its mean edge length is {0}")]
    NoScale(f64),
    #[error("sparse Cholesky of the {matrix} matrix failed: {reason}")]
    Factorization { matrix: &'static str, reason: String },
    #[error("sources[{position}] = {index} is out of range: the mesh has {vertex_count} vertices")]
    SourceOutOfRange { position: usize, index: u32, vertex_count: usize },
}

/// A mesh's heat-method operators, factored once; each distance query is two back-substitution passes.
pub struct HeatGeodesics {
    vertex_count: usize,
    time: f64,
    /// Non-degenerate triangles and their geometry.
    triangles: Vec<([u32; 3], TriangleGeometry)>,
    /// Connected component per vertex (over non-degenerate triangles).
    component: Vec<u32>,
    component_count: usize,
    boundary_vertex: Vec<bool>,
    boundary: HeatBoundary,
    threads: usize,
    heat_neumann: Option<Llt<usize, f64>>,
    heat_dirichlet: Option<Llt<usize, f64>>,
    poisson: Llt<usize, f64>,
}

impl HeatGeodesics {
    pub fn new(mesh: &TriMesh, params: HeatParams) -> Result<HeatGeodesics, GeodesicError> {
        if !(params.time_factor.is_finite() && params.time_factor > 0.0) {
            return Err(GeodesicError::BadTimeFactor(params.time_factor));
        }
        let started = Instant::now();
        let laplacian = MeshLaplacian::new(mesh)?;
        let n = laplacian.vertex_count();
        let triangles: Vec<([u32; 3], TriangleGeometry)> = mesh
            .triangles
            .iter()
            .zip(laplacian.triangles())
            .filter_map(|(t, g)| g.map(|g| (*t, g)))
            .collect();
        let h = mean_edge_length(mesh, &triangles);
        if !(h.is_finite() && h > 0.0) {
            return Err(GeodesicError::NoScale(h));
        }
        let time = params.time_factor * h * h;
        let (component, component_count) = components(n, &triangles);
        let boundary_vertex = boundary_vertices(n, &triangles);
        let has_boundary = boundary_vertex.iter().any(|&b| b);
        let isolated: Vec<bool> = laplacian.mass().iter().map(|&m| m <= 0.0).collect();

        // Pin the first vertex of every component in the Poisson matrix.
        let mut pinned = vec![false; n];
        let mut seen = vec![false; component_count];
        for v in 0..n {
            let c = component[v] as usize;
            if !seen[c] {
                seen[c] = true;
                pinned[v] = true;
            }
        }

        let mut heat = laplacian.combined("heat", 1.0, time)?;
        replace_rows_by_identity(&mut heat, &isolated);
        let symbolic = SymbolicLlt::try_new(heat.symbolic(), Side::Lower)
            .map_err(|e| GeodesicError::Factorization { matrix: "heat (symbolic)", reason: format!("{e:?}") })?;
        let factor = |m: &SparseColMat<usize, f64>, matrix: &'static str| {
            Llt::try_new_with_symbolic(symbolic.clone(), m.as_ref(), Side::Lower)
                .map_err(|e| GeodesicError::Factorization { matrix, reason: format!("{e:?}") })
        };
        let need_neumann = params.boundary != HeatBoundary::Dirichlet || !has_boundary;
        let need_dirichlet = params.boundary != HeatBoundary::Neumann && has_boundary;
        let heat_neumann = if need_neumann { Some(factor(&heat, "heat (Neumann)")?) } else { None };
        let heat_dirichlet = if need_dirichlet {
            let rows: Vec<bool> = (0..n).map(|v| isolated[v] || boundary_vertex[v]).collect();
            replace_rows_by_identity(&mut heat, &rows);
            Some(factor(&heat, "heat (Dirichlet)")?)
        } else {
            None
        };
        drop(heat);
        let mut poisson = laplacian.stiffness()?;
        let rows: Vec<bool> = (0..n).map(|v| isolated[v] || pinned[v]).collect();
        replace_rows_by_identity(&mut poisson, &rows);
        let poisson = factor(&poisson, "Poisson")?;
        log::debug!(
            "heat geodesics: {n} vertices, {} triangles, {component_count} components, h = {h:.4}, t = {time:.4}, \
             boundary {has_boundary}, factored in {:.1} ms",
            triangles.len(),
            started.elapsed().as_secs_f64() * 1e3
        );
        Ok(HeatGeodesics {
            vertex_count: n,
            time,
            triangles,
            component,
            component_count,
            boundary_vertex,
            boundary: params.boundary,
            threads: params.threads.max(1),
            heat_neumann,
            heat_dirichlet,
            poisson,
        })
    }

    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// The heat time `t = m·h²`.
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn component_count(&self) -> usize {
        self.component_count
    }

    /// Connected component per vertex (over non-degenerate triangles).
    pub fn components(&self) -> &[u32] {
        &self.component
    }

    /// Distance from the nearest of `sources` to every vertex; `f64::INFINITY` in components holding no
    /// source. An empty source set reaches nothing.
    pub fn distances_from(&self, sources: &[u32]) -> Result<Vec<f64>, GeodesicError> {
        self.check_sources(sources)?;
        let mut out = vec![Vec::new()];
        self.solve_block(&[sources], &mut out);
        Ok(out.pop().unwrap_or_default())
    }

    /// One distance field per source (`result[k]` is the field of `sources[k]`), solved in blocks of
    /// right-hand sides on up to `HeatParams.threads` threads. This is the rig-bake query.
    pub fn distances_from_each(&self, sources: &[u32]) -> Result<Vec<Vec<f64>>, GeodesicError> {
        self.check_sources(sources)?;
        let singles: Vec<&[u32]> = sources.iter().map(std::slice::from_ref).collect();
        let mut out = vec![Vec::new(); sources.len()];
        let blocks: Vec<Block> =
            singles.chunks(SOURCE_BLOCK).zip(out.chunks_mut(SOURCE_BLOCK)).collect();
        let threads = self.threads.min(blocks.len()).max(1);
        if threads == 1 {
            for (s, o) in blocks {
                self.solve_block(s, o);
            }
        } else {
            // Deal blocks round-robin so both threads get a similar share.
            let mut per_thread: Vec<Vec<Block>> = (0..threads).map(|_| Vec::new()).collect();
            for (k, block) in blocks.into_iter().enumerate() {
                per_thread[k % threads].push(block);
            }
            std::thread::scope(|scope| {
                for work in per_thread {
                    scope.spawn(move || {
                        for (s, o) in work {
                            self.solve_block(s, o);
                        }
                    });
                }
            });
        }
        Ok(out)
    }

    fn check_sources(&self, sources: &[u32]) -> Result<(), GeodesicError> {
        for (position, &index) in sources.iter().enumerate() {
            if index as usize >= self.vertex_count {
                return Err(GeodesicError::SourceOutOfRange { position, index, vertex_count: self.vertex_count });
            }
        }
        Ok(())
    }

    /// Solves one column per source set; `out[c]` receives the field of `source_sets[c]`. Sources are
    /// already range-checked.
    fn solve_block(&self, source_sets: &[&[u32]], out: &mut [Vec<f64>]) {
        let n = self.vertex_count;
        let cols = source_sets.len();
        let mut delta = Mat::<f64>::zeros(n, cols);
        for (c, set) in source_sets.iter().enumerate() {
            for &s in set.iter() {
                delta[(s as usize, c)] = 1.0;
            }
        }
        // Step 1: heat flow.
        let heat = match (&self.heat_neumann, &self.heat_dirichlet) {
            (Some(neumann), None) => {
                neumann.solve_in_place(delta.as_mut());
                delta
            }
            (neumann, Some(dirichlet)) => {
                let mut u_d = delta.clone();
                for v in (0..n).filter(|&v| self.boundary_vertex[v]) {
                    for c in 0..cols {
                        u_d[(v, c)] = 0.0;
                    }
                }
                dirichlet.solve_in_place(u_d.as_mut());
                if let (Some(neumann), HeatBoundary::Averaged) = (neumann, self.boundary) {
                    neumann.solve_in_place(delta.as_mut());
                    for c in 0..cols {
                        let (un, ud) = (delta.col_as_slice(c), u_d.col_as_slice_mut(c));
                        for (d, &nv) in ud.iter_mut().zip(un) {
                            *d = 0.5 * (*d + nv);
                        }
                    }
                }
                u_d
            }
            // `new` always factors at least one heat matrix.
            (None, None) => delta,
        };
        // Steps 2–3: normalised gradient and its integrated divergence.
        let mut rhs = Mat::<f64>::zeros(n, cols);
        for c in 0..cols {
            let u = heat.col_as_slice(c);
            let b = rhs.col_as_slice_mut(c);
            for (t, g) in &self.triangles {
                let grad = g.grad_basis[0] * u[t[0] as usize]
                    + g.grad_basis[1] * u[t[1] as usize]
                    + g.grad_basis[2] * u[t[2] as usize];
                let norm = grad.length();
                // Where the heat underflowed to an exactly flat field there is no direction: X = 0.
                if !(norm > 0.0 && norm.is_finite()) {
                    continue;
                }
                let x = grad * (-1.0 / norm);
                for k in 0..3 {
                    b[t[k] as usize] += g.area * g.grad_basis[k].dot(x);
                }
            }
        }
        // Pinned and isolated rows are identity rows with zero right-hand side: zero them here rather than
        // remembering which they are (their b is the sum of nothing for isolated vertices; pinned ones are
        // the first vertex of each component).
        self.zero_pinned_rows(&mut rhs);
        // Step 4: Poisson.
        self.poisson.solve_in_place(rhs.as_mut());
        for (c, set) in source_sets.iter().enumerate() {
            let phi = rhs.col_as_slice(c);
            let mut shift = vec![f64::INFINITY; self.component_count];
            for &s in set.iter() {
                let comp = self.component[s as usize] as usize;
                shift[comp] = shift[comp].min(phi[s as usize]);
            }
            out[c] = phi
                .iter()
                .zip(&self.component)
                .map(|(&p, &comp)| {
                    let s = shift[comp as usize];
                    if s.is_finite() {
                        p - s
                    } else {
                        f64::INFINITY
                    }
                })
                .collect();
        }
    }

    fn zero_pinned_rows(&self, rhs: &mut Mat<f64>) {
        let mut seen = vec![false; self.component_count];
        for v in 0..self.vertex_count {
            let comp = self.component[v] as usize;
            if !seen[comp] {
                seen[comp] = true;
                for c in 0..rhs.ncols() {
                    rhs[(v, c)] = 0.0;
                }
            }
        }
    }
}

/// Mean edge length over non-degenerate triangles, in f64 (`TriMesh::mean_edge_length` counts skipped
/// slivers too).
fn mean_edge_length(mesh: &TriMesh, triangles: &[([u32; 3], TriangleGeometry)]) -> f64 {
    let mut sum = 0.0;
    for (t, _) in triangles {
        for k in 0..3 {
            let a = mesh.positions[t[k] as usize].as_dvec3();
            let b = mesh.positions[t[(k + 1) % 3] as usize].as_dvec3();
            sum += a.distance(b);
        }
    }
    sum / (3 * triangles.len()) as f64
}

/// Union-find over triangle edges; returns the component per vertex (numbered by first vertex) and the
/// component count. Vertices in no triangle are components of their own.
fn components(n: usize, triangles: &[([u32; 3], TriangleGeometry)]) -> (Vec<u32>, usize) {
    fn find(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    let mut parent: Vec<usize> = (0..n).collect();
    for (t, _) in triangles {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, t[0] as usize), find(&mut parent, t[k] as usize));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut label = vec![u32::MAX; n];
    let mut component = vec![0u32; n];
    let mut count = 0usize;
    for (v, comp) in component.iter_mut().enumerate() {
        let root = find(&mut parent, v);
        if label[root] == u32::MAX {
            label[root] = count as u32;
            count += 1;
        }
        *comp = label[root];
    }
    (component, count)
}

/// Vertices on an edge used by exactly one non-degenerate triangle.
fn boundary_vertices(n: usize, triangles: &[([u32; 3], TriangleGeometry)]) -> Vec<bool> {
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|(t, _)| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    let mut boundary = vec![false; n];
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        if j - i == 1 {
            boundary[edges[i].0 as usize] = true;
            boundary[edges[i].1 as usize] = true;
        }
        i = j;
    }
    boundary
}

/// Makes row and column `v` of a symmetric matrix the identity for every flagged `v`, keeping the
/// sparsity pattern (entries become explicit zeros) so all matrices share one symbolic factorization.
fn replace_rows_by_identity(m: &mut SparseColMat<usize, f64>, rows: &[bool]) {
    let ncols = m.ncols();
    let col_ptr: Vec<usize> = m.symbolic().col_ptr().to_vec();
    let row_idx: Vec<usize> = m.symbolic().row_idx().to_vec();
    let val = m.val_mut();
    for j in 0..ncols {
        for p in col_ptr[j]..col_ptr[j + 1] {
            let i = row_idx[p];
            if rows[i] || rows[j] {
                val[p] = if i == j { 1.0 } else { 0.0 };
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort
mod tests {
    use super::*;
    use glam::Vec3;

    /// Two triangles forming the unit square, plus an isolated vertex and a separate triangle.
    fn small_mesh() -> TriMesh {
        TriMesh::new(
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(9.0, 9.0, 9.0),
                Vec3::new(5.0, 0.0, 0.0),
                Vec3::new(6.0, 0.0, 0.0),
                Vec3::new(5.0, 1.0, 0.0),
            ],
            vec![[0, 1, 2], [0, 2, 3], [5, 6, 7]],
        )
    }

    #[test]
    fn components_and_boundary_are_found() {
        let mesh = small_mesh();
        let lap = MeshLaplacian::new(&mesh).unwrap();
        let tris: Vec<_> = mesh.triangles.iter().zip(lap.triangles()).map(|(t, g)| (*t, g.unwrap())).collect();
        let (comp, count) = components(8, &tris);
        assert_eq!(count, 3);
        assert_eq!(comp, vec![0, 0, 0, 0, 1, 2, 2, 2]);
        let b = boundary_vertices(8, &tris);
        assert_eq!(b, vec![true, true, true, true, false, true, true, true]);
    }

    #[test]
    fn square_distances_and_unreached_components() {
        let geo = HeatGeodesics::new(&small_mesh(), HeatParams::default()).unwrap();
        let d = geo.distances_from(&[0]).unwrap();
        assert_eq!(d[0], 0.0);
        // A two-triangle square is far too coarse for accuracy; the ordering must still hold.
        assert!(d[2] > d[1] && d[2] > d[3] && d[1] > 0.3, "{d:?}");
        assert!(d[4..].iter().all(|v| v.is_infinite()));
        let d = geo.distances_from(&[4]).unwrap();
        assert_eq!(d[4], 0.0);
        assert!(d.iter().enumerate().all(|(i, v)| i == 4 || v.is_infinite()));
        let d = geo.distances_from(&[]).unwrap();
        assert!(d.iter().all(|v| v.is_infinite()));
        assert!(matches!(
            geo.distances_from(&[1, 8]),
            Err(GeodesicError::SourceOutOfRange { position: 1, index: 8, vertex_count: 8 })
        ));
    }

    #[test]
    fn bad_params_are_rejected() {
        let params = HeatParams { time_factor: 0.0, ..HeatParams::default() };
        assert!(matches!(HeatGeodesics::new(&small_mesh(), params), Err(GeodesicError::BadTimeFactor(_))));
        let empty = TriMesh::new(vec![Vec3::ZERO], vec![]);
        assert!(matches!(HeatGeodesics::new(&empty, HeatParams::default()), Err(GeodesicError::NoScale(_))));
    }
}

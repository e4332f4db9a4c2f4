//! A topology summary of a source mesh. Several components, holes and non-manifold edges are normal
//! for avatars (eyes are separate shells, faces are open discs); they are reported, never rejected.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::mesh::TriMesh;

/// What [`MeshReport::compute`] found.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeshReport {
    pub vertex_count: usize,
    pub triangle_count: usize,
    /// Distinct undirected edges of the in-range triangles without a repeated index.
    pub edge_count: usize,
    /// Vertex count of each edge-connected component of the referenced vertices, largest first.
    pub component_vertex_counts: Vec<usize>,
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Connected pieces of the boundary-edge graph. Loops that touch at a vertex count as one.
    pub boundary_loops: usize,
    /// Edges used by three or more triangles.
    pub non_manifold_edges: usize,
    /// Triangles with a repeated index, or with zero area relative to their longest edge
    /// (|cross| ≤ 1e-10·longest²).
    pub degenerate_triangles: usize,
    /// Vertices no triangle uses.
    pub unreferenced_vertices: usize,
    /// Triangle corners that index past the vertex list (such triangles are otherwise ignored).
    pub out_of_range_triangles: usize,
}

struct UnionFind(Vec<u32>);

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind((0..n as u32).collect())
    }
    fn find(&mut self, mut a: u32) -> u32 {
        while self.0[a as usize] != a {
            let parent = self.0[self.0[a as usize] as usize];
            self.0[a as usize] = parent;
            a = parent;
        }
        a
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

impl MeshReport {
    pub fn compute(mesh: &TriMesh) -> MeshReport {
        let n = mesh.positions.len();
        let mut referenced = vec![false; n];
        let mut uf = UnionFind::new(n);
        let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 2);
        let mut degenerate = 0;
        let mut out_of_range = 0;
        for tri in &mesh.triangles {
            if tri.iter().any(|&i| i as usize >= n) {
                out_of_range += 1;
                continue;
            }
            for &i in tri {
                referenced[i as usize] = true;
            }
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
            let longest = (b - a)
                .length_squared()
                .max((c - b).length_squared())
                .max((a - c).length_squared());
            let repeated = tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0];
            if repeated || (b - a).cross(c - a).length() <= 1e-10 * longest {
                degenerate += 1;
            }
            for k in 0..3 {
                let (u, v) = (tri[k], tri[(k + 1) % 3]);
                uf.union(u, v);
                // A repeated-index triangle has no real edges (it would count its one edge twice).
                if !repeated {
                    *edges.entry((u.min(v), u.max(v))).or_insert(0) += 1;
                }
            }
        }

        let mut component_sizes: HashMap<u32, usize> = HashMap::new();
        for v in 0..n as u32 {
            if referenced[v as usize] {
                *component_sizes.entry(uf.find(v)).or_insert(0) += 1;
            }
        }
        let mut component_vertex_counts: Vec<usize> = component_sizes.into_values().collect();
        component_vertex_counts.sort_unstable_by(|a, b| b.cmp(a));

        let mut boundary_uf = UnionFind::new(n);
        let mut on_boundary = vec![false; n];
        let mut boundary_edges = 0;
        let mut non_manifold_edges = 0;
        for (&(u, v), &count) in &edges {
            match count {
                1 => {
                    boundary_edges += 1;
                    boundary_uf.union(u, v);
                    on_boundary[u as usize] = true;
                    on_boundary[v as usize] = true;
                }
                2 => {}
                _ => non_manifold_edges += 1,
            }
        }
        let boundary_loops = (0..n as u32)
            .filter(|&v| on_boundary[v as usize] && boundary_uf.find(v) == v)
            .count();

        MeshReport {
            vertex_count: n,
            triangle_count: mesh.triangles.len(),
            edge_count: edges.len(),
            component_vertex_counts,
            boundary_edges,
            boundary_loops,
            non_manifold_edges,
            degenerate_triangles: degenerate,
            unreferenced_vertices: referenced.iter().filter(|r| !**r).count(),
            out_of_range_triangles: out_of_range,
        }
    }

    pub fn component_count(&self) -> usize {
        self.component_vertex_counts.len()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;
    use glam::Vec3;

    /// A closed tetrahedron (4 vertices, 6 edges, no boundary).
    fn tetrahedron(offset: Vec3, first: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z]
            .into_iter()
            .map(|q| q + offset)
            .collect();
        let f = first;
        (
            p,
            vec![
                [f, f + 2, f + 1],
                [f, f + 1, f + 3],
                [f + 1, f + 2, f + 3],
                [f, f + 3, f + 2],
            ],
        )
    }

    #[test]
    fn closed_and_disconnected_shells() {
        let (mut p, mut t) = tetrahedron(Vec3::ZERO, 0);
        let (p2, t2) = tetrahedron(Vec3::splat(5.0), 4);
        p.extend(p2);
        t.extend(t2);
        p.push(Vec3::splat(-3.0)); // unreferenced
        let r = MeshReport::compute(&TriMesh::new(p, t));
        assert_eq!(r.component_vertex_counts, vec![4, 4]);
        assert_eq!(r.edge_count, 12);
        assert_eq!(r.boundary_edges, 0);
        assert_eq!(r.boundary_loops, 0);
        assert_eq!(r.non_manifold_edges, 0);
        assert_eq!(r.unreferenced_vertices, 1);
        assert_eq!(r.degenerate_triangles, 0);
    }

    #[test]
    fn open_strip_with_fin_and_degenerates() {
        // Quad strip of 2 quads (6 vertices, 4 triangles): boundary = 6 edges in 1 loop.
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(1.0, 0.5, 1.0), // fin apex
            Vec3::new(3.0, 0.0, 0.0), // collinear with 1, 2
        ];
        let mut t = vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
        let strip = MeshReport::compute(&TriMesh::new(p.clone(), t.clone()));
        assert_eq!(strip.boundary_edges, 6);
        assert_eq!(strip.boundary_loops, 1);
        assert_eq!(strip.edge_count, 9);
        assert_eq!(strip.component_vertex_counts, vec![6]);
        assert_eq!(strip.unreferenced_vertices, 2);
        // A fin on the interior edge 1–4 makes it non-manifold (3 triangles).
        t.push([1, 4, 6]);
        // Degenerates: a repeated index and a zero-area (collinear) triangle; a bad index.
        t.push([0, 0, 3]);
        t.push([1, 2, 7]);
        t.push([0, 1, 99]);
        let r = MeshReport::compute(&TriMesh::new(p, t));
        assert_eq!(r.non_manifold_edges, 1);
        assert_eq!(r.degenerate_triangles, 2);
        assert_eq!(r.out_of_range_triangles, 1);
        assert_eq!(r.component_vertex_counts, vec![8]);
        assert_eq!(r.unreferenced_vertices, 0);
    }
}

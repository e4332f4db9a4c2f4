//! Procedural meshes with known geometry: test meshes with exact geodesic distances, and benchmark
//! meshes of a chosen size that other tools (potpourri3d) can read as OBJ.

use std::collections::HashMap;

use glam::DVec3;

use crate::mesh::TriMesh;

/// Icosahedron subdivided at frequency `n` (every face split into n² triangles), projected onto the
/// sphere of radius 1: 10·n² + 2 vertices, 20·n² triangles, counter-clockwise seen from outside.
pub fn icosphere(n: u32) -> TriMesh {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let corners = [
        DVec3::new(-1.0, phi, 0.0),
        DVec3::new(1.0, phi, 0.0),
        DVec3::new(-1.0, -phi, 0.0),
        DVec3::new(1.0, -phi, 0.0),
        DVec3::new(0.0, -1.0, phi),
        DVec3::new(0.0, 1.0, phi),
        DVec3::new(0.0, -1.0, -phi),
        DVec3::new(0.0, 1.0, -phi),
        DVec3::new(phi, 0.0, -1.0),
        DVec3::new(phi, 0.0, 1.0),
        DVec3::new(-phi, 0.0, -1.0),
        DVec3::new(-phi, 0.0, 1.0),
    ];
    let faces: [[u32; 3]; 20] = [
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
        [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
        [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ];
    let mut positions = Vec::new();
    // A grid point is an integer combination of the face's corners; key it by the sorted nonzero
    // (corner, weight) pairs so points on shared edges and corners are found exactly.
    let mut index: HashMap<Vec<(u32, u32)>, u32> = HashMap::new();
    let mut vertex = |a: (u32, u32), b: (u32, u32), c: (u32, u32)| -> u32 {
        let mut key: Vec<(u32, u32)> = [a, b, c].into_iter().filter(|w| w.1 > 0).collect();
        key.sort_unstable();
        *index.entry(key).or_insert_with(|| {
            let p = corners[a.0 as usize] * f64::from(a.1)
                + corners[b.0 as usize] * f64::from(b.1)
                + corners[c.0 as usize] * f64::from(c.1);
            positions.push(p.normalize().as_vec3());
            (positions.len() - 1) as u32
        })
    };
    let mut triangles = Vec::new();
    for f in faces {
        type Weighted = (u32, u32);
        let id = |i: u32, j: u32, vertex: &mut dyn FnMut(Weighted, Weighted, Weighted) -> u32| {
            vertex((f[0], n - i - j), (f[1], i), (f[2], j))
        };
        for i in 0..n {
            for j in 0..n - i {
                let a = id(i, j, &mut vertex);
                let b = id(i + 1, j, &mut vertex);
                let c = id(i, j + 1, &mut vertex);
                triangles.push([a, b, c]);
                if i + j + 1 < n {
                    let d = id(i + 1, j + 1, &mut vertex);
                    triangles.push([b, d, c]);
                }
            }
        }
    }
    TriMesh::new(positions, triangles)
}

/// Writes `v`/`f` lines (1-based) so other tools can read the same mesh.
pub fn write_obj(mesh: &TriMesh, path: &std::path::Path) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    for p in &mesh.positions {
        writeln!(out, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for t in &mesh.triangles {
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_counts_and_radius() {
        let mesh = icosphere(4);
        assert_eq!(mesh.positions.len(), 10 * 16 + 2);
        assert_eq!(mesh.triangles.len(), 20 * 16);
        assert!(mesh.positions.iter().all(|p| (p.length() - 1.0).abs() < 1e-6));
        let report = mesh.report();
        assert_eq!(report.component_count(), 1);
        assert_eq!(report.boundary_edges, 0);
    }
}

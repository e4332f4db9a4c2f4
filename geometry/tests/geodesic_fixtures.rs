//! Procedural meshes with known geodesic distances, shared by the geodesic tests and bench
//! (`#[path]`-included; compiled alone it is a test crate with no tests).
#![allow(dead_code, clippy::unwrap_used)]


use glam::Vec3;
use vfa_geometry::TriMesh;

pub use vfa_geometry::shapes::icosphere;

/// Great-circle distance on the unit sphere.
pub fn great_circle(a: Vec3, b: Vec3) -> f64 {
    let (a, b) = (a.as_dvec3().normalize(), b.as_dvec3().normalize());
    a.cross(b).length().atan2(a.dot(b))
}

/// Deterministic pseudo-random numbers in [−0.5, 0.5) (64-bit LCG, high bits).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next_centered(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / ((1u64 << 24) as f32) - 0.5
    }
}

/// A `cells × cells` grid over [0, 1]² in the z = 0 plane, interior vertices jittered by `jitter·h`,
/// cells split along alternating diagonals. Vertex (i, j) is `j·(cells + 1) + i`.
pub fn plane(cells: u32, jitter: f32) -> TriMesh {
    let h = 1.0 / cells as f32;
    let mut rng = Lcg(12345);
    let mut positions = Vec::new();
    for j in 0..=cells {
        for i in 0..=cells {
            let interior = i > 0 && j > 0 && i < cells && j < cells;
            let (dx, dy) = if interior { (rng.next_centered() * jitter * h, rng.next_centered() * jitter * h) } else { (0.0, 0.0) };
            positions.push(Vec3::new(i as f32 * h + dx, j as f32 * h + dy, 0.0));
        }
    }
    let id = |i: u32, j: u32| j * (cells + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..cells {
        for i in 0..cells {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            } else {
                triangles.push([a, b, d]);
                triangles.push([b, c, d]);
            }
        }
    }
    TriMesh::new(positions, triangles)
}


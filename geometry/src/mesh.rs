//! The triangle mesh types: [`TriMesh`], the welded *source* mesh every algorithm of this crate works on,
//! and [`AvatarMesh`], a source mesh plus the (possibly unwelded) render data an avatar file carries.
//!
//! Why two meshes: file formats duplicate vertices at UV and normal seams (Suzanne's glTF duplicates
//! every corner: 11,808 render vertices for 2,012 positions). Geodesics, rig weights and retargeting
//! must run on one vertex per surface point, and the output must map back to the render vertices.
//! `render_to_source[r]` is the source vertex of render vertex `r`.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::texture::Texture;
use crate::topology::MeshReport;
use crate::weld::{weld_positions, WeldOptions};

/// An indexed triangle mesh. Positions are in the mesh's own units; triangles index `positions`
/// counter-clockwise when seen from the front.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// An axis-aligned bounding box. An empty box has `min > max` (see [`Aabb::EMPTY`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// The smallest box holding all `points`; [`Aabb::EMPTY`] for none.
    pub fn from_points(points: &[Vec3]) -> Aabb {
        points.iter().fold(Aabb::EMPTY, |b, &p| Aabb {
            min: b.min.min(p),
            max: b.max.max(p),
        })
    }

    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Edge lengths (x, y, z); zero for an empty box.
    pub fn size(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    pub fn diagonal(&self) -> f32 {
        self.size().length()
    }

    /// The 8 corners (only meaningful for a non-empty box).
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }
}

impl TriMesh {
    pub fn new(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> TriMesh {
        TriMesh {
            positions,
            triangles,
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Mean length of the triangle edges (each interior edge counted twice), the mesh scale `h` that
    /// scale-free parameters are relative to.
    pub fn mean_edge_length(&self) -> f32 {
        let mut sum = 0.0f64;
        let mut n = 0usize;
        for t in &self.triangles {
            for k in 0..3 {
                let a = self.positions[t[k] as usize];
                let b = self.positions[t[(k + 1) % 3] as usize];
                sum += f64::from(a.distance(b));
                n += 1;
            }
        }
        if n == 0 {
            0.0
        } else {
            (sum / n as f64) as f32
        }
    }

    pub fn bounding_box(&self) -> Aabb {
        Aabb::from_points(&self.positions)
    }

    /// Index of the first triangle corner that does not index `positions`, if any.
    pub fn first_bad_index(&self) -> Option<(usize, u32)> {
        let n = self.positions.len();
        self.triangles
            .iter()
            .enumerate()
            .find_map(|(t, tri)| tri.iter().find(|&&i| i as usize >= n).map(|&i| (t, i)))
    }

    /// Area-weighted vertex normals: each vertex gets the normalised sum of the (unnormalised) cross
    /// products of its triangles, so a triangle counts in proportion to its area. Vertices with no
    /// non-degenerate triangle get `Vec3::ZERO`. Out-of-range triangles are skipped.
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut normals = vec![Vec3::ZERO; self.positions.len()];
        self.vertex_normals_into(&self.positions, &mut normals);
        normals
    }

    /// [`TriMesh::vertex_normals`] for other `positions` of the same topology (a deformed frame),
    /// written into `out` (resized to `positions.len()`; no allocation when already that long).
    pub fn vertex_normals_into(&self, positions: &[Vec3], out: &mut Vec<Vec3>) {
        out.clear();
        out.resize(positions.len(), Vec3::ZERO);
        for tri in &self.triangles {
            let (Some(&a), Some(&b), Some(&c)) = (
                positions.get(tri[0] as usize),
                positions.get(tri[1] as usize),
                positions.get(tri[2] as usize),
            ) else {
                continue;
            };
            let n = (b - a).cross(c - a);
            for &i in tri {
                out[i as usize] += n;
            }
        }
        for n in out.iter_mut() {
            *n = n.normalize_or_zero();
        }
    }

    /// Topology summary (components, boundary, non-manifold edges, …).
    pub fn report(&self) -> MeshReport {
        MeshReport::compute(self)
    }
}

/// An avatar as loaded from a file: the welded source mesh plus everything needed to render it.
///
/// Render arrays (`render_*`) are per render vertex and all have `render_positions.len()` entries,
/// except `render_uvs` and `vertex_colors`, which are empty when the file has none. UVs use the glTF
/// convention: (0, 0) is the top-left corner of the texture image, v grows downwards (OBJ's `vt` v is
/// flipped on load).
#[derive(Debug, Clone, Default)]
pub struct AvatarMesh {
    /// One vertex per surface point; what geodesics, rigs and retargeting use.
    pub source: TriMesh,
    pub render_positions: Vec<Vec3>,
    pub render_normals: Vec<Vec3>,
    pub render_uvs: Vec<Vec2>,
    /// Linear RGB in [0, 1] per render vertex, or empty.
    pub vertex_colors: Vec<[f32; 3]>,
    pub render_triangles: Vec<[u32; 3]>,
    /// Source vertex of each render vertex.
    pub render_to_source: Vec<u32>,
    /// Base-colour texture, sampled with `render_uvs`.
    pub base_color: Option<Texture>,
}

/// Why an [`AvatarMesh`] could not be built from render data.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    #[error("{what} has {got} entries, expected one per render vertex ({expected})")]
    AttributeLength {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("triangle {triangle} uses vertex {index}, but there are only {vertex_count} vertices")]
    IndexOutOfRange {
        triangle: usize,
        index: u32,
        vertex_count: usize,
    },
    #[error("vertex {index} has a non-finite position {position:?}")]
    NonFinite { index: usize, position: [f32; 3] },
}

impl AvatarMesh {
    /// Builds an avatar from render data by welding render positions (see [`weld_positions`]).
    /// `normals`, `uvs` and `colors` may be empty; missing normals are computed on the source mesh
    /// (area-weighted) so they are smooth across UV seams.
    pub fn from_render_data(
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        uvs: Vec<Vec2>,
        colors: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
        weld: &WeldOptions,
    ) -> Result<AvatarMesh, MeshError> {
        check_positions(&positions)?;
        let welded = weld_positions(&positions, weld);
        let source_triangles = triangles
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                let mut out = [0u32; 3];
                for k in 0..3 {
                    out[k] =
                        *welded
                            .map
                            .get(tri[k] as usize)
                            .ok_or(MeshError::IndexOutOfRange {
                                triangle: t,
                                index: tri[k],
                                vertex_count: positions.len(),
                            })?;
                }
                Ok(out)
            })
            .collect::<Result<Vec<_>, MeshError>>()?;
        let source = TriMesh::new(welded.positions, source_triangles);
        AvatarMesh::from_parts(
            source, positions, normals, uvs, colors, triangles, welded.map,
        )
    }

    /// Assembles an avatar from an already-known source mesh and render mapping, checking lengths and
    /// indices. Missing normals (`normals` empty) are computed on the source mesh.
    pub fn from_parts(
        source: TriMesh,
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        uvs: Vec<Vec2>,
        colors: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
        render_to_source: Vec<u32>,
    ) -> Result<AvatarMesh, MeshError> {
        let n = positions.len();
        let check = |what, got: usize, optional: bool| {
            if got == n || (optional && got == 0) {
                Ok(())
            } else {
                Err(MeshError::AttributeLength {
                    what,
                    got,
                    expected: n,
                })
            }
        };
        check("normals", normals.len(), true)?;
        check("uvs", uvs.len(), true)?;
        check("vertex colours", colors.len(), true)?;
        check("render_to_source", render_to_source.len(), false)?;
        let render = TriMesh::new(Vec::new(), triangles);
        for (t, tri) in render.triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(MeshError::IndexOutOfRange {
                    triangle: t,
                    index,
                    vertex_count: n,
                });
            }
        }
        if let Some((triangle, index)) = source.first_bad_index() {
            return Err(MeshError::IndexOutOfRange {
                triangle,
                index,
                vertex_count: source.vertex_count(),
            });
        }
        if let Some(&index) = render_to_source
            .iter()
            .find(|&&s| s as usize >= source.vertex_count())
        {
            return Err(MeshError::IndexOutOfRange {
                triangle: 0,
                index,
                vertex_count: source.vertex_count(),
            });
        }
        let mut avatar = AvatarMesh {
            source,
            render_positions: positions,
            render_normals: normals,
            render_uvs: uvs,
            vertex_colors: colors,
            render_triangles: render.triangles,
            render_to_source,
            base_color: None,
        };
        if avatar.render_normals.is_empty() {
            let source_normals = avatar.source.vertex_normals();
            avatar.render_normals = avatar
                .render_to_source
                .iter()
                .map(|&s| source_normals[s as usize])
                .collect();
        }
        Ok(avatar)
    }

    pub fn render_vertex_count(&self) -> usize {
        self.render_positions.len()
    }

    /// Bounding box of the source positions (the same points as the render positions).
    pub fn bounding_box(&self) -> Aabb {
        self.source.bounding_box()
    }

    /// Topology summary of the source mesh.
    pub fn report(&self) -> MeshReport {
        self.source.report()
    }

    /// Render positions and area-weighted normals for a deformed frame given per *source* vertex.
    /// Normals are computed on the source mesh and copied to every render copy, so seams stay smooth.
    /// `scratch_normals` holds per-source normals; all three buffers are reused (no allocation once
    /// they have the right length). Returns false, leaving the outputs unspecified, when
    /// `source_positions` has the wrong length.
    pub fn pose_render(
        &self,
        source_positions: &[Vec3],
        out_positions: &mut Vec<Vec3>,
        out_normals: &mut Vec<Vec3>,
        scratch_normals: &mut Vec<Vec3>,
    ) -> bool {
        if source_positions.len() != self.source.vertex_count() {
            return false;
        }
        self.source
            .vertex_normals_into(source_positions, scratch_normals);
        out_positions.clear();
        out_normals.clear();
        // `from_parts` checked every render_to_source index.
        for &s in &self.render_to_source {
            out_positions.push(source_positions[s as usize]);
            out_normals.push(scratch_normals[s as usize]);
        }
        true
    }
}

fn check_positions(positions: &[Vec3]) -> Result<(), MeshError> {
    match positions.iter().position(|p| !p.is_finite()) {
        Some(index) => Err(MeshError::NonFinite {
            index,
            position: positions[index].to_array(),
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    #[test]
    fn area_weighted_normals_weight_by_area() {
        // Two triangles sharing vertex 0: one in the z=0 plane with area 2, one in the x=0 plane
        // with area 0.5. Expected normal at 0 ∝ 2·(0,0,1) + 0.5·(1,0,0) (both counter-clockwise).
        let positions = vec![
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let mesh = TriMesh::new(positions, vec![[0, 1, 2], [0, 3, 4]]);
        let n = mesh.vertex_normals();
        let expected = Vec3::new(0.5, 0.0, 2.0).normalize();
        assert!((n[0] - expected).length() < 1e-6, "{:?}", n[0]);
        assert!((n[1] - Vec3::Z).length() < 1e-6);
        assert!((n[4] - Vec3::X).length() < 1e-6);
    }

    #[test]
    fn bounding_box_of_points() {
        let b = Aabb::from_points(&[Vec3::new(1.0, -2.0, 3.0), Vec3::new(-1.0, 4.0, 0.5)]);
        assert_eq!(b.min, Vec3::new(-1.0, -2.0, 0.5));
        assert_eq!(b.max, Vec3::new(1.0, 4.0, 3.0));
        assert_eq!(b.center(), Vec3::new(0.0, 1.0, 1.75));
        assert!(Aabb::from_points(&[]).is_empty());
        assert_eq!(Aabb::EMPTY.size(), Vec3::ZERO);
    }

    #[test]
    fn from_render_data_welds_unwelded_quad() {
        // A unit quad as two triangles with 6 separate corners.
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let positions = vec![p[0], p[1], p[2], p[0], p[2], p[3]];
        let avatar = AvatarMesh::from_render_data(
            positions,
            vec![],
            vec![],
            vec![],
            vec![[0, 1, 2], [3, 4, 5]],
            &WeldOptions::default(),
        )
        .unwrap();
        assert_eq!(avatar.source.vertex_count(), 4);
        assert_eq!(avatar.render_to_source, vec![0, 1, 2, 0, 2, 3]);
        assert_eq!(avatar.source.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        for n in &avatar.render_normals {
            assert!((*n - Vec3::Z).length() < 1e-6);
        }
        let mut pos = Vec::new();
        let mut nrm = Vec::new();
        let mut scratch = Vec::new();
        let moved: Vec<Vec3> = avatar
            .source
            .positions
            .iter()
            .map(|&q| q + Vec3::Z)
            .collect();
        assert!(avatar.pose_render(&moved, &mut pos, &mut nrm, &mut scratch));
        assert_eq!(pos[5], p[3] + Vec3::Z);
        assert!(!avatar.pose_render(&moved[..3], &mut pos, &mut nrm, &mut scratch));
    }

    #[test]
    fn from_render_data_rejects_bad_input() {
        let err = AvatarMesh::from_render_data(
            vec![Vec3::ZERO; 3],
            vec![],
            vec![],
            vec![],
            vec![[0, 1, 7]],
            &WeldOptions::default(),
        )
        .unwrap_err();
        assert!(
            matches!(err, MeshError::IndexOutOfRange { index: 7, .. }),
            "{err}"
        );
        let err = AvatarMesh::from_render_data(
            vec![Vec3::ZERO, Vec3::X, Vec3::NAN],
            vec![],
            vec![],
            vec![],
            vec![[0, 1, 2]],
            &WeldOptions::default(),
        )
        .unwrap_err();
        assert!(
            matches!(err, MeshError::NonFinite { index: 2, .. }),
            "{err}"
        );
        let err = AvatarMesh::from_render_data(
            vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            vec![Vec3::Z],
            vec![],
            vec![],
            vec![[0, 1, 2]],
            &WeldOptions::default(),
        )
        .unwrap_err();
        assert_eq!(
            err,
            MeshError::AttributeLength {
                what: "normals",
                got: 1,
                expected: 3
            }
        );
    }
}

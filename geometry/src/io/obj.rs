//! Wavefront OBJ: reading via `tobj` while keeping the file's vertex identity, and writing.
//!
//! Source vertex identity: the source mesh is the file's `v` list in file order, welded (see
//! [`WeldOptions`](crate::weld::WeldOptions)) with first-occurrence numbering — so when the file has no
//! duplicate positions, **source vertex i is OBJ vertex i** (for the MediaPipe canonical face: landmark
//! i), unreferenced `v` lines included. `tobj` renumbers vertices in order of first use, so the loader
//! also scans the `v` lines itself and maps `tobj`'s positions back by exact value.
//!
//! Render vertices are the distinct (v, vt, vn) corners, in order of first use. OBJ `vt` v runs
//! upwards; it is flipped to the glTF convention (v downwards) on load and back on write.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::{format_error, io_error, LoadOptions, MeshIoError};
use crate::mesh::{AvatarMesh, TriMesh};
use crate::texture::Texture;
use crate::weld::weld_positions;

/// The `v` lines of an OBJ, parsed the way `tobj` parses them (x y z, optional w divides, optional
/// r g b colour ignored here).
fn scan_positions(text: &str, path: &Path) -> Result<Vec<Vec3>, MeshIoError> {
    let mut out = Vec::new();
    for (line_no, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("v") {
            continue;
        }
        let values: Vec<f32> = words
            .map(str::parse::<f32>)
            .collect::<Result<_, _>>()
            .map_err(|e| {
                format_error(
                    path,
                    format!(
                        "line {}: vertex position is not a number ({e})",
                        line_no + 1
                    ),
                )
            })?;
        let p = match values.len() {
            3 | 6 => Vec3::new(values[0], values[1], values[2]),
            4 if values[3] != 0.0 => Vec3::new(values[0], values[1], values[2]) / values[3],
            n => {
                return Err(format_error(
                    path,
                    format!(
                        "line {}: vertex has {n} numbers, expected x y z [w] or x y z r g b",
                        line_no + 1
                    ),
                ))
            }
        };
        if !p.is_finite() {
            return Err(format_error(
                path,
                format!("line {}: vertex position {p} is not finite", line_no + 1),
            ));
        }
        out.push(p);
    }
    Ok(out)
}

fn bits(p: Vec3) -> [u32; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
}

/// Loads an OBJ avatar (polygons are fan-triangulated; points and lines ignored). A missing or bad
/// material library only loses the texture (logged); the diffuse map (`map_Kd`) of the first
/// material with one becomes the base-colour texture.
pub fn load_obj(path: &Path, options: &LoadOptions) -> Result<AvatarMesh, MeshIoError> {
    let text = std::fs::read_to_string(path).map_err(|e| io_error(path, e))?;
    let file_positions = scan_positions(&text, path)?;
    let tobj_options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let (models, materials) =
        tobj::load_obj(path, &tobj_options).map_err(|source| MeshIoError::Obj {
            path: path.display().to_string(),
            source,
        })?;

    let mut file_index_of: HashMap<[u32; 3], u32> = HashMap::with_capacity(file_positions.len());
    for (i, p) in file_positions.iter().enumerate() {
        file_index_of.entry(bits(*p)).or_insert(i as u32);
    }

    let welded = weld_positions(&file_positions, &options.weld);
    let mut render_positions = Vec::new();
    let mut render_uvs = Vec::new();
    let mut render_normals = Vec::new();
    let mut colors = Vec::new();
    let mut render_to_source = Vec::new();
    let mut render_triangles = Vec::new();
    let mut source_triangles = Vec::new();
    let mut corner_ids: HashMap<(usize, u32, u32, u32), u32> = HashMap::new();
    let has_uv = models.iter().any(|m| !m.mesh.texcoords.is_empty());
    let has_normals = models.iter().all(|m| !m.mesh.normals.is_empty()) && !models.is_empty();
    let has_colors = models.iter().all(|m| !m.mesh.vertex_color.is_empty()) && !models.is_empty();

    for (model_index, model) in models.iter().enumerate() {
        let m = &model.mesh;
        let corner_count = m.indices.len();
        if corner_count % 3 != 0 {
            return Err(format_error(
                path,
                format!(
                    "object '{}' has {corner_count} corners after triangulation",
                    model.name
                ),
            ));
        }
        let vec3_at = |data: &[f32], i: u32| -> Option<Vec3> {
            let i = i as usize * 3;
            Some(Vec3::new(
                *data.get(i)?,
                *data.get(i + 1)?,
                *data.get(i + 2)?,
            ))
        };
        let mut render_tri = [0u32; 3];
        let mut source_tri = [0u32; 3];
        for c in 0..corner_count {
            let vi = m.indices[c];
            let ti = m.texcoord_indices.get(c).copied().unwrap_or(u32::MAX);
            let ni = m.normal_indices.get(c).copied().unwrap_or(u32::MAX);
            let key = (model_index, vi, ti, ni);
            let r = match corner_ids.get(&key) {
                Some(&r) => r,
                None => {
                    let p = vec3_at(&m.positions, vi).ok_or_else(|| {
                        format_error(
                            path,
                            format!("object '{}': corner {c} has no position", model.name),
                        )
                    })?;
                    let file_index = *file_index_of.get(&bits(p)).ok_or_else(|| {
                        format_error(
                            path,
                            format!(
                                "object '{}': position {p} not found among the v lines",
                                model.name
                            ),
                        )
                    })?;
                    let r = render_positions.len() as u32;
                    render_positions.push(p);
                    render_to_source.push(welded.map[file_index as usize]);
                    if has_uv {
                        let i = ti as usize * 2;
                        let uv = match (m.texcoords.get(i), m.texcoords.get(i + 1)) {
                            (Some(&u), Some(&v)) => Vec2::new(u, 1.0 - v),
                            _ => Vec2::ZERO,
                        };
                        render_uvs.push(uv);
                    }
                    if has_normals {
                        render_normals.push(
                            vec3_at(&m.normals, ni)
                                .unwrap_or(Vec3::ZERO)
                                .normalize_or_zero(),
                        );
                    }
                    if has_colors {
                        colors.push(vec3_at(&m.vertex_color, vi).unwrap_or(Vec3::ONE).to_array());
                    }
                    corner_ids.insert(key, r);
                    r
                }
            };
            render_tri[c % 3] = r;
            source_tri[c % 3] = render_to_source[r as usize];
            if c % 3 == 2 {
                render_triangles.push(render_tri);
                source_triangles.push(source_tri);
            }
        }
    }

    let source = TriMesh::new(welded.positions, source_triangles);
    let mut avatar = AvatarMesh::from_parts(
        source,
        render_positions,
        render_normals,
        render_uvs,
        colors,
        render_triangles,
        render_to_source,
    )
    .map_err(|source| MeshIoError::Mesh {
        path: path.display().to_string(),
        source,
    })?;

    if options.load_texture {
        match materials {
            Ok(materials) => {
                if let Some(name) = materials.iter().find_map(|m| m.diffuse_texture.clone()) {
                    let dir = path.parent().unwrap_or_else(|| Path::new("."));
                    avatar.base_color = Some(Texture::load(&dir.join(name))?);
                }
            }
            Err(e) => log::info!(
                "{}: no usable material library ({e}); rendering without texture",
                path.display()
            ),
        }
    }
    log::debug!(
        "{}: {} source vertices, {} render vertices, {} triangles",
        path.display(),
        avatar.source.vertex_count(),
        avatar.render_vertex_count(),
        avatar.render_triangles.len()
    );
    Ok(avatar)
}

/// Writes `positions` (one per **source** vertex, e.g. a deformed frame) with `mesh`'s topology and
/// UVs: `v` lines in source order (so a reload keeps source identity), one `vt` per render vertex
/// (v flipped back to OBJ's upward convention), faces `f s/t` per render triangle. No normals or
/// material are written.
pub fn write_obj(path: &Path, positions: &[Vec3], mesh: &AvatarMesh) -> Result<(), MeshIoError> {
    if positions.len() != mesh.source.vertex_count() {
        return Err(format_error(
            path,
            format!(
                "cannot write {} positions for a mesh of {} source vertices",
                positions.len(),
                mesh.source.vertex_count()
            ),
        ));
    }
    let has_uv = !mesh.render_uvs.is_empty();
    let mut s = String::with_capacity(64 * (positions.len() + mesh.render_triangles.len()));
    s.push_str("# written by vfa-geometry\n");
    for p in positions {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    if has_uv {
        for uv in &mesh.render_uvs {
            let _ = writeln!(s, "vt {} {}", uv.x, 1.0 - uv.y);
        }
    }
    for tri in &mesh.render_triangles {
        s.push('f');
        for &r in tri {
            let Some(&source) = mesh.render_to_source.get(r as usize) else {
                return Err(format_error(path, format!("render vertex {r} has no source vertex (render_to_source has {})", mesh.render_to_source.len())));
            };
            let source = source + 1;
            if has_uv {
                let _ = write!(s, " {source}/{}", r + 1);
            } else {
                let _ = write!(s, " {source}");
            }
        }
        s.push('\n');
    }
    std::fs::write(path, s).map_err(|e| io_error(path, e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    fn write_temp(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn keeps_file_vertex_order_with_separate_uv_indices() {
        let dir = tempfile::tempdir().unwrap();
        // Faces use v 3 first; tobj alone would renumber it to 0. vt indices differ from v indices.
        let p = write_temp(
            dir.path(),
            "quad.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 9 9 9\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
             f 3/3 4/4 1/1\nf 3/3 1/1 2/2\n",
        );
        let a = load_obj(&p, &LoadOptions::default()).unwrap();
        assert_eq!(a.source.positions[2], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(a.source.positions[4], Vec3::splat(9.0));
        assert_eq!(a.source.triangles, vec![[2, 3, 0], [2, 0, 1]]);
        assert_eq!(a.render_vertex_count(), 4);
        // Render vertex 0 is the first corner: v 3 / vt 3 = (1, 1) → flipped v = 0.
        assert_eq!(a.render_to_source[0], 2);
        assert_eq!(a.render_uvs[0], Vec2::new(1.0, 0.0));
        assert_eq!(a.report().unreferenced_vertices, 1);
    }

    #[test]
    fn quads_triangulate_and_write_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_temp(dir.path(), "q.obj", "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n");
        let a = load_obj(&p, &LoadOptions::default()).unwrap();
        assert_eq!(a.source.triangles.len(), 2);
        let moved: Vec<Vec3> = a
            .source
            .positions
            .iter()
            .map(|&q| q * 0.5 + Vec3::Z)
            .collect();
        let out = dir.path().join("out.obj");
        write_obj(&out, &moved, &a).unwrap();
        let b = load_obj(&out, &LoadOptions::default()).unwrap();
        assert_eq!(b.source.positions, moved);
        assert_eq!(b.source.triangles, a.source.triangles);
        for (x, y) in a.render_uvs.iter().zip(&b.render_uvs) {
            assert!((*x - *y).length() < 1e-6);
        }
        assert!(write_obj(&out, &moved[..2], &a).is_err());
    }

    #[test]
    fn bad_files_name_the_file_and_problem() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_temp(dir.path(), "bad.obj", "v 0 0 zero\nf 1 1 1\n");
        let msg = load_obj(&p, &LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("bad.obj") && msg.contains("line 1"), "{msg}");
        let p = write_temp(dir.path(), "oob.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n");
        let msg = load_obj(&p, &LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("oob.obj"), "{msg}");
        let missing = load_obj(&dir.path().join("none.obj"), &LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(missing.contains("none.obj"), "{missing}");
    }
}

//! glTF 2.0 / GLB: reading avatars via the `gltf` crate and writing animated takes.
//!
//! Reading: every triangle primitive reachable from the default scene (else the first scene, else
//! every root node) is concatenated into one render mesh, with node transforms applied to positions
//! and normals. Render positions are welded into the source mesh (see
//! [`WeldOptions`](crate::weld::WeldOptions)). The base-colour texture of the first material that has
//! one is decoded (external file, data URI or buffer view); `baseColorFactor` × `COLOR_0` become vertex
//! colours when they are not all white.
//!
//! Writing a take: glTF has no point cache, so each frame becomes one morph target (displacement of
//! the render vertices from the rest pose) and an animation drives the mesh weights with a one-hot
//! key per frame: STEP shows frame k exactly during [k/fps, (k+1)/fps); LINEAR blends neighbouring
//! frames, i.e. linearly interpolates positions. The weights output is N×N floats, so this suits
//! short takes (hundreds of frames); engines also cap morph-target counts.

use std::path::Path;

use glam::{Mat3, Mat4, Vec2, Vec3};
use serde_json::{json, Value};

use super::{format_error, io_error, LoadOptions, MeshIoError};
use crate::mesh::AvatarMesh;
use crate::texture::Texture;

fn gltf_error(path: &Path, source: ::gltf::Error) -> MeshIoError {
    MeshIoError::Gltf {
        path: path.display().to_string(),
        source,
    }
}

#[derive(Default)]
struct Gathered {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    colors: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    any_normals_missing: bool,
    any_uvs: bool,
    texture_image: Option<usize>,
}

fn texture_from_gltf(path: &Path, data: ::gltf::image::Data) -> Result<Texture, MeshIoError> {
    use ::gltf::image::Format;
    let channels = match data.format {
        Format::R8 => 1,
        Format::R8G8 => 2,
        Format::R8G8B8 => 3,
        Format::R8G8B8A8 => 4,
        other => {
            return Err(format_error(
                path,
                format!("base-colour texture has unsupported pixel format {other:?} (need 8-bit)"),
            ))
        }
    };
    let rgb = data
        .pixels
        .chunks_exact(channels)
        .map(|c| match channels {
            1 | 2 => [c[0]; 3],
            _ => [c[0], c[1], c[2]],
        })
        .collect();
    Texture::new(data.width, data.height, rgb).map_err(MeshIoError::from)
}

fn gather_node(
    path: &Path,
    node: ::gltf::Node<'_>,
    parent: Mat4,
    buffers: &[::gltf::buffer::Data],
    out: &mut Gathered,
    depth: usize,
) -> Result<(), MeshIoError> {
    // Malformed files can make cycles; glTF forbids them, real scenes are shallow.
    if depth > 256 {
        return Err(format_error(
            path,
            format!(
                "node {} nests deeper than 256 levels (cycle?)",
                node.index()
            ),
        ));
    }
    let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
    if let Some(mesh) = node.mesh() {
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
        for (pi, prim) in mesh.primitives().enumerate() {
            let what = format!(
                "mesh {} ('{}') primitive {pi}",
                mesh.index(),
                mesh.name().unwrap_or("")
            );
            if prim.mode() != ::gltf::mesh::Mode::Triangles {
                log::warn!(
                    "{}: {what} has mode {:?}, only triangles are loaded; skipped",
                    path.display(),
                    prim.mode()
                );
                continue;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| format_error(path, format!("{what} has no readable POSITION")))?
                .map(|p| world.transform_point3(Vec3::from(p)))
                .collect();
            let n = positions.len();
            if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
                return Err(format_error(
                    path,
                    format!("{what}: POSITION {i} is not finite"),
                ));
            }
            let base = out.positions.len() as u32;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(ix) => ix.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if indices.len() % 3 != 0 {
                return Err(format_error(
                    path,
                    format!("{what}: {} indices is not a multiple of 3", indices.len()),
                ));
            }
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
                return Err(format_error(
                    path,
                    format!("{what}: index {bad} out of range for {n} vertices"),
                ));
            }
            for t in indices.chunks_exact(3) {
                let tri = [base + t[0], base + t[1], base + t[2]];
                out.triangles.push(if mirrored {
                    [tri[0], tri[2], tri[1]]
                } else {
                    tri
                });
            }
            match reader.read_normals() {
                Some(ns) => {
                    let ns: Vec<Vec3> = ns
                        .map(|v| (normal_matrix * Vec3::from(v)).normalize_or_zero())
                        .collect();
                    if ns.len() != n {
                        return Err(format_error(
                            path,
                            format!("{what}: {} normals for {n} positions", ns.len()),
                        ));
                    }
                    out.normals.extend(ns);
                }
                None => {
                    out.any_normals_missing = true;
                    out.normals.extend(std::iter::repeat_n(Vec3::ZERO, n));
                }
            }
            match reader.read_tex_coords(0) {
                Some(uv) => {
                    let uv: Vec<Vec2> = uv.into_f32().map(Vec2::from).collect();
                    if uv.len() != n {
                        return Err(format_error(
                            path,
                            format!("{what}: {} TEXCOORD_0 for {n} positions", uv.len()),
                        ));
                    }
                    out.any_uvs = true;
                    out.uvs.extend(uv);
                }
                None => out.uvs.extend(std::iter::repeat_n(Vec2::ZERO, n)),
            }
            let pbr = prim.material().pbr_metallic_roughness();
            let factor = pbr.base_color_factor();
            let colors: Vec<[f32; 3]> = match reader.read_colors(0) {
                Some(c) => c.into_rgb_f32().collect(),
                None => vec![[1.0; 3]; n],
            };
            if colors.len() != n {
                return Err(format_error(
                    path,
                    format!("{what}: {} COLOR_0 for {n} positions", colors.len()),
                ));
            }
            out.colors.extend(
                colors
                    .iter()
                    .map(|c| [c[0] * factor[0], c[1] * factor[1], c[2] * factor[2]]),
            );
            out.positions.extend(positions);
            if let Some(info) = pbr.base_color_texture() {
                let image = info.texture().source().index();
                match out.texture_image {
                    None => out.texture_image = Some(image),
                    Some(first) if first != image => log::warn!(
                        "{}: {what} uses base-colour image {image}; only image {first} is loaded",
                        path.display()
                    ),
                    Some(_) => {}
                }
            }
        }
    }
    for child in node.children() {
        gather_node(path, child, world, buffers, out, depth + 1)?;
    }
    Ok(())
}

/// Loads a `.gltf` (external or embedded buffers) or `.glb` avatar.
pub fn load_gltf(path: &Path, options: &LoadOptions) -> Result<AvatarMesh, MeshIoError> {
    let ::gltf::Gltf { document, blob } =
        ::gltf::Gltf::open(path).map_err(|e| gltf_error(path, e))?;
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    let buffers =
        ::gltf::import_buffers(&document, Some(base), blob).map_err(|e| gltf_error(path, e))?;
    let mut g = Gathered::default();
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next());
    match scene {
        Some(scene) => {
            for node in scene.nodes() {
                gather_node(path, node, Mat4::IDENTITY, &buffers, &mut g, 0)?;
            }
        }
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for node in document.nodes() {
                for c in node.children() {
                    if let Some(slot) = is_child.get_mut(c.index()) {
                        *slot = true;
                    }
                }
            }
            for node in document.nodes().filter(|n| !is_child[n.index()]) {
                gather_node(path, node, Mat4::IDENTITY, &buffers, &mut g, 0)?;
            }
        }
    }
    if g.triangles.is_empty() {
        return Err(format_error(path, "no triangle mesh in the scene"));
    }
    let normals = if g.any_normals_missing {
        Vec::new()
    } else {
        g.normals
    };
    let uvs = if g.any_uvs { g.uvs } else { Vec::new() };
    let colors = if g.colors.iter().all(|c| *c == [1.0; 3]) {
        Vec::new()
    } else {
        g.colors
    };
    let mut avatar = AvatarMesh::from_render_data(
        g.positions,
        normals,
        uvs,
        colors,
        g.triangles,
        &options.weld,
    )
    .map_err(|source| MeshIoError::Mesh {
        path: path.display().to_string(),
        source,
    })?;
    if options.load_texture {
        if let Some(index) = g.texture_image {
            let image = document
                .images()
                .nth(index)
                .ok_or_else(|| format_error(path, format!("image {index} does not exist")))?;
            let data = ::gltf::image::Data::from_source(image.source(), Some(base), &buffers)
                .map_err(|e| format_error(path, format!("base-colour image {index}: {e}")))?;
            avatar.base_color = Some(texture_from_gltf(path, data)?);
        }
    }
    log::debug!(
        "{}: {} render vertices welded to {} source vertices, {} triangles",
        path.display(),
        avatar.render_vertex_count(),
        avatar.source.vertex_count(),
        avatar.render_triangles.len()
    );
    Ok(avatar)
}

/// Interpolation of the morph-weight animation written by [`write_gltf_take_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TakeInterpolation {
    Step,
    Linear,
}

/// [`write_gltf_take_with`] with linear interpolation.
pub fn write_gltf_take(
    path: &Path,
    mesh: &AvatarMesh,
    frames: &[Vec<Vec3>],
    fps: f32,
) -> Result<(), MeshIoError> {
    write_gltf_take_with(path, mesh, frames, fps, TakeInterpolation::Linear)
}

/// A growing binary buffer with glTF buffer views and accessors.
struct BufferBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl BufferBuilder {
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn vec3(&mut self, data: &[Vec3]) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|v| v.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = self.view(&bytes, Some(34962));
        let b = crate::mesh::Aabb::from_points(data);
        let (min, max) = if b.is_empty() {
            (Vec3::ZERO, Vec3::ZERO)
        } else {
            (b.min, b.max)
        };
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5126, "count": data.len(), "type": "VEC3",
            "min": min.to_array(), "max": max.to_array(),
        }));
        self.accessors.len() - 1
    }

    fn floats(&mut self, data: &[f32], kind: &str, count: usize, min_max: bool) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        let mut a =
            json!({ "bufferView": view, "componentType": 5126, "count": count, "type": kind });
        if min_max {
            let min = data.iter().copied().fold(f32::INFINITY, f32::min);
            let max = data.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            a["min"] = json!([min]);
            a["max"] = json!([max]);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }
}

/// Writes an animated take: `mesh`'s render mesh in its rest pose (`render_positions`) plus one morph
/// target per frame. Each frame holds one position per **source** vertex (the retarget output); render
/// copies follow their source vertex. `.glb` paths get one binary file; other paths get JSON plus a
/// sibling `<stem>.bin`. The base-colour texture, when present, is embedded as PNG.
pub fn write_gltf_take_with(
    path: &Path,
    mesh: &AvatarMesh,
    frames: &[Vec<Vec3>],
    fps: f32,
    interpolation: TakeInterpolation,
) -> Result<(), MeshIoError> {
    if frames.is_empty() {
        return Err(format_error(path, "a take needs at least one frame"));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(format_error(
            path,
            format!("fps must be positive, got {fps}"),
        ));
    }
    let source_count = mesh.source.vertex_count();
    if let Some((k, f)) = frames
        .iter()
        .enumerate()
        .find(|(_, f)| f.len() != source_count)
    {
        return Err(format_error(
            path,
            format!(
                "frame {k} has {} positions, expected {source_count} (one per source vertex)",
                f.len()
            ),
        ));
    }
    let rest = &mesh.render_positions;
    let mut b = BufferBuilder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };

    let index_bytes: Vec<u8> = mesh
        .render_triangles
        .iter()
        .flatten()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let index_view = b.view(&index_bytes, Some(34963));
    b.accessors.push(json!({
        "bufferView": index_view, "componentType": 5125, "count": mesh.render_triangles.len() * 3, "type": "SCALAR",
    }));
    let indices = b.accessors.len() - 1;
    let position = b.vec3(rest);
    let mut attributes = json!({ "POSITION": position });
    if mesh.render_normals.len() == rest.len() {
        attributes["NORMAL"] = json!(b.vec3(&mesh.render_normals));
    }
    if mesh.render_uvs.len() == rest.len() {
        let uv: Vec<f32> = mesh.render_uvs.iter().flat_map(|v| v.to_array()).collect();
        let view = b.view(
            &uv.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>(),
            Some(34962),
        );
        b.accessors.push(json!({ "bufferView": view, "componentType": 5126, "count": rest.len(), "type": "VEC2" }));
        attributes["TEXCOORD_0"] = json!(b.accessors.len() - 1);
    }

    let mut targets = Vec::with_capacity(frames.len());
    let mut displacement = vec![Vec3::ZERO; rest.len()];
    for frame in frames {
        for (r, d) in displacement.iter_mut().enumerate() {
            let s = mesh.render_to_source.get(r).copied().unwrap_or(0) as usize;
            *d = frame.get(s).copied().unwrap_or(rest[r]) - rest[r];
        }
        targets.push(json!({ "POSITION": b.vec3(&displacement) }));
    }

    let n = frames.len();
    let times: Vec<f32> = (0..n).map(|k| k as f32 / fps).collect();
    let input = b.floats(&times, "SCALAR", n, true);
    let mut weights = vec![0.0f32; n * n];
    for k in 0..n {
        weights[k * n + k] = 1.0;
    }
    let output = b.floats(&weights, "SCALAR", n * n, false);

    let mut primitive =
        json!({ "attributes": attributes, "indices": indices, "mode": 4, "targets": targets });
    let mut doc = json!({
        "asset": { "version": "2.0", "generator": "vfa-geometry write_gltf_take" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": "avatar" }],
        "animations": [{
            "name": "take",
            "channels": [{ "sampler": 0, "target": { "node": 0, "path": "weights" } }],
            "samplers": [{
                "input": input, "output": output,
                "interpolation": match interpolation { TakeInterpolation::Step => "STEP", TakeInterpolation::Linear => "LINEAR" },
            }],
        }],
    });
    if let Some(texture) = &mesh.base_color {
        let png = encode_png(path, texture)?;
        let view = b.view(&png, None);
        doc["images"] = json!([{ "bufferView": view, "mimeType": "image/png" }]);
        doc["samplers"] = json!([{}]);
        doc["textures"] = json!([{ "source": 0, "sampler": 0 }]);
        doc["materials"] = json!([{ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 }, "metallicFactor": 0.0 } }]);
        primitive["material"] = json!(0);
    }
    let target_names: Vec<String> = (0..n).map(|k| format!("frame_{k:05}")).collect();
    doc["meshes"] = json!([{ "primitives": [primitive], "weights": vec![0.0f32; n], "extras": { "targetNames": target_names } }]);
    while b.bin.len() % 4 != 0 {
        b.bin.push(0);
    }
    doc["bufferViews"] = Value::Array(b.views);
    doc["accessors"] = Value::Array(b.accessors);

    let is_glb = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if is_glb {
        doc["buffers"] = json!([{ "byteLength": b.bin.len() }]);
        let mut json_bytes =
            serde_json::to_vec(&doc).map_err(|e| format_error(path, e.to_string()))?;
        while json_bytes.len() % 4 != 0 {
            json_bytes.push(b' ');
        }
        let total = 12 + 8 + json_bytes.len() + 8 + b.bin.len();
        let total = u32::try_from(total)
            .map_err(|_| format_error(path, "take exceeds the 4 GiB GLB limit"))?;
        let mut out = Vec::with_capacity(total as usize);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&total.to_le_bytes());
        out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json_bytes);
        out.extend_from_slice(&(b.bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&b.bin);
        std::fs::write(path, out).map_err(|e| io_error(path, e))
    } else {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("take");
        let bin_name = format!("{stem}.bin");
        doc["buffers"] = json!([{ "byteLength": b.bin.len(), "uri": bin_name }]);
        let bin_path = path.with_file_name(&bin_name);
        std::fs::write(&bin_path, &b.bin).map_err(|e| io_error(&bin_path, e))?;
        let text =
            serde_json::to_string_pretty(&doc).map_err(|e| format_error(path, e.to_string()))?;
        std::fs::write(path, text).map_err(|e| io_error(path, e))
    }
}

fn encode_png(path: &Path, texture: &Texture) -> Result<Vec<u8>, MeshIoError> {
    let raw: Vec<u8> = texture.rgb.iter().flatten().copied().collect();
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        &raw,
        texture.width,
        texture.height,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| format_error(path, format!("encoding the texture as PNG: {e}")))?;
    Ok(png)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;
    use crate::weld::WeldOptions;

    /// Unwelded unit quad (6 render vertices, 4 source vertices) with UVs and a 2×2 texture.
    fn quad() -> AvatarMesh {
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let uv = [
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
        ];
        let order = [0, 1, 2, 0, 2, 3];
        let mut a = AvatarMesh::from_render_data(
            order.iter().map(|&i| p[i]).collect(),
            vec![],
            order.iter().map(|&i| uv[i]).collect(),
            vec![],
            vec![[0, 1, 2], [3, 4, 5]],
            &WeldOptions::default(),
        )
        .unwrap();
        a.base_color = Some(
            Texture::new(2, 2, vec![[255, 0, 0], [0, 255, 0], [0, 0, 255], [9, 9, 9]]).unwrap(),
        );
        a
    }

    fn frames(a: &AvatarMesh) -> Vec<Vec<Vec3>> {
        (0..3)
            .map(|k| {
                a.source
                    .positions
                    .iter()
                    .map(|&p| p + Vec3::new(0.0, 0.0, 0.1 * k as f32))
                    .collect()
            })
            .collect()
    }

    fn check_reload(path: &Path, a: &AvatarMesh, f: &[Vec<Vec3>], interpolation: &str) {
        let (doc, buffers, images) = ::gltf::import(path).unwrap();
        let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
        assert_eq!(prim.morph_targets().count(), f.len());
        let reader = prim.reader(|b| Some(&buffers[b.index()].0[..]));
        let rest: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
        assert_eq!(rest, a.render_positions);
        for (k, (pos, _, _)) in reader.read_morph_targets().enumerate() {
            let d: Vec<Vec3> = pos.unwrap().map(Vec3::from).collect();
            for (r, dr) in d.iter().enumerate() {
                let expect = f[k][a.render_to_source[r] as usize];
                assert!((rest[r] + *dr - expect).length() < 1e-6);
            }
        }
        let anim = doc.animations().next().unwrap();
        let channel = anim.channels().next().unwrap();
        assert_eq!(
            channel.target().property(),
            ::gltf::animation::Property::MorphTargetWeights
        );
        assert_eq!(
            format!("{:?}", channel.sampler().interpolation()).to_uppercase(),
            interpolation
        );
        let ar = channel.reader(|b| Some(&buffers[b.index()].0[..]));
        let times: Vec<f32> = ar.read_inputs().unwrap().collect();
        assert_eq!(times, vec![0.0, 0.04, 0.08]);
        assert_eq!(images.len(), 1);
        assert_eq!((images[0].width, images[0].height), (2, 2));
        // Our own loader reads the rest pose and the embedded texture back.
        let b = load_gltf(path, &LoadOptions::default()).unwrap();
        assert_eq!(b.source.vertex_count(), 4);
        assert_eq!(b.base_color, a.base_color);
    }

    #[test]
    fn take_round_trips_through_gltf_crate_gltf_and_glb() {
        let a = quad();
        let f = frames(&a);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("take.gltf");
        write_gltf_take(&p, &a, &f, 25.0).unwrap();
        assert!(dir.path().join("take.bin").exists());
        check_reload(&p, &a, &f, "LINEAR");
        let p = dir.path().join("take.glb");
        write_gltf_take_with(&p, &a, &f, 25.0, TakeInterpolation::Step).unwrap();
        check_reload(&p, &a, &f, "STEP");
    }

    #[test]
    fn take_rejects_wrong_frame_sizes() {
        let a = quad();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.gltf");
        let err = write_gltf_take(&p, &a, &[vec![Vec3::ZERO; 3]], 25.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("frame 0") && err.contains("bad.gltf"), "{err}");
        assert!(write_gltf_take(&p, &a, &[], 25.0).is_err());
        assert!(write_gltf_take(&p, &a, &frames(&a), 0.0).is_err());
    }

    #[test]
    fn node_transforms_apply_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        // One triangle in an embedded base64 buffer, under a node translated by (0, 0, 5) and scaled 2.
        let mut bin = Vec::new();
        for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            for c in v {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64_encode(&bin)
        );
        let doc = json!({
            "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"children": [1], "translation": [0.0, 0.0, 5.0]}, {"mesh": 0, "scale": [2.0, 2.0, 2.0]}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "buffers": [{"byteLength": 36, "uri": uri}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]}],
        });
        let p = dir.path().join("tri.gltf");
        std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
        let a = load_gltf(&p, &LoadOptions::default()).unwrap();
        assert_eq!(
            a.source.positions,
            vec![
                Vec3::new(0.0, 0.0, 5.0),
                Vec3::new(2.0, 0.0, 5.0),
                Vec3::new(0.0, 2.0, 5.0)
            ]
        );
        assert!((a.render_normals[0] - Vec3::Z).length() < 1e-6);
        std::fs::write(&p, "{ not json").unwrap();
        let msg = load_gltf(&p, &LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("tri.gltf"), "{msg}");
    }

    fn base64_encode(data: &[u8]) -> String {
        const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for c in data.chunks(3) {
            let n = (u32::from(c[0]) << 16)
                | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
                | u32::from(*c.get(2).unwrap_or(&0));
            for k in 0..4 {
                if k <= c.len() {
                    s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
                } else {
                    s.push('=');
                }
            }
        }
        s
    }
}

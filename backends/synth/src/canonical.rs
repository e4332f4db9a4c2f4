//! MediaPipe's canonical face (`geometry_pipeline_metadata_landmarks.binarypb`): a protobuf binary of
//! `GeometryPipelineMetadata` (mediapipe/modules/face_geometry/protos/geometry_pipeline_metadata.proto):
//! field 1 `canonical_mesh` (Mesh3d), field 2 repeated `procrustes_landmark_basis`
//! (WeightedLandmarkRef { 1: landmark_id uint32, 2: weight float }), field 3 `input_source` (enum).
//! Mesh3d (mesh_3d.proto): 1 `vertex_type` (0 = VERTEX_PT: x, y, z, u, v per vertex), 2 `primitive_type`
//! (0 = TRIANGLE), 3 repeated float `vertex_buffer`, 4 repeated uint32 `index_buffer`.
//!
//! The file is proto2, so repeated scalars may arrive packed or unpacked; both are accepted. Positions are
//! in centimetres in the file and converted to metres here. The reader is a minimal wire-format parser
//! (varint, fixed32, fixed64, length-delimited) that never panics: every malformed input becomes a
//! [`CanonicalError`] naming the byte offset.

use std::path::Path;

use glam::{Vec2, Vec3};

/// Number of mesh landmarks / vertices of the canonical face.
pub const CANONICAL_VERTEX_COUNT: usize = 468;
/// Number of triangles of the canonical face.
pub const CANONICAL_TRIANGLE_COUNT: usize = 898;

/// The canonical face mesh: vertex i is MediaPipe landmark i.
#[derive(Clone, Debug, PartialEq)]
pub struct CanonicalFace {
    /// Head frame, metres (+X the subject's left, +Y up, +Z out of the face).
    pub positions: Vec<Vec3>,
    /// Texture coordinates as stored in the file (u right, v down: the forehead has small v).
    pub uvs: Vec<Vec2>,
    /// Triangles as stored (counter-clockwise seen from the front, +Z).
    pub triangles: Vec<[u32; 3]>,
    /// Procrustes weights: (landmark id, weight).
    pub procrustes_weights: Vec<(u32, f32)>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CanonicalError {
    #[error("canonical face {path}: {message}")]
    Io { path: String, message: String },
    #[error("canonical face: byte {offset}: {what}")]
    Wire { offset: usize, what: String },
    #[error("canonical face: {what}")]
    Content { what: String },
}

const CM_TO_M: f32 = 0.01;

/// Reads and parses the file.
pub fn load_canonical_face(path: &Path) -> Result<CanonicalFace, CanonicalError> {
    let bytes = std::fs::read(path).map_err(|e| CanonicalError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_canonical_face(&bytes)
}

/// Parses the bytes of a `GeometryPipelineMetadata` message.
pub fn parse_canonical_face(bytes: &[u8]) -> Result<CanonicalFace, CanonicalError> {
    let mut reader = Reader::new(bytes, 0);
    let mut mesh: Option<MeshFields> = None;
    let mut procrustes_weights = Vec::new();
    while !reader.at_end() {
        let (field, value) = reader.field()?;
        match (field, value) {
            (1, Value::Bytes(start, body)) => {
                // Repeated occurrences of a singular message merge in protobuf; the file has one.
                let parsed = parse_mesh(body, start)?;
                mesh = Some(match mesh.take() {
                    Some(mut m) => {
                        m.vertices.extend(parsed.vertices);
                        m.indices.extend(parsed.indices);
                        m.vertex_type = parsed.vertex_type.or(m.vertex_type);
                        m.primitive_type = parsed.primitive_type.or(m.primitive_type);
                        m
                    }
                    None => parsed,
                });
            }
            (2, Value::Bytes(start, body)) => {
                procrustes_weights.push(parse_weighted_ref(body, start)?)
            }
            (1 | 2, _) => {
                return Err(CanonicalError::Wire {
                    offset: reader.last_field_offset,
                    what: format!("field {field} must be length-delimited (a message)"),
                })
            }
            _ => {} // input_source and unknown fields: not needed.
        }
    }
    let mesh = mesh.ok_or_else(|| CanonicalError::Content {
        what: "no canonical_mesh (field 1)".into(),
    })?;
    build_face(mesh, procrustes_weights)
}

struct MeshFields {
    vertex_type: Option<u64>,
    primitive_type: Option<u64>,
    vertices: Vec<f32>,
    indices: Vec<u32>,
}

fn parse_mesh(bytes: &[u8], base: usize) -> Result<MeshFields, CanonicalError> {
    let mut reader = Reader::new(bytes, base);
    let mut mesh = MeshFields {
        vertex_type: None,
        primitive_type: None,
        vertices: Vec::new(),
        indices: Vec::new(),
    };
    while !reader.at_end() {
        let (field, value) = reader.field()?;
        let at = reader.last_field_offset;
        match (field, value) {
            (1, Value::Varint(v)) => mesh.vertex_type = Some(v),
            (2, Value::Varint(v)) => mesh.primitive_type = Some(v),
            (3, Value::Fixed32(bits)) => mesh.vertices.push(f32::from_bits(bits)),
            (3, Value::Bytes(start, body)) => {
                if body.len() % 4 != 0 {
                    return Err(CanonicalError::Wire {
                        offset: start,
                        what: format!(
                            "packed vertex_buffer of {} bytes is not a multiple of 4",
                            body.len()
                        ),
                    });
                }
                mesh.vertices.extend(
                    body.chunks_exact(4)
                        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                );
            }
            (4, Value::Varint(v)) => mesh.indices.push(index_u32(v, at)?),
            (4, Value::Bytes(start, body)) => {
                let mut packed = Reader::new(body, start);
                while !packed.at_end() {
                    let at = packed.offset();
                    let v = packed.varint()?;
                    mesh.indices.push(index_u32(v, at)?);
                }
            }
            (1..=4, _) => {
                return Err(CanonicalError::Wire {
                    offset: at,
                    what: format!("Mesh3d field {field} has the wrong wire type"),
                })
            }
            _ => {}
        }
    }
    Ok(mesh)
}

fn index_u32(v: u64, offset: usize) -> Result<u32, CanonicalError> {
    u32::try_from(v).map_err(|_| CanonicalError::Wire {
        offset,
        what: format!("index {v} does not fit uint32"),
    })
}

fn parse_weighted_ref(bytes: &[u8], base: usize) -> Result<(u32, f32), CanonicalError> {
    let mut reader = Reader::new(bytes, base);
    let (mut id, mut weight) = (0u32, 0f32);
    while !reader.at_end() {
        let (field, value) = reader.field()?;
        let at = reader.last_field_offset;
        match (field, value) {
            (1, Value::Varint(v)) => id = index_u32(v, at)?,
            (2, Value::Fixed32(bits)) => weight = f32::from_bits(bits),
            (1 | 2, _) => {
                return Err(CanonicalError::Wire {
                    offset: at,
                    what: format!("WeightedLandmarkRef field {field} has the wrong wire type"),
                })
            }
            _ => {}
        }
    }
    Ok((id, weight))
}

fn build_face(
    mesh: MeshFields,
    procrustes_weights: Vec<(u32, f32)>,
) -> Result<CanonicalFace, CanonicalError> {
    let content = |what: String| CanonicalError::Content { what };
    if mesh.vertex_type.unwrap_or(0) != 0 {
        return Err(content(format!(
            "vertex_type {} unsupported, expected 0 (VERTEX_PT)",
            mesh.vertex_type.unwrap_or(0)
        )));
    }
    if mesh.primitive_type.unwrap_or(0) != 0 {
        return Err(content(format!(
            "primitive_type {} unsupported, expected 0 (TRIANGLE)",
            mesh.primitive_type.unwrap_or(0)
        )));
    }
    if mesh.vertices.len() != CANONICAL_VERTEX_COUNT * 5 {
        return Err(content(format!(
            "vertex_buffer has {} floats, expected {} ({} vertices × 5)",
            mesh.vertices.len(),
            CANONICAL_VERTEX_COUNT * 5,
            CANONICAL_VERTEX_COUNT
        )));
    }
    if mesh.indices.len() != CANONICAL_TRIANGLE_COUNT * 3 {
        return Err(content(format!(
            "index_buffer has {} indices, expected {} ({} triangles × 3)",
            mesh.indices.len(),
            CANONICAL_TRIANGLE_COUNT * 3,
            CANONICAL_TRIANGLE_COUNT
        )));
    }
    if let Some((i, v)) = mesh
        .vertices
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
    {
        return Err(content(format!("vertex_buffer[{i}] = {v} is not finite")));
    }
    let positions = mesh
        .vertices
        .chunks_exact(5)
        .map(|c| Vec3::new(c[0], c[1], c[2]) * CM_TO_M)
        .collect();
    let uvs = mesh
        .vertices
        .chunks_exact(5)
        .map(|c| Vec2::new(c[3], c[4]))
        .collect();
    if let Some((i, v)) = mesh
        .indices
        .iter()
        .enumerate()
        .find(|(_, &v)| v as usize >= CANONICAL_VERTEX_COUNT)
    {
        return Err(content(format!(
            "index_buffer[{i}] = {v} is out of range (< {CANONICAL_VERTEX_COUNT})"
        )));
    }
    let triangles = mesh
        .indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    if let Some((id, _)) = procrustes_weights
        .iter()
        .find(|(id, _)| *id as usize >= CANONICAL_VERTEX_COUNT)
    {
        return Err(content(format!(
            "procrustes landmark_id {id} is out of range"
        )));
    }
    Ok(CanonicalFace {
        positions,
        uvs,
        triangles,
        procrustes_weights,
    })
}

/// A field value; `Bytes` carries the absolute offset of its first byte.
enum Value<'a> {
    Varint(u64),
    Fixed32(u32),
    Fixed64,
    Bytes(usize, &'a [u8]),
}

/// Protobuf wire-format reader over a slice that starts at absolute offset `base`.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    base: usize,
    last_field_offset: usize,
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8], base: usize) -> Reader<'a> {
        Reader {
            bytes,
            pos: 0,
            base,
            last_field_offset: base,
        }
    }

    fn at_end(&self) -> bool {
        self.pos >= self.bytes.len()
    }

    fn offset(&self) -> usize {
        self.base + self.pos
    }

    fn err(&self, offset: usize, what: impl Into<String>) -> CanonicalError {
        CanonicalError::Wire {
            offset,
            what: what.into(),
        }
    }

    fn varint(&mut self) -> Result<u64, CanonicalError> {
        let start = self.offset();
        let mut value = 0u64;
        for i in 0..10 {
            let Some(&b) = self.bytes.get(self.pos) else {
                return Err(self.err(start, "varint runs past the end of the data"));
            };
            self.pos += 1;
            if i == 9 && b > 1 {
                return Err(self.err(start, "varint longer than 64 bits"));
            }
            value |= u64::from(b & 0x7f) << (7 * i);
            if b & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(self.err(start, "varint longer than 10 bytes"))
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], CanonicalError> {
        let start = self.offset();
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(self.err(
                start,
                format!(
                    "{what} needs {n} bytes, only {} left",
                    self.bytes.len() - self.pos
                ),
            ));
        };
        let slice = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(slice)
    }

    /// One tag and its value.
    fn field(&mut self) -> Result<(u64, Value<'a>), CanonicalError> {
        self.last_field_offset = self.offset();
        let tag = self.varint()?;
        let field = tag >> 3;
        if field == 0 {
            return Err(self.err(self.last_field_offset, "field number 0 is invalid"));
        }
        let value = match tag & 7 {
            0 => Value::Varint(self.varint()?),
            1 => {
                self.take(8, "fixed64")?;
                Value::Fixed64
            }
            2 => {
                let len_at = self.offset();
                let len = self.varint()?;
                let len = usize::try_from(len)
                    .map_err(|_| self.err(len_at, format!("length {len} too large")))?;
                let start = self.offset();
                Value::Bytes(start, self.take(len, "length-delimited field")?)
            }
            5 => {
                let b = self.take(4, "fixed32")?;
                Value::Fixed32(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            }
            wt => {
                return Err(self.err(
                    self.last_field_offset,
                    format!(
                        "wire type {wt} of field {field} is not supported (expected 0, 1, 2 or 5)"
                    ),
                ))
            }
        };
        Ok((field, value))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn model_bytes() -> Option<Vec<u8>> {
        let home = std::env::var_os("HOME")?;
        let path = Path::new(&home)
            .join(".cache/vfad/models/geometry_pipeline_metadata_landmarks.binarypb");
        std::fs::read(path).ok()
    }

    /// Builds a message by hand so the reader is tested without the model file.
    fn varint(mut v: u64, out: &mut Vec<u8>) {
        loop {
            let b = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                out.push(b);
                return;
            }
            out.push(b | 0x80);
        }
    }

    fn synthetic_message(packed: bool) -> Vec<u8> {
        let mut mesh = Vec::new();
        varint(1 << 3, &mut mesh);
        varint(0, &mut mesh);
        let floats: Vec<f32> = (0..CANONICAL_VERTEX_COUNT * 5).map(|i| i as f32).collect();
        let indices: Vec<u32> = (0..CANONICAL_TRIANGLE_COUNT * 3)
            .map(|i| (i % 468) as u32)
            .collect();
        if packed {
            varint((3 << 3) | 2, &mut mesh);
            varint((floats.len() * 4) as u64, &mut mesh);
            floats.iter().for_each(|f| mesh.extend(f.to_le_bytes()));
            let mut packed_idx = Vec::new();
            indices
                .iter()
                .for_each(|&i| varint(u64::from(i), &mut packed_idx));
            varint((4 << 3) | 2, &mut mesh);
            varint(packed_idx.len() as u64, &mut mesh);
            mesh.extend(packed_idx);
        } else {
            for f in &floats {
                varint((3 << 3) | 5, &mut mesh);
                mesh.extend(f.to_le_bytes());
            }
            for &i in &indices {
                varint(4 << 3, &mut mesh);
                varint(u64::from(i), &mut mesh);
            }
        }
        let mut msg = Vec::new();
        varint(3 << 3, &mut msg);
        varint(1, &mut msg);
        let mut wref = Vec::new();
        varint(1 << 3, &mut wref);
        varint(300, &mut wref);
        varint((2 << 3) | 5, &mut wref);
        wref.extend(0.25f32.to_le_bytes());
        varint((2 << 3) | 2, &mut msg);
        varint(wref.len() as u64, &mut msg);
        msg.extend(wref);
        varint((1 << 3) | 2, &mut msg);
        varint(mesh.len() as u64, &mut msg);
        msg.extend(mesh);
        msg
    }

    #[test]
    fn packed_and_unpacked_repeated_fields_parse_the_same() {
        let a = parse_canonical_face(&synthetic_message(true)).unwrap();
        let b = parse_canonical_face(&synthetic_message(false)).unwrap();
        assert_eq!(a, b);
        // Vertex 2 is floats 10..15: position (10, 11, 12) cm, uv (13, 14).
        assert!((a.positions[2] - Vec3::new(0.10, 0.11, 0.12)).length() < 1e-6);
        assert_eq!(a.uvs[2], Vec2::new(13.0, 14.0));
        assert_eq!(a.triangles[1], [3, 4, 5]);
        assert_eq!(a.procrustes_weights, vec![(300, 0.25)]);
    }

    #[test]
    fn truncated_or_corrupt_bytes_give_errors_not_panics() {
        let msg = synthetic_message(true);
        for cut in [1, 2, 5, 17, msg.len() / 2, msg.len() - 1] {
            assert!(parse_canonical_face(&msg[..cut]).is_err(), "cut at {cut}");
        }
        // Flipping bytes anywhere must never panic (errors or, rarely, a different valid parse).
        let mut state = 0x1234_5678_9abc_def0u64;
        for _ in 0..2000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let mut bad = msg.clone();
            let at = (state as usize) % bad.len();
            bad[at] = (state >> 32) as u8;
            let _ = parse_canonical_face(&bad);
        }
        // A varint that never ends names its offset.
        let err = parse_canonical_face(&[0x08, 0xff, 0xff]).unwrap_err();
        assert_eq!(
            err,
            CanonicalError::Wire {
                offset: 1,
                what: "varint runs past the end of the data".into()
            }
        );
        // A length running past the end.
        let err = parse_canonical_face(&[0x0a, 0x05, 0x00]).unwrap_err();
        assert!(
            matches!(err, CanonicalError::Wire { offset: 2, .. }),
            "{err:?}"
        );
        assert!(matches!(
            parse_canonical_face(&[]).unwrap_err(),
            CanonicalError::Content { .. }
        ));
    }

    #[test]
    fn model_file_matches_the_canonical_obj_shared_data() {
        let Some(obj_path) = vfa_backend::testing::shared_data(
            "avatars/mediapipe-canonical-face/canonical_face_model.obj",
        ) else {
            return;
        };
        let Some(bytes) = model_bytes() else {
            eprintln!("skipping: ~/.cache/vfad/models/geometry_pipeline_metadata_landmarks.binarypb absent");
            return;
        };
        let face = parse_canonical_face(&bytes).unwrap();
        assert_eq!(face.positions.len(), 468);
        assert_eq!(face.uvs.len(), 468);
        assert_eq!(face.triangles.len(), 898);
        let obj = std::fs::read_to_string(obj_path).unwrap();
        // The OBJ is in centimetres with the same vertex order; its `vt` rows flip v (OBJ's v points up).
        let obj_v: Vec<Vec3> = obj
            .lines()
            .filter_map(|l| l.strip_prefix("v "))
            .map(|l| {
                let c: Vec<f32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                Vec3::new(c[0], c[1], c[2])
            })
            .collect();
        assert_eq!(obj_v.len(), 468);
        for (i, (p, q)) in face.positions.iter().zip(&obj_v).enumerate() {
            assert!(
                (*p * 100.0 - *q).length() < 1e-4,
                "vertex {i}: {p} m vs {q} cm"
            );
        }
        // Triangles: the OBJ's `f a/t b/t c/t` rows are 1-based; same count and set of triangles.
        let obj_f: Vec<[u32; 3]> = obj
            .lines()
            .filter_map(|l| l.strip_prefix("f "))
            .map(|l| {
                let c: Vec<u32> = l
                    .split_whitespace()
                    .map(|x| x.split('/').next().unwrap().parse::<u32>().unwrap() - 1)
                    .collect();
                [c[0], c[1], c[2]]
            })
            .collect();
        assert_eq!(obj_f.len(), 898);
        let canon = |t: &[u32; 3]| {
            let m = (0..3).min_by_key(|&k| t[k]).unwrap();
            [t[m], t[(m + 1) % 3], t[(m + 2) % 3]]
        };
        let mut a: Vec<_> = face.triangles.iter().map(canon).collect();
        let mut b: Vec<_> = obj_f.iter().map(canon).collect();
        a.sort_unstable();
        b.sort_unstable();
        assert_eq!(a, b);
        // Procrustes basis as in the pbtxt beside it: landmark 4 weighs 0.0709099…
        assert!(face
            .procrustes_weights
            .iter()
            .any(|&(id, w)| id == 4 && (w - 0.070_909_94).abs() < 1e-6));
        // Forehead (10) above the chin (152), nose tip (1) in front: head-frame axes.
        assert!(face.positions[10].y > face.positions[152].y);
        assert!(face.positions[1].z > face.positions[10].z);
        // UV v grows downwards: the forehead has the smaller v.
        assert!(face.uvs[10].y < face.uvs[152].y);
    }
}

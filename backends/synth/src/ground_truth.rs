//! Per-frame ground truth written beside a take, and its reader.
//!
//! # Format
//!
//! A take `NAME.EXT` (e.g. `take.mcap`) gets a directory `NAME.gt/` beside it ([`ground_truth_dir`])
//! holding three files:
//!
//! - **`frames.jsonl`** — one JSON object per line, one line per frame, in frame order:
//!   - `frame` (u64): the frame index in the take (0-based);
//!   - `device_timestamp_ns` (u64): the device timestamp of the frame's colour and depth images;
//!   - `camera_from_head` (16 numbers): the head pose as a 4×4 matrix, **row-major**, mapping head-frame
//!     points (metres; +X the subject's left, +Y up, +Z out of the face) to the colour camera frame
//!     (metres; OpenCV: x right, y down, z forward); the last row is 0 0 0 1;
//!   - `expression` (object): the fields of [`Expression`] (`jaw_open`, `smile`, `pucker`, `lip_press`,
//!     `brow_raise`, `brow_furrow`, `blink_left`, `blink_right`, `cheek_puff` in [0, 1]; `gaze` = [yaw,
//!     pitch] radians);
//!   - `landmarks_camera_m` (478 × [x, y, z]): MediaPipe's 478 landmarks in the colour camera frame, metres;
//!   - `landmarks_color_px` (478 × [u, v] or null): the same projected into the colour image with the
//!     calibration's Brown–Conrady model (OpenCV pixel convention: (0, 0) is the centre of the top-left
//!     pixel); null where the point cannot be projected (behind the camera, outside the metric radius);
//!   - `landmarks_visible` (478 booleans): inside the colour image and not hidden, by the colour render's
//!     z-buffer (a landmark up to 5 mm behind the rendered surface counts as visible).
//! - **`mesh_topology.obj`** — the first frame's mesh in the **head frame**: `v x y z` (metres), `vt u v`
//!   (one per vertex, same order; OBJ convention v up, i.e. `v_obj = 1 − v_texture`), and `f a/a b/b c/c`
//!   (1-based, counter-clockwise seen from outside). Topology and UVs are the same for every frame.
//! - **`vertices.f32`** — every frame's vertex positions in the **colour camera frame**, metres:
//!   little-endian f32, frame-major, `frames × vertex_count × [x, y, z]` (vertex_count from the OBJ; frame
//!   k's block starts at byte `12 · vertex_count · k` and belongs to line k of `frames.jsonl`).

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use glam::{Affine3A, Mat4, Vec2, Vec3};
use serde::{Deserialize, Serialize};
use vfa_backend::Calibration;

use crate::frame::{ActorFrame, Expression};

/// Landmarks per frame (468 mesh points + 10 iris points).
pub const LANDMARK_COUNT: usize = 478;

#[derive(Debug, thiserror::Error)]
pub enum GroundTruthError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path} line {line}: {problem}")]
    Json {
        path: String,
        line: usize,
        problem: String,
    },
    #[error("{path}: {problem}")]
    Format { path: String, problem: String },
    #[error("ground truth frame {frame}: {problem}")]
    Frame { frame: u64, problem: String },
}

/// One line of `frames.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    pub frame: u64,
    pub device_timestamp_ns: u64,
    pub camera_from_head: [f32; 16],
    pub expression: Expression,
    pub landmarks_camera_m: Vec<[f32; 3]>,
    pub landmarks_color_px: Vec<Option<[f32; 2]>>,
    pub landmarks_visible: Vec<bool>,
}

impl FrameTruth {
    /// The pose as an affine transform (head → colour camera).
    pub fn camera_from_head(&self) -> Affine3A {
        Affine3A::from_mat4(Mat4::from_cols_array(&self.camera_from_head).transpose())
    }
}

/// `take.mcap` → `take.gt` (the same directory, the extension replaced).
pub fn ground_truth_dir(take: &Path) -> PathBuf {
    take.with_extension("gt")
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> GroundTruthError + '_ {
    move |source| GroundTruthError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Row-major 4×4 of an affine transform.
pub fn row_major(transform: &Affine3A) -> [f32; 16] {
    Mat4::from(*transform).transpose().to_cols_array()
}

/// Writes a take's ground truth, frame by frame.
pub struct GroundTruthWriter {
    dir: PathBuf,
    calibration: Calibration,
    frames: BufWriter<File>,
    vertices: BufWriter<File>,
    vertex_count: Option<usize>,
    frames_written: u64,
}

impl std::fmt::Debug for GroundTruthWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GroundTruthWriter")
            .field("dir", &self.dir)
            .field("frames_written", &self.frames_written)
            .finish()
    }
}

impl GroundTruthWriter {
    /// Creates (or empties) the ground-truth directory `dir` (see [`ground_truth_dir`]).
    pub fn create(
        dir: &Path,
        calibration: &Calibration,
    ) -> Result<GroundTruthWriter, GroundTruthError> {
        std::fs::create_dir_all(dir).map_err(io_error(dir))?;
        let frames_path = dir.join("frames.jsonl");
        let vertices_path = dir.join("vertices.f32");
        Ok(GroundTruthWriter {
            dir: dir.to_path_buf(),
            calibration: calibration.clone(),
            frames: BufWriter::new(File::create(&frames_path).map_err(io_error(&frames_path))?),
            vertices: BufWriter::new(
                File::create(&vertices_path).map_err(io_error(&vertices_path))?,
            ),
            vertex_count: None,
            frames_written: 0,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn frames_written(&self) -> u64 {
        self.frames_written
    }

    /// Appends one frame. `visible` is the per-landmark visibility from the colour render (e.g.
    /// `KinectSimulator::color_visibility` of the landmarks in the camera frame).
    pub fn write_frame(
        &mut self,
        index: u64,
        device_timestamp_ns: u64,
        frame: &ActorFrame,
        visible: &[bool],
    ) -> Result<(), GroundTruthError> {
        let bad = |problem: String| GroundTruthError::Frame {
            frame: index,
            problem,
        };
        if frame.landmarks.len() != LANDMARK_COUNT {
            return Err(bad(format!(
                "{} landmarks, expected {LANDMARK_COUNT}",
                frame.landmarks.len()
            )));
        }
        if visible.len() != LANDMARK_COUNT {
            return Err(bad(format!(
                "{} visibility flags, expected {LANDMARK_COUNT}",
                visible.len()
            )));
        }
        match self.vertex_count {
            None => {
                self.write_topology(frame)?;
                self.vertex_count = Some(frame.positions.len());
            }
            Some(n) if n != frame.positions.len() => {
                return Err(bad(format!(
                    "{} vertices, but the take's first frame had {n}",
                    frame.positions.len()
                )));
            }
            Some(_) => {}
        }
        let intrinsics = &self.calibration.color.intrinsics;
        let landmarks_camera_m: Vec<[f32; 3]> = frame
            .landmarks
            .iter()
            .map(|&p| frame.to_camera(p).to_array())
            .collect();
        let landmarks_color_px = landmarks_camera_m
            .iter()
            .map(|p| intrinsics.project(p.map(|v| v * 1000.0)))
            .collect();
        let truth = FrameTruth {
            frame: index,
            device_timestamp_ns,
            camera_from_head: row_major(&frame.pose.camera_from_head),
            expression: frame.expression,
            landmarks_camera_m,
            landmarks_color_px,
            landmarks_visible: visible.to_vec(),
        };
        let frames_path = self.dir.join("frames.jsonl");
        let line =
            serde_json::to_string(&truth).map_err(|e| bad(format!("cannot serialise: {e}")))?;
        writeln!(self.frames, "{line}").map_err(io_error(&frames_path))?;
        let mut bytes = Vec::with_capacity(frame.positions.len() * 12);
        for &p in &frame.positions {
            for v in frame.to_camera(p).to_array() {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        let vertices_path = self.dir.join("vertices.f32");
        self.vertices
            .write_all(&bytes)
            .map_err(io_error(&vertices_path))?;
        self.frames_written += 1;
        Ok(())
    }

    fn write_topology(&self, frame: &ActorFrame) -> Result<(), GroundTruthError> {
        let path = self.dir.join("mesh_topology.obj");
        let n = frame.positions.len();
        if frame.uvs.len() != n {
            return Err(GroundTruthError::Frame {
                frame: self.frames_written,
                problem: format!("{} uvs for {n} vertices", frame.uvs.len()),
            });
        }
        if let Some(t) = frame
            .triangles
            .iter()
            .find(|t| t.iter().any(|&k| k as usize >= n))
        {
            return Err(GroundTruthError::Frame {
                frame: self.frames_written,
                problem: format!("triangle {t:?} indexes past {n} vertices"),
            });
        }
        let mut out = BufWriter::new(File::create(&path).map_err(io_error(&path))?);
        let mut text = String::with_capacity(n * 40 + frame.triangles.len() * 24);
        text.push_str(
            "# vfa-synth ground truth: first frame's mesh, head frame (metres), one vt per v\n",
        );
        for p in &frame.positions {
            text.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
        }
        for uv in &frame.uvs {
            text.push_str(&format!("vt {} {}\n", uv.x, 1.0 - uv.y));
        }
        for t in &frame.triangles {
            let [a, b, c] = t.map(|k| k + 1);
            text.push_str(&format!("f {a}/{a} {b}/{b} {c}/{c}\n"));
        }
        out.write_all(text.as_bytes()).map_err(io_error(&path))?;
        out.flush().map_err(io_error(&path))
    }

    /// Flushes both streams (also done on drop, but errors are only reported here).
    pub fn finish(mut self) -> Result<(), GroundTruthError> {
        let frames_path = self.dir.join("frames.jsonl");
        self.frames.flush().map_err(io_error(&frames_path))?;
        let vertices_path = self.dir.join("vertices.f32");
        self.vertices.flush().map_err(io_error(&vertices_path))
    }
}

/// A take's ground truth read back.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    pub frames: Vec<FrameTruth>,
    /// Head frame, from `mesh_topology.obj`.
    pub rest_positions: Vec<Vec3>,
    /// Texture convention (v down), converted back from the OBJ's v-up.
    pub uvs: Vec<Vec2>,
    pub triangles: Vec<[u32; 3]>,
    /// `frames.len()` blocks of `rest_positions.len()` camera-frame vertices.
    pub vertices_camera_m: Vec<Vec3>,
}

impl GroundTruth {
    pub fn vertex_count(&self) -> usize {
        self.rest_positions.len()
    }

    /// Frame k's vertices in the colour camera frame.
    pub fn frame_vertices(&self, k: usize) -> Option<&[Vec3]> {
        let n = self.vertex_count();
        self.vertices_camera_m.get(k * n..(k + 1) * n)
    }

    pub fn read(dir: &Path) -> Result<GroundTruth, GroundTruthError> {
        let frames_path = dir.join("frames.jsonl");
        let reader = BufReader::new(File::open(&frames_path).map_err(io_error(&frames_path))?);
        let mut frames = Vec::new();
        for (i, line) in reader.lines().enumerate() {
            let line = line.map_err(io_error(&frames_path))?;
            if line.trim().is_empty() {
                continue;
            }
            let truth: FrameTruth =
                serde_json::from_str(&line).map_err(|e| GroundTruthError::Json {
                    path: frames_path.display().to_string(),
                    line: i + 1,
                    problem: e.to_string(),
                })?;
            for (what, got) in [
                ("landmarks_camera_m", truth.landmarks_camera_m.len()),
                ("landmarks_color_px", truth.landmarks_color_px.len()),
                ("landmarks_visible", truth.landmarks_visible.len()),
            ] {
                if got != LANDMARK_COUNT {
                    return Err(GroundTruthError::Json {
                        path: frames_path.display().to_string(),
                        line: i + 1,
                        problem: format!("`{what}` has {got} entries, expected {LANDMARK_COUNT}"),
                    });
                }
            }
            frames.push(truth);
        }
        let (rest_positions, uvs, triangles) = read_obj(&dir.join("mesh_topology.obj"))?;
        let vertices_path = dir.join("vertices.f32");
        let mut bytes = Vec::new();
        File::open(&vertices_path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(io_error(&vertices_path))?;
        let expected = frames.len() * rest_positions.len() * 12;
        if bytes.len() != expected {
            return Err(GroundTruthError::Format {
                path: vertices_path.display().to_string(),
                problem: format!(
                    "{} bytes, expected {expected} ({} frames × {} vertices × 12)",
                    bytes.len(),
                    frames.len(),
                    rest_positions.len()
                ),
            });
        }
        let floats: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let vertices_camera_m = floats
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        Ok(GroundTruth {
            frames,
            rest_positions,
            uvs,
            triangles,
            vertices_camera_m,
        })
    }
}

type ObjMesh = (Vec<Vec3>, Vec<Vec2>, Vec<[u32; 3]>);

/// Reads the OBJ subset [`GroundTruthWriter`] writes (v, vt, f with v/vt corners, vt index = v index).
fn read_obj(path: &Path) -> Result<ObjMesh, GroundTruthError> {
    let mut text = String::new();
    File::open(path)
        .and_then(|mut f| f.read_to_string(&mut text))
        .map_err(io_error(path))?;
    let bad = |line: usize, problem: String| GroundTruthError::Format {
        path: path.display().to_string(),
        problem: format!("line {line}: {problem}"),
    };
    let (mut positions, mut uvs, mut triangles) = (Vec::new(), Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let numbers = |words: std::str::SplitWhitespace<'_>,
                       n: usize|
         -> Result<Vec<f32>, GroundTruthError> {
            let v: Vec<f32> = words
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|e| bad(i + 1, format!("bad number: {e}")))?;
            if v.len() != n {
                return Err(bad(i + 1, format!("expected {n} numbers, got {}", v.len())));
            }
            Ok(v)
        };
        match words.next() {
            Some("v") => {
                let v = numbers(words, 3)?;
                positions.push(Vec3::new(v[0], v[1], v[2]));
            }
            Some("vt") => {
                let v = numbers(words, 2)?;
                uvs.push(Vec2::new(v[0], 1.0 - v[1]));
            }
            Some("f") => {
                let corners: Vec<u32> = words
                    .map(|w| {
                        w.split('/')
                            .next()
                            .and_then(|k| k.parse::<u32>().ok())
                            .filter(|&k| k >= 1)
                            .map(|k| k - 1)
                    })
                    .collect::<Option<_>>()
                    .ok_or_else(|| {
                        bad(
                            i + 1,
                            "face corners must be 1-based v/vt indices".to_owned(),
                        )
                    })?;
                let [a, b, c] = corners[..] else {
                    return Err(bad(
                        i + 1,
                        format!("expected a triangle, got {} corners", corners.len()),
                    ));
                };
                triangles.push([a, b, c]);
            }
            _ => {}
        }
    }
    if uvs.len() != positions.len() {
        return Err(bad(
            0,
            format!("{} vt for {} v", uvs.len(), positions.len()),
        ));
    }
    if let Some(t) = triangles
        .iter()
        .find(|t| t.iter().any(|&k| k as usize >= positions.len()))
    {
        return Err(bad(
            0,
            format!("face {t:?} indexes past {} vertices", positions.len()),
        ));
    }
    Ok((positions, uvs, triangles))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;
    use crate::frame::HeadPose;
    use crate::sensor::synthetic_calibration;
    use glam::Mat3;

    /// A small frame: a tetrahedron in the head frame and 478 landmarks on a line in front of it.
    fn frame(k: u32) -> ActorFrame {
        let angle = 0.1 * k as f32;
        let pose = HeadPose {
            camera_from_head: Affine3A::from_mat3_translation(
                Mat3::from_diagonal(Vec3::new(1.0, -1.0, -1.0)) * Mat3::from_rotation_y(angle),
                Vec3::new(0.01 * k as f32, 0.0, 0.7),
            ),
        };
        ActorFrame {
            positions: vec![
                Vec3::ZERO,
                Vec3::X * 0.1,
                Vec3::Y * 0.1,
                Vec3::Z * 0.1 + Vec3::X * 0.01 * k as f32,
            ],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
            uvs: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 1.0),
                Vec2::new(0.5, 0.25),
            ],
            texture: std::sync::Arc::new(vec![[0.5; 3]]),
            texture_size: 1,
            landmarks: (0..LANDMARK_COUNT)
                .map(|i| Vec3::new(i as f32 * 1e-4 - 0.02, 0.01, 0.05))
                .collect(),
            pose,
            expression: Expression {
                jaw_open: 0.1 * k as f32,
                gaze: Vec2::new(0.05, -0.02),
                ..Expression::default()
            },
        }
    }

    #[test]
    fn write_then_read_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let gt = ground_truth_dir(&dir.path().join("take.mcap"));
        assert_eq!(gt, dir.path().join("take.gt"));
        let cal = synthetic_calibration();
        let mut writer = GroundTruthWriter::create(&gt, &cal).unwrap();
        let frames: Vec<ActorFrame> = (0..3).map(frame).collect();
        let visible: Vec<bool> = (0..LANDMARK_COUNT).map(|i| i % 3 != 0).collect();
        for (k, f) in frames.iter().enumerate() {
            writer
                .write_frame(k as u64, k as u64 * 33_333_000, f, &visible)
                .unwrap();
        }
        assert_eq!(writer.frames_written(), 3);
        writer.finish().unwrap();

        let read = GroundTruth::read(&gt).unwrap();
        assert_eq!(read.frames.len(), 3);
        assert_eq!(read.rest_positions, frames[0].positions);
        assert_eq!(read.triangles, frames[0].triangles);
        for (a, b) in read.uvs.iter().zip(&frames[0].uvs) {
            assert!((*a - *b).length() < 1e-6);
        }
        for (k, (truth, f)) in read.frames.iter().zip(&frames).enumerate() {
            assert_eq!(truth.frame, k as u64);
            assert_eq!(truth.device_timestamp_ns, k as u64 * 33_333_000);
            assert_eq!(truth.expression, f.expression);
            assert_eq!(truth.landmarks_visible, visible);
            // Row-major: the translation is the last column, i.e. entries 3, 7, 11.
            assert_eq!(
                [
                    truth.camera_from_head[3],
                    truth.camera_from_head[7],
                    truth.camera_from_head[11]
                ],
                f.pose.camera_from_head.translation.to_array()
            );
            assert_eq!(&truth.camera_from_head[12..], &[0.0, 0.0, 0.0, 1.0]);
            assert!(truth
                .camera_from_head()
                .abs_diff_eq(f.pose.camera_from_head, 1e-6));
            for (i, lm) in f.landmarks.iter().enumerate() {
                let cam = f.to_camera(*lm);
                assert_eq!(truth.landmarks_camera_m[i], cam.to_array());
                // Projection with the calibration (mm), independently of the writer.
                let px = cal
                    .color
                    .intrinsics
                    .project((cam * 1000.0).to_array())
                    .unwrap();
                assert_eq!(truth.landmarks_color_px[i], Some(px));
            }
            let vertices = read.frame_vertices(k).unwrap();
            for (v, p) in vertices.iter().zip(&f.positions) {
                assert!((*v - f.to_camera(*p)).length() < 1e-6);
            }
        }
        assert!(read.frame_vertices(3).is_none());
    }

    #[test]
    fn inconsistent_frames_and_damaged_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let gt = dir.path().join("t.gt");
        let mut writer = GroundTruthWriter::create(&gt, &synthetic_calibration()).unwrap();
        let visible = vec![true; LANDMARK_COUNT];
        writer.write_frame(0, 0, &frame(0), &visible).unwrap();
        let mut other = frame(1);
        other.positions.push(Vec3::ONE);
        assert!(matches!(
            writer.write_frame(1, 1, &other, &visible),
            Err(GroundTruthError::Frame { frame: 1, .. })
        ));
        assert!(writer.write_frame(1, 1, &frame(1), &visible[1..]).is_err());
        writer.finish().unwrap();
        // Truncated vertices file.
        let path = gt.join("vertices.f32");
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 4]).unwrap();
        let err = GroundTruth::read(&gt).unwrap_err().to_string();
        assert!(
            err.contains("vertices.f32") && err.contains("expected 48"),
            "{err}"
        );
        std::fs::write(&path, &bytes).unwrap();
        // A damaged JSON line names its line.
        std::fs::write(gt.join("frames.jsonl"), "{\"frame\": 0}\n").unwrap();
        let err = GroundTruth::read(&gt).unwrap_err().to_string();
        assert!(err.contains("line 1"), "{err}");
    }
}

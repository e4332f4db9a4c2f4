//! Controller sets: which source vertex each landmark (controller) is bound to.
//!
//! Controllers come from a controller file (format: `docs/controllers.md`) — written by `vfad controllers`,
//! which runs the face landmarker on the avatar render (`landmark_controllers.rs`), or by farthest-point
//! sampling for avatars it cannot read — or, for the MediaPipe canonical face, from the identity map (its
//! vertex i *is* landmark i). Controllers are bound to vertices, so a controller's rest position is exactly its
//! vertex's position.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// The `format` string every controller file carries.
pub const CONTROLLER_FILE_FORMAT: &str = "vfad-controllers";
/// The controller file version this code reads and writes.
pub const CONTROLLER_FILE_VERSION: u32 = 1;

/// Source vertex and triangle counts of the MediaPipe canonical face, without and with the iris points.
const CANONICAL_TOPOLOGIES: [(usize, usize); 2] = [(468, 898), (478, 906)];

/// One landmark → vertex binding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerBinding {
    /// Landmark id: the MediaPipe face-mesh index on face avatars; a plain label on others.
    pub landmark: u32,
    /// Source-mesh vertex (after welding) the controller sits on.
    pub vertex: u32,
}

/// A controller set, as stored in a controller file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSet {
    pub format: String,
    pub version: u32,
    /// Source vertex count of the mesh the set was made for; checked against the avatar.
    pub source_vertex_count: usize,
    /// How the set was made (free text, e.g. the command that generated it).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
    pub controllers: Vec<ControllerBinding>,
}

#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: not a controller file: {source}")]
    Json { path: String, source: serde_json::Error },
    #[error("{path}: format is {found:?}, expected {CONTROLLER_FILE_FORMAT:?}")]
    Format { path: String, found: String },
    #[error("{path}: version {found} is not supported (this build reads version {CONTROLLER_FILE_VERSION})")]
    Version { path: String, found: u32 },
    #[error("{path}: made for a mesh with {expected} source vertices, but the avatar has {found}")]
    VertexCount { path: String, expected: usize, found: usize },
    #[error("{path}: controllers[{position}].vertex = {vertex} is out of range (the avatar has {vertex_count} source vertices)")]
    VertexOutOfRange { path: String, position: usize, vertex: u32, vertex_count: usize },
    #[error("{path}: controllers[{position}].landmark = {landmark} repeats controllers[{first}]")]
    DuplicateLandmark { path: String, position: usize, landmark: u32, first: usize },
    #[error("{path}: the controller list is empty")]
    Empty { path: String },
    #[error(
        "the avatar has {vertex_count} source vertices and {triangle_count} triangles, which is not the MediaPipe \
         canonical face; pass a controller file with --controllers: `vfad controllers --avatar MESH --out FILE` \
         finds them with the face landmarker, `vfad bake --emit-controllers N` samples them on avatars it cannot \
         read (format: docs/controllers.md)"
    )]
    NeedsControllerFile { vertex_count: usize, triangle_count: usize },
}

impl ControllerSet {
    /// A set from bindings, for a mesh with `source_vertex_count` vertices.
    pub fn new(source_vertex_count: usize, note: impl Into<String>, controllers: Vec<ControllerBinding>) -> ControllerSet {
        ControllerSet {
            format: CONTROLLER_FILE_FORMAT.to_string(),
            version: CONTROLLER_FILE_VERSION,
            source_vertex_count,
            note: note.into(),
            controllers,
        }
    }

    /// The identity map of the canonical face: landmark i on vertex i, for every vertex.
    pub fn identity(vertex_count: usize) -> ControllerSet {
        let controllers =
            (0..vertex_count as u32).map(|i| ControllerBinding { landmark: i, vertex: i }).collect();
        ControllerSet::new(vertex_count, "identity map: vertex i is MediaPipe landmark i", controllers)
    }

    /// Whether a source mesh has the MediaPipe canonical face's topology (468 or 478 vertices with the
    /// matching triangle count), so that its vertex i is landmark i.
    pub fn is_canonical_face(vertex_count: usize, triangle_count: usize) -> bool {
        CANONICAL_TOPOLOGIES.contains(&(vertex_count, triangle_count))
    }

    /// The controllers to use when no file is given: the identity map on the canonical face, else an
    /// error naming `--controllers`.
    pub fn default_for(vertex_count: usize, triangle_count: usize) -> Result<ControllerSet, ControllerError> {
        if ControllerSet::is_canonical_face(vertex_count, triangle_count) {
            Ok(ControllerSet::identity(vertex_count))
        } else {
            Err(ControllerError::NeedsControllerFile { vertex_count, triangle_count })
        }
    }

    /// Parses a controller file's text; `path` only names it in errors. Checks the header, not the mesh
    /// (see [`ControllerSet::validate`]).
    pub fn from_json(text: &str, path: &str) -> Result<ControllerSet, ControllerError> {
        let set: ControllerSet =
            serde_json::from_str(text).map_err(|source| ControllerError::Json { path: path.to_string(), source })?;
        if set.format != CONTROLLER_FILE_FORMAT {
            return Err(ControllerError::Format { path: path.to_string(), found: set.format });
        }
        if set.version != CONTROLLER_FILE_VERSION {
            return Err(ControllerError::Version { path: path.to_string(), found: set.version });
        }
        Ok(set)
    }

    pub fn load(path: &Path) -> Result<ControllerSet, ControllerError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ControllerError::Io { path: name.clone(), source })?;
        ControllerSet::from_json(&text, &name)
    }

    /// Pretty JSON, one binding per line so diffs stay readable.
    pub fn to_json(&self) -> String {
        let mut out = format!(
            "{{\n  \"format\": {},\n  \"version\": {},\n  \"source_vertex_count\": {},\n",
            serde_json::Value::from(self.format.as_str()),
            self.version,
            self.source_vertex_count
        );
        if !self.note.is_empty() {
            out += &format!("  \"note\": {},\n", serde_json::Value::from(self.note.as_str()));
        }
        out += "  \"controllers\": [\n";
        for (i, c) in self.controllers.iter().enumerate() {
            let comma = if i + 1 < self.controllers.len() { "," } else { "" };
            out += &format!("    {{ \"landmark\": {}, \"vertex\": {} }}{comma}\n", c.landmark, c.vertex);
        }
        out += "  ]\n}\n";
        out
    }

    pub fn save(&self, path: &Path) -> Result<(), ControllerError> {
        std::fs::write(path, self.to_json())
            .map_err(|source| ControllerError::Io { path: path.display().to_string(), source })
    }

    /// Checks the set against an avatar with `vertex_count` source vertices; `path` names the set in
    /// errors.
    pub fn validate(&self, vertex_count: usize, path: &str) -> Result<(), ControllerError> {
        let path = path.to_string();
        if self.source_vertex_count != vertex_count {
            return Err(ControllerError::VertexCount { path, expected: self.source_vertex_count, found: vertex_count });
        }
        if self.controllers.is_empty() {
            return Err(ControllerError::Empty { path });
        }
        let mut first_of = std::collections::HashMap::new();
        for (position, c) in self.controllers.iter().enumerate() {
            if c.vertex as usize >= vertex_count {
                return Err(ControllerError::VertexOutOfRange { path, position, vertex: c.vertex, vertex_count });
            }
            if let Some(&first) = first_of.get(&c.landmark) {
                return Err(ControllerError::DuplicateLandmark { path, position, landmark: c.landmark, first });
            }
            first_of.insert(c.landmark, position);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trip_and_identity() {
        let set = ControllerSet::identity(3);
        assert_eq!(set.controllers[2], ControllerBinding { landmark: 2, vertex: 2 });
        let back = ControllerSet::from_json(&set.to_json(), "mem").unwrap();
        assert_eq!(back, set);
        back.validate(3, "mem").unwrap();
    }

    #[test]
    fn bad_files_name_the_problem() {
        let err = ControllerSet::from_json("{\"format\": \"x\"", "f.json").unwrap_err();
        assert!(err.to_string().starts_with("f.json: not a controller file"), "{err}");
        let text = r#"{"format":"other","version":1,"source_vertex_count":3,"controllers":[]}"#;
        assert!(matches!(ControllerSet::from_json(text, "f").unwrap_err(), ControllerError::Format { .. }));
        let text = r#"{"format":"vfad-controllers","version":9,"source_vertex_count":3,"controllers":[]}"#;
        assert!(matches!(ControllerSet::from_json(text, "f").unwrap_err(), ControllerError::Version { found: 9, .. }));
        let text = r#"{"format":"vfad-controllers","version":1,"source_vertex_count":3,
            "controllers":[{"landmark":0,"vertex":1},{"landmark":4,"vertex":3}]}"#;
        let set = ControllerSet::from_json(text, "f").unwrap();
        let err = set.validate(3, "f").unwrap_err();
        assert_eq!(err.to_string(), "f: controllers[1].vertex = 3 is out of range (the avatar has 3 source vertices)");
        assert!(matches!(set.validate(4, "f").unwrap_err(), ControllerError::VertexCount { expected: 3, found: 4, .. }));
        let text = r#"{"format":"vfad-controllers","version":1,"source_vertex_count":3,
            "controllers":[{"landmark":7,"vertex":1},{"landmark":7,"vertex":2}]}"#;
        let err = ControllerSet::from_json(text, "f").unwrap().validate(3, "f").unwrap_err();
        assert!(matches!(err, ControllerError::DuplicateLandmark { position: 1, first: 0, landmark: 7, .. }), "{err}");
    }

    #[test]
    fn default_is_identity_only_on_canonical_topology() {
        assert_eq!(ControllerSet::default_for(478, 906).unwrap().controllers.len(), 478);
        assert_eq!(ControllerSet::default_for(468, 898).unwrap().controllers.len(), 468);
        let err = ControllerSet::default_for(2012, 3936).unwrap_err();
        assert!(err.to_string().contains("--controllers"), "{err}");
    }
}

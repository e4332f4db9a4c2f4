//! Avatar mesh files: OBJ (via `tobj`) and glTF/GLB (via `gltf`) readers, an OBJ writer and a glTF
//! writer for animated takes. Every error names the file and what was wrong with it.

pub mod gltf;
pub mod obj;

use std::path::Path;

use crate::mesh::{AvatarMesh, MeshError};
use crate::texture::TextureError;
use crate::weld::WeldOptions;

pub use self::gltf::{load_gltf, write_gltf_take, write_gltf_take_with, TakeInterpolation};
pub use self::obj::{load_obj, write_obj};

/// Options shared by the loaders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    pub weld: WeldOptions,
    /// Decode the base-colour texture (skip it when only geometry is needed).
    pub load_texture: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            weld: WeldOptions::default(),
            load_texture: true,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum MeshIoError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: OBJ could not be parsed: {source}")]
    Obj {
        path: String,
        source: ::tobj::LoadError,
    },
    #[error("{path}: glTF could not be read: {source}")]
    Gltf { path: String, source: ::gltf::Error },
    #[error("{path}: {what}")]
    Format { path: String, what: String },
    #[error("{path}: {source}")]
    Mesh { path: String, source: MeshError },
    #[error(transparent)]
    Texture(#[from] TextureError),
    #[error("{path}: unknown mesh file extension (expected .obj, .gltf or .glb)")]
    UnknownExtension { path: String },
}

pub(crate) fn format_error(path: &Path, what: impl Into<String>) -> MeshIoError {
    MeshIoError::Format {
        path: path.display().to_string(),
        what: what.into(),
    }
}

pub(crate) fn io_error(path: &Path, source: std::io::Error) -> MeshIoError {
    MeshIoError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Loads an OBJ, glTF or GLB avatar, chosen by file extension (case-insensitive).
pub fn load_avatar(path: &Path, options: &LoadOptions) -> Result<AvatarMesh, MeshIoError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("obj") => load_obj(path, options),
        Some("gltf") | Some("glb") => load_gltf(path, options),
        _ => Err(MeshIoError::UnknownExtension {
            path: path.display().to_string(),
        }),
    }
}

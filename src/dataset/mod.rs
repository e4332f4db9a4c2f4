//! Training data from the synthetic actor (`vfad synth-dataset`, docs/synth-dataset.md): the `.npy` writer
//! for the aligned RGBD planes, the seed and held-out rules, and the per-frame records.

pub mod half;
pub mod npy;
pub mod record;
pub mod seeds;

use std::path::Path;

pub use half::f32_to_f16_bits;
pub use npy::{npy_f16_preamble, NpyF16Writer};
pub use record::{FrameGroundTruth, FrameRecord, MESH_LANDMARKS};
pub use seeds::{held_out_count, identity_seed, is_held_out, performance_seed};

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{what}: {problem}")]
    Format { what: String, problem: String },
    #[error("{0}")]
    Argument(String),
}

impl DatasetError {
    pub fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
        move |source| DatasetError::Io { path: path.display().to_string(), source }
    }
}

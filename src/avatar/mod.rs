//! Avatar rig baking: controllers on the avatar, geodesic controller weights, smoothing neighbours, and
//! the on-disk cache of baked rigs.

pub mod bake;
pub mod cache;
pub mod controllers;
pub mod detour;
pub mod landmark_controllers;
pub mod linear_precision;
pub mod rig;
pub mod sampling;
pub mod smoothing;
pub mod view;
pub mod weights;

pub use bake::{bake_rig, bake_rig_with_report, BakeError, BakeReport, RejectedController};
pub use cache::{read_rig, rig_key, write_rig, CacheOutcome, CachedRig, RigCache};
pub use controllers::{ControllerBinding, ControllerSet};
pub use rig::{Controller, DepthRange, Interpolation, Rig, RigParams, VertexWeights, WeightMetric};

//! vfad drives an arbitrary 3D avatar from an RGBD video of a face and publishes the deformed mesh to
//! shared memory.
//!
//! The binary's commands live in [`commands`]; the stages they run are the other modules, and
//! [`pipeline`] is the only place that owns threads.

pub mod avatar;
pub mod capture_facts;
pub mod cli;
pub mod color;
pub mod commands;
pub mod dataset;
pub mod depth_stats;
pub mod face;
pub mod frames;
pub mod inference;
pub mod pipeline;
pub mod registry;
pub mod retarget;
pub mod viz;

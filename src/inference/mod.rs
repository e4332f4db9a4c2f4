//! The inference runtime: ONNX Runtime loaded at run time (`ort` with `load-dynamic`), and the one place where
//! sessions are created.
//!
//! Every graph the daemon runs is opened through [`Runtime::open`] with a [`GraphContract`] that states the
//! input/output names, shapes and element types the code was written for; a graph that differs is refused with
//! a message naming the file and every mismatch, instead of failing later with an opaque shape error (or worse,
//! running on a silently different tensor layout).

mod contract;
mod error;
mod graph;
mod locate;
mod runtime;

pub use contract::{Dim, GraphContract, GraphSignature, TensorContract, TensorSignature};
pub use error::InferenceError;
pub use graph::{Graph, GraphInput, GraphOutputs};
pub use locate::{default_models_dir, default_test_images_dir, user_cache_dir, LibrarySource, ORT_LIBRARY_FILE};
pub use runtime::{ExecutionProvider, Runtime, RuntimeConfig};

use std::path::PathBuf;

/// Why the runtime or a graph could not be used. Every variant names the file it is about.
#[derive(Debug, thiserror::Error)]
pub enum InferenceError {
    #[error(
        "ONNX Runtime library not found: {tried}. Install it with `scripts/setup-models` \
         (or point --ort-library / ORT_DYLIB_PATH at a libonnxruntime.so ≥ 1.17)"
    )]
    LibraryNotFound { tried: String },

    #[error("ONNX Runtime library {path} could not be loaded: {reason}")]
    LibraryLoad { path: PathBuf, reason: String },

    #[error(
        "this process already loaded ONNX Runtime from {loaded}; it cannot also load {requested} \
         (one runtime per process)"
    )]
    LibraryConflict { loaded: PathBuf, requested: PathBuf },

    #[error("ONNX Runtime environment could not be created: {0}")]
    Environment(String),

    #[error(
        "execution provider {provider} is not available in the ONNX Runtime at {library} \
         (it offers: {available}); use --execution-provider cpu or a runtime built with {provider}"
    )]
    ProviderUnavailable { provider: &'static str, library: PathBuf, available: String },

    #[error("model file {path} not found{hint}")]
    ModelNotFound { path: PathBuf, hint: String },

    #[error("model {path} could not be opened by ONNX Runtime: {reason}")]
    ModelLoad { path: PathBuf, reason: String },

    #[error("model {path} does not match what vfad expects:\n  {}", mismatches.join("\n  "))]
    ContractMismatch { path: PathBuf, mismatches: Vec<String> },

    #[error("model {path}: input {name}: {reason}")]
    BadInput { path: PathBuf, name: String, reason: String },

    #[error("model {path}: inference failed: {reason}")]
    Run { path: PathBuf, reason: String },

    #[error("model {path}: output {name}: {reason}")]
    BadOutput { path: PathBuf, name: String, reason: String },
}

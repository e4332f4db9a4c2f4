//! The process's ONNX Runtime: library discovery, the `ort` environment, execution providers, sessions.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::{Mutex, OnceLock};

use ort::ep::{self, ExecutionProvider as _};
use ort::session::builder::GraphOptimizationLevel;
use ort::session::Session;
use ort::value::ValueType;

use super::contract::{GraphContract, GraphSignature, TensorSignature};
use super::graph::Graph;
use super::locate::{default_models_dir, find_library, LibrarySource};
use super::InferenceError;

/// Where inference runs. CPU always works; CUDA and TensorRT need an ONNX Runtime build that has them (the PyPI
/// `onnxruntime-gpu` library, for example) and are refused with a clear message otherwise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExecutionProvider {
    Cpu,
    Cuda { device: i32 },
    TensorRt { device: i32 },
}

impl ExecutionProvider {
    pub fn name(&self) -> &'static str {
        match self {
            ExecutionProvider::Cpu => "cpu",
            ExecutionProvider::Cuda { .. } => "cuda",
            ExecutionProvider::TensorRt { .. } => "tensorrt",
        }
    }
}

impl FromStr for ExecutionProvider {
    type Err = String;

    /// `cpu`, `cuda`, `cuda:N`, `tensorrt`, `tensorrt:N`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let (name, device) = match text.split_once(':') {
            Some((name, device)) => {
                let device = device
                    .parse::<i32>()
                    .ok()
                    .filter(|d| *d >= 0)
                    .ok_or_else(|| format!("bad device index '{device}' in '{text}' (expected e.g. cuda:0)"))?;
                (name, device)
            }
            None => (text, 0),
        };
        match name.to_ascii_lowercase().as_str() {
            "cpu" if !text.contains(':') => Ok(ExecutionProvider::Cpu),
            "cuda" => Ok(ExecutionProvider::Cuda { device }),
            "tensorrt" | "trt" => Ok(ExecutionProvider::TensorRt { device }),
            _ => Err(format!("unknown execution provider '{text}' (expected cpu, cuda[:N] or tensorrt[:N])")),
        }
    }
}

/// How to set up the runtime. `Default` is what a fresh machine with `scripts/setup-models` run needs.
#[derive(Clone, Debug)]
pub struct RuntimeConfig {
    /// The library file (or the directory holding it); `None` means `ORT_DYLIB_PATH`, then the models directory.
    pub library: Option<PathBuf>,
    /// Where graphs named by a bare file name are looked up, and where `scripts/setup-models` installs.
    pub models_dir: PathBuf,
    pub provider: ExecutionProvider,
    /// Threads ONNX Runtime may use inside one graph run. One by default: the daemon runs capture, decode,
    /// inference and publishing side by side on small machines, and the per-stage benchmark shows the gain
    /// from more (`vfad bench face --threads 2`).
    pub intra_threads: usize,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        RuntimeConfig {
            library: None,
            models_dir: default_models_dir(),
            provider: ExecutionProvider::Cpu,
            intra_threads: 1,
        }
    }
}

/// The loaded library, once per process: `ort` keeps the first library it loads for the life of the process
/// and silently ignores later paths, so the path is remembered here to refuse a second, different one.
static LOADED_LIBRARY: OnceLock<PathBuf> = OnceLock::new();
static LOAD_LOCK: Mutex<()> = Mutex::new(());
/// ONNX Runtime allows one environment per process; every `Runtime` shares it (settings that differ between
/// runtimes — threads, execution provider — are per session).
static ENVIRONMENT: Mutex<Option<ort::environment::Environment>> = Mutex::new(None);

fn shared_environment() -> Result<ort::environment::Environment, InferenceError> {
    let mut slot = ENVIRONMENT.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(environment) = slot.as_ref() {
        return Ok(environment.clone());
    }
    let environment = ort::init()
        .with_name("vfad")
        .build()
        .map_err(|e| InferenceError::Environment(e.to_string()))?;
    *slot = Some(environment.clone());
    Ok(environment)
}

fn load_library_once(path: &Path) -> Result<(), InferenceError> {
    let requested = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    let _guard = LOAD_LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(loaded) = LOADED_LIBRARY.get() {
        if *loaded == requested {
            return Ok(());
        }
        return Err(InferenceError::LibraryConflict { loaded: loaded.clone(), requested });
    }
    // `init_from` only dlopens and checks the version; the builder it returns is dropped, environments are made
    // per `Runtime` below.
    let builder = ort::init_from(&requested)
        .map_err(|e| InferenceError::LibraryLoad { path: requested.clone(), reason: e.to_string() })?;
    drop(builder);
    let _ = LOADED_LIBRARY.set(requested);
    Ok(())
}

/// A loaded ONNX Runtime and the settings every session is made with. Cheap to clone.
#[derive(Clone)]
pub struct Runtime {
    environment: ort::environment::Environment,
    library: PathBuf,
    library_source: LibrarySource,
    config: RuntimeConfig,
}

impl std::fmt::Debug for Runtime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runtime")
            .field("library", &self.library)
            .field("library_source", &self.library_source)
            .field("config", &self.config)
            .finish()
    }
}

impl Runtime {
    /// Finds and loads the library, creates the environment and checks that the chosen execution provider is
    /// present in this build of ONNX Runtime.
    pub fn new(config: RuntimeConfig) -> Result<Runtime, InferenceError> {
        let env_path = std::env::var_os("ORT_DYLIB_PATH");
        let (library, library_source) = find_library(config.library.as_deref(), env_path.as_deref(), &config.models_dir)?;
        load_library_once(&library)?;
        let environment = shared_environment()?;
        let runtime = Runtime { environment, library, library_source, config };
        runtime.check_provider()?;
        log::info!(
            "ONNX Runtime from {} ({:?}), execution provider {}, {} intra-op thread(s)",
            runtime.library.display(),
            runtime.library_source,
            runtime.config.provider.name(),
            runtime.config.intra_threads
        );
        Ok(runtime)
    }

    pub fn library(&self) -> &Path {
        &self.library
    }

    pub fn library_source(&self) -> &LibrarySource {
        &self.library_source
    }

    pub fn config(&self) -> &RuntimeConfig {
        &self.config
    }

    pub fn models_dir(&self) -> &Path {
        &self.config.models_dir
    }

    fn check_provider(&self) -> Result<(), InferenceError> {
        let (available, name) = match self.config.provider {
            ExecutionProvider::Cpu => return Ok(()),
            ExecutionProvider::Cuda { .. } => (ep::CUDA::is_available(), "CUDA"),
            ExecutionProvider::TensorRt { .. } => (ep::TensorRT::is_available(), "TensorRT"),
        };
        match available {
            Ok(true) => Ok(()),
            Ok(false) | Err(_) => Err(InferenceError::ProviderUnavailable {
                provider: name,
                library: self.library.clone(),
                available: available_providers(),
            }),
        }
    }

    /// Resolves a bare file name against the models directory; a path with a directory part is used as given.
    pub fn model_path(&self, file: &Path) -> PathBuf {
        if file.components().count() == 1 && !file.is_absolute() {
            self.config.models_dir.join(file)
        } else {
            file.to_path_buf()
        }
    }

    /// Opens a graph and checks it against `contract` before anything runs it.
    pub fn open(&self, file: &Path, contract: &'static GraphContract) -> Result<Graph, InferenceError> {
        let path = self.model_path(file);
        if !path.is_file() {
            let hint = if path.starts_with(&self.config.models_dir) {
                format!(" (the {} comes from `scripts/setup-models --models-dir {}`)", contract.role, self.config.models_dir.display())
            } else {
                String::new()
            };
            return Err(InferenceError::ModelNotFound { path, hint });
        }
        let load_err = |reason: String| InferenceError::ModelLoad { path: path.clone(), reason };
        let mut builder = Session::builder(&self.environment)
            .map_err(|e| load_err(e.to_string()))?
            // `All`, not `Level3`: Level3 maps to ORT_ENABLE_LAYOUT, which runtimes before 1.22 reject.
            .with_optimization_level(GraphOptimizationLevel::All)
            .map_err(|e| load_err(e.to_string()))?
            .with_intra_threads(self.config.intra_threads.max(1))
            .map_err(|e| load_err(e.to_string()))?;
        builder = match self.config.provider {
            ExecutionProvider::Cpu => builder,
            ExecutionProvider::Cuda { device } => builder
                .with_execution_providers([ep::CUDA::default().with_device_id(device).build().error_on_failure()])
                .map_err(|e| load_err(e.to_string()))?,
            ExecutionProvider::TensorRt { device } => builder
                .with_execution_providers([ep::TensorRT::default().with_device_id(device).build().error_on_failure()])
                .map_err(|e| load_err(e.to_string()))?,
        };
        let session = builder.commit_from_file(&path).map_err(|e| load_err(e.to_string()))?;
        let signature = signature_of(&session);
        let mismatches = contract.mismatches(&signature);
        if !mismatches.is_empty() {
            return Err(InferenceError::ContractMismatch { path, mismatches });
        }
        Ok(Graph::new(session, path, contract))
    }
}

fn available_providers() -> String {
    let candidates = [
        ("CPU", ep::CPU::is_available()),
        ("CUDA", ep::CUDA::is_available()),
        ("TensorRT", ep::TensorRT::is_available()),
    ];
    let found: Vec<&str> = candidates.iter().filter(|(_, ok)| matches!(ok, Ok(true))).map(|(n, _)| *n).collect();
    if found.is_empty() {
        "nothing vfad knows".into()
    } else {
        found.join(", ")
    }
}

fn tensor_signature(name: &str, dtype: &ValueType) -> TensorSignature {
    match dtype {
        ValueType::Tensor { ty, shape, .. } => TensorSignature {
            name: name.to_string(),
            dims: shape.iter().copied().collect(),
            element: ty.to_string(),
        },
        other => TensorSignature { name: name.to_string(), dims: Vec::new(), element: format!("{other:?}") },
    }
}

fn signature_of(session: &Session) -> GraphSignature {
    GraphSignature {
        inputs: session.inputs().iter().map(|o| tensor_signature(o.name(), o.dtype())).collect(),
        outputs: session.outputs().iter().map(|o| tensor_signature(o.name(), o.dtype())).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn execution_provider_names_parse() {
        assert_eq!("cpu".parse::<ExecutionProvider>(), Ok(ExecutionProvider::Cpu));
        assert_eq!("CUDA".parse::<ExecutionProvider>(), Ok(ExecutionProvider::Cuda { device: 0 }));
        assert_eq!("cuda:2".parse::<ExecutionProvider>(), Ok(ExecutionProvider::Cuda { device: 2 }));
        assert_eq!("tensorrt:1".parse::<ExecutionProvider>(), Ok(ExecutionProvider::TensorRt { device: 1 }));
        assert!("cuda:-1".parse::<ExecutionProvider>().unwrap_err().contains("bad device index"));
        assert!("cpu:0".parse::<ExecutionProvider>().is_err());
        assert!("metal".parse::<ExecutionProvider>().unwrap_err().contains("expected cpu, cuda"));
    }
}

//! One module per `vfad` command. Each returns `anyhow::Result`; exit codes are chosen in `main.rs`.

pub mod bake;
pub mod bench;
pub mod bench_bake;
pub mod bench_face;
pub mod bench_retarget;
pub mod controllers;
pub mod export_aligned;
pub mod export_frames;
pub mod import_frames;
pub mod inspect;
pub mod landmarks;
pub mod record;
pub mod run;
pub mod snapshot;
#[cfg(feature = "synth")]
pub mod synth_dataset;

use std::path::Path;

use anyhow::Context;
use vfa_backend::{Backend, BackendOptions};

use crate::cli::{SourceArgs, DEFAULT_TAKE};
use crate::registry;

/// Builds backend options from the command line and opens the backend. `default_speed` applies to replay
/// when `--speed` is not given (`realtime` for a run, `max` for offline work such as recording).
pub fn open_source(source: &SourceArgs, default_speed: &str) -> anyhow::Result<Box<dyn Backend>> {
    let mut options = BackendOptions { input: source.input.clone(), ..BackendOptions::default() };
    if source.backend == "replay" && options.input.is_none() {
        options.input = Some(DEFAULT_TAKE.into());
    }
    for setting in &source.settings {
        let (key, value) = setting
            .split_once('=')
            .with_context(|| format!("--set {setting}: expected KEY=VALUE"))?;
        options.settings.insert(key.to_string(), value.to_string());
    }
    options.settings.insert("speed".into(), source.speed.clone().unwrap_or_else(|| default_speed.to_string()));
    if source.looping {
        options.settings.insert("loop".into(), "true".into());
    }
    let what = match &options.input {
        Some(input) => format!("backend {} on {}", source.backend, input.display()),
        None => format!("backend {}", source.backend),
    };
    registry::open(&source.backend, &options).with_context(|| format!("cannot open {what}"))
}

/// Prints the backend table (`vfad devices`).
pub fn devices() -> anyhow::Result<()> {
    for entry in registry::BACKENDS {
        println!("{:<8} {}", entry.name, entry.description);
    }
    Ok(())
}

/// Creates `dir` (and parents) with a message that names it.
pub fn create_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create directory {}", dir.display()))
}

/// The inference runtime the command line asks for.
pub fn open_runtime(args: &crate::cli::InferenceArgs) -> anyhow::Result<crate::inference::Runtime> {
    let provider = args.execution_provider.parse().map_err(anyhow::Error::msg)?;
    let config = crate::inference::RuntimeConfig {
        library: args.ort_library.clone(),
        models_dir: args.models_dir.clone().unwrap_or_else(crate::inference::default_models_dir),
        provider,
        intra_threads: args.threads.max(1),
    };
    Ok(crate::inference::Runtime::new(config)?)
}

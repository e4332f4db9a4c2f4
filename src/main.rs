//! The `vfad` binary: parse the command line, run the command, choose the exit code.

use std::process::ExitCode;

use clap::Parser;
use vfad::cli::{Cli, Command};
use vfad::commands;

/// Exit codes, chosen here and only here.
const EXIT_OK: u8 = 0;
/// The command failed (bad input, device error); the message says why.
const EXIT_FAILURE: u8 = 1;
/// The run ended, but a fatal capture error cut it short.
const EXIT_STREAM_ERROR: u8 = 3;

fn init_logging(verbose: u8) {
    let default = match verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(default)).format_timestamp_millis().init();
}

/// Rust ignores SIGPIPE, so `vfad landmarks … | head` would panic on the first print after `head` exits.
/// A command-line tool should end quietly instead, as `cat` does: restore the default action.
#[allow(unsafe_code)]
fn die_quietly_on_closed_pipe() {
    // SAFETY: called first thing in main, before any thread exists; `signal` with SIG_DFL has no other
    // preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The error and its causes on one line. Some error types (vfa-backend's among them) already print their
/// source in their own message, so a cause whose text is already there is not repeated.
fn error_text(error: &anyhow::Error) -> String {
    let mut text = error.to_string();
    for cause in error.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}

fn main() -> ExitCode {
    die_quietly_on_closed_pipe();
    let cli = Cli::parse();
    init_logging(cli.verbose);
    let result = match &cli.command {
        None => commands::run::run(&cli.run).map(|s| s.stopped_by_error.is_some()),
        Some(Command::Run(args)) => commands::run::run(args).map(|s| s.stopped_by_error.is_some()),
        Some(Command::Inspect(args)) => commands::inspect::inspect(args).map(|()| false),
        Some(Command::Record(args)) => commands::record::record(args).map(|()| false),
        Some(Command::ExportFrames(args)) => commands::export_frames::export_frames(args).map(|()| false),
        Some(Command::ImportFrames(args)) => commands::import_frames::import_frames(args).map(|()| false),
        Some(Command::Devices) => commands::devices().map(|()| false),
        Some(Command::Bench(args)) => commands::bench::bench(args).map(|()| false),
        Some(Command::Bake(args)) => commands::bake::bake(args).map(|()| false),
        Some(Command::Snapshot(args)) => commands::snapshot::snapshot(args).map(|()| false),
        Some(Command::Landmarks(args)) => commands::landmarks::landmarks(args).map(|()| false),
        Some(Command::Controllers(args)) => commands::controllers::controllers(args).map(|()| false),
        #[cfg(feature = "synth")]
        Some(Command::SynthDataset(args)) => commands::synth_dataset::synth_dataset(args).map(|()| false),
    };
    match result {
        Ok(false) => ExitCode::from(EXIT_OK),
        Ok(true) => ExitCode::from(EXIT_STREAM_ERROR),
        Err(e) => {
            eprintln!("vfad: error: {}", error_text(&e));
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

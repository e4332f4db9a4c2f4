//! `vfad record`: any backend into a native MCAP take.

use anyhow::Context;
use vfa_backend::DEFAULT_CAPTURE_TIMEOUT;
use vfa_replay::mcap::McapWriter;

use crate::cli::RecordArgs;

pub fn record(args: &RecordArgs) -> anyhow::Result<()> {
    let mut backend = super::open_source(&args.source, "max")?;
    let info = backend.info().clone();
    let calibration = backend.calibration().clone();
    let mut writer = McapWriter::create_with_level(&args.out, &info, &calibration, args.zstd_level)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    backend.start()?;
    let mut written = 0u64;
    while args.frames.is_none_or(|max| written < max) {
        match backend.next_capture(DEFAULT_CAPTURE_TIMEOUT) {
            Ok(Some(capture)) => {
                writer.write_capture(&capture).with_context(|| format!("writing {}", args.out.display()))?;
                written += 1;
            }
            Ok(None) => break,
            Err(e) if e.retryable() => log::warn!("capture: {e}; retrying"),
            Err(e) => {
                // Stop the device whatever happens next, then keep what was recorded: finish the file so
                // it is complete up to here.
                if let Err(stop_error) = backend.stop() {
                    log::warn!("stopping the backend after a capture error: {stop_error}");
                }
                let summary = writer.finish()?;
                return Err(anyhow::Error::new(e)
                    .context(format!("capture failed after {} captures (kept in {})", summary.captures, args.out.display())));
            }
        }
    }
    backend.stop()?;
    let summary = writer.finish()?;
    println!("recorded {} captures from {} `{}` into {} ({} bytes)", summary.captures, info.backend, info.name, args.out.display(), summary.bytes);
    Ok(())
}

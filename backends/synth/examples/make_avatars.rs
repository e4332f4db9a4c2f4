//! Writes the avatar fixtures (`fixtures/avatars/{actor-neutral,child,robot}/`: OBJ + MTL + PNG each) with
//! `vfa_synth::avatars::write_all`; the output is byte-for-byte the same every run
//! (`backends/synth/tests/avatars_fixtures.rs` checks the committed files against it).
//!
//! cargo run -p vfa-synth --release --example make_avatars -- [OUT_ROOT] [CANONICAL.binarypb]
//!
//! OUT_ROOT defaults to `fixtures/avatars`; the canonical face to
//! `~/.cache/vfad/models/geometry_pipeline_metadata_landmarks.binarypb` (installed by scripts/setup-models).

use std::path::PathBuf;

use vfa_synth::avatars::write_all;
use vfa_synth::canonical::load_canonical_face;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "fixtures/avatars".into()));
    let canonical = args.next().map(PathBuf::from).unwrap_or_else(|| {
        let home = std::env::var_os("HOME").unwrap_or_default();
        PathBuf::from(home).join(".cache/vfad/models/geometry_pipeline_metadata_landmarks.binarypb")
    });
    let face = load_canonical_face(&canonical)?;
    for paths in write_all(&out, &face)? {
        for p in [&paths.obj, &paths.mtl, &paths.png] {
            let bytes = std::fs::metadata(p)?.len();
            println!("{} ({bytes} bytes)", p.display());
        }
    }
    Ok(())
}

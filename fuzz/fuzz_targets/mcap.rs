//! Any bytes given to the MCAP recording reader: opening and reading every capture must return Ok or an
//! error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vfa_replay::mcap::McapReader;
use vfa_replay::RecordingReader;

const MAX_CAPTURES: usize = 10_000;

fuzz_target!(|data: &[u8]| {
    let Ok(mut reader) = McapReader::from_bytes("fuzz.mcap", data.to_vec()) else {
        return;
    };
    for _ in 0..MAX_CAPTURES {
        match reader.next_capture() {
            Ok(Some(_)) => {}
            Ok(None) | Err(_) => break,
        }
    }
});

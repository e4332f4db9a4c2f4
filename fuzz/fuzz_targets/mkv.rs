//! Any bytes given to the k4arecorder .mkv reader: opening and reading every capture must return Ok or an
//! error, never panic, loop forever or allocate without bound.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vfa_replay::mkv::MkvReader;
use vfa_replay::RecordingReader;

/// Stops a file that keeps producing captures; real inputs from the fuzzer are small.
const MAX_CAPTURES: usize = 10_000;

fuzz_target!(|data: &[u8]| {
    let Ok(mut reader) = MkvReader::from_bytes("fuzz.mkv", data.to_vec()) else {
        return;
    };
    for _ in 0..MAX_CAPTURES {
        match reader.next_capture() {
            Ok(Some(_)) => {}
            Ok(None) | Err(_) => break,
        }
    }
    let _ = reader.rewind();
    let _ = reader.next_capture();
});

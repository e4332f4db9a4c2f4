//! Any bytes given to the Azure Kinect factory calibration JSON parser: Ok or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = vfa_backend::calibration::parse_factory_json(data);
});

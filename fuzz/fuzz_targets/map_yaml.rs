#![no_main]
//! map_server YAML text: parsed and, when valid, its fields checked (no image is read).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    sensor_models_readers::map_yaml(data);
});

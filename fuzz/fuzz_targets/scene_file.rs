//! Fuzz target `scene_file`: see [`skyscatter::fuzzing::scene_file`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skyscatter::fuzzing::scene_file(data));

//! Fuzz target `mapping_roundtrip`: see [`skyscatter::fuzzing::mapping_roundtrip`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skyscatter::fuzzing::mapping_roundtrip(data));

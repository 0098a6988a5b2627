//! Fuzz target `table_file`: see [`skyscatter::fuzzing::table_file`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skyscatter::fuzzing::table_file(data));

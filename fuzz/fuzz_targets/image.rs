#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| downpour_fuzzing::image(data));

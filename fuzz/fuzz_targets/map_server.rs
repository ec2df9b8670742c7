#![no_main]
//! See `mapless_fuzz::map_server` and fuzz/README.md.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mapless_fuzz::map_server(data));

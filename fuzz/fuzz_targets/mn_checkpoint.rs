#![no_main]
//! See `mapless_fuzz::mn_checkpoint` and fuzz/README.md.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| mapless_fuzz::mn_checkpoint(data));

//! The integration tests of `mnreward`, one module per file, in one binary (linking the
//! dependency graph once instead of once per file).

mod caml_ckpt;
mod common;
mod episode;
mod fuzz_regressions;
mod limits;
mod mn;
mod prop_checkpoint;
mod state;

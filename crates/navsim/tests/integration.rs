//! The integration tests of `navsim`, one module per file, in one binary (linking the
//! dependency graph once instead of once per file).

/// Helpers shared by several test files.
mod support {
    pub mod adversarial;
    pub mod reactive;
    pub mod reference;
}

mod bad_input;
mod env;
mod episodes_unchanged;
mod fuzz_regressions;
mod laser;
mod load_map;
#[cfg(feature = "png")]
mod map_server;
mod maps;
mod observation;
mod prop_map;
#[cfg(feature = "png")]
mod prop_map_server;
#[cfg(feature = "render")]
mod render;
mod task_sampler;
mod validate;
mod world;

//! The integration tests of `shaping`, one module per file, in one binary (linking the
//! dependency graph once instead of once per file).

mod config;
mod invariance;

//! The integration tests of `rlstats`, one module per file, in one binary (linking the
//! dependency graph once instead of once per file).

mod coverage;

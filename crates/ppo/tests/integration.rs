//! The integration tests of `ppo`, one module per file, in one binary (linking the
//! dependency graph once instead of once per file).

mod checkpoint;
mod fuzz_regressions;
mod gae;
mod limits;
mod pendulum;
mod policy;
mod prop_checkpoint;

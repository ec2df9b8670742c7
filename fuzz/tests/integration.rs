//! The integration tests of `mapless-fuzz`, one module per file, in one binary (linking the
//! dependency graph once instead of once per file).

mod replay;
mod seeds;

//! The integration tests of `planners`, one module per file, in one binary (linking the
//! dependency graph once instead of once per file).

mod astar;
mod dataset;
mod distance;
mod greedy_and_check;
mod map_server;
mod robot;

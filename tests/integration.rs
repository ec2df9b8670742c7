//! The integration tests of `mapless`, one module per file, in one binary (linking the
//! dependency graph once instead of once per file).

mod audit;
mod benchmark;
mod cli;
mod cost_to_go;
mod examples_smoke;
mod maps_v2;
mod module_graph;
mod mover_learning;
mod observation;
mod oracle;
mod resume;
mod trainer;
mod trainer_steps;
mod trap_learning;

//! # mapless
//!
//! The root package of the workspace: it ties the simulator (`navsim`), the expert (`planners`),
//! the matching-network reward (`mnreward`), the learner (`ppo`) and the reward terms
//! (`shaping`) together into the experiments of *Learning Reward Function with Matching Network
//! for Mapless Navigation*.
//!
//! * [`dataset`] — the Pre-data set: expert and random-agent trajectories on the Pre-MAPs.
//! * [`experiment`] — RON experiment configs and the runs they expand to.
//! * [`trainer`] — Algorithm 2: PPO with the ER / MNR / ER+CAML / ER+MNR reward and online
//!   fine-tuning of the potential network.
//! * [`metrics`] — the paper's success rate and training iterations (§6.1.2).

#![warn(missing_docs)]

pub mod atomic;
pub mod bridge;
pub mod dataset;
mod error;
pub mod experiment;
pub mod features;
pub mod figures;
pub mod metrics;
pub mod pipeline;
pub mod sweep;
pub mod trainer;

pub use error::{Error, Result};

/// Sets `RAYON_NUM_THREADS=1` unless the environment already sets it. candle otherwise asks the
/// OS for the core count on every matmul (~45 µs each) and spreads tiny ops over all cores,
/// which also makes two parallel runs fight. Call it first thing in `main`, before any thread
/// starts (cargo-run processes get the same from `.cargo/config.toml`).
pub fn init_runtime() {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
}

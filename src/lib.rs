//! # mapless
//!
//! The root package of the workspace: it ties the simulator (`navsim`), the expert (`planners`),
//! the matching-network reward (`mnreward`), the learner (`ppo`) and the reward terms
//! (`shaping`) together into the experiments of *Learning Reward Function with Matching Network
//! for Mapless Navigation*.
//!
//! Its modules, each importing only those above it:
//!
//! * [`config`] — the experiment schema: RON experiment files, the training settings, and the
//!   runs (map × method × seed) an experiment expands to.
//! * [`output`] — atomic file writes (temporary file, fsync, rename).
//! * [`provenance`] — the commit and the sha256 of the files behind a published result.
//! * [`metrics`] — the paper's success rate and training iterations (§6.1.2).
//! * [`rollout`] — controllers (the policy, the expert), what each learner sees of an
//!   observation, and single episodes for figures and replays, all on navsim's one episode
//!   driver.
//! * [`train`] — Algorithm 2 as a [`train::Trainer`]: collect episodes → update the policy →
//!   update the potential → checkpoint if due; evaluation; the checkpoint format.
//! * [`run`] — experiments: run directories, caches, shards, resume and progress.
//! * [`report`] — tables and figures of finished runs.
//! * [`benchmark`] — the generalisation benchmark (`mapless benchmark gen-v1`): generated maps in a
//!   fixed train/test split, every method trained on one and scored with two baselines on the other.

#![warn(missing_docs)]

pub mod benchmark;
pub mod config;
mod error;
pub mod metrics;
pub mod output;
pub mod provenance;
pub mod report;
pub mod rollout;
pub mod run;
pub mod train;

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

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
pub mod sweep;
pub mod trainer;

pub use error::{Error, Result};

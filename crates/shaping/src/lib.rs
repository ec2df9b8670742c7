#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod error;
mod outcome;
mod potential;
pub mod reward;

pub use error::{Error, Result};
pub use outcome::StepOutcome;
pub use potential::{Potential, Shaper, StoredPotential};
pub use reward::{PotentialSource, PotentialUnits, RewardConfig, RewardFunction, RewardKind, RewardTerms, Transition};

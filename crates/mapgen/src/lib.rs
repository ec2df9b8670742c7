#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod clutter;
mod error;
mod generate;
mod knobs;
mod layout;
mod movers;
mod rooms;
mod shapes;
mod traps;

pub use error::{Error, Result};
pub use generate::{generate, Generated, MapStats, CHECK_EPISODES, GENERATOR_VERSION, MAX_ATTEMPTS};
pub use knobs::{Difficulty, Knobs, GAP_RANGE, MAX_CLUTTER_DENSITY, MAX_MOVER_SPEED, MAX_TRAPS};

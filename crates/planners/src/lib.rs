#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod astar;
pub mod check;
pub mod dataset;
pub mod distance;
pub mod dwa;
mod error;
pub mod expert;
pub mod greedy;
pub mod grid;
pub mod random;

pub use astar::{astar, plan, GridPath, PlanConfig, WorldPath};
pub use check::{check_map, path_change, shortest_path_length, MapCheck, MapCheckConfig, OutcomeCounts, PathChange};
pub use distance::DistanceField;
pub use dwa::{Dwa, DwaChoice, DwaConfig};
pub use error::{Error, Result};
pub use expert::{run_episode, Agent, EpisodeResult, Expert, ExpertConfig, ExpertStats};
pub use greedy::{GreedyAgent, GreedyConfig};
pub use grid::{Cell, GridConfig, OccupancyGrid};
pub use random::{RandomAgent, RandomAgentConfig, RandomMode};

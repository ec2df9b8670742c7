//! # planners — classical navigation for navsim
//!
//! The expert that drives the positive trajectories of the Pre-data set (paper §4.3), and the
//! random agent that drives the negatives:
//!
//! * [`OccupancyGrid`] — a navsim map rasterised (default 5 cm cells), obstacles inflated by the
//!   robot radius plus a margin, with the static clearance of every cell.
//! * [`astar()`] / [`plan`] — A*: 8-connected, octile heuristic, no corner cutting, optional
//!   line-of-sight pruning; world-frame waypoints or [`Error::Unreachable`],
//!   [`Error::StartBlocked`], [`Error::GoalBlocked`].
//! * [`Dwa`] — the dynamic window approach (Fox, Burgard & Thrun 1997) with documented weights.
//! * [`Expert`] — A* once per episode + DWA, replanning when blocked; an [`Agent`].
//! * [`RandomAgent`] — a seeded smoothed random walk (or uniform commands); an [`Agent`].
//!
//! ```
//! use navsim::{builtin, Env};
//! use planners::{run_episode, Expert, ExpertConfig};
//!
//! let map = builtin::map("pre_map_1")?;
//! let mut expert = Expert::for_map(&map, ExpertConfig::default())?; // inflates the grid once
//! let mut env = Env::for_map(map)?;
//! env.reset(Some(3))?;
//! let result = run_episode(&mut expert, &mut env)?;
//! assert!(result.steps <= 200);
//! println!("{:?} after {} steps", result.outcome, result.steps);
//! # Ok::<(), planners::Error>(())
//! ```

#![warn(missing_docs)]

pub mod astar;
pub mod dataset;
pub mod dwa;
mod error;
pub mod expert;
pub mod grid;
pub mod random;

pub use astar::{astar, plan, GridPath, PlanConfig, WorldPath};
pub use dwa::{Dwa, DwaChoice, DwaConfig};
pub use error::{Error, Result};
pub use expert::{run_episode, run_episode_with, Agent, EpisodeResult, Expert, ExpertConfig, ExpertStats};
pub use grid::{Cell, GridConfig, OccupancyGrid};
pub use random::{RandomAgent, RandomAgentConfig, RandomMode};

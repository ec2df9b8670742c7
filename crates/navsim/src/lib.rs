#![doc = include_str!("../README.md")]
//!
//! ## Crate map
//!
//! * [`Map`] — RON map files ([`map`] has the schema), validated with errors that name the file
//!   and the field; [`builtin`] embeds the paper's maps; [`load_map`] takes a built-in name, a RON
//!   path or a map_server YAML; [`validate`] has the checks `maps validate` adds (reachability).
//! * [`map_server`] — ROS `map_server` maps (YAML + PGM/PNG occupancy image) with a RON task
//!   file, as validated [`Map`]s whose occupied and unknown cells become merged boxes; the
//!   classified cells ([`map_server::OccupancyImage`]) are there for planners.
//! * [`Env`] — Gymnasium-style `reset(seed)` / `step(action)`; each [`Step`] says whether the
//!   episode is *terminated* (arrived, collided) or *truncated* (step limit).
//! * [`rollout`] — the one episode driver: a [`rollout::Controller`] (a batch of envs in lockstep)
//!   or an [`rollout::Agent`] (one env) drives episodes into [`rollout::EpisodeRecord`]s.
//! * [`task`] — the one random task sampler: the env's resets and dataset collection use it.
//! * [`VecEnv`] — `num_envs` envs with autoreset, one contiguous `f32` observation buffer, optional
//!   parallel stepping with identical results.
//! * [`laser`] — the angular-sweep scan kernel (tested against rapier2d's `cast_ray` in
//!   `tests/laser.rs`); `render` (feature `render`) — PNG/SVG/GIF figures; [`atomic_file`] —
//!   how every file navsim writes is written (temporary file, fsync, rename).
//! * [`world`] — the world profile ([`WorldConfig`]: `ideal`, the default, or `gazebo`): laser
//!   noise, acceleration limits and actuation noise, step jitter, start-pose noise, all seeded
//!   from the episode seed.
//!
//! Each module imports only modules below it, in this order: `outcome`, `robot`, `geometry`
//! (plain data and geometry, importing nothing); `error`, `read`, `world`, `laser`; `map` (the
//! schema and its validation); `builtin`, `map_server`, `load`, `validate`, `task`; `env`,
//! `vec_env`; `render`, `rollout`.
//!
//! navsim computes no learning reward: each step reports d_{t−1} and d_t, and rewards belong to
//! the `shaping` crate.
//!
//! ```
//! use navsim::{builtin, Action, Env, Outcome};
//!
//! let mut env = Env::for_map(builtin::map("t_map_1")?)?;
//! let mut obs = env.reset(Some(7))?;
//! assert_eq!(obs.scan.len(), 90);
//! let mut steps = 0;
//! loop {
//!     // Drive straight at the goal: the T-MAPs block the straight line, so this fails.
//!     let w = obs.goal_bearing.clamp(-0.5, 0.5);
//!     let step = env.step(Action::new(0.5, w))?;
//!     obs = step.observation.clone();
//!     steps += 1;
//!     if step.outcome != Outcome::Running {
//!         assert!(step.terminated || step.truncated);
//!         break;
//!     }
//! }
//! assert!(steps <= 200);
//! # Ok::<(), navsim::Error>(())
//! ```

#![warn(missing_docs)]

pub use atomic_output as atomic_file;
pub mod builtin;
mod env;
mod error;
pub mod geometry;
pub mod laser;
mod load;
pub mod map;
pub mod map_server;
pub mod observation;
mod outcome;
pub mod read;
#[cfg(feature = "render")]
pub mod render;
pub mod robot;
pub mod rollout;
pub mod task;
pub mod validate;
mod vec_env;
pub mod world;

pub use env::{integrate_unicycle, Action, CollisionKind, Env, EnvConfig, Observation, Obstacle, Outcome, RobotConfig, Step, StepInfo};
pub use error::{Error, Result};
pub use geometry::{Pose, Vec2};
pub use laser::{Laser, LaserConfig};
pub use load::{is_map_server_yaml, load_map};
pub use map::{Map, MapSpec};
pub use observation::ObservationConfig;
pub use vec_env::{EnvStepResult, VecEnv, VecStep};
pub use world::{WorldConfig, WorldPreset};

//! The Pre-data set: expert and random-agent trajectories on the Pre-MAPs (paper §4.3).
//!
//! Per Pre-MAP, [`collect`] records `positives_per_map` (60) trajectories that reach the goal
//! within the 200-step limit and `negatives_per_map` (60) that collide or time out, each on a
//! random task: a start with a random heading and a goal, both at least `clearance` (0.4 m) from
//! any obstacle and at least `min_distance` (3 m, as in the Pre-MAPs' RON files: a third of the
//! 8 m map, so no task is a trivial hop) apart. Positives are driven by the A* + DWA
//! [`Expert`](crate::Expert), negatives by the [`RandomAgent`](crate::RandomAgent); the
//! **label comes from the outcome**, not the driver: a failed expert run is a negative (counted in [`MapCounts::expert_failures`]), a
//! successful random run is a positive (counted in [`MapCounts::random_successes`], kept when
//! `keep_random_successes` and the positive quota is not yet full). Tasks the expert cannot plan
//! (start or goal in an inflated obstacle, goal unreachable) are skipped and counted for both
//! drivers, so positives and negatives are drawn from the same task distribution.
//!
//! ## What a trajectory holds
//!
//! A trajectory of `T` steps stores `T + 1` observations `s_0 … s_T` — `s_t` is what the robot
//! saw *before* action `a_t`, `s_0` right after the reset, `s_T` the final observation after the
//! last action (at the collision, the arrival or the time-out) — and `T` actions
//! `a_0 … a_{T−1}` (the applied `(v, w)`). Observations are the laser scan (`beams` ranges, m),
//! the goal distance (m) and the goal bearing (rad, robot frame); the robot pose `(x, y, θ)` at
//! each observation is stored for plotting.
//!
//! ## Files
//!
//! [`PreDataset::save`]`("data/pre_dataset")` writes `data/pre_dataset.safetensors` (seven
//! tensors for the whole set: `scans [N_obs, beams]`, `goal_distance [N_obs]`,
//! `goal_bearing [N_obs]`, `poses [N_obs, 3]`, `actions [N_act, 2]` as f32, and
//! `obs_offsets [n + 1]`, `action_offsets [n + 1]` as i64 — trajectory `i` owns rows
//! `obs_offsets[i] .. obs_offsets[i + 1]`) and then `data/pre_dataset.ron`, the manifest (format
//! version, the tensors' FNV-1a 64 checksum, seed, config, beams, per-map counts, and per
//! trajectory its map, seed, driver, outcome, steps and task). Both are written atomically, the manifest
//! last, so a reader never pairs a new manifest with old tensors unnoticed. The same config
//! gives byte-identical files, whatever the number of threads.
//!
//! The module's parts: `collect` (the collector, [`CollectConfig`], [`episode_seed`]),
//! `format` (the files: [`Manifest`], [`PreDataset::save`], [`PreDataset::load`],
//! [`tensors_checksum`]) and `expert_eval` ([`evaluate_expert`]).
//!
//! ```
//! use planners::dataset::{collect, CollectConfig, PreDataset};
//!
//! let config = CollectConfig { maps: vec!["pre_map_2".into()], positives_per_map: 2, negatives_per_map: 2, ..CollectConfig::default() };
//! let mut data = collect(&config, &|counts| println!("{}: {} + {}", counts.map, counts.positives, counts.negatives))?;
//! assert_eq!((data.positives(), data.negatives()), (2, 2));
//! let t = &data.trajectories[0];
//! assert_eq!(t.observations(), t.steps() + 1); // s_0 … s_T
//! let prefix = std::env::temp_dir().join(format!("pre_doc_{}", std::process::id()));
//! data.save(&prefix)?;
//! assert_eq!(PreDataset::load(&prefix)?, data);
//! # let (m, t) = planners::dataset::paths(&prefix);
//! # let _ = (std::fs::remove_file(m), std::fs::remove_file(t));
//! # Ok::<(), planners::Error>(())
//! ```

mod collect;
mod expert_eval;
mod format;

use navsim::{Outcome, Pose};
use serde::{Deserialize, Serialize};

pub use collect::{collect, episode_seed, CollectConfig};
pub use expert_eval::{evaluate_expert, ExpertEval};
pub use format::{paths, tensors_checksum, Manifest, FORMAT_VERSION, TENSORS};

/// Who drove a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Driver {
    /// The A* + DWA expert.
    Expert,
    /// The random agent.
    Random,
}

/// Per-map counts of a collection.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapCounts {
    /// Map name.
    pub map: String,
    /// Positive trajectories kept.
    pub positives: usize,
    /// Negative trajectories kept.
    pub negatives: usize,
    /// Expert episodes run.
    pub expert_runs: usize,
    /// Expert episodes that failed (collided or timed out); each is a negative while negatives
    /// are missing.
    pub expert_failures: usize,
    /// Random-agent episodes run.
    pub random_runs: usize,
    /// Random-agent episodes that reached the goal.
    pub random_successes: usize,
    /// Of those, kept as positives.
    pub random_successes_kept: usize,
    /// Random tasks skipped because no valid task was found or the expert could not plan them.
    pub infeasible_tasks_skipped: usize,
}

/// One trajectory's metadata, as stored in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryMeta {
    /// Map name.
    pub map: String,
    /// Episode seed: the task and the random agent's commands.
    pub seed: u64,
    /// Who drove.
    pub driver: Driver,
    /// How it ended (`Arrived` = positive).
    pub outcome: Outcome,
    /// Number of actions `T`.
    pub steps: usize,
    /// Start pose.
    pub start: Pose,
    /// Goal `(x, y)`.
    pub goal: (f32, f32),
}

/// One recorded trajectory (see the module doc for which observations are stored).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedTrajectory {
    /// Metadata.
    pub meta: TrajectoryMeta,
    /// Beams per scan.
    pub beams: usize,
    /// `(T + 1) × beams` ranges (m), `s_0 … s_T`, row-major.
    pub scans: Vec<f32>,
    /// `T + 1` goal distances (m).
    pub goal_distance: Vec<f32>,
    /// `T + 1` goal bearings (rad, robot frame).
    pub goal_bearing: Vec<f32>,
    /// `(T + 1) × 3` poses `(x, y, θ)`.
    pub poses: Vec<f32>,
    /// `T × 2` applied actions `(v, w)`.
    pub actions: Vec<f32>,
}

impl RecordedTrajectory {
    /// Number of actions `T`.
    pub fn steps(&self) -> usize {
        self.actions.len() / 2
    }
    /// Number of stored observations, `T + 1`.
    pub fn observations(&self) -> usize {
        self.goal_distance.len()
    }
    /// Whether it reached the goal (the label).
    pub fn success(&self) -> bool {
        self.meta.outcome == Outcome::Arrived
    }
    /// Per-step features for the matching network: `(scans len × beams, extras len × 2 as
    /// [goal distance, goal bearing], len)`, over `s_0 … s_{T−1}` or, with `include_final`,
    /// `s_0 … s_T` (the final observation shows the collision or the arrival).
    pub fn features(&self, include_final: bool) -> (Vec<f32>, Vec<f32>, usize) {
        let len = if include_final { self.observations() } else { self.steps() };
        let scans = self.scans[..len * self.beams].to_vec();
        let extras = (0..len).flat_map(|t| [self.goal_distance[t], self.goal_bearing[t]]).collect();
        (scans, extras, len)
    }
}

/// The Pre-data set in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct PreDataset {
    /// The manifest (for a collected, unsaved set: checksum empty until saved).
    pub manifest: Manifest,
    /// Trajectories, per map in config order: that map's positives, then its negatives.
    pub trajectories: Vec<RecordedTrajectory>,
}

impl PreDataset {
    /// Number of positives (successful trajectories).
    pub fn positives(&self) -> usize {
        self.trajectories.iter().filter(|t| t.success()).count()
    }

    /// Number of negatives.
    pub fn negatives(&self) -> usize {
        self.trajectories.len() - self.positives()
    }
}

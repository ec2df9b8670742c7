//! The Pre-data set: expert and random-agent trajectories on the Pre-MAPs (paper §4.3, issue 3).
//!
//! Per Pre-MAP, [`collect`] records `positives_per_map` (60) trajectories that reach the goal
//! within the 200-step limit and `negatives_per_map` (60) that collide or time out, each on a
//! random task: a start with a random heading and a goal, both at least `clearance` (0.4 m) from
//! any obstacle and at least `min_distance` (3 m, as in the Pre-MAPs' RON files: a third of the
//! 8 m map, so no task is a trivial hop) apart. Positives are driven by the A* + DWA
//! [`Expert`], negatives by the [`RandomAgent`]; the **label comes from the outcome**, not the
//! driver: a failed expert run is a negative (counted in [`MapCounts::expert_failures`]), a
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
//! version, the tensors' FNV-1a checksum, seed, config, beams, per-map counts, and per trajectory
//! its map, seed, driver, outcome, steps and task). Both are written atomically, the manifest
//! last, so a reader never pairs a new manifest with old tensors unnoticed. The same config
//! gives byte-identical files, whatever the number of threads.
//!
//! ```
//! use mapless::dataset::{collect, CollectConfig, PreDataset};
//!
//! let config = CollectConfig { maps: vec!["pre_map_2".into()], positives_per_map: 2, negatives_per_map: 2, ..CollectConfig::default() };
//! let mut data = collect(&config, &|counts| println!("{}: {} + {}", counts.map, counts.positives, counts.negatives))?;
//! assert_eq!((data.positives(), data.negatives()), (2, 2));
//! let t = &data.trajectories[0];
//! assert_eq!(t.observations(), t.steps() + 1); // s_0 … s_T
//! let prefix = std::env::temp_dir().join(format!("pre_doc_{}", std::process::id()));
//! data.save(&prefix)?;
//! assert_eq!(PreDataset::load(&prefix)?, data);
//! # let (m, t) = mapless::dataset::paths(&prefix);
//! # let _ = (std::fs::remove_file(m), std::fs::remove_file(t));
//! # Ok::<(), mapless::dataset::DatasetError>(())
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;

use navsim::map::TaskSpec;
use navsim::{builtin, Env, EnvConfig, Map, Outcome, Pose, Vec2};
use planners::{plan, Agent, Expert, ExpertConfig, RandomAgent, RandomAgentConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

/// Version of the file format written by [`PreDataset::save`].
pub const FORMAT_VERSION: u32 = 1;

/// The names of the tensors in the `.safetensors` file.
pub const TENSORS: [&str; 7] = ["scans", "goal_distance", "goal_bearing", "poses", "actions", "obs_offsets", "action_offsets"];

/// Everything that can go wrong while collecting, saving or loading the Pre-data set. File
/// errors name the file, and the tensor or field at fault.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The manifest is not valid RON for the manifest schema.
    #[error("{file}: malformed manifest: {message}")]
    Manifest {
        /// The manifest file.
        file: PathBuf,
        /// What the parser said (with line and column).
        message: String,
    },
    /// The manifest was written by another format version.
    #[error("{file}: format_version {found} is not supported (expected {expected})")]
    Version {
        /// The manifest file.
        file: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this code reads.
        expected: u32,
    },
    /// The tensor file's bytes do not match the checksum in the manifest.
    #[error("{file}: checksum {found} does not match the manifest's {expected} (corrupt or from another collection)")]
    Checksum {
        /// The tensor file.
        file: PathBuf,
        /// Checksum in the manifest.
        expected: String,
        /// Checksum of the file.
        found: String,
    },
    /// The tensor file is not a valid safetensors file.
    #[error("{file}: corrupt safetensors file: {message}")]
    Tensors {
        /// The tensor file.
        file: PathBuf,
        /// What the safetensors reader said.
        message: String,
    },
    /// A required tensor is absent.
    #[error("{file}: missing tensor `{tensor}`")]
    MissingTensor {
        /// The tensor file.
        file: PathBuf,
        /// The tensor's name.
        tensor: String,
    },
    /// A tensor has the wrong element type.
    #[error("{file}: tensor `{tensor}` has dtype {found}, expected {expected}")]
    Dtype {
        /// The tensor file.
        file: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// Expected dtype.
        expected: String,
        /// Dtype in the file.
        found: String,
    },
    /// A tensor has the wrong shape.
    #[error("{file}: tensor `{tensor}` has shape {found}, expected {expected}")]
    Shape {
        /// The tensor file.
        file: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// Expected shape.
        expected: String,
        /// Shape in the file.
        found: String,
    },
    /// Tensors and manifest disagree, or a value is impossible (offsets, NaN, counts).
    #[error("{file}: inconsistent `{field}`: {reason}")]
    Inconsistent {
        /// The file at fault.
        file: PathBuf,
        /// The tensor or manifest field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A map could not fill its quota within the attempt bound.
    #[error("map `{map}`: only {positives}/{wanted_positives} positives and {negatives}/{wanted_negatives} negatives after {attempts} attempts (limit max_attempts_per_map)")]
    Quota {
        /// Map name.
        map: String,
        /// Positives collected.
        positives: usize,
        /// Negatives collected.
        negatives: usize,
        /// Positives wanted.
        wanted_positives: usize,
        /// Negatives wanted.
        wanted_negatives: usize,
        /// Attempts made (episodes plus skipped tasks).
        attempts: usize,
    },
    /// A [`CollectConfig`] field is out of range.
    #[error("invalid collect config field `{field}`: {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] navsim::Error),
    /// The planners failed (other than an infeasible task, which is skipped).
    #[error(transparent)]
    Planner(#[from] planners::Error),
}

/// Result alias of the module.
pub type Result<T, E = DatasetError> = std::result::Result<T, E>;

/// Who drove a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Driver {
    /// The A* + DWA expert.
    Expert,
    /// The random agent.
    Random,
}

/// How to collect the Pre-data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollectConfig {
    /// Base seed; every episode's seed is derived from it, the map's index, the driver and the
    /// attempt number.
    pub seed: u64,
    /// Built-in maps to collect on (default: the five Pre-MAPs).
    pub maps: Vec<String>,
    /// Positive trajectories per map.
    pub positives_per_map: usize,
    /// Negative trajectories per map.
    pub negatives_per_map: usize,
    /// Minimum start–goal distance (m).
    pub min_distance: f32,
    /// Minimum clearance of start and goal from any obstacle (m).
    pub clearance: f32,
    /// Attempts (episodes plus skipped tasks) per map before giving up with
    /// [`DatasetError::Quota`].
    pub max_attempts_per_map: usize,
    /// Keep a random agent's successful run as a positive while positives are missing. Its label
    /// is "success" either way; keeping it makes positives not exclusively expert-driven.
    pub keep_random_successes: bool,
    /// The expert.
    pub expert: ExpertConfig,
    /// The random agent.
    pub random: RandomAgentConfig,
}

impl Default for CollectConfig {
    fn default() -> Self {
        CollectConfig {
            seed: 2020,
            maps: builtin::PRE_MAPS.iter().map(|s| s.to_string()).collect(),
            positives_per_map: 60,
            negatives_per_map: 60,
            min_distance: 3.0,
            clearance: 0.4,
            max_attempts_per_map: 2000,
            keep_random_successes: true,
            expert: ExpertConfig::default(),
            random: RandomAgentConfig::default(),
        }
    }
}

impl CollectConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: String| Err(DatasetError::InvalidConfig { field, reason });
        if self.maps.is_empty() {
            return bad("maps", "no maps".into());
        }
        if !(self.min_distance.is_finite() && self.min_distance >= 0.0) {
            return bad("min_distance", format!("must be ≥ 0, got {}", self.min_distance));
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return bad("clearance", format!("must be ≥ 0, got {}", self.clearance));
        }
        if self.max_attempts_per_map == 0 {
            return bad("max_attempts_per_map", "must be ≥ 1".into());
        }
        self.expert.validate()?;
        self.random.validate()?;
        Ok(())
    }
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

/// The manifest (`.ron`) of a saved data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// File name of the tensors, next to the manifest.
    pub tensors_file: String,
    /// FNV-1a 64 of the tensor file, hex.
    pub tensors_checksum: String,
    /// Laser beams per scan.
    pub beams: usize,
    /// What the per-step arrays hold (documentation for readers of the file).
    pub layout: String,
    /// Total positives.
    pub positives: usize,
    /// Total negatives.
    pub negatives: usize,
    /// The collection config.
    pub config: CollectConfig,
    /// Per-map counts.
    pub maps: Vec<MapCounts>,
    /// Per-trajectory metadata, in tensor order.
    pub trajectories: Vec<TrajectoryMeta>,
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

/// SplitMix64: decorrelates the derived per-episode seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of attempt `k` of `driver` on the map with index `map_index`.
pub fn episode_seed(base: u64, map_index: usize, driver: Driver, k: usize) -> u64 {
    let d = match driver {
        Driver::Expert => 0u64,
        Driver::Random => 1,
    };
    mix(mix(mix(base) ^ map_index as u64) ^ (d << 32 | k as u64))
}

/// A random task for `seed`: start and goal uniform in the map's bounds with `clearance` from
/// static obstacles and from moving ones (anywhere on their paths), at least `min_distance`
/// apart; heading uniform. Bounded rejection sampling: `None` when 10 000 draws find no valid
/// pair.
pub fn sample_task(env: &Env, seed: u64, min_distance: f32, clearance: f32) -> Option<(Pose, Vec2)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (lo, hi) = env.map().bounds();
    // The whole swept path, not one instant: the episode's obstacle phase is not known yet.
    let free = |p: Vec2| env.geometry().clearance(p) >= clearance && env.movers().iter().all(|m| m.distance_to_swept_path(p) >= clearance);
    let mut start = None;
    for _ in 0..10_000 {
        let p = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
        if !free(p) {
            continue;
        }
        match start {
            None => start = Some(p),
            Some(s) if s.distance(p) >= min_distance => {
                let heading = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
                return Some((Pose::new(s.x, s.y, heading), p));
            }
            Some(_) => {}
        }
    }
    None
}

/// Runs one episode from the env's current state to its end, recording it.
fn record(env: &mut Env, agent: &mut dyn Agent, meta: TrajectoryMeta) -> Result<RecordedTrajectory> {
    let beams = env.config().laser.beams;
    let mut t = RecordedTrajectory {
        meta,
        beams,
        scans: Vec::new(),
        goal_distance: Vec::new(),
        goal_bearing: Vec::new(),
        poses: Vec::new(),
        actions: Vec::new(),
    };
    let push_obs = |t: &mut RecordedTrajectory, obs: &navsim::Observation, pose: Pose| {
        t.scans.extend_from_slice(&obs.scan);
        t.goal_distance.push(obs.goal_distance);
        t.goal_bearing.push(obs.goal_bearing);
        t.poses.extend_from_slice(&[pose.x, pose.y, pose.theta]);
    };
    push_obs(&mut t, &env.observation(), env.pose());
    agent.begin(env)?;
    loop {
        let action = agent.act(env)?;
        let step = env.step(action)?;
        t.actions.extend_from_slice(&[step.info.applied_action.v, step.info.applied_action.w]);
        push_obs(&mut t, &step.observation, step.info.pose);
        if step.outcome.is_done() {
            t.meta.outcome = step.outcome;
            t.meta.steps = t.actions.len() / 2;
            return Ok(t);
        }
    }
}

fn collect_map(map_index: usize, name: &str, config: &CollectConfig) -> Result<(Vec<RecordedTrajectory>, MapCounts)> {
    let map = builtin::map(name)?;
    // The grid is inflated once per map and shared by every episode.
    let mut expert = Expert::for_map(&map, config.expert.clone())?;
    let env_config = EnvConfig::for_map(&map);
    let mut env = Env::new(Arc::new(map), env_config)?;
    let mut counts = MapCounts { map: name.to_string(), ..MapCounts::default() };
    let (want_p, want_n) = (config.positives_per_map, config.negatives_per_map);
    let (mut pos, mut neg) = (Vec::with_capacity(want_p), Vec::with_capacity(want_n));
    let mut attempts = 0usize;
    let mut k = 0usize;
    while pos.len() < want_p || neg.len() < want_n {
        for driver in [Driver::Expert, Driver::Random] {
            let needed = match driver {
                Driver::Expert => pos.len() < want_p,
                Driver::Random => neg.len() < want_n,
            };
            if !needed {
                continue;
            }
            if attempts >= config.max_attempts_per_map {
                return Err(DatasetError::Quota {
                    map: name.to_string(),
                    positives: pos.len(),
                    negatives: neg.len(),
                    wanted_positives: want_p,
                    wanted_negatives: want_n,
                    attempts,
                });
            }
            attempts += 1;
            let seed = episode_seed(config.seed, map_index, driver, k);
            let Some((start, goal)) = sample_task(&env, seed, config.min_distance, config.clearance) else {
                counts.infeasible_tasks_skipped += 1;
                continue;
            };
            // Infeasible for the expert (blocked start or goal, unreachable goal): skip the task
            // for both drivers so both classes see the same task distribution.
            if plan(expert.grid(), start.position(), goal, &config.expert.plan).is_err() || env.reset_to(start, goal).is_err() {
                counts.infeasible_tasks_skipped += 1;
                continue;
            }
            let meta =
                TrajectoryMeta { map: name.to_string(), seed, driver, outcome: Outcome::Running, steps: 0, start, goal: (goal.x, goal.y) };
            let traj = match driver {
                Driver::Expert => {
                    counts.expert_runs += 1;
                    record(&mut env, &mut expert, meta)?
                }
                Driver::Random => {
                    counts.random_runs += 1;
                    // The agent's stream differs from the task's although both come from `seed`.
                    let mut agent = RandomAgent::new(config.random.clone(), mix(seed))?;
                    record(&mut env, &mut agent, meta)?
                }
            };
            match (traj.success(), driver) {
                (true, Driver::Expert) => {
                    if pos.len() < want_p {
                        pos.push(traj);
                    }
                }
                (true, Driver::Random) => {
                    counts.random_successes += 1;
                    if config.keep_random_successes && pos.len() < want_p {
                        counts.random_successes_kept += 1;
                        pos.push(traj);
                    }
                }
                (false, driver) => {
                    if driver == Driver::Expert {
                        counts.expert_failures += 1;
                    }
                    if neg.len() < want_n {
                        neg.push(traj);
                    }
                }
            }
        }
        k += 1;
    }
    counts.positives = pos.len();
    counts.negatives = neg.len();
    pos.extend(neg);
    Ok((pos, counts))
}

/// The `layout` string of the manifest.
const LAYOUT: &str = "per trajectory i: observations s_0..s_T in rows obs_offsets[i]..obs_offsets[i+1] of scans [N_obs, beams] (m), goal_distance [N_obs] (m), goal_bearing [N_obs] (rad, robot frame), poses [N_obs, 3] (x, y, theta); s_t is observed before action a_t, s_T after the last action; actions a_0..a_{T-1} (applied v m/s, w rad/s) in rows action_offsets[i]..action_offsets[i+1] of actions [N_act, 2]";

/// Collects the Pre-data set: maps in parallel (rayon), each map's episodes in a fixed order
/// from per-episode seeds, so the result does not depend on the number of threads.
/// `progress` is called once per finished map.
pub fn collect(config: &CollectConfig, progress: &(dyn Fn(&MapCounts) + Sync)) -> Result<PreDataset> {
    config.validate()?;
    let per_map: Vec<(Vec<RecordedTrajectory>, MapCounts)> = config
        .maps
        .par_iter()
        .enumerate()
        .map(|(i, name)| {
            let r = collect_map(i, name, config)?;
            progress(&r.1);
            Ok(r)
        })
        .collect::<Result<_>>()?;
    let beams = per_map.iter().flat_map(|(t, _)| t.first()).map(|t| t.beams).next().unwrap_or(0);
    let mut trajectories = Vec::new();
    let mut maps = Vec::new();
    for (t, c) in per_map {
        trajectories.extend(t);
        maps.push(c);
    }
    let manifest = Manifest {
        format_version: FORMAT_VERSION,
        tensors_file: String::new(),
        tensors_checksum: String::new(),
        beams,
        layout: LAYOUT.to_string(),
        positives: maps.iter().map(|c| c.positives).sum(),
        negatives: maps.iter().map(|c| c.negatives).sum(),
        config: config.clone(),
        maps,
        trajectories: trajectories.iter().map(|t| t.meta.clone()).collect(),
    };
    Ok(PreDataset { manifest, trajectories })
}

/// FNV-1a 64-bit hash, hex: cheap corruption detection, no extra dependency.
fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The manifest and tensor paths for a prefix: `PREFIX.ron`, `PREFIX.safetensors`.
pub fn paths(prefix: impl AsRef<Path>) -> (PathBuf, PathBuf) {
    let p = prefix.as_ref();
    let name = p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    (p.with_file_name(format!("{name}.ron")), p.with_file_name(format!("{name}.safetensors")))
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn i64_bytes(v: &[i64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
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

    /// Writes `PREFIX.safetensors` then `PREFIX.ron`, each atomically; returns their paths.
    /// Updates the manifest's file name and checksum.
    pub fn save(&mut self, prefix: impl AsRef<Path>) -> Result<(PathBuf, PathBuf)> {
        let (manifest_path, tensors_path) = paths(prefix);
        let beams = self.manifest.beams;
        let (mut scans, mut dist, mut bearing, mut poses, mut actions) = (vec![], vec![], vec![], vec![], vec![]);
        let (mut obs_off, mut act_off) = (vec![0i64], vec![0i64]);
        for t in &self.trajectories {
            if t.beams != beams {
                return Err(DatasetError::Inconsistent {
                    file: tensors_path,
                    field: "scans".into(),
                    reason: format!("trajectory with {} beams in a {beams}-beam data set", t.beams),
                });
            }
            scans.extend_from_slice(&t.scans);
            dist.extend_from_slice(&t.goal_distance);
            bearing.extend_from_slice(&t.goal_bearing);
            poses.extend_from_slice(&t.poses);
            actions.extend_from_slice(&t.actions);
            obs_off.push(dist.len() as i64);
            act_off.push((actions.len() / 2) as i64);
        }
        let (n_obs, n_act, n) = (dist.len(), actions.len() / 2, self.trajectories.len());
        let data = [
            ("scans", Dtype::F32, vec![n_obs, beams], f32_bytes(&scans)),
            ("goal_distance", Dtype::F32, vec![n_obs], f32_bytes(&dist)),
            ("goal_bearing", Dtype::F32, vec![n_obs], f32_bytes(&bearing)),
            ("poses", Dtype::F32, vec![n_obs, 3], f32_bytes(&poses)),
            ("actions", Dtype::F32, vec![n_act, 2], f32_bytes(&actions)),
            ("obs_offsets", Dtype::I64, vec![n + 1], i64_bytes(&obs_off)),
            ("action_offsets", Dtype::I64, vec![n + 1], i64_bytes(&act_off)),
        ];
        let tensor_err = |message: String| DatasetError::Tensors { file: tensors_path.clone(), message };
        let views = data
            .iter()
            .map(|(name, dtype, shape, bytes)| {
                TensorView::new(*dtype, shape.clone(), bytes)
                    .map(|v| (name.to_string(), v))
                    .map_err(|e| tensor_err(format!("tensor `{name}`: {e}")))
            })
            .collect::<Result<Vec<_>>>()?;
        // No metadata map: the manifest carries it, and a HashMap would make the header order,
        // hence the bytes, vary between runs.
        let bytes = safetensors::tensor::serialize(views, None).map_err(|e| tensor_err(e.to_string()))?;
        self.manifest.tensors_file = tensors_path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        self.manifest.tensors_checksum = fnv1a(&bytes);
        crate::output::write(&tensors_path, &bytes).map_err(|source| DatasetError::Io { file: tensors_path.clone(), source })?;
        let text = ron::ser::to_string_pretty(&self.manifest, ron::ser::PrettyConfig::new().depth_limit(3))
            .map_err(|e| DatasetError::Manifest { file: manifest_path.clone(), message: e.to_string() })?;
        crate::output::write(&manifest_path, text.as_bytes()).map_err(|source| DatasetError::Io { file: manifest_path.clone(), source })?;
        Ok((manifest_path, tensors_path))
    }

    /// Loads `PREFIX.ron` and the tensor file it names, checking the format version, the
    /// checksum, every tensor's presence, dtype and shape, the offsets against the manifest, and
    /// that every value is finite.
    pub fn load(prefix: impl AsRef<Path>) -> Result<PreDataset> {
        let (manifest_path, _) = paths(prefix);
        let text = std::fs::read_to_string(&manifest_path).map_err(|source| DatasetError::Io { file: manifest_path.clone(), source })?;
        // The version first, with a lenient parse, so an old or future file gets a version error
        // rather than a schema error.
        #[derive(Deserialize)]
        struct Probe {
            format_version: u32,
        }
        let probe: Probe =
            ron::from_str(&text).map_err(|e| DatasetError::Manifest { file: manifest_path.clone(), message: e.to_string() })?;
        if probe.format_version != FORMAT_VERSION {
            return Err(DatasetError::Version { file: manifest_path, found: probe.format_version, expected: FORMAT_VERSION });
        }
        let manifest: Manifest =
            ron::from_str(&text).map_err(|e| DatasetError::Manifest { file: manifest_path.clone(), message: e.to_string() })?;
        let tensors_path = manifest_path.with_file_name(&manifest.tensors_file);
        let bytes = std::fs::read(&tensors_path).map_err(|source| DatasetError::Io { file: tensors_path.clone(), source })?;
        let found = fnv1a(&bytes);
        if found != manifest.tensors_checksum {
            return Err(DatasetError::Checksum { file: tensors_path, expected: manifest.tensors_checksum.clone(), found });
        }
        let st =
            SafeTensors::deserialize(&bytes).map_err(|e| DatasetError::Tensors { file: tensors_path.clone(), message: e.to_string() })?;
        let n = manifest.trajectories.len();
        let beams = manifest.beams;
        let inconsistent =
            |field: &str, reason: String| DatasetError::Inconsistent { file: tensors_path.clone(), field: field.to_string(), reason };

        let view = |name: &str, dtype: Dtype| -> Result<TensorView<'_>> {
            let v = st.tensor(name).map_err(|_| DatasetError::MissingTensor { file: tensors_path.clone(), tensor: name.to_string() })?;
            if v.dtype() != dtype {
                return Err(DatasetError::Dtype {
                    file: tensors_path.clone(),
                    tensor: name.to_string(),
                    expected: format!("{dtype:?}"),
                    found: format!("{:?}", v.dtype()),
                });
            }
            Ok(v)
        };
        let check_shape = |name: &str, v: &TensorView<'_>, expected: &[usize]| -> Result<()> {
            if v.shape() != expected {
                return Err(DatasetError::Shape {
                    file: tensors_path.clone(),
                    tensor: name.to_string(),
                    expected: format!("{expected:?}"),
                    found: format!("{:?}", v.shape()),
                });
            }
            Ok(())
        };
        let i64s = |name: &str| -> Result<Vec<i64>> {
            let v = view(name, Dtype::I64)?;
            check_shape(name, &v, &[n + 1])?;
            Ok(v.data().chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
        };
        let obs_off = i64s("obs_offsets")?;
        let act_off = i64s("action_offsets")?;
        for (name, off) in [("obs_offsets", &obs_off), ("action_offsets", &act_off)] {
            if off[0] != 0 || off.windows(2).any(|w| w[1] < w[0]) {
                return Err(inconsistent(name, "offsets must start at 0 and never decrease".into()));
            }
        }
        for (i, meta) in manifest.trajectories.iter().enumerate() {
            let (o, a) = (obs_off[i + 1] - obs_off[i], act_off[i + 1] - act_off[i]);
            if a != meta.steps as i64 || o != a + 1 || a == 0 {
                return Err(inconsistent(
                    "obs_offsets/action_offsets",
                    format!("trajectory {i}: {o} observations and {a} actions, manifest says {} steps (need T ≥ 1 actions and T + 1 observations)", meta.steps),
                ));
            }
        }
        let (n_obs, n_act) = (obs_off[n] as usize, act_off[n] as usize);
        let f32s = |name: &str, shape: &[usize]| -> Result<Vec<f32>> {
            let v = view(name, Dtype::F32)?;
            check_shape(name, &v, shape)?;
            let out: Vec<f32> = v.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect();
            if let Some(k) = out.iter().position(|x| !x.is_finite()) {
                return Err(DatasetError::Inconsistent {
                    file: tensors_path.clone(),
                    field: name.to_string(),
                    reason: format!("element {k} is not finite"),
                });
            }
            Ok(out)
        };
        let scans = f32s("scans", &[n_obs, beams])?;
        let dist = f32s("goal_distance", &[n_obs])?;
        let bearing = f32s("goal_bearing", &[n_obs])?;
        let poses = f32s("poses", &[n_obs, 3])?;
        let actions = f32s("actions", &[n_act, 2])?;
        let trajectories = manifest
            .trajectories
            .iter()
            .enumerate()
            .map(|(i, meta)| {
                let (o0, o1) = (obs_off[i] as usize, obs_off[i + 1] as usize);
                let (a0, a1) = (act_off[i] as usize, act_off[i + 1] as usize);
                RecordedTrajectory {
                    meta: meta.clone(),
                    beams,
                    scans: scans[o0 * beams..o1 * beams].to_vec(),
                    goal_distance: dist[o0..o1].to_vec(),
                    goal_bearing: bearing[o0..o1].to_vec(),
                    poses: poses[o0 * 3..o1 * 3].to_vec(),
                    actions: actions[a0 * 2..a1 * 2].to_vec(),
                }
            })
            .collect();
        let positives = manifest.trajectories.iter().filter(|t| t.outcome == Outcome::Arrived).count();
        if positives != manifest.positives || n - positives != manifest.negatives {
            return Err(DatasetError::Inconsistent {
                file: manifest_path,
                field: "positives/negatives".into(),
                reason: format!(
                    "manifest counts {}/{} but its trajectories have {positives}/{}",
                    manifest.positives,
                    manifest.negatives,
                    n - positives
                ),
            });
        }
        Ok(PreDataset { manifest, trajectories })
    }
}

/// Expert results on one map.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExpertEval {
    /// Map name.
    pub map: String,
    /// Tasks attempted (feasible or not).
    pub tasks: usize,
    /// Tasks skipped as infeasible.
    pub infeasible: usize,
    /// Episodes that arrived.
    pub arrived: usize,
    /// Episodes that collided.
    pub collided: usize,
    /// Episodes that timed out.
    pub timed_out: usize,
    /// Mean steps of the episodes run.
    pub mean_steps: f64,
}

impl ExpertEval {
    /// Arrived over episodes run (infeasible tasks excluded).
    pub fn success_rate(&self) -> f64 {
        let run = self.arrived + self.collided + self.timed_out;
        if run == 0 {
            0.0
        } else {
            self.arrived as f64 / run as f64
        }
    }
}

fn run_expert(expert: &mut Expert, env: &mut Env, eval: &mut ExpertEval, steps: &mut u64) -> Result<()> {
    match planners::run_episode(expert, env) {
        Ok(r) => {
            *steps += r.steps as u64;
            match r.outcome {
                Outcome::Arrived => eval.arrived += 1,
                Outcome::Collided => eval.collided += 1,
                _ => eval.timed_out += 1,
            }
            Ok(())
        }
        Err(
            planners::Error::StartBlocked { .. }
            | planners::Error::GoalBlocked { .. }
            | planners::Error::Unreachable { .. }
            | planners::Error::OutOfGrid { .. },
        ) => {
            eval.infeasible += 1;
            Ok(())
        }
        Err(e) => Err(e.into()),
    }
}

/// The expert on `tasks` random tasks of a built-in map (tasks drawn as in [`collect`], from
/// seeds `episode_seed(seed, 0, Expert, k)`). On a map with a fixed task and moving obstacles,
/// the fixed task is run `tasks` times: with navsim's random obstacle phase (`reset(seed)`) on
/// maps that set `random_obstacle_phase`, otherwise with the obstacles' phases spread evenly
/// over one full cycle; `tasks = 1` runs the map once as written, with `reset(Some(0))`. A
/// fixed static map is run once.
pub fn evaluate_expert(name: &str, tasks: usize, seed: u64, config: &CollectConfig) -> Result<ExpertEval> {
    let map = builtin::map(name)?;
    let mut expert = Expert::for_map(&map, config.expert.clone())?;
    let mut eval = ExpertEval { map: name.to_string(), ..ExpertEval::default() };
    let mut steps = 0u64;
    match map.task().clone() {
        TaskSpec::Random { .. } => {
            let env_config = EnvConfig::for_map(&map);
            let mut env = Env::new(Arc::new(map), env_config)?;
            for k in 0..tasks {
                eval.tasks += 1;
                let s = episode_seed(seed, 0, Driver::Expert, k);
                let Some((start, goal)) = sample_task(&env, s, config.min_distance, config.clearance) else {
                    eval.infeasible += 1;
                    continue;
                };
                if env.reset_to(start, goal).is_err() {
                    eval.infeasible += 1;
                    continue;
                }
                run_expert(&mut expert, &mut env, &mut eval, &mut steps)?;
            }
        }
        TaskSpec::Fixed { .. } if map.spec().random_obstacle_phase && tasks > 1 => {
            // The map draws a random obstacle phase at every reset: use navsim's own episodes.
            let env_config = EnvConfig::for_map(&map);
            let mut env = Env::new(Arc::new(map), env_config)?;
            for k in 0..tasks {
                eval.tasks += 1;
                env.reset(Some(episode_seed(seed, 0, Driver::Expert, k)))?;
                run_expert(&mut expert, &mut env, &mut eval, &mut steps)?;
            }
        }
        TaskSpec::Fixed { .. } => {
            let runs = if map.spec().moving_obstacles.is_empty() { 1 } else { tasks.max(1) };
            for k in 0..runs {
                let mut spec = map.spec().clone();
                if runs > 1 {
                    for m in &mut spec.moving_obstacles {
                        // One full cycle: a ping-pong path's length twice, a loop's once.
                        let mut len: f32 = m.path.windows(2).map(|w| Vec2::from(w[0]).distance(Vec2::from(w[1]))).sum();
                        match m.mode {
                            navsim::map::PathMode::PingPong => len *= 2.0,
                            navsim::map::PathMode::Loop => len += Vec2::from(m.path[m.path.len() - 1]).distance(Vec2::from(m.path[0])),
                        }
                        m.phase += len * k as f32 / runs as f32;
                    }
                }
                let variant = Map::from_spec(spec, map.origin())?;
                let env_config = EnvConfig::for_map(&variant);
                let mut env = Env::new(Arc::new(variant), env_config)?;
                env.reset(Some(k as u64))?;
                eval.tasks += 1;
                run_expert(&mut expert, &mut env, &mut eval, &mut steps)?;
            }
        }
    }
    let run = eval.arrived + eval.collided + eval.timed_out;
    eval.mean_steps = if run == 0 { 0.0 } else { steps as f64 / run as f64 };
    Ok(eval)
}

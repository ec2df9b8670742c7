//! Collection: per Pre-MAP, expert and random-agent episodes on seeded random tasks until the
//! quotas are met (see the [module doc](super)).

use std::sync::Arc;

use navsim::{builtin, Env, EnvConfig, Outcome, Pose, Vec2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{format, Driver, Manifest, MapCounts, PreDataset, RecordedTrajectory, TrajectoryMeta};
use crate::astar::plan;
use crate::error::{Error, Result};
use crate::expert::{Agent, Expert, ExpertConfig};
use crate::random::{RandomAgent, RandomAgentConfig};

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
    /// [`Error::Quota`].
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
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        if self.maps.is_empty() {
            return bad("collect.maps", "no maps".into());
        }
        if !(self.min_distance.is_finite() && self.min_distance >= 0.0) {
            return bad("collect.min_distance", format!("must be ≥ 0, got {}", self.min_distance));
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return bad("collect.clearance", format!("must be ≥ 0, got {}", self.clearance));
        }
        if self.max_attempts_per_map == 0 {
            return bad("collect.max_attempts_per_map", "must be ≥ 1".into());
        }
        self.expert.validate()?;
        self.random.validate()?;
        Ok(())
    }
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

/// A random task for `seed` from navsim's one task sampler: start and goal with `clearance` from
/// static obstacles and from moving ones anywhere on their paths (the episode's obstacle phase is
/// not known yet), at least `min_distance` apart; `None` when 10 000 draws find no valid pair.
pub(super) fn sample_task(env: &Env, seed: u64, min_distance: f32, clearance: f32) -> Option<(Pose, Vec2)> {
    let sampler = navsim::task::TaskSampler::new(min_distance, clearance).with_attempts(10_000);
    env.sample_task_for_any_phase(&sampler, &mut ChaCha8Rng::seed_from_u64(seed)).ok()
}

/// Runs one episode from the env's current state to its end (navsim's driver), recording it.
fn record(env: &mut Env, agent: &mut impl Agent<Error = Error>, mut meta: TrajectoryMeta) -> Result<RecordedTrajectory> {
    let beams = env.config().laser.beams;
    let episode = navsim::rollout::drive_agent(env, agent)?;
    meta.outcome = episode.outcome;
    meta.steps = episode.steps();
    // A flat observation is [scan (beams), goal distance, goal bearing, previous v, previous w].
    Ok(RecordedTrajectory {
        meta,
        beams,
        scans: episode.observations.iter().flat_map(|o| o[..beams].iter().copied()).collect(),
        goal_distance: episode.observations.iter().map(|o| o[beams]).collect(),
        goal_bearing: episode.observations.iter().map(|o| o[beams + 1]).collect(),
        poses: episode.poses.iter().flat_map(|p| [p.x, p.y, p.theta]).collect(),
        actions: episode.actions.iter().flat_map(|a| [a.v, a.w]).collect(),
    })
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
                return Err(Error::Quota {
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
                    let mut agent = RandomAgent::new(config.random.clone(), &env.config().robot, mix(seed))?;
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
        format_version: format::FORMAT_VERSION,
        tensors_file: String::new(),
        tensors_checksum: String::new(),
        beams,
        layout: format::LAYOUT.to_string(),
        positives: maps.iter().map(|c| c.positives).sum(),
        negatives: maps.iter().map(|c| c.negatives).sum(),
        config: config.clone(),
        maps,
        trajectories: trajectories.iter().map(|t| t.meta.clone()).collect(),
    };
    Ok(PreDataset { manifest, trajectories })
}

//! Scoring on the test split: one episode per controller and test item (a generated test map, or
//! one reset of a paper map), every controller from the same reset. SPL (Anderson et al. 2018)
//! is S · ℓ / max(p, ℓ), with ℓ the A* geodesic from the episode's actual start (after the
//! world's start-pose noise) and p the length the robot drove.

use std::sync::Arc;

use navsim::rollout::{drive, drive_agent, EpisodeRecord};
use navsim::{Env, EnvConfig, Map, Outcome};
use planners::grid::{GridConfig, OccupancyGrid};
use planners::{Expert, GreedyAgent, GreedyConfig};
use ppo::PpoAgent;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::maps::Split;
use super::BenchmarkDef;
use crate::config::{env_config, load_map, map_label, method_slug};
use crate::error::{Error, Result};
use crate::rollout::PolicyController;
use crate::run::RunSummary;

/// The level of the paper's maps among the test items.
pub const PAPER_LEVEL: &str = "paper";
/// The scripted baselines' controller names.
pub const EXPERT: &str = "expert";
/// See [`EXPERT`].
pub const GREEDY: &str = "greedy";

/// One test episode's setting: a map and a reset seed.
#[derive(Debug, Clone)]
pub struct TestItem {
    /// The level (`paper` for the paper's maps).
    pub level: String,
    /// The map.
    pub map: Arc<Map>,
    /// Its reset seed.
    pub episode_seed: u64,
}

/// The test items of `def`: each generated test map once (reset seed `score.seed + map seed`),
/// then each paper map `score.paper_map_episodes` times (`score.seed + k`).
pub fn test_items(def: &BenchmarkDef, split: &Split) -> Result<Vec<TestItem>> {
    let mut items = Vec::new();
    for entry in &split.test {
        let map = Arc::new(load_map(&entry.path.display().to_string())?);
        items.push(TestItem { level: entry.level.clone(), map, episode_seed: def.score.seed.wrapping_add(entry.seed) });
    }
    for name in &def.paper_maps {
        let map = Arc::new(load_map(name)?);
        for k in 0..def.score.paper_map_episodes as u64 {
            items.push(TestItem { level: PAPER_LEVEL.into(), map: map.clone(), episode_seed: def.score.seed.wrapping_add(k) });
        }
    }
    Ok(items)
}

/// How a scored episode ended; `Infeasible`: the expert found no plan from the start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ItemOutcome {
    /// Reached the goal.
    Arrived,
    /// Collided (terminated).
    Collided,
    /// Hit the step limit (truncated).
    TimedOut,
    /// The planner could not start (counts as a failure, neither collision nor timeout).
    Infeasible,
}

/// One scored episode (a row of `scores.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreRow {
    /// `er`, `er_mnr`, `er_caml`, `expert` or `greedy`.
    pub controller: String,
    /// The training seed of a learnt policy (empty for the baselines).
    pub train_seed: Option<u64>,
    /// The item's level.
    pub level: String,
    /// The map's name.
    pub map: String,
    /// The reset seed.
    pub episode_seed: u64,
    /// How it ended.
    pub outcome: ItemOutcome,
    /// Steps taken.
    pub steps: usize,
    /// Length driven (m).
    pub path_length: f32,
    /// ℓ: the A* geodesic from the actual start (m).
    pub shortest_path: f32,
    /// Whether ℓ fell back to the straight-line distance (no A* path from a noisy start; a lower
    /// bound, so SPL is if anything too low).
    pub shortest_is_straight: bool,
    /// S · ℓ / max(p, ℓ).
    pub spl: f32,
}

/// ℓ of every item, and whether it is the straight-line fallback. Items of one map are
/// consecutive (the paper maps' episodes): each map's grid is inflated once.
fn references(items: &[TestItem], world: Option<&navsim::world::WorldSection>) -> Result<Vec<(f32, bool)>> {
    let runs = items.chunk_by(|a, b| Arc::ptr_eq(&a.map, &b.map)).collect::<Vec<_>>();
    let per_map: Vec<Vec<(f32, bool)>> = runs
        .par_iter()
        .map(|same_map| {
            let map = &same_map[0].map;
            let grid = OccupancyGrid::from_map(map, &GridConfig::default())?;
            let mut env = Env::new(map.clone(), env_config(map, world))?;
            same_map
                .iter()
                .map(|item| {
                    env.reset(Some(item.episode_seed))?;
                    Ok(crate::rollout::shortest_path(&grid, &env))
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    Ok(per_map.concat())
}

fn row(controller: &str, train_seed: Option<u64>, item: &TestItem, reference: (f32, bool), episode: Option<&EpisodeRecord>) -> ScoreRow {
    let (outcome, steps, driven) = match episode {
        Some(e) => {
            let outcome = match e.outcome {
                Outcome::Arrived => ItemOutcome::Arrived,
                Outcome::Collided => ItemOutcome::Collided,
                _ => ItemOutcome::TimedOut,
            };
            (outcome, e.steps(), e.path_length())
        }
        None => (ItemOutcome::Infeasible, 0, 0.0),
    };
    let (l, straight) = reference;
    let spl = crate::rollout::spl(outcome == ItemOutcome::Arrived, l, driven);
    ScoreRow {
        controller: controller.into(),
        train_seed,
        level: item.level.clone(),
        map: item.map.name().into(),
        episode_seed: item.episode_seed,
        outcome,
        steps,
        path_length: driven,
        shortest_path: l,
        shortest_is_straight: straight,
        spl,
    }
}

/// A fresh env of every item, reset.
fn reset_envs(items: &[TestItem], config: &EnvConfig) -> Result<Vec<Env>> {
    items
        .iter()
        .map(|item| {
            let mut env = Env::new(item.map.clone(), config.clone())?;
            env.reset(Some(item.episode_seed))?;
            Ok(env)
        })
        .collect()
}

/// What one scoring job runs.
enum Job<'a> {
    Policy(&'a RunSummary),
    Expert,
    Greedy,
}

/// Scores every finished run's policy (its mean action) and both baselines on every item, on
/// `def.jobs` threads; rows come in (run order, expert, greedy) × item order.
pub fn score_all(def: &BenchmarkDef, items: &[TestItem], runs: &[RunSummary]) -> Result<Vec<ScoreRow>> {
    if items.is_empty() {
        return Err(Error::Config { file: def.name.clone(), message: "no test items to score".into() });
    }
    let world = def.world.as_ref();
    let config = env_config(&items[0].map, world);
    if let Some(other) = items.iter().find(|i| env_config(&i.map, world) != config) {
        return Err(Error::Config {
            file: other.map.origin().into(),
            message: format!(
                "this test map has another robot, laser or world than {}: one policy cannot drive both",
                items[0].map.origin()
            ),
        });
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(def.jobs)
        .build()
        .map_err(|e| Error::Config { file: def.name.clone(), message: format!("cannot start {} threads: {e}", def.jobs) })?;
    pool.install(|| {
        let refs = references(items, world)?;
        let mut jobs: Vec<Job> = runs.iter().map(Job::Policy).collect();
        jobs.extend([Job::Expert, Job::Greedy]);
        let per_job: Vec<Vec<ScoreRow>> = jobs
            .par_iter()
            .map(|job| match job {
                Job::Policy(run) => score_policy(def, run, items, &refs, &config),
                Job::Expert => score_expert(items, &refs, &config),
                Job::Greedy => score_greedy(items, &refs, &config),
            })
            .collect::<Result<_>>()?;
        Ok(per_job.concat())
    })
}

fn score_policy(
    def: &BenchmarkDef,
    run: &RunSummary,
    items: &[TestItem],
    refs: &[(f32, bool)],
    config: &EnvConfig,
) -> Result<Vec<ScoreRow>> {
    let agent = PpoAgent::load(run.spec.dir.join("policy"))?;
    // the policy's own observation options (its checkpoint records them)
    let config = &config.clone().with_observation(crate::rollout::observation_of(&agent, &run.spec.dir.display().to_string())?);
    let mut policy = PolicyController::mean(&agent, config)?;
    let name = method_slug(run.spec.method);
    let mut rows = Vec::with_capacity(items.len());
    for (chunk, chunk_refs) in items.chunks(def.score.batch).zip(refs.chunks(def.score.batch)) {
        // A batch of envs on different maps in lockstep: one policy forward pass per step.
        let mut envs = reset_envs(chunk, config)?;
        let rollout = drive(&mut envs, &mut policy)?;
        rows.extend(
            chunk.iter().zip(chunk_refs).zip(&rollout.episodes).map(|((item, r), e)| row(name, Some(run.spec.seed), item, *r, Some(e))),
        );
    }
    tracing::info!(run = %run.spec.dir.display(), label = %map_label(&run.spec.map), "scored");
    Ok(rows)
}

fn score_expert(items: &[TestItem], refs: &[(f32, bool)], config: &EnvConfig) -> Result<Vec<ScoreRow>> {
    let mut rows = Vec::with_capacity(items.len());
    let mut expert: Option<(String, Expert)> = None;
    for (item, r) in items.iter().zip(refs) {
        // One expert per map: its grid is inflated once.
        if expert.as_ref().is_none_or(|(origin, _)| origin != item.map.origin()) {
            expert = Some((item.map.origin().into(), crate::rollout::expert_for(&item.map)?));
        }
        let (_, agent) = expert.as_mut().expect("just built");
        let mut env = reset_envs(std::slice::from_ref(item), config)?.pop().expect("one item");
        let episode = crate::rollout::expert_episode(&mut env, agent)?;
        rows.push(row(EXPERT, None, item, *r, episode.as_ref()));
    }
    Ok(rows)
}

fn score_greedy(items: &[TestItem], refs: &[(f32, bool)], config: &EnvConfig) -> Result<Vec<ScoreRow>> {
    let mut agent = GreedyAgent::new(GreedyConfig::default())?;
    let mut rows = Vec::with_capacity(items.len());
    for (item, r) in items.iter().zip(refs) {
        let mut env = reset_envs(std::slice::from_ref(item), config)?.pop().expect("one item");
        let episode = drive_agent(&mut env, &mut agent)?;
        rows.push(row(GREEDY, None, item, *r, Some(&episode)));
    }
    Ok(rows)
}

/// `scores.csv`.
pub fn scores_csv(rows: &[ScoreRow]) -> String {
    crate::output::csv_rows(rows)
}

/// Reads `scores.csv` back.
pub fn read_scores_csv(path: &std::path::Path) -> Result<Vec<ScoreRow>> {
    let bad = |e: csv::Error| Error::Config { file: path.display().to_string(), message: e.to_string() };
    let mut reader = csv::Reader::from_path(path).map_err(bad)?;
    reader.deserialize().collect::<std::result::Result<_, _>>().map_err(bad)
}

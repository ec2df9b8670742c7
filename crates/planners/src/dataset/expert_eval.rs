//! The expert's success rate on a built-in map, with tasks drawn as the collector draws them.

use std::sync::Arc;

use navsim::map::TaskSpec;
use navsim::{builtin, Env, EnvConfig, Map, Outcome, Vec2};
use serde::{Deserialize, Serialize};

use super::collect::sample_task;
use super::{episode_seed, CollectConfig, Driver};
use crate::error::{Error, Result};
use crate::expert::{run_episode, Expert};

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
    match run_episode(expert, env) {
        Ok(r) => {
            *steps += r.steps as u64;
            match r.outcome {
                Outcome::Arrived => eval.arrived += 1,
                Outcome::Collided => eval.collided += 1,
                _ => eval.timed_out += 1,
            }
            Ok(())
        }
        Err(Error::StartBlocked { .. } | Error::GoalBlocked { .. } | Error::Unreachable { .. } | Error::OutOfGrid { .. }) => {
            eval.infeasible += 1;
            Ok(())
        }
        Err(e) => Err(e),
    }
}

/// The expert on `tasks` random tasks of a built-in map (tasks drawn as in [`collect`](super::collect()), from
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

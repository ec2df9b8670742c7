//! Evaluation of a trained policy: episodes without learning, and their outcome rates.

use std::collections::HashMap;
use std::sync::Arc;

use navsim::rollout::drive_one;
use navsim::world::WorldSection;
use navsim::{Env, Outcome};
use ppo::PpoAgent;
use serde::{Deserialize, Serialize};

use crate::config::{env_config, load_map};
use crate::error::Result;
use crate::rollout::PolicyController;
use planners::grid::{GridConfig, OccupancyGrid};

/// The outcome of evaluation episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Map evaluated on.
    pub map: String,
    /// Episodes run.
    pub episodes: usize,
    /// Fraction that arrived.
    pub success_rate: f64,
    /// Fraction that collided.
    pub collision_rate: f64,
    /// Fraction that timed out.
    pub timeout_rate: f64,
    /// Fraction that collided with a moving obstacle (part of `collision_rate`; the rest hit the
    /// map's static geometry). Absent from evaluations written before it existed.
    #[serde(default)]
    pub mover_collision_rate: f64,
    /// Fraction the controller could not start (the expert's planner found no plan from the
    /// reset); their outcome is `Running`. Always 0 for a policy, and then not written.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub infeasible_rate: f64,
    /// Mean SPL (Anderson et al. 2018) over all episodes: ℓ / max(p, ℓ) for an arrival, 0
    /// otherwise, with ℓ the A* geodesic on the map's static obstacles from the episode's actual
    /// start ([`crate::rollout::shortest_path`]) and p the length driven. Absent from evaluations
    /// written before it existed.
    #[serde(default)]
    pub spl: Option<f64>,
    /// Episodes whose ℓ fell back to the straight line (no A* path from a noisy start): a lower
    /// bound on ℓ, so their SPL is if anything too low.
    #[serde(default, skip_serializing_if = "is_zero_count")]
    pub straight_line_references: usize,
    /// Mean steps of the successful episodes (NaN if none).
    pub mean_success_steps: f64,
    /// Whether actions were sampled (else the policy mean).
    pub stochastic: bool,
    /// Seed of the first episode.
    pub seed: u64,
    /// Per-episode outcomes.
    pub outcomes: Vec<Outcome>,
    /// Poses of each episode, for figures.
    #[serde(skip)]
    pub paths: Vec<Vec<navsim::Pose>>,
}

/// Runs `episodes` episodes of `agent` on `map` without learning, in the map's own world. Episode
/// i is reset with `seed + i` (random tasks, start-pose and laser noise, obstacle phase follow it);
/// with `stochastic`, actions are sampled from one ChaCha8 stream seeded with `seed` across all
/// episodes.
pub fn evaluate(agent: &PpoAgent, map_name_or_path: &str, episodes: usize, stochastic: bool, seed: u64) -> Result<Evaluation> {
    evaluate_in(agent, map_name_or_path, None, episodes, stochastic, seed)
}

/// The one evaluation of every trained policy and transfer (docs/PROTOCOL.md): `episodes`
/// episodes with sampled actions and `episodes` with the policy mean, over the same reset seeds
/// `seed..seed + episodes`. Returns `(stochastic, mean action)`.
pub fn evaluate_both(
    agent: &PpoAgent,
    map_name_or_path: &str,
    world: Option<&WorldSection>,
    episodes: usize,
    seed: u64,
) -> Result<(Evaluation, Evaluation)> {
    Ok((
        evaluate_in(agent, map_name_or_path, world, episodes, true, seed)?,
        evaluate_in(agent, map_name_or_path, world, episodes, false, seed)?,
    ))
}

/// [`evaluate`] in `world` instead of the map's own world profile (`None`: the map's).
pub fn evaluate_in(
    agent: &PpoAgent,
    map_name_or_path: &str,
    world: Option<&WorldSection>,
    episodes: usize,
    stochastic: bool,
    seed: u64,
) -> Result<Evaluation> {
    evaluate_on_maps(agent, std::slice::from_ref(&map_name_or_path.to_string()), world, episodes, stochastic, seed)
}

/// [`evaluate_in`] over several maps: episode i is reset with `seed + i` on the map that seed
/// draws from the pool, as in training ([`crate::train::pool_index`]; a run trained on a map pool
/// is evaluated on its pool). The result's `map` is the map's name, or "N maps".
pub fn evaluate_on_maps(
    agent: &PpoAgent,
    maps: &[String],
    world: Option<&WorldSection>,
    episodes: usize,
    stochastic: bool,
    seed: u64,
) -> Result<Evaluation> {
    evaluate_on_maps_with(agent, maps, world, episodes, stochastic, seed, &mut ReferencePaths::default())
}

/// [`evaluate_on_maps`] with the SPL references of earlier evaluations on the same resets: a run
/// evaluates its final policy in both modes and the policy of every mark on the same resets, and
/// A* from each start then runs once instead of at every evaluation. The result is the same.
pub fn evaluate_on_maps_with(
    agent: &PpoAgent,
    maps: &[String],
    world: Option<&WorldSection>,
    episodes: usize,
    stochastic: bool,
    seed: u64,
    references: &mut ReferencePaths,
) -> Result<Evaluation> {
    let maps = load_maps(maps)?;
    // the policy's own observation options (its checkpoint records them)
    let observation = crate::rollout::observation_of(agent, maps[0].origin())?;
    let config = env_config(&maps[0], world).with_observation(observation);
    let mut policy = if stochastic { PolicyController::sampled(agent, &config, seed)? } else { PolicyController::mean(agent, &config)? };
    let evaluation =
        evaluate_episodes(&maps, world, observation, episodes, seed, references, |env, _| Ok(Some(drive_one(env, &mut policy)?)))?;
    Ok(Evaluation { stochastic, ..evaluation })
}

/// The A* + DWA expert on the resets an evaluation of the same `maps`, `world`, `episodes` and
/// `seed` uses ([`evaluate_on_maps`]): the expert's figure beside a policy's, episode by episode.
/// An episode whose planner cannot start counts in `infeasible_rate`.
pub fn evaluate_expert_on_maps(maps: &[String], world: Option<&WorldSection>, episodes: usize, seed: u64) -> Result<Evaluation> {
    let maps = load_maps(maps)?;
    let mut experts: Vec<Option<planners::Expert>> = (0..maps.len()).map(|_| None).collect();
    let observation = navsim::ObservationConfig::default();
    evaluate_episodes(&maps, world, observation, episodes, seed, &mut ReferencePaths::default(), |env, map_index| {
        // one expert per map: its grid is inflated once
        let expert = match &mut experts[map_index] {
            Some(expert) => expert,
            slot => slot.insert(crate::rollout::expert_for(&maps[map_index])?),
        };
        crate::rollout::expert_episode(env, expert)
    })
}

fn load_maps(maps: &[String]) -> Result<Vec<Arc<navsim::Map>>> {
    if maps.is_empty() {
        return Err(crate::error::Error::Config { file: "evaluation".into(), message: "no maps to evaluate on".into() });
    }
    maps.iter().map(|m| Ok(Arc::new(load_map(m)?))).collect()
}

/// The evaluation loop: episode i reset with `seed + i` on its pool map, driven by `drive` (given
/// the env and the map's index; `None`: the controller could not start), tallied with its SPL.
fn evaluate_episodes(
    maps: &[Arc<navsim::Map>],
    world: Option<&WorldSection>,
    observation: navsim::ObservationConfig,
    episodes: usize,
    seed: u64,
    references: &mut ReferencePaths,
    mut drive: impl FnMut(&mut Env, usize) -> Result<Option<navsim::rollout::EpisodeRecord>>,
) -> Result<Evaluation> {
    let first = &maps[0];
    let mut env = Env::new(first.clone(), env_config(first, world).with_observation(observation))?;
    references.keep_only(maps);
    let mut outcomes = Vec::with_capacity(episodes);
    let mut paths = Vec::with_capacity(episodes);
    let mut success_steps = Vec::new();
    let (mut mover_collisions, mut infeasible, mut straight, mut spl_sum) = (0usize, 0usize, 0usize, 0.0f64);
    for e in 0..episodes {
        let episode_seed = seed.wrapping_add(e as u64);
        let map_index = super::pool_index(episode_seed, maps.len());
        let map = &maps[map_index];
        if !Arc::ptr_eq(env.map(), map) {
            env = Env::new(map.clone(), env_config(map, world).with_observation(observation))?;
        }
        env.reset(Some(episode_seed))?;
        let (shortest, is_straight) = references.of(map_index, episode_seed, &env)?;
        straight += usize::from(is_straight);
        let Some(episode) = drive(&mut env, map_index)? else {
            infeasible += 1;
            outcomes.push(Outcome::Running);
            paths.push(Vec::new());
            continue;
        };
        if episode.arrived() {
            success_steps.push(episode.steps() as f64);
        }
        spl_sum += f64::from(crate::rollout::spl(episode.arrived(), shortest, episode.path_length()));
        mover_collisions += usize::from(episode.collided_with == Some(navsim::Obstacle::Mover));
        outcomes.push(episode.outcome);
        paths.push(episode.poses);
    }
    let share = |n: usize| n as f64 / episodes.max(1) as f64;
    let rate = |o: Outcome| share(outcomes.iter().filter(|&&x| x == o).count());
    Ok(Evaluation {
        map: if maps.len() == 1 { first.name().to_string() } else { format!("{} maps", maps.len()) },
        episodes,
        success_rate: rate(Outcome::Arrived),
        collision_rate: rate(Outcome::Collided),
        timeout_rate: rate(Outcome::TimedOut),
        mover_collision_rate: share(mover_collisions),
        infeasible_rate: share(infeasible),
        spl: Some(spl_sum / episodes.max(1) as f64),
        straight_line_references: straight,
        mean_success_steps: if success_steps.is_empty() {
            f64::NAN
        } else {
            success_steps.iter().sum::<f64>() / success_steps.len() as f64
        },
        stochastic: false,
        seed,
        outcomes,
        paths,
    })
}

/// The SPL references ℓ of evaluation episodes (A* on the map's static obstacles from each
/// episode's start, [`crate::rollout::shortest_path`]) and their maps' grids, kept across
/// evaluations on the same resets. An entry is used only for the same map (compared whole) and the
/// very same start and goal, so a reference is never one of another episode.
#[derive(Default)]
pub struct ReferencePaths {
    maps: Vec<Arc<navsim::Map>>,
    /// ℓ's grid per map, inflated once (the oracle's and the expert's default grid).
    grids: Vec<Option<OccupancyGrid>>,
    /// (map index, reset seed) → the episode's reference.
    entries: HashMap<(usize, u64), Reference>,
}

/// One episode's SPL reference.
#[derive(Clone, Copy)]
struct Reference {
    /// Start and goal, bit for bit: the entry is used only for the very same ones.
    start_goal: [u32; 4],
    /// ℓ, and whether it is the straight line (A* found no path).
    length: (f32, bool),
}

impl ReferencePaths {
    /// Forgets everything unless it is for exactly these maps, in this order.
    fn keep_only(&mut self, maps: &[Arc<navsim::Map>]) {
        let same = self.maps.len() == maps.len() && self.maps.iter().zip(maps).all(|(a, b)| Arc::ptr_eq(a, b) || **a == **b);
        if !same {
            self.maps = maps.to_vec();
            self.grids = (0..maps.len()).map(|_| None).collect();
            self.entries.clear();
        }
    }

    /// ℓ of the episode `env` was just reset into (map `map_index`, seed `seed`).
    fn of(&mut self, map_index: usize, seed: u64, env: &Env) -> Result<(f32, bool)> {
        let (start, goal) = (env.pose().position(), env.goal());
        let key = [start.x.to_bits(), start.y.to_bits(), goal.x.to_bits(), goal.y.to_bits()];
        if let Some(entry) = self.entries.get(&(map_index, seed)) {
            if entry.start_goal == key {
                return Ok(entry.length);
            }
        }
        let grid = match &mut self.grids[map_index] {
            Some(grid) => grid,
            slot => slot.insert(OccupancyGrid::from_map(&self.maps[map_index], &GridConfig::default())?),
        };
        let length = crate::rollout::shortest_path(grid, env);
        self.entries.insert((map_index, seed), Reference { start_goal: key, length });
        Ok(length)
    }
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_zero_count(x: &usize) -> bool {
    *x == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_expert_on_the_dynamic_map_counts_its_mover_collisions_and_its_spl() {
        let maps = ["dynamic_map_v2".to_string()];
        let e = evaluate_expert_on_maps(&maps, None, 12, 10_000).unwrap();
        assert_eq!((e.episodes, e.outcomes.len()), (12, 12));
        assert!(e.success_rate >= 0.7, "the expert arrives in most episodes: {e:?}");
        // Every collision here is with the mover (the expert plans round the static geometry).
        assert!(e.mover_collision_rate <= e.collision_rate + 1e-12, "{e:?}");
        let spl = e.spl.unwrap();
        assert!(spl > 0.5 && spl <= e.success_rate + 1e-9, "SPL {spl} is at most the success rate {}", e.success_rate);
        // The same resets give the same episodes.
        assert_eq!(evaluate_expert_on_maps(&maps, None, 12, 10_000).unwrap(), e);
    }

    #[test]
    fn references_kept_across_evaluations_give_the_same_evaluation() {
        let maps = ["t_map_2_v2".to_string()];
        let config = env_config(&load_map(&maps[0]).unwrap(), None);
        let (obs_len, space) = (crate::rollout::inputs::policy_input_len(&config), crate::train::action_space(&config).unwrap());
        let agent = PpoAgent::new(obs_len, space, ppo::PpoConfig::default()).unwrap();
        // Debug text: `mean_success_steps` is NaN when nothing arrives, and NaN ≠ NaN.
        let same = |a: &Evaluation, b: &Evaluation| assert_eq!(format!("{a:?}"), format!("{b:?}"));
        let mut refs = ReferencePaths::default();
        for stochastic in [false, true] {
            let alone = evaluate_on_maps(&agent, &maps, None, 5, stochastic, 40).unwrap();
            same(&evaluate_on_maps_with(&agent, &maps, None, 5, stochastic, 40, &mut refs).unwrap(), &alone);
        }
        assert_eq!(refs.entries.len(), 5, "the second evaluation planned no start again");
        let gazebo = Some(WorldSection { preset: navsim::world::WorldPreset::Gazebo, ..WorldSection::default() });
        let mut env = Env::new(refs.maps[0].clone(), env_config(&refs.maps[0], gazebo.as_ref())).unwrap();
        let grid = OccupancyGrid::from_map(&refs.maps[0], &GridConfig::default()).unwrap();
        for seed in 40..45 {
            // Gazebo moves the start of the same seed: looked up, the entry does not match, and A* runs.
            env.reset(Some(seed)).unwrap();
            assert_eq!(refs.of(0, seed, &env).unwrap(), crate::rollout::shortest_path(&grid, &env));
        }
        // Another map is planned afresh.
        let other = ["t_map_1_v2".to_string()];
        same(
            &evaluate_on_maps_with(&agent, &other, None, 5, false, 40, &mut refs).unwrap(),
            &evaluate_on_maps(&agent, &other, None, 5, false, 40).unwrap(),
        );
        assert_eq!(refs.maps[0].name(), "t_map_1_v2");
    }

    #[test]
    fn on_a_static_map_no_collision_is_with_a_mover() {
        let e = evaluate_expert_on_maps(&["t_map_1_v2".to_string()], None, 6, 3).unwrap();
        assert_eq!(e.mover_collision_rate, 0.0);
        assert!(e.spl.unwrap() > 0.0 && e.straight_line_references == 0, "{e:?}");
        assert!(evaluate_expert_on_maps(&[], None, 6, 3).unwrap_err().to_string().contains("no maps"));
    }
}

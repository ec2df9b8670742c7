//! Evaluation of a trained policy: episodes without learning, and their outcome rates.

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
    let maps = load_maps(maps)?;
    // the policy's own observation options (its checkpoint records them)
    let observation = crate::rollout::observation_of(agent, maps[0].origin())?;
    let config = env_config(&maps[0], world).with_observation(observation);
    let mut policy = if stochastic { PolicyController::sampled(agent, &config, seed)? } else { PolicyController::mean(agent, &config)? };
    let evaluation = evaluate_episodes(&maps, world, observation, episodes, seed, |env, _| Ok(Some(drive_one(env, &mut policy)?)))?;
    Ok(Evaluation { stochastic, ..evaluation })
}

/// The A* + DWA expert on the resets an evaluation of the same `maps`, `world`, `episodes` and
/// `seed` uses ([`evaluate_on_maps`]): the expert's figure beside a policy's, episode by episode.
/// An episode whose planner cannot start counts in `infeasible_rate`.
pub fn evaluate_expert_on_maps(maps: &[String], world: Option<&WorldSection>, episodes: usize, seed: u64) -> Result<Evaluation> {
    let maps = load_maps(maps)?;
    let mut experts: Vec<Option<planners::Expert>> = (0..maps.len()).map(|_| None).collect();
    let observation = navsim::ObservationConfig::default();
    evaluate_episodes(&maps, world, observation, episodes, seed, |env, map_index| {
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
    mut drive: impl FnMut(&mut Env, usize) -> Result<Option<navsim::rollout::EpisodeRecord>>,
) -> Result<Evaluation> {
    let first = &maps[0];
    let mut env = Env::new(first.clone(), env_config(first, world).with_observation(observation))?;
    // ℓ's grid per map, inflated once (the oracle's and the expert's default grid)
    let mut grids: Vec<Option<OccupancyGrid>> = (0..maps.len()).map(|_| None).collect();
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
        let grid = match &mut grids[map_index] {
            Some(grid) => grid,
            slot => slot.insert(OccupancyGrid::from_map(map, &GridConfig::default())?),
        };
        let (shortest, is_straight) = crate::rollout::shortest_path(grid, &env);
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
    fn on_a_static_map_no_collision_is_with_a_mover() {
        let e = evaluate_expert_on_maps(&["t_map_1_v2".to_string()], None, 6, 3).unwrap();
        assert_eq!(e.mover_collision_rate, 0.0);
        assert!(e.spl.unwrap() > 0.0 && e.straight_line_references == 0, "{e:?}");
        assert!(evaluate_expert_on_maps(&[], None, 6, 3).unwrap_err().to_string().contains("no maps"));
    }
}

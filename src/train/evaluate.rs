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
    let maps: Vec<Arc<navsim::Map>> = maps.iter().map(|m| Ok(Arc::new(load_map(m)?))).collect::<Result<_>>()?;
    let first =
        maps.first().ok_or_else(|| crate::error::Error::Config { file: "evaluation".into(), message: "no maps to evaluate on".into() })?;
    // the policy's own observation options (its checkpoint records them)
    let observation = crate::rollout::observation_of(agent, first.origin())?;
    let config = env_config(first, world).with_observation(observation);
    let mut env = Env::new(first.clone(), config.clone())?;
    let mut policy = if stochastic { PolicyController::sampled(agent, &config, seed)? } else { PolicyController::mean(agent, &config)? };
    let mut outcomes = Vec::with_capacity(episodes);
    let mut paths = Vec::with_capacity(episodes);
    let mut success_steps = Vec::new();
    let mut mover_collisions = 0usize;
    for e in 0..episodes {
        let episode_seed = seed.wrapping_add(e as u64);
        let map = &maps[super::pool_index(episode_seed, maps.len())];
        if !Arc::ptr_eq(env.map(), map) {
            env = Env::new(map.clone(), env_config(map, world).with_observation(observation))?;
        }
        env.reset(Some(episode_seed))?;
        let episode = drive_one(&mut env, &mut policy)?;
        if episode.arrived() {
            success_steps.push(episode.steps() as f64);
        }
        mover_collisions += usize::from(episode.collided_with == Some(navsim::Obstacle::Mover));
        outcomes.push(episode.outcome);
        paths.push(episode.poses);
    }
    let rate = |o: Outcome| outcomes.iter().filter(|&&x| x == o).count() as f64 / episodes.max(1) as f64;
    Ok(Evaluation {
        map: if maps.len() == 1 { first.name().to_string() } else { format!("{} maps", maps.len()) },
        episodes,
        success_rate: rate(Outcome::Arrived),
        collision_rate: rate(Outcome::Collided),
        timeout_rate: rate(Outcome::TimedOut),
        mover_collision_rate: mover_collisions as f64 / episodes.max(1) as f64,
        mean_success_steps: if success_steps.is_empty() {
            f64::NAN
        } else {
            success_steps.iter().sum::<f64>() / success_steps.len() as f64
        },
        stochastic,
        seed,
        outcomes,
        paths,
    })
}

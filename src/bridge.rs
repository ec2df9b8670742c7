//! Conversions between the Pre-data set, the simulator and the potential networks' inputs.

use std::sync::Arc;

use mnreward::{Dataset, Trajectory};
use navsim::{Env, EnvConfig, Outcome};
use planners::{Agent, Expert, ExpertConfig};

use crate::dataset::PreDataset;
use crate::error::{Error, Result};
use crate::experiment::load_map;
use crate::trainer::mn_trajectory;

/// The Pre-data set as the matching network's trajectories: every observation `s_0 … s_T`,
/// the final one included, exactly as the trainer adds the agent's own episodes to L′.
pub fn to_mn_dataset(data: &PreDataset) -> Dataset {
    let trajectories = data
        .trajectories
        .iter()
        .map(|t| {
            let (scans, extras, len) = t.features(true);
            Trajectory { scans, extras, len, success: t.success(), map: t.meta.map.clone() }
        })
        .collect();
    Dataset::new(trajectories)
}

/// Up to `count` successful A* + DWA expert episodes on a map (reset seeds `seed`, `seed + 1`, …;
/// at most `20 × count` attempts), as labelled trajectories: the "positive samples provided
/// manually" that the paper gives CAML on a new map.
pub fn expert_demonstrations(map: &str, count: usize, seed: u64) -> Result<Vec<Trajectory>> {
    if count == 0 {
        return Ok(Vec::new());
    }
    let map = Arc::new(load_map(map)?);
    let config = EnvConfig::for_map(&map);
    let beams = config.laser.beams;
    let mut env = Env::new(map.clone(), config)?;
    let mut expert = Expert::for_map(&map, ExpertConfig::default())?;
    let mut out = Vec::with_capacity(count);
    for attempt in 0..(20 * count as u64) {
        let mut flats = vec![env.reset(Some(seed.wrapping_add(attempt)))?.to_flat()];
        expert.begin(&env)?;
        let outcome = loop {
            let step = env.step(expert.act(&env)?)?;
            flats.push(step.observation.to_flat());
            if step.outcome != Outcome::Running {
                break step.outcome;
            }
        };
        if outcome == Outcome::Arrived {
            out.push(mn_trajectory(&flats, beams, true, map.name()));
            if out.len() == count {
                return Ok(out);
            }
        }
    }
    Err(Error::Config {
        file: map.origin().to_string(),
        message: format!("the expert succeeded only {} times in {} attempts; {count} demonstrations were asked for", out.len(), 20 * count),
    })
}

/// φ along a trajectory, state by state, from a fresh episode of env 0 of `potential` (which must
/// score one env): the potential curve of Figs. 6, 9 and 13.
pub fn phi_along(potential: &mut dyn mnreward::OnlinePotential, trajectory: &Trajectory) -> Result<Vec<f32>> {
    let beams = trajectory.scans.len() / trajectory.len.max(1);
    let extra = trajectory.extras.len() / trajectory.len.max(1);
    potential.reset_env(0)?;
    let mut out = Vec::with_capacity(trajectory.len);
    for t in 0..trajectory.len {
        let phi = potential.step(&trajectory.scans[t * beams..(t + 1) * beams], &trajectory.extras[t * extra..(t + 1) * extra])?;
        out.push(phi[0]);
    }
    Ok(out)
}

/// One recorded episode: flat observations `s_0 … s_T`, poses, and how it ended.
#[derive(Debug, Clone)]
pub struct RecordedEpisode {
    /// Flat navsim observations, the first and last included.
    pub flats: Vec<Vec<f32>>,
    /// Poses, start included.
    pub poses: Vec<navsim::Pose>,
    /// The outcome.
    pub outcome: Outcome,
    /// The map's name.
    pub map: String,
}

impl RecordedEpisode {
    /// As a labelled trajectory for the potential networks.
    pub fn trajectory(&self, beams: usize) -> Trajectory {
        mn_trajectory(&self.flats, beams, self.outcome == Outcome::Arrived, &self.map)
    }
}

/// Drives one episode on `map` (reset with `seed`) with any controller of the env state.
pub fn record_episode(map: &str, seed: u64, mut controller: impl FnMut(&Env, &[f32]) -> Result<navsim::Action>) -> Result<RecordedEpisode> {
    let map = Arc::new(load_map(map)?);
    let mut env = Env::new(map.clone(), EnvConfig::for_map(&map))?;
    let mut flats = vec![env.reset(Some(seed))?.to_flat()];
    let mut poses = vec![env.pose()];
    let outcome = loop {
        let action = controller(&env, flats.last().unwrap())?;
        let step = env.step(action)?;
        flats.push(step.observation.to_flat());
        poses.push(step.info.pose);
        if step.outcome != Outcome::Running {
            break step.outcome;
        }
    };
    Ok(RecordedEpisode { flats, poses, outcome, map: map.name().to_string() })
}

/// The A* + DWA expert as a [`record_episode`] controller for `map`.
pub fn expert_controller(map: &str) -> Result<impl FnMut(&Env, &[f32]) -> Result<navsim::Action>> {
    let map = load_map(map)?;
    let mut expert = Expert::for_map(&map, ExpertConfig::default())?;
    let mut started = false;
    Ok(move |env: &Env, _flat: &[f32]| {
        if !started || env.steps() == 0 {
            expert.begin(env)?;
            started = true;
        }
        Ok(expert.act(env)?)
    })
}

/// A controller that turns toward the goal and drives at full speed: on maps whose straight line
/// is blocked it collides, which makes the "colliding path" of Fig. 6.
pub fn straight_to_goal(_env: &Env, flat: &[f32]) -> Result<navsim::Action> {
    let bearing = flat[flat.len() - 3];
    Ok(navsim::Action::new(0.8, (2.0 * bearing).clamp(-0.5, 0.5)))
}

/// The trained policy as a [`record_episode`] controller (policy mean, or sampled with `rng`).
pub fn policy_controller<'a>(
    agent: &'a ppo::PpoAgent,
    config: &'a EnvConfig,
    mut rng: Option<rand_chacha::ChaCha8Rng>,
) -> impl FnMut(&Env, &[f32]) -> Result<navsim::Action> + 'a {
    let mut input = vec![0.0; crate::features::policy_input_len(config)];
    move |_env: &Env, flat: &[f32]| {
        crate::features::policy_input(flat, config, &mut input);
        let a = match rng.as_mut() {
            Some(r) => agent.act(&input, r)?.actions,
            None => agent.act_deterministic(&input)?,
        };
        Ok(navsim::Action::new(a[0], a[1]))
    }
}

/// One episode of a policy, frame by frame, for replays: the frames (start included), the outcome
/// and the map. Deterministic (policy mean) unless `stochastic`, in which case actions are drawn
/// from a ChaCha8 stream seeded with `seed`; the episode is reset with `seed`.
pub fn replay_episode(
    agent: &ppo::PpoAgent,
    map: &str,
    seed: u64,
    stochastic: bool,
) -> Result<(Vec<navsim::render::Frame>, Outcome, navsim::Map)> {
    use rand::SeedableRng;
    let map = Arc::new(load_map(map)?);
    let config = EnvConfig::for_map(&map);
    if agent.dims().obs_dim != crate::features::policy_input_len(&config) {
        return Err(Error::Config {
            file: map.origin().to_string(),
            message: format!(
                "the policy takes {} inputs, this map's observation has {}",
                agent.dims().obs_dim,
                crate::features::policy_input_len(&config)
            ),
        });
    }
    let mut env = Env::new(map.clone(), config.clone())?;
    let mut flat = env.reset(Some(seed))?.to_flat();
    let mut frames =
        vec![navsim::render::Frame { pose: env.pose(), scan: env.scan().to_vec(), time: 0.0, obstacle_clock: env.obstacle_clock() }];
    let mut controller = policy_controller(agent, &config, stochastic.then(|| rand_chacha::ChaCha8Rng::seed_from_u64(seed)));
    let outcome = loop {
        let action = controller(&env, &flat)?;
        let step = env.step(action)?;
        flat = step.observation.to_flat();
        frames.push(navsim::render::Frame {
            pose: step.info.pose,
            scan: step.observation.scan.clone(),
            time: step.info.time,
            obstacle_clock: env.obstacle_clock(),
        });
        if step.outcome != Outcome::Running {
            break step.outcome;
        }
    };
    Ok((frames, outcome, (*map).clone()))
}

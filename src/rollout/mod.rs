//! Episodes on navsim maps: the controllers the experiments drive with (the PPO policy, the A* +
//! DWA expert, a straight-to-goal script), what each learner sees of an observation
//! ([`inputs`]), and the episodes that figures, replays and CAML's demonstrations need.
//!
//! Every episode runs through navsim's one driver, [`navsim::rollout::drive`]; training adds its
//! learning controller on top of it in [`crate::train`].

pub mod inputs;

use std::sync::Arc;

use mnreward::Trajectory;
use navsim::rollout::{drive_agent, drive_one, Agent, Controller, EpisodeRecord};
use navsim::{Action, Env, EnvConfig, Map};
use planners::{Expert, ExpertConfig};
use ppo::PpoAgent;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use crate::config::PolicyInput;
pub use inputs::{env_units_gain, mn_trajectory, policy_input, policy_input_len, to_mn_dataset};

use crate::config::load_map;
use crate::error::{Error, Result};

/// The trained policy as a controller of any number of envs: the policy mean, or actions sampled
/// from a ChaCha8 stream.
pub struct PolicyController<'a> {
    agent: &'a PpoAgent,
    config: &'a EnvConfig,
    rng: Option<ChaCha8Rng>,
    batch: Vec<f32>,
}

impl<'a> PolicyController<'a> {
    /// Takes the policy mean (deterministic).
    pub fn mean(agent: &'a PpoAgent, config: &'a EnvConfig) -> Result<PolicyController<'a>> {
        Self::new(agent, config, None)
    }

    /// Samples actions, drawing from `ChaCha8Rng::seed_from_u64(seed)`.
    pub fn sampled(agent: &'a PpoAgent, config: &'a EnvConfig, seed: u64) -> Result<PolicyController<'a>> {
        Self::new(agent, config, Some(ChaCha8Rng::seed_from_u64(seed)))
    }

    fn new(agent: &'a PpoAgent, config: &'a EnvConfig, rng: Option<ChaCha8Rng>) -> Result<PolicyController<'a>> {
        check_policy_fits(agent, config, "the environment")?;
        Ok(PolicyController { agent, config, rng, batch: Vec::new() })
    }
}

impl Controller for PolicyController<'_> {
    type Error = Error;

    fn act(&mut self, envs: &[Env], running: &[usize]) -> Result<Vec<Action>> {
        let width = policy_input_len(self.config);
        self.batch.resize(running.len() * width, 0.0);
        for (row, &i) in self.batch.chunks_exact_mut(width).zip(running) {
            inputs::env_policy_input(&envs[i], self.config, row);
        }
        let actions = match self.rng.as_mut() {
            Some(rng) => self.agent.act(&self.batch, rng)?.actions,
            None => self.agent.act_deterministic(&self.batch)?,
        };
        Ok(actions.chunks_exact(2).map(|a| Action::new(a[0], a[1])).collect())
    }
}

/// An error unless `agent` takes the observation of `config` (`what` names the map in it).
pub fn check_policy_fits(agent: &PpoAgent, config: &EnvConfig, what: &str) -> Result<()> {
    let trained_on = observation_of(agent, what)?;
    if trained_on != config.observation {
        return Err(Error::Config {
            file: what.to_string(),
            message: format!(
                "the policy was trained on the observation `{}`, this env's is `{}` (train.observation)",
                trained_on.describe(),
                config.observation.describe()
            ),
        });
    }
    let width = policy_input_len(config);
    if agent.dims().obs_dim != width {
        return Err(Error::Config {
            file: what.to_string(),
            message: format!("the policy takes {} inputs, this map's observation has {width}", agent.dims().obs_dim),
        });
    }
    Ok(())
}

/// The layout a policy records for observation options `observation` (its checkpoint keeps it,
/// [`PpoAgent::set_input_layout`]): none for the paper's, so that a paper policy's files are what
/// they were before the options existed.
pub fn input_layout(observation: &navsim::ObservationConfig) -> Option<String> {
    (!observation.is_paper()).then(|| ron::to_string(observation).expect("a plain struct serialises"))
}

/// The observation options `agent` was trained with (the paper's when it records none); `what`
/// names the policy in the error of an unreadable layout.
pub fn observation_of(agent: &PpoAgent, what: &str) -> Result<navsim::ObservationConfig> {
    match agent.input_layout() {
        None => Ok(navsim::ObservationConfig::default()),
        Some(text) => {
            let observation: navsim::ObservationConfig = ron::from_str(text).map_err(|e| Error::Config {
                file: what.to_string(),
                message: format!("field `input_layout` of the policy's agent.ron: {e}"),
            })?;
            observation.validate().map_err(|e| Error::Config { file: what.to_string(), message: format!("field `input_layout`: {e}") })?;
            Ok(observation)
        }
    }
}

/// How a navsim step ended, as the reward terms of `shaping` see it (`shaping` knows nothing of
/// the simulator).
pub fn step_outcome(o: navsim::Outcome) -> shaping::StepOutcome {
    match o {
        navsim::Outcome::Running => shaping::StepOutcome::Running,
        navsim::Outcome::Arrived => shaping::StepOutcome::Arrived,
        navsim::Outcome::Collided => shaping::StepOutcome::Collided,
        navsim::Outcome::TimedOut => shaping::StepOutcome::TimedOut,
    }
}

/// The A* + DWA expert of a map with the default config (its grid is inflated for the map's robot).
pub fn expert_for(map: &Map) -> Result<Expert> {
    Ok(Expert::for_map(map, ExpertConfig::default())?)
}

/// One expert episode on a reset env, or `None` when its planner cannot start (the start or goal
/// blocked on its grid, or no plan): such an episode counts as a failure, neither collision nor
/// time-out.
pub fn expert_episode(env: &mut Env, expert: &mut Expert) -> Result<Option<EpisodeRecord>> {
    match drive_agent(env, expert) {
        Ok(e) => Ok(Some(e)),
        Err(
            planners::Error::StartBlocked { .. }
            | planners::Error::GoalBlocked { .. }
            | planners::Error::Unreachable { .. }
            | planners::Error::OutOfGrid { .. },
        ) => Ok(None),
        Err(e) => Err(e.into()),
    }
}

/// ℓ of SPL (Anderson et al. 2018): the A* geodesic on `grid` (the map's static obstacles) from the
/// reset env's actual start, after the world's start-pose noise, to its goal. `true` when A* found
/// no path and ℓ fell back to the straight line: a lower bound, so SPL is if anything too low.
pub fn shortest_path(grid: &planners::grid::OccupancyGrid, env: &Env) -> (f32, bool) {
    let (start, goal) = (env.pose().position(), env.goal());
    match planners::astar::plan(grid, start, goal, &planners::astar::PlanConfig::default()) {
        Ok(path) => (path.length, false),
        Err(_) => (goal.distance(start), true),
    }
}

/// SPL of one episode: ℓ / max(p, ℓ) if it arrived, else 0, with p the length driven.
pub fn spl(arrived: bool, shortest: f32, driven: f32) -> f32 {
    if arrived {
        shortest / driven.max(shortest).max(f32::MIN_POSITIVE)
    } else {
        0.0
    }
}

/// Turns toward the goal and drives at full speed: on maps whose straight line is blocked it
/// collides, which makes the "colliding path" of Fig. 6.
pub struct StraightToGoal;

impl Agent for StraightToGoal {
    type Error = Error;
    fn act(&mut self, env: &Env) -> Result<Action> {
        let robot = &env.config().robot;
        let bearing = env.observation().goal_bearing;
        Ok(Action::new(robot.max_linear, (2.0 * bearing).clamp(-robot.max_angular, robot.max_angular)))
    }
}

/// A fresh env on `map` (a built-in name or a file) reset with `seed`.
pub fn reset_env(map: &str, seed: u64) -> Result<Env> {
    let map = Arc::new(load_map(map)?);
    let mut env = Env::new(map.clone(), EnvConfig::for_map(&map))?;
    env.reset(Some(seed))?;
    Ok(env)
}

/// One episode of `agent` on `map`, reset with `seed`.
pub fn agent_episode<A: Agent>(map: &str, seed: u64, agent: &mut A) -> Result<EpisodeRecord>
where
    Error: From<A::Error>,
{
    Ok(drive_agent(&mut reset_env(map, seed)?, agent)?)
}

/// One episode of the trained policy on `map`, reset with `seed`: the policy mean, or with
/// `stochastic` actions sampled from a ChaCha8 stream seeded with `seed`.
pub fn policy_episode(agent: &PpoAgent, map: &str, seed: u64, stochastic: bool) -> Result<EpisodeRecord> {
    policy_episode_in(agent, map, None, seed, stochastic)
}

/// [`policy_episode`] in `world` instead of the map's own world profile (`None`: the map's), as
/// an evaluation in that world resets it.
pub fn policy_episode_in(
    agent: &PpoAgent,
    map: &str,
    world: Option<&navsim::world::WorldSection>,
    seed: u64,
    stochastic: bool,
) -> Result<EpisodeRecord> {
    let loaded = Arc::new(load_map(map)?);
    // the policy's own observation options (its checkpoint records them)
    let config = crate::config::env_config(&loaded, world).with_observation(observation_of(agent, map)?);
    let mut env = Env::new(loaded, config.clone())?;
    env.reset(Some(seed))?;
    check_policy_fits(agent, &config, env.map().origin())?;
    let mut policy = if stochastic { PolicyController::sampled(agent, &config, seed)? } else { PolicyController::mean(agent, &config)? };
    drive_one(&mut env, &mut policy)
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
    let mut expert = expert_for(&map)?;
    let mut out = Vec::with_capacity(count);
    for attempt in 0..(20 * count as u64) {
        env.reset(Some(seed.wrapping_add(attempt)))?;
        let episode = drive_agent(&mut env, &mut expert)?;
        if episode.arrived() {
            out.push(mn_trajectory(&episode.observations, beams, true, map.name()));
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

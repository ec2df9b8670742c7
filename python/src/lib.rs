//! `mapless._native`: the Rust side of the Python package. navsim's env and a vector env that
//! steps in Rust (rayon) into numpy buffers it owns, the matching network as a potential, and the
//! shaping term. The Gymnasium classes are in `mapless/__init__.py`; every error here is a Python
//! `ValueError` carrying the Rust message.

use std::sync::Arc;

use mapless::train::{BoxedPotential, CostToGoPotential, GeodesicOracle, StateEpisode, StatePotential};
use mnreward::{EpisodePotential, MatchingNetwork, MnScorer, OnlinePotential, ScorerConfig};
use navsim::rollout::{drive_agent, Agent};
use navsim::{Action, Env, EnvConfig, Map, Outcome, Step, WorldConfig, WorldPreset};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rayon::prelude::*;
use shaping::{RewardConfig, RewardFunction, RewardKind, Shaper, Transition};

/// Largest vector env.
const MAX_ENVS: usize = 65_536;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The world preset a Python `world` argument names (`None`: the map's own).
fn world_preset(world: Option<&str>) -> PyResult<Option<WorldPreset>> {
    match world {
        None => Ok(None),
        Some("ideal") => Ok(Some(WorldPreset::Ideal)),
        Some("gazebo") => Ok(Some(WorldPreset::Gazebo)),
        Some(other) => Err(value_error(format!("world must be \"ideal\" or \"gazebo\", got {other:?}"))),
    }
}

/// The env config of `map` in `world` (`None`: the map's own), with optional beams and step limit.
fn env_config(map: &Map, world: Option<&str>, beams: Option<usize>, max_steps: Option<u32>) -> PyResult<EnvConfig> {
    let mut config = EnvConfig::for_map(map);
    if let Some(preset) = world_preset(world)? {
        config = config.with_world(WorldConfig::preset(preset));
    }
    if let Some(b) = beams {
        config = config.with_beams(b);
    }
    if let Some(s) = max_steps {
        config = config.with_max_steps(s);
    }
    config.validate().map_err(value_error)?;
    Ok(config)
}

fn load_map(map: &str) -> PyResult<Arc<Map>> {
    Ok(Arc::new(navsim::load_map(map).map_err(value_error)?))
}

/// The ER reward of the paper (arrival, collision and Euclidean progress terms).
fn er_reward() -> PyResult<RewardFunction> {
    RewardFunction::new(RewardConfig { kind: RewardKind::Er, ..RewardConfig::default() }, 0.96).map_err(value_error)
}

fn outcome_code(o: Outcome) -> u8 {
    match o {
        Outcome::Running => 0,
        Outcome::Arrived => 1,
        Outcome::Collided => 2,
        Outcome::TimedOut => 3,
    }
}

fn step_reward(reward: &RewardFunction, step: &Step) -> Result<f32, shaping::Error> {
    let outcome = mapless::rollout::step_outcome(step.outcome);
    Ok(reward.reward(&Transition::new(outcome, step.info.prev_goal_distance, step.info.goal_distance))?.total)
}

/// Observation bounds: scan in [0, range_max], goal distance in [0, the map's diagonal + 1 m],
/// bearing in [−π, π], the previous action in the robot's box.
fn observation_bounds(map: &Map, config: &EnvConfig) -> (Vec<f32>, Vec<f32>) {
    let beams = config.laser.beams;
    let (lo, hi) = map.bounds();
    let diagonal = lo.distance(hi) + 1.0;
    let pi = std::f32::consts::PI;
    let r = &config.robot;
    let mut low = vec![0.0; beams];
    let mut high = vec![config.laser.range_max; beams];
    low.extend([0.0, -pi, 0.0, -r.max_angular]);
    high.extend([diagonal, pi, r.max_linear, r.max_angular]);
    (low, high)
}

fn check_action(v: f32, w: f32) -> PyResult<Action> {
    if !(v.is_finite() && w.is_finite()) {
        return Err(value_error(format!("action ({v}, {w}) is not finite")));
    }
    Ok(Action::new(v, w))
}

/// One navsim env.
#[pyclass(module = "mapless._native")]
struct NativeEnv {
    env: Env,
    reward: RewardFunction,
    flat: Vec<f32>,
    poses: Vec<navsim::Pose>,
}

#[pymethods]
impl NativeEnv {
    #[new]
    #[pyo3(signature = (map, world=None, beams=None, max_steps=None))]
    fn new(map: &str, world: Option<&str>, beams: Option<usize>, max_steps: Option<u32>) -> PyResult<Self> {
        let map = load_map(map)?;
        let config = env_config(&map, world, beams, max_steps)?;
        let env = Env::new(map, config).map_err(value_error)?;
        let flat = vec![0.0; env.observation_len()];
        Ok(NativeEnv { env, reward: er_reward()?, flat, poses: Vec::new() })
    }

    /// Resets (with `seed`, or continuing the env's own random stream) and returns the observation.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.env.reset(seed).map_err(value_error)?;
        self.poses.clear();
        self.poses.push(self.env.pose());
        self.env.write_flat_observation(&mut self.flat);
        Ok(PyArray1::from_slice(py, &self.flat))
    }

    /// Steps with `(v, w)`: `(obs, reward, terminated, truncated, outcome code, d_t, d_{t−1})`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, u8, f32, f32)> {
        let a = action.as_slice().map_err(value_error)?;
        if a.len() != 2 {
            return Err(value_error(format!("action must have shape (2,) = (v, w), got {:?}", action.shape())));
        }
        let step = self.env.step(check_action(a[0], a[1])?).map_err(value_error)?;
        self.poses.push(step.info.pose);
        let reward = step_reward(&self.reward, &step).map_err(value_error)?;
        step.observation.write_flat(&mut self.flat);
        let obs = PyArray1::from_slice(py, &self.flat);
        Ok((
            obs,
            f64::from(reward),
            step.terminated,
            step.truncated,
            outcome_code(step.outcome),
            step.info.goal_distance,
            step.info.prev_goal_distance,
        ))
    }

    /// The map, the episode's path, the robot and its scan as an `(H, W, 3)` uint8 array.
    #[pyo3(signature = (width=480))]
    fn render<'py>(&self, py: Python<'py>, width: u32) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if !(160..=4096).contains(&width) {
            return Err(value_error(format!("render width must be in 160..=4096, got {width}")));
        }
        let map = self.env.map();
        let figure = navsim::render::MapFigure::new(map)
            .goal(self.env.goal())
            .trajectory(&self.poses, "path")
            .robot(self.env.pose())
            .scan(self.env.pose(), self.env.scan(), &self.env.config().laser)
            .movers_at(Some(self.env.obstacle_clock()))
            .width(width);
        let (w, h, pixels) = figure.to_rgb().map_err(value_error)?;
        let flat = PyArray1::from_vec(py, pixels);
        flat.reshape([h as usize, w as usize, 3]).map_err(value_error)
    }

    /// Lower observation bounds.
    fn observation_low<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, observation_bounds(self.env.map(), self.env.config()).0)
    }

    /// Upper observation bounds.
    fn observation_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, observation_bounds(self.env.map(), self.env.config()).1)
    }

    /// `[0, −max_angular]` and `[max_linear, max_angular]`.
    fn action_bounds(&self) -> ((f32, f32), (f32, f32)) {
        let r = &self.env.config().robot;
        ((0.0, -r.max_angular), (r.max_linear, r.max_angular))
    }

    /// Laser beams (the first `beams` observation entries).
    #[getter]
    fn beams(&self) -> usize {
        self.env.config().laser.beams
    }

    /// The map's name.
    #[getter]
    fn map_name(&self) -> String {
        self.env.map().name().to_string()
    }

    /// The robot's pose `(x, y, θ)`.
    #[getter]
    fn pose(&self) -> (f32, f32, f32) {
        let p = self.env.pose();
        (p.x, p.y, p.theta)
    }

    /// The goal `(x, y)`.
    #[getter]
    fn goal(&self) -> (f32, f32) {
        let g = self.env.goal();
        (g.x, g.y)
    }

    /// Steps so far in the episode.
    #[getter]
    fn steps(&self) -> u32 {
        self.env.steps()
    }
}

/// The potential a [`NativeVecEnv`] shapes its reward with, and each env's episode under it.
enum VecPotential {
    /// ER: no potential.
    None,
    /// ER+Oracle (the privileged geodesic potential) or ER+CostToGo (the learned one): the
    /// trainer's own state potentials (`mapless::train::state_potential`).
    State { potential: StatePotential, episodes: Vec<Option<StateEpisode>> },
    /// ER+MNR: the matching network, each env's episode scored by the snapshot it began with.
    Network(Box<NetworkPotential>),
}

/// The matching network of ER+MNR in a vector env: Algorithm 2 as the Rust trainer's step-based
/// rollouts run it (`mapless::train::steps`). Each env's episode is scored by the network's
/// snapshot from the moment the env's previous episode ended (or the first reset); with
/// fine-tuning, every finished episode joins L′ labelled by its arrival and every `update_every`
/// finished episodes the network learns from L′, in env order within a step.
struct NetworkPotential {
    /// In a mutex only so that the vector env is `Sync`, as a Python class must be; every use but
    /// `save` has the env mutably and does not lock.
    potential: std::sync::Mutex<BoxedPotential>,
    episodes: Vec<Option<EpisodePotential>>,
    /// The snapshot an env's next episode is scored by, taken when its last one ended.
    next: Vec<Option<EpisodePotential>>,
    /// `Some(update_every)` when the network is fine-tuned.
    update_every: Option<usize>,
    /// Every env's flat observations `s_0 … s_t` of its episode so far (fine-tuning only).
    observations: Vec<Vec<Vec<f32>>>,
    finished: usize,
    updates: usize,
}

impl VecPotential {
    /// Forgets every episode in flight (an explicit reset): the next ones are scored by the network
    /// as it is now.
    fn restart(&mut self) {
        if let VecPotential::Network(net) = self {
            net.next.iter_mut().for_each(|n| *n = None);
            net.observations.iter_mut().for_each(Vec::clear);
        }
    }

    /// φ(s_0) of env `i`'s new episode.
    fn begin(&mut self, i: usize, env: &Env, flat: &[f32]) -> Result<f32, String> {
        let err = |e: &dyn std::fmt::Display| e.to_string();
        match self {
            VecPotential::None => Ok(f32::NAN),
            VecPotential::State { potential, episodes } => {
                let episode = potential.begin(env).map_err(|e| err(&e))?;
                let phi = episode.phi(env).map_err(|e| err(&e))?;
                episodes[i] = Some(episode);
                Ok(phi)
            }
            VecPotential::Network(net) => {
                let potential = net.potential.get_mut().map_err(|e| err(&e))?;
                let mut episode = match net.next[i].take() {
                    Some(snapshot) => snapshot,
                    None => potential.begin_episode().map_err(|e| err(&e))?,
                };
                let beams = env.config().laser.beams;
                let phi = potential.step_episode(&mut episode, &flat[..beams], &flat[beams..beams + 2]).map_err(|e| err(&e))?;
                net.episodes[i] = Some(episode);
                if net.update_every.is_some() {
                    net.observations[i] = vec![flat.to_vec()];
                }
                Ok(phi)
            }
        }
    }

    /// φ(s_t) of env `i`'s episode after a step to `flat` (the robot at `position` on map
    /// `map`); when the episode ended (`arrived` or not), the episode joins L′ and the network may
    /// learn, as in Algorithm 2.
    fn step(
        &mut self,
        i: usize,
        flat: &[f32],
        beams: usize,
        position: navsim::Vec2,
        map: &str,
        ended: Option<bool>,
    ) -> Result<f32, String> {
        let err = |e: &dyn std::fmt::Display| e.to_string();
        match self {
            VecPotential::None => Ok(f32::NAN),
            VecPotential::State { episodes, .. } => {
                let episode = episodes[i].as_ref().ok_or("the state potential scored a step before its episode began")?;
                episode.phi_at(position, flat).map_err(|e| err(&e))
            }
            VecPotential::Network(net) => {
                let potential = net.potential.get_mut().map_err(|e| err(&e))?;
                let episode = net.episodes[i].as_mut().ok_or("the network scored a step before its episode began")?;
                let phi = potential.step_episode(episode, &flat[..beams], &flat[beams..beams + 2]).map_err(|e| err(&e))?;
                if let Some(update_every) = net.update_every {
                    net.observations[i].push(flat.to_vec());
                    if let Some(arrived) = ended {
                        let observations = std::mem::take(&mut net.observations[i]);
                        let trajectory = mapless::rollout::mn_trajectory(&observations, beams, arrived, map);
                        potential.add_trajectory(trajectory).map_err(|e| err(&e))?;
                        net.finished += 1;
                        if net.finished.is_multiple_of(update_every) {
                            potential.update().map_err(|e| err(&e))?;
                            net.updates += 1;
                        }
                    }
                }
                if ended.is_some() {
                    // The next episode is scored by the network as it is now, after this episode's
                    // update and before any later env's, as in the trainer.
                    net.next[i] = Some(potential.begin_episode().map_err(|e| err(&e))?);
                }
                Ok(phi)
            }
        }
    }
}

/// `num_envs` navsim envs stepped in Rust, with Gymnasium's next-step autoreset: the step after
/// an episode ended resets that env (its action is ignored, reward 0, both flags false). The
/// returned arrays are buffers this object owns and overwrites on every call (no per-step copy).
///
/// Over a pool of maps, episode `e` of the vector (env `i`'s `k`-th episode since the last seeded
/// reset is `e = i + k · num_envs`) is reset with `seed + e`, on the map the Rust trainer's pools
/// draw for that seed (`mapless::train::pool_index`). The reward is paid in the paper's units by
/// `shaping::RewardFunction`, with the potential of the chosen kind (ER, ER+Oracle, ER+MNR).
#[pyclass(module = "mapless._native")]
struct NativeVecEnv {
    envs: Vec<Env>,
    maps: Vec<Arc<Map>>,
    config: EnvConfig,
    reward: RewardFunction,
    potential: VecPotential,
    needs_reset: Vec<bool>,
    /// Episodes each env has started since the last reset (for the map pool's schedule).
    episodes: Vec<u64>,
    seed: u64,
    /// Each env's last step, for the reward pass.
    transitions: Vec<StepFacts>,
    /// Gymnasium's next-step autoreset, or SB3's same-step one (the trainer's), which resets an
    /// ended episode at once and keeps its last observation in `final_obs`.
    same_step: bool,
    final_obs: Py<PyArray2<f32>>,
    /// φ of each env's latest state (NaN under ER).
    phi_now: Vec<f32>,
    obs: Py<PyArray2<f32>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
    outcomes: Py<PyArray1<u8>>,
    goal_distance: Py<PyArray1<f32>>,
    map_index: Py<PyArray1<u32>>,
    phi: Py<PyArray1<f32>>,
    pool: Option<rayon::ThreadPool>,
}

/// Starts vector episode `e` of a map pool in `env`: reset with `seed + e`, on the map the Rust
/// trainer's pools give that seed (`mapless::train::pool_index`), rebuilding the env only when the
/// map changes. Returns the map's pool index.
fn pool_episode(env: &mut Env, maps: &[Arc<Map>], config: &EnvConfig, seed: u64, e: u64) -> Result<u32, String> {
    let episode_seed = seed.wrapping_add(e);
    let index = mapless::train::pool_index(episode_seed, maps.len());
    if !Arc::ptr_eq(env.map(), &maps[index]) {
        *env = Env::new(maps[index].clone(), config.clone()).map_err(|e| e.to_string())?;
    }
    env.reset(Some(episode_seed)).map_err(|e| e.to_string())?;
    Ok(index as u32)
}

/// What the reward pass needs of one env's step: taken before any same-step reset moves the env.
#[derive(Clone, Copy)]
struct StepFacts {
    outcome: Outcome,
    prev_goal_distance: f32,
    goal_distance: f32,
    /// The robot's position after the step (the oracle's φ).
    position: navsim::Vec2,
    /// The pool map the step ran on.
    map: usize,
}

/// What a vector env's step did to one env.
#[derive(Clone, Copy, PartialEq)]
enum Stepped {
    /// It stepped (and, same-step, an ended episode was reset at once).
    Step { reset_too: bool },
    /// Next-step autoreset: the step only started the next episode.
    Reset,
}

/// One env's slots in the output buffers.
struct Slot<'a> {
    env: &'a mut Env,
    needs_reset: &'a mut bool,
    episodes: &'a mut u64,
    obs: &'a mut [f32],
    final_obs: &'a mut [f32],
    transition: &'a mut StepFacts,
    terminated: &'a mut bool,
    truncated: &'a mut bool,
    outcome: &'a mut u8,
    goal_distance: &'a mut f32,
    map_index: &'a mut u32,
}

/// What every env's step shares: the map pool and its schedule, and the autoreset mode.
struct Schedule<'a> {
    maps: &'a [Arc<Map>],
    config: &'a EnvConfig,
    seed: u64,
    num_envs: u64,
    same_step: bool,
}

impl Slot<'_> {
    /// Starts env `i`'s next episode: on a pool, on the map and seed of its vector episode number.
    fn next_episode(&mut self, i: usize, schedule: &Schedule<'_>) -> Result<(), String> {
        if schedule.maps.len() == 1 {
            self.env.reset(None).map_err(|e| e.to_string())?;
        } else {
            *self.episodes += 1;
            let e = i as u64 + *self.episodes * schedule.num_envs;
            *self.map_index = pool_episode(self.env, schedule.maps, schedule.config, schedule.seed, e)?;
        }
        self.env.write_flat_observation(self.obs);
        *self.goal_distance = self.env.observation().goal_distance;
        Ok(())
    }

    /// Steps (or, next-step, after an ended episode, resets) env `i`.
    fn step(mut self, i: usize, action: Action, schedule: &Schedule<'_>) -> Result<Stepped, String> {
        if *self.needs_reset {
            self.next_episode(i, schedule)?;
            (*self.terminated, *self.truncated, *self.outcome) = (false, false, 0);
            *self.needs_reset = false;
            return Ok(Stepped::Reset);
        }
        let map = *self.map_index as usize;
        let step = self.env.step(action).map_err(|e| e.to_string())?;
        step.observation.write_flat(self.obs);
        *self.transition = StepFacts {
            outcome: step.outcome,
            prev_goal_distance: step.info.prev_goal_distance,
            goal_distance: step.info.goal_distance,
            position: step.info.pose.position(),
            map,
        };
        (*self.terminated, *self.truncated, *self.outcome) = (step.terminated, step.truncated, outcome_code(step.outcome));
        *self.goal_distance = step.info.goal_distance;
        let done = step.outcome.is_done();
        if done && schedule.same_step {
            self.final_obs.copy_from_slice(self.obs);
            self.next_episode(i, schedule)?;
            return Ok(Stepped::Step { reset_too: true });
        }
        *self.needs_reset = done;
        Ok(Stepped::Step { reset_too: false })
    }
}

/// The potential of reward kind `kind` for a vector env, from the trainer's own builders.
fn vec_potential(kind: RewardKind, num_envs: usize, network: &NetworkArgs, env: &navsim::EnvConfig) -> PyResult<VecPotential> {
    use mapless::config::{Rollout, RunSpec, TrainConfig};
    match kind {
        RewardKind::Er => Ok(VecPotential::None),
        RewardKind::ErOracle => Ok(VecPotential::State {
            potential: StatePotential::Oracle(GeodesicOracle::new(TrainConfig::default().oracle)),
            episodes: (0..num_envs).map(|_| None).collect(),
        }),
        RewardKind::ErCostToGo => {
            let checkpoint = network.cost_to_go.ok_or_else(|| value_error("reward \"ER+CostToGo\" needs cost_to_go_checkpoint"))?;
            Ok(VecPotential::State {
                potential: StatePotential::CostToGo(CostToGoPotential::load(std::path::Path::new(checkpoint), env).map_err(value_error)?),
                episodes: (0..num_envs).map(|_| None).collect(),
            })
        }
        RewardKind::ErMnr => {
            let checkpoint = network.checkpoint.ok_or_else(|| value_error("reward \"ER+MNR\" needs mn_checkpoint"))?;
            // The trainer's step-based settings: one scorer slot, every episode on a snapshot.
            let mut settings =
                TrainConfig { rollout: Rollout::Steps { num_envs, n_steps: 1 }, checkpoint_every: 0, ..TrainConfig::default() };
            settings.mn.checkpoint = checkpoint.into();
            settings.mn.support_seed = Some(network.support_seed);
            if let Some(n) = network.update_every {
                settings.mn.update_every = n;
            }
            settings.validate().map_err(value_error)?;
            let spec = RunSpec { map: String::new(), method: kind, seed: network.support_seed, dir: std::env::temp_dir() };
            let data = mapless::run::cache::load_mn_data(std::path::Path::new(network.pre_dataset)).map_err(value_error)?;
            let potential = mapless::train::build_potential(&spec, &settings, Some(&data))
                .map_err(value_error)?
                .ok_or_else(|| value_error("ER+MNR built no network"))?;
            Ok(VecPotential::Network(Box::new(NetworkPotential {
                potential: std::sync::Mutex::new(potential),
                episodes: (0..num_envs).map(|_| None).collect(),
                next: (0..num_envs).map(|_| None).collect(),
                update_every: network.fine_tune.then_some(settings.mn.update_every),
                observations: vec![Vec::new(); num_envs],
                finished: 0,
                updates: 0,
            })))
        }
        other => {
            Err(value_error(format!("reward must be \"ER\", \"ER+Oracle\", \"ER+CostToGo\" or \"ER+MNR\" in a vector env, got {other}")))
        }
    }
}

/// ER+MNR's network arguments of a vector env.
struct NetworkArgs<'a> {
    checkpoint: Option<&'a str>,
    /// ER+CostToGo's network.
    cost_to_go: Option<&'a str>,
    pre_dataset: &'a str,
    support_seed: u64,
    fine_tune: bool,
    update_every: Option<usize>,
}

#[pymethods]
impl NativeVecEnv {
    #[new]
    #[pyo3(signature = (maps, num_envs, world=None, beams=None, max_steps=None, threads=None, reward="ER", mn_checkpoint=None,
                        pre_dataset="data/pre_dataset", support_seed=0, fine_tune=false, update_every=None, gamma=0.96, same_step=false,
                        cost_to_go_checkpoint=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        maps: Vec<String>,
        num_envs: usize,
        world: Option<&str>,
        beams: Option<usize>,
        max_steps: Option<u32>,
        threads: Option<usize>,
        reward: &str,
        mn_checkpoint: Option<&str>,
        pre_dataset: &str,
        support_seed: u64,
        fine_tune: bool,
        update_every: Option<usize>,
        gamma: f32,
        same_step: bool,
        cost_to_go_checkpoint: Option<&str>,
    ) -> PyResult<Self> {
        if num_envs == 0 || num_envs > MAX_ENVS {
            return Err(value_error(format!("num_envs must be in 1..={MAX_ENVS}, got {num_envs}")));
        }
        if maps.is_empty() {
            return Err(value_error("maps: the pool must hold at least one map"));
        }
        let maps = maps.iter().map(|m| load_map(m)).collect::<PyResult<Vec<_>>>()?;
        // One robot, laser and world for the pool: the first map's, which every map must accept.
        let config = env_config(&maps[0], world, beams, max_steps)?;
        for m in &maps[1..] {
            Env::new(m.clone(), config.clone()).map_err(|e| value_error(format!("map {}: {e}", m.name())))?;
        }
        let first = Env::new(maps[0].clone(), config.clone()).map_err(value_error)?;
        let obs_len = first.observation_len();
        if threads == Some(0) {
            return Err(value_error("threads must be at least 1, got 0"));
        }
        let kind: RewardKind = reward.parse().map_err(value_error)?;
        if fine_tune && kind != RewardKind::ErMnr {
            return Err(value_error(format!("fine_tune needs reward \"ER+MNR\", got {kind}")));
        }
        if update_every == Some(0) {
            return Err(value_error("update_every must be at least 1, got 0"));
        }
        let network = NetworkArgs {
            checkpoint: mn_checkpoint,
            cost_to_go: cost_to_go_checkpoint,
            pre_dataset,
            support_seed,
            fine_tune,
            update_every,
        };
        let potential = vec_potential(kind, num_envs, &network, &config)?;
        let reward = RewardFunction::new(mapless::config::TrainConfig::default().reward.for_kind(kind), gamma).map_err(value_error)?;
        let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let pool =
            if threads > 1 { Some(rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(value_error)?) } else { None };
        let nan = vec![f32::NAN; num_envs];
        Ok(NativeVecEnv {
            envs: vec![first; num_envs],
            maps,
            config,
            reward,
            potential,
            needs_reset: vec![false; num_envs],
            episodes: vec![0; num_envs],
            seed: 0,
            transitions: vec![
                StepFacts {
                    outcome: Outcome::Running,
                    prev_goal_distance: 0.0,
                    goal_distance: 0.0,
                    position: navsim::Vec2::new(0.0, 0.0),
                    map: 0
                };
                num_envs
            ],
            same_step,
            final_obs: PyArray2::zeros(py, [num_envs, obs_len], false).unbind(),
            phi_now: nan.clone(),
            obs: PyArray2::zeros(py, [num_envs, obs_len], false).unbind(),
            rewards: PyArray1::zeros(py, num_envs, false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
            outcomes: PyArray1::zeros(py, num_envs, false).unbind(),
            goal_distance: PyArray1::zeros(py, num_envs, false).unbind(),
            map_index: PyArray1::zeros(py, num_envs, false).unbind(),
            phi: PyArray1::from_vec(py, nan).unbind(),
            pool,
        })
    }

    /// Resets every env (env `i` with `seed + i` when a seed is given, as Gymnasium's vector
    /// envs seed their sub-envs; on a pool, vector episode `i`) and returns the observation buffer.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let obs = self.obs.bind(py).clone();
        let map_index = self.map_index.bind(py).clone();
        let phi = self.phi.bind(py).clone();
        if let Some(s) = seed {
            self.seed = s;
        }
        self.potential.restart();
        {
            let mut view = obs.try_readwrite().map_err(value_error)?;
            let rows = view.as_slice_mut().map_err(value_error)?;
            let mut index = map_index.try_readwrite().map_err(value_error)?;
            let index = index.as_slice_mut().map_err(value_error)?;
            let width = rows.len() / self.envs.len();
            let n = self.envs.len() as u64;
            for (i, (env, row)) in self.envs.iter_mut().zip(rows.chunks_mut(width)).enumerate() {
                if self.maps.len() == 1 {
                    env.reset(seed.map(|s| s.wrapping_add(i as u64))).map_err(value_error)?;
                } else {
                    // A pool: a seed restarts the episode numbering, no seed goes on to each env's next episode.
                    self.episodes[i] = if seed.is_some() { 0 } else { self.episodes[i] + 1 };
                    let e = i as u64 + self.episodes[i] * n;
                    index[i] = pool_episode(env, &self.maps, &self.config, self.seed, e).map_err(value_error)?;
                }
                env.write_flat_observation(row);
                self.phi_now[i] = self.potential.begin(i, env, row).map_err(value_error)?;
            }
            phi.try_readwrite().map_err(value_error)?.as_slice_mut().map_err(value_error)?.copy_from_slice(&self.phi_now);
        }
        self.needs_reset.iter_mut().for_each(|r| *r = false);
        Ok(obs)
    }

    /// Steps every env with its row of `actions` (`(num_envs, 2)` float32):
    /// `(obs, rewards, terminated, truncated, outcome codes, d_t, pool map indices, φ, final obs)`,
    /// all owned buffers. φ is that of each env's latest state (after a same-step reset, of the new
    /// episode's first state); same-step, the final observation of an episode that ended is its
    /// row of `final obs`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<u8>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<u32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray2<f32>>,
    )> {
        let n = self.envs.len();
        if actions.shape() != [n, 2] {
            return Err(value_error(format!("actions must have shape ({n}, 2), got {:?}", actions.shape())));
        }
        let a = actions.as_slice().map_err(value_error)?;
        let actions: Vec<Action> = a.chunks_exact(2).map(|p| check_action(p[0], p[1])).collect::<PyResult<_>>()?;
        let (obs, rewards, terminated, truncated, outcomes, distance, map_index, phi, final_obs) = (
            self.obs.bind(py).clone(),
            self.rewards.bind(py).clone(),
            self.terminated.bind(py).clone(),
            self.truncated.bind(py).clone(),
            self.outcomes.bind(py).clone(),
            self.goal_distance.bind(py).clone(),
            self.map_index.bind(py).clone(),
            self.phi.bind(py).clone(),
            self.final_obs.bind(py).clone(),
        );
        {
            let mut o = obs.try_readwrite().map_err(value_error)?;
            let mut fo = final_obs.try_readwrite().map_err(value_error)?;
            let mut te = terminated.try_readwrite().map_err(value_error)?;
            let mut tr = truncated.try_readwrite().map_err(value_error)?;
            let mut oc = outcomes.try_readwrite().map_err(value_error)?;
            let mut d = distance.try_readwrite().map_err(value_error)?;
            let mut mi = map_index.try_readwrite().map_err(value_error)?;
            let obs_rows = o.as_slice_mut().map_err(value_error)?;
            let final_rows = fo.as_slice_mut().map_err(value_error)?;
            let width = obs_rows.len() / n;
            let slots: Vec<Slot<'_>> = self
                .envs
                .iter_mut()
                .zip(self.needs_reset.iter_mut().zip(self.episodes.iter_mut()))
                .zip(obs_rows.chunks_mut(width).zip(final_rows.chunks_mut(width)))
                .zip(self.transitions.iter_mut())
                .zip(te.as_slice_mut().map_err(value_error)?.iter_mut())
                .zip(tr.as_slice_mut().map_err(value_error)?.iter_mut())
                .zip(oc.as_slice_mut().map_err(value_error)?.iter_mut())
                .zip(d.as_slice_mut().map_err(value_error)?.iter_mut().zip(mi.as_slice_mut().map_err(value_error)?.iter_mut()))
                .map(
                    |(
                        ((((((env, (needs_reset, episodes)), (obs, final_obs)), transition), terminated), truncated), outcome),
                        (goal_distance, map_index),
                    )| {
                        Slot {
                            env,
                            needs_reset,
                            episodes,
                            obs,
                            final_obs,
                            transition,
                            terminated,
                            truncated,
                            outcome,
                            goal_distance,
                            map_index,
                        }
                    },
                )
                .collect();
            let schedule =
                Schedule { maps: &self.maps, config: &self.config, seed: self.seed, num_envs: n as u64, same_step: self.same_step };
            let pool = self.pool.as_ref();
            // The GIL is released while Rust steps: other Python threads may run.
            let stepped: Result<Vec<Stepped>, String> = py.detach(|| match pool {
                Some(pool) => pool.install(|| {
                    slots.into_par_iter().zip(actions.par_iter()).enumerate().map(|(i, (s, &a))| s.step(i, a, &schedule)).collect()
                }),
                None => slots.into_iter().zip(&actions).enumerate().map(|(i, (s, &a))| s.step(i, a, &schedule)).collect(),
            });
            let stepped = stepped.map_err(value_error)?;
            // The rewards and the potential, in env order: Algorithm 2's updates happen between
            // episodes in a fixed order, so the result does not depend on the thread count.
            let mut r = rewards.try_readwrite().map_err(value_error)?;
            let r = r.as_slice_mut().map_err(value_error)?;
            let beams = self.config.laser.beams;
            for (i, how) in stepped.into_iter().enumerate() {
                let row = &obs_rows[i * width..(i + 1) * width];
                let Stepped::Step { reset_too } = how else {
                    r[i] = 0.0;
                    self.phi_now[i] = self.potential.begin(i, &self.envs[i], row).map_err(value_error)?;
                    continue;
                };
                let facts = self.transitions[i];
                let last = if reset_too { &final_rows[i * width..(i + 1) * width] } else { row };
                let ended = facts.outcome.is_done().then_some(facts.outcome == Outcome::Arrived);
                let map = self.maps[facts.map].name();
                let phi_next = self.potential.step(i, last, beams, facts.position, map, ended).map_err(value_error)?;
                let mut transition =
                    Transition::new(mapless::rollout::step_outcome(facts.outcome), facts.prev_goal_distance, facts.goal_distance);
                if !matches!(self.potential, VecPotential::None) {
                    transition = transition.with_potential(self.phi_now[i], phi_next);
                }
                r[i] = f64::from(self.reward.reward(&transition).map_err(value_error)?.total);
                self.phi_now[i] = phi_next;
                if reset_too {
                    self.phi_now[i] = self.potential.begin(i, &self.envs[i], row).map_err(value_error)?;
                }
            }
            phi.try_readwrite().map_err(value_error)?.as_slice_mut().map_err(value_error)?.copy_from_slice(&self.phi_now);
        }
        Ok((obs, rewards, terminated, truncated, outcomes, distance, map_index, phi, final_obs))
    }

    /// Length of one observation row.
    #[getter]
    fn observation_len(&self) -> usize {
        self.envs[0].observation_len()
    }

    /// Each env's pool map index (a buffer, as `step` returns it).
    #[getter]
    fn map_index<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        self.map_index.bind(py).clone()
    }

    /// φ of each env's latest state (a buffer; NaN under ER).
    #[getter]
    fn phi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.phi.bind(py).clone()
    }

    /// The pool's map names, in pool order (`info["map"]` indexes them).
    #[getter]
    fn map_names(&self) -> Vec<String> {
        self.maps.iter().map(|m| m.name().to_string()).collect()
    }

    /// The potential network's updates so far (ER+MNR with fine-tuning; 0 otherwise).
    #[getter]
    fn potential_updates(&self) -> usize {
        match &self.potential {
            VecPotential::Network(net) => net.updates,
            _ => 0,
        }
    }

    /// Finished episodes that joined L′ so far (ER+MNR with fine-tuning; 0 otherwise).
    #[getter]
    fn potential_episodes(&self) -> usize {
        match &self.potential {
            VecPotential::Network(net) => net.finished,
            _ => 0,
        }
    }

    /// Saves the potential network's current weights (`mn.safetensors` and its `mn.ron`).
    fn save_potential(&self, path: &str) -> PyResult<()> {
        match &self.potential {
            VecPotential::Network(net) => net.potential.lock().map_err(value_error)?.save(std::path::Path::new(path)).map_err(value_error),
            _ => Err(value_error("only ER+MNR has a network to save")),
        }
    }
}

/// The pre-trained matching network as an online potential φ over `num_envs` envs (frozen: no
/// fine-tuning from Python).
#[pyclass(module = "mapless._native", unsendable)]
struct NativeMnPotential {
    scorer: MnScorer,
    num_envs: usize,
}

#[pymethods]
impl NativeMnPotential {
    #[new]
    #[pyo3(signature = (checkpoint, pre_dataset, num_envs=1, seed=0))]
    fn new(checkpoint: &str, pre_dataset: &str, num_envs: usize, seed: u64) -> PyResult<Self> {
        let model = MatchingNetwork::load(checkpoint).map_err(value_error)?;
        let data = mapless::run::cache::load_mn_data(std::path::Path::new(pre_dataset)).map_err(value_error)?;
        let scorer = MnScorer::new(model, data, num_envs, ScorerConfig { seed, ..ScorerConfig::default() }).map_err(value_error)?;
        Ok(NativeMnPotential { scorer, num_envs })
    }

    /// Starts a new episode in env `env`.
    fn reset_env(&mut self, env: usize) -> PyResult<()> {
        if env >= self.num_envs {
            return Err(value_error(format!("env {env} is out of range for {} envs", self.num_envs)));
        }
        self.scorer.reset_env(env).map_err(value_error)
    }

    /// φ of every env after feeding its current state: `scans` `(num_envs, beams)` in metres,
    /// `extras` `(num_envs, 2)` = goal distance (m) and bearing (rad).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        scans: PyReadonlyArray2<'py, f32>,
        extras: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (s, e) = (scans.as_slice().map_err(value_error)?, extras.as_slice().map_err(value_error)?);
        if scans.shape()[0] != self.num_envs || extras.shape() != [self.num_envs, 2] {
            return Err(value_error(format!(
                "scans must be ({}, beams) and extras ({}, 2), got {:?} and {:?}",
                self.num_envs,
                self.num_envs,
                scans.shape(),
                extras.shape()
            )));
        }
        if let Some(bad) = s.iter().chain(e).find(|x| !x.is_finite()) {
            return Err(value_error(format!("the potential's input holds {bad}, not a finite number")));
        }
        let phi = self.scorer.step(s, e).map_err(value_error)?;
        Ok(PyArray1::from_vec(py, phi))
    }

    /// Envs scored.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }
}

/// γ·φ(s′) − φ(s), with φ(s′) = 0 when the transition terminated (shaping::Shaper).
fn shaping_term_impl(phi_prev: f32, phi_next: f32, terminated: bool, gamma: f32) -> PyResult<f32> {
    Shaper::from_learner_discount(gamma).and_then(|s| s.term(phi_prev, phi_next, terminated)).map_err(value_error)
}

/// The shaping term of one transition, as the Rust trainer computes it.
#[pyfunction]
#[pyo3(signature = (phi_prev, phi_next, terminated, gamma=0.96))]
fn shaping_term(phi_prev: f32, phi_next: f32, terminated: bool, gamma: f32) -> PyResult<f32> {
    shaping_term_impl(phi_prev, phi_next, terminated, gamma)
}

/// The Rust trainer's rewards of `method` (ER+MNR by default; ER+Oracle and ER ignore the
/// checkpoint) along a fixed action sequence: a `mapless::train::Trainer` on `map` (in `world`),
/// the MN of `checkpoint` with its support set drawn with `seed`, `num_envs` envs at once
/// (`episodes_per_update`), each episode driven by `actions` (`(n, 2)`; `(0, 0)` once they run
/// out) through `Trainer::score_actions`, `batches` times over. The MN is frozen, unless
/// `update_every` is given: then each batch's episodes join L′ and the MN is fine-tuned as
/// Algorithm 2 does (`Trainer::score_actions_and_learn`). Returns `(reward_scale, [(episode seed,
/// learner rewards, φ(s_0..s_T))] per episode)`: each learner reward is the paper-unit reward
/// times `reward_scale`, and divided by it is what `MnShaping` over a `NavEnv` reset with that
/// episode seed must give (`tests/test_reward_paths.py`).
#[pyfunction]
#[pyo3(signature = (map, checkpoint, pre_dataset, actions, seed=0, world=None, num_envs=1, method="ER+MNR", batches=1, update_every=None,
                    cost_to_go_checkpoint=None))]
// Python keyword arguments, each with a default: a struct would only move them.
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
fn trainer_rewards(
    map: &str,
    checkpoint: &str,
    pre_dataset: &str,
    actions: PyReadonlyArray2<'_, f32>,
    seed: u64,
    world: Option<&str>,
    num_envs: usize,
    method: &str,
    batches: usize,
    update_every: Option<usize>,
    cost_to_go_checkpoint: Option<&str>,
) -> PyResult<(f32, Vec<(u64, Vec<f32>, Vec<f32>)>)> {
    use mapless::config::{RunSpec, TrainConfig};
    use navsim::world::WorldSection;
    if actions.shape()[1] != 2 {
        return Err(value_error(format!("actions must have shape (n, 2), got {:?}", actions.shape())));
    }
    let a = actions.as_slice().map_err(value_error)?;
    let script = a.chunks_exact(2).map(|p| check_action(p[0], p[1])).collect::<PyResult<Vec<Action>>>()?;
    let preset = world_preset(world)?;
    let mut settings = TrainConfig {
        episodes_per_update: num_envs,
        world: preset.map(|preset| WorldSection { preset, ..WorldSection::default() }),
        ..TrainConfig::default()
    };
    settings.mn.checkpoint = checkpoint.into();
    if let Some(path) = cost_to_go_checkpoint {
        settings.cost_to_go.checkpoint = path.into();
    }
    // Frozen unless `update_every` is given: then the batches learn, as Algorithm 2 does.
    settings.mn.update_every = update_every.unwrap_or(usize::MAX);
    let method: RewardKind = method.parse().map_err(value_error)?;
    let spec = RunSpec { map: map.to_string(), method, seed, dir: std::env::temp_dir() };
    let data = mapless::run::cache::load_mn_data(std::path::Path::new(pre_dataset)).map_err(value_error)?;
    let potential = mapless::train::build_potential(&spec, &settings, Some(&data)).map_err(value_error)?;
    let mut trainer = mapless::train::Trainer::new(&spec, &settings, potential).map_err(value_error)?;
    let mut episodes = Vec::new();
    for _ in 0..batches {
        episodes.extend(
            match update_every {
                Some(_) => trainer.score_actions_and_learn(&script),
                None => trainer.score_actions(&script),
            }
            .map_err(value_error)?,
        );
    }
    let per_env = episodes
        .into_iter()
        .map(|(episode_seed, records)| {
            let rewards = records.iter().map(|r| r.learner_reward).collect();
            let phis = records.first().map(|r| r.phi_prev).into_iter().chain(records.iter().map(|r| r.phi_next)).collect();
            (episode_seed, rewards, phis)
        })
        .collect();
    Ok((settings.reward_scale, per_env))
}

/// Replays actions in a plain Rust env through navsim's episode driver.
struct Replay {
    actions: Vec<Action>,
    next: usize,
}

impl Agent for Replay {
    type Error = navsim::Error;
    fn act(&mut self, _env: &Env) -> navsim::Result<Action> {
        let a = self.actions.get(self.next).copied().unwrap_or_default();
        self.next += 1;
        Ok(a)
    }
}

/// The observations `(T + 1, obs_len)` of an episode of `actions` `(T, 2)` from reset `seed`, run
/// by navsim's Rust driver alone: what the Python env must reproduce. The episode stops early if
/// it ends.
#[pyfunction]
#[pyo3(signature = (map, seed, actions, world=None, beams=None))]
fn rust_rollout<'py>(
    py: Python<'py>,
    map: &str,
    seed: u64,
    actions: PyReadonlyArray2<'py, f32>,
    world: Option<&str>,
    beams: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let map = load_map(map)?;
    let config = env_config(&map, world, beams, Some(actions.shape()[0].max(1) as u32))?;
    let mut env = Env::new(map, config).map_err(value_error)?;
    env.reset(Some(seed)).map_err(value_error)?;
    let a = actions.as_slice().map_err(value_error)?;
    let mut replay = Replay { actions: a.chunks_exact(2).map(|p| Action::new(p[0], p[1])).collect(), next: 0 };
    let episode = drive_agent(&mut env, &mut replay).map_err(value_error)?;
    PyArray2::from_vec2(py, &episode.observations).map_err(value_error)
}

/// A map's static geometry as navsim's laser sees it: segments `(N, 4)` = `ax, ay, bx, by` and
/// discs `(M, 3)` = `cx, cy, r` (for the pure-numpy reference env of the benchmark).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn map_geometry<'py>(py: Python<'py>, map: &str) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<f32>>)> {
    let map = load_map(map)?;
    let g = map.static_geometry();
    let s = &g.primitives.segments;
    let segments: Vec<Vec<f32>> = (0..s.ax.len()).map(|i| vec![s.ax[i], s.ay[i], s.bx[i], s.by[i]]).collect();
    let c = &g.primitives.circles;
    let circles: Vec<Vec<f32>> = (0..c.r.len()).map(|i| vec![c.cx[i], c.cy[i], c.r[i]]).collect();
    let to_array = |rows: Vec<Vec<f32>>, width: usize| -> PyResult<Bound<'py, PyArray2<f32>>> {
        if rows.is_empty() {
            Ok(PyArray2::zeros(py, [0, width], false))
        } else {
            PyArray2::from_vec2(py, &rows).map_err(value_error)
        }
    };
    Ok((to_array(segments, 4)?, to_array(circles, 3)?))
}

/// The pool map (an index into a pool of `pool` maps) of the episode reset with `seed`, as the Rust
/// trainer's map pools and `NavVectorEnv`'s choose it.
#[pyfunction]
fn pool_index(seed: u64, pool: usize) -> usize {
    mapless::train::pool_index(seed, pool)
}

/// The names of the built-in maps.
#[pyfunction]
fn builtin_maps() -> Vec<&'static str> {
    navsim::builtin::NAMES.to_vec()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativeVecEnv>()?;
    m.add_class::<NativeMnPotential>()?;
    m.add_function(wrap_pyfunction!(shaping_term, m)?)?;
    m.add_function(wrap_pyfunction!(rust_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(trainer_rewards, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_maps, m)?)?;
    m.add_function(wrap_pyfunction!(pool_index, m)?)?;
    m.add_function(wrap_pyfunction!(map_geometry, m)?)?;
    Ok(())
}

//! `mapless._native`: the Rust side of the Python package. navsim's env and a vector env that
//! steps in Rust (rayon) into numpy buffers it owns, the matching network as a potential, and the
//! shaping term. The Gymnasium classes are in `mapless/__init__.py`; every error here is a Python
//! `ValueError` carrying the Rust message.

use std::sync::Arc;

use mnreward::{MatchingNetwork, MnScorer, OnlinePotential, ScorerConfig};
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

/// `num_envs` navsim envs stepped in Rust, with Gymnasium's next-step autoreset: the step after
/// an episode ended resets that env (its action is ignored, reward 0, both flags false). The
/// returned arrays are buffers this object owns and overwrites on every call (no per-step copy).
#[pyclass(module = "mapless._native")]
struct NativeVecEnv {
    envs: Vec<Env>,
    reward: RewardFunction,
    needs_reset: Vec<bool>,
    obs: Py<PyArray2<f32>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
    outcomes: Py<PyArray1<u8>>,
    goal_distance: Py<PyArray1<f32>>,
    pool: Option<rayon::ThreadPool>,
}

/// One env's slots in the output buffers.
struct Slot<'a> {
    env: &'a mut Env,
    needs_reset: &'a mut bool,
    obs: &'a mut [f32],
    reward: &'a mut f64,
    terminated: &'a mut bool,
    truncated: &'a mut bool,
    outcome: &'a mut u8,
    goal_distance: &'a mut f32,
}

impl Slot<'_> {
    fn step(self, action: Action, reward: &RewardFunction) -> Result<(), String> {
        if *self.needs_reset {
            // Next-step autoreset: this step only starts the next episode.
            self.env.reset(None).map_err(|e| e.to_string())?;
            self.env.write_flat_observation(self.obs);
            (*self.reward, *self.terminated, *self.truncated, *self.outcome) = (0.0, false, false, 0);
            *self.goal_distance = self.env.observation().goal_distance;
            *self.needs_reset = false;
            return Ok(());
        }
        let step = self.env.step(action).map_err(|e| e.to_string())?;
        step.observation.write_flat(self.obs);
        *self.reward = f64::from(step_reward(reward, &step).map_err(|e| e.to_string())?);
        (*self.terminated, *self.truncated, *self.outcome) = (step.terminated, step.truncated, outcome_code(step.outcome));
        *self.goal_distance = step.info.goal_distance;
        *self.needs_reset = step.outcome.is_done();
        Ok(())
    }
}

#[pymethods]
impl NativeVecEnv {
    #[new]
    #[pyo3(signature = (map, num_envs, world=None, beams=None, max_steps=None, threads=None))]
    fn new(
        py: Python<'_>,
        map: &str,
        num_envs: usize,
        world: Option<&str>,
        beams: Option<usize>,
        max_steps: Option<u32>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        if num_envs == 0 || num_envs > MAX_ENVS {
            return Err(value_error(format!("num_envs must be in 1..={MAX_ENVS}, got {num_envs}")));
        }
        let map = load_map(map)?;
        let config = env_config(&map, world, beams, max_steps)?;
        let first = Env::new(map, config).map_err(value_error)?;
        let obs_len = first.observation_len();
        if threads == Some(0) {
            return Err(value_error("threads must be at least 1, got 0"));
        }
        let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let pool =
            if threads > 1 { Some(rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(value_error)?) } else { None };
        Ok(NativeVecEnv {
            envs: vec![first; num_envs],
            reward: er_reward()?,
            needs_reset: vec![false; num_envs],
            obs: PyArray2::zeros(py, [num_envs, obs_len], false).unbind(),
            rewards: PyArray1::zeros(py, num_envs, false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
            outcomes: PyArray1::zeros(py, num_envs, false).unbind(),
            goal_distance: PyArray1::zeros(py, num_envs, false).unbind(),
            pool,
        })
    }

    /// Resets every env (env `i` with `seed + i` when a seed is given, as Gymnasium's vector
    /// envs seed their sub-envs) and returns the observation buffer.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let obs = self.obs.bind(py).clone();
        {
            let mut view = obs.try_readwrite().map_err(value_error)?;
            let rows = view.as_slice_mut().map_err(value_error)?;
            let width = rows.len() / self.envs.len();
            for (i, (env, row)) in self.envs.iter_mut().zip(rows.chunks_mut(width)).enumerate() {
                env.reset(seed.map(|s| s.wrapping_add(i as u64))).map_err(value_error)?;
                env.write_flat_observation(row);
            }
        }
        self.needs_reset.iter_mut().for_each(|r| *r = false);
        Ok(obs)
    }

    /// Steps every env with its row of `actions` (`(num_envs, 2)` float32):
    /// `(obs, rewards, terminated, truncated, outcome codes, d_t)`, all owned buffers.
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
    )> {
        let n = self.envs.len();
        if actions.shape() != [n, 2] {
            return Err(value_error(format!("actions must have shape ({n}, 2), got {:?}", actions.shape())));
        }
        let a = actions.as_slice().map_err(value_error)?;
        let actions: Vec<Action> = a.chunks_exact(2).map(|p| check_action(p[0], p[1])).collect::<PyResult<_>>()?;
        let (obs, rewards, terminated, truncated, outcomes, distance) = (
            self.obs.bind(py).clone(),
            self.rewards.bind(py).clone(),
            self.terminated.bind(py).clone(),
            self.truncated.bind(py).clone(),
            self.outcomes.bind(py).clone(),
            self.goal_distance.bind(py).clone(),
        );
        {
            let mut o = obs.try_readwrite().map_err(value_error)?;
            let mut r = rewards.try_readwrite().map_err(value_error)?;
            let mut te = terminated.try_readwrite().map_err(value_error)?;
            let mut tr = truncated.try_readwrite().map_err(value_error)?;
            let mut oc = outcomes.try_readwrite().map_err(value_error)?;
            let mut d = distance.try_readwrite().map_err(value_error)?;
            let obs_rows = o.as_slice_mut().map_err(value_error)?;
            let width = obs_rows.len() / n;
            let slots: Vec<Slot<'_>> = self
                .envs
                .iter_mut()
                .zip(self.needs_reset.iter_mut())
                .zip(obs_rows.chunks_mut(width))
                .zip(r.as_slice_mut().map_err(value_error)?.iter_mut())
                .zip(te.as_slice_mut().map_err(value_error)?.iter_mut())
                .zip(tr.as_slice_mut().map_err(value_error)?.iter_mut())
                .zip(oc.as_slice_mut().map_err(value_error)?.iter_mut())
                .zip(d.as_slice_mut().map_err(value_error)?.iter_mut())
                .map(|(((((((env, needs_reset), obs), reward), terminated), truncated), outcome), goal_distance)| Slot {
                    env,
                    needs_reset,
                    obs,
                    reward,
                    terminated,
                    truncated,
                    outcome,
                    goal_distance,
                })
                .collect();
            let reward = &self.reward;
            let pool = self.pool.as_ref();
            // The GIL is released while Rust steps: other Python threads may run.
            let result: Result<(), String> = py.detach(|| match pool {
                Some(pool) => pool.install(|| slots.into_par_iter().zip(actions.par_iter()).try_for_each(|(s, &a)| s.step(a, reward))),
                None => slots.into_iter().zip(&actions).try_for_each(|(s, &a)| s.step(a, reward)),
            });
            result.map_err(value_error)?;
        }
        Ok((obs, rewards, terminated, truncated, outcomes, distance))
    }

    /// Length of one observation row.
    #[getter]
    fn observation_len(&self) -> usize {
        self.envs[0].observation_len()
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

/// The Rust trainer's ER+MNR rewards along a fixed action sequence: a `mapless::train::Trainer`
/// on `map` (in `world`) with the MN of `checkpoint` frozen and its support set drawn with
/// `seed`, one episode, driven by `actions` (`(n, 2)`; `(0, 0)` once they run out) through
/// `Trainer::score_actions`, in `num_envs` envs at once (`episodes_per_update`). Returns
/// `(reward_scale, [(episode seed, learner rewards, φ(s_0..s_T))] per env)`: each learner reward
/// is the paper-unit reward times `reward_scale`, and divided by it is what `MnShaping` over a
/// `NavEnv` reset with that episode seed must give (`tests/test_reward_paths.py`).
#[pyfunction]
#[pyo3(signature = (map, checkpoint, pre_dataset, actions, seed=0, world=None, num_envs=1))]
#[allow(clippy::type_complexity)]
fn trainer_rewards(
    map: &str,
    checkpoint: &str,
    pre_dataset: &str,
    actions: PyReadonlyArray2<'_, f32>,
    seed: u64,
    world: Option<&str>,
    num_envs: usize,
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
    // Frozen: no fine-tuning within the episode (there is none before its end anyway).
    settings.mn.update_every = usize::MAX;
    let spec = RunSpec { map: map.to_string(), method: RewardKind::ErMnr, seed, dir: std::env::temp_dir() };
    let data = mapless::run::cache::load_mn_data(std::path::Path::new(pre_dataset)).map_err(value_error)?;
    let potential = mapless::train::build_potential(&spec, &settings, Some(&data)).map_err(value_error)?;
    let mut trainer = mapless::train::Trainer::new(&spec, &settings, potential).map_err(value_error)?;
    let episodes = trainer.score_actions(&script).map_err(value_error)?;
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
    m.add_function(wrap_pyfunction!(map_geometry, m)?)?;
    Ok(())
}

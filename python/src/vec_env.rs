//! `NativeVecEnv`: many navsim envs stepped in Rust (rayon) into numpy buffers it owns, with
//! Gymnasium's next-step or SB3's same-step autoreset, over one map or a pool.

use std::sync::Arc;

use navsim::{Action, Env, EnvConfig, Map, Outcome};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use rayon::prelude::*;
use shaping::{RewardFunction, RewardKind, Transition};

use crate::common::{check_action, env_config, load_map, outcome_code, value_error, ObservationArg, MAX_ENVS};
use crate::potential::{vec_potential, NetworkArgs, VecPotential};

/// `num_envs` navsim envs stepped in Rust, with Gymnasium's next-step autoreset: the step after
/// an episode ended resets that env (its action is ignored, reward 0, both flags false). The
/// returned arrays are buffers this object owns and overwrites on every call (no per-step copy).
///
/// Over a pool of maps, episode `e` of the vector (env `i`'s `k`-th episode since the last seeded
/// reset is `e = i + k · num_envs`) is reset with `seed + e`, on the map the Rust trainer's pools
/// draw for that seed (`mapless::train::pool_index`). The reward is paid in the paper's units by
/// `shaping::RewardFunction`, with the potential of the chosen kind (ER, ER+Oracle, ER+MNR).
#[pyclass(module = "mapless._native")]
pub(crate) struct NativeVecEnv {
    pub(crate) envs: Vec<Env>,
    pub(crate) maps: Vec<Arc<Map>>,
    pub(crate) config: EnvConfig,
    pub(crate) reward: RewardFunction,
    pub(crate) potential: VecPotential,
    pub(crate) needs_reset: Vec<bool>,
    /// Episodes each env has started since the last reset (for the map pool's schedule).
    pub(crate) episodes: Vec<u64>,
    pub(crate) seed: u64,
    /// Each env's last step, for the reward pass.
    pub(crate) transitions: Vec<StepFacts>,
    /// Gymnasium's next-step autoreset, or SB3's same-step one (the trainer's), which resets an
    /// ended episode at once and keeps its last observation in `final_obs`.
    pub(crate) same_step: bool,
    pub(crate) final_obs: Py<PyArray2<f32>>,
    /// φ of each env's latest state (NaN under ER).
    pub(crate) phi_now: Vec<f32>,
    pub(crate) obs: Py<PyArray2<f32>>,
    pub(crate) rewards: Py<PyArray1<f64>>,
    pub(crate) terminated: Py<PyArray1<bool>>,
    pub(crate) truncated: Py<PyArray1<bool>>,
    pub(crate) outcomes: Py<PyArray1<u8>>,
    pub(crate) goal_distance: Py<PyArray1<f32>>,
    pub(crate) map_index: Py<PyArray1<u32>>,
    pub(crate) phi: Py<PyArray1<f32>>,
    pub(crate) pool: Option<rayon::ThreadPool>,
}

/// Starts vector episode `e` of a map pool in `env`: reset with `seed + e`, on the map the Rust
/// trainer's pools give that seed (`mapless::train::pool_index`), rebuilding the env only when the
/// map changes. Returns the map's pool index.
pub(crate) fn pool_episode(env: &mut Env, maps: &[Arc<Map>], config: &EnvConfig, seed: u64, e: u64) -> Result<u32, String> {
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
pub(crate) struct StepFacts {
    pub(crate) outcome: Outcome,
    pub(crate) prev_goal_distance: f32,
    pub(crate) goal_distance: f32,
    /// The robot's position after the step (the oracle's φ).
    pub(crate) position: navsim::Vec2,
    /// The pool map the step ran on.
    pub(crate) map: usize,
}

/// What a vector env's step did to one env.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Stepped {
    /// It stepped (and, same-step, an ended episode was reset at once).
    Step { reset_too: bool },
    /// Next-step autoreset: the step only started the next episode.
    Reset,
}

/// One env's slots in the output buffers.
pub(crate) struct Slot<'a> {
    pub(crate) env: &'a mut Env,
    pub(crate) needs_reset: &'a mut bool,
    pub(crate) episodes: &'a mut u64,
    pub(crate) obs: &'a mut [f32],
    pub(crate) final_obs: &'a mut [f32],
    pub(crate) transition: &'a mut StepFacts,
    pub(crate) terminated: &'a mut bool,
    pub(crate) truncated: &'a mut bool,
    pub(crate) outcome: &'a mut u8,
    pub(crate) goal_distance: &'a mut f32,
    pub(crate) map_index: &'a mut u32,
}

/// What every env's step shares: the map pool and its schedule, and the autoreset mode.
pub(crate) struct Schedule<'a> {
    pub(crate) maps: &'a [Arc<Map>],
    pub(crate) config: &'a EnvConfig,
    pub(crate) seed: u64,
    pub(crate) num_envs: u64,
    pub(crate) same_step: bool,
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

#[pymethods]
impl NativeVecEnv {
    #[new]
    #[pyo3(signature = (maps, num_envs, world=None, beams=None, max_steps=None, threads=None, reward="ER", mn_checkpoint=None,
                        pre_dataset="data/pre_dataset", support_seed=0, fine_tune=false, update_every=None, gamma=0.96, same_step=false,
                        cost_to_go_checkpoint=None, observation=None))]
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
        observation: ObservationArg,
    ) -> PyResult<Self> {
        if num_envs == 0 || num_envs > MAX_ENVS {
            return Err(value_error(format!("num_envs must be in 1..={MAX_ENVS}, got {num_envs}")));
        }
        if maps.is_empty() {
            return Err(value_error("maps: the pool must hold at least one map"));
        }
        let maps = maps.iter().map(|m| load_map(m)).collect::<PyResult<Vec<_>>>()?;
        // One robot, laser and world for the pool: the first map's, which every map must accept.
        let config = env_config(&maps[0], world, beams, max_steps, observation)?;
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

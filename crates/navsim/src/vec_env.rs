//! A vector of environments with autoreset and one contiguous observation buffer.

use std::sync::Arc;

use rayon::prelude::*;

use crate::env::{Action, Env, EnvConfig, Observation, Outcome, StepInfo};
use crate::error::{Error, Result};
use crate::map::Map;

/// What one env reported in a [`VecEnv::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct EnvStepResult {
    /// How the step ended.
    pub outcome: Outcome,
    /// Goal or collision.
    pub terminated: bool,
    /// Step limit.
    pub truncated: bool,
    /// Diagnostics of the step (of the episode that just ended, if it ended).
    pub info: StepInfo,
    /// When the episode ended: its last observation (bootstrap from it on truncation). The row in
    /// the observation buffer already holds the first observation of the next episode.
    pub final_observation: Option<Observation>,
}

/// The result of a [`VecEnv::step`]: borrowed views into the vector env's buffers.
#[derive(Debug)]
pub struct VecStep<'a> {
    /// `num_envs × obs_len` flat observations (row `i` = env `i`), after any autoreset.
    pub observations: &'a [f32],
    /// Per-env results.
    pub results: &'a [EnvStepResult],
}

/// `num_envs` independent copies of one environment, stepped together.
///
/// Autoreset follows Gymnasium's "same-step" mode (as Stable-Baselines3): when an env's episode
/// ends, its result carries the final observation and its buffer row already holds the first
/// observation of the next episode. Env `i` is seeded with `seed + i` at [`VecEnv::reset`] and
/// continues its own random stream at each autoreset, so runs are reproducible and parallel
/// stepping gives exactly the sequential results.
pub struct VecEnv {
    envs: Vec<Env>,
    obs: Vec<f32>,
    obs_len: usize,
    results: Vec<EnvStepResult>,
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl VecEnv {
    /// `num_envs` envs on `map`; sequential stepping until [`VecEnv::with_threads`].
    pub fn new(map: Arc<Map>, config: EnvConfig, num_envs: usize) -> Result<VecEnv> {
        if num_envs == 0 {
            return Err(Error::InvalidConfig { field: "num_envs", reason: "must be at least 1".into() });
        }
        let first = Env::new(map, config)?;
        let obs_len = first.observation_len();
        let envs = vec![first; num_envs];
        let results = envs
            .iter()
            .map(|e| EnvStepResult {
                outcome: Outcome::Running,
                terminated: false,
                truncated: false,
                info: StepInfo {
                    prev_goal_distance: 0.0,
                    goal_distance: 0.0,
                    pose: e.pose(),
                    time: 0.0,
                    steps: 0,
                    min_range: 0.0,
                    collision: None,
                    applied_action: Action::default(),
                    velocity: Action::default(),
                    duration: 0.0,
                },
                final_observation: None,
            })
            .collect();
        Ok(VecEnv { envs, obs: vec![0.0; num_envs * obs_len], obs_len, results, pool: None })
    }

    /// Steps the envs in parallel on a dedicated rayon pool of `threads` threads
    /// (1 = sequential, no pool).
    pub fn with_threads(mut self, threads: usize) -> Result<VecEnv> {
        self.pool = if threads <= 1 {
            None
        } else {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| Error::InvalidConfig { field: "threads", reason: e.to_string() })?;
            Some(Arc::new(pool))
        };
        Ok(self)
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Always false (at least one env).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Length of one observation row.
    pub fn observation_len(&self) -> usize {
        self.obs_len
    }

    /// The envs (e.g. to read poses for rendering).
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// The current observation buffer.
    pub fn observations(&self) -> &[f32] {
        &self.obs
    }

    /// Resets every env (env `i` with `seed + i`) and returns the observation buffer.
    pub fn reset(&mut self, seed: u64) -> Result<&[f32]> {
        for (i, (env, row)) in self.envs.iter_mut().zip(self.obs.chunks_mut(self.obs_len)).enumerate() {
            env.reset(Some(seed.wrapping_add(i as u64)))?;
            env.write_flat_observation(row);
        }
        Ok(&self.obs)
    }

    /// Steps every env with its action, autoresetting those whose episode ended.
    pub fn step(&mut self, actions: &[Action]) -> Result<VecStep<'_>> {
        if actions.len() != self.envs.len() {
            return Err(Error::ActionCount { expected: self.envs.len(), got: actions.len() });
        }
        let obs_len = self.obs_len;
        let work = |((env, row), (result, action)): ((&mut Env, &mut [f32]), (&mut EnvStepResult, &Action))| -> Result<()> {
            let step = env.step(*action)?;
            let done = step.outcome.is_done();
            *result = EnvStepResult {
                outcome: step.outcome,
                terminated: step.terminated,
                truncated: step.truncated,
                info: step.info,
                final_observation: done.then_some(step.observation),
            };
            if done {
                env.reset(None)?;
            }
            env.write_flat_observation(row);
            Ok(())
        };
        match &self.pool {
            None => self
                .envs
                .iter_mut()
                .zip(self.obs.chunks_mut(obs_len))
                .zip(self.results.iter_mut().zip(actions.iter()))
                .try_for_each(work)?,
            Some(pool) => {
                let (envs, obs, results) = (&mut self.envs, &mut self.obs, &mut self.results);
                pool.install(|| {
                    envs.par_iter_mut()
                        .zip(obs.par_chunks_mut(obs_len))
                        .zip(results.par_iter_mut().zip(actions.par_iter()))
                        .try_for_each(work)
                })?
            }
        }
        Ok(VecStep { observations: &self.obs, results: &self.results })
    }
}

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
///
/// [`VecEnv::over_maps`] spreads the envs over a pool of maps (a benchmark's training split):
/// episode `e` of the vector (env `i`'s `k`-th episode is `e = i + k · num_envs`) runs on map
/// `e mod pool` and is reset with `seed + e`, so every map comes up in turn and the result does not
/// depend on the thread count either.
pub struct VecEnv {
    envs: Vec<Env>,
    obs: Vec<f32>,
    obs_len: usize,
    results: Vec<EnvStepResult>,
    pool: Option<Arc<rayon::ThreadPool>>,
    /// The maps the envs run on (one for [`VecEnv::new`]).
    maps: Vec<Arc<Map>>,
    config: EnvConfig,
    /// Episodes each env has started since the last [`VecEnv::reset`].
    episodes: Vec<u64>,
    /// The seed of the last [`VecEnv::reset`].
    seed: u64,
}

impl VecEnv {
    /// `num_envs` envs on `map`; sequential stepping until [`VecEnv::with_threads`].
    pub fn new(map: Arc<Map>, config: EnvConfig, num_envs: usize) -> Result<VecEnv> {
        VecEnv::over_maps(vec![map], config, num_envs)
    }

    /// `num_envs` envs over a pool of maps with one robot, laser and world (`config`): a new map
    /// every episode, in turn (see [`VecEnv`]).
    ///
    /// ```
    /// use std::sync::Arc;
    /// use navsim::{builtin, Action, EnvConfig, VecEnv};
    ///
    /// let maps: Vec<_> = ["t_map_1", "t_map_2"].iter().map(|m| Arc::new(builtin::map(m).unwrap())).collect();
    /// let config = EnvConfig::for_map(&maps[0]);
    /// let mut venv = VecEnv::over_maps(maps, config, 4)?;
    /// venv.reset(0)?;
    /// assert_eq!(venv.envs()[1].map().name(), "t_map_2");
    /// venv.step(&[Action::new(0.5, 0.0); 4])?;
    /// # Ok::<(), navsim::Error>(())
    /// ```
    pub fn over_maps(maps: Vec<Arc<Map>>, config: EnvConfig, num_envs: usize) -> Result<VecEnv> {
        if num_envs == 0 {
            return Err(Error::InvalidConfig { field: "num_envs", reason: "must be at least 1".into() });
        }
        let Some(map) = maps.first().cloned() else {
            return Err(Error::InvalidConfig { field: "maps", reason: "the pool must hold at least one map".into() });
        };
        // Every map must build with the one config (it names the map that does not).
        for m in &maps[1..] {
            Env::new(m.clone(), config.clone())?;
        }
        let first = Env::new(map, config.clone())?;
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
                    collided_with: None,
                    applied_action: Action::default(),
                    velocity: Action::default(),
                    duration: 0.0,
                },
                final_observation: None,
            })
            .collect();
        Ok(VecEnv {
            envs,
            obs: vec![0.0; num_envs * obs_len],
            obs_len,
            results,
            pool: None,
            maps,
            config,
            episodes: vec![0; num_envs],
            seed: 0,
        })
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

    /// The maps the envs run on.
    pub fn maps(&self) -> &[Arc<Map>] {
        &self.maps
    }

    /// Resets every env (env `i` with `seed + i`, on map `i mod pool`) and returns the observation
    /// buffer.
    pub fn reset(&mut self, seed: u64) -> Result<&[f32]> {
        self.seed = seed;
        for (i, (env, row)) in self.envs.iter_mut().zip(self.obs.chunks_mut(self.obs_len)).enumerate() {
            self.episodes[i] = 0;
            move_to(env, &self.maps, &self.config, i as u64)?;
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
        let (obs_len, num_envs, seed) = (self.obs_len, self.envs.len() as u64, self.seed);
        let (maps, config) = (&self.maps, &self.config);
        type Slot<'s> = ((&'s mut Env, &'s mut [f32]), ((&'s mut EnvStepResult, &'s mut u64), (usize, &'s Action)));
        let work = |((env, row), ((result, episodes), (i, action))): Slot<'_>| -> Result<()> {
            let step = env.step(*action)?;
            let done = step.outcome.is_done();
            *result = EnvStepResult {
                outcome: step.outcome,
                terminated: step.terminated,
                truncated: step.truncated,
                info: step.info,
                final_observation: done.then_some(step.observation),
            };
            if done && maps.len() == 1 {
                env.reset(None)?;
            } else if done {
                // A pool: the vector's next episode number picks the map and the seed.
                *episodes += 1;
                let e = i as u64 + *episodes * num_envs;
                move_to(env, maps, config, e)?;
                env.reset(Some(seed.wrapping_add(e)))?;
            }
            env.write_flat_observation(row);
            Ok(())
        };
        match &self.pool {
            None => self
                .envs
                .iter_mut()
                .zip(self.obs.chunks_mut(obs_len))
                .zip(self.results.iter_mut().zip(self.episodes.iter_mut()).zip(actions.iter().enumerate()))
                .try_for_each(work)?,
            Some(pool) => {
                let (envs, obs, results, episodes) = (&mut self.envs, &mut self.obs, &mut self.results, &mut self.episodes);
                pool.install(|| {
                    envs.par_iter_mut()
                        .zip(obs.par_chunks_mut(obs_len))
                        .zip(results.par_iter_mut().zip(episodes.par_iter_mut()).zip(actions.par_iter().enumerate()))
                        .try_for_each(work)
                })?
            }
        }
        Ok(VecStep { observations: &self.obs, results: &self.results })
    }
}

/// Puts `env` on the pool map of vector episode `episode` (rebuilding it only when the map changes).
fn move_to(env: &mut Env, maps: &[Arc<Map>], config: &EnvConfig, episode: u64) -> Result<()> {
    let map = &maps[(episode % maps.len() as u64) as usize];
    if !Arc::ptr_eq(env.map(), map) {
        *env = Env::new(map.clone(), config.clone())?;
    }
    Ok(())
}

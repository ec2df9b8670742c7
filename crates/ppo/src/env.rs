//! A minimal batched-environment interface ([`BatchEnv`]: N environments stepped in lock-step) and a
//! training loop over it.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::{ActionSpace, Error, PpoAgent, Result, RolloutBuffer, UpdateStats};

/// Result of stepping all environments once. Environments auto-reset: where an episode ended,
/// `obs` holds the first observation of the next episode and `final_obs` the last real one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BatchStep {
    /// Next observations, `num_envs × obs_dim`.
    pub obs: Vec<f32>,
    /// Rewards, one per env.
    pub rewards: Vec<f32>,
    /// Episode reached a terminal state.
    pub terminated: Vec<bool>,
    /// Episode was cut by a time limit.
    pub truncated: Vec<bool>,
    /// For envs whose episode ended: the real final observation s_T.
    pub final_obs: Vec<Option<Vec<f32>>>,
}

/// N environments stepped in lock-step, with auto-reset.
pub trait BatchEnv {
    /// Number of environments.
    fn num_envs(&self) -> usize;
    /// Observation width.
    fn obs_dim(&self) -> usize;
    /// Box of the actions `step` accepts.
    fn action_space(&self) -> ActionSpace;
    /// Resets every environment (env i seeded from `seed` and i); returns `num_envs × obs_dim` observations.
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>>;
    /// Applies one action row per env (in the action box).
    fn step(&mut self, actions: &[f32]) -> Result<BatchStep>;
}

/// Appends the previous action a_{t−1} (normalised to [−1, 1]) to each observation, as the paper's
/// network input (Fig. 7: s_t plus a_{t−1}). At an episode start a_{−1} is the zero action clipped
/// into the box (e.g. a standing robot).
#[derive(Clone, Debug)]
pub struct WithPrevAction<E> {
    inner: E,
    space: ActionSpace,
    prev: Vec<f32>,
    initial: Vec<f32>,
}

impl<E: BatchEnv> WithPrevAction<E> {
    /// Wraps `inner`.
    pub fn new(inner: E) -> Self {
        let space = inner.action_space();
        let zero: Vec<f32> = space.low.iter().zip(&space.high).map(|(&l, &h)| 0.0f32.clamp(l, h)).collect();
        let initial = space.to_normalized(&zero);
        let prev = initial.repeat(inner.num_envs());
        Self { inner, space, prev, initial }
    }
    /// The wrapped environment.
    pub fn inner(&self) -> &E {
        &self.inner
    }
    fn augment(&self, obs: &[f32], prev: &[f32]) -> Vec<f32> {
        let (od, ad) = (self.inner.obs_dim(), self.space.dim());
        obs.chunks_exact(od).zip(prev.chunks_exact(ad)).flat_map(|(o, p)| o.iter().chain(p).copied()).collect()
    }
}

impl<E: BatchEnv> BatchEnv for WithPrevAction<E> {
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim() + self.space.dim()
    }
    fn action_space(&self) -> ActionSpace {
        self.space.clone()
    }
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>> {
        let obs = self.inner.reset(seed)?;
        self.prev = self.initial.repeat(self.inner.num_envs());
        Ok(self.augment(&obs, &self.prev))
    }
    fn step(&mut self, actions: &[f32]) -> Result<BatchStep> {
        let mut s = self.inner.step(actions)?;
        let ad = self.space.dim();
        let taken = self.space.to_normalized(actions);
        for (i, f) in s.final_obs.iter_mut().enumerate() {
            if let Some(o) = f {
                o.extend_from_slice(&taken[i * ad..(i + 1) * ad]);
            }
        }
        self.prev = taken;
        for i in 0..self.inner.num_envs() {
            if s.terminated[i] || s.truncated[i] {
                self.prev[i * ad..(i + 1) * ad].copy_from_slice(&self.initial);
            }
        }
        s.obs = self.augment(&s.obs, &self.prev);
        Ok(s)
    }
}

/// Configuration of [`train`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Steps per env per rollout (T); the buffer holds `num_envs × n_steps` transitions.
    pub n_steps: usize,
    /// Environment steps (over all envs) to run in this call.
    pub total_steps: u64,
    /// Seed of the environment resets and of the action sampling.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self { n_steps: 1024, total_steps: 200_000, seed: 0 }
    }
}

/// Passed to the [`train`] callback after every update.
#[derive(Debug)]
pub struct TrainProgress<'a> {
    /// The agent's update counter.
    pub update: u64,
    /// The agent's environment-step counter.
    pub env_steps: u64,
    /// Statistics of this update.
    pub stats: &'a UpdateStats,
    /// Returns of all episodes finished in this `train` call, in order.
    pub episode_returns: &'a [f32],
    /// Cumulative wall time in policy inference (act, values).
    pub act_secs: f64,
    /// Cumulative wall time in `BatchEnv::step`.
    pub env_secs: f64,
    /// Cumulative wall time in `PpoAgent::update`.
    pub update_secs: f64,
}

/// What [`train`] returns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainSummary {
    /// Return of every finished episode, in order.
    pub episode_returns: Vec<f32>,
    /// Length of every finished episode.
    pub episode_lengths: Vec<usize>,
    /// Environment steps taken in this call.
    pub env_steps: u64,
    /// Wall time in policy inference.
    pub act_secs: f64,
    /// Wall time in the environments.
    pub env_secs: f64,
    /// Wall time in updates.
    pub update_secs: f64,
}

/// Collects `num_envs × n_steps` rollouts and updates until at least `total_steps` env steps were
/// taken (whole rollouts only). Truncated episodes are bootstrapped with V of their real final
/// observation. The environments are reset at the start of every call, so resuming from a
/// checkpoint continues the agent's training (weights, optimiser, counters) with fresh episodes.
pub fn train<E: BatchEnv>(
    agent: &mut PpoAgent,
    env: &mut E,
    cfg: &TrainConfig,
    mut callback: impl FnMut(&TrainProgress<'_>),
) -> Result<TrainSummary> {
    let n = env.num_envs();
    let (od, ad) = (env.obs_dim(), env.action_space().dim());
    if od != agent.dims().obs_dim || ad != agent.dims().act_dim {
        return Err(Error::Config(format!(
            "env has obs_dim {od} / act_dim {ad}, agent {} / {}",
            agent.dims().obs_dim,
            agent.dims().act_dim
        )));
    }
    if cfg.n_steps == 0 {
        return Err(Error::Config("n_steps must be positive".into()));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    rng.set_stream(2);
    let mut buf = RolloutBuffer::new(n, od, ad)?;
    let mut obs = env.reset(cfg.seed)?;
    let mut ep_ret = vec![0.0f32; n];
    let mut ep_len = vec![0usize; n];
    let mut sum = TrainSummary::default();
    let mut final_values: Vec<Option<f32>> = vec![None; n];
    while sum.env_steps < cfg.total_steps {
        buf.clear();
        for _ in 0..cfg.n_steps {
            let t0 = Instant::now();
            let out = agent.act(&obs, &mut rng)?;
            let t1 = Instant::now();
            let step = env.step(&out.actions)?;
            let t2 = Instant::now();
            if step.rewards.len() != n || step.terminated.len() != n || step.truncated.len() != n || step.final_obs.len() != n {
                return Err(Error::Env(format!("step returned results for {} envs, expected {n}", step.rewards.len())));
            }
            // V(s_T) of the real final observation for time-limit truncations (one batched call).
            let trunc: Vec<usize> = (0..n).filter(|&i| step.truncated[i] && !step.terminated[i]).collect();
            final_values.iter_mut().for_each(|v| *v = None);
            if !trunc.is_empty() {
                let mut fo = Vec::with_capacity(trunc.len() * od);
                for &i in &trunc {
                    let f = step.final_obs[i].as_ref().ok_or_else(|| Error::Env(format!("env {i} truncated without final_obs")))?;
                    fo.extend_from_slice(f);
                }
                for (&i, v) in trunc.iter().zip(agent.value(&fo)?) {
                    final_values[i] = Some(v);
                }
            }
            sum.act_secs += (t1 - t0).as_secs_f64() + t2.elapsed().as_secs_f64();
            sum.env_secs += (t2 - t1).as_secs_f64();
            buf.push_batch(
                &obs,
                &out.raw_actions,
                &out.log_probs,
                &out.values,
                &step.rewards,
                &step.terminated,
                &step.truncated,
                &final_values,
            )?;
            for i in 0..n {
                ep_ret[i] += step.rewards[i];
                ep_len[i] += 1;
                if step.terminated[i] || step.truncated[i] {
                    sum.episode_returns.push(ep_ret[i]);
                    sum.episode_lengths.push(ep_len[i]);
                    ep_ret[i] = 0.0;
                    ep_len[i] = 0;
                }
            }
            obs = step.obs;
            sum.env_steps += n as u64;
        }
        let t0 = Instant::now();
        buf.finish(&agent.value(&obs)?)?;
        sum.act_secs += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let stats = agent.update(&buf)?;
        sum.update_secs += t0.elapsed().as_secs_f64();
        callback(&TrainProgress {
            update: agent.num_updates(),
            env_steps: agent.env_steps(),
            stats: &stats,
            episode_returns: &sum.episode_returns,
            act_secs: sum.act_secs,
            env_secs: sum.env_secs,
            update_secs: sum.update_secs,
        });
    }
    Ok(sum)
}

//! Rollout storage and GAE(λ).
//!
//! A [`RolloutBuffer`] holds one stream of transitions per environment, in time order. It serves
//! both fixed N envs × T steps rollouts ([`RolloutBuffer::push_batch`] once per step) and
//! variable-length whole episodes (one env, [`RolloutBuffer::push`] until the episode ends — the
//! paper updates after every episode). A stream may contain several episodes.

use crate::error::{check_finite, check_rows};
use crate::limits::{MAX_NUM_ENVS, MAX_WIDTH};
use crate::{Error, Result};

/// One step of one env, as pushed into a [`RolloutBuffer`] stream (a transition s_t → s_{t+1}).
#[derive(Clone, Copy, Debug)]
pub struct BufferStep<'a> {
    /// Observation s_t the action was chosen from (raw, un-normalised).
    pub obs: &'a [f32],
    /// The raw (unclipped, normalised-space) action sample u_t.
    pub raw_action: &'a [f32],
    /// log π_old(u_t | s_t).
    pub log_prob: f32,
    /// V_old(s_t).
    pub value: f32,
    /// r_t.
    pub reward: f32,
    /// The episode ended in a terminal state: nothing is bootstrapped after it.
    pub terminated: bool,
    /// The episode was cut by a time limit: bootstrapped with `final_value`.
    pub truncated: bool,
    /// V(s_T) of the real final observation; required when `truncated && !terminated`.
    pub final_value: Option<f32>,
}

#[derive(Clone, Debug, Default)]
struct Stream {
    obs: Vec<f32>,
    raw_actions: Vec<f32>,
    log_probs: Vec<f32>,
    values: Vec<f32>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    final_values: Vec<f32>,
    /// V of the observation that follows the last stored step (set by `finish`).
    bootstrap: Option<f32>,
}

impl Stream {
    fn len(&self) -> usize {
        self.rewards.len()
    }
    fn ends_episode(&self) -> bool {
        let n = self.len();
        n > 0 && (self.terminated[n - 1] || self.truncated[n - 1])
    }
}

/// Transitions of `num_envs` parallel streams.
#[derive(Clone, Debug)]
pub struct RolloutBuffer {
    obs_dim: usize,
    act_dim: usize,
    streams: Vec<Stream>,
}

/// Flattened samples with advantages and returns, ready for minibatching.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// Observations, `len × obs_dim`.
    pub obs: Vec<f32>,
    /// Raw actions, `len × act_dim`.
    pub raw_actions: Vec<f32>,
    /// Old log-probabilities.
    pub log_probs: Vec<f32>,
    /// Old value estimates.
    pub values: Vec<f32>,
    /// GAE advantages.
    pub advantages: Vec<f32>,
    /// Return targets (advantage + value).
    pub returns: Vec<f32>,
}

impl Batch {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.log_probs.len()
    }
    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.log_probs.is_empty()
    }

    /// Refills `self` with the samples `idx` of `b` (a minibatch), advantages normalised when `norm_adv`.
    pub(crate) fn gather_from(&mut self, b: &Batch, idx: &[usize], od: usize, ad: usize, norm_adv: bool) {
        self.obs.clear();
        self.raw_actions.clear();
        self.log_probs.clear();
        self.values.clear();
        self.advantages.clear();
        self.returns.clear();
        for &i in idx {
            self.obs.extend_from_slice(&b.obs[i * od..(i + 1) * od]);
            self.raw_actions.extend_from_slice(&b.raw_actions[i * ad..(i + 1) * ad]);
            self.log_probs.push(b.log_probs[i]);
            self.values.push(b.values[i]);
            self.advantages.push(b.advantages[i]);
            self.returns.push(b.returns[i]);
        }
        // Per-minibatch advantage normalisation: scale-free policy step size (unbiased std, as torch).
        if norm_adv && idx.len() > 1 {
            let n = idx.len() as f32;
            let m = self.advantages.iter().sum::<f32>() / n;
            let sd = (self.advantages.iter().map(|a| (a - m).powi(2)).sum::<f32>() / (n - 1.0)).sqrt();
            self.advantages.iter_mut().for_each(|a| *a = (*a - m) / (sd + 1e-8));
        }
    }
}

impl RolloutBuffer {
    /// An empty buffer for `num_envs` streams.
    pub fn new(num_envs: usize, obs_dim: usize, act_dim: usize) -> Result<Self> {
        if num_envs == 0 || obs_dim == 0 || act_dim == 0 {
            return Err(Error::Config(format!("buffer needs num_envs, obs_dim, act_dim > 0, got {num_envs}, {obs_dim}, {act_dim}")));
        }
        for (field, value, limit) in
            [("num_envs", num_envs, MAX_NUM_ENVS), ("obs_dim", obs_dim, MAX_WIDTH), ("act_dim", act_dim, MAX_WIDTH)]
        {
            if value > limit {
                return Err(Error::Config(format!("buffer {field}: {value} exceeds the limit of {limit}")));
            }
        }
        Ok(Self { obs_dim, act_dim, streams: vec![Stream::default(); num_envs] })
    }

    /// Number of streams.
    pub fn num_envs(&self) -> usize {
        self.streams.len()
    }
    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }
    /// Total number of stored transitions.
    pub fn len(&self) -> usize {
        self.streams.iter().map(Stream::len).sum()
    }
    /// Whether no transition is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Removes all transitions (keeps the allocations).
    pub fn clear(&mut self) {
        for s in &mut self.streams {
            s.obs.clear();
            s.raw_actions.clear();
            s.log_probs.clear();
            s.values.clear();
            s.rewards.clear();
            s.terminated.clear();
            s.truncated.clear();
            s.final_values.clear();
            s.bootstrap = None;
        }
    }

    /// Appends one transition to stream `env`.
    pub fn push(&mut self, env: usize, t: BufferStep<'_>) -> Result<()> {
        if env >= self.streams.len() {
            return Err(Error::Buffer(format!("env index {env} out of range (num_envs {})", self.streams.len())));
        }
        if t.obs.len() != self.obs_dim {
            return Err(Error::LengthMismatch { what: "transition obs", expected: self.obs_dim, got: t.obs.len() });
        }
        if t.raw_action.len() != self.act_dim {
            return Err(Error::LengthMismatch { what: "transition raw_action", expected: self.act_dim, got: t.raw_action.len() });
        }
        check_finite("transition obs", t.obs)?;
        check_finite("transition raw_action", t.raw_action)?;
        check_finite("transition log_prob", &[t.log_prob])?;
        check_finite("transition value", &[t.value])?;
        check_finite("transition reward", &[t.reward])?;
        let final_value = if t.truncated && !t.terminated {
            let v =
                t.final_value.ok_or_else(|| Error::Buffer("a truncated (not terminated) transition needs final_value = V(s_T)".into()))?;
            check_finite("transition final_value", &[v])?;
            v
        } else {
            0.0
        };
        let s = &mut self.streams[env];
        s.obs.extend_from_slice(t.obs);
        s.raw_actions.extend_from_slice(t.raw_action);
        s.log_probs.push(t.log_prob);
        s.values.push(t.value);
        s.rewards.push(t.reward);
        s.terminated.push(t.terminated);
        s.truncated.push(t.truncated);
        s.final_values.push(final_value);
        s.bootstrap = None;
        Ok(())
    }

    /// Appends one step of all `num_envs` streams. Slices hold one row per env;
    /// `final_values[i]` is read only where `truncated[i] && !terminated[i]`.
    #[allow(clippy::too_many_arguments)]
    pub fn push_batch(
        &mut self,
        obs: &[f32],
        raw_actions: &[f32],
        log_probs: &[f32],
        values: &[f32],
        rewards: &[f32],
        terminated: &[bool],
        truncated: &[bool],
        final_values: &[Option<f32>],
    ) -> Result<()> {
        let n = self.streams.len();
        let rows = check_rows("observations", obs, self.obs_dim)?;
        let lens = [
            ("observation rows", rows),
            ("raw action rows", raw_actions.len() / self.act_dim),
            ("log_probs", log_probs.len()),
            ("values", values.len()),
            ("rewards", rewards.len()),
            ("terminated", terminated.len()),
            ("truncated", truncated.len()),
            ("final_values", final_values.len()),
        ];
        for (what, got) in lens {
            if got != n {
                return Err(Error::LengthMismatch { what, expected: n, got });
            }
        }
        if raw_actions.len() != n * self.act_dim {
            return Err(Error::LengthMismatch { what: "raw_actions", expected: n * self.act_dim, got: raw_actions.len() });
        }
        // Validate everything before mutating, so a bad batch leaves the buffer unchanged.
        check_finite("observations", obs)?;
        check_finite("raw_actions", raw_actions)?;
        check_finite("log_probs", log_probs)?;
        check_finite("values", values)?;
        check_finite("rewards", rewards)?;
        for i in 0..n {
            if truncated[i] && !terminated[i] {
                match final_values[i] {
                    Some(v) if v.is_finite() => {}
                    Some(v) => return Err(Error::NonFinite { what: "final_values", index: i, value: v }),
                    None => return Err(Error::Buffer(format!("env {i} truncated without final_value = V(s_T)"))),
                }
            }
        }
        let (od, ad) = (self.obs_dim, self.act_dim);
        for i in 0..n {
            self.push(
                i,
                BufferStep {
                    obs: &obs[i * od..(i + 1) * od],
                    raw_action: &raw_actions[i * ad..(i + 1) * ad],
                    log_prob: log_probs[i],
                    value: values[i],
                    reward: rewards[i],
                    terminated: terminated[i],
                    truncated: truncated[i],
                    final_value: final_values[i],
                },
            )?;
        }
        Ok(())
    }

    /// Sets V(s) of the observation following each stream's last step (ignored for streams whose last
    /// step ended an episode). Must be called before an update unless every stream ends an episode.
    pub fn finish(&mut self, last_values: &[f32]) -> Result<()> {
        if last_values.len() != self.streams.len() {
            return Err(Error::LengthMismatch { what: "last_values", expected: self.streams.len(), got: last_values.len() });
        }
        check_finite("last_values", last_values)?;
        for (s, &v) in self.streams.iter_mut().zip(last_values) {
            s.bootstrap = Some(v);
        }
        Ok(())
    }

    /// All observations of all streams (stream-major), e.g. to update normalisation statistics.
    pub fn observations(&self) -> impl Iterator<Item = &[f32]> {
        self.streams.iter().map(|s| s.obs.as_slice())
    }

    /// Computes GAE(λ) advantages and returns and flattens the streams (stream-major).
    ///
    /// δ_t = r_t + γ V_{t+1} − V_t inside an episode; at a terminated step V_{t+1} = 0; at a
    /// truncated step V_{t+1} = V(s_T) of the real final observation; the advantage recursion
    /// A_t = δ_t + γλ A_{t+1} is cut at both.
    pub fn compute_gae(&self, gamma: f32, lambda: f32) -> Result<Batch> {
        if self.is_empty() {
            return Err(Error::Buffer("no transitions".into()));
        }
        let mut b = Batch::default();
        for (i, s) in self.streams.iter().enumerate() {
            let n = s.len();
            if n == 0 {
                continue;
            }
            let bootstrap = match (s.ends_episode(), s.bootstrap) {
                (true, _) => 0.0,
                (false, Some(v)) => v,
                (false, None) => {
                    return Err(Error::Buffer(format!("stream {i} ends mid-episode: call finish() with V of the next observation")))
                }
            };
            let mut adv = vec![0.0f32; n];
            let mut last = 0.0f32;
            for t in (0..n).rev() {
                let (next_value, carry) = if s.terminated[t] {
                    (0.0, 0.0)
                } else if s.truncated[t] {
                    (s.final_values[t], 0.0)
                } else if t + 1 == n {
                    (bootstrap, 0.0)
                } else {
                    (s.values[t + 1], last)
                };
                let delta = s.rewards[t] + gamma * next_value - s.values[t];
                last = delta + gamma * lambda * carry;
                adv[t] = last;
            }
            b.returns.extend(adv.iter().zip(&s.values).map(|(a, v)| a + v));
            b.advantages.extend(adv);
            b.obs.extend_from_slice(&s.obs);
            b.raw_actions.extend_from_slice(&s.raw_actions);
            b.log_probs.extend_from_slice(&s.log_probs);
            b.values.extend_from_slice(&s.values);
        }
        Ok(b)
    }
}

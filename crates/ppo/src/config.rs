//! Serde configuration for the PPO learner.

use serde::{Deserialize, Serialize};

use crate::limits::{MAX_LAYERS, MAX_PARAMETERS, MAX_WIDTH};
use crate::model::Activation;
use crate::space::ActionUnits;
use crate::{Error, Result};

/// The initial log σ of the Gaussian policy: one value for every action dimension, or one per
/// dimension (`log_std_init: -0.5` or `log_std_init: [0.92, 0.69]` in RON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LogStdInit {
    /// The same log σ for every dimension.
    All(f32),
    /// One log σ per action dimension.
    PerDimension(Vec<f32>),
}

impl From<f32> for LogStdInit {
    fn from(v: f32) -> Self {
        LogStdInit::All(v)
    }
}

impl From<Vec<f32>> for LogStdInit {
    fn from(v: Vec<f32>) -> Self {
        LogStdInit::PerDimension(v)
    }
}

impl LogStdInit {
    /// The values for `act_dim` dimensions, or an error naming the field when a per-dimension
    /// list has another length.
    pub fn for_dims(&self, act_dim: usize) -> Result<Vec<f32>> {
        match self {
            LogStdInit::All(v) => Ok(vec![*v; act_dim]),
            LogStdInit::PerDimension(v) if v.len() == act_dim => Ok(v.clone()),
            LogStdInit::PerDimension(v) => {
                Err(Error::Config(format!("log_std_init lists {} values for {act_dim} action dimensions", v.len())))
            }
        }
    }

    fn all_finite(&self) -> bool {
        match self {
            LogStdInit::All(v) => v.is_finite(),
            LogStdInit::PerDimension(v) => v.iter().all(|x| x.is_finite()),
        }
    }
}

/// When [`PpoConfig::target_kl`] stops an update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum KlStop {
    /// After an epoch whose mean approximate KL exceeds `target_kl` (CleanRL).
    #[default]
    EpochMean,
    /// Before the step of the first minibatch whose approximate KL exceeds 1.5 × `target_kl`,
    /// that minibatch not applied (Stable-Baselines3's `target_kl`).
    Minibatch,
}

/// Learning-rate schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LrSchedule {
    /// Keep `learning_rate` fixed.
    Constant,
    /// Decay linearly from `learning_rate` to 0 over `total_updates` calls of `update` (CleanRL's `anneal_lr`).
    Linear {
        /// Number of updates after which the rate reaches 0.
        total_updates: usize,
    },
}

/// Hyper-parameters of the PPO learner. Every field has a default (CleanRL's `ppo_continuous_action`,
/// except that observation normalisation is off by default), so a RON file only lists what it changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Hidden-layer widths of both the actor and the critic MLP.
    pub hidden: Vec<usize>,
    /// The hidden layers' nonlinearity: ReLU (Fig. 7 of the paper, CleanRL) or tanh (SB3).
    pub activation: Activation,
    /// Discount factor γ.
    pub gamma: f32,
    /// GAE λ.
    pub gae_lambda: f32,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Learning-rate schedule.
    pub lr_schedule: LrSchedule,
    /// Adam ε (1e-5 as in CleanRL/SB3, not PyTorch's 1e-8).
    pub adam_eps: f64,
    /// Number of passes (K epochs) over the buffer per update.
    pub epochs: usize,
    /// Samples per minibatch; the last minibatch of an epoch may be smaller.
    pub minibatch_size: usize,
    /// Surrogate clipping ε.
    pub clip_coef: f32,
    /// Clip the value loss around the old value estimate with this range (None: plain MSE).
    pub clip_vloss: Option<f32>,
    /// Weight of the value loss.
    pub vf_coef: f32,
    /// Weight of the entropy bonus.
    pub ent_coef: f32,
    /// Global gradient-norm clip.
    pub max_grad_norm: f32,
    /// Stop the epochs of one update early once the approximate KL exceeds this (None: never);
    /// how it is checked is [`PpoConfig::kl_stop`].
    pub target_kl: Option<f32>,
    /// CleanRL's check of `target_kl` (per epoch) or SB3's (per minibatch).
    pub kl_stop: KlStop,
    /// Normalise advantages per minibatch.
    pub norm_adv: bool,
    /// Running observation normalisation (stats are saved with the checkpoint).
    pub normalize_obs: bool,
    /// Clip normalised observations to ±this.
    pub obs_clip: f32,
    /// Initial log σ of the Gaussian policy in the normalised [-1, 1] action space, for every
    /// action dimension or per dimension. SB3 samples in the env's units instead: its
    /// `log_std_init = c` is `c − ln(half-width)` here, per dimension (for v ∈ [0, 0.8] and
    /// w ∈ [−0.5, 0.5], SB3's default 0 is `[0.916, 0.693]`).
    pub log_std_init: LogStdInit,
    /// A fixed gain per observation feature, applied after `normalize_obs` and before the networks
    /// (None: none). It is saved with the checkpoint, so a policy trained on rescaled inputs is
    /// evaluated on the same ones. Its length must be the observation width.
    pub input_gain: Option<Vec<f32>>,
    /// The units the Gaussian lives in: the normalised box (the default) or the env's own units,
    /// clipped (SB3's). With `Env`, `log_std_init` is in the env's units too (SB3's default is 0).
    pub action_units: ActionUnits,
    /// Seed of the weight initialisation and of the minibatch shuffling.
    pub seed: u64,
    /// Compute minibatch gradients with candle autograd instead of the hand-written backward pass
    /// (same loss and gradient up to float rounding, ~4× slower at width 64; the reference the fast path is tested against).
    pub candle_autograd: bool,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Relu,
            gamma: 0.99,
            gae_lambda: 0.95,
            learning_rate: 3e-4,
            lr_schedule: LrSchedule::Constant,
            adam_eps: 1e-5,
            epochs: 10,
            minibatch_size: 64,
            clip_coef: 0.2,
            clip_vloss: None,
            vf_coef: 0.5,
            ent_coef: 0.0,
            max_grad_norm: 0.5,
            target_kl: None,
            kl_stop: KlStop::EpochMean,
            norm_adv: true,
            normalize_obs: false,
            obs_clip: 10.0,
            log_std_init: LogStdInit::All(0.0),
            input_gain: None,
            action_units: ActionUnits::Normalised,
            seed: 0,
            candle_autograd: false,
        }
    }
}

macro_rules! setters {
    ($($(#[$m:meta])* $name:ident : $ty:ty),* $(,)?) => {
        impl PpoConfig {
            $(
                $(#[$m])*
                pub fn $name(mut self, v: $ty) -> Self { self.$name = v; self }
            )*
        }
    };
}

setters! {
    /// Sets [`PpoConfig::hidden`].
    hidden: Vec<usize>,
    /// Sets [`PpoConfig::activation`].
    activation: Activation,
    /// Sets [`PpoConfig::gamma`].
    gamma: f32,
    /// Sets [`PpoConfig::gae_lambda`].
    gae_lambda: f32,
    /// Sets [`PpoConfig::learning_rate`].
    learning_rate: f64,
    /// Sets [`PpoConfig::lr_schedule`].
    lr_schedule: LrSchedule,
    /// Sets [`PpoConfig::adam_eps`].
    adam_eps: f64,
    /// Sets [`PpoConfig::epochs`].
    epochs: usize,
    /// Sets [`PpoConfig::minibatch_size`].
    minibatch_size: usize,
    /// Sets [`PpoConfig::clip_coef`].
    clip_coef: f32,
    /// Sets [`PpoConfig::clip_vloss`].
    clip_vloss: Option<f32>,
    /// Sets [`PpoConfig::vf_coef`].
    vf_coef: f32,
    /// Sets [`PpoConfig::ent_coef`].
    ent_coef: f32,
    /// Sets [`PpoConfig::max_grad_norm`].
    max_grad_norm: f32,
    /// Sets [`PpoConfig::target_kl`].
    target_kl: Option<f32>,
    /// Sets [`PpoConfig::kl_stop`].
    kl_stop: KlStop,
    /// Sets [`PpoConfig::norm_adv`].
    norm_adv: bool,
    /// Sets [`PpoConfig::normalize_obs`].
    normalize_obs: bool,
    /// Sets [`PpoConfig::obs_clip`].
    obs_clip: f32,
    /// Sets [`PpoConfig::seed`].
    seed: u64,
    /// Sets [`PpoConfig::candle_autograd`].
    candle_autograd: bool,
}

impl PpoConfig {
    /// Sets [`PpoConfig::action_units`].
    pub fn action_units(mut self, units: ActionUnits) -> Self {
        self.action_units = units;
        self
    }
    /// Sets [`PpoConfig::log_std_init`]: one value (`-0.5`) or one per dimension (`vec![…]`).
    pub fn log_std_init(mut self, v: impl Into<LogStdInit>) -> Self {
        self.log_std_init = v.into();
        self
    }

    /// rl-zoo's tuned Pendulum-v1 settings (γ 0.9, λ 0.95, lr 1e-3, 10 epochs, minibatch 64, clip 0.2),
    /// with σ₀ = 1 N·m as in SB3 (log σ = ln ½ in the normalised action space of a ±2 N·m torque).
    pub fn pendulum() -> Self {
        Self::default()
            .gamma(0.9)
            .gae_lambda(0.95)
            .learning_rate(1e-3)
            .epochs(10)
            .minibatch_size(64)
            .clip_coef(0.2)
            .log_std_init(-std::f32::consts::LN_2)
    }

    /// Checks the values for consistency.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::Config(m.to_string()));
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("hidden must list at least one non-zero width");
        }
        if self.hidden.len() > MAX_LAYERS {
            return Err(Error::Config(format!("hidden: {} layers exceed the limit of {MAX_LAYERS}", self.hidden.len())));
        }
        if let Some((i, h)) = self.hidden.iter().enumerate().find(|(_, &h)| h > MAX_WIDTH) {
            return Err(Error::Config(format!("hidden[{i}]: width {h} exceeds the limit of {MAX_WIDTH}")));
        }
        // The hidden-to-hidden layers of the actor and the critic; the input and head layers are added
        // once obs_dim and act_dim are known (`ModelDims::validate`). Cannot overflow: widths ≤ 2^20.
        let between: usize = self.hidden.windows(2).map(|w| 2 * (w[0] * w[1] + w[1])).sum();
        if between > MAX_PARAMETERS {
            return Err(Error::Config(format!(
                "hidden: the hidden layers alone have {between} parameters, more than the limit of {MAX_PARAMETERS}"
            )));
        }
        if self.input_gain.as_ref().is_some_and(|g| g.iter().any(|x| !(x.is_finite() && *x != 0.0))) {
            return bad("input_gain must be finite and non-zero");
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.gae_lambda) {
            return bad("gamma and gae_lambda must lie in [0, 1]");
        }
        if !positive(self.learning_rate) || !positive(self.adam_eps) {
            return bad("learning_rate and adam_eps must be positive");
        }
        if self.epochs == 0 || self.minibatch_size == 0 {
            return bad("epochs and minibatch_size must be positive");
        }
        if ![self.clip_coef, self.max_grad_norm, self.obs_clip].iter().all(|&x| positive(x as f64)) {
            return bad("clip_coef, max_grad_norm and obs_clip must be positive");
        }
        if matches!(self.clip_vloss, Some(c) if !positive(c as f64)) || matches!(self.target_kl, Some(k) if !positive(k as f64)) {
            return bad("clip_vloss and target_kl must be positive when set");
        }
        if matches!(self.lr_schedule, LrSchedule::Linear { total_updates: 0 }) {
            return bad("LrSchedule::Linear needs total_updates > 0");
        }
        if !self.log_std_init.all_finite() || !self.vf_coef.is_finite() || !self.ent_coef.is_finite() {
            return bad("log_std_init, vf_coef and ent_coef must be finite");
        }
        Ok(())
    }
}

/// Finite and > 0 (false for NaN).
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

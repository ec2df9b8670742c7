//! Serde configuration structs (`deny_unknown_fields`, every field defaulted) so that an experiment RON file can
//! embed them.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::limits::{MAX_CONV_GATHER, MAX_EPISODES, MAX_NUM_ENVS, MAX_PARAMETERS, MAX_SAMPLES_PER_CLASS, MAX_WINDOW};

/// A [`Error::Config`] naming `field`.
fn config_err(field: &str, msg: impl Into<String>) -> Error {
    Error::Config { field: field.into(), msg: msg.into() }
}

/// `value` of `field` must be > 0.
fn positive(field: &str, value: usize) -> Result<()> {
    if value == 0 {
        return Err(config_err(field, "must be > 0"));
    }
    Ok(())
}

/// `value` of `field` must be at most `limit` (one of the [`crate::limits`]).
fn at_most(field: &str, value: usize, limit: usize) -> Result<()> {
    if value > limit {
        return Err(config_err(field, format!("{value} exceeds the limit of {limit}")));
    }
    Ok(())
}

/// Checks an env count against [`MAX_NUM_ENVS`] (field `num_envs`).
pub(crate) fn check_num_envs(num_envs: usize) -> Result<()> {
    positive("num_envs", num_envs)?;
    at_most("num_envs", num_envs, MAX_NUM_ENVS)
}

/// One 1-D convolution layer over the laser beams (channels-last, no padding, ReLU).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConvLayer {
    /// Output channels.
    pub channels: usize,
    /// Kernel size (beams).
    pub kernel: usize,
    /// Stride (beams).
    pub stride: usize,
}

impl Default for ConvLayer {
    fn default() -> Self {
        Self { channels: 8, kernel: 5, stride: 2 }
    }
}

/// What history the encoder (and therefore φ) sees at step `t`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum HistoryMode {
    /// The last `window` states `s_{t-window+1..=t}`, run through the LSTM from a zero state (the paper's "step
    /// size 25"). Before the episode has `window` states the window is left-padded by repeating the first state.
    /// Online cost: one encoder feature step plus `window` LSTM recurrences per env step.
    #[default]
    Window,
    /// The whole prefix `s_1..=s_t` (the paper's `R_MN(s_1, …, s_t)`, Algorithm 2's queue): the LSTM state is
    /// carried from the episode start. Online cost: one encoder step (O(1)).
    Episode,
}

/// Encoder (Fig. 3 of the paper, our choice of sizes): per-state scan CNN + goal MLP → LSTM.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderConfig {
    /// Laser beams per scan.
    pub n_beams: usize,
    /// Extra per-step features: `[goal distance (m), goal bearing (rad), …]`.
    pub n_extra: usize,
    /// Window length (states) in [`HistoryMode::Window`] mode.
    pub window: usize,
    /// Window or whole-episode history.
    pub history: HistoryMode,
    /// Convolutions over the scan, applied in order.
    pub conv: Vec<ConvLayer>,
    /// Width of the dense layer after the convolutions.
    pub scan_features: usize,
    /// Width of the goal (distance/bearing) branch.
    pub goal_features: usize,
    /// LSTM units (the embedding width).
    pub lstm_hidden: usize,
    /// Ranges are clamped to `[min_range, max_range]` metres before normalisation.
    pub min_range: f32,
    /// See `min_range`.
    pub max_range: f32,
    /// Goal distance is divided by this (metres).
    pub goal_scale: f32,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        Self {
            n_beams: 90,
            n_extra: 2,
            window: 25,
            history: HistoryMode::Window,
            conv: vec![ConvLayer { channels: 8, kernel: 5, stride: 2 }, ConvLayer { channels: 16, kernel: 5, stride: 2 }],
            scan_features: 64,
            goal_features: 16,
            lstm_hidden: 128,
            min_range: 0.1,
            max_range: 10.0,
            goal_scale: 10.0,
        }
    }
}

impl EncoderConfig {
    /// Checks sizes; returns the beam count after each convolution.
    pub fn validate(&self) -> Result<Vec<usize>> {
        let bad = |field: &str, msg: String| Err(Error::Config { field: field.into(), msg });
        if self.n_beams == 0 {
            return bad("n_beams", "must be > 0".into());
        }
        if self.n_extra == 0 {
            return bad("n_extra", "must be > 0 (goal distance, bearing, …)".into());
        }
        if self.window == 0 {
            return bad("window", "must be > 0".into());
        }
        positive("lstm_hidden", self.lstm_hidden)?;
        positive("scan_features", self.scan_features)?;
        positive("goal_features", self.goal_features)?;
        if !(self.min_range > 0.0 && self.max_range > self.min_range) {
            return bad("min_range/max_range", format!("need 0 < min < max, got {} {}", self.min_range, self.max_range));
        }
        if self.goal_scale.is_nan() || self.goal_scale <= 0.0 {
            return bad("goal_scale", "must be > 0".into());
        }
        if self.window > MAX_WINDOW {
            return bad("window", format!("{} exceeds the limit of {MAX_WINDOW} states", self.window));
        }
        let mut lens = Vec::new();
        let mut l = self.n_beams;
        let mut gather = 0usize;
        for (i, c) in self.conv.iter().enumerate() {
            if c.channels == 0 || c.kernel == 0 || c.stride == 0 || c.kernel > l {
                return bad(&format!("conv[{i}]"), format!("channels/kernel/stride must be > 0 and kernel ≤ input width {l}"));
            }
            l = (l - c.kernel) / c.stride + 1;
            lens.push(l);
            gather = gather.saturating_add(l.saturating_mul(c.kernel));
            if gather > MAX_CONV_GATHER {
                return bad(&format!("conv[{i}]"), format!("output width × kernel summed over the layers exceeds {MAX_CONV_GATHER}"));
            }
        }
        match self.parameter_count() {
            None => return bad("encoder", "the layer sizes overflow: the parameter count does not fit in usize".into()),
            Some(n) if n > MAX_PARAMETERS => {
                let msg = format!("n_beams, n_extra, conv, scan_features, goal_features and lstm_hidden give {n} parameters, more than the limit of {MAX_PARAMETERS}");
                return bad("encoder", msg);
            }
            Some(_) => {}
        }
        Ok(lens)
    }

    /// Number of scalar parameters of the encoder this config builds (as [`crate::Encoder::new`] lays them
    /// out), computed without allocating; `None` when the sizes overflow or a convolution does not fit (see
    /// [`EncoderConfig::validate`]). Checkpoint loading compares it with the weights file before building.
    pub fn parameter_count(&self) -> Option<usize> {
        let (mut total, mut l, mut c_in) = (0usize, self.n_beams, 1usize);
        for c in &self.conv {
            if c.kernel == 0 || c.stride == 0 || c.kernel > l {
                return None;
            }
            let w = c.channels.checked_mul(c_in)?.checked_mul(c.kernel)?;
            total = total.checked_add(w)?.checked_add(c.channels)?;
            l = (l - c.kernel) / c.stride + 1;
            c_in = c.channels;
        }
        let dense = |out: usize, inp: usize| out.checked_mul(inp)?.checked_add(out);
        let flat = l.checked_mul(c_in)?;
        let g_in = if self.n_extra >= 2 { self.n_extra.checked_add(1)? } else { self.n_extra };
        let gates = self.lstm_hidden.checked_mul(4)?;
        let x_in = self.scan_features.checked_add(self.goal_features)?;
        total = total.checked_add(dense(self.scan_features, flat)?)?.checked_add(dense(self.goal_features, g_in)?)?;
        let lstm = gates.checked_mul(x_in)?.checked_add(gates.checked_mul(self.lstm_hidden)?)?.checked_add(gates)?;
        total.checked_add(lstm)
    }

    /// Width of the normalised goal-branch input: `[d/goal_scale, sin b, cos b, extras[2..]]` when `n_extra ≥ 2`,
    /// else `extras / goal_scale`.
    pub fn goal_inputs(&self) -> usize {
        if self.n_extra >= 2 {
            self.n_extra + 1
        } else {
            self.n_extra
        }
    }
}

/// Matching-network model configuration (what a checkpoint's `.ron` holds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MnConfig {
    /// The encoder.
    pub encoder: EncoderConfig,
    /// Support examples per class (the paper: 20, i.e. 2-way 20-shot).
    pub n_shot: usize,
    /// Optional softmax temperature multiplying the cosine (None = the paper's plain cosine; φ then stays in
    /// ≈ [1/(1+e²), e²/(1+e²)] ≈ [0.12, 0.88]).
    pub temperature: Option<f32>,
    /// Seed of the weight initialisation.
    pub seed: u64,
}

impl Default for MnConfig {
    fn default() -> Self {
        Self { encoder: EncoderConfig::default(), n_shot: 20, temperature: None, seed: 0 }
    }
}

impl MnConfig {
    /// Validates the configuration.
    pub fn validate(&self) -> Result<()> {
        self.encoder.validate()?;
        positive("n_shot", self.n_shot)?;
        at_most("n_shot", self.n_shot, MAX_SAMPLES_PER_CLASS)?;
        if let Some(t) = self.temperature {
            if !(t.is_finite() && t > 0.0) {
                return Err(Error::Config { field: "temperature".into(), msg: format!("must be finite and > 0, got {t}") });
            }
        }
        Ok(())
    }
}

/// Pre-training configuration (Algorithm 1, §4.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PretrainConfig {
    /// The model to build and train.
    pub model: MnConfig,
    /// Adam steps.
    pub iterations: usize,
    /// Adam learning rate (paper: 1e-4).
    pub lr: f64,
    /// 2-way n-shot episodes per Adam step (paper: batch size 20).
    pub episodes_per_batch: usize,
    /// Query windows per class per episode.
    pub queries_per_class: usize,
    /// Each iteration draws a fresh pool of this many trajectories per class, one window each, and forms its
    /// `episodes_per_batch` episodes as random support/query splits of the pool, so an iteration costs one
    /// encoder pass over `2·pool_per_class` windows instead of `episodes_per_batch·2·(n_shot+queries)`.
    /// 0 = independent episodes drawn from all trajectories.
    pub pool_per_class: usize,
    /// Log (and validate) every this many iterations (and after the last).
    pub log_every: usize,
    /// Held-out Pre-MAP for validation (leave-one-map-out); `None` = no validation.
    pub val_map: Option<String>,
    /// Fixed validation episodes evaluated at each log point.
    pub val_episodes: usize,
    /// Clip the global gradient norm to this value (`None` = no clipping).
    pub grad_clip: Option<f32>,
    /// Seed of episode sampling.
    pub seed: u64,
    /// Compute gradients with candle autograd instead of the [`crate::kernels`] (the slower reference
    /// path; results agree to float rounding, not bit for bit).
    pub candle_autograd: bool,
}

impl Default for PretrainConfig {
    fn default() -> Self {
        Self {
            model: MnConfig::default(),
            iterations: 200,
            lr: 1e-4,
            episodes_per_batch: 20,
            queries_per_class: 5,
            pool_per_class: 32,
            log_every: 10,
            val_map: None,
            val_episodes: 8,
            grad_clip: Some(5.0),
            seed: 0,
            candle_autograd: false,
        }
    }
}

impl PretrainConfig {
    /// Validates the model and the sizes (before anything is allocated).
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        positive("episodes_per_batch", self.episodes_per_batch)?;
        at_most("episodes_per_batch", self.episodes_per_batch, MAX_EPISODES)?;
        positive("queries_per_class", self.queries_per_class)?;
        at_most("queries_per_class", self.queries_per_class, MAX_SAMPLES_PER_CLASS)?;
        at_most("pool_per_class", self.pool_per_class, MAX_SAMPLES_PER_CLASS)?;
        positive("log_every", self.log_every)?;
        at_most("val_episodes", self.val_episodes, MAX_EPISODES)
    }
}

/// Online scorer configuration (support policy of §5.1 and fine-tuning on L′, Algorithm 2 line 13).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScorerConfig {
    /// Fine-tuning Adam learning rate.
    pub lr: f64,
    /// Epochs run by [`crate::OnlinePotential::update`] (MN fine-tuning).
    pub epochs: usize,
    /// Query windows per class per fine-tuning episode (queries come from the new-map trajectories; 0 counts
    /// as 1).
    pub queries_per_class: usize,
    /// Episodes per fine-tuning Adam step (0 counts as 1).
    pub episodes_per_batch: usize,
    /// Gradient-norm clip during fine-tuning.
    pub grad_clip: Option<f32>,
    /// Cap on the new-map trajectories used as queries per epoch (a random subset; 0 = all of L′), to bound
    /// the cost of an update as L′ grows.
    pub max_queries_per_epoch: usize,
    /// Seed of support sampling and fine-tuning.
    pub seed: u64,
    /// Fine-tune and score with candle autograd instead of the [`crate::kernels`] (the slower reference
    /// path; results agree to float rounding, not bit for bit).
    pub candle_autograd: bool,
}

impl Default for ScorerConfig {
    fn default() -> Self {
        Self {
            lr: 1e-4,
            epochs: 3,
            queries_per_class: 5,
            episodes_per_batch: 4,
            grad_clip: Some(5.0),
            max_queries_per_epoch: 0,
            seed: 0,
            candle_autograd: false,
        }
    }
}

impl ScorerConfig {
    /// Validates the sizes (before a scorer allocates anything).
    pub fn validate(&self) -> Result<()> {
        at_most("queries_per_class", self.queries_per_class, MAX_SAMPLES_PER_CLASS)?;
        at_most("episodes_per_batch", self.episodes_per_batch, MAX_EPISODES)
    }
}

/// CAML baseline model configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CamlConfig {
    /// The encoder (same architecture as the MN's).
    pub encoder: EncoderConfig,
    /// Seed of the weight initialisation.
    pub seed: u64,
}

impl CamlConfig {
    /// Validates the encoder (the classifier head adds `2·lstm_hidden + lstm_hidden + 2` parameters).
    pub fn validate(&self) -> Result<()> {
        self.encoder.validate()?;
        Ok(())
    }
}

/// CAML meta-training (first-order MAML over per-Pre-MAP tasks) and adaptation configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CamlTrainConfig {
    /// The model to build and meta-train.
    pub model: CamlConfig,
    /// Meta (outer) Adam steps.
    pub iterations: usize,
    /// Tasks per meta step.
    pub meta_batch: usize,
    /// Positive windows in an inner-loop support set (CAML: K = 5); queries use K more per class.
    pub k_shot: usize,
    /// Negative windows subsampled into the inner-loop support (0 = positives only).
    pub support_negatives: usize,
    /// Inner SGD steps during meta-training (1–5).
    pub inner_steps: usize,
    /// Inner SGD learning rate.
    pub inner_lr: f64,
    /// Outer Adam learning rate.
    pub meta_lr: f64,
    /// SGD steps when adapting to a new map.
    pub adapt_steps: usize,
    /// Log every this many meta steps.
    pub log_every: usize,
    /// Held-out Pre-MAP for validation (`None` = none).
    pub val_map: Option<String>,
    /// Validation tasks per log point.
    pub val_tasks: usize,
    /// Outer gradient-norm clip.
    pub grad_clip: Option<f32>,
    /// Seed of task sampling.
    pub seed: u64,
    /// Meta-train, adapt and score with candle autograd instead of the [`crate::kernels`] (the slower reference
    /// path; results agree to float rounding, not bit for bit).
    pub candle_autograd: bool,
}

impl Default for CamlTrainConfig {
    fn default() -> Self {
        Self {
            model: CamlConfig::default(),
            iterations: 200,
            meta_batch: 8,
            k_shot: 5,
            support_negatives: 5,
            inner_steps: 1,
            inner_lr: 0.01,
            meta_lr: 1e-3,
            adapt_steps: 10,
            log_every: 10,
            val_map: None,
            val_tasks: 8,
            grad_clip: Some(5.0),
            seed: 0,
            candle_autograd: false,
        }
    }
}

impl CamlTrainConfig {
    /// Validates the model and the sizes (before anything is allocated).
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        positive("meta_batch", self.meta_batch)?;
        at_most("meta_batch", self.meta_batch, MAX_EPISODES)?;
        positive("k_shot", self.k_shot)?;
        at_most("k_shot", self.k_shot, MAX_SAMPLES_PER_CLASS)?;
        at_most("support_negatives", self.support_negatives, MAX_SAMPLES_PER_CLASS)?;
        positive("log_every", self.log_every)?;
        at_most("val_tasks", self.val_tasks, MAX_EPISODES)
    }
}

//! The PPO agent: acting, value estimates and the clipped-surrogate update.

use candle_core::{Device, Tensor, Var};
use candle_nn::VarMap;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::buffer::{Batch, RolloutBuffer};
use crate::config::{KlStop, LrSchedule, PpoConfig};
use crate::error::{check_finite, check_rows};
use crate::fast::{gaussian_entropy, gaussian_log_prob, FastActorCritic};
use crate::grad::{loss_and_grad, Coefs, MbOut, Scratch};
use crate::model::{init_params, var_builder, varmap_from_flat, ActorCritic, ModelDims};
use crate::normalize::RunningMeanStd;
use crate::optim::{clip_grad_norm, Adam};
use crate::space::ActionSpace;
use crate::{Error, Result};

const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;
/// Stream of the shuffling RNG, so it never overlaps the init RNG of the same seed.
pub(crate) const SHUFFLE_STREAM: u64 = 1;

/// What [`PpoAgent::act`] returns for a batch of observations.
#[derive(Clone, Debug, PartialEq)]
pub struct ActOutput {
    /// Actions in the environment's box (clipped, and affinely mapped from the normalised box), `rows × act_dim`.
    pub actions: Vec<f32>,
    /// Unclipped Gaussian samples in [`PpoConfig::action_units`]: store these in the buffer.
    pub raw_actions: Vec<f32>,
    /// log π(raw_action | obs), one per row.
    pub log_probs: Vec<f32>,
    /// V(obs), one per row.
    pub values: Vec<f32>,
}

/// Diagnostics of one [`PpoAgent::update`] (means over its minibatches).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// Clipped-surrogate policy loss.
    pub policy_loss: f32,
    /// Value loss (½ MSE, clipped if configured).
    pub value_loss: f32,
    /// Policy entropy.
    pub entropy: f32,
    /// Approximate KL(old ‖ new), the (r − 1) − log r estimator.
    pub approx_kl: f32,
    /// Fraction of samples whose ratio left [1 − ε, 1 + ε].
    pub clip_fraction: f32,
    /// Explained variance of the old values w.r.t. the returns.
    pub explained_variance: f32,
    /// Gradient norm before clipping.
    pub grad_norm: f32,
    /// Learning rate used.
    pub learning_rate: f64,
    /// Epochs run (fewer than configured after a `target_kl` stop).
    pub epochs: usize,
    /// Minibatch steps taken.
    pub minibatches: usize,
    /// Samples in the buffer.
    pub samples: usize,
    /// Whether `target_kl` stopped the update before its last epoch.
    pub stopped_early: bool,
    /// log σ per action dimension after the update.
    pub log_std: Vec<f32>,
}

/// A PPO learner for continuous actions in a box.
pub struct PpoAgent {
    pub(crate) cfg: PpoConfig,
    pub(crate) dims: ModelDims,
    pub(crate) space: ActionSpace,
    /// Master copy of all parameters, canonical order (see [`ModelDims::param_specs`]).
    pub(crate) params: Vec<f32>,
    pub(crate) vars: Vec<Var>,
    _varmap: VarMap,
    model: ActorCritic,
    fast: FastActorCritic,
    pub(crate) adam: Adam,
    pub(crate) obs_rms: Option<RunningMeanStd>,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) updates: u64,
    pub(crate) env_steps: u64,
    /// What the observation's features are, as the caller describes them (see
    /// [`PpoAgent::set_input_layout`]); saved with the checkpoint.
    pub(crate) input_layout: Option<String>,
}

impl std::fmt::Debug for PpoAgent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PpoAgent")
            .field("dims", &self.dims)
            .field("space", &self.space)
            .field("updates", &self.updates)
            .field("env_steps", &self.env_steps)
            .finish_non_exhaustive()
    }
}

impl PpoAgent {
    /// A freshly initialised agent for `obs_dim`-wide observations and actions in `space`.
    /// Weights come from a ChaCha RNG seeded with `cfg.seed`, so equal seeds give equal agents.
    pub fn new(obs_dim: usize, space: ActionSpace, cfg: PpoConfig) -> Result<Self> {
        cfg.validate()?;
        space.validate()?;
        if obs_dim == 0 {
            return Err(Error::Config("obs_dim must be positive".into()));
        }
        let dims = ModelDims { obs_dim, act_dim: space.dim(), hidden: cfg.hidden.clone(), activation: cfg.activation };
        dims.validate()?;
        let log_std = cfg.log_std_init.for_dims(dims.act_dim)?;
        let mut init_rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let params = init_params(&dims, &log_std, &mut init_rng);
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng.set_stream(SHUFFLE_STREAM);
        let obs_rms = cfg.normalize_obs.then(|| RunningMeanStd::new(obs_dim));
        Self::from_parts(cfg, dims, space, params, None, obs_rms, rng, 0, 0)
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_parts(
        cfg: PpoConfig,
        dims: ModelDims,
        space: ActionSpace,
        params: Vec<f32>,
        adam: Option<Adam>,
        obs_rms: Option<RunningMeanStd>,
        rng: ChaCha8Rng,
        updates: u64,
        env_steps: u64,
    ) -> Result<Self> {
        if let Some(g) = cfg.input_gain.as_ref().filter(|g| g.len() != dims.obs_dim) {
            return Err(Error::Config(format!("input_gain lists {} values for {} observation features", g.len(), dims.obs_dim)));
        }
        let (varmap, vars) = varmap_from_flat(&dims, &params)?;
        let model = ActorCritic::new(var_builder(&varmap), &dims)?;
        let fast = FastActorCritic::from_flat(&dims, &params);
        let adam = adam.unwrap_or_else(|| Adam::new(params.len(), cfg.adam_eps as f32));
        Ok(Self {
            cfg,
            dims,
            space,
            params,
            vars,
            _varmap: varmap,
            model,
            fast,
            adam,
            obs_rms,
            rng,
            updates,
            env_steps,
            input_layout: None,
        })
    }

    /// Records what the `obs_dim` input features are (an opaque description, e.g. an env's
    /// observation options): a checkpoint keeps it, so that a loader can refuse a policy whose
    /// inputs mean something else even when their number matches. `None`: undescribed.
    pub fn set_input_layout(&mut self, layout: Option<String>) {
        self.input_layout = layout;
    }

    /// The layout recorded with [`PpoAgent::set_input_layout`] (or loaded with the checkpoint).
    pub fn input_layout(&self) -> Option<&str> {
        self.input_layout.as_deref()
    }

    /// The configuration.
    pub fn config(&self) -> &PpoConfig {
        &self.cfg
    }
    /// Network widths.
    pub fn dims(&self) -> &ModelDims {
        &self.dims
    }
    /// The action box.
    pub fn action_space(&self) -> &ActionSpace {
        &self.space
    }
    /// Number of updates done so far.
    pub fn num_updates(&self) -> u64 {
        self.updates
    }
    /// Environment steps consumed by updates so far.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }
    /// All parameters, flattened in canonical order.
    pub fn params(&self) -> &[f32] {
        &self.params
    }
    /// The candle model (shares its weights with the agent).
    pub fn model(&self) -> &ActorCritic {
        &self.model
    }
    /// Observation-normalisation statistics, if enabled.
    pub fn obs_stats(&self) -> Option<&RunningMeanStd> {
        self.obs_rms.as_ref()
    }
    /// The Adam state (moments and step count).
    pub fn optimizer(&self) -> &Adam {
        &self.adam
    }
    /// Current log σ (in [`PpoConfig::action_units`]).
    pub fn log_std(&self) -> &[f32] {
        &self.fast.log_std
    }

    /// Learning rate the next update will use.
    pub fn learning_rate(&self) -> f64 {
        match self.cfg.lr_schedule {
            LrSchedule::Constant => self.cfg.learning_rate,
            LrSchedule::Linear { total_updates } => {
                let frac = 1.0 - (self.updates as f64 / total_updates as f64);
                self.cfg.learning_rate * frac.max(0.0)
            }
        }
    }

    /// Checks a batch of raw observations and applies the (frozen) normalisation, then
    /// [`PpoConfig::input_gain`].
    pub fn normalize_obs(&self, obs: &[f32]) -> Result<Vec<f32>> {
        check_rows("observations", obs, self.dims.obs_dim)?;
        check_finite("observations", obs)?;
        let mut out = Vec::with_capacity(obs.len());
        match &self.obs_rms {
            Some(rms) => rms.normalize_into(obs, self.cfg.obs_clip, &mut out),
            None => out.extend_from_slice(obs),
        }
        if let Some(gain) = &self.cfg.input_gain {
            for row in out.chunks_exact_mut(self.dims.obs_dim) {
                row.iter_mut().zip(gain).for_each(|(x, g)| *x *= g);
            }
        }
        Ok(out)
    }

    /// Samples actions for a batch of observations (`rows × obs_dim`, raw).
    pub fn act<R: Rng + ?Sized>(&self, obs: &[f32], rng: &mut R) -> Result<ActOutput> {
        let x = self.normalize_obs(obs)?;
        let means = self.fast.means(&x);
        let values = self.fast.values(&x);
        let ls = &self.fast.log_std;
        let d = ls.len();
        let mut raw = Vec::with_capacity(means.len());
        for (k, &m) in means.iter().enumerate() {
            let eps: f32 = rng.sample(StandardNormal);
            raw.push(m + ls[k % d].exp() * eps);
        }
        let log_probs = raw.chunks_exact(d).zip(means.chunks_exact(d)).map(|(u, m)| gaussian_log_prob(u, m, ls)).collect();
        Ok(ActOutput { actions: self.space.raw_to_env(&raw, self.cfg.action_units), raw_actions: raw, log_probs, values })
    }

    /// The mean action (clipped and mapped to the box) for each observation row: for evaluation.
    pub fn act_deterministic(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let x = self.normalize_obs(obs)?;
        Ok(self.space.raw_to_env(&self.fast.means(&x), self.cfg.action_units))
    }

    /// Gaussian means in [`PpoConfig::action_units`] (before clipping and mapping), `rows × act_dim`.
    pub fn policy_mean(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let x = self.normalize_obs(obs)?;
        Ok(self.fast.means(&x))
    }

    /// V(obs) for each observation row (raw observations).
    pub fn value(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let x = self.normalize_obs(obs)?;
        Ok(self.fast.values(&x))
    }

    /// log π(raw | obs) for each row.
    pub fn log_prob(&self, obs: &[f32], raw_actions: &[f32]) -> Result<Vec<f32>> {
        let x = self.normalize_obs(obs)?;
        let rows = x.len() / self.dims.obs_dim;
        let d = self.dims.act_dim;
        if raw_actions.len() != rows * d {
            return Err(Error::LengthMismatch { what: "raw_actions", expected: rows * d, got: raw_actions.len() });
        }
        let means = self.fast.means(&x);
        let ls = &self.fast.log_std;
        Ok(raw_actions.chunks_exact(d).zip(means.chunks_exact(d)).map(|(u, m)| gaussian_log_prob(u, m, ls)).collect())
    }

    /// Entropy of the current policy (state-independent).
    pub fn entropy(&self) -> f32 {
        gaussian_entropy(&self.fast.log_std)
    }

    /// One PPO update from a finished buffer: GAE, then K epochs of shuffled minibatch steps.
    /// Observation statistics (if enabled) are refreshed from the buffer afterwards, so the
    /// normalisation a rollout was collected with is the one its update trains with.
    pub fn update(&mut self, buffer: &RolloutBuffer) -> Result<UpdateStats> {
        if buffer.obs_dim() != self.dims.obs_dim || buffer.act_dim() != self.dims.act_dim {
            return Err(Error::Buffer(format!(
                "buffer is for obs_dim {} / act_dim {}, agent for {} / {}",
                buffer.obs_dim(),
                buffer.act_dim(),
                self.dims.obs_dim,
                self.dims.act_dim
            )));
        }
        // GAE with terminated = no bootstrap, truncated = bootstrap with V(s_T).
        let mut batch = buffer.compute_gae(self.cfg.gamma, self.cfg.gae_lambda)?;
        batch.obs = self.normalize_obs(&batch.obs)?;
        let n = batch.len();
        let lr = self.learning_rate();
        let mut acc = UpdateStats { learning_rate: lr, samples: n, ..Default::default() };
        // A failed update (diverged loss) leaves the agent exactly as it was.
        let saved = (self.params.clone(), self.adam.clone(), self.rng.clone());
        if let Err(e) = self.run_epochs(&batch, lr, &mut acc) {
            (self.params, self.adam, self.rng) = saved;
            self.sync_vars()?;
            return Err(e);
        }
        let m = acc.minibatches.max(1) as f32;
        for x in
            [&mut acc.policy_loss, &mut acc.value_loss, &mut acc.entropy, &mut acc.approx_kl, &mut acc.clip_fraction, &mut acc.grad_norm]
        {
            *x /= m;
        }
        acc.explained_variance = explained_variance(&batch.values, &batch.returns);
        self.fast = FastActorCritic::from_flat(&self.dims, &self.params);
        acc.log_std = self.fast.log_std.clone();
        self.sync_vars()?;
        if let Some(rms) = &mut self.obs_rms {
            for o in buffer.observations() {
                rms.update(o);
            }
        }
        self.updates += 1;
        self.env_steps += n as u64;
        Ok(acc)
    }

    /// K epochs of shuffled minibatch steps over `batch`, accumulating statistics into `acc`.
    fn run_epochs(&mut self, batch: &Batch, lr: f64, acc: &mut UpdateStats) -> Result<()> {
        let n = batch.len();
        let mut idx: Vec<usize> = (0..n).collect();
        let mut mb = Batch::default();
        let mut grads = vec![0.0f32; self.params.len()];
        let mut scratch = Scratch::default();
        let coefs = Coefs {
            clip_coef: self.cfg.clip_coef,
            clip_vloss: self.cfg.clip_vloss,
            vf_coef: self.cfg.vf_coef,
            ent_coef: self.cfg.ent_coef,
        };
        // SB3's check: a minibatch whose KL is past 1.5 × target_kl is not applied, and the update ends.
        let minibatch_kl_limit = match (self.cfg.kl_stop, self.cfg.target_kl) {
            (KlStop::Minibatch, Some(t)) => Some(1.5 * t),
            _ => None,
        };
        for epoch in 0..self.cfg.epochs {
            // Fresh shuffle every epoch: minibatches are decorrelated samples of the rollout.
            shuffle(&mut idx, &mut self.rng);
            let mut epoch_kl = 0.0;
            let mut epoch_mbs = 0;
            for chunk in idx.chunks(self.cfg.minibatch_size) {
                mb.gather_from(batch, chunk, self.dims.obs_dim, self.dims.act_dim, self.cfg.norm_adv);
                let step = if self.cfg.candle_autograd {
                    self.minibatch_step(&mb, lr, minibatch_kl_limit)?
                } else {
                    self.fused_minibatch_step(&mb, lr, coefs, &mut grads, &mut scratch, minibatch_kl_limit)?
                };
                let Some(s) = step else {
                    acc.stopped_early = true;
                    acc.epochs += 1;
                    return Ok(());
                };
                acc.policy_loss += s.policy_loss;
                acc.value_loss += s.value_loss;
                acc.entropy += s.entropy;
                acc.approx_kl += s.approx_kl;
                acc.clip_fraction += s.clip_fraction;
                acc.grad_norm += s.grad_norm;
                acc.minibatches += 1;
                epoch_kl += s.approx_kl;
                epoch_mbs += 1;
            }
            acc.epochs += 1;
            // Early stop: the policy moved further than the trust region we want.
            let epoch_check = self.cfg.kl_stop == KlStop::EpochMean;
            if epoch_check && matches!(self.cfg.target_kl, Some(t) if epoch_kl / epoch_mbs as f32 > t) {
                acc.stopped_early = epoch + 1 < self.cfg.epochs;
                break;
            }
        }
        Ok(())
    }

    /// Hand-written loss + backward ([`crate::grad`]), global grad-norm clip and Adam step;
    /// `None` (and no step) when the minibatch's approximate KL is past `kl_limit`.
    #[allow(clippy::too_many_arguments)]
    fn fused_minibatch_step(
        &mut self,
        mb: &Batch,
        lr: f64,
        coefs: Coefs,
        grads: &mut [f32],
        scratch: &mut Scratch,
        kl_limit: Option<f32>,
    ) -> Result<Option<UpdateStats>> {
        let out = loss_and_grad(&self.dims, &self.params, mb, coefs, grads, scratch);
        if !out.loss.is_finite() {
            return Err(Error::Diverged(format!("loss is {}", out.loss)));
        }
        if kl_limit.is_some_and(|limit| out.approx_kl > limit) {
            return Ok(None);
        }
        let grad_norm = self.clip_and_step(grads, lr)?;
        Ok(Some(minibatch_stats(&out, grad_norm)))
    }

    /// Loss, candle autograd backward, global grad-norm clip and Adam step on one minibatch
    /// (`None` past `kl_limit`, as [`PpoAgent::fused_minibatch_step`]).
    fn minibatch_step(&mut self, mb: &Batch, lr: f64, kl_limit: Option<f32>) -> Result<Option<UpdateStats>> {
        let (out, mut flat) = self.candle_loss_and_grad(mb)?;
        if !out.loss.is_finite() {
            return Err(Error::Diverged(format!("loss is {}", out.loss)));
        }
        if kl_limit.is_some_and(|limit| out.approx_kl > limit) {
            return Ok(None);
        }
        let grad_norm = self.clip_and_step(&mut flat, lr)?;
        self.sync_vars()?;
        Ok(Some(minibatch_stats(&out, grad_norm)))
    }

    /// The minibatch loss and its gradient (canonical flat order) through candle autograd.
    pub(crate) fn candle_loss_and_grad(&self, mb: &Batch) -> Result<(MbOut, Vec<f32>)> {
        let dev = &Device::Cpu;
        let (b, ad) = (mb.log_probs.len(), self.dims.act_dim);
        let obs = Tensor::from_slice(&mb.obs, (b, self.dims.obs_dim), dev)?;
        let act = Tensor::from_slice(&mb.raw_actions, (b, ad), dev)?;
        let old_logp = Tensor::from_slice(&mb.log_probs, b, dev)?;
        let adv = Tensor::from_slice(&mb.advantages, b, dev)?;
        let ret = Tensor::from_slice(&mb.returns, b, dev)?;

        let (mean, value) = self.model.forward(&obs)?;
        let log_std = self.model.log_std();
        // log N(u; μ, σ) = −½ Σ ((u − μ)/σ)² − Σ log σ − d/2 · ln 2π (σ does not depend on the state).
        let z = (act - mean)?.broadcast_mul(&log_std.neg()?.exp()?)?;
        let log_std_sum = log_std.sum_all()?;
        let new_logp = (z.sqr()?.sum(1)? * -0.5)?.broadcast_sub(&(&log_std_sum + ad as f64 * HALF_LN_2PI)?)?;
        let log_ratio = (new_logp - old_logp)?;
        let ratio = log_ratio.exp()?;
        // Clipped surrogate: pessimistic bound of the unclipped and clipped objectives.
        let c = self.cfg.clip_coef as f64;
        let pg1 = (&adv * &ratio)?;
        let pg2 = (&adv * ratio.clamp(1.0 - c, 1.0 + c)?)?;
        let pg_loss = pg1.minimum(&pg2)?.mean_all()?.neg()?;
        // Value loss: ½ MSE, optionally clipped around the old estimate to limit value jumps.
        let v_loss = match self.cfg.clip_vloss {
            None => ((&value - &ret)?.sqr()?.mean_all()? * 0.5)?,
            Some(vc) => {
                let old_v = Tensor::from_slice(&mb.values, b, dev)?;
                let v_clipped = (&old_v + (&value - &old_v)?.clamp(-vc, vc)?)?;
                let l1 = (&value - &ret)?.sqr()?;
                let l2 = (v_clipped - &ret)?.sqr()?;
                (l1.maximum(&l2)?.mean_all()? * 0.5)?
            }
        };
        // Entropy of a diagonal Gaussian is Σ log σ + d/2 · ln 2πe: no sampling needed.
        let entropy = (log_std_sum + ad as f64 * (HALF_LN_2PI + 0.5))?;
        let loss = ((&pg_loss - (&entropy * self.cfg.ent_coef as f64)?)? + (&v_loss * self.cfg.vf_coef as f64)?)?;

        let grads = loss.backward()?;
        let mut flat = Vec::with_capacity(self.params.len());
        for var in &self.vars {
            match grads.get(var.as_tensor()) {
                Some(g) => flat.extend(g.flatten_all()?.to_vec1::<f32>()?),
                None => flat.resize(flat.len() + var.elem_count(), 0.0),
            }
        }
        let r = ratio.to_vec1::<f32>()?;
        let lr_ = log_ratio.to_vec1::<f32>()?;
        let out = MbOut {
            loss: loss.to_scalar()?,
            policy_loss: pg_loss.to_scalar()?,
            value_loss: v_loss.to_scalar()?,
            entropy: entropy.to_scalar()?,
            approx_kl: r.iter().zip(&lr_).map(|(r, l)| (r - 1.0) - l).sum::<f32>() / b as f32,
            clip_fraction: r.iter().filter(|r| (*r - 1.0).abs() > self.cfg.clip_coef).count() as f32 / b as f32,
        };
        Ok((out, flat))
    }
}

impl PpoAgent {
    /// Clips `grads` (canonical order) to the global norm `max_grad_norm`, takes an Adam step with
    /// learning rate `lr` and writes the new weights into the candle variables. Returns the norm
    /// before clipping.
    pub fn apply_gradients(&mut self, grads: &mut [f32], lr: f64) -> Result<f32> {
        if grads.len() != self.params.len() {
            return Err(Error::LengthMismatch { what: "gradients", expected: self.params.len(), got: grads.len() });
        }
        let norm = self.clip_and_step(grads, lr)?;
        self.sync_vars()?;
        self.fast = FastActorCritic::from_flat(&self.dims, &self.params);
        Ok(norm)
    }

    fn clip_and_step(&mut self, grads: &mut [f32], lr: f64) -> Result<f32> {
        // Global grad-norm clip (0.5): bounds the step when a minibatch has outlier advantages or returns.
        let norm = clip_grad_norm(grads, self.cfg.max_grad_norm);
        if !norm.is_finite() {
            return Err(Error::Diverged(format!("gradient norm is {norm}")));
        }
        self.adam.step(&mut self.params, grads, lr as f32);
        Ok(norm)
    }

    /// Copies the master parameters into the candle variables.
    pub(crate) fn sync_vars(&self) -> Result<()> {
        let mut off = 0;
        for var in &self.vars {
            let n = var.elem_count();
            var.set(&Tensor::from_slice(&self.params[off..off + n], var.shape(), &Device::Cpu)?)?;
            off += n;
        }
        Ok(())
    }
}

/// Fisher-Yates shuffle driven by `rng`.
fn shuffle<R: Rng>(idx: &mut [usize], rng: &mut R) {
    for i in (1..idx.len()).rev() {
        let j = rng.random_range(0..=i);
        idx.swap(i, j);
    }
}

/// 1 − Var(returns − values) / Var(returns); NaN-free (0 when returns are constant).
pub fn explained_variance(values: &[f32], returns: &[f32]) -> f32 {
    let n = returns.len() as f64;
    if n < 2.0 {
        return 0.0;
    }
    let var = |xs: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = xs.collect();
        let m = v.iter().sum::<f64>() / n;
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n
    };
    let vr = var(&mut returns.iter().map(|&x| x as f64));
    if vr <= 0.0 {
        return 0.0;
    }
    let vd = var(&mut returns.iter().zip(values).map(|(&r, &v)| (r - v) as f64));
    (1.0 - vd / vr) as f32
}

/// The per-minibatch statistics both update paths report.
fn minibatch_stats(out: &MbOut, grad_norm: f32) -> UpdateStats {
    UpdateStats {
        policy_loss: out.policy_loss,
        value_loss: out.value_loss,
        entropy: out.entropy,
        approx_kl: out.approx_kl,
        clip_fraction: out.clip_fraction,
        grad_norm,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    /// The hand-written backward pass must give candle autograd's loss and gradient.
    #[test]
    fn fused_gradient_matches_candle_autograd() {
        use crate::model::Activation;
        for (clip_vloss, activation) in [(None, Activation::Relu), (Some(0.3), Activation::Relu), (Some(0.3), Activation::Tanh)] {
            let cfg = PpoConfig::default()
                .hidden(vec![16, 8])
                .activation(activation)
                .clip_vloss(clip_vloss)
                .ent_coef(0.01)
                .log_std_init(-0.3)
                .seed(3);
            let space = ActionSpace::new(vec![-1.0, 0.0], vec![1.0, 2.0]).unwrap();
            let mut agent = PpoAgent::new(5, space, cfg).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            // Perturb all weights (non-zero biases, a policy head that matters) and sync candle.
            for p in agent.params.iter_mut() {
                *p += rng.random_range(-0.3..0.3);
            }
            agent.sync_vars().unwrap();
            agent.fast = FastActorCritic::from_flat(&agent.dims, &agent.params);
            let b = 40;
            let obs: Vec<f32> = (0..b * 5).map(|_| rng.random_range(-2.0..2.0)).collect();
            let out = agent.act(&obs, &mut rng).unwrap();
            let mut mb = Batch {
                obs,
                raw_actions: out.raw_actions,
                // Spread the old log-probs so ratios fall on both sides of the clip range.
                log_probs: out.log_probs.iter().map(|l| l + rng.random_range(-0.5..0.5)).collect(),
                values: out.values.iter().map(|v| v + rng.random_range(-0.5..0.5)).collect(),
                advantages: (0..b).map(|_| rng.random_range(-2.0..2.0)).collect(),
                returns: (0..b).map(|_| rng.random_range(-2.0..2.0)).collect(),
            };
            mb.advantages[0] = 0.0;
            let (c_out, c_grad) = agent.candle_loss_and_grad(&mb).unwrap();
            let coefs = Coefs { clip_coef: 0.2, clip_vloss, vf_coef: 0.5, ent_coef: 0.01 };
            let mut g = vec![0.0; agent.params.len()];
            let f_out = loss_and_grad(&agent.dims, &agent.params, &mb, coefs, &mut g, &mut Scratch::default());
            assert!(c_out.clip_fraction > 0.2 && c_out.clip_fraction < 0.9, "test must exercise clipping: {c_out:?}");
            assert!((c_out.loss - f_out.loss).abs() < 1e-5, "{c_out:?} vs {f_out:?}");
            assert!((c_out.approx_kl - f_out.approx_kl).abs() < 1e-5);
            assert_eq!(c_out.clip_fraction, f_out.clip_fraction);
            let scale = c_grad.iter().fold(0.0f32, |m, x| m.max(x.abs()));
            assert!(scale > 1e-3);
            for (i, (a, b)) in c_grad.iter().zip(&g).enumerate() {
                assert!((a - b).abs() <= 1e-5 + 1e-4 * a.abs(), "grad {i}: candle {a} vs fused {b}");
            }
        }
    }
}

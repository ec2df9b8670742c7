//! CAML baseline (Xie et al. 2018; Table 1 of the paper): the same encoder as a binary success classifier
//! (layer norm + linear head on the embedding), meta-trained with first-order MAML over per-Pre-MAP tasks and
//! adapted to a new map with a few SGD steps on positives from that map.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use candle_core::{backprop::GradStore, Device, Tensor, Var};
use candle_nn::{Init, VarBuilder};
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::checkpoint;
use crate::config::{CamlConfig, CamlTrainConfig};
use crate::data::{Dataset, Sample, Trajectory};
use crate::encoder::{Encoder, OnlineEncoder};
use crate::episode::{EpisodePotential, FrozenHead};
use crate::error::{Error, Result};
use crate::kernels::{sigmoid_f32, FlatCaml, Workspace};
use crate::mn::copy_params;
use crate::nn::{
    adam, caml_head_logits, clip_grads, grad_store, param, read_params, seeded_var_builder, uniform_fan_in, vars_of, write_params, Params,
};
use crate::scorer::OnlinePotential;
use crate::train::{random_sample, History, LogEntry};

/// CAML classifier: `logit = w · LayerNorm(encoder(history)) + b`, `φ = σ(logit)`.
pub struct Caml {
    cfg: CamlConfig,
    encoder: Encoder,
    ln_w: Tensor,
    ln_b: Tensor,
    head_w: Tensor,
    head_b: Tensor,
    params: Params,
}

impl Caml {
    /// Builds the classifier from `vb` (names `encoder.*`, `ln.weight/bias`, `head.weight/bias`).
    pub fn new(cfg: &CamlConfig, vb: VarBuilder) -> Result<Self> {
        cfg.validate()?;
        let encoder = Encoder::new(&cfg.encoder, vb.pp("encoder"))?;
        let mut params = encoder.params().clone();
        let h = cfg.encoder.lstm_hidden;
        let ln_w = param(&vb, &mut params, "ln.weight", &[h], Init::Const(1.0))?;
        let ln_b = param(&vb, &mut params, "ln.bias", &[h], Init::Const(0.0))?;
        let head_w = param(&vb, &mut params, "head.weight", &[1, h], uniform_fan_in(h))?;
        let head_b = param(&vb, &mut params, "head.bias", &[1], Init::Const(0.0))?;
        Ok(Self { cfg: cfg.clone(), encoder, ln_w, ln_b, head_w, head_b, params })
    }

    /// Trainable classifier initialised from `cfg.seed`.
    pub fn seeded(cfg: &CamlConfig) -> Result<Self> {
        Self::new(cfg, seeded_var_builder(cfg.seed))
    }

    /// The configuration.
    pub fn config(&self) -> &CamlConfig {
        &self.cfg
    }

    /// The encoder.
    pub fn encoder(&self) -> &Encoder {
        &self.encoder
    }

    /// Named parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The current weights as the kernels' flat classifier (a copy).
    pub(crate) fn flat(&self) -> Result<FlatCaml> {
        Ok(FlatCaml::new(self.encoder.flat()?, self.head_values()?))
    }

    /// The head's values alone (`ln.weight`, `ln.bias`, `head.weight`, `head.bias`).
    pub(crate) fn head_values(&self) -> Result<Vec<Vec<f32>>> {
        read_params(&self.params[self.encoder.params().len()..])
    }

    /// Logits `[n]` from embeddings `[n, H]`.
    pub fn logits_from_embeddings(&self, emb: &Tensor) -> Result<Tensor> {
        caml_head_logits(emb, &self.ln_w, &self.ln_b, &self.head_w, &self.head_b)
    }

    /// Deep copies of the head's tensors (`ln.weight`, `ln.bias`, `head.weight`, `head.bias`):
    /// adaptation updates the variables in place.
    pub(crate) fn head_copy(&self) -> Result<[Tensor; 4]> {
        Ok([self.ln_w.copy()?, self.ln_b.copy()?, self.head_w.copy()?, self.head_b.copy()?])
    }

    /// Logits `[n]` of samples of `trajs`.
    pub fn logits(&self, trajs: &[Trajectory], samples: &[Sample]) -> Result<Tensor> {
        self.logits_from_embeddings(&self.encoder.encode_samples(trajs, samples)?)
    }

    /// Success probabilities of samples.
    pub fn predict(&self, trajs: &[Trajectory], samples: &[Sample]) -> Result<Vec<f32>> {
        Ok(candle_nn::ops::sigmoid(&self.logits(trajs, samples)?)?.to_vec1()?)
    }

    /// Saves weights + config (see [`crate::MatchingNetwork::save`]).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        checkpoint::save(path.as_ref(), &self.params, &self.cfg)
    }

    /// Loads a checkpoint written by [`Caml::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let cfg: CamlConfig = checkpoint::load_config(path)?;
        cfg.validate().map_err(|e| Error::Checkpoint { file: checkpoint::config_path(path), msg: e.to_string() })?;
        // Before building: a config far larger than its weights file must not allocate the model
        // (the encoder's count is a lower bound of the classifier's).
        checkpoint::check_weights_hold(path, cfg.encoder.parameter_count())?;
        let m = Self::seeded(&cfg)?;
        checkpoint::load_into(path, &m.params)?;
        Ok(m)
    }

    /// A new trainable copy with the same weights (separate variables).
    pub fn duplicate(&self) -> Result<Self> {
        let m = Self::seeded(&self.cfg)?;
        copy_params(&m.params, &self.params)?;
        Ok(m)
    }
}

/// Mean binary cross-entropy with logits (stable form) and accuracy.
pub(crate) fn bce(logits: &Tensor, y: &[f32]) -> Result<(Tensor, f32)> {
    let yt = Tensor::from_slice(y, y.len(), &Device::Cpu)?;
    let sp = (logits.abs()?.neg()?.exp()? + 1.0)?.log()?;
    let loss = ((logits.relu()? - (logits * &yt)?)? + sp)?.mean_all()?;
    let pred = logits.gt(0.0)?.to_dtype(candle_core::DType::F32)?;
    let acc = pred.eq(&yt)?.to_dtype(candle_core::DType::F32)?.mean_all()?.to_scalar::<f32>()?;
    Ok((loss, acc))
}

/// `steps` plain SGD steps on the support (inner loop / adaptation).
fn sgd_adapt(m: &Caml, vars: &[Var], trajs: &[Trajectory], s: &[Sample], y: &[f32], steps: usize, lr: f64) -> Result<()> {
    for _ in 0..steps {
        let (loss, _) = bce(&m.logits(trajs, s)?, y)?;
        let grads = loss.backward()?;
        for v in vars {
            if let Some(g) = grads.get(v.as_tensor()) {
                v.set(&(v.as_tensor() - g.affine(lr, 0.0)?)?)?;
            }
        }
    }
    Ok(())
}

/// [`sgd_adapt`] on the kernels.
#[allow(clippy::too_many_arguments)]
fn sgd_adapt_kernels(
    m: &mut FlatCaml,
    enc: &Encoder,
    trajs: &[Trajectory],
    s: &[Sample],
    y: &[f32],
    steps: usize,
    lr: f64,
    ws: &mut Workspace,
) -> Result<()> {
    let packed = enc.pack(trajs, s)?;
    for _ in 0..steps {
        let (_, _, grads) = m.loss_and_grads(&packed, y, ws)?;
        m.sgd_step(&grads, lr as f32);
    }
    Ok(())
}

struct Task {
    support: Vec<Sample>,
    support_y: Vec<f32>,
    query: Vec<Sample>,
    query_y: Vec<f32>,
}

fn sample_task(trajs: &[Trajectory], pos: &[usize], neg: &[usize], k: usize, n_neg: usize, rng: &mut ChaCha8Rng) -> Result<Task> {
    if pos.len() < 2 * k || neg.len() < n_neg + k {
        return Err(Error::EmptyClass(format!(
            "a CAML task needs {} successes and {} failures, map has {} / {}",
            2 * k,
            n_neg + k,
            pos.len(),
            neg.len()
        )));
    }
    let p: Vec<usize> = pos.choose_multiple(rng, 2 * k).copied().collect();
    let n: Vec<usize> = neg.choose_multiple(rng, n_neg + k).copied().collect();
    let mut t = Task { support: vec![], support_y: vec![], query: vec![], query_y: vec![] };
    for &i in &p[..k] {
        t.support.push(random_sample(trajs, i, rng));
        t.support_y.push(1.0);
    }
    for &i in &n[..n_neg] {
        t.support.push(random_sample(trajs, i, rng));
        t.support_y.push(0.0);
    }
    for &i in &p[k..] {
        t.query.push(random_sample(trajs, i, rng));
        t.query_y.push(1.0);
    }
    for &i in &n[n_neg..] {
        t.query.push(random_sample(trajs, i, rng));
        t.query_y.push(0.0);
    }
    Ok(t)
}

fn caml_eval(meta: &Caml, fast: &Caml, fvars: &[Var], trajs: &[Trajectory], tasks: &[Task], steps: usize, lr: f64) -> Result<(f32, f32)> {
    let (mut l, mut a) = (0f32, 0f32);
    for t in tasks {
        copy_params(&fast.params, &meta.params)?;
        sgd_adapt(fast, fvars, trajs, &t.support, &t.support_y, steps, lr)?;
        let (loss, acc) = bce(&fast.logits(trajs, &t.query)?, &t.query_y)?;
        l += loss.to_scalar::<f32>()?;
        a += acc;
    }
    let n = tasks.len().max(1) as f32;
    Ok((l / n, a / n))
}

fn caml_eval_kernels(meta: &Caml, trajs: &[Trajectory], tasks: &[Task], steps: usize, lr: f64, ws: &mut Workspace) -> Result<(f32, f32)> {
    let meta_flat = meta.flat()?;
    let (mut l, mut a) = (0f32, 0f32);
    for t in tasks {
        let mut fast = meta_flat.clone();
        sgd_adapt_kernels(&mut fast, meta.encoder(), trajs, &t.support, &t.support_y, steps, lr, ws)?;
        let (loss, acc, _) = fast.loss_and_grads(&meta.encoder().pack(trajs, &t.query)?, &t.query_y, ws)?;
        l += loss;
        a += acc;
    }
    let n = tasks.len().max(1) as f32;
    Ok((l / n, a / n))
}

/// Meta-trains CAML with first-order MAML: each task is one Pre-MAP (support: `k_shot` positives +
/// `support_negatives` negatives; query: `k_shot` more of each class, distinct trajectories); `inner_steps`
/// SGD steps on the support, then the query-loss gradient at the adapted weights is applied (averaged over
/// `meta_batch` tasks) to the meta weights with Adam. Trajectories on `val_map` are held out: validation adapts
/// with `adapt_steps` steps on the held-out map's support and reports query loss/accuracy.
pub fn meta_train(dataset: &Dataset, cfg: &CamlTrainConfig, mut progress: impl FnMut(&LogEntry)) -> Result<(Caml, History)> {
    cfg.validate()?;
    crate::nn::tune_allocator();
    dataset.validate(&cfg.model.encoder)?;
    let trajs = &dataset.trajectories;
    let mut tasks_by_map: HashMap<String, (Vec<usize>, Vec<usize>)> = HashMap::new();
    for (i, t) in trajs.iter().enumerate() {
        let e = tasks_by_map.entry(t.map.clone()).or_default();
        if t.success {
            e.0.push(i)
        } else {
            e.1.push(i)
        }
    }
    let val = match &cfg.val_map {
        Some(v) => Some(tasks_by_map.remove(v).ok_or_else(|| Error::Invalid(format!("validation map `{v}` not in the data set")))?),
        None => None,
    };
    type MapTasks = (String, (Vec<usize>, Vec<usize>));
    let mut maps: Vec<MapTasks> =
        tasks_by_map.into_iter().filter(|(_, (p, n))| p.len() >= 2 * cfg.k_shot && n.len() >= cfg.support_negatives + cfg.k_shot).collect();
    maps.sort_by(|a, b| a.0.cmp(&b.0));
    if maps.is_empty() {
        return Err(Error::EmptyClass("no training map has enough successes and failures for a CAML task".into()));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let meta = Caml::seeded(&cfg.model)?;
    let fast = meta.duplicate()?;
    let mvars = vars_of(&meta.params)?;
    let fvars = vars_of(&fast.params)?;
    let mut opt = adam(mvars.clone(), cfg.meta_lr)?;
    let mut workspace = (!cfg.candle_autograd).then(Workspace::default);
    let val_tasks: Vec<Task> = match &val {
        Some((p, n)) => {
            (0..cfg.val_tasks).map(|_| sample_task(trajs, p, n, cfg.k_shot, cfg.support_negatives, &mut rng)).collect::<Result<_>>()?
        }
        None => vec![],
    };
    let start = Instant::now();
    let mut history = History::default();
    let (mut sl, mut sa, mut k) = (0f32, 0f32, 0usize);
    for it in 1..=cfg.iterations {
        let (mut bl, mut ba) = (0f32, 0f32);
        let mut gs = GradStore::default();
        if let Some(ws) = workspace.as_mut() {
            // The same task draws as the candle branch below, with the kernels' gradients.
            let meta_flat = meta.flat()?;
            let mut acc: Vec<Vec<f32>> = meta_flat.values().iter().map(|p| vec![0.0; p.len()]).collect();
            for _ in 0..cfg.meta_batch {
                let (_, (p, n)) = &maps[rng.random_range(0..maps.len())];
                let task = sample_task(trajs, p, n, cfg.k_shot, cfg.support_negatives, &mut rng)?;
                let mut fast = meta_flat.clone();
                sgd_adapt_kernels(&mut fast, meta.encoder(), trajs, &task.support, &task.support_y, cfg.inner_steps, cfg.inner_lr, ws)?;
                let (loss, a, g) = fast.loss_and_grads(&meta.encoder().pack(trajs, &task.query)?, &task.query_y, ws)?;
                bl += loss;
                ba += a;
                for (s, g) in acc.iter_mut().zip(&g) {
                    s.iter_mut().zip(g).for_each(|(s, g)| *s += g);
                }
            }
            let scale = 1.0 / cfg.meta_batch as f32;
            acc.iter_mut().for_each(|g| g.iter_mut().for_each(|v| *v *= scale));
            gs = grad_store(&meta.params, &acc)?;
        } else {
            let mut acc: Vec<Option<Tensor>> = vec![None; mvars.len()];
            for _ in 0..cfg.meta_batch {
                let (_, (p, n)) = &maps[rng.random_range(0..maps.len())];
                let task = sample_task(trajs, p, n, cfg.k_shot, cfg.support_negatives, &mut rng)?;
                copy_params(&fast.params, &meta.params)?;
                sgd_adapt(&fast, &fvars, trajs, &task.support, &task.support_y, cfg.inner_steps, cfg.inner_lr)?;
                let (loss, a) = bce(&fast.logits(trajs, &task.query)?, &task.query_y)?;
                bl += loss.to_scalar::<f32>()?;
                ba += a;
                let grads = loss.backward()?;
                for (slot, v) in acc.iter_mut().zip(&fvars) {
                    if let Some(g) = grads.get(v.as_tensor()) {
                        *slot = Some(match slot.take() {
                            Some(s) => (s + g)?,
                            None => g.clone(),
                        });
                    }
                }
            }
            for (slot, v) in acc.into_iter().zip(&mvars) {
                if let Some(g) = slot {
                    gs.insert(v.as_tensor(), (g / cfg.meta_batch as f64)?);
                }
            }
        }
        let norm = clip_grads(&mut gs, &mvars, cfg.grad_clip)?;
        opt.step(&gs)?;
        sl += bl / cfg.meta_batch as f32;
        sa += ba / cfg.meta_batch as f32;
        k += 1;
        if it % cfg.log_every == 0 || it == cfg.iterations {
            let (val_loss, val_accuracy) = if val_tasks.is_empty() {
                (None, None)
            } else {
                let (l, a) = match workspace.as_mut() {
                    Some(ws) => caml_eval_kernels(&meta, trajs, &val_tasks, cfg.adapt_steps, cfg.inner_lr, ws)?,
                    None => caml_eval(&meta, &fast, &fvars, trajs, &val_tasks, cfg.adapt_steps, cfg.inner_lr)?,
                };
                (Some(l), Some(a))
            };
            let e = LogEntry {
                iteration: it,
                loss: sl / k as f32,
                accuracy: sa / k as f32,
                val_loss,
                val_accuracy,
                grad_norm: norm,
                elapsed_s: start.elapsed().as_secs_f64(),
            };
            progress(&e);
            history.entries.push(e);
            (sl, sa, k) = (0.0, 0.0, 0);
        }
    }
    Ok((meta, history))
}

/// CAML as an [`OnlinePotential`]: φ = σ(logit) of the adapted classifier on each env's history.
///
/// [`OnlinePotential::update`] adapts from the meta-trained weights (not cumulatively): `adapt_steps` SGD steps
/// at `inner_lr` on `k_shot` positives — new-map successes first, then Pre-data successes — plus
/// `support_negatives` failures drawn at random from all trajectories.
pub struct CamlScorer {
    pub(crate) meta: Caml,
    pub(crate) fast: Caml,
    pub(crate) fvars: Vec<Var>,
    pub(crate) cfg: CamlTrainConfig,
    pub(crate) trajs: Vec<Trajectory>,
    pub(crate) n_pre: usize,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) online: OnlineEncoder,
    /// The kernels' buffers and flat weights: meta-trained, and adapted (`None` until needed);
    /// `workspace` is `None` when computing with candle.
    pub(crate) workspace: Option<Workspace>,
    pub(crate) meta_flat: Option<FlatCaml>,
    pub(crate) fast_flat: Option<FlatCaml>,
    pub(crate) version: u64,
}

impl CamlScorer {
    /// Scorer over `num_envs` environments; `cfg` supplies `k_shot`, `support_negatives`, `adapt_steps`,
    /// `inner_lr` and `seed`. Until the first update φ comes from the meta-trained weights.
    pub fn new(meta: Caml, pre_data: Dataset, num_envs: usize, cfg: CamlTrainConfig) -> Result<Self> {
        crate::config::check_num_envs(num_envs)?;
        cfg.validate()?;
        crate::nn::tune_allocator();
        pre_data.validate(&meta.cfg.encoder)?;
        let fast = meta.duplicate()?;
        let fvars = vars_of(&fast.params)?;
        let candle = cfg.candle_autograd;
        let meta_flat = if candle { None } else { Some(meta.flat()?) };
        Ok(Self {
            online: if candle { OnlineEncoder::with_candle(num_envs) } else { OnlineEncoder::new(num_envs) },
            workspace: (!candle).then(Workspace::default),
            meta_flat,
            fast_flat: None,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            meta,
            fast,
            fvars,
            cfg,
            n_pre: pre_data.len(),
            trajs: pre_data.trajectories,
            version: 0,
        })
    }

    /// The adapted classifier currently scoring.
    pub fn adapted(&self) -> &Caml {
        &self.fast
    }

    /// Adapts from the meta weights with new-map positives (see the type docs). Errors when no success or no
    /// failure trajectory is available.
    pub fn adapt(&mut self) -> Result<()> {
        let mut new_pos = vec![];
        let mut pre_pos = vec![];
        let mut neg = vec![];
        for (i, t) in self.trajs.iter().enumerate() {
            match (t.success, i >= self.n_pre) {
                (true, true) => new_pos.push(i),
                (true, false) => pre_pos.push(i),
                (false, _) => neg.push(i),
            }
        }
        if new_pos.is_empty() && pre_pos.is_empty() {
            return Err(Error::EmptyClass("no success trajectory to adapt CAML with".into()));
        }
        if neg.is_empty() && self.cfg.support_negatives > 0 {
            return Err(Error::EmptyClass("no failure trajectory to adapt CAML with".into()));
        }
        new_pos.shuffle(&mut self.rng);
        pre_pos.shuffle(&mut self.rng);
        neg.shuffle(&mut self.rng);
        let mut s = vec![];
        let mut y = vec![];
        for &i in new_pos.iter().chain(&pre_pos).take(self.cfg.k_shot) {
            s.push(random_sample(&self.trajs, i, &mut self.rng));
            y.push(1.0);
        }
        for &i in neg.iter().take(self.cfg.support_negatives) {
            s.push(random_sample(&self.trajs, i, &mut self.rng));
            y.push(0.0);
        }
        match (self.workspace.as_mut(), &self.meta_flat) {
            (Some(ws), Some(meta_flat)) => {
                let mut adapted = meta_flat.clone();
                sgd_adapt_kernels(&mut adapted, self.meta.encoder(), &self.trajs, &s, &y, self.cfg.adapt_steps, self.cfg.inner_lr, ws)?;
                write_params(&self.fast.params, &adapted.values())?;
                self.fast_flat = Some(adapted);
            }
            _ => {
                copy_params(&self.fast.params, &self.meta.params)?;
                sgd_adapt(&self.fast, &self.fvars, &self.trajs, &s, &y, self.cfg.adapt_steps, self.cfg.inner_lr)?;
            }
        }
        self.online.rebuild(self.fast.encoder())?;
        self.version += 1;
        Ok(())
    }
}

impl OnlinePotential for CamlScorer {
    fn num_envs(&self) -> usize {
        self.online.num_envs()
    }

    fn reset_env(&mut self, env: usize) -> Result<()> {
        self.online.reset_env(env)
    }

    fn step(&mut self, scans: &[f32], extras: &[f32]) -> Result<Vec<f32>> {
        let emb = self.online.step(self.fast.encoder(), scans, extras)?;
        let phi: Vec<f32> = if self.workspace.is_some() {
            if self.fast_flat.is_none() {
                self.fast_flat = Some(self.fast.flat()?);
            }
            self.fast_flat.as_ref().expect("set above").logits(&emb).into_iter().map(sigmoid_f32).collect()
        } else {
            let emb = Tensor::from_vec(emb, (self.online.num_envs(), self.fast.cfg.encoder.lstm_hidden), &Device::Cpu)?;
            candle_nn::ops::sigmoid(&self.fast.logits_from_embeddings(&emb)?)?.to_vec1()?
        };
        // As for the MN: overflowing weights must not become a NaN reward.
        crate::error::check_finite("φ (the network's weights overflow)", &phi)?;
        Ok(phi)
    }

    fn score_fresh_episode(&mut self, scans: &[f32], extras: &[f32]) -> Result<Option<Vec<f32>>> {
        if self.workspace.is_none() {
            return Ok(None);
        }
        let Some(emb) = self.online.embed_fresh_episode(self.fast.encoder(), scans, extras)? else { return Ok(None) };
        if self.fast_flat.is_none() {
            self.fast_flat = Some(self.fast.flat()?);
        }
        let phi: Vec<f32> = self.fast_flat.as_ref().expect("set above").logits(&emb).into_iter().map(sigmoid_f32).collect();
        crate::error::check_finite("φ (the network's weights overflow)", &phi)?;
        Ok(Some(phi))
    }

    fn add_trajectory(&mut self, trajectory: Trajectory) -> Result<()> {
        let c = &self.meta.cfg.encoder;
        trajectory.validate(c.n_beams, c.n_extra)?;
        self.trajs.push(trajectory);
        Ok(())
    }

    fn update(&mut self) -> Result<()> {
        self.adapt()
    }

    fn version(&self) -> u64 {
        self.version
    }

    fn begin_episode(&self) -> Result<EpisodePotential> {
        let head = if self.workspace.is_some() {
            FrozenHead::Caml { head: self.fast.head_values()? }
        } else {
            let [ln_w, ln_b, head_w, head_b] = self.fast.head_copy()?;
            FrozenHead::CamlCandle { ln_w, ln_b, head_w, head_b }
        };
        Ok(EpisodePotential::new(self.online.for_one_episode(self.fast.encoder())?, head, self.version))
    }

    fn step_episode(&self, episode: &mut EpisodePotential, scan: &[f32], extra: &[f32]) -> Result<f32> {
        episode.step(self.fast.encoder(), scan, extra)
    }

    fn step_episodes(&self, episodes: &mut [&mut EpisodePotential], scans: &[f32], extras: &[f32]) -> Result<Vec<f32>> {
        EpisodePotential::step_each(self.fast.encoder(), episodes, scans, extras)
    }
}

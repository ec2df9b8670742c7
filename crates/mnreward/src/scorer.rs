//! Online potentials: the [`OnlinePotential`] trait and the matching-network scorer with the support-set
//! policy of §5.1 and fine-tuning on the growing labelled set L′ (Algorithm 2).

use std::collections::HashSet;

use candle_core::{Device, Tensor, Var};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::config::ScorerConfig;
use crate::data::{Dataset, Sample, Trajectory};
use crate::encoder::OnlineEncoder;
use crate::episode::{EpisodePotential, FrozenHead};
use crate::error::{shape_err, Error, Result};
use crate::kernels::{attend_phi, l2_normalize_rows, Workspace};
use crate::mn::{check_classes, MatchingNetwork};
use crate::nn::{adam, attend_candle, l2_normalize, vars_of};
use crate::train::{random_sample, train_step, Episode};

/// A potential φ ∈ (0, 1) evaluated online over a vector of environments, with a hook that learns from
/// labelled trajectories of the new map. Implemented by [`MnScorer`] and [`crate::CamlScorer`].
pub trait OnlinePotential {
    /// Number of environments.
    fn num_envs(&self) -> usize;
    /// Starts a new episode in env `env` (its next [`OnlinePotential::step`] input is the first state).
    fn reset_env(&mut self, env: usize) -> Result<()>;
    /// Feeds the current state of every env (`scans`: num_envs × n_beams, `extras`: num_envs × n_extra) and
    /// returns φ per env for its history up to and including this state.
    fn step(&mut self, scans: &[f32], extras: &[f32]) -> Result<Vec<f32>>;
    /// φ after each of `T` states of one fresh episode (`scans`: T × n_beams, `extras`: T ×
    /// n_extra) under the current weights and support set: the bits [`OnlinePotential::step`]
    /// returns for a one-env scorer reset and stepped through the same states, computed together
    /// (a trainer that needs no reward before the episode ends can wait for it). `None` where the
    /// scorer has no such path, the default; with no states, `Some` of nothing says it has one.
    /// Changes no env's state.
    fn score_fresh_episode(&mut self, _scans: &[f32], _extras: &[f32]) -> Result<Option<Vec<f32>>> {
        Ok(None)
    }
    /// Adds a finished, labelled trajectory of the new map to L′ (used by the next update/support refresh).
    fn add_trajectory(&mut self, trajectory: Trajectory) -> Result<()>;
    /// Learns from L′: MN fine-tuning for a few epochs, or CAML adaptation; then refreshes cached state. φ of
    /// every env is afterwards exactly the new network's φ of its history.
    fn update(&mut self) -> Result<()>;
    /// Counter bumped whenever weights or the support set change (φ values from different versions come
    /// from different networks: store φ with the transition, do not mix).
    fn version(&self) -> u64;
    /// Starts one env's episode under the current weights and support set: the returned state keeps
    /// copies of them, whatever updates follow, until the episode ends (see [`crate::episode`]).
    fn begin_episode(&self) -> Result<EpisodePotential>;
    /// Feeds the next state of `episode` (`scan`: n_beams, `extra`: n_extra) and returns φ of its
    /// history so far, under the snapshot the episode began with.
    fn step_episode(&self, episode: &mut EpisodePotential, scan: &[f32], extra: &[f32]) -> Result<f32>;
    /// [`OnlinePotential::step_episode`] for several episodes at once (`scans`: episodes.len() ×
    /// n_beams, `extras`: episodes.len() × n_extra), the same φ bit for bit. The scorers run the
    /// episodes that share a snapshot of the weights together, which reads the weights once for
    /// all of them; this default feeds them one at a time.
    fn step_episodes(&self, episodes: &mut [&mut EpisodePotential], scans: &[f32], extras: &[f32]) -> Result<Vec<f32>> {
        let n = episodes.len().max(1);
        let (nb, ne) = (scans.len() / n, extras.len() / n);
        if scans.len() != nb * episodes.len() || extras.len() != ne * episodes.len() {
            return Err(shape_err(
                "episode states",
                format!("{} equal rows", episodes.len()),
                format!("{} + {} values", scans.len(), extras.len()),
            ));
        }
        episodes
            .iter_mut()
            .enumerate()
            .map(|(j, e)| self.step_episode(e, &scans[j * nb..(j + 1) * nb], &extras[j * ne..(j + 1) * ne]))
            .collect()
    }
}

/// Matching-network online scorer.
///
/// Support embeddings are cached (L2-normalised `[H, S]`) and recomputed only when the weights or the support
/// set change; each env's encoder state is carried ([`OnlineEncoder`]). One env step costs one encoder step
/// (plus, in window mode, the window's LSTM recurrences) and `S` dot products.
///
/// Support policy (§5.1): positives from the new map first (random subset if more than `n_shot`), the rest
/// from the Pre-data set; negatives at random from all failures (Pre-data and new map). Each support window
/// ends at a random step of its trajectory.
pub struct MnScorer {
    pub(crate) model: MatchingNetwork,
    pub(crate) cfg: ScorerConfig,
    pub(crate) trajs: Vec<Trajectory>,
    pub(crate) n_pre: usize,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) support: Vec<Sample>,
    pub(crate) support_success: Vec<bool>,
    /// The support embeddings, L2-normalised: `[H, S]` for candle, `[S, H]` row-major for the kernels.
    pub(crate) support_t: Tensor,
    pub(crate) support_unit: Vec<f32>,
    /// Support labels (1 = success): `[S, 1]` for candle, flat for the kernels.
    pub(crate) y: Tensor,
    pub(crate) y_flat: Vec<f32>,
    pub(crate) online: OnlineEncoder,
    pub(crate) opt: Option<(crate::nn::VarAdam, Vec<Var>)>,
    /// Fine-tuning buffers of the kernels (`None`: candle autograd).
    pub(crate) workspace: Option<Workspace>,
    pub(crate) version: u64,
}

impl MnScorer {
    /// Scorer over `num_envs` environments with `pre_data` as the initial pool (the Pre-data set).
    pub fn new(model: MatchingNetwork, pre_data: Dataset, num_envs: usize, cfg: ScorerConfig) -> Result<Self> {
        crate::config::check_num_envs(num_envs)?;
        cfg.validate()?;
        crate::nn::tune_allocator();
        pre_data.validate(&model.config().encoder)?;
        let n_pre = pre_data.len();
        let candle = cfg.candle_autograd;
        let mut s = Self {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            model,
            cfg,
            trajs: pre_data.trajectories,
            n_pre,
            support: vec![],
            support_success: vec![],
            support_t: Tensor::zeros((1, 1), candle_core::DType::F32, &Device::Cpu)?,
            support_unit: vec![],
            y: Tensor::zeros((1, 1), candle_core::DType::F32, &Device::Cpu)?,
            y_flat: vec![],
            online: if candle { OnlineEncoder::with_candle(num_envs) } else { OnlineEncoder::new(num_envs) },
            opt: None,
            workspace: (!candle).then(Workspace::default),
            version: 0,
        };
        s.refresh_support()?;
        // the weights now, so that every episode's snapshot shares this copy (OnlineEncoder::for_one_episode)
        s.online.rebuild(s.model.encoder())?;
        Ok(s)
    }

    /// The network.
    pub fn model(&self) -> &MatchingNetwork {
        &self.model
    }

    /// All trajectories: the Pre-data set (`..n_pre`) followed by the new map's labelled ones (L′).
    pub fn trajectories(&self) -> &[Trajectory] {
        &self.trajs
    }

    /// Number of Pre-data trajectories.
    pub fn n_pre(&self) -> usize {
        self.n_pre
    }

    /// Current support windows (indices into [`MnScorer::trajectories`]) and labels.
    pub fn support(&self) -> (&[Sample], &[bool]) {
        (&self.support, &self.support_success)
    }

    fn policy_sample(&mut self, exclude: &HashSet<usize>) -> Result<(Vec<Sample>, Vec<bool>)> {
        let n_shot = self.model.config().n_shot;
        let mut new_pos = vec![];
        let mut pre_pos = vec![];
        let mut neg = vec![];
        for (i, t) in self.trajs.iter().enumerate() {
            if exclude.contains(&i) {
                continue;
            }
            match (t.success, i >= self.n_pre) {
                (true, true) => new_pos.push(i),
                (true, false) => pre_pos.push(i),
                (false, _) => neg.push(i),
            }
        }
        if new_pos.is_empty() && pre_pos.is_empty() {
            return Err(Error::EmptyClass("no success trajectory for the support set".into()));
        }
        if neg.is_empty() {
            return Err(Error::EmptyClass("no failure trajectory for the support set".into()));
        }
        new_pos.shuffle(&mut self.rng);
        pre_pos.shuffle(&mut self.rng);
        neg.shuffle(&mut self.rng);
        let pos: Vec<usize> = new_pos.into_iter().chain(pre_pos).take(n_shot).collect();
        let mut samples = vec![];
        let mut labels = vec![];
        for (label, set) in [(true, &pos), (false, &neg)] {
            for &ti in set.iter().take(n_shot) {
                samples.push(random_sample(&self.trajs, ti, &mut self.rng));
                labels.push(label);
            }
        }
        Ok((samples, labels))
    }

    /// Resamples the support set with the §5.1 policy and re-encodes it.
    pub fn refresh_support(&mut self) -> Result<()> {
        let (s, l) = self.policy_sample(&HashSet::new())?;
        self.set_support(s, l)
    }

    /// Sets an explicit support set (indices into [`MnScorer::trajectories`]) and encodes it.
    pub fn set_support(&mut self, support: Vec<Sample>, success: Vec<bool>) -> Result<()> {
        self.encode_support(support, success)?;
        self.version += 1;
        Ok(())
    }

    /// Encodes and caches a support set with the current weights (no version bump).
    pub(crate) fn encode_support(&mut self, support: Vec<Sample>, success: Vec<bool>) -> Result<()> {
        if support.len() != success.len() {
            return Err(shape_err("support labels", support.len(), success.len()));
        }
        check_classes(&success)?;
        let y: Vec<f32> = success.iter().map(|&b| b as u8 as f32).collect();
        if self.workspace.is_some() {
            let emb = self.model.encoder().embed_kernels(&self.trajs, &support)?;
            self.support_unit = l2_normalize_rows(&emb, self.model.encoder().hidden()).0;
            self.y_flat = y;
        } else {
            let emb = self.model.embed(&self.trajs, &support)?;
            self.support_t = l2_normalize(&emb)?.t()?.contiguous()?.detach();
            self.y = Tensor::from_vec(y, (support.len(), 1), &Device::Cpu)?;
        }
        self.support = support;
        self.support_success = success;
        Ok(())
    }

    /// φ for embeddings `[n, H]` against the cached support (candle operations).
    pub fn phi_from_embeddings(&self, emb: &Tensor) -> Result<Vec<f32>> {
        if self.workspace.is_some() {
            return self.phi_from_rows(&emb.flatten_all()?.to_vec1::<f32>()?);
        }
        let phi = attend_candle(emb, &self.support_t, &self.y, self.model.config().temperature)?;
        // Finite but extreme weights (a tampered checkpoint, a diverged fine-tuning) overflow to
        // NaN: a NaN potential would silently poison every reward after it.
        crate::error::check_finite("φ (the network's weights overflow)", &phi)?;
        Ok(phi)
    }

    /// φ for embeddings (`n × H`, row-major) against the cached support.
    fn phi_from_rows(&self, emb: &[f32]) -> Result<Vec<f32>> {
        if self.workspace.is_none() {
            let n = emb.len() / self.model.encoder().hidden();
            return self.phi_from_embeddings(&Tensor::from_slice(emb, (n, self.model.encoder().hidden()), &Device::Cpu)?);
        }
        let phi = attend_phi(emb, self.model.encoder().hidden(), &self.support_unit, &self.y_flat, self.model.config().temperature);
        crate::error::check_finite("φ (the network's weights overflow)", &phi)?;
        Ok(phi)
    }

    /// Fine-tunes on L′ for `epochs` epochs (Algorithm 2, line 13). An epoch uses every new-map trajectory once
    /// as a query (window at a random step), in episodes of `2·queries_per_class` queries whose support is
    /// drawn with the §5.1 policy from the other trajectories; one Adam step per `episodes_per_batch` episodes.
    /// Then resamples the support and rebuilds the env states. Returns the mean loss, or `None` when L′ has no
    /// new-map trajectory yet.
    pub fn fine_tune(&mut self, epochs: usize) -> Result<Option<f32>> {
        let new: Vec<usize> = (self.n_pre..self.trajs.len()).collect();
        if new.is_empty() || epochs == 0 {
            return Ok(None);
        }
        if self.opt.is_none() {
            let vars = vars_of(self.model.params())?;
            self.opt = Some((adam(vars.clone(), self.cfg.lr)?, vars));
        }
        let (mut sum, mut n) = (0f32, 0usize);
        let per_ep = (2 * self.cfg.queries_per_class).max(1);
        for _ in 0..epochs {
            let mut order = new.clone();
            order.shuffle(&mut self.rng);
            if self.cfg.max_queries_per_epoch > 0 {
                order.truncate(self.cfg.max_queries_per_epoch);
            }
            let mut eps = vec![];
            for chunk in order.chunks(per_ep) {
                let exclude: HashSet<usize> = chunk.iter().copied().collect();
                let (support, support_success) = self.policy_sample(&exclude)?;
                let queries: Vec<Sample> = chunk.iter().map(|&i| random_sample(&self.trajs, i, &mut self.rng)).collect();
                let query_success = chunk.iter().map(|&i| self.trajs[i].success).collect();
                eps.push(Episode { support, support_success, queries, query_success });
            }
            for batch in eps.chunks(self.cfg.episodes_per_batch.max(1)) {
                let (opt, vars) = self.opt.as_mut().unwrap();
                let (l, _, _) = train_step(&self.model, opt, vars, &self.trajs, batch, self.cfg.grad_clip, self.workspace.as_mut())?;
                sum += l;
                n += 1;
            }
        }
        self.refresh_support()?;
        self.online.rebuild(self.model.encoder())?;
        Ok(Some(sum / n.max(1) as f32))
    }

    /// The online encoder state (e.g. to inspect step counts).
    pub fn online(&self) -> &OnlineEncoder {
        &self.online
    }
}

impl OnlinePotential for MnScorer {
    fn num_envs(&self) -> usize {
        self.online.num_envs()
    }

    fn reset_env(&mut self, env: usize) -> Result<()> {
        self.online.reset_env(env)
    }

    fn step(&mut self, scans: &[f32], extras: &[f32]) -> Result<Vec<f32>> {
        let emb = self.online.step(self.model.encoder(), scans, extras)?;
        self.phi_from_rows(&emb)
    }

    fn score_fresh_episode(&mut self, scans: &[f32], extras: &[f32]) -> Result<Option<Vec<f32>>> {
        match self.online.embed_fresh_episode(self.model.encoder(), scans, extras)? {
            Some(emb) => Ok(Some(self.phi_from_rows(&emb)?)),
            None => Ok(None),
        }
    }

    fn add_trajectory(&mut self, trajectory: Trajectory) -> Result<()> {
        let c = &self.model.config().encoder;
        trajectory.validate(c.n_beams, c.n_extra)?;
        self.trajs.push(trajectory);
        Ok(())
    }

    fn update(&mut self) -> Result<()> {
        let e = self.cfg.epochs;
        self.fine_tune(e)?;
        Ok(())
    }

    fn version(&self) -> u64 {
        self.version
    }

    fn begin_episode(&self) -> Result<EpisodePotential> {
        let temperature = self.model.config().temperature;
        let head = if self.workspace.is_some() {
            FrozenHead::Attention { support_unit: self.support_unit.clone(), y: self.y_flat.clone(), temperature }
        } else {
            // The cached support tensors are replaced, never written in place: sharing them is a snapshot.
            FrozenHead::AttentionCandle { support_t: self.support_t.clone(), y: self.y.clone(), temperature }
        };
        Ok(EpisodePotential::new(self.online.for_one_episode(self.model.encoder())?, head, self.version))
    }

    fn step_episode(&self, episode: &mut EpisodePotential, scan: &[f32], extra: &[f32]) -> Result<f32> {
        episode.step(self.model.encoder(), scan, extra)
    }

    fn step_episodes(&self, episodes: &mut [&mut EpisodePotential], scans: &[f32], extras: &[f32]) -> Result<Vec<f32>> {
        EpisodePotential::step_each(self.model.encoder(), episodes, scans, extras)
    }
}

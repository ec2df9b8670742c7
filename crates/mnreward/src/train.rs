//! Pre-training of the matching network (Algorithm 1, §4.4): 2-way n-shot episodes, NLL of the attention
//! output, Adam; leave-one-map-out validation.

use std::time::Instant;

use candle_core::{Device, Tensor, Var};
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::PretrainConfig;
use crate::data::{Dataset, Sample, Trajectory};
use crate::error::{Error, Result};
use crate::kernels::{attention_loss_and_grads, EpisodeRows, Workspace};
use crate::mn::{nll, MatchingNetwork};
use crate::nn::{adam, clip_grads, grad_store, vars_of};

/// One logged point of a training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogEntry {
    /// Iteration (optimiser step) just completed, 1-based.
    pub iteration: usize,
    /// Mean training query loss since the previous log point.
    pub loss: f32,
    /// Mean training query accuracy since the previous log point.
    pub accuracy: f32,
    /// Loss on the fixed validation episodes (held-out map), if any.
    pub val_loss: Option<f32>,
    /// Accuracy on the fixed validation episodes, if any.
    pub val_accuracy: Option<f32>,
    /// Global gradient norm of the last step (before clipping).
    pub grad_norm: f32,
    /// Seconds since the start of training.
    pub elapsed_s: f64,
}

/// Loss/accuracy curve of a training run (one [`LogEntry`] per log point), e.g. to plot Fig. 5.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// Log points in order.
    pub entries: Vec<LogEntry>,
}

impl History {
    /// CSV with a header: `iteration,loss,accuracy,val_loss,val_accuracy,grad_norm,elapsed_s`
    /// (a missing validation value is an empty cell).
    pub fn to_csv(&self) -> String {
        let mut writer = csv::Writer::from_writer(Vec::new());
        for entry in &self.entries {
            writer.serialize(entry).expect("numbers serialise to memory");
        }
        String::from_utf8(writer.into_inner().expect("writing to memory")).expect("numbers are UTF-8")
    }

    /// The last entry.
    pub fn last(&self) -> Option<&LogEntry> {
        self.entries.last()
    }
}

/// One 2-way episode: labelled support samples and labelled queries (indices into a trajectory slice).
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Support windows.
    pub support: Vec<Sample>,
    /// Support labels (true = success).
    pub support_success: Vec<bool>,
    /// Query windows.
    pub queries: Vec<Sample>,
    /// Query labels.
    pub query_success: Vec<bool>,
}

pub(crate) fn random_sample(trajs: &[Trajectory], traj: usize, rng: &mut ChaCha8Rng) -> Sample {
    Sample { traj, t: rng.random_range(0..trajs[traj].len) }
}

/// Samples `episodes` 2-way `n_shot`-shot episodes that share one pool: `pool_per_class` trajectories per
/// class, each with one window at a random step; every episode is a random split of the pool into support and
/// queries (distinct trajectories). All episodes together cost one encoder pass over the pool.
#[allow(clippy::too_many_arguments)]
pub fn sample_pooled_episodes(
    trajs: &[Trajectory],
    pos: &[usize],
    neg: &[usize],
    n_shot: usize,
    q: usize,
    pool_per_class: usize,
    episodes: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Episode>> {
    let m = pool_per_class.max(n_shot + q);
    let pp: Vec<usize> = pos.choose_multiple(rng, m.min(pos.len())).copied().collect();
    let pn: Vec<usize> = neg.choose_multiple(rng, m.min(neg.len())).copied().collect();
    let sp: std::collections::HashMap<usize, Sample> = pp.iter().chain(&pn).map(|&i| (i, random_sample(trajs, i, rng))).collect();
    (0..episodes)
        .map(|_| {
            let mut e = sample_episode(trajs, &pp, &pn, n_shot, q, rng)?;
            for s in e.support.iter_mut().chain(e.queries.iter_mut()) {
                *s = sp[&s.traj];
            }
            Ok(e)
        })
        .collect()
}

/// Samples a 2-way `n_shot`-shot episode with `q` queries per class; support and query trajectories are
/// distinct. Windows end at uniformly random steps.
pub fn sample_episode(
    trajs: &[Trajectory],
    pos: &[usize],
    neg: &[usize],
    n_shot: usize,
    q: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Episode> {
    for (name, c) in [("success", pos), ("failure", neg)] {
        if c.len() < n_shot + q {
            return Err(Error::EmptyClass(format!(
                "need {} distinct {name} trajectories for a {n_shot}-shot episode with {q} queries, have {}",
                n_shot + q,
                c.len()
            )));
        }
    }
    let mut ep = Episode { support: vec![], support_success: vec![], queries: vec![], query_success: vec![] };
    for (label, c) in [(true, pos), (false, neg)] {
        let chosen: Vec<usize> = c.choose_multiple(rng, n_shot + q).copied().collect();
        for (k, &ti) in chosen.iter().enumerate() {
            let s = random_sample(trajs, ti, rng);
            if k < n_shot {
                ep.support.push(s);
                ep.support_success.push(label);
            } else {
                ep.queries.push(s);
                ep.query_success.push(label);
            }
        }
    }
    Ok(ep)
}

/// One episode's support and query windows, as rows of a list of distinct windows.
pub(crate) type SupportQueryRows = (Vec<usize>, Vec<usize>);

/// The distinct windows of `eps` (episodes may share windows, e.g. pooled episodes), and for each episode
/// the rows of its support and its queries among them. Checks that every support has both classes.
pub(crate) fn dedup_windows(eps: &[Episode]) -> Result<(Vec<Sample>, Vec<SupportQueryRows>)> {
    let mut all = Vec::new();
    let mut row: std::collections::HashMap<Sample, usize> = std::collections::HashMap::new();
    let mut rows_of = |xs: &[Sample], all: &mut Vec<Sample>| -> Vec<usize> {
        xs.iter()
            .map(|s| {
                *row.entry(*s).or_insert_with(|| {
                    all.push(*s);
                    all.len() - 1
                })
            })
            .collect()
    };
    let mut idx = Vec::with_capacity(eps.len());
    for e in eps {
        crate::mn::check_classes(&e.support_success)?;
        let si = rows_of(&e.support, &mut all);
        let qi = rows_of(&e.queries, &mut all);
        idx.push((si, qi));
    }
    Ok((all, idx))
}

/// Mean query NLL and accuracy over episodes, with candle autograd (the reference the
/// [`crate::kernels`] are tested against); every distinct window is encoded once, in one batched call.
pub fn episodes_loss(model: &MatchingNetwork, trajs: &[Trajectory], eps: &[Episode]) -> Result<(Tensor, f32)> {
    if eps.is_empty() {
        return Err(Error::Invalid("no episodes".into()));
    }
    let (all, idx) = dedup_windows(eps)?;
    let emb = model.embed(trajs, &all)?;
    let mut losses = Vec::with_capacity(eps.len());
    let (mut acc, mut nq) = (0f32, 0usize);
    let dev = Device::Cpu;
    let as_u32 = |v: Vec<usize>| v.into_iter().map(|i| i as u32).collect::<Vec<u32>>();
    for (e, (si, qi)) in eps.iter().zip(idx) {
        let (s, q) = (e.support.len(), e.queries.len());
        let se = emb.index_select(&Tensor::from_vec(as_u32(si), s, &dev)?, 0)?.unsqueeze(0)?;
        let qe = emb.index_select(&Tensor::from_vec(as_u32(qi), q, &dev)?, 0)?.unsqueeze(0)?;
        let ys: Vec<f32> = e.support_success.iter().map(|&b| b as u8 as f32).collect();
        let yq: Vec<f32> = e.query_success.iter().map(|&b| b as u8 as f32).collect();
        let ys = Tensor::from_vec(ys, (1, s), &dev)?;
        let yq = Tensor::from_vec(yq, (1, q), &dev)?;
        let (phi, psi) = model.attend(&qe, &se, &ys)?;
        let (l, a) = nll(&phi, &psi, &yq)?;
        losses.push(l);
        acc += a * q as f32;
        nq += q;
    }
    let loss = (Tensor::stack(&losses, 0)?.sum_all()? / eps.len() as f64)?;
    Ok((loss, acc / nq.max(1) as f32))
}

/// An Adam optimiser bound to a matching network's variables, for custom training loops.
pub struct MnTrainer {
    opt: crate::nn::VarAdam,
    vars: Vec<Var>,
    clip: Option<f32>,
    /// `None`: candle autograd (the reference path).
    workspace: Option<Workspace>,
}

impl MnTrainer {
    /// Plain Adam (no weight decay) at `lr` with optional global-norm clipping; gradients come from the
    /// [`crate::kernels`].
    pub fn new(model: &MatchingNetwork, lr: f64, clip: Option<f32>) -> Result<Self> {
        crate::nn::tune_allocator();
        let vars = vars_of(model.params())?;
        Ok(Self { opt: adam(vars.clone(), lr)?, vars, clip, workspace: Some(Workspace::default()) })
    }

    /// Computes gradients with candle autograd instead of the kernels (`true`), e.g. to compare them.
    pub fn candle_autograd(mut self, on: bool) -> Self {
        self.workspace = if on { None } else { Some(Workspace::default()) };
        self
    }

    /// One Adam step on the mean query NLL of `eps`; returns (loss, accuracy, gradient norm before clipping).
    pub fn step(&mut self, model: &MatchingNetwork, trajs: &[Trajectory], eps: &[Episode]) -> Result<(f32, f32, f32)> {
        train_step(model, &mut self.opt, &self.vars, trajs, eps, self.clip, self.workspace.as_mut())
    }
}

/// One optimiser step on a batch of episodes; returns (loss, accuracy, grad norm). Gradients come from
/// the kernels with a workspace, from candle autograd without one.
pub(crate) fn train_step(
    model: &MatchingNetwork,
    opt: &mut crate::nn::VarAdam,
    vars: &[Var],
    trajs: &[Trajectory],
    eps: &[Episode],
    clip: Option<f32>,
    workspace: Option<&mut Workspace>,
) -> Result<(f32, f32, f32)> {
    let (l, acc, mut grads) = match workspace {
        Some(ws) => {
            let (l, acc, grads) = mn_loss_and_grads(model, trajs, eps, ws)?;
            (l, acc, grad_store(model.params(), &grads)?)
        }
        None => {
            let (loss, acc) = episodes_loss(model, trajs, eps)?;
            let l = loss.to_scalar::<f32>()?;
            let grads = if l.is_finite() { loss.backward()? } else { Default::default() };
            (l, acc, grads)
        }
    };
    if !l.is_finite() {
        return Err(Error::NonFinite { what: "training loss".into(), index: 0 });
    }
    let norm = clip_grads(&mut grads, vars, clip)?;
    opt.step(&grads)?;
    Ok((l, acc, norm))
}

fn validation_episodes(
    trajs: &[Trajectory],
    train: (&[usize], &[usize]),
    val: (&[usize], &[usize]),
    n_shot: usize,
    q: usize,
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Episode>> {
    let mut out = Vec::new();
    for _ in 0..count {
        if val.0.len() >= n_shot + q && val.1.len() >= n_shot + q {
            // standard few-shot evaluation on the unseen map
            out.push(sample_episode(trajs, val.0, val.1, n_shot, q, rng)?);
        } else {
            // too few held-out trajectories: queries from the held-out map, support from the training maps
            let qs = sample_episode(trajs, val.0, val.1, 0, q.min(val.0.len()).min(val.1.len()).max(1), rng)?;
            let ss = sample_episode(trajs, train.0, train.1, n_shot, 0, rng)?;
            out.push(Episode {
                support: ss.support,
                support_success: ss.support_success,
                queries: qs.queries,
                query_success: qs.query_success,
            });
        }
    }
    Ok(out)
}

/// Pre-trains a matching network on `dataset` (Algorithm 1). Trajectories on `config.val_map` are held out
/// for validation (leave-one-map-out). `progress` is called at every log point.
///
/// Each iteration draws a pool of `pool_per_class` trajectories per class, samples `episodes_per_batch`
/// 2-way `n_shot`-shot episodes with `queries_per_class` queries per class from it, and takes one Adam step
/// on the mean query NLL.
pub fn pretrain(dataset: &Dataset, config: &PretrainConfig, mut progress: impl FnMut(&LogEntry)) -> Result<(MatchingNetwork, History)> {
    let cfg = config;
    cfg.validate()?;
    crate::nn::tune_allocator();
    dataset.validate(&cfg.model.encoder)?;
    let trajs = &dataset.trajectories;
    let vm = cfg.val_map.clone();
    let (pos, neg) = dataset.class_indices(|m| Some(m) != vm.as_deref());
    let (vpos, vneg) = match &vm {
        Some(v) => {
            let (p, n) = dataset.class_indices(|m| m == v);
            if p.is_empty() || n.is_empty() {
                return Err(Error::EmptyClass(format!(
                    "validation map `{v}` needs successes and failures (has {} / {})",
                    p.len(),
                    n.len()
                )));
            }
            (p, n)
        }
        None => (vec![], vec![]),
    };
    let n_shot = cfg.model.n_shot;
    let q = cfg.queries_per_class;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let model = MatchingNetwork::seeded(&cfg.model)?;
    let vars = vars_of(model.params())?;
    let mut opt = adam(vars.clone(), cfg.lr)?;
    let mut workspace = (!cfg.candle_autograd).then(Workspace::default);
    let val_eps = if vm.is_some() {
        validation_episodes(trajs, (&pos, &neg), (&vpos, &vneg), n_shot, q, cfg.val_episodes, &mut rng)?
    } else {
        vec![]
    };
    let start = Instant::now();
    let mut history = History::default();
    let (mut sl, mut sa, mut k) = (0f32, 0f32, 0usize);
    for it in 1..=cfg.iterations {
        let eps: Vec<Episode> = if cfg.pool_per_class > 0 {
            sample_pooled_episodes(trajs, &pos, &neg, n_shot, q, cfg.pool_per_class, cfg.episodes_per_batch, &mut rng)?
        } else {
            (0..cfg.episodes_per_batch).map(|_| sample_episode(trajs, &pos, &neg, n_shot, q, &mut rng)).collect::<Result<_>>()?
        };
        let (l, a, norm) = train_step(&model, &mut opt, &vars, trajs, &eps, cfg.grad_clip, workspace.as_mut())?;
        sl += l;
        sa += a;
        k += 1;
        if it % cfg.log_every == 0 || it == cfg.iterations {
            let (val_loss, val_accuracy) = if val_eps.is_empty() {
                (None, None)
            } else {
                let (vl, va) = evaluate(&model, trajs, &val_eps)?;
                (Some(vl), Some(va))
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
    Ok((model, history))
}

/// Mean loss and accuracy over episodes, evaluated in chunks of 8 episodes (no optimiser step).
pub fn evaluate(model: &MatchingNetwork, trajs: &[Trajectory], eps: &[Episode]) -> Result<(f32, f32)> {
    let (mut l, mut a, mut n) = (0f32, 0f32, 0usize);
    for ch in eps.chunks(8) {
        let (loss, acc) = episodes_loss(model, trajs, ch)?;
        l += loss.to_scalar::<f32>()? * ch.len() as f32;
        a += acc * ch.len() as f32;
        n += ch.len();
    }
    Ok((l / n.max(1) as f32, a / n.max(1) as f32))
}

/// Shuffles with the crate's RNG (helper for callers building their own episodes).
pub fn shuffle<T>(xs: &mut [T], rng: &mut ChaCha8Rng) {
    xs.shuffle(rng);
}

/// Loss, accuracy and gradients (in [`MatchingNetwork::params`] order) of the mean query NLL over
/// `eps` on the kernels: what [`episodes_loss`] and candle's backward compute.
pub(crate) fn mn_loss_and_grads(
    model: &MatchingNetwork,
    trajs: &[Trajectory],
    eps: &[Episode],
    ws: &mut Workspace,
) -> Result<(f32, f32, Vec<Vec<f32>>)> {
    if eps.is_empty() {
        return Err(Error::Invalid("no episodes".into()));
    }
    let (windows, rows) = dedup_windows(eps)?;
    let enc = model.encoder();
    let packed = enc.pack(trajs, &windows)?;
    let episodes: Vec<EpisodeRows> = eps
        .iter()
        .zip(rows)
        .map(|(e, (s, q))| EpisodeRows {
            support: s,
            support_y: e.support_success.iter().map(|&b| f32::from(u8::from(b))).collect(),
            queries: q,
            query_y: e.query_success.iter().map(|&b| f32::from(u8::from(b))).collect(),
        })
        .collect();
    attention_loss_and_grads(&enc.flat()?, &packed, &episodes, model.config().temperature, ws)
}

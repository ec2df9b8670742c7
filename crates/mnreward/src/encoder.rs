//! The trajectory encoder (§4.1, Fig. 3): per-state 1-D CNN over the scan + goal branch → LSTM(128).
//!
//! Per state `s_t` (scan `o_t`, extras `[d_t, b_t, …]`):
//! 1. **Normalisation** (inside the model): ranges clamped to `[min_range, max_range]` and mapped
//!    logarithmically to `[-1, 1]`: `2·ln(r/min)/ln(max/min) − 1` (resolution where it matters: near obstacles);
//!    goal distance `d/goal_scale`; bearing as `(sin b, cos b)` (continuous at ±π); further extras raw.
//! 2. **Scan branch**: 1-D convolutions (default `8@k5/s2 → 16@k5/s2`, no padding, ReLU; 90 → 43 → 20 beams),
//!    flatten (320), dense `scan_features` (64) + ReLU.
//! 3. **Goal branch**: dense `goal_features` (16) + ReLU (a 1-D conv whose kernel spans the 3 goal inputs).
//! 4. **Merge**: concatenation (80) → LSTM input projection `W_ih x + b` (4·128).
//! 5. **LSTM** (128 units, gates i, f, g, o; tanh computed as `2σ(2x)−1`) over the history; the embedding is the
//!    last hidden state `h_t` (128).
//!
//! The history is either the last `window` states (left-padded at the episode start by repeating the first
//! state, so every window has exactly `window` states), or the whole episode prefix — see [`HistoryMode`].
//!
//! Default size: 128 320 parameters (LSTM 107 008, scan dense 20 544, convs 704, goal 64).

use std::sync::Arc;

use candle_core::{Device, Tensor};
use candle_nn::VarBuilder;

use crate::config::{EncoderConfig, HistoryMode};
use crate::data::{Sample, Trajectory};
use crate::error::{shape_err, Error, Result};
use crate::kernels::{normalise, FlatEncoder, Packed, Workspace};
use crate::nn::{fast_tanh, param, read_params, uniform_fan_in, Params};

struct Conv {
    /// `[C_out, C_in, K]` (PyTorch layout).
    w: Tensor,
    b: Tensor,
    /// Gather indices `[L_out·K]` for the channels-last im2col.
    idx: Tensor,
    l_in: usize,
    l_out: usize,
    c_in: usize,
    c_out: usize,
    k: usize,
}

/// The encoder's weights in the layout the forward pass uses (conv kernels as im2col matrices, transposed
/// dense weights, LSTM g-gate columns scaled by 2). [`Encoder::weights`] derives them differentiably from the
/// parameters (training); [`Encoder::weights_detached`] makes contiguous detached copies that the online
/// scorer caches until the weights change. Both feed the same forward code.
#[derive(Clone)]
pub struct EncoderWeights {
    convs: Vec<(Tensor, Tensor)>,
    scan_w_t: Tensor,
    scan_b: Tensor,
    goal_w_t: Tensor,
    goal_b: Tensor,
    w_ih_t: Tensor,
    b: Tensor,
    w_hh_t: Tensor,
}

/// The encoder network. Build with [`Encoder::new`] (candle-nn style).
pub struct Encoder {
    cfg: EncoderConfig,
    convs: Vec<Conv>,
    scan_w: Tensor,
    scan_b: Tensor,
    goal_w: Tensor,
    goal_b: Tensor,
    w_ih: Tensor,
    w_hh: Tensor,
    b: Tensor,
    gate_scale: Tensor,
    params: Params,
}

impl Encoder {
    /// Builds the encoder's parameters from `vb` (names `conv{i}.weight/bias`, `scan.weight/bias`,
    /// `goal.weight/bias`, `lstm.weight_ih/weight_hh/bias`; PyTorch-style uniform init).
    pub fn new(cfg: &EncoderConfig, vb: VarBuilder) -> Result<Self> {
        let lens = cfg.validate()?;
        let mut params = Params::new();
        let mut convs = Vec::new();
        let (mut l_in, mut c_in) = (cfg.n_beams, 1usize);
        for (i, c) in cfg.conv.iter().enumerate() {
            let fan = c_in * c.kernel;
            let w = param(&vb, &mut params, &format!("conv{i}.weight"), &[c.channels, c_in, c.kernel], uniform_fan_in(fan))?;
            let b = param(&vb, &mut params, &format!("conv{i}.bias"), &[c.channels], uniform_fan_in(fan))?;
            let l_out = lens[i];
            let idx: Vec<u32> = (0..l_out).flat_map(|p| (0..c.kernel).map(move |k| (p * c.stride + k) as u32)).collect();
            let idx = Tensor::from_vec(idx, l_out * c.kernel, &Device::Cpu)?;
            convs.push(Conv { w, b, idx, l_in, l_out, c_in, c_out: c.channels, k: c.kernel });
            l_in = l_out;
            c_in = c.channels;
        }
        let flat = l_in * c_in;
        let scan_w = param(&vb, &mut params, "scan.weight", &[cfg.scan_features, flat], uniform_fan_in(flat))?;
        let scan_b = param(&vb, &mut params, "scan.bias", &[cfg.scan_features], uniform_fan_in(flat))?;
        let g_in = cfg.goal_inputs();
        let goal_w = param(&vb, &mut params, "goal.weight", &[cfg.goal_features, g_in], uniform_fan_in(g_in))?;
        let goal_b = param(&vb, &mut params, "goal.bias", &[cfg.goal_features], uniform_fan_in(g_in))?;
        let h = cfg.lstm_hidden;
        let x_in = cfg.scan_features + cfg.goal_features;
        let w_ih = param(&vb, &mut params, "lstm.weight_ih", &[4 * h, x_in], uniform_fan_in(h))?;
        let w_hh = param(&vb, &mut params, "lstm.weight_hh", &[4 * h, h], uniform_fan_in(h))?;
        let b = param(&vb, &mut params, "lstm.bias", &[4 * h], uniform_fan_in(h))?;
        let scale: Vec<f32> = (0..4 * h).map(|j| if (2 * h..3 * h).contains(&j) { 2.0 } else { 1.0 }).collect();
        let gate_scale = Tensor::from_vec(scale, (1, 4 * h), &Device::Cpu)?;
        Ok(Self { cfg: cfg.clone(), convs, scan_w, scan_b, goal_w, goal_b, w_ih, w_hh, b, gate_scale, params })
    }

    /// The configuration.
    pub fn config(&self) -> &EncoderConfig {
        &self.cfg
    }

    /// Named parameters (relative to the builder's prefix).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The current weights as the kernels' flat encoder (a copy).
    pub(crate) fn flat(&self) -> Result<FlatEncoder> {
        FlatEncoder::new(self.cfg.clone(), read_params(&self.params)?)
    }

    /// Embedding width (LSTM units).
    pub fn hidden(&self) -> usize {
        self.cfg.lstm_hidden
    }

    /// Normalises `n` raw states (`scans`: n × n_beams, `extras`: n × n_extra) into the network's input
    /// buffers `(scan: n × n_beams, goal: n × goal_inputs)`. Checks sizes and finiteness.
    pub fn normalise(&self, scans: &[f32], extras: &[f32], n: usize) -> Result<(Vec<f32>, Vec<f32>)> {
        normalise(&self.cfg, scans, extras, n)
    }

    /// `W_ih`, `W_hh`, `b` with the g-gate rows scaled by 2, so that one sigmoid over all gates gives
    /// i, f, o and `tanh(z_g) = 2σ(2 z_g) − 1`.
    fn scaled(&self, w: &Tensor) -> Result<Tensor> {
        Ok(w.broadcast_mul(&self.gate_scale)?)
    }

    /// Forward-layout weights derived (differentiably) from the parameters.
    pub fn weights(&self) -> Result<EncoderWeights> {
        let convs = self
            .convs
            .iter()
            .map(|c| Ok((c.w.permute((2, 1, 0))?.reshape((c.k * c.c_in, c.c_out))?, c.b.clone())))
            .collect::<Result<Vec<_>>>()?;
        Ok(EncoderWeights {
            convs,
            scan_w_t: self.scan_w.t()?,
            scan_b: self.scan_b.clone(),
            goal_w_t: self.goal_w.t()?,
            goal_b: self.goal_b.clone(),
            w_ih_t: self.scaled(&self.w_ih.t()?)?,
            b: self.scaled(&self.b.unsqueeze(0)?)?,
            w_hh_t: self.scaled(&self.w_hh.t()?)?,
        })
    }

    /// Contiguous, detached copies of [`Encoder::weights`] for inference (recompute after the weights change).
    pub fn weights_detached(&self) -> Result<EncoderWeights> {
        let d = |t: &Tensor| -> Result<Tensor> { Ok(t.contiguous()?.copy()?.detach()) };
        let w = self.weights()?;
        Ok(EncoderWeights {
            convs: w.convs.iter().map(|(a, b)| Ok((d(a)?, d(b)?))).collect::<Result<Vec<_>>>()?,
            scan_w_t: d(&w.scan_w_t)?,
            scan_b: d(&w.scan_b)?,
            goal_w_t: d(&w.goal_w_t)?,
            goal_b: d(&w.goal_b)?,
            w_ih_t: d(&w.w_ih_t)?,
            b: d(&w.b)?,
            w_hh_t: d(&w.w_hh_t)?,
        })
    }

    /// Per-state LSTM input projections `[n, 4·hidden]` from normalised inputs (g-gate pre-activations
    /// scaled by 2, see [`Encoder::cell`]).
    pub fn project(&self, w: &EncoderWeights, scan: Vec<f32>, goal: Vec<f32>, n: usize) -> Result<Tensor> {
        let dev = Device::Cpu;
        let mut x = Tensor::from_vec(scan, (n, self.cfg.n_beams), &dev)?;
        for (c, (wm, b)) in self.convs.iter().zip(&w.convs) {
            let g = x.reshape((n, c.l_in, c.c_in))?.index_select(&c.idx, 1)?; // [n, L_out·K, C_in]
            let g = g.reshape((n * c.l_out, c.k * c.c_in))?;
            x = g.matmul(wm)?.broadcast_add(b)?.relu()?.reshape((n, c.l_out * c.c_out))?;
        }
        let s = x.matmul(&w.scan_w_t)?.broadcast_add(&w.scan_b)?.relu()?;
        let g = Tensor::from_vec(goal, (n, self.cfg.goal_inputs()), &dev)?;
        let g = g.matmul(&w.goal_w_t)?.broadcast_add(&w.goal_b)?.relu()?;
        let m = Tensor::cat(&[&s, &g], 1)?;
        Ok(m.matmul(&w.w_ih_t)?.broadcast_add(&w.b)?)
    }

    /// Projections of raw states (normalise + [`Encoder::project`]).
    pub fn project_raw(&self, w: &EncoderWeights, scans: &[f32], extras: &[f32], n: usize) -> Result<Tensor> {
        let (s, g) = self.normalise(scans, extras, n)?;
        self.project(w, s, g, n)
    }

    /// One LSTM step: `proj` `[n, 4H]` (from [`Encoder::project`]), state `h`, `c` `[n, H]` → new `(h, c)`.
    pub fn cell(&self, w: &EncoderWeights, proj: &Tensor, h: &Tensor, c: &Tensor) -> Result<(Tensor, Tensor)> {
        let z = (proj + h.matmul(&w.w_hh_t)?)?;
        self.gates(z, c)
    }

    fn gates(&self, z: Tensor, c: &Tensor) -> Result<(Tensor, Tensor)> {
        let hd = self.cfg.lstm_hidden;
        let s = crate::nn::sigmoid(&z)?;
        let i = s.narrow(1, 0, hd)?;
        let f = s.narrow(1, hd, hd)?;
        let g = s.narrow(1, 2 * hd, hd)?.affine(2.0, -1.0)?;
        let o = s.narrow(1, 3 * hd, hd)?;
        let c2 = ((f * c)? + (i * g)?)?;
        let h2 = (o * fast_tanh(&c2)?)?;
        Ok((h2, c2))
    }

    /// Inference-only LSTM step with fused gates (no gradient; same values as [`Encoder::cell`]). `h = None`
    /// means a zero state.
    pub fn cell_infer(&self, w: &EncoderWeights, proj: &Tensor, h: Option<&Tensor>, c: &Tensor) -> Result<(Tensor, Tensor)> {
        let op = crate::nn::LstmGates { hidden: self.cfg.lstm_hidden, has_hw: h.is_some() };
        let hw = match h {
            Some(h) => h.matmul(&w.w_hh_t)?,
            None => proj.clone(),
        };
        let out = proj.contiguous()?.apply_op3_no_bwd(&hw, &c.contiguous()?, &op)?;
        Ok((out.get(0)?, out.get(1)?))
    }

    /// Inference-only [`Encoder::run`] (last state only) using [`Encoder::cell_infer`].
    pub fn run_infer(&self, w: &EncoderWeights, proj_tm: &Tensor) -> Result<Tensor> {
        let (t_len, n, _) = proj_tm.dims3()?;
        let zeros = Tensor::zeros((n, self.cfg.lstm_hidden), candle_core::DType::F32, &Device::Cpu)?;
        let (mut h, mut c) = self.cell_infer(w, &proj_tm.get(0)?, None, &zeros)?;
        for t in 1..t_len {
            let (h2, c2) = self.cell_infer(w, &proj_tm.get(t)?, Some(&h), &c)?;
            h = h2;
            c = c2;
        }
        Ok(h)
    }

    /// Runs the LSTM from a zero state over time-major projections `[T, n, 4H]`; returns every `h_t` when
    /// `all`, else just the last (`[1, n, H]` stacked either way as `[T or 1, n, H]`).
    pub fn run(&self, w: &EncoderWeights, proj_tm: &Tensor, all: bool) -> Result<Tensor> {
        let (t_len, n, _) = proj_tm.dims3()?;
        let hd = self.cfg.lstm_hidden;
        let mut h = Tensor::zeros((n, hd), candle_core::DType::F32, &Device::Cpu)?;
        let mut c = h.clone();
        let mut hs = Vec::with_capacity(if all { t_len } else { 1 });
        for t in 0..t_len {
            // the first step starts from h = 0: skip the (exactly zero) recurrent matmul
            let (h2, c2) = if t == 0 { self.gates(proj_tm.get(0)?, &c)? } else { self.cell(w, &proj_tm.get(t)?, &h, &c)? };
            h = h2;
            c = c2;
            if all {
                hs.push(h.clone());
            }
        }
        if !all {
            hs.push(h);
        }
        Ok(Tensor::stack(&hs, 0)?)
    }

    /// Projections for time-major packed states (`off[k]..off[k+1]` are the rows of step `k`), computed in
    /// chunks of `CHUNK` steps; returns a per-step accessor. (Narrowing one big projection tensor per step makes
    /// backward allocate and add a full-size gradient per step; per-chunk tensors keep that O(CHUNK·rows).)
    fn packed_projections(&self, wt: &EncoderWeights, scans: &[f32], extras: &[f32], off: &[usize]) -> Result<Vec<Tensor>> {
        const CHUNK: usize = 8;
        let (nb, ne) = (self.cfg.n_beams, self.cfg.n_extra);
        let t_len = off.len() - 1;
        let mut out = Vec::with_capacity(t_len);
        let mut k0 = 0;
        while k0 < t_len {
            let k1 = (k0 + CHUNK).min(t_len);
            let (r0, r1) = (off[k0], off[k1]);
            let p = self.project_raw(wt, &scans[r0 * nb..r1 * nb], &extras[r0 * ne..r1 * ne], r1 - r0)?;
            for k in k0..k1 {
                out.push(p.narrow(0, off[k] - r0, off[k + 1] - off[k])?);
            }
            k0 = k1;
        }
        Ok(out)
    }

    /// Runs the LSTM from a zero state over per-step projections whose batch may shrink (step `k` has the first
    /// `proj[k].dim(0)` rows of step `k−1`); returns `h` after every step.
    fn recur(&self, w: &EncoderWeights, proj: &[Tensor]) -> Result<Vec<Tensor>> {
        let n0 = proj[0].dim(0)?;
        let zeros = Tensor::zeros((n0, self.cfg.lstm_hidden), candle_core::DType::F32, &Device::Cpu)?;
        let (mut h, mut c) = self.gates(proj[0].clone(), &zeros)?;
        let mut outs = Vec::with_capacity(proj.len());
        outs.push(h.clone());
        for p in &proj[1..] {
            let n = p.dim(0)?;
            let (hp, cp) = if n == h.dim(0)? { (h, c) } else { (h.narrow(0, 0, n)?, c.narrow(0, 0, n)?) };
            let (h2, c2) = self.cell(w, p, &hp, &cp)?;
            h = h2;
            c = c2;
            outs.push(h.clone());
        }
        Ok(outs)
    }

    /// Lays out the histories of `samples` for one batched pass (see [`Packed`]), after checking every
    /// sample against its trajectory.
    pub(crate) fn pack(&self, trajs: &[Trajectory], samples: &[Sample]) -> Result<Packed> {
        let c = &self.cfg;
        let (nb, ne) = (c.n_beams, c.n_extra);
        for s in samples {
            let tr = trajs.get(s.traj).ok_or_else(|| Error::Invalid(format!("sample trajectory {} out of range", s.traj)))?;
            if s.t >= tr.len {
                return Err(Error::Invalid(format!("sample step {} ≥ trajectory length {}", s.t, tr.len)));
            }
            if tr.scans.len() != tr.len * nb || tr.extras.len() != tr.len * ne {
                tr.validate(nb, ne)?;
            }
        }
        if samples.is_empty() {
            return Ok(Packed { scans: vec![], extras: vec![], off: vec![0], out_rows: vec![], last_step: true });
        }
        match c.history {
            HistoryMode::Window => {
                let w = c.window;
                let n = samples.len();
                let mut scans = Vec::with_capacity(n * w * nb);
                let mut extras = Vec::with_capacity(n * w * ne);
                // time-major: row (k, i) = state k of window i
                for k in 0..w {
                    for s in samples {
                        let tr = &trajs[s.traj];
                        let st = (s.t + k + 1).saturating_sub(w);
                        scans.extend_from_slice(&tr.scans[st * nb..(st + 1) * nb]);
                        extras.extend_from_slice(&tr.extras[st * ne..(st + 1) * ne]);
                    }
                }
                let off = (0..=w).map(|k| k * n).collect();
                let out_rows = ((w - 1) * n..w * n).collect();
                Ok(Packed { scans, extras, off, out_rows, last_step: true })
            }
            HistoryMode::Episode => {
                // One LSTM pass per distinct trajectory, up to the latest step it is sampled at: trajectories
                // sorted by needed length (descending), so at step k the still-running ones are rows 0..n_k and
                // no padding is computed.
                let mut need: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
                for s in samples {
                    let e = need.entry(s.traj).or_insert(0);
                    *e = (*e).max(s.t + 1);
                }
                let mut uniq: Vec<(usize, usize)> = need.into_iter().collect();
                uniq.sort_unstable_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
                let rank: std::collections::HashMap<usize, usize> = uniq.iter().enumerate().map(|(r, &(ti, _))| (ti, r)).collect();
                let t_len = uniq[0].1;
                let mut off = Vec::with_capacity(t_len + 1);
                off.push(0usize);
                let total: usize = uniq.iter().map(|u| u.1).sum();
                let mut scans = Vec::with_capacity(total * nb);
                let mut extras = Vec::with_capacity(total * ne);
                for k in 0..t_len {
                    let n = uniq.iter().take_while(|u| u.1 > k).count();
                    for &(ti, _) in &uniq[..n] {
                        let tr = &trajs[ti];
                        scans.extend_from_slice(&tr.scans[k * nb..(k + 1) * nb]);
                        extras.extend_from_slice(&tr.extras[k * ne..(k + 1) * ne]);
                    }
                    off.push(off[k] + n);
                }
                let out_rows = samples.iter().map(|s| off[s.t] + rank[&s.traj]).collect();
                Ok(Packed { scans, extras, off, out_rows, last_step: false })
            }
        }
    }

    /// Embeds labelled windows: `samples[i]` is the history of `trajs[samples[i].traj]` ending at step
    /// `samples[i].t`. Returns `[samples.len(), hidden]`, differentiable (candle autograd: the reference
    /// the [`crate::kernels`] are tested against).
    pub fn encode_samples(&self, trajs: &[Trajectory], samples: &[Sample]) -> Result<Tensor> {
        let packed = self.pack(trajs, samples)?;
        if samples.is_empty() {
            return Ok(Tensor::zeros((0, self.cfg.lstm_hidden), candle_core::DType::F32, &Device::Cpu)?);
        }
        let wt = self.weights()?;
        let p = self.packed_projections(&wt, &packed.scans, &packed.extras, &packed.off)?;
        let mut outs = self.recur(&wt, &p)?;
        if packed.last_step {
            return Ok(outs.pop().expect("at least one step"));
        }
        let hs = Tensor::cat(&outs, 0)?; // [total, H], packed order
        let rows: Vec<u32> = packed.out_rows.iter().map(|&r| r as u32).collect();
        let rows = Tensor::from_vec(rows, samples.len(), &Device::Cpu)?;
        Ok(hs.index_select(&rows, 0)?)
    }

    /// Embeddings `[samples.len() × hidden]` of `samples` computed by the [`crate::kernels`] (no
    /// gradient; within float rounding of [`Encoder::encode_samples`]).
    pub fn embed_kernels(&self, trajs: &[Trajectory], samples: &[Sample]) -> Result<Vec<f32>> {
        let packed = self.pack(trajs, samples)?;
        if samples.is_empty() {
            return Ok(vec![]);
        }
        self.flat()?.forward(&packed, &mut Workspace::default())
    }
}

/// The weights an [`OnlineEncoder`] computes with: the [`crate::kernels`], or candle (the reference).
enum OnlineWeights {
    /// Shared, never written: every episode begun under one version of the weights reads the same
    /// copy, so that eight envs' snapshots are 0.5 MB of weights in cache, not 4 MB.
    Kernels(Arc<FlatEncoder>, Box<Workspace>),
    Candle(EncoderWeights),
}

/// Per-environment incremental encoder state for online scoring (shared by the MN and CAML scorers).
///
/// * [`HistoryMode::Window`]: keeps, per env, the last `window` raw states and their cached input projections
///   (`W_ih x + b`, computed once per state); a step projects the new state once and re-runs the LSTM
///   recurrence over the cached window (`window − 1` products of `[num_envs, H] × [H, 4H]`, batched across
///   envs, with the gate math fused).
/// * [`HistoryMode::Episode`]: carries `(h, c)` per env; a step is one projection plus one LSTM cell.
///
/// Raw history is kept so that the state can be rebuilt exactly after the weights change
/// ([`OnlineEncoder::rebuild`]).
pub struct OnlineEncoder {
    num_envs: usize,
    raw_scans: Vec<Vec<f32>>,
    raw_extras: Vec<Vec<f32>>,
    steps: Vec<usize>,
    /// Window mode: env `i`'s last `window` input projections, a ring whose oldest row is
    /// `proj_head[i]` (a step overwrites that row instead of shifting the whole window).
    proj: Vec<Vec<f32>>,
    proj_head: Vec<usize>,
    h: Vec<f32>,
    c: Vec<f32>,
    candle: bool,
    weights: Option<OnlineWeights>,
}

impl OnlineEncoder {
    /// State for `num_envs` environments, all freshly reset, computing with the [`crate::kernels`].
    pub fn new(num_envs: usize) -> Self {
        Self {
            num_envs,
            raw_scans: vec![Vec::new(); num_envs],
            raw_extras: vec![Vec::new(); num_envs],
            steps: vec![0; num_envs],
            proj: vec![Vec::new(); num_envs],
            proj_head: vec![0; num_envs],
            h: Vec::new(),
            c: Vec::new(),
            candle: false,
            weights: None,
        }
    }

    /// Like [`OnlineEncoder::new`], but computing with candle operations (the reference path).
    pub fn with_candle(num_envs: usize) -> Self {
        Self { candle: true, ..Self::new(num_envs) }
    }

    /// Number of environments.
    pub fn num_envs(&self) -> usize {
        self.num_envs
    }

    /// A fresh state for one env, computing the same way as `self`, with `enc`'s current weights
    /// copied now (it never reloads them: a snapshot, see [`crate::episode`]).
    ///
    /// Once `self` has loaded `enc`'s weights (its first step or [`OnlineEncoder::rebuild`], which
    /// every change of the weights is followed by), the snapshot shares `self`'s copy instead of
    /// making its own: the values are the same, and one copy stays in cache.
    pub fn for_one_episode(&self, enc: &Encoder) -> Result<OnlineEncoder> {
        let mut one = Self { candle: self.candle, ..Self::new(1) };
        match &self.weights {
            Some(OnlineWeights::Kernels(flat, _)) => one.weights = Some(OnlineWeights::Kernels(Arc::clone(flat), Box::default())),
            _ => one.load_weights(enc)?,
        }
        Ok(one)
    }

    /// Steps seen by env `i` since its reset.
    pub fn steps(&self, i: usize) -> usize {
        self.steps[i]
    }

    /// Starts a new episode in env `i`.
    pub fn reset_env(&mut self, i: usize) -> Result<()> {
        if i >= self.num_envs {
            return Err(Error::Invalid(format!("env index {i} ≥ num_envs {}", self.num_envs)));
        }
        self.steps[i] = 0;
        self.raw_scans[i].clear();
        self.raw_extras[i].clear();
        self.proj[i].clear();
        self.proj_head[i] = 0;
        Ok(())
    }

    fn load_weights(&mut self, enc: &Encoder) -> Result<()> {
        self.weights = Some(if self.candle {
            OnlineWeights::Candle(enc.weights_detached()?)
        } else {
            OnlineWeights::Kernels(Arc::new(enc.flat()?), Box::default())
        });
        Ok(())
    }

    /// Input projections `[n, 4H]` of `n` raw states (validates sizes and finiteness).
    fn project(&mut self, enc: &Encoder, scans: &[f32], extras: &[f32], n: usize) -> Result<Vec<f32>> {
        match self.weights.as_mut().expect("weights loaded") {
            OnlineWeights::Kernels(flat, ws) => {
                flat.project(scans, extras, n, ws)?;
                Ok(ws.z[..n * 4 * enc.cfg.lstm_hidden].to_vec())
            }
            OnlineWeights::Candle(wt) => Ok(enc.project_raw(wt, scans, extras, n)?.flatten_all()?.to_vec1::<f32>()?),
        }
    }

    /// Feeds one state per env (`scans`: num_envs × n_beams, `extras`: num_envs × n_extra) and returns the
    /// embeddings (`num_envs × hidden`, row-major) of every env's current history.
    pub fn step(&mut self, enc: &Encoder, scans: &[f32], extras: &[f32]) -> Result<Vec<f32>> {
        let c = enc.config();
        let (n, nb, ne, hd, w) = (self.num_envs, c.n_beams, c.n_extra, c.lstm_hidden, c.window);
        if self.h.len() != n * hd {
            self.h = vec![0.0; n * hd];
            self.c = vec![0.0; n * hd];
        }
        if self.weights.is_none() {
            self.load_weights(enc)?;
        }
        let pv = self.project(enc, scans, extras, n)?;
        let g = 4 * hd;
        match c.history {
            HistoryMode::Window => {
                for i in 0..n {
                    self.push_window(i, &pv[i * g..(i + 1) * g], &scans[i * nb..(i + 1) * nb], &extras[i * ne..(i + 1) * ne], w);
                }
                self.window_embed(enc)
            }
            HistoryMode::Episode => {
                for i in 0..n {
                    if self.steps[i] == 0 {
                        self.h[i * hd..(i + 1) * hd].fill(0.0);
                        self.c[i * hd..(i + 1) * hd].fill(0.0);
                    }
                    self.raw_scans[i].extend_from_slice(&scans[i * nb..(i + 1) * nb]);
                    self.raw_extras[i].extend_from_slice(&extras[i * ne..(i + 1) * ne]);
                    self.steps[i] += 1;
                }
                match self.weights.as_mut().expect("weights loaded") {
                    OnlineWeights::Kernels(flat, ws) => {
                        // `ws.z` still holds this step's projections (`pv` is their copy)
                        flat.recur(&[0, n], ws, Some((&self.h, &self.c)));
                        self.h.copy_from_slice(&ws.h[..n * hd]);
                        self.c.copy_from_slice(&ws.c[..n * hd]);
                    }
                    OnlineWeights::Candle(wt) => {
                        let p = Tensor::from_vec(pv, (n, g), &Device::Cpu)?;
                        let h = Tensor::from_slice(&self.h, (n, hd), &Device::Cpu)?;
                        let cc = Tensor::from_slice(&self.c, (n, hd), &Device::Cpu)?;
                        let (h2, c2) = enc.cell_infer(wt, &p, Some(&h), &cc)?;
                        self.h = h2.flatten_all()?.to_vec1()?;
                        self.c = c2.flatten_all()?.to_vec1()?;
                    }
                }
                Ok(self.h.clone())
            }
        }
    }

    /// Window mode: env `i`'s ring takes the new state's projection `row` (its raw state is
    /// `scan`, `extra`), left-padded by repeating the first state of an episode.
    fn push_window(&mut self, i: usize, row: &[f32], scan: &[f32], extra: &[f32], w: usize) {
        let g = row.len();
        if self.steps[i] == 0 {
            self.proj[i] = row.repeat(w);
            self.proj_head[i] = 0;
            self.raw_scans[i] = scan.repeat(w);
            self.raw_extras[i] = extra.repeat(w);
        } else {
            let head = self.proj_head[i];
            self.proj[i][head * g..(head + 1) * g].copy_from_slice(row);
            self.proj_head[i] = (head + 1) % w;
            self.raw_scans[i].drain(..scan.len());
            self.raw_scans[i].extend_from_slice(scan);
            self.raw_extras[i].drain(..extra.len());
            self.raw_extras[i].extend_from_slice(extra);
        }
        self.steps[i] += 1;
    }

    /// [`OnlineEncoder::step`] for several one-env states at once (episode snapshots, see
    /// [`OnlineEncoder::for_one_episode`]): `scans` holds one state per encoder, and the result one
    /// embedding per encoder (`encoders.len() × hidden`), the same bits as `step` on each.
    ///
    /// Why: scored one at a time, every LSTM step of every window reads all of `W_hh` for one row.
    /// Window-mode snapshots that share one copy of the kernels' weights run their windows'
    /// recurrences together, one read of `W_hh` per time step for all of them; each output is the
    /// same sequential FMA chain whatever rows lie beside it. The rest go one at a time.
    pub fn step_each(enc: &Encoder, encoders: &mut [&mut OnlineEncoder], scans: &[f32], extras: &[f32]) -> Result<Vec<f32>> {
        let c = enc.config();
        let (nb, ne, hd, w, g) = (c.n_beams, c.n_extra, c.lstm_hidden, c.window, 4 * c.lstm_hidden);
        let n = encoders.len();
        if encoders.iter().any(|e| e.num_envs != 1) || scans.len() != n * nb || extras.len() != n * ne {
            return Err(Error::Invalid(format!(
                "step_each: {n} one-env encoders take {n} × ({nb} + {ne}) values, got {} + {} (num_envs {:?})",
                scans.len(),
                extras.len(),
                encoders.iter().map(|e| e.num_envs).collect::<Vec<_>>()
            )));
        }
        let mut emb = vec![0f32; n * hd];
        // groups of encoders that share one copy of the kernels' weights (window mode only)
        let mut groups: Vec<(*const FlatEncoder, Vec<usize>)> = Vec::new();
        for (j, e) in encoders.iter_mut().enumerate() {
            let (scan, extra) = (&scans[j * nb..(j + 1) * nb], &extras[j * ne..(j + 1) * ne]);
            if e.weights.is_none() {
                e.load_weights(enc)?;
            }
            let shared = match &e.weights {
                Some(OnlineWeights::Kernels(flat, _)) if c.history == HistoryMode::Window => Some(Arc::as_ptr(flat)),
                _ => None,
            };
            let Some(key) = shared else {
                emb[j * hd..(j + 1) * hd].copy_from_slice(&e.step(enc, scan, extra)?);
                continue;
            };
            let row = e.project(enc, scan, extra, 1)?;
            debug_assert_eq!(row.len(), g);
            e.push_window(0, &row, scan, extra, w);
            match groups.iter_mut().find(|(k, _)| *k == key) {
                Some((_, members)) => members.push(j),
                None => groups.push((key, vec![j])),
            }
        }
        for (_, members) in groups {
            // the first member's scratch, lent for the group (recur_windows reads nothing left in it)
            let (flat, mut ws) = match &mut encoders[members[0]].weights {
                Some(OnlineWeights::Kernels(flat, ws)) => (Arc::clone(flat), std::mem::take(ws)),
                _ => unreachable!("grouped encoders compute with the kernels"),
            };
            let windows: Vec<Option<(&[f32], usize)>> =
                members.iter().map(|&j| Some((&encoders[j].proj[0][..], encoders[j].proj_head[0]))).collect();
            let rows = flat.recur_windows(&windows, w, &mut ws);
            for (r, &j) in members.iter().enumerate() {
                emb[j * hd..(j + 1) * hd].copy_from_slice(&rows[r * hd..(r + 1) * hd]);
            }
            if let Some(OnlineWeights::Kernels(_, slot)) = &mut encoders[members[0]].weights {
                *slot = ws;
            }
        }
        Ok(emb)
    }

    /// Embeddings (`T × hidden`) of the windows ending at each of `T` states of one fresh episode
    /// (`scans`: T × n_beams, `extras`: T × n_extra), under the weights this encoder holds: the bits
    /// [`OnlineEncoder::step`] gives for a one-env encoder reset and stepped through the same states.
    /// `None` where that needs stepping (candle, or episode mode). Leaves every env's state as it was.
    ///
    /// Why: stepped, every LSTM step of every window reads all of `W_hh` for one row; here the `T`
    /// windows run their recurrences together, one read per time step for all of them. Each state
    /// is projected alone, as a step projects it, and each window output is the same sequential
    /// FMA chain whatever rows lie beside it (the kernels' `recur_windows`).
    pub fn embed_fresh_episode(&mut self, enc: &Encoder, scans: &[f32], extras: &[f32]) -> Result<Option<Vec<f32>>> {
        let c = enc.config();
        if self.candle || c.history != HistoryMode::Window {
            return Ok(None);
        }
        let (nb, ne, w, g) = (c.n_beams, c.n_extra, c.window, 4 * c.lstm_hidden);
        let t = scans.len() / nb.max(1);
        if scans.len() != t * nb || extras.len() != t * ne {
            return Err(shape_err(
                "episode states (T × n_beams, T × n_extra)",
                format!("{t} × {nb}, {t} × {ne}"),
                format!("{} + {} values", scans.len(), extras.len()),
            ));
        }
        if self.weights.is_none() {
            self.load_weights(enc)?;
        }
        let Some(OnlineWeights::Kernels(flat, ws)) = self.weights.as_mut() else { return Ok(None) };
        if t == 0 {
            return Ok(Some(Vec::new()));
        }
        // The window ending at state j is rows j..j + w of the projections left-padded by w − 1
        // copies of the first state's, as the ring of a fresh env holds them.
        let mut padded = vec![0f32; (w - 1 + t) * g];
        for j in 0..t {
            flat.project(&scans[j * nb..(j + 1) * nb], &extras[j * ne..(j + 1) * ne], 1, ws)?;
            padded[(w - 1 + j) * g..(w + j) * g].copy_from_slice(&ws.z[..g]);
        }
        let (first, rest) = padded.split_at_mut((w - 1) * g);
        for row in first.chunks_exact_mut(g) {
            row.copy_from_slice(&rest[..g]);
        }
        let windows: Vec<Option<(&[f32], usize)>> = (0..t).map(|j| Some((&padded[j * g..(j + w) * g], 0))).collect();
        Ok(Some(flat.recur_windows(&windows, w, ws)))
    }

    fn window_embed(&mut self, enc: &Encoder) -> Result<Vec<f32>> {
        let c = enc.config();
        let (n, hd, w) = (self.num_envs, c.lstm_hidden, c.window);
        let g = 4 * hd;
        // an env never stepped has zero projections (its φ is not meaningful until stepped)
        let windows: Vec<Option<(&[f32], usize)>> =
            self.proj.iter().zip(&self.proj_head).map(|(p, &head)| (p.len() == w * g).then_some((&p[..], head))).collect();
        match self.weights.as_mut().expect("weights loaded") {
            OnlineWeights::Kernels(flat, ws) => Ok(flat.recur_windows(&windows, w, ws)),
            OnlineWeights::Candle(wt) => {
                let mut buf = vec![0f32; w * n * g];
                for (i, win) in windows.iter().enumerate() {
                    let Some((ring, head)) = win else { continue };
                    for k in 0..w {
                        let slot = (head + k) % w;
                        buf[(k * n + i) * g..(k * n + i + 1) * g].copy_from_slice(&ring[slot * g..(slot + 1) * g]);
                    }
                }
                let p = Tensor::from_vec(buf, (w, n, g), &Device::Cpu)?;
                Ok(enc.run_infer(wt, &p)?.flatten_all()?.to_vec1()?)
            }
        }
    }

    /// Recomputes every env's cached state from its raw history with `enc`'s current weights (call after the
    /// weights change so that φ stays exactly the definition).
    pub fn rebuild(&mut self, enc: &Encoder) -> Result<()> {
        self.load_weights(enc)?;
        let c = enc.config();
        let hd = c.lstm_hidden;
        for i in 0..self.num_envs {
            if self.steps[i] == 0 {
                continue;
            }
            let len = self.raw_scans[i].len() / c.n_beams;
            let (scans, extras) = (std::mem::take(&mut self.raw_scans[i]), std::mem::take(&mut self.raw_extras[i]));
            let p = self.project(enc, &scans, &extras, len);
            (self.raw_scans[i], self.raw_extras[i]) = (scans, extras);
            let p = p?;
            match c.history {
                HistoryMode::Window => {
                    self.proj[i] = p;
                    self.proj_head[i] = 0;
                }
                HistoryMode::Episode => {
                    let (h, cc) = match self.weights.as_mut().expect("weights loaded") {
                        OnlineWeights::Kernels(flat, ws) => {
                            ws.z = p;
                            let off: Vec<usize> = (0..=len).collect();
                            flat.recur(&off, ws, None);
                            (ws.h[(len - 1) * hd..len * hd].to_vec(), ws.c[(len - 1) * hd..len * hd].to_vec())
                        }
                        OnlineWeights::Candle(wt) => {
                            let p = Tensor::from_vec(p, (len, 1, 4 * hd), &Device::Cpu)?;
                            let mut h = Tensor::zeros((1, hd), candle_core::DType::F32, &Device::Cpu)?;
                            let mut cc = h.clone();
                            for t in 0..len {
                                let (h2, c2) = enc.cell(wt, &p.get(t)?, &h, &cc)?;
                                h = h2;
                                cc = c2;
                            }
                            (h.flatten_all()?.to_vec1::<f32>()?, cc.flatten_all()?.to_vec1::<f32>()?)
                        }
                    };
                    self.h[i * hd..(i + 1) * hd].copy_from_slice(&h);
                    self.c[i * hd..(i + 1) * hd].copy_from_slice(&cc);
                }
            }
        }
        Ok(())
    }
}

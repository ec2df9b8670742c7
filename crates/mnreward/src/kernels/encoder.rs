//! The encoder's forward pass and its backward pass (backpropagation through time over the packed
//! history) on plain slices, in the layout [`crate::Encoder`] defines.
//!
//! Rows are time-major and packed like [`Packed`]: step `k` owns rows
//! `off[k]..off[k + 1]`, and the sequences still running at step `k + 1` are the first rows of step
//! `k`. Window mode is the special case of equal steps.

use crate::config::EncoderConfig;
use crate::error::{check_finite, shape_err, Result};

use super::math::sigmoid_f32;

use super::gemm::{add_bias, add_column_sums, matmul, small_rows_matmul_acc, AlignedVec, Mat, SMALL_COLS};

/// The encoder's input normalisation (see [`crate::Encoder::normalise`]).
pub(crate) fn normalise(c: &EncoderConfig, scans: &[f32], extras: &[f32], n: usize) -> Result<(Vec<f32>, Vec<f32>)> {
    if scans.len() != n * c.n_beams {
        return Err(shape_err("scans (n × n_beams)", format!("{n} × {}", c.n_beams), scans.len()));
    }
    if extras.len() != n * c.n_extra {
        return Err(shape_err("extras (n × n_extra)", format!("{n} × {}", c.n_extra), extras.len()));
    }
    check_finite("scans", scans)?;
    check_finite("extras", extras)?;
    let mut s = Vec::with_capacity(scans.len());
    let (lo, hi) = (c.min_range, c.max_range);
    let inv = 2.0 / (hi / lo).ln();
    for &r in scans {
        s.push((r.clamp(lo, hi) / lo).ln() * inv - 1.0);
    }
    let mut g = Vec::with_capacity(n * c.goal_inputs());
    for e in extras.chunks(c.n_extra.max(1)).take(n) {
        if c.n_extra >= 2 {
            g.push(e[0] / c.goal_scale);
            g.push(e[1].sin());
            g.push(e[1].cos());
            g.extend_from_slice(&e[2..]);
        } else {
            g.extend(e.iter().map(|x| x / c.goal_scale));
        }
    }
    Ok((s, g))
}

/// Samples' states laid out time-major for one batched LSTM pass (like PyTorch's PackedSequence):
/// step `k` owns rows `off[k]..off[k + 1]`, and the sequences still running at step `k + 1` are the
/// first rows of step `k`. Sample `i`'s embedding is the hidden state of row `out_rows[i]`.
pub(crate) struct Packed {
    pub scans: Vec<f32>,
    pub extras: Vec<f32>,
    pub off: Vec<usize>,
    pub out_rows: Vec<usize>,
    /// Every sample ends at the last step, in order (window mode).
    pub last_step: bool,
}

/// One convolution's sizes (channels-last, no padding).
#[derive(Clone, Debug)]
struct ConvDims {
    l_in: usize,
    c_in: usize,
    l_out: usize,
    c_out: usize,
    k: usize,
    stride: usize,
}

impl ConvDims {
    /// Width of one im2col row: `K · C_in`.
    fn kc(&self) -> usize {
        self.k * self.c_in
    }
}

/// Layer sizes, and where each parameter sits in [`crate::Encoder::params`] order.
#[derive(Clone, Debug)]
pub(crate) struct Dims {
    convs: Vec<ConvDims>,
    flat: usize,
    scan_f: usize,
    goal_in: usize,
    goal_f: usize,
    x_in: usize,
    pub h: usize,
}

impl Dims {
    fn new(cfg: &EncoderConfig) -> Result<Self> {
        let lens = cfg.validate()?;
        let (mut l_in, mut c_in) = (cfg.n_beams, 1usize);
        let mut convs = Vec::new();
        for (c, &l_out) in cfg.conv.iter().zip(&lens) {
            convs.push(ConvDims { l_in, c_in, l_out, c_out: c.channels, k: c.kernel, stride: c.stride });
            (l_in, c_in) = (l_out, c.channels);
        }
        let (scan_f, goal_f) = (cfg.scan_features, cfg.goal_features);
        Ok(Self { convs, flat: l_in * c_in, scan_f, goal_in: cfg.goal_inputs(), goal_f, x_in: scan_f + goal_f, h: cfg.lstm_hidden })
    }

    /// Number of encoder parameters (tensors).
    pub fn n_params(&self) -> usize {
        2 * self.convs.len() + 7
    }

    fn scan_w(&self) -> usize {
        2 * self.convs.len()
    }
    fn scan_b(&self) -> usize {
        self.scan_w() + 1
    }
    fn goal_w(&self) -> usize {
        self.scan_w() + 2
    }
    fn goal_b(&self) -> usize {
        self.scan_w() + 3
    }
    fn w_ih(&self) -> usize {
        self.scan_w() + 4
    }
    fn w_hh(&self) -> usize {
        self.scan_w() + 5
    }
    fn bias(&self) -> usize {
        self.scan_w() + 6
    }
}

/// Activations kept for the backward pass, and the backward pass's own buffers. Reused across calls,
/// so that a steady training loop allocates nothing after its first step.
#[derive(Default)]
pub(crate) struct Workspace {
    scan: Vec<f32>,
    goal: Vec<f32>,
    /// Per convolution: its im2col matrix and its post-ReLU output.
    cols: Vec<Vec<f32>>,
    acts: Vec<Vec<f32>>,
    /// `[rows, scan_f + goal_f]`: post-ReLU scan and goal features, the LSTM input.
    merged: Vec<f32>,
    /// `[rows, 4H]`: gate pre-activations, then the gates `i f g o`, then (backward) their gradients.
    pub(crate) z: Vec<f32>,
    pub(crate) c: Vec<f32>,
    tanh_c: Vec<f32>,
    pub(crate) h: Vec<f32>,
    /// Each row's previous state (zero at a sequence's first step), aligned with its own row.
    h_prev: Vec<f32>,
    c_prev: Vec<f32>,
    dh: Vec<f32>,
    dc: Vec<f32>,
    d_merged: Vec<f32>,
    d_act: Vec<f32>,
    d_act_next: Vec<f32>,
    d_col: Vec<f32>,
    d_kernel: Vec<f32>,
}

/// The encoder's parameters as flat `f32` vectors in [`crate::Encoder::params`] order and PyTorch layouts,
/// plus each convolution kernel as an im2col matrix `[K·C_in, C_out]`.
#[derive(Clone)]
pub(crate) struct FlatEncoder {
    cfg: EncoderConfig,
    dims: Dims,
    params: Vec<Vec<f32>>,
    conv_cols: Vec<Vec<f32>>,
    /// `W_hhᵀ` row-major `[H, 4H]` (forward) and `W_hh` `[4H, H]` (backward), aligned, for
    /// [`small_rows_matmul_acc`].
    w_hh_t: AlignedVec,
    w_hh: AlignedVec,
}

impl FlatEncoder {
    /// An encoder of `cfg` with parameter values `params` (flat, in [`crate::Encoder::params`] order
    /// and PyTorch layouts).
    pub fn new(cfg: EncoderConfig, params: Vec<Vec<f32>>) -> Result<Self> {
        let dims = Dims::new(&cfg)?;
        if params.len() != dims.n_params() {
            return Err(shape_err("encoder parameters (tensors)", dims.n_params(), params.len()));
        }
        Ok(Self::from_parts(cfg, dims, params))
    }

    fn from_parts(cfg: EncoderConfig, dims: Dims, params: Vec<Vec<f32>>) -> Self {
        let mut s = Self { cfg, dims, params, conv_cols: vec![], w_hh_t: AlignedVec::default(), w_hh: AlignedVec::default() };
        s.refresh_kernels();
        s
    }

    /// Re-derives the im2col kernels and `W_hhᵀ` after the parameters change.
    fn refresh_kernels(&mut self) {
        let (hd, w_hh) = (self.dims.h, &self.params[self.dims.w_hh()]);
        let w_hh_t: Vec<f32> = (0..hd * 4 * hd).map(|i| w_hh[(i % (4 * hd)) * hd + i / (4 * hd)]).collect();
        self.w_hh_t = AlignedVec::from_slice(&w_hh_t);
        self.w_hh = AlignedVec::from_slice(w_hh);
        self.conv_cols = self
            .dims
            .convs
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let w = &self.params[2 * i];
                let mut col = vec![0f32; d.kc() * d.c_out];
                for co in 0..d.c_out {
                    for ci in 0..d.c_in {
                        for kk in 0..d.k {
                            col[(kk * d.c_in + ci) * d.c_out + co] = w[(co * d.c_in + ci) * d.k + kk];
                        }
                    }
                }
                col
            })
            .collect();
    }

    pub fn dims(&self) -> &Dims {
        &self.dims
    }

    pub fn params(&self) -> &[Vec<f32>] {
        &self.params
    }

    /// Plain SGD: `θ ← θ − lr·g` on every parameter.
    pub fn sgd_step(&mut self, grads: &[Vec<f32>], lr: f32) {
        for (p, g) in self.params.iter_mut().zip(grads) {
            for (v, &d) in p.iter_mut().zip(g) {
                *v -= lr * d;
            }
        }
        self.refresh_kernels();
    }

    /// Zeroed gradients, one vector per parameter.
    pub fn zero_grads(&self) -> Vec<Vec<f32>> {
        self.params.iter().map(|p| vec![0.0; p.len()]).collect()
    }

    /// LSTM input projections `W_ih x + b` of `n` raw states into `ws.z` (`[n, 4H]`), keeping the
    /// activations the backward pass needs. Checks sizes and finiteness.
    pub fn project(&self, scans: &[f32], extras: &[f32], n: usize, ws: &mut Workspace) -> Result<()> {
        let d = &self.dims;
        let p = &self.params;
        (ws.scan, ws.goal) = normalise(&self.cfg, scans, extras, n)?;
        ws.cols.resize_with(d.convs.len(), Vec::new);
        ws.acts.resize_with(d.convs.len(), Vec::new);
        for (i, cd) in d.convs.iter().enumerate() {
            let (done, rest) = ws.acts.split_at_mut(i);
            let input = if i == 0 { &ws.scan } else { &done[i - 1] };
            let kc = cd.kc();
            let col = &mut ws.cols[i];
            col.resize(n * cd.l_out * kc, 0.0);
            // im2col on channels-last input: output position p reads one contiguous [K, C_in] slice.
            for r in 0..n {
                let x = &input[r * cd.l_in * cd.c_in..(r + 1) * cd.l_in * cd.c_in];
                for pos in 0..cd.l_out {
                    let at = (r * cd.l_out + pos) * kc;
                    col[at..at + kc].copy_from_slice(&x[pos * cd.stride * cd.c_in..pos * cd.stride * cd.c_in + kc]);
                }
            }
            let act = &mut rest[0];
            act.resize(n * cd.l_out * cd.c_out, 0.0);
            matmul(act, cd.c_out, Mat::new(col, n * cd.l_out, kc), Mat::new(&self.conv_cols[i], kc, cd.c_out), false);
            add_bias(act, cd.c_out, n * cd.l_out, &p[2 * i + 1], true);
        }
        let last = ws.acts.last().unwrap_or(&ws.scan);
        ws.merged.resize(n * d.x_in, 0.0);
        matmul(&mut ws.merged, d.x_in, Mat::new(last, n, d.flat), Mat::new(&p[d.scan_w()], d.scan_f, d.flat).t(), false);
        add_bias(&mut ws.merged, d.x_in, n, &p[d.scan_b()], true);
        let goal_out = &mut ws.merged[d.scan_f..];
        matmul(goal_out, d.x_in, Mat::new(&ws.goal, n, d.goal_in), Mat::new(&p[d.goal_w()], d.goal_f, d.goal_in).t(), false);
        add_bias(goal_out, d.x_in, n, &p[d.goal_b()], true);
        let g4 = 4 * d.h;
        ws.z.resize(n * g4, 0.0);
        matmul(&mut ws.z, g4, Mat::new(&ws.merged, n, d.x_in), Mat::new(&p[d.w_ih()], g4, d.x_in).t(), false);
        add_bias(&mut ws.z, g4, n, &p[d.bias()], false);
        Ok(())
    }

    /// Runs the LSTM over the projections in `ws.z`, packed by `off`, from a zero state or from
    /// `init = (h, c)` of the first step's rows; afterwards `ws.h` holds every row's hidden state.
    pub fn recur(&self, off: &[usize], ws: &mut Workspace, init: Option<(&[f32], &[f32])>) {
        let hd = self.dims.h;
        let g4 = 4 * hd;
        let total = *off.last().unwrap_or(&0);
        debug_assert_eq!(ws.z.len(), total * g4);
        for buf in [&mut ws.c, &mut ws.tanh_c, &mut ws.h, &mut ws.h_prev, &mut ws.c_prev] {
            buf.resize(total * hd, 0.0);
        }
        let first = off.get(1).copied().unwrap_or(0);
        match init {
            Some((h0, c0)) => {
                ws.h_prev[..first * hd].copy_from_slice(h0);
                ws.c_prev[..first * hd].copy_from_slice(c0);
            }
            None => {
                ws.h_prev[..first * hd].fill(0.0);
                ws.c_prev[..first * hd].fill(0.0);
            }
        }
        let w_hh = Mat::new(&self.params[self.dims.w_hh()], g4, hd).t();
        for k in 0..off.len() - 1 {
            let (r0, r1) = (off[k], off[k + 1]);
            let n = r1 - r0;
            if k > 0 || init.is_some() {
                // from a zero state the first step has no recurrent product
                // per-step batches are small (1–64 rows): gemm would repack W_hh on every call
                if g4.is_multiple_of(SMALL_COLS) {
                    small_rows_matmul_acc(&mut ws.z[r0 * g4..r1 * g4], &ws.h_prev[r0 * hd..r1 * hd], self.w_hh_t.as_slice(), n, hd, g4);
                } else {
                    matmul(&mut ws.z[r0 * g4..r1 * g4], g4, Mat::new(&ws.h_prev[r0 * hd..r1 * hd], n, hd), w_hh, true);
                }
            }
            let rows = r0 * hd..r1 * hd;
            gates_forward(
                &mut ws.z[r0 * g4..r1 * g4],
                &ws.c_prev[rows.clone()],
                &mut ws.c[rows.clone()],
                &mut ws.tanh_c[rows.clone()],
                &mut ws.h[rows],
                hd,
            );
            if k + 2 < off.len() {
                // the sequences still running at step k + 1 are this step's first rows
                let n1 = off[k + 2] - r1;
                ws.h_prev[r1 * hd..(r1 + n1) * hd].copy_from_slice(&ws.h[r0 * hd..(r0 + n1) * hd]);
                ws.c_prev[r1 * hd..(r1 + n1) * hd].copy_from_slice(&ws.c[r0 * hd..(r0 + n1) * hd]);
            }
        }
    }

    /// The online window's LSTM: `windows[i] = (ring, head)` holds env `i`'s `w` input projections
    /// (`[w, 4H]`, a ring whose oldest row is `head`; `None`: zeros), run from a zero state; returns
    /// the last hidden state of each (`[n, H]`).
    /// The same products and gate math as [`FlatEncoder::recur`] on the time-major packing, so the
    /// same bits, but one time step's `n` rows at a time in a small scratch: the packed copy of all
    /// `w · n` rows (400 KB for 8 envs) pushed `W_hh` out of L2 on every step.
    pub fn recur_windows(&self, windows: &[Option<(&[f32], usize)>], w: usize, ws: &mut Workspace) -> Vec<f32> {
        let (n, hd) = (windows.len(), self.dims.h);
        let g4 = 4 * hd;
        ws.z.resize(n * g4, 0.0);
        for buf in [&mut ws.c, &mut ws.tanh_c, &mut ws.h, &mut ws.h_prev, &mut ws.c_prev] {
            buf.resize(n * hd, 0.0);
        }
        ws.c_prev.fill(0.0);
        for k in 0..w {
            for (i, win) in windows.iter().enumerate() {
                let dst = &mut ws.z[i * g4..(i + 1) * g4];
                match win {
                    Some((ring, head)) => {
                        let slot = (head + k) % w;
                        dst.copy_from_slice(&ring[slot * g4..(slot + 1) * g4]);
                    }
                    None => dst.fill(0.0),
                }
            }
            if k > 0 {
                // from a zero state the first step has no recurrent product
                if g4.is_multiple_of(SMALL_COLS) {
                    small_rows_matmul_acc(&mut ws.z, &ws.h_prev, self.w_hh_t.as_slice(), n, hd, g4);
                } else {
                    let w_hh = Mat::new(&self.params[self.dims.w_hh()], g4, hd).t();
                    matmul(&mut ws.z, g4, Mat::new(&ws.h_prev, n, hd), w_hh, true);
                }
            }
            gates_forward(&mut ws.z, &ws.c_prev, &mut ws.c, &mut ws.tanh_c, &mut ws.h, hd);
            std::mem::swap(&mut ws.h, &mut ws.h_prev);
            std::mem::swap(&mut ws.c, &mut ws.c_prev);
        }
        ws.h_prev.clone()
    }

    /// Embeddings `[packed.out_rows.len(), H]` of the packed samples; the workspace keeps what
    /// [`FlatEncoder::backward`] needs.
    pub fn forward(&self, packed: &Packed, ws: &mut Workspace) -> Result<Vec<f32>> {
        let total = *packed.off.last().unwrap_or(&0);
        self.project(&packed.scans, &packed.extras, total, ws)?;
        self.recur(&packed.off, ws, None);
        let hd = self.dims.h;
        let mut emb = Vec::with_capacity(packed.out_rows.len() * hd);
        for &r in &packed.out_rows {
            emb.extend_from_slice(&ws.h[r * hd..(r + 1) * hd]);
        }
        Ok(emb)
    }

    /// Adds to `grads` the gradient of a loss whose gradient with respect to the embeddings of the
    /// last [`FlatEncoder::forward`] is `d_emb`. Overwrites the workspace's activations.
    pub fn backward(&self, packed: &Packed, ws: &mut Workspace, d_emb: &[f32], grads: &mut [Vec<f32>]) {
        let d = &self.dims;
        let p = &self.params;
        let (hd, g4) = (d.h, 4 * d.h);
        let off = &packed.off;
        let total = *off.last().unwrap_or(&0);
        let n_steps = off.len() - 1;
        ws.dh.clear();
        ws.dh.resize(total * hd, 0.0);
        ws.dc.clear();
        ws.dc.resize(total * hd, 0.0);
        for (i, &r) in packed.out_rows.iter().enumerate() {
            for (a, &b) in ws.dh[r * hd..(r + 1) * hd].iter_mut().zip(&d_emb[i * hd..(i + 1) * hd]) {
                *a += b;
            }
        }
        let w_hh = Mat::new(&p[d.w_hh()], g4, hd);
        for k in (0..n_steps).rev() {
            let (r0, r1) = (off[k], off[k + 1]);
            let (dc_before, dc_here) = ws.dc.split_at_mut(r0 * hd);
            let dc_prev = if k > 0 { Some(&mut dc_before[off[k - 1] * hd..]) } else { None };
            gates_backward(
                &mut ws.z[r0 * g4..r1 * g4],
                &ws.tanh_c[r0 * hd..r1 * hd],
                &ws.c_prev[r0 * hd..r1 * hd],
                &ws.dh[r0 * hd..r1 * hd],
                &dc_here[..(r1 - r0) * hd],
                dc_prev,
                hd,
            );
            if k > 0 {
                // dh_{t−1} += dz_t · W_hh
                let (dh_before, _) = ws.dh.split_at_mut(r0 * hd);
                let (dh_prev, dz) = (&mut dh_before[off[k - 1] * hd..], &ws.z[r0 * g4..r1 * g4]);
                if hd.is_multiple_of(SMALL_COLS) {
                    small_rows_matmul_acc(dh_prev, dz, self.w_hh.as_slice(), r1 - r0, g4, hd);
                } else {
                    matmul(dh_prev, hd, Mat::new(dz, r1 - r0, g4), w_hh, true);
                }
            }
        }
        // Weight gradients of the LSTM, each one product over all steps.
        let first = off.get(1).copied().unwrap_or(total);
        let rec = total - first;
        let dz_rec = Mat::new(&ws.z[first * g4..], rec, g4).t();
        matmul(&mut grads[d.w_hh()], hd, dz_rec, Mat::new(&ws.h_prev[first * hd..], rec, hd), true);
        matmul(&mut grads[d.w_ih()], d.x_in, Mat::new(&ws.z, total, g4).t(), Mat::new(&ws.merged, total, d.x_in), true);
        add_column_sums(&mut grads[d.bias()], &ws.z, g4);
        ws.d_merged.resize(total * d.x_in, 0.0);
        matmul(&mut ws.d_merged, d.x_in, Mat::new(&ws.z, total, g4), Mat::new(&p[d.w_ih()], g4, d.x_in), false);
        for (g, &a) in ws.d_merged.iter_mut().zip(&ws.merged) {
            if a <= 0.0 {
                *g = 0.0; // ReLU
            }
        }
        // Dense layers of the scan and goal branches.
        let last = ws.acts.last().unwrap_or(&ws.scan);
        let d_scan = Mat::strided(&ws.d_merged, total, d.scan_f, d.x_in);
        matmul(&mut grads[d.scan_w()], d.flat, d_scan.t(), Mat::new(last, total, d.flat), true);
        let d_goal = Mat::strided(&ws.d_merged[d.scan_f..], total, d.goal_f, d.x_in);
        matmul(&mut grads[d.goal_w()], d.goal_in, d_goal.t(), Mat::new(&ws.goal, total, d.goal_in), true);
        for row in ws.d_merged.chunks_exact(d.x_in) {
            for (g, &v) in grads[d.scan_b()].iter_mut().zip(&row[..d.scan_f]) {
                *g += v;
            }
            for (g, &v) in grads[d.goal_b()].iter_mut().zip(&row[d.scan_f..]) {
                *g += v;
            }
        }
        if d.convs.is_empty() {
            return;
        }
        ws.d_act.resize(total * d.flat, 0.0);
        matmul(&mut ws.d_act, d.flat, d_scan, Mat::new(&p[d.scan_w()], d.scan_f, d.flat), false);
        // Convolutions, last first: ReLU, kernel and bias gradients, then col2im for the layer below.
        for (i, cd) in d.convs.iter().enumerate().rev() {
            let kc = cd.kc();
            let rows = total * cd.l_out;
            for (g, &a) in ws.d_act.iter_mut().zip(&ws.acts[i]) {
                if a <= 0.0 {
                    *g = 0.0;
                }
            }
            ws.d_kernel.resize(kc * cd.c_out, 0.0);
            matmul(&mut ws.d_kernel, cd.c_out, Mat::new(&ws.cols[i], rows, kc).t(), Mat::new(&ws.d_act, rows, cd.c_out), false);
            let gw = &mut grads[2 * i];
            for co in 0..cd.c_out {
                for ci in 0..cd.c_in {
                    for kk in 0..cd.k {
                        gw[(co * cd.c_in + ci) * cd.k + kk] += ws.d_kernel[(kk * cd.c_in + ci) * cd.c_out + co];
                    }
                }
            }
            add_column_sums(&mut grads[2 * i + 1], &ws.d_act, cd.c_out);
            if i == 0 {
                break; // the scan itself needs no gradient
            }
            ws.d_col.resize(rows * kc, 0.0);
            matmul(&mut ws.d_col, kc, Mat::new(&ws.d_act, rows, cd.c_out), Mat::new(&self.conv_cols[i], kc, cd.c_out).t(), false);
            ws.d_act_next.clear();
            ws.d_act_next.resize(total * cd.l_in * cd.c_in, 0.0);
            for r in 0..total {
                let dst = &mut ws.d_act_next[r * cd.l_in * cd.c_in..(r + 1) * cd.l_in * cd.c_in];
                for pos in 0..cd.l_out {
                    let src = &ws.d_col[(r * cd.l_out + pos) * kc..(r * cd.l_out + pos + 1) * kc];
                    let at = pos * cd.stride * cd.c_in;
                    for (a, &b) in dst[at..at + kc].iter_mut().zip(src) {
                        *a += b;
                    }
                }
            }
            std::mem::swap(&mut ws.d_act, &mut ws.d_act_next);
        }
    }
}

/// Whether the CPU has AVX2 and FMA (the elementwise loops are compiled for it when it does).
#[cfg(target_arch = "x86_64")]
fn has_avx2() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
}

/// Compiles `$body` a second time with AVX2 enabled and dispatches at run time. Rust never contracts
/// a·b + c into an FMA on its own, so both versions give the same bits.
macro_rules! avx2_dispatch {
    ($name:ident, $body:ident, ($($arg:ident: $ty:ty),*)) => {
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                unsafe fn wide($($arg: $ty),*) {
                    $body($($arg),*)
                }
                if has_avx2() {
                    // SAFETY: the CPU supports the features `wide` is compiled for (checked just now).
                    return unsafe { wide($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}

/// `tanh(x) = 2σ(2x) − 1`, with the crate's vectorisable sigmoid.
#[inline(always)]
fn tanh_f32(x: f32) -> f32 {
    sigmoid_f32(x * 2.0) * 2.0 - 1.0
}

/// The LSTM cell on `n` rows: `z` (pre-activations `[n, 4H]`, gates `i f g o`) becomes the gates;
/// `c = f·c_prev + i·g`, `h = o·tanh(c)`.
#[inline(always)]
fn gates_forward_body(z: &mut [f32], c_prev: &[f32], c: &mut [f32], tanh_c: &mut [f32], h: &mut [f32], hd: usize) {
    for ((((zr, cp), cr), tr), hr) in z
        .chunks_exact_mut(4 * hd)
        .zip(c_prev.chunks_exact(hd))
        .zip(c.chunks_exact_mut(hd))
        .zip(tanh_c.chunks_exact_mut(hd))
        .zip(h.chunks_exact_mut(hd))
    {
        let (zi, rest) = zr.split_at_mut(hd);
        let (zf, rest) = rest.split_at_mut(hd);
        let (zg, zo) = rest.split_at_mut(hd);
        cell_row(zi, zf, zg, zo, cp, cr, tr, hr);
    }
}

/// One row of [`gates_forward`]. Separate `&mut` arguments tell the compiler that the slices do not
/// overlap (slices split inside one function carry no such guarantee), so the loop vectorises.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn cell_row(zi: &mut [f32], zf: &mut [f32], zg: &mut [f32], zo: &mut [f32], cp: &[f32], cr: &mut [f32], tr: &mut [f32], hr: &mut [f32]) {
    let hd = zi.len();
    let (zf, zg, zo, cp, cr, tr, hr) =
        (&mut zf[..hd], &mut zg[..hd], &mut zo[..hd], &cp[..hd], &mut cr[..hd], &mut tr[..hd], &mut hr[..hd]);
    for j in 0..hd {
        let (i, f, g, o) = (sigmoid_f32(zi[j]), sigmoid_f32(zf[j]), tanh_f32(zg[j]), sigmoid_f32(zo[j]));
        let cn = f * cp[j] + i * g;
        let t = tanh_f32(cn);
        (zi[j], zf[j], zg[j], zo[j]) = (i, f, g, o);
        cr[j] = cn;
        tr[j] = t;
        hr[j] = o * t;
    }
}

avx2_dispatch!(gates_forward, gates_forward_body, (z: &mut [f32], c_prev: &[f32], c: &mut [f32], tanh_c: &mut [f32], h: &mut [f32], hd: usize));

/// Backward of [`gates_forward`] on one step's `n` rows: the gates in `z` become `dL/dz`; `dc` is the
/// carried cell gradient of these rows, and `dc·f` is added to the previous step's rows `dc_prev`.
#[inline(always)]
fn gates_backward_body(z: &mut [f32], tanh_c: &[f32], c_prev: &[f32], dh: &[f32], dc: &[f32], dc_prev: Option<&mut [f32]>, hd: usize) {
    let n = dh.len() / hd;
    let mut dc_prev = dc_prev;
    for r in 0..n {
        let zr = &mut z[r * 4 * hd..(r + 1) * 4 * hd];
        let (zi, rest) = zr.split_at_mut(hd);
        let (zf, rest) = rest.split_at_mut(hd);
        let (zg, zo) = rest.split_at_mut(hd);
        let rows = r * hd..(r + 1) * hd;
        let (t, cp, dhr, dcr) = (&tanh_c[rows.clone()], &c_prev[rows.clone()], &dh[rows.clone()], &dc[rows.clone()]);
        let mut carry = dc_prev.as_deref_mut().map(|d| &mut d[rows]);
        for j in 0..hd {
            let (i, f, g, o) = (zi[j], zf[j], zg[j], zo[j]);
            let dcell = dcr[j] + dhr[j] * o * (1.0 - t[j] * t[j]);
            zo[j] = dhr[j] * t[j] * o * (1.0 - o);
            zi[j] = dcell * g * i * (1.0 - i);
            zf[j] = dcell * cp[j] * f * (1.0 - f);
            zg[j] = dcell * i * (1.0 - g * g);
            if let Some(cd) = carry.as_deref_mut() {
                cd[j] += dcell * f;
            }
        }
    }
}

avx2_dispatch!(
    gates_backward,
    gates_backward_body,
    (z: &mut [f32], tanh_c: &[f32], c_prev: &[f32], dh: &[f32], dc: &[f32], dc_prev: Option<&mut [f32]>, hd: usize)
);

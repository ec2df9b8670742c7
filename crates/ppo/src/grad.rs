//! Hand-written loss and backward pass of the PPO minibatch objective.
//!
//! candle spends ~1 µs per op and a PPO minibatch step is a few hundred ops, so at hidden width 64
//! dispatch, not arithmetic, dominates (~0.6 ms per 64-sample minibatch). This module computes the
//! very same loss and its exact gradient on plain slices: the matrix products go straight to the
//! `gemm` kernels candle itself uses (runtime-dispatched AVX2/FMA), the rest is simple loops. The tests check it against candle autograd on the same weights;
//! [`crate::PpoConfig::candle_autograd`] switches the update back to candle.

use crate::buffer::Batch;
use crate::model::{Activation, ModelDims};

const HALF_LN_2PI: f32 = 0.918_938_5;

/// Offsets of one dense layer inside the flat parameter vector (weights `[out][inp]`, then bias).
#[derive(Clone, Copy, Debug)]
pub(crate) struct LayerOff {
    w: usize,
    b: usize,
    inp: usize,
    out: usize,
}

/// Layer offsets of actor and critic plus the offset of log σ, in canonical order.
pub(crate) fn layout(dims: &ModelDims) -> (Vec<LayerOff>, Vec<LayerOff>, usize) {
    let mut off = 0;
    let mut net = |out_last: usize| {
        let mut v = Vec::new();
        let mut inp = dims.obs_dim;
        for &out in dims.hidden.iter().chain(std::iter::once(&out_last)) {
            v.push(LayerOff { w: off, b: off + out * inp, inp, out });
            off += out * inp + out;
            inp = out;
        }
        v
    };
    let actor = net(dims.act_dim);
    let critic = net(1);
    (actor, critic, off)
}

/// The loss coefficients the minibatch objective needs.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Coefs {
    pub clip_coef: f32,
    pub clip_vloss: Option<f32>,
    pub vf_coef: f32,
    pub ent_coef: f32,
}

/// Loss parts of one minibatch.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct MbOut {
    pub loss: f32,
    pub policy_loss: f32,
    pub value_loss: f32,
    pub entropy: f32,
    pub approx_kl: f32,
    pub clip_fraction: f32,
}

/// Reusable buffers.
#[derive(Default)]
pub(crate) struct Scratch {
    actor_acts: Vec<Vec<f32>>,
    critic_acts: Vec<Vec<f32>>,
    d_mean: Vec<f32>,
    d_value: Vec<f32>,
    dx: Vec<f32>,
    dy: Vec<f32>,
}

/// C (m×n, row-major, contiguous) = A·B, where A is m×k and B is k×n given by (row, column) strides.
/// A safe wrapper around the `gemm` crate (the kernels candle uses), single-threaded: the products
/// of the update, and what the benchmarks time them with. Panics if a matrix does not fit its slice.
#[allow(clippy::too_many_arguments)]
pub fn matmul(m: usize, n: usize, k: usize, c: &mut [f32], a: &[f32], a_rs: usize, a_cs: usize, b: &[f32], b_rs: usize, b_cs: usize) {
    if m == 0 || n == 0 {
        return;
    }
    assert!(c.len() >= m * n, "matmul: output too small");
    if k == 0 {
        c[..m * n].iter_mut().for_each(|x| *x = 0.0);
        return;
    }
    assert!((m - 1) * a_rs + (k - 1) * a_cs < a.len(), "matmul: lhs out of bounds");
    assert!((k - 1) * b_rs + (n - 1) * b_cs < b.len(), "matmul: rhs out of bounds");
    // SAFETY: all three matrices lie inside their slices (checked above); c does not alias a or b
    // (distinct borrows); read_dst = false, so c's old contents are never read.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            false,
            a.as_ptr(),
            a_cs as isize,
            a_rs as isize,
            b.as_ptr(),
            b_cs as isize,
            b_rs as isize,
            0.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// Forward of one MLP from `input` (b rows); `acts[l]` is the output of layer l (activated
/// except the last). The input is read in place: actor and critic share the minibatch's rows.
#[inline(always)]
fn mlp_forward(layers: &[LayerOff], activation: Activation, p: &[f32], b: usize, input: &[f32], acts: &mut [Vec<f32>]) {
    let n = layers.len();
    for (l, lay) in layers.iter().enumerate() {
        let (inp, out) = (lay.inp, lay.out);
        let (done, rest) = acts.split_at_mut(l);
        let (x, y) = (if l == 0 { input } else { &done[l - 1][..] }, &mut rest[0]);
        y.resize(b * out, 0.0);
        // Y = X Wᵀ (W is [out][inp]: Wᵀ has row stride 1, column stride inp), then + bias, activation.
        matmul(b, out, inp, y, x, inp, 1, &p[lay.w..lay.w + out * inp], 1, inp);
        let bias = &p[lay.b..lay.b + out];
        for yr in y.chunks_exact_mut(out) {
            for (v, &bb) in yr.iter_mut().zip(bias) {
                *v += bb;
            }
        }
        if l + 1 < n {
            // One pass over the whole layer: tanh runs eight lanes at a time.
            activation.apply_in_place(&mut y[..b * out]);
        }
    }
}

/// Backward of one MLP from d(output) in `dy`; writes the gradients into `g` (same layout as `p`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn mlp_backward(
    layers: &[LayerOff],
    activation: Activation,
    p: &[f32],
    b: usize,
    input: &[f32],
    acts: &[Vec<f32>],
    dy: &mut Vec<f32>,
    dx: &mut Vec<f32>,
    g: &mut [f32],
) {
    for (l, lay) in layers.iter().enumerate().rev() {
        let (inp, out) = (lay.inp, lay.out);
        let x = if l == 0 { input } else { &acts[l - 1][..] };
        {
            let (gw, gb) = g[lay.w..lay.b + out].split_at_mut(inp * out);
            // dW = dYᵀ X, db = Σ_rows dY.
            matmul(out, inp, b, gw, dy, 1, out, x, inp, 1);
            gb.iter_mut().for_each(|v| *v = 0.0);
            for dr in dy.chunks_exact(out) {
                for (gv, &d) in gb.iter_mut().zip(dr) {
                    *gv += d;
                }
            }
        }
        if l == 0 {
            break;
        }
        // dX = dY W, times the derivative of the activation that produced X.
        dx.resize(b * inp, 0.0);
        matmul(b, inp, out, dx, dy, out, 1, &p[lay.w..lay.w + out * inp], inp, 1);
        for (d, &h) in dx.iter_mut().zip(&x[..b * inp]) {
            *d *= activation.derivative_from_output(h);
        }
        std::mem::swap(dy, dx);
    }
}

#[inline(always)]
fn loss_and_grad_impl(dims: &ModelDims, p: &[f32], mb: &Batch, c: Coefs, g: &mut [f32], s: &mut Scratch) -> MbOut {
    let (actor, critic, ls_off) = layout(dims);
    let (od, ad) = (dims.obs_dim, dims.act_dim);
    let b = mb.log_probs.len();
    let bf = b as f32;
    g.iter_mut().for_each(|x| *x = 0.0);
    for (acts, net) in [(&mut s.actor_acts, &actor), (&mut s.critic_acts, &critic)] {
        acts.resize(net.len(), Vec::new());
    }
    let input = &mb.obs[..b * od];
    mlp_forward(&actor, dims.activation, p, b, input, &mut s.actor_acts);
    mlp_forward(&critic, dims.activation, p, b, input, &mut s.critic_acts);
    let mean = &s.actor_acts[actor.len() - 1];
    let value = &s.critic_acts[critic.len() - 1];
    let log_std = &p[ls_off..ls_off + ad];
    let inv_std: Vec<f32> = log_std.iter().map(|l| (-l).exp()).collect();
    let ls_sum: f32 = log_std.iter().sum();

    s.d_mean.clear();
    s.d_mean.resize(b * ad, 0.0);
    s.d_value.clear();
    s.d_value.resize(b, 0.0);
    let mut g_ls = vec![0.0f32; ad];
    let (mut pg_sum, mut v_sum, mut kl_sum, mut clipped) = (0.0f32, 0.0f32, 0.0f32, 0usize);
    let (lo, hi) = (1.0 - c.clip_coef, 1.0 + c.clip_coef);
    for i in 0..b {
        // log π(u|s) of the current policy.
        let mut sq = 0.0f32;
        for j in 0..ad {
            let z = (mb.raw_actions[i * ad + j] - mean[i * ad + j]) * inv_std[j];
            sq += z * z;
        }
        let new_logp = -0.5 * sq - (ls_sum + ad as f32 * HALF_LN_2PI);
        let log_ratio = new_logp - mb.log_probs[i];
        let ratio = log_ratio.exp();
        let a = mb.advantages[i];
        // Clipped surrogate; its gradient vanishes where the clipped branch is the smaller one.
        let unclipped = a * ratio;
        let clip_obj = a * ratio.clamp(lo, hi);
        pg_sum += unclipped.min(clip_obj);
        let active = (lo..=hi).contains(&ratio) || unclipped <= clip_obj;
        if active {
            let d_logp = -(a / bf) * ratio;
            for j in 0..ad {
                let z = (mb.raw_actions[i * ad + j] - mean[i * ad + j]) * inv_std[j];
                s.d_mean[i * ad + j] = d_logp * z * inv_std[j];
                g_ls[j] += d_logp * (z * z - 1.0);
            }
        }
        kl_sum += (ratio - 1.0) - log_ratio;
        if (ratio - 1.0).abs() > c.clip_coef {
            clipped += 1;
        }
        // Value loss (½ MSE, optionally clipped around the old value).
        let (v, r) = (value[i], mb.returns[i]);
        let dv = match c.clip_vloss {
            None => {
                v_sum += (v - r) * (v - r);
                v - r
            }
            Some(vc) => {
                let old = mb.values[i];
                let vcl = old + (v - old).clamp(-vc, vc);
                let (l1, l2) = ((v - r) * (v - r), (vcl - r) * (vcl - r));
                v_sum += l1.max(l2);
                if l1 >= l2 {
                    v - r
                } else if (v - old).abs() < vc {
                    vcl - r
                } else {
                    0.0
                }
            }
        };
        s.d_value[i] = c.vf_coef * dv / bf;
    }
    let policy_loss = -pg_sum / bf;
    let value_loss = 0.5 * v_sum / bf;
    let entropy = ls_sum + ad as f32 * (HALF_LN_2PI + 0.5);
    for j in 0..ad {
        // Entropy bonus: d(−c·H)/d log σ_j = −c.
        g[ls_off + j] = g_ls[j] - c.ent_coef;
    }
    s.dy.clear();
    s.dy.extend_from_slice(&s.d_mean);
    mlp_backward(&actor, dims.activation, p, b, input, &s.actor_acts, &mut s.dy, &mut s.dx, g);
    s.dy.clear();
    s.dy.extend_from_slice(&s.d_value);
    mlp_backward(&critic, dims.activation, p, b, input, &s.critic_acts, &mut s.dy, &mut s.dx, g);
    MbOut {
        loss: policy_loss - c.ent_coef * entropy + c.vf_coef * value_loss,
        policy_loss,
        value_loss,
        entropy,
        approx_kl: kl_sum / bf,
        clip_fraction: clipped as f32 / bf,
    }
}

/// PPO minibatch loss and its gradient w.r.t. the flat parameters `p`, written into `g`.
pub(crate) fn loss_and_grad(dims: &ModelDims, p: &[f32], mb: &Batch, c: Coefs, g: &mut [f32], s: &mut Scratch) -> MbOut {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above.
        return unsafe { loss_and_grad_avx2(dims, p, mb, c, g, s) };
    }
    loss_and_grad_impl(dims, p, mb, c, g, s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
// SAFETY (for callers): only called after `is_x86_feature_detected!("avx2")`. The same code with
// its elementwise loops (bias, activation derivative, bias gradient) in 8-wide registers; sums
// over rows stay sequential and Rust never fuses a multiply and an add, so the bits are the same.
unsafe fn loss_and_grad_avx2(dims: &ModelDims, p: &[f32], mb: &Batch, c: Coefs, g: &mut [f32], s: &mut Scratch) -> MbOut {
    loss_and_grad_impl(dims, p, mb, c, g, s)
}

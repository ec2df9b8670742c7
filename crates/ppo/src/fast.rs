//! A hand-written f32 forward pass of [`crate::model::ActorCritic`] for rollout inference.
//!
//! candle costs ~1 µs per op; a batch-4 forward of two 64-wide MLPs is ~20 ops, so rollouts would be
//! dominated by dispatch. These loops compute the same function (checked against the candle
//! forward in the tests) with weights stored input-major so the inner loop is a vectorisable axpy.

use crate::model::{Activation, ModelDims};

#[derive(Clone, Debug)]
struct Dense {
    inp: usize,
    out: usize,
    /// Weights transposed to `[inp][out]`.
    wt: Vec<f32>,
    b: Vec<f32>,
}

impl Dense {
    /// y = W x + b, then the activation if any, for one sample.
    #[inline]
    fn apply(&self, x: &[f32], y: &mut Vec<f32>, activation: Option<Activation>) {
        y.clear();
        y.extend_from_slice(&self.b);
        accumulate(&self.wt, self.out, x, y);
        if let Some(a) = activation {
            a.apply_in_place(y);
        }
    }
}

/// y += Σ_i x_i · Wᵀ[i], row by row: each output is b + x₀w₀ + x₁w₁ + … in that order, every
/// product rounded before its sum (no FMA), so every lane width gives the same bits.
fn accumulate(wt: &[f32], out: usize, x: &[f32], y: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above.
        unsafe { accumulate_avx2(wt, out, x, y) };
        return;
    }
    accumulate_portable(wt, out, x, y);
}

#[inline(always)]
fn accumulate_portable(wt: &[f32], out: usize, x: &[f32], y: &mut [f32]) {
    for (i, &xi) in x.iter().enumerate() {
        if xi == 0.0 {
            continue; // ReLU zeros: half the work of a hidden layer (any zero input adds nothing)
        }
        let row = &wt[i * out..(i + 1) * out];
        for (yj, &w) in y.iter_mut().zip(row) {
            *yj += xi * w;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
// SAFETY (for callers): only called after `is_x86_feature_detected!("avx2")`. The same loop in
// 8-wide registers: Rust never fuses the multiply and the add, so the bits are the portable loop's.
unsafe fn accumulate_avx2(wt: &[f32], out: usize, x: &[f32], y: &mut [f32]) {
    accumulate_portable(wt, out, x, y);
}

/// Plain-loop copy of the actor-critic weights.
#[derive(Clone, Debug)]
pub struct FastActorCritic {
    activation: Activation,
    actor: Vec<Dense>,
    critic: Vec<Dense>,
    /// log σ, one per action dimension.
    pub log_std: Vec<f32>,
}

impl FastActorCritic {
    /// Builds the layers from canonically ordered flat parameters.
    pub fn from_flat(dims: &ModelDims, flat: &[f32]) -> Self {
        let mut off = 0;
        let mut take = |n: usize| {
            let s = &flat[off..off + n];
            off += n;
            s
        };
        let mut nets = Vec::new();
        for out_last in [dims.act_dim, 1] {
            let mut layers = Vec::new();
            let mut inp = dims.obs_dim;
            for &out in dims.hidden.iter().chain(std::iter::once(&out_last)) {
                let w = take(out * inp);
                let mut wt = vec![0.0; out * inp];
                for o in 0..out {
                    for i in 0..inp {
                        wt[i * out + o] = w[o * inp + i];
                    }
                }
                let b = take(out).to_vec();
                layers.push(Dense { inp, out, wt, b });
                inp = out;
            }
            nets.push(layers);
        }
        let log_std = take(dims.act_dim).to_vec();
        let critic = nets.pop().expect("two nets");
        let actor = nets.pop().expect("two nets");
        Self { activation: dims.activation, actor, critic, log_std }
    }

    fn run(net: &[Dense], activation: Activation, x: &[f32], a: &mut Vec<f32>, b: &mut Vec<f32>) {
        let n = net.len();
        let hidden = |k: usize| (k + 1 < n).then_some(activation);
        net[0].apply(x, a, hidden(0));
        for (k, l) in net.iter().enumerate().skip(1) {
            l.apply(a, b, hidden(k));
            std::mem::swap(a, b);
        }
    }

    /// Input width.
    pub fn obs_dim(&self) -> usize {
        self.actor[0].inp
    }

    /// Means (`rows × act_dim`) of normalised observations `obs` (`rows × obs_dim`).
    pub fn means(&self, obs: &[f32]) -> Vec<f32> {
        let d = self.obs_dim();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut out = Vec::with_capacity(obs.len() / d * self.log_std.len());
        for x in obs.chunks_exact(d) {
            Self::run(&self.actor, self.activation, x, &mut a, &mut b);
            out.extend_from_slice(&a);
        }
        out
    }

    /// Values (one per row) of normalised observations.
    pub fn values(&self, obs: &[f32]) -> Vec<f32> {
        let d = self.obs_dim();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        obs.chunks_exact(d)
            .map(|x| {
                Self::run(&self.critic, self.activation, x, &mut a, &mut b);
                a[0]
            })
            .collect()
    }
}

/// log N(u; μ, σ) summed over dimensions, with log σ given.
pub fn gaussian_log_prob(u: &[f32], mean: &[f32], log_std: &[f32]) -> f32 {
    const HALF_LN_2PI: f32 = 0.918_938_5;
    u.iter()
        .zip(mean)
        .zip(log_std)
        .map(|((&u, &m), &ls)| {
            let z = (u - m) * (-ls).exp();
            -0.5 * z * z - ls - HALF_LN_2PI
        })
        .sum()
}

/// Entropy of the diagonal Gaussian: Σ (log σ + ½ ln 2πe).
pub fn gaussian_entropy(log_std: &[f32]) -> f32 {
    const HALF_LN_2PIE: f32 = 1.418_938_5;
    log_std.iter().map(|ls| ls + HALF_LN_2PIE).sum()
}

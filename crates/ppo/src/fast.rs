//! A hand-written f32 forward pass of [`crate::model::ActorCritic`] for rollout inference.
//!
//! candle costs ~1 µs per op; a batch-4 forward of two 64-wide MLPs is ~20 ops, so rollouts would be
//! dominated by dispatch. These loops compute the same function (checked against the candle
//! forward in the tests) with weights stored input-major so the inner loop is a vectorisable axpy.
//! The rows of a batch (the envs of one step) go through each layer four at a time, their sums
//! held in registers, with the bits of one row at a time (a unit test checks every grouping).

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
    /// ys = W x + b for every row of `xs` (`rows × inp`, row-major), then the activation if any.
    #[inline]
    fn apply_rows(&self, xs: &[f32], ys: &mut Vec<f32>, activation: Option<Activation>) {
        let rows = xs.len() / self.inp;
        ys.clear();
        for _ in 0..rows {
            ys.extend_from_slice(&self.b);
        }
        accumulate_rows(&self.wt, self.inp, self.out, xs, ys);
        if let Some(a) = activation {
            a.apply_in_place(ys); // elementwise, so the same bits whatever the rows beside a value
        }
    }
}

/// ys += each row of `xs` times Wᵀ: each output is b + x₀w₀ + x₁w₁ + … in that order, every product
/// rounded before its sum (no FMA) and zero inputs skipped, so every lane width and every grouping
/// of rows gives the same bits as [`accumulate_portable`] on one row.
fn accumulate_rows(wt: &[f32], inp: usize, out: usize, xs: &[f32], ys: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above.
        unsafe { accumulate_rows_avx2(wt, inp, out, xs, ys) };
        return;
    }
    for (x, y) in xs.chunks_exact(inp).zip(ys.chunks_exact_mut(out)) {
        accumulate_portable(wt, 0..out, out, x, y);
    }
}

/// y[cols] += Σ_i x_i · Wᵀ[i][cols] for one row, input by input.
#[inline(always)]
fn accumulate_portable(wt: &[f32], cols: std::ops::Range<usize>, out: usize, x: &[f32], y: &mut [f32]) {
    for (i, &xi) in x.iter().enumerate() {
        if xi == 0.0 {
            continue; // ReLU zeros: half the work of a hidden layer (any zero input adds nothing)
        }
        let row = &wt[i * out + cols.start..i * out + cols.end];
        for (yj, &w) in y[cols.clone()].iter_mut().zip(row) {
            *yj += xi * w;
        }
    }
}

/// Four rows at a time, then one: a block's partial sums stay in registers across the whole input,
/// and each weight loaded serves every row of the block (a row at a time, the sums went through
/// memory at every input and the weights were read once per row).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
// SAFETY (for callers): only called after `is_x86_feature_detected!("avx2")`, with `xs` a whole
// number of `inp`-wide rows and `ys` as many `out`-wide rows.
unsafe fn accumulate_rows_avx2(wt: &[f32], inp: usize, out: usize, xs: &[f32], ys: &mut [f32]) {
    let rows = xs.len() / inp;
    assert!(wt.len() == inp * out && ys.len() == rows * out);
    let mut r = 0;
    while r + 4 <= rows {
        // 4 rows × 16 outputs: 8 of the 16 ymm registers hold sums, the rest weights and inputs.
        block_avx2::<4, 2>(wt, inp, out, &xs[r * inp..(r + 4) * inp], &mut ys[r * out..(r + 4) * out]);
        r += 4;
    }
    while r < rows {
        // 1 row × 64 outputs: eight independent sums hide the adds' latency.
        block_avx2::<1, 8>(wt, inp, out, &xs[r * inp..(r + 1) * inp], &mut ys[r * out..(r + 1) * out]);
        r += 1;
    }
}

/// `R` rows of `ys` += `xs` · Wᵀ, in column tiles of 8·`H` outputs, then tiles of 8, then the last
/// few outputs in one masked register per row.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
// SAFETY (for callers): AVX2 present; `xs` is `R × inp`, `ys` is `R × out`, `wt` is `inp × out`.
unsafe fn block_avx2<const R: usize, const H: usize>(wt: &[f32], inp: usize, out: usize, xs: &[f32], ys: &mut [f32]) {
    let mut c = 0;
    while c + 8 * H <= out {
        tile_avx2::<R, H>(wt, inp, out, c, xs, ys);
        c += 8 * H;
    }
    while c + 8 <= out {
        tile_avx2::<R, 1>(wt, inp, out, c, xs, ys);
        c += 8;
    }
    if c < out {
        tile_masked_avx2::<R>(wt, inp, out, c, xs, ys);
    }
}

/// Outputs `c..c + 8H` of `R` rows, their sums held in `R × H` registers over all `inp` inputs.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
// SAFETY (for callers): AVX2 present; `c + 8H ≤ out`, `xs` is `R × inp`, `ys` is `R × out`, `wt` is
// `inp × out` (the slices' lengths bound every pointer below).
unsafe fn tile_avx2<const R: usize, const H: usize>(wt: &[f32], inp: usize, out: usize, c: usize, xs: &[f32], ys: &mut [f32]) {
    use std::arch::x86_64::*;
    debug_assert!(c + 8 * H <= out && xs.len() == R * inp && ys.len() == R * out && wt.len() == inp * out);
    let mut sums = [[_mm256_setzero_ps(); H]; R];
    for (r, row) in sums.iter_mut().enumerate() {
        for (h, s) in row.iter_mut().enumerate() {
            *s = _mm256_loadu_ps(ys.as_ptr().add(r * out + c + 8 * h));
        }
    }
    for i in 0..inp {
        let mut w = [_mm256_setzero_ps(); H];
        for (h, wh) in w.iter_mut().enumerate() {
            *wh = _mm256_loadu_ps(wt.as_ptr().add(i * out + c + 8 * h));
        }
        for (r, row) in sums.iter_mut().enumerate() {
            let xi = *xs.get_unchecked(r * inp + i);
            if xi == 0.0 {
                continue; // as the one-row loop skips it: adding a zero product could turn −0 into +0
            }
            let x = _mm256_set1_ps(xi);
            for (s, &wh) in row.iter_mut().zip(&w) {
                *s = _mm256_add_ps(*s, _mm256_mul_ps(x, wh));
            }
        }
    }
    for (r, row) in sums.iter().enumerate() {
        for (h, &s) in row.iter().enumerate() {
            _mm256_storeu_ps(ys.as_mut_ptr().add(r * out + c + 8 * h), s);
        }
    }
}

/// Outputs `c..out` (fewer than 8) of `R` rows, each row's sums in one register whose lanes past
/// `out` are masked off: the policy's and the value's heads (2 and 1 outputs), whose sums otherwise
/// went through memory at every input.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
// SAFETY (for callers): AVX2 present; `out − c < 8`, `xs` is `R × inp`, `ys` is `R × out`, `wt` is
// `inp × out`; the masked loads and stores touch only lanes `c..out` of a row.
unsafe fn tile_masked_avx2<const R: usize>(wt: &[f32], inp: usize, out: usize, c: usize, xs: &[f32], ys: &mut [f32]) {
    use std::arch::x86_64::*;
    let k = out - c;
    debug_assert!(k < 8 && xs.len() == R * inp && ys.len() == R * out && wt.len() == inp * out);
    let lanes: [i32; 8] = std::array::from_fn(|j| if j < k { -1 } else { 0 });
    let mask = _mm256_loadu_si256(lanes.as_ptr().cast());
    let mut sums = [_mm256_setzero_ps(); R];
    for (r, s) in sums.iter_mut().enumerate() {
        *s = _mm256_maskload_ps(ys.as_ptr().add(r * out + c), mask);
    }
    for i in 0..inp {
        let w = _mm256_maskload_ps(wt.as_ptr().add(i * out + c), mask);
        for (r, s) in sums.iter_mut().enumerate() {
            let xi = *xs.get_unchecked(r * inp + i);
            if xi == 0.0 {
                continue; // as the one-row loop skips it
            }
            *s = _mm256_add_ps(*s, _mm256_mul_ps(_mm256_set1_ps(xi), w));
        }
    }
    for (r, &s) in sums.iter().enumerate() {
        _mm256_maskstore_ps(ys.as_mut_ptr().add(r * out + c), mask, s);
    }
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

    /// The net's output for every row of `xs`, in `a` (`b` is scratch).
    fn run(net: &[Dense], activation: Activation, xs: &[f32], a: &mut Vec<f32>, b: &mut Vec<f32>) {
        let n = net.len();
        let hidden = |k: usize| (k + 1 < n).then_some(activation);
        net[0].apply_rows(xs, a, hidden(0));
        for (k, l) in net.iter().enumerate().skip(1) {
            l.apply_rows(a, b, hidden(k));
            std::mem::swap(a, b);
        }
    }

    /// Input width.
    pub fn obs_dim(&self) -> usize {
        self.actor[0].inp
    }

    /// Means (`rows × act_dim`) of normalised observations `obs` (`rows × obs_dim`).
    pub fn means(&self, obs: &[f32]) -> Vec<f32> {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        Self::run(&self.actor, self.activation, obs, &mut a, &mut b);
        a
    }

    /// Values (one per row) of normalised observations.
    pub fn values(&self, obs: &[f32]) -> Vec<f32> {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        Self::run(&self.critic, self.activation, obs, &mut a, &mut b);
        a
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The forward as it ran before rows were batched: one row at a time, each layer's sums in
    /// memory, then the activation on that row alone.
    fn one_row_at_a_time(net: &[Dense], activation: Activation, x: &[f32]) -> Vec<f32> {
        let mut a = x.to_vec();
        for (k, l) in net.iter().enumerate() {
            let mut y = l.b.clone();
            accumulate_portable(&l.wt, 0..l.out, l.out, &a, &mut y);
            if k + 1 < net.len() {
                activation.apply_in_place(&mut y);
            }
            a = y;
        }
        a
    }

    /// Draws with exact ±0 inputs, weights and biases: a sum that starts at a −0 bias stays −0
    /// only if zero inputs are skipped.
    fn draw(rng: &mut ChaCha8Rng) -> f32 {
        match rng.random_range(0..8) {
            0 => 0.0,
            1 => -0.0,
            _ => rng.random_range(-2.0..2.0),
        }
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn rows_together_give_the_bits_of_one_row_at_a_time() {
        let mut rng = ChaCha8Rng::seed_from_u64(38);
        // Widths that use the 64- and 16-wide tiles, the 8-wide one and the last few outputs alone.
        for (obs_dim, hidden, act_dim) in [(94, vec![64, 64], 2), (13, vec![37, 5], 3), (7, vec![8, 24], 1)] {
            // Two nets of each: each −0 bias is a draw, and some widths have only a few outputs.
            for activation in [Activation::Tanh, Activation::Relu].repeat(2) {
                let dims = ModelDims { obs_dim, act_dim, hidden: hidden.clone(), activation };
                let n = dims.num_params();
                let flat: Vec<f32> = (0..n).map(|_| draw(&mut rng)).collect();
                let net = FastActorCritic::from_flat(&dims, &flat);
                for rows in 0..=9 {
                    // Every third row all zeros: its sums are the biases' bits, −0 included.
                    let obs: Vec<f32> = (0..rows * obs_dim).map(|k| if (k / obs_dim) % 3 == 1 { 0.0 } else { draw(&mut rng) }).collect();
                    for (layers, got) in [(&net.actor, net.means(&obs)), (&net.critic, net.values(&obs))] {
                        let want: Vec<f32> = obs.chunks_exact(obs_dim).flat_map(|x| one_row_at_a_time(layers, activation, x)).collect();
                        assert_eq!(bits(&got), bits(&want), "{dims:?}, {rows} rows");
                    }
                    // One layer alone, where a −0 sum is not hidden by the next layer's skip.
                    let first = &net.actor[0];
                    let mut got = Vec::new();
                    first.apply_rows(&obs, &mut got, None);
                    let want: Vec<f32> =
                        obs.chunks_exact(obs_dim).flat_map(|x| one_row_at_a_time(std::slice::from_ref(first), activation, x)).collect();
                    assert_eq!(bits(&got), bits(&want), "first layer of {dims:?}, {rows} rows");
                }
            }
        }
    }
}

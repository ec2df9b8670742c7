//! Adam and global gradient-norm clipping over flat parameter vectors.

/// Scales `grads` in place so that their global L2 norm is at most `max_norm`
/// (PyTorch's `clip_grad_norm_`, factor `max_norm / (norm + 1e-6)`). Returns the norm before clipping.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    let norm = grads.iter().map(|&g| (g as f64) * (g as f64)).sum::<f64>().sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        grads.iter_mut().for_each(|g| *g *= coef);
    }
    norm
}

/// Adam (Kingma & Ba) with bias correction and no weight decay, as `torch.optim.Adam`.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    /// First-moment estimates.
    pub m: Vec<f32>,
    /// Second-moment estimates.
    pub v: Vec<f32>,
    /// Number of steps taken.
    pub t: u64,
    /// β₁.
    pub beta1: f32,
    /// β₂.
    pub beta2: f32,
    /// ε added to √v̂.
    pub eps: f32,
}

impl Adam {
    /// Zeroed state for `n` parameters.
    pub fn new(n: usize, eps: f32) -> Self {
        Self { m: vec![0.0; n], v: vec![0.0; n], t: 0, beta1: 0.9, beta2: 0.999, eps }
    }

    /// One step: `params -= lr · m̂ / (√v̂ + ε)`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32], lr: f32) {
        self.t += 1;
        let bc1 = 1.0 - self.beta1.powi(self.t as i32);
        let bc2 = 1.0 - self.beta2.powi(self.t as i32);
        let step = lr / bc1;
        let bc2_sqrt = bc2.sqrt();
        let k = AdamStep { b1: self.beta1, b2: self.beta2, eps: self.eps, step, bc2_sqrt };
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked on the line above.
            unsafe { adam_avx2(k, params, grads, &mut self.m, &mut self.v) };
            return;
        }
        adam_portable(k, params, grads, &mut self.m, &mut self.v);
    }
}

/// One step's constants.
#[derive(Clone, Copy)]
struct AdamStep {
    b1: f32,
    b2: f32,
    eps: f32,
    step: f32,
    bc2_sqrt: f32,
}

/// The update of every parameter: elementwise, each value's operations in one order (products
/// rounded before their sums: Rust never fuses them), so every lane width gives the same bits.
#[inline(always)]
fn adam_portable(k: AdamStep, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    let AdamStep { b1, b2, eps, step, bc2_sqrt } = k;
    for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(m).zip(v) {
        *m = b1 * *m + (1.0 - b1) * g;
        *v = b2 * *v + (1.0 - b2) * g * g;
        *p -= step * *m / ((*v).sqrt() / bc2_sqrt + eps);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
// SAFETY (for callers): only called after `is_x86_feature_detected!("avx2")`.
unsafe fn adam_avx2(k: AdamStep, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    adam_portable(k, params, grads, m, v);
}

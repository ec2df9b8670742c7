//! Running observation normalisation (SB3's `RunningMeanStd`).

use serde::{Deserialize, Serialize};

/// Running mean and variance of observations, merged batch-wise (Chan et al.'s parallel update).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    /// Per-feature mean.
    pub mean: Vec<f64>,
    /// Per-feature (population) variance.
    pub var: Vec<f64>,
    /// Number of samples seen (starts at a tiny ε as in SB3, so the first batch dominates).
    pub count: f64,
}

impl RunningMeanStd {
    /// Fresh statistics: mean 0, variance 1.
    pub fn new(dim: usize) -> Self {
        Self { mean: vec![0.0; dim], var: vec![1.0; dim], count: 1e-4 }
    }

    /// Merges a batch of rows of width `mean.len()`.
    pub fn update(&mut self, rows: &[f32]) {
        let d = self.mean.len();
        let n = rows.len() / d;
        if n == 0 {
            return;
        }
        let mut bm = vec![0.0f64; d];
        for r in rows.chunks_exact(d) {
            for (m, &x) in bm.iter_mut().zip(r) {
                *m += x as f64;
            }
        }
        bm.iter_mut().for_each(|m| *m /= n as f64);
        let mut bv = vec![0.0f64; d];
        for r in rows.chunks_exact(d) {
            for ((v, &x), m) in bv.iter_mut().zip(r).zip(&bm) {
                *v += (x as f64 - m).powi(2);
            }
        }
        bv.iter_mut().for_each(|v| *v /= n as f64);
        let (na, nb) = (self.count, n as f64);
        let tot = na + nb;
        for i in 0..d {
            let delta = bm[i] - self.mean[i];
            self.mean[i] += delta * nb / tot;
            let m2 = self.var[i] * na + bv[i] * nb + delta * delta * na * nb / tot;
            self.var[i] = m2 / tot;
        }
        self.count = tot;
    }

    /// Normalises rows into `out`: (x − μ) / √(σ² + 1e-8), clipped to ±`clip`.
    pub fn normalize_into(&self, rows: &[f32], clip: f32, out: &mut Vec<f32>) {
        let d = self.mean.len();
        out.clear();
        out.extend(rows.iter().enumerate().map(|(k, &x)| {
            let i = k % d;
            (((x as f64 - self.mean[i]) / (self.var[i] + 1e-8).sqrt()) as f32).clamp(-clip, clip)
        }));
    }
}

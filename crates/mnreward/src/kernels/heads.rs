//! The heads on top of the embeddings, forward and backward: the matching network's cosine attention
//! with its NLL (eqs. 1–3), and CAML's layer norm, linear head and binary cross-entropy. The same
//! operations, in the same order, as the candle definitions in [`crate::mn`] and [`crate::caml`].

use super::math::sigmoid_f32;

/// One 2-way episode as rows of an embedding matrix, with labels (1 = success).
pub(crate) struct EpisodeRows {
    pub support: Vec<usize>,
    pub support_y: Vec<f32>,
    pub queries: Vec<usize>,
    pub query_y: Vec<f32>,
}

/// Rows of `x` (`[n, h]`) divided by `sqrt(|x|² + 1e-12)` (as `nn::l2_normalize`); returns the unit
/// rows and each row's norm.
pub(crate) fn l2_normalize_rows(x: &[f32], h: usize) -> (Vec<f32>, Vec<f32>) {
    let mut unit = Vec::with_capacity(x.len());
    let mut norms = Vec::with_capacity(x.len() / h);
    for row in x.chunks_exact(h) {
        let n = (row.iter().map(|v| v * v).sum::<f32>() + 1e-12).sqrt();
        unit.extend(row.iter().map(|v| v / n));
        norms.push(n);
    }
    (unit, norms)
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Softmax attention of one unit query over unit support rows: writes the weights into `att`.
fn attention(q: &[f32], support: &[f32], h: usize, temperature: Option<f32>, att: &mut Vec<f32>) {
    att.clear();
    att.extend(support.chunks_exact(h).map(|s| {
        let c = dot(q, s);
        temperature.map_or(c, |t| c * t)
    }));
    let m = att.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0f32;
    for a in att.iter_mut() {
        *a = (*a - m).exp();
        sum += *a;
    }
    for a in att.iter_mut() {
        *a /= sum;
    }
}

/// φ per row of `emb` (`[n, h]`) against unit support rows `support` (`[S, h]`) with labels `y`.
pub(crate) fn attend_phi(emb: &[f32], h: usize, support: &[f32], y: &[f32], temperature: Option<f32>) -> Vec<f32> {
    let (unit, _) = l2_normalize_rows(emb, h);
    let mut att = Vec::with_capacity(y.len());
    unit.chunks_exact(h)
        .map(|q| {
            attention(q, support, h, temperature, &mut att);
            att.iter().zip(y).map(|(a, y)| a * y).sum()
        })
        .collect()
}

/// Mean over episodes of the mean query NLL (what `train::episodes_loss` computes) and the query
/// accuracy; writes `dLoss/d(emb)` into `d_emb` (same shape as `emb`).
pub(crate) fn attention_nll(emb: &[f32], h: usize, eps: &[EpisodeRows], temperature: Option<f32>, d_emb: &mut [f32]) -> (f32, f32) {
    let (unit, norms) = l2_normalize_rows(emb, h);
    let mut d_unit = vec![0f32; emb.len()];
    let n_eps = eps.len() as f32;
    let (mut loss, mut correct, mut n_queries) = (0f32, 0usize, 0usize);
    let (mut att, mut support, mut d_logit) = (vec![], vec![], vec![]);
    for e in eps {
        support.clear();
        for &s in &e.support {
            support.extend_from_slice(&unit[s * h..(s + 1) * h]);
        }
        let q_count = e.queries.len() as f32;
        let mut episode_loss = 0f32;
        for (&q, &yq) in e.queries.iter().zip(&e.query_y) {
            let qu = &unit[q * h..(q + 1) * h];
            attention(qu, &support, h, temperature, &mut att);
            let phi: f32 = att.iter().zip(&e.support_y).map(|(a, y)| a * y).sum();
            let psi: f32 = att.iter().zip(&e.support_y).map(|(a, y)| a * (1.0 - y)).sum();
            episode_loss -= yq * phi.max(1e-12).ln() + (1.0 - yq) * psi.max(1e-12).ln();
            correct += usize::from((phi > 0.5) == (yq > 0.5));
            // d(loss)/dφ and /dψ, through max(·, 1e-12)
            let scale = 1.0 / (q_count * n_eps);
            let d_phi = if phi > 1e-12 { -yq / phi * scale } else { 0.0 };
            let d_psi = if psi > 1e-12 { -(1.0 - yq) / psi * scale } else { 0.0 };
            // softmax backward: dℓ_j = a_j (da_j − Σ_k a_k da_k), da_j = dφ y_j + dψ (1 − y_j)
            let da = |y: f32| d_phi * y + d_psi * (1.0 - y);
            let mean: f32 = att.iter().zip(&e.support_y).map(|(a, &y)| a * da(y)).sum();
            d_logit.clear();
            d_logit.extend(att.iter().zip(&e.support_y).map(|(a, &y)| a * (da(y) - mean) * temperature.unwrap_or(1.0)));
            for (j, &s) in e.support.iter().enumerate() {
                let g = d_logit[j];
                for x in 0..h {
                    d_unit[q * h + x] += g * unit[s * h + x];
                    d_unit[s * h + x] += g * qu[x];
                }
            }
        }
        loss += episode_loss / q_count;
        n_queries += e.queries.len();
    }
    // through x / |x|: dx = (dû − û (û·dû)) / |x|
    for (r, &n) in norms.iter().enumerate() {
        let (u, du) = (&unit[r * h..(r + 1) * h], &d_unit[r * h..(r + 1) * h]);
        let p = dot(u, du);
        for ((d, &u), &du) in d_emb[r * h..(r + 1) * h].iter_mut().zip(u).zip(du) {
            *d = (du - u * p) / n;
        }
    }
    (loss / n_eps, correct as f32 / n_queries.max(1) as f32)
}

/// CAML's head parameters: layer norm weight and bias `[H]`, linear weight `[H]` and bias.
pub(crate) struct CamlHead<'a> {
    pub ln_w: &'a [f32],
    pub ln_b: &'a [f32],
    pub head_w: &'a [f32],
    pub head_b: f32,
}

/// Layer norm of one row: the normalised row and `1/σ`.
fn layer_norm(x: &[f32], out: &mut Vec<f32>) -> f32 {
    let n = x.len() as f32;
    let mean = x.iter().sum::<f32>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    let inv = 1.0 / (var + 1e-5).sqrt();
    out.clear();
    out.extend(x.iter().map(|v| (v - mean) * inv));
    inv
}

/// Logits `w · LayerNorm(e) + b` per row of `emb`.
pub(crate) fn caml_logits(emb: &[f32], h: usize, head: &CamlHead) -> Vec<f32> {
    let mut xn = Vec::with_capacity(h);
    emb.chunks_exact(h)
        .map(|row| {
            layer_norm(row, &mut xn);
            xn.iter().zip(head.ln_w).zip(head.ln_b).zip(head.head_w).map(|(((x, w), b), hw)| (x * w + b) * hw).sum::<f32>() + head.head_b
        })
        .collect()
}

/// Gradients of CAML's head parameters, in [`CamlHead`] order.
pub(crate) struct CamlHeadGrads<'a> {
    pub ln_w: &'a mut [f32],
    pub ln_b: &'a mut [f32],
    pub head_w: &'a mut [f32],
    pub head_b: &'a mut f32,
}

/// Mean binary cross-entropy with logits and accuracy (as `caml::bce`); adds the head's gradients
/// to `grads` and writes `dLoss/d(emb)` into `d_emb`.
pub(crate) fn caml_bce(emb: &[f32], h: usize, head: &CamlHead, y: &[f32], d_emb: &mut [f32], grads: CamlHeadGrads) -> (f32, f32) {
    let n = y.len() as f32;
    let logits = caml_logits(emb, h, head);
    let (mut loss, mut correct) = (0f32, 0usize);
    let mut xn = Vec::with_capacity(h);
    let mut dxn = vec![0f32; h];
    for (r, (&l, &t)) in logits.iter().zip(y).enumerate() {
        loss += l.max(0.0) - l * t + (1.0 + (-l.abs()).exp()).ln();
        correct += usize::from((l > 0.0) == (t > 0.5));
        let dl = (sigmoid_f32(l) - t) / n;
        *grads.head_b += dl;
        let inv = layer_norm(&emb[r * h..(r + 1) * h], &mut xn);
        for j in 0..h {
            let ln_out = xn[j] * head.ln_w[j] + head.ln_b[j];
            grads.head_w[j] += dl * ln_out;
            let dy = dl * head.head_w[j];
            grads.ln_w[j] += dy * xn[j];
            grads.ln_b[j] += dy;
            dxn[j] = dy * head.ln_w[j];
        }
        // layer norm backward: dx = (dx̂ − mean(dx̂) − x̂ · mean(dx̂ ⊙ x̂)) / σ
        let m1 = dxn.iter().sum::<f32>() / h as f32;
        let m2 = dxn.iter().zip(&xn).map(|(a, b)| a * b).sum::<f32>() / h as f32;
        for ((d, &g), &x) in d_emb[r * h..(r + 1) * h].iter_mut().zip(&dxn).zip(&xn) {
            *d = (g - m1 - x * m2) * inv;
        }
    }
    (loss / n, correct as f32 / n.max(1.0))
}

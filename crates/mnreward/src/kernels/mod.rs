//! Hand-written forward and backward passes of the encoder, the matching network and CAML, on plain
//! `f32` slices: the hot path of pre-training, fine-tuning, CAML adaptation and online φ.
//!
//! candle spends about a microsecond per operation and allocates a fresh buffer for each; an MN
//! training episode is thousands of operations on small tensors, so dispatch and allocation, not
//! arithmetic, used to dominate. Here the matrix products go straight to the `gemm` kernels candle
//! itself calls, except the LSTM's per-step recurrent products: with 1–64 rows `gemm` repacks the
//! constant `W_hh` on every call, so a register-tiled loop multiplies them instead. The LSTM gates are
//! one fused loop, compiled for AVX2 when the CPU has it, and the buffers are reused across calls.
//! Everything is single-threaded and deterministic: the same inputs give the same bits.
//!
//! candle stays the model definition (parameters, names, checkpoints, the optimiser) and the
//! reference: the tests in `src/kernels/tests.rs` check the loss and every gradient against candle
//! autograd within 1e-4 (relative to each tensor's largest entry), and
//! `candle_autograd: true` in [`crate::PretrainConfig`], [`crate::ScorerConfig`] or
//! [`crate::CamlTrainConfig`] switches back to it.
//!
//! The kernels know the configs and plain slices only, never the model types: the encoder, the
//! matching network and CAML turn themselves into the flat types here (`FlatEncoder`,
//! `FlatCaml`), so the imports run one way, from the models to the kernels.

mod encoder;
mod gemm;
mod heads;
mod math;
#[cfg(test)]
mod tests;

pub(crate) use encoder::{normalise, FlatEncoder, Packed, Workspace};
pub(crate) use heads::{attend_phi, caml_logits, l2_normalize_rows, EpisodeRows};
pub(crate) use math::sigmoid_f32;

/// Loss, accuracy and gradients (in the encoder's parameter order) of the mean query NLL of the
/// MN's cosine attention over `episodes`, whose rows index the embeddings of the `packed` windows.
pub(crate) fn attention_loss_and_grads(
    flat: &FlatEncoder,
    packed: &Packed,
    episodes: &[EpisodeRows],
    temperature: Option<f32>,
    ws: &mut Workspace,
) -> crate::error::Result<(f32, f32, Vec<Vec<f32>>)> {
    let emb = flat.forward(packed, ws)?;
    let mut d_emb = vec![0f32; emb.len()];
    let (loss, acc) = heads::attention_nll(&emb, flat.dims().h, episodes, temperature, &mut d_emb);
    let mut grads = flat.zero_grads();
    flat.backward(packed, ws, &d_emb, &mut grads);
    Ok((loss, acc, grads))
}

/// CAML's classifier as flat vectors: the encoder, then `ln.weight`, `ln.bias`, `head.weight`,
/// `head.bias` (the order of [`crate::Caml::params`]).
#[derive(Clone)]
pub(crate) struct FlatCaml {
    pub encoder: FlatEncoder,
    pub head: Vec<Vec<f32>>,
}

/// CAML logits of embeddings `[n, H]` under head parameters in [`FlatCaml::new`]'s order.
pub(crate) fn caml_logits_from_rows(emb: &[f32], h: usize, head: &[Vec<f32>]) -> Vec<f32> {
    caml_logits(emb, h, &heads::CamlHead { ln_w: &head[0], ln_b: &head[1], head_w: &head[2], head_b: head[3][0] })
}

impl FlatCaml {
    /// A classifier from its encoder and its head's values (`ln.weight`, `ln.bias`, `head.weight`,
    /// `head.bias`).
    pub fn new(encoder: FlatEncoder, head: Vec<Vec<f32>>) -> Self {
        Self { encoder, head }
    }

    fn head(&self) -> heads::CamlHead<'_> {
        heads::CamlHead { ln_w: &self.head[0], ln_b: &self.head[1], head_w: &self.head[2], head_b: self.head[3][0] }
    }

    /// Logits of embeddings `[n, H]`.
    pub fn logits(&self, emb: &[f32]) -> Vec<f32> {
        caml_logits(emb, self.encoder.dims().h, &self.head())
    }

    /// Mean BCE with logits, accuracy and gradients (in [`crate::Caml::params`] order) on `packed` states
    /// labelled `y`.
    pub fn loss_and_grads(&self, packed: &Packed, y: &[f32], ws: &mut Workspace) -> crate::error::Result<(f32, f32, Vec<Vec<f32>>)> {
        let emb = self.encoder.forward(packed, ws)?;
        let mut d_emb = vec![0f32; emb.len()];
        let mut head_grads: Vec<Vec<f32>> = self.head.iter().map(|p| vec![0.0; p.len()]).collect();
        let (loss, acc) = {
            let [ln_w, ln_b, head_w, head_b] = &mut head_grads[..] else { unreachable!("CAML has four head parameters") };
            let grads = heads::CamlHeadGrads { ln_w, ln_b, head_w, head_b: &mut head_b[0] };
            heads::caml_bce(&emb, self.encoder.dims().h, &self.head(), y, &mut d_emb, grads)
        };
        let mut grads = self.encoder.zero_grads();
        self.encoder.backward(packed, ws, &d_emb, &mut grads);
        grads.extend(head_grads);
        Ok((loss, acc, grads))
    }

    /// Plain SGD on every parameter.
    pub fn sgd_step(&mut self, grads: &[Vec<f32>], lr: f32) {
        let n = self.encoder.dims().n_params();
        self.encoder.sgd_step(&grads[..n], lr);
        for (p, g) in self.head.iter_mut().zip(&grads[n..]) {
            for (v, &d) in p.iter_mut().zip(g) {
                *v -= lr * d;
            }
        }
    }

    /// All parameters in [`crate::Caml::params`] order.
    pub fn values(&self) -> Vec<Vec<f32>> {
        self.encoder.params().iter().chain(&self.head).cloned().collect()
    }
}

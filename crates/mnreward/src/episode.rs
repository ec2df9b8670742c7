//! One env's episode scored under a frozen snapshot of an online potential.
//!
//! Algorithm 2 with envs that run on (step-based rollouts with autoreset): the potential network is
//! fine-tuned whenever enough episodes have finished, while the other envs are in the middle of
//! theirs. Each of those keeps the weights and support set its episode began with, so that every
//! shaping term γφ(s′) − φ(s) of an episode, and the telescoping sum over it, comes from one
//! network. [`OnlinePotential::begin_episode`](crate::OnlinePotential::begin_episode) takes the snapshot (copies of the encoder's inference
//! weights and of the head: the support embeddings and labels, or CAML's classifier head);
//! [`OnlinePotential::step_episode`](crate::OnlinePotential::step_episode) feeds one state.

use candle_core::{Device, Tensor};

use crate::encoder::{Encoder, OnlineEncoder};
use crate::error::{check_finite, shape_err, Result};
use crate::kernels::{attend_phi, caml_logits_from_rows, sigmoid_f32};
use crate::nn::{attend_candle, caml_head_logits};

/// What turns an embedding into φ, frozen at the episode's start.
pub(crate) enum FrozenHead {
    /// The MN's cosine attention over the support set (kernels: `[S, H]` unit rows, labels).
    Attention { support_unit: Vec<f32>, y: Vec<f32>, temperature: Option<f32> },
    /// The same with candle operations (`support_t`: `[H, S]`, `y`: `[S, 1]`).
    AttentionCandle { support_t: Tensor, y: Tensor, temperature: Option<f32> },
    /// CAML's classifier head (`ln.weight`, `ln.bias`, `head.weight`, `head.bias`), φ = σ(logit).
    Caml { head: Vec<Vec<f32>> },
    /// The same with candle operations (copies of the four tensors).
    CamlCandle { ln_w: Tensor, ln_b: Tensor, head_w: Tensor, head_b: Tensor },
}

/// One env's episode under the potential network's snapshot from the episode's start (see the
/// module docs). Build it with [`OnlinePotential::begin_episode`](crate::OnlinePotential::begin_episode).
pub struct EpisodePotential {
    pub(crate) online: OnlineEncoder,
    pub(crate) head: FrozenHead,
    pub(crate) version: u64,
}

impl EpisodePotential {
    pub(crate) fn new(online: OnlineEncoder, head: FrozenHead, version: u64) -> Self {
        Self { online, head, version }
    }

    /// The version of the potential network this episode is scored with
    /// ([`OnlinePotential::version`](crate::OnlinePotential::version) when it began).
    pub fn version(&self) -> u64 {
        self.version
    }

    /// States fed so far.
    pub fn steps(&self) -> usize {
        self.online.steps(0)
    }

    /// Feeds one state (`scan`: n_beams, `extra`: n_extra); `enc` gives only the network's
    /// structure, the weights are the snapshot's.
    pub(crate) fn step(&mut self, enc: &Encoder, scan: &[f32], extra: &[f32]) -> Result<f32> {
        let c = enc.config();
        if scan.len() != c.n_beams || extra.len() != c.n_extra {
            return Err(shape_err(
                "episode state (beams + extras)",
                format!("{} + {}", c.n_beams, c.n_extra),
                format!("{} + {}", scan.len(), extra.len()),
            ));
        }
        let emb = self.online.step(enc, scan, extra)?;
        self.phi_of(enc, emb)
    }

    /// [`EpisodePotential::step`] for several episodes at once (`scans`: one state per episode),
    /// the same φ bit for bit: episodes begun under one version of the weights run their
    /// encoders together ([`OnlineEncoder::step_each`]), and each keeps its own head.
    pub(crate) fn step_each(enc: &Encoder, episodes: &mut [&mut EpisodePotential], scans: &[f32], extras: &[f32]) -> Result<Vec<f32>> {
        let c = enc.config();
        let n = episodes.len();
        if scans.len() != n * c.n_beams || extras.len() != n * c.n_extra {
            return Err(shape_err(
                "episode states (beams + extras)",
                format!("{n} × ({} + {})", c.n_beams, c.n_extra),
                format!("{} + {}", scans.len(), extras.len()),
            ));
        }
        let emb = {
            let mut onlines: Vec<&mut OnlineEncoder> = episodes.iter_mut().map(|e| &mut e.online).collect();
            OnlineEncoder::step_each(enc, &mut onlines, scans, extras)?
        };
        let hd = enc.hidden();
        episodes.iter().zip(emb.chunks_exact(hd)).map(|(e, row)| e.phi_of(enc, row.to_vec())).collect()
    }

    /// φ from this episode's head for the embedding `emb` (`1 × hidden`) of its history.
    fn phi_of(&self, enc: &Encoder, emb: Vec<f32>) -> Result<f32> {
        let phi = match &self.head {
            FrozenHead::Attention { support_unit, y, temperature } => attend_phi(&emb, enc.hidden(), support_unit, y, *temperature)[0],
            FrozenHead::AttentionCandle { support_t, y, temperature } => {
                let emb = Tensor::from_vec(emb, (1, enc.hidden()), &Device::Cpu)?;
                attend_candle(&emb, support_t, y, *temperature)?[0]
            }
            FrozenHead::Caml { head } => sigmoid_f32(caml_logits_from_rows(&emb, enc.hidden(), head)[0]),
            FrozenHead::CamlCandle { ln_w, ln_b, head_w, head_b } => {
                let emb = Tensor::from_vec(emb, (1, enc.hidden()), &Device::Cpu)?;
                let logits = caml_head_logits(&emb, ln_w, ln_b, head_w, head_b)?;
                candle_nn::ops::sigmoid(&logits)?.to_vec1::<f32>()?[0]
            }
        };
        // As in the scorers: overflowing weights must not become a NaN reward.
        check_finite("φ (the network's weights overflow)", &[phi])?;
        Ok(phi)
    }
}

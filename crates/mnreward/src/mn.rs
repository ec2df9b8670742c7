//! The matching network (eqs. 1–3): cosine attention over a labelled support set.

use std::path::Path;

use candle_core::{Tensor, D};
use candle_nn::VarBuilder;

use crate::checkpoint;
use crate::config::MnConfig;
use crate::data::{Sample, Trajectory};
use crate::encoder::Encoder;
use crate::error::{shape_err, Error, Result};
use crate::nn::{l2_normalize, seeded_var_builder, Params};

/// Matching network: an [`Encoder`] shared by queries and support (`f = g`, no full-context embeddings, as in
/// the paper) and the attention head.
///
/// `φ(x̂) = Σ_{j: y_j = success} softmax_j(τ · cos(f(x̂), f(x_j)))`, both vectors L2-normalised; `τ = 1` unless
/// [`MnConfig::temperature`] is set.
pub struct MatchingNetwork {
    cfg: MnConfig,
    encoder: Encoder,
    params: Params,
}

impl MatchingNetwork {
    /// Builds the network from `vb` (candle-nn style; parameter names are prefixed `encoder.`).
    pub fn new(cfg: &MnConfig, vb: VarBuilder) -> Result<Self> {
        cfg.validate()?;
        let encoder = Encoder::new(&cfg.encoder, vb.pp("encoder"))?;
        let params = encoder.params().clone();
        Ok(Self { cfg: cfg.clone(), encoder, params })
    }

    /// Builds a trainable network initialised deterministically from `cfg.seed`.
    pub fn seeded(cfg: &MnConfig) -> Result<Self> {
        Self::new(cfg, seeded_var_builder(cfg.seed))
    }

    /// The configuration.
    pub fn config(&self) -> &MnConfig {
        &self.cfg
    }

    /// The encoder.
    pub fn encoder(&self) -> &Encoder {
        &self.encoder
    }

    /// Named parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Total number of scalar parameters.
    pub fn num_parameters(&self) -> usize {
        self.params.iter().map(|(_, t)| t.elem_count()).sum()
    }

    /// Embeds samples of `trajs` (see [`Encoder::encode_samples`]).
    pub fn embed(&self, trajs: &[Trajectory], samples: &[Sample]) -> Result<Tensor> {
        self.encoder.encode_samples(trajs, samples)
    }

    /// Attention logits `τ·cos` for batched episodes: `query` `[E, Q, H]`, `support` `[E, S, H]` → `[E, Q, S]`.
    pub fn logits(&self, query: &Tensor, support: &Tensor) -> Result<Tensor> {
        let q = l2_normalize(query)?;
        let s = l2_normalize(support)?;
        let cos = q.matmul(&s.transpose(1, 2)?.contiguous()?)?;
        Ok(match self.cfg.temperature {
            Some(t) => cos.affine(t as f64, 0.0)?,
            None => cos,
        })
    }

    /// φ and 1−φ for batched episodes. `query` `[E, Q, H]`, `support` `[E, S, H]`, `success` `[E, S]`
    /// (1 = success label, 0 = failure). Returns `(φ, ψ)` each `[E, Q]` with `φ + ψ = 1`.
    pub fn attend(&self, query: &Tensor, support: &Tensor, success: &Tensor) -> Result<(Tensor, Tensor)> {
        let (e, _, h) = query.dims3()?;
        let (e2, s, h2) = support.dims3()?;
        if e != e2 || h != h2 || success.dims() != [e, s] {
            return Err(shape_err(
                "attend(query, support, success)",
                format!("[{e},Q,{h}], [{e},S,{h}], [{e},S]"),
                format!("{:?} {:?} {:?}", query.dims(), support.dims(), success.dims()),
            ));
        }
        let att = candle_nn::ops::softmax(&self.logits(query, support)?, D::Minus1)?; // [E,Q,S]
        let y = success.unsqueeze(2)?;
        let phi = att.matmul(&y)?.squeeze(2)?;
        let psi = att.matmul(&(1.0 - &y)?)?.squeeze(2)?;
        Ok((phi, psi))
    }

    /// φ of each query sample given a support set of labelled samples (all indices into `trajs`).
    pub fn phi(&self, trajs: &[Trajectory], queries: &[Sample], support: &[Sample], support_success: &[bool]) -> Result<Vec<f32>> {
        if support.len() != support_success.len() {
            return Err(shape_err("support labels", support.len(), support_success.len()));
        }
        check_classes(support_success)?;
        if queries.is_empty() {
            return Ok(vec![]);
        }
        let q = self.embed(trajs, queries)?.unsqueeze(0)?;
        let s = self.embed(trajs, support)?.unsqueeze(0)?;
        let y: Vec<f32> = support_success.iter().map(|&b| b as u8 as f32).collect();
        let y = Tensor::from_vec(y, (1, support.len()), &candle_core::Device::Cpu)?;
        let (phi, _) = self.attend(&q, &s, &y)?;
        Ok(phi.flatten_all()?.to_vec1()?)
    }

    /// Saves weights (safetensors) to `path` and the config (RON) to `path` with extension `ron`, atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        checkpoint::save(path.as_ref(), &self.params, &self.cfg)
    }

    /// Loads a checkpoint written by [`MatchingNetwork::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let cfg: MnConfig = checkpoint::load_config(path)?;
        cfg.validate().map_err(|e| Error::Checkpoint { file: checkpoint::config_path(path), msg: e.to_string() })?;
        checkpoint::check_weights_hold(path, cfg.encoder.parameter_count())?;
        let m = Self::seeded(&cfg)?;
        checkpoint::load_into(path, &m.params)?;
        Ok(m)
    }

    /// Copies all weights from `other` (same config) into this network's variables.
    pub fn copy_weights_from(&self, other: &MatchingNetwork) -> Result<()> {
        copy_params(&self.params, &other.params)
    }
}

pub(crate) fn copy_params(dst: &Params, src: &Params) -> Result<()> {
    if dst.len() != src.len() {
        return Err(shape_err("parameter count", dst.len(), src.len()));
    }
    for ((n1, a), (n2, b)) in dst.iter().zip(src) {
        if n1 != n2 || a.dims() != b.dims() {
            return Err(shape_err(format!("parameter {n1}"), format!("{n1} {:?}", a.dims()), format!("{n2} {:?}", b.dims())));
        }
        candle_core::Var::from_tensor(a)?.set(&b.copy()?)?;
    }
    Ok(())
}

pub(crate) fn check_classes(success: &[bool]) -> Result<()> {
    if !success.iter().any(|&b| b) {
        return Err(Error::EmptyClass("support set has no success example".into()));
    }
    if !success.iter().any(|&b| !b) {
        return Err(Error::EmptyClass("support set has no failure example".into()));
    }
    Ok(())
}

/// Mean NLL of the attention output and accuracy (φ > 0.5 ⇔ success): `φ`, `ψ = 1 − φ` and labels `[E, Q]`.
pub(crate) fn nll(phi: &Tensor, psi: &Tensor, labels: &Tensor) -> Result<(Tensor, f32)> {
    let lp = phi.maximum(1e-12)?.log()?;
    let ln = psi.maximum(1e-12)?.log()?;
    let ll = ((labels * lp)? + ((1.0 - labels)? * ln)?)?;
    let loss = ll.mean_all()?.neg()?;
    let pred = phi.gt(0.5)?.to_dtype(candle_core::DType::F32)?;
    let acc = pred.eq(labels)?.to_dtype(candle_core::DType::F32)?.mean_all()?.to_scalar::<f32>()?;
    Ok((loss, acc))
}

//! Checkpoints: weights as safetensors + config as RON, each written atomically (temp file in the same
//! directory, fsync, rename).

use std::hash::Hasher;
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor, Var};
use serde::{de::DeserializeOwned, Serialize};

use crate::error::{Error, Result};
use crate::nn::Params;

/// The config file that accompanies a weights file: same path with the extension `ron`.
pub fn config_path(weights: &Path) -> PathBuf {
    weights.with_extension("ron")
}

/// FNV-1a 64 checksum of a file's bytes, as stored in a scorer state: detects corruption and mixed-up
/// file pairs (not tampering).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut hasher = fnv::FnvHasher::default();
    hasher.write(bytes);
    hasher.finish()
}

/// Writes `bytes` to `path` atomically and durably: a temp file in the same directory, fsync, rename.
/// A crash leaves either the old file or the new one, never a torn one.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_output::write_bytes(path, bytes).map_err(|e| Error::Io { file: path.to_path_buf(), source: e })
}

/// The safetensors file of `tensors`, in memory (the bytes candle's `save` writes).
pub(crate) fn safetensors_bytes<'a>(tensors: impl IntoIterator<Item = (&'a String, &'a Tensor)>, file: &Path) -> Result<Vec<u8>> {
    safetensors::serialize(tensors, None).map_err(|e| Error::Checkpoint { file: file.to_path_buf(), msg: format!("serialise: {e}") })
}

/// Writes `params` to `weights` (safetensors) and `config` to [`config_path`]`(weights)` (RON), both atomically.
pub(crate) fn save<C: Serialize>(weights: &Path, params: &Params, config: &C) -> Result<()> {
    let ron_s = ron::ser::to_string_pretty(config, ron::ser::PrettyConfig::default())
        .map_err(|e| Error::Checkpoint { file: config_path(weights), msg: format!("serialise config: {e}") })?;
    let bytes = safetensors_bytes(params.iter().map(|(n, t)| (n, t)), weights)?;
    write_atomic(weights, &bytes)?;
    write_atomic(&config_path(weights), ron_s.as_bytes())
}

/// Refuses, before the model is built, a config with far more parameters than `weights` can hold (4 bytes each): a
/// corrupt or mismatched config would otherwise allocate and initialise a model of any size (terabytes) only to
/// find the tensors missing. Up to twice the file's worth (plus 2^20 parameters) the model is built and
/// [`load_into`] names the first tensor whose shape differs, which says more about a mixed-up file pair.
/// `n_params` is e.g. [`EncoderConfig::parameter_count`](crate::EncoderConfig::parameter_count).
pub(crate) fn check_weights_hold(weights: &Path, n_params: Option<usize>) -> Result<()> {
    let cp = config_path(weights);
    let n = n_params.ok_or_else(|| Error::Checkpoint { file: cp.clone(), msg: "layer sizes overflow".into() })?;
    let len = std::fs::metadata(weights).map_err(|e| Error::Io { file: weights.to_path_buf(), source: e })?.len();
    if n as u64 > (len / 4).saturating_mul(2).saturating_add(1 << 20) {
        return Err(Error::Checkpoint {
            file: cp,
            msg: format!(
                "config describes {n} parameters ({} bytes as f32), far more than the {len}-byte weights file {} \
                 holds (corrupt config, or the config of another model?)",
                (n as u64).saturating_mul(4),
                weights.display()
            ),
        });
    }
    Ok(())
}

/// Reads the RON config next to `weights`.
pub(crate) fn load_config<C: DeserializeOwned>(weights: &Path) -> Result<C> {
    let cp = config_path(weights);
    let s = std::fs::read_to_string(&cp).map_err(|e| Error::Io { file: cp.clone(), source: e })?;
    ron::from_str(&s).map_err(|e| Error::Checkpoint { file: cp, msg: format!("config: {e}") })
}

/// Loads `weights` into the (already built) `params`, checking names, shapes and finiteness.
pub(crate) fn load_into(weights: &Path, params: &Params) -> Result<()> {
    let file = weights.to_path_buf();
    let bytes = std::fs::read(weights).map_err(|e| Error::Io { file: file.clone(), source: e })?;
    let ck = |msg: String| Error::Checkpoint { file: file.clone(), msg };
    let mut found = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu).map_err(|e| ck(format!("corrupt safetensors: {e}")))?;
    let mut names: Vec<&String> = found.keys().collect();
    names.sort();
    for name in names {
        let t = &found[name];
        if t.dtype() != candle_core::DType::F32 {
            return Err(ck(format!("tensor `{name}` has dtype {:?}, expected F32", t.dtype())));
        }
        let data = t.flatten_all()?.to_vec1::<f32>()?;
        if let Some(i) = data.iter().position(|x| !x.is_finite()) {
            return Err(ck(format!("tensor `{name}` has a non-finite value at index {i}")));
        }
    }
    for (name, t) in params {
        let src = found.remove(name).ok_or_else(|| ck(format!("missing tensor `{name}`")))?;
        if src.dims() != t.dims() {
            return Err(ck(format!("tensor `{name}` has shape {:?}, model expects {:?} (config mismatch?)", src.dims(), t.dims())));
        }
        let v = Var::from_tensor(t)?;
        v.set(&src)?;
    }
    if let Some(extra) = found.keys().next() {
        return Err(ck(format!("unexpected tensor `{extra}` (config mismatch?)")));
    }
    Ok(())
}

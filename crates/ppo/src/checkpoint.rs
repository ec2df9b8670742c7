//! Checkpoints: `agent.ron` (config, dimensions, counters, RNG position, checksum) next to
//! `weights.safetensors` (parameters, Adam moments, observation statistics). Both are written
//! atomically (temp file in the same directory, fsync, rename); loading checks the checksum, every
//! tensor name, dtype and shape, and names the file and tensor on failure.

use std::collections::HashMap;
use std::hash::Hasher;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::model::ModelDims;
use crate::normalize::RunningMeanStd;
use crate::optim::Adam;
use crate::{ActionSpace, Error, PpoAgent, PpoConfig, Result};

/// File name of the RON part.
pub const META_FILE: &str = "agent.ron";
/// File name of the safetensors part.
pub const WEIGHTS_FILE: &str = "weights.safetensors";
/// Version 2 stores the shuffling RNG as rand_chacha serialises it (`shuffle_rng: (seed: …, stream: …,
/// word_pos: …)`) instead of version 1's `shuffle_rng_pos`.
const FORMAT_VERSION: u32 = 2;

/// The RON part of a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    /// Format version (currently 2).
    pub format_version: u32,
    /// Learner configuration.
    pub config: PpoConfig,
    /// Network widths.
    pub dims: ModelDims,
    /// Action box.
    pub action_space: ActionSpace,
    /// Updates done.
    pub updates: u64,
    /// Environment steps consumed.
    pub env_steps: u64,
    /// Adam step count.
    pub adam_steps: u64,
    /// The minibatch-shuffling RNG (seed, stream and word position).
    pub shuffle_rng: ChaCha8Rng,
    /// Sample count of the observation statistics (if normalisation is on).
    pub obs_count: Option<f64>,
    /// FNV-1a 64 checksum of the safetensors file: detects corruption and mixed-up file pairs.
    pub weights_fnv1a: u64,
    /// What the input features are ([`PpoAgent::set_input_layout`]); absent when undescribed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_layout: Option<String>,
}

/// FNV-1a 64 checksum, as stored in [`CheckpointMeta::weights_fnv1a`].
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut hasher = fnv::FnvHasher::default();
    hasher.write(bytes);
    hasher.finish()
}

fn ck(file: &Path, msg: impl std::fmt::Display) -> Error {
    Error::Checkpoint { file: file.to_path_buf(), msg: msg.to_string() }
}

/// Writes `bytes` to `path` atomically and durably: a temp file in the same directory, fsync, rename.
/// A crash leaves either the old file or the new one, never a torn one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_output::write_bytes(path, bytes).map_err(|e| ck(path, e))
}

impl PpoAgent {
    /// Saves the agent into directory `dir` (created if missing).
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<()> {
        let dir = dir.as_ref();
        std::fs::create_dir_all(dir).map_err(|e| ck(dir, e))?;
        let dev = &Device::Cpu;
        let mut tensors: HashMap<String, Tensor> = HashMap::new();
        let mut off = 0;
        for (name, shape, _) in self.dims.param_specs() {
            let n: usize = shape.iter().product();
            let sl = |v: &[f32]| Tensor::from_slice(&v[off..off + n], shape.as_slice(), dev);
            tensors.insert(name.clone(), sl(&self.params)?);
            tensors.insert(format!("adam.m.{name}"), sl(&self.adam.m)?);
            tensors.insert(format!("adam.v.{name}"), sl(&self.adam.v)?);
            off += n;
        }
        if let Some(rms) = &self.obs_rms {
            tensors.insert("obs_rms.mean".into(), Tensor::from_slice(&rms.mean, rms.mean.len(), dev)?);
            tensors.insert("obs_rms.var".into(), Tensor::from_slice(&rms.var, rms.var.len(), dev)?);
        }
        // The bytes candle's `save` would write, in memory: checksummed, then written atomically.
        let wpath = dir.join(WEIGHTS_FILE);
        let bytes = safetensors::serialize(&tensors, None).map_err(|e| ck(&wpath, e))?;
        write_atomic(&wpath, &bytes)?;
        let meta = CheckpointMeta {
            format_version: FORMAT_VERSION,
            config: self.cfg.clone(),
            dims: self.dims.clone(),
            action_space: self.space.clone(),
            updates: self.updates,
            env_steps: self.env_steps,
            adam_steps: self.adam.t,
            shuffle_rng: self.rng.clone(),
            obs_count: self.obs_rms.as_ref().map(|r| r.count),
            weights_fnv1a: fnv1a(&bytes),
            input_layout: self.input_layout.clone(),
        };
        let ron = ron::ser::to_string_pretty(&meta, ron::ser::PrettyConfig::default()).map_err(|e| ck(&dir.join(META_FILE), e))?;
        write_atomic(&dir.join(META_FILE), ron.as_bytes())
    }

    /// Loads an agent saved with [`PpoAgent::save`]; training resumes exactly where it stopped.
    pub fn load(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let mpath = dir.join(META_FILE);
        let text = std::fs::read_to_string(&mpath).map_err(|e| ck(&mpath, e))?;
        // The version first: an older layout is reported as such, not as a parse error of its fields.
        if let Ok(FormatVersion { format_version }) = ron::from_str(&text) {
            if format_version != FORMAT_VERSION {
                return Err(ck(&mpath, format!("format_version {format_version} (expected {FORMAT_VERSION})")));
            }
        }
        let meta: CheckpointMeta = ron::from_str(&text).map_err(|e| ck(&mpath, e))?;
        meta.config.validate().map_err(|e| ck(&mpath, format!("field `config`: {e}")))?;
        meta.action_space.validate().map_err(|e| ck(&mpath, format!("field `action_space`: {e}")))?;
        if meta.dims.act_dim != meta.action_space.dim() || meta.dims.hidden != meta.config.hidden || meta.dims.obs_dim == 0 {
            return Err(ck(&mpath, "field `dims` disagrees with `config.hidden` / `action_space`"));
        }
        if meta.config.normalize_obs != meta.obs_count.is_some() {
            return Err(ck(&mpath, "field `obs_count` must be present exactly when config.normalize_obs is true"));
        }

        let wpath = dir.join(WEIGHTS_FILE);
        let bytes = std::fs::read(&wpath).map_err(|e| ck(&wpath, e))?;
        if fnv1a(&bytes) != meta.weights_fnv1a {
            return Err(ck(&wpath, format!("checksum mismatch with {META_FILE} (corrupt file or from another checkpoint)")));
        }
        // Before anything is allocated for `dims`: its parameters (and their two Adam moments, f32 each) must fit in
        // the weights file, else one of the two is corrupt and `dims` could ask for any amount of memory.
        let n = meta.dims.validate().map_err(|e| ck(&mpath, format!("field `dims`: {e}")))?;
        if (n as u64).saturating_mul(12) > bytes.len() as u64 {
            return Err(ck(&wpath, format!("{} bytes cannot hold the parameters and Adam moments of field `dims` in {META_FILE} (truncated file or corrupt `dims`)", bytes.len())));
        }
        let tensors = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu).map_err(|e| ck(&wpath, e))?;
        let get = |name: &str, shape: &[usize], dtype: DType| -> Result<&Tensor> {
            let terr = |msg: String| Error::CheckpointTensor { file: wpath.clone(), tensor: name.to_string(), msg };
            let t = tensors.get(name).ok_or_else(|| terr("missing".into()))?;
            if t.dtype() != dtype || t.dims() != shape {
                return Err(terr(format!("expected {dtype:?} {shape:?}, found {:?} {:?}", t.dtype(), t.dims())));
            }
            Ok(t)
        };
        let flat = |t: &Tensor| -> Result<Vec<f32>> { Ok(t.flatten_all()?.to_vec1::<f32>()?) };
        let (mut params, mut m, mut v) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for (name, shape, _) in meta.dims.param_specs() {
            params.extend(flat(get(&name, &shape, DType::F32)?)?);
            m.extend(flat(get(&format!("adam.m.{name}"), &shape, DType::F32)?)?);
            v.extend(flat(get(&format!("adam.v.{name}"), &shape, DType::F32)?)?);
        }
        if let Some(i) = params.iter().position(|x| !x.is_finite()) {
            return Err(ck(&wpath, format!("non-finite parameter at flat index {i}")));
        }
        let obs_rms = match meta.obs_count {
            Some(count) => {
                let d = meta.dims.obs_dim;
                let mean = get("obs_rms.mean", &[d], DType::F64)?.to_vec1::<f64>()?;
                let var = get("obs_rms.var", &[d], DType::F64)?.to_vec1::<f64>()?;
                Some(RunningMeanStd { mean, var, count })
            }
            None => None,
        };
        let mut adam = Adam::new(n, meta.config.adam_eps as f32);
        adam.m = m;
        adam.v = v;
        adam.t = meta.adam_steps;
        let rng = meta.shuffle_rng;
        let mut agent = PpoAgent::from_parts(
            meta.config,
            meta.dims,
            meta.action_space,
            params,
            Some(adam),
            obs_rms,
            rng,
            meta.updates,
            meta.env_steps,
        )?;
        agent.input_layout = meta.input_layout;
        Ok(agent)
    }
}

/// Just the version of an `agent.ron`, whatever its other fields.
#[derive(Deserialize)]
#[serde(rename = "CheckpointMeta")]
struct FormatVersion {
    format_version: u32,
}

/// Paths of the two files of a checkpoint directory.
pub fn checkpoint_files(dir: impl AsRef<Path>) -> (PathBuf, PathBuf) {
    (dir.as_ref().join(META_FILE), dir.as_ref().join(WEIGHTS_FILE))
}

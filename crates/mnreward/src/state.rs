//! Resumable scorer state: everything an online potential has learnt during a run, so that a
//! killed training run can continue bit-exactly.
//!
//! A state directory holds `state.safetensors` (the network's weights, the fine-tuning optimiser's
//! moments, the new map's labelled trajectories L′) and `state.ron` (the RNG, support set,
//! version counter, trajectory labels, a checksum of the tensors file). Restore onto a scorer built
//! exactly as the saved one was (same checkpoint, Pre-data set, env count and config): the state
//! replaces what the run changed, the rest is taken from the construction.
//!
//! ```
//! use mnreward::*;
//! # fn main() -> Result<()> {
//! # let mut cfg = MnConfig::default();
//! # cfg.encoder = EncoderConfig { n_beams: 16, window: 4, lstm_hidden: 8, scan_features: 8,
//! #     goal_features: 4, conv: vec![ConvLayer { channels: 2, kernel: 4, stride: 2 }], ..Default::default() };
//! # cfg.n_shot = 3;
//! let data = synthetic_dataset(2, 6, (5, 10), 16, 7);
//! let scorer_cfg = ScorerConfig { epochs: 1, queries_per_class: 1, ..ScorerConfig::default() };
//! let build = || MnScorer::new(MatchingNetwork::seeded(&cfg)?, data.clone(), 1, scorer_cfg.clone());
//! let mut scorer = build()?;
//! scorer.add_trajectory(data.trajectories[0].clone())?;
//! scorer.update()?; // fine-tunes: weights, Adam moments, RNG and support change
//! let dir = std::env::temp_dir().join(format!("mnreward-state-doc-{}", std::process::id()));
//! scorer.save_state(&dir)?;
//!
//! let mut resumed = build()?;
//! resumed.restore_state(&dir)?;
//! assert_eq!(resumed.version(), scorer.version());
//! assert_eq!(resumed.support(), scorer.support());
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok(()) }
//! ```

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor, Var};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::caml::CamlScorer;
use crate::checkpoint::{fnv1a, safetensors_bytes, write_atomic};
use crate::data::{Sample, Trajectory};
use crate::error::{Error, Result};
use crate::mn::check_classes;
use crate::nn::{adam, vars_of, Params};
use crate::scorer::MnScorer;

/// File name of the tensors part of a state directory.
pub const STATE_TENSORS: &str = "state.safetensors";
/// File name of the RON part of a state directory.
pub const STATE_META: &str = "state.ron";
/// Version 2 stores the RNG as rand_chacha serialises it (`rng: (seed: …, stream: …, word_pos: …)`).
const FORMAT_VERSION: u32 = 2;

/// Label and length of one saved L′ trajectory (its features are in the tensors file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajectoryLabel {
    len: usize,
    success: bool,
    map: String,
}

/// The RON part of a state directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateMeta {
    format_version: u32,
    /// `mn` or `caml`: restoring one kind onto the other is an error.
    kind: String,
    /// Pre-data trajectories the scorer was built with (must match on restore).
    n_pre: usize,
    version: u64,
    rng: ChaCha8Rng,
    /// Fine-tuning Adam steps (`None`: the optimiser was never created).
    adam_steps: Option<usize>,
    /// Support windows as (trajectory, last step), with their labels (MN only).
    support: Vec<(usize, usize)>,
    support_success: Vec<bool>,
    new_trajectories: Vec<TrajectoryLabel>,
    tensors_fnv1a: u64,
}

fn state_err(file: &Path, msg: impl std::fmt::Display) -> Error {
    Error::Checkpoint { file: file.to_path_buf(), msg: msg.to_string() }
}

/// Writes the tensors, then the RON part (with the tensors' checksum) — each atomically, RON last,
/// so that a crash in between leaves a pair whose checksum does not match (rejected on restore).
fn write_state(dir: &Path, mut meta: StateMeta, tensors: HashMap<String, Tensor>) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::Io { file: dir.to_path_buf(), source: e })?;
    let tpath = dir.join(STATE_TENSORS);
    let bytes = safetensors_bytes(&tensors, &tpath)?;
    write_atomic(&tpath, &bytes)?;
    meta.tensors_fnv1a = fnv1a(&bytes);
    let mpath = dir.join(STATE_META);
    let text = ron::ser::to_string_pretty(&meta, ron::ser::PrettyConfig::default()).map_err(|e| state_err(&mpath, e))?;
    write_atomic(&mpath, text.as_bytes())
}

/// Just the version of a `state.ron`, whatever its other fields.
#[derive(Deserialize)]
#[serde(rename = "StateMeta")]
struct FormatVersion {
    format_version: u32,
}

/// A read state directory: the RON part and the tensors, checked against each other.
struct ReadState {
    meta: StateMeta,
    tensors: HashMap<String, Tensor>,
    tensors_file: PathBuf,
    meta_file: PathBuf,
}

impl ReadState {
    fn read(dir: &Path, kind: &str, n_pre: usize) -> Result<Self> {
        let meta_file = dir.join(STATE_META);
        let text = std::fs::read_to_string(&meta_file).map_err(|e| Error::Io { file: meta_file.clone(), source: e })?;
        // The version first: an older layout is reported as such, not as a parse error of its fields.
        if let Ok(FormatVersion { format_version }) = ron::from_str(&text) {
            if format_version != FORMAT_VERSION {
                return Err(state_err(&meta_file, format!("field `format_version`: {format_version} (expected {FORMAT_VERSION})")));
            }
        }
        let meta: StateMeta = ron::from_str(&text).map_err(|e| state_err(&meta_file, e))?;
        if meta.kind != kind {
            return Err(state_err(&meta_file, format!("field `kind`: the state is of a `{}` scorer, restoring onto `{kind}`", meta.kind)));
        }
        if meta.n_pre != n_pre {
            return Err(state_err(
                &meta_file,
                format!("field `n_pre`: saved with {} Pre-data trajectories, this scorer has {n_pre}", meta.n_pre),
            ));
        }
        let tensors_file = dir.join(STATE_TENSORS);
        let bytes = std::fs::read(&tensors_file).map_err(|e| Error::Io { file: tensors_file.clone(), source: e })?;
        if fnv1a(&bytes) != meta.tensors_fnv1a {
            return Err(state_err(&tensors_file, format!("checksum mismatch with {STATE_META} (corrupt, or from another save)")));
        }
        let tensors = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu)
            .map_err(|e| state_err(&tensors_file, format!("corrupt safetensors: {e}")))?;
        Ok(ReadState { meta, tensors, tensors_file, meta_file })
    }

    /// The tensor `name`, which must be F32 of `shape` and finite.
    fn get(&self, name: &str, shape: &[usize]) -> Result<&Tensor> {
        let t = self.tensors.get(name).ok_or_else(|| state_err(&self.tensors_file, format!("missing tensor `{name}`")))?;
        if t.dtype() != DType::F32 || t.dims() != shape {
            return Err(state_err(
                &self.tensors_file,
                format!("tensor `{name}`: expected F32 {shape:?}, found {:?} {:?}", t.dtype(), t.dims()),
            ));
        }
        if let Some(i) = t.flatten_all()?.to_vec1::<f32>()?.iter().position(|x| !x.is_finite()) {
            return Err(state_err(&self.tensors_file, format!("tensor `{name}` has a non-finite value at index {i}")));
        }
        Ok(t)
    }

    /// Sets `params` from the tensors `{prefix}{name}`.
    fn load_params(&self, prefix: &str, params: &Params) -> Result<()> {
        for (name, t) in params {
            let src = self.get(&format!("{prefix}{name}"), t.dims())?;
            Var::from_tensor(t)?.set(src)?;
        }
        Ok(())
    }

    /// The saved L′ trajectories, validated against the encoder's widths.
    fn trajectories(&self, n_beams: usize, n_extra: usize) -> Result<Vec<Trajectory>> {
        let labels = &self.meta.new_trajectories;
        if labels.is_empty() {
            return Ok(vec![]);
        }
        if let Some(i) = labels.iter().position(|l| l.len == 0) {
            return Err(state_err(&self.meta_file, format!("field `new_trajectories[{i}].len` is 0")));
        }
        let total = labels
            .iter()
            .try_fold(0usize, |a, l| a.checked_add(l.len))
            .ok_or_else(|| state_err(&self.meta_file, "field `new_trajectories`: lengths overflow"))?;
        let scans = self.get("new.scans", &[total, n_beams])?.flatten_all()?.to_vec1::<f32>()?;
        let extras = self.get("new.extras", &[total, n_extra])?.flatten_all()?.to_vec1::<f32>()?;
        let mut out = Vec::with_capacity(labels.len());
        let mut start = 0;
        for l in labels {
            let end = start + l.len;
            out.push(Trajectory {
                scans: scans[start * n_beams..end * n_beams].to_vec(),
                extras: extras[start * n_extra..end * n_extra].to_vec(),
                len: l.len,
                success: l.success,
                map: l.map.clone(),
            });
            start = end;
        }
        Ok(out)
    }
}

/// L′ as tensors and labels.
fn trajectory_tensors(
    new: &[Trajectory],
    n_beams: usize,
    n_extra: usize,
    tensors: &mut HashMap<String, Tensor>,
) -> Result<Vec<TrajectoryLabel>> {
    if new.is_empty() {
        return Ok(vec![]);
    }
    let total: usize = new.iter().map(|t| t.len).sum();
    let scans: Vec<f32> = new.iter().flat_map(|t| t.scans.iter().copied()).collect();
    let extras: Vec<f32> = new.iter().flat_map(|t| t.extras.iter().copied()).collect();
    tensors.insert("new.scans".into(), Tensor::from_vec(scans, (total, n_beams), &Device::Cpu)?);
    tensors.insert("new.extras".into(), Tensor::from_vec(extras, (total, n_extra), &Device::Cpu)?);
    Ok(new.iter().map(|t| TrajectoryLabel { len: t.len, success: t.success, map: t.map.clone() }).collect())
}

fn param_tensors(prefix: &str, params: &Params, tensors: &mut HashMap<String, Tensor>) {
    for (name, t) in params {
        tensors.insert(format!("{prefix}{name}"), t.clone());
    }
}

impl MnScorer {
    /// Saves everything fine-tuning changed (see the [module docs](crate::state)) into `dir`.
    pub fn save_state(&self, dir: impl AsRef<Path>) -> Result<()> {
        let enc = &self.model.config().encoder;
        let mut tensors = HashMap::new();
        param_tensors("model.", self.model.params(), &mut tensors);
        let adam_steps = match &self.opt {
            Some((opt, _)) => {
                let (m, v) = opt.moments();
                for (i, (m, v)) in m.iter().zip(v).enumerate() {
                    tensors.insert(format!("adam.m.{i}"), m.as_tensor().clone());
                    tensors.insert(format!("adam.v.{i}"), v.as_tensor().clone());
                }
                Some(opt.steps())
            }
            None => None,
        };
        let new_trajectories = trajectory_tensors(&self.trajs[self.n_pre..], enc.n_beams, enc.n_extra, &mut tensors)?;
        let meta = StateMeta {
            format_version: FORMAT_VERSION,
            kind: "mn".into(),
            n_pre: self.n_pre,
            version: self.version,
            rng: self.rng.clone(),
            adam_steps,
            support: self.support.iter().map(|s| (s.traj, s.t)).collect(),
            support_success: self.support_success.clone(),
            new_trajectories,
            tensors_fnv1a: 0,
        };
        write_state(dir.as_ref(), meta, tensors)
    }

    /// Restores a state saved by [`MnScorer::save_state`] onto this scorer, which must have been built
    /// as the saved one was. Afterwards every φ, support draw and fine-tuning step is what the saved
    /// scorer would have produced. Every env starts a fresh episode.
    pub fn restore_state(&mut self, dir: impl AsRef<Path>) -> Result<()> {
        let st = ReadState::read(dir.as_ref(), "mn", self.n_pre)?;
        let enc = self.model.config().encoder.clone();
        let new = st.trajectories(enc.n_beams, enc.n_extra)?;
        let mut trajs = self.trajs[..self.n_pre].to_vec();
        trajs.extend(new);
        let (support, success) = (&st.meta.support, &st.meta.support_success);
        if support.len() != success.len() {
            return Err(state_err(
                &st.meta_file,
                format!("fields `support` ({}) and `support_success` ({}) differ in length", support.len(), success.len()),
            ));
        }
        check_classes(success).map_err(|e| state_err(&st.meta_file, format!("field `support_success`: {e}")))?;
        if let Some(&(traj, t)) = support.iter().find(|&&(traj, t)| traj >= trajs.len() || t >= trajs[traj].len) {
            return Err(state_err(&st.meta_file, format!("field `support`: window ({traj}, {t}) is outside the saved trajectories")));
        }
        let rng = st.meta.rng.clone();
        st.load_params("model.", self.model.params())?;
        match st.meta.adam_steps {
            Some(steps) => {
                let vars = vars_of(self.model.params())?;
                let mut opt = adam(vars.clone(), self.cfg.lr)?;
                let first = (0..vars.len()).map(|i| st.get(&format!("adam.m.{i}"), vars[i].dims()).cloned()).collect::<Result<Vec<_>>>()?;
                let second =
                    (0..vars.len()).map(|i| st.get(&format!("adam.v.{i}"), vars[i].dims()).cloned()).collect::<Result<Vec<_>>>()?;
                opt.restore(&first, &second, steps)?;
                self.opt = Some((opt, vars));
            }
            None => self.opt = None,
        }
        self.trajs = trajs;
        self.rng = rng;
        let support: Vec<Sample> = support.iter().map(|&(traj, t)| Sample { traj, t }).collect();
        // Re-encode the support with the restored weights: the same bits the saved scorer cached.
        self.encode_support(support, success.clone())?;
        self.version = st.meta.version;
        for env in 0..self.online.num_envs() {
            self.online.reset_env(env)?;
        }
        self.online.rebuild(self.model.encoder())
    }
}

impl CamlScorer {
    /// Saves the adapted weights, L′, the RNG position and the version into `dir`.
    pub fn save_state(&self, dir: impl AsRef<Path>) -> Result<()> {
        let enc = &self.meta.config().encoder;
        let mut tensors = HashMap::new();
        param_tensors("fast.", self.fast.params(), &mut tensors);
        let new_trajectories = trajectory_tensors(&self.trajs[self.n_pre..], enc.n_beams, enc.n_extra, &mut tensors)?;
        let meta = StateMeta {
            format_version: FORMAT_VERSION,
            kind: "caml".into(),
            n_pre: self.n_pre,
            version: self.version,
            rng: self.rng.clone(),
            adam_steps: None,
            support: vec![],
            support_success: vec![],
            new_trajectories,
            tensors_fnv1a: 0,
        };
        write_state(dir.as_ref(), meta, tensors)
    }

    /// Restores a state saved by [`CamlScorer::save_state`] onto this scorer, built as the saved one
    /// was (the meta-trained weights come from the construction). Every env starts a fresh episode.
    pub fn restore_state(&mut self, dir: impl AsRef<Path>) -> Result<()> {
        let st = ReadState::read(dir.as_ref(), "caml", self.n_pre)?;
        let enc = self.meta.config().encoder.clone();
        let new = st.trajectories(enc.n_beams, enc.n_extra)?;
        let rng = st.meta.rng.clone();
        st.load_params("fast.", self.fast.params())?;
        self.fast_flat = None; // re-read from the restored weights
        self.trajs.truncate(self.n_pre);
        self.trajs.extend(new);
        self.rng = rng;
        self.version = st.meta.version;
        for env in 0..self.online.num_envs() {
            self.online.reset_env(env)?;
        }
        self.online.rebuild(self.fast.encoder())
    }
}

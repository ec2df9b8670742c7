//! The files of a saved Pre-data set, all in one place: the manifest schema, the tensor names
//! and layout, the checksum, saving (atomic) and loading (checked).

use std::path::{Path, PathBuf};

use navsim::Outcome;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

use super::{CollectConfig, MapCounts, PreDataset, RecordedTrajectory, TrajectoryMeta};
use crate::error::{Error, Result};

/// Version of the file format written by [`PreDataset::save`].
pub const FORMAT_VERSION: u32 = 2;

/// The names of the tensors in the `.safetensors` file.
pub const TENSORS: [&str; 7] = ["scans", "goal_distance", "goal_bearing", "poses", "actions", "obs_offsets", "action_offsets"];

/// The manifest (`.ron`) of a saved data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// File name of the tensors, next to the manifest.
    pub tensors_file: String,
    /// FNV-1a 64 of the tensor file, hex.
    pub tensors_checksum: String,
    /// Laser beams per scan.
    pub beams: usize,
    /// What the per-step arrays hold (documentation for readers of the file).
    pub layout: String,
    /// Total positives.
    pub positives: usize,
    /// Total negatives.
    pub negatives: usize,
    /// The collection config.
    pub config: CollectConfig,
    /// Per-map counts.
    pub maps: Vec<MapCounts>,
    /// Per-trajectory metadata, in tensor order.
    pub trajectories: Vec<TrajectoryMeta>,
}

/// The `layout` string of the manifest.
pub(super) const LAYOUT: &str = "per trajectory i: observations s_0..s_T in rows obs_offsets[i]..obs_offsets[i+1] of scans [N_obs, beams] (m), goal_distance [N_obs] (m), goal_bearing [N_obs] (rad, robot frame), poses [N_obs, 3] (x, y, theta); s_t is observed before action a_t, s_T after the last action; actions a_0..a_{T-1} (applied v m/s, w rad/s) in rows action_offsets[i]..action_offsets[i+1] of actions [N_act, 2]";

/// The checksum the manifest keeps of the tensor file: FNV-1a 64 of its bytes, as 16 hex
/// digits. Cheap corruption detection, not a cryptographic hash.
pub fn tensors_checksum(bytes: &[u8]) -> String {
    let mut hasher = fnv::FnvHasher::default();
    std::hash::Hasher::write(&mut hasher, bytes);
    format!("{:016x}", std::hash::Hasher::finish(&hasher))
}

/// Writes `bytes` to `path` atomically and durably: into a temporary file in the same
/// directory, fsynced, then renamed over `path`, so a crash leaves either the old file or the
/// new one, never half of one. Creates the parent directories.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_output::write_bytes(path, bytes).map_err(|source| Error::Io { file: path.to_path_buf(), source })
}

/// The manifest and tensor paths for a prefix: `PREFIX.ron`, `PREFIX.safetensors`.
pub fn paths(prefix: impl AsRef<Path>) -> (PathBuf, PathBuf) {
    let p = prefix.as_ref();
    let name = p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    (p.with_file_name(format!("{name}.ron")), p.with_file_name(format!("{name}.safetensors")))
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn i64_bytes(v: &[i64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl PreDataset {
    /// Writes `PREFIX.safetensors` then `PREFIX.ron`, each atomically; returns their paths.
    /// Updates the manifest's file name and checksum.
    pub fn save(&mut self, prefix: impl AsRef<Path>) -> Result<(PathBuf, PathBuf)> {
        let (manifest_path, tensors_path) = paths(prefix);
        let beams = self.manifest.beams;
        let (mut scans, mut dist, mut bearing, mut poses, mut actions) = (vec![], vec![], vec![], vec![], vec![]);
        let (mut obs_off, mut act_off) = (vec![0i64], vec![0i64]);
        for t in &self.trajectories {
            if t.beams != beams {
                return Err(Error::Inconsistent {
                    file: tensors_path,
                    field: "scans".into(),
                    reason: format!("trajectory with {} beams in a {beams}-beam data set", t.beams),
                });
            }
            scans.extend_from_slice(&t.scans);
            dist.extend_from_slice(&t.goal_distance);
            bearing.extend_from_slice(&t.goal_bearing);
            poses.extend_from_slice(&t.poses);
            actions.extend_from_slice(&t.actions);
            obs_off.push(dist.len() as i64);
            act_off.push((actions.len() / 2) as i64);
        }
        let (n_obs, n_act, n) = (dist.len(), actions.len() / 2, self.trajectories.len());
        let data = [
            ("scans", Dtype::F32, vec![n_obs, beams], f32_bytes(&scans)),
            ("goal_distance", Dtype::F32, vec![n_obs], f32_bytes(&dist)),
            ("goal_bearing", Dtype::F32, vec![n_obs], f32_bytes(&bearing)),
            ("poses", Dtype::F32, vec![n_obs, 3], f32_bytes(&poses)),
            ("actions", Dtype::F32, vec![n_act, 2], f32_bytes(&actions)),
            ("obs_offsets", Dtype::I64, vec![n + 1], i64_bytes(&obs_off)),
            ("action_offsets", Dtype::I64, vec![n + 1], i64_bytes(&act_off)),
        ];
        let tensor_err = |message: String| Error::Tensors { file: tensors_path.clone(), message };
        let views = data
            .iter()
            .map(|(name, dtype, shape, bytes)| {
                TensorView::new(*dtype, shape.clone(), bytes)
                    .map(|v| (name.to_string(), v))
                    .map_err(|e| tensor_err(format!("tensor `{name}`: {e}")))
            })
            .collect::<Result<Vec<_>>>()?;
        // No metadata map: the manifest carries it, and a HashMap would make the header order,
        // hence the bytes, vary between runs.
        let bytes = safetensors::tensor::serialize(views, None).map_err(|e| tensor_err(e.to_string()))?;
        self.manifest.tensors_file = tensors_path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        self.manifest.tensors_checksum = tensors_checksum(&bytes);
        write_atomic(&tensors_path, &bytes)?;
        let text = ron::ser::to_string_pretty(&self.manifest, ron::ser::PrettyConfig::new().depth_limit(3))
            .map_err(|e| Error::Manifest { file: manifest_path.clone(), message: e.to_string() })?;
        write_atomic(&manifest_path, text.as_bytes())?;
        Ok((manifest_path, tensors_path))
    }

    /// Loads `PREFIX.ron` and the tensor file it names, checking the format version, the
    /// checksum, every tensor's presence, dtype and shape, the offsets against the manifest, and
    /// that every value is finite.
    pub fn load(prefix: impl AsRef<Path>) -> Result<PreDataset> {
        let (manifest_path, _) = paths(prefix);
        let text = std::fs::read_to_string(&manifest_path).map_err(|source| Error::Io { file: manifest_path.clone(), source })?;
        // The version first, with a lenient parse, so an old or future file gets a version error
        // rather than a schema error.
        #[derive(Deserialize)]
        struct Probe {
            format_version: u32,
        }
        let probe: Probe = ron::from_str(&text).map_err(|e| Error::Manifest { file: manifest_path.clone(), message: e.to_string() })?;
        if probe.format_version != FORMAT_VERSION {
            return Err(Error::Version { file: manifest_path, found: probe.format_version, expected: FORMAT_VERSION });
        }
        let manifest: Manifest =
            ron::from_str(&text).map_err(|e| Error::Manifest { file: manifest_path.clone(), message: e.to_string() })?;
        let tensors_path = manifest_path.with_file_name(&manifest.tensors_file);
        let bytes = std::fs::read(&tensors_path).map_err(|source| Error::Io { file: tensors_path.clone(), source })?;
        let found = tensors_checksum(&bytes);
        if found != manifest.tensors_checksum {
            return Err(Error::Checksum { file: tensors_path, expected: manifest.tensors_checksum.clone(), found });
        }
        let st = SafeTensors::deserialize(&bytes).map_err(|e| Error::Tensors { file: tensors_path.clone(), message: e.to_string() })?;
        let n = manifest.trajectories.len();
        let beams = manifest.beams;
        let inconsistent =
            |field: &str, reason: String| Error::Inconsistent { file: tensors_path.clone(), field: field.to_string(), reason };

        let view = |name: &str, dtype: Dtype| -> Result<TensorView<'_>> {
            let v = st.tensor(name).map_err(|_| Error::MissingTensor { file: tensors_path.clone(), tensor: name.to_string() })?;
            if v.dtype() != dtype {
                return Err(Error::Dtype {
                    file: tensors_path.clone(),
                    tensor: name.to_string(),
                    expected: format!("{dtype:?}"),
                    found: format!("{:?}", v.dtype()),
                });
            }
            Ok(v)
        };
        let check_shape = |name: &str, v: &TensorView<'_>, expected: &[usize]| -> Result<()> {
            if v.shape() != expected {
                return Err(Error::Shape {
                    file: tensors_path.clone(),
                    tensor: name.to_string(),
                    expected: format!("{expected:?}"),
                    found: format!("{:?}", v.shape()),
                });
            }
            Ok(())
        };
        let i64s = |name: &str| -> Result<Vec<i64>> {
            let v = view(name, Dtype::I64)?;
            check_shape(name, &v, &[n + 1])?;
            Ok(v.data().chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
        };
        let obs_off = i64s("obs_offsets")?;
        let act_off = i64s("action_offsets")?;
        for (name, off) in [("obs_offsets", &obs_off), ("action_offsets", &act_off)] {
            if off[0] != 0 || off.windows(2).any(|w| w[1] < w[0]) {
                return Err(inconsistent(name, "offsets must start at 0 and never decrease".into()));
            }
        }
        for (i, meta) in manifest.trajectories.iter().enumerate() {
            let (o, a) = (obs_off[i + 1] - obs_off[i], act_off[i + 1] - act_off[i]);
            if a != meta.steps as i64 || o != a + 1 || a == 0 {
                return Err(inconsistent(
                    "obs_offsets/action_offsets",
                    format!("trajectory {i}: {o} observations and {a} actions, manifest says {} steps (need T ≥ 1 actions and T + 1 observations)", meta.steps),
                ));
            }
        }
        let (n_obs, n_act) = (obs_off[n] as usize, act_off[n] as usize);
        let f32s = |name: &str, shape: &[usize]| -> Result<Vec<f32>> {
            let v = view(name, Dtype::F32)?;
            check_shape(name, &v, shape)?;
            let out: Vec<f32> = v.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect();
            if let Some(k) = out.iter().position(|x| !x.is_finite()) {
                return Err(Error::Inconsistent {
                    file: tensors_path.clone(),
                    field: name.to_string(),
                    reason: format!("element {k} is not finite"),
                });
            }
            Ok(out)
        };
        let scans = f32s("scans", &[n_obs, beams])?;
        let dist = f32s("goal_distance", &[n_obs])?;
        let bearing = f32s("goal_bearing", &[n_obs])?;
        let poses = f32s("poses", &[n_obs, 3])?;
        let actions = f32s("actions", &[n_act, 2])?;
        let trajectories = manifest
            .trajectories
            .iter()
            .enumerate()
            .map(|(i, meta)| {
                let (o0, o1) = (obs_off[i] as usize, obs_off[i + 1] as usize);
                let (a0, a1) = (act_off[i] as usize, act_off[i + 1] as usize);
                RecordedTrajectory {
                    meta: meta.clone(),
                    beams,
                    scans: scans[o0 * beams..o1 * beams].to_vec(),
                    goal_distance: dist[o0..o1].to_vec(),
                    goal_bearing: bearing[o0..o1].to_vec(),
                    poses: poses[o0 * 3..o1 * 3].to_vec(),
                    actions: actions[a0 * 2..a1 * 2].to_vec(),
                }
            })
            .collect();
        let positives = manifest.trajectories.iter().filter(|t| t.outcome == Outcome::Arrived).count();
        if positives != manifest.positives || n - positives != manifest.negatives {
            return Err(Error::Inconsistent {
                file: manifest_path,
                field: "positives/negatives".into(),
                reason: format!(
                    "manifest counts {}/{} but its trajectories have {positives}/{}",
                    manifest.positives,
                    manifest.negatives,
                    n - positives
                ),
            });
        }
        Ok(PreDataset { manifest, trajectories })
    }
}

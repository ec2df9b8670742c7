//! The trainer's checkpoint format: `trainer.ron` (the loop's own state at an iteration
//! boundary) beside the policy's and the potential network's checkpoints, and the directory
//! protocol that makes a `kill -9` at any moment leave the last complete checkpoint.

use std::path::{Path, PathBuf};

use ppo::PpoAgent;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::potential::SavablePotential;
use super::{IterationLog, Timings};
use crate::error::{io_err, Error, Result};
use crate::metrics::SuccessTracker;

/// Version of the `trainer.ron` format.
pub(crate) const TRAINER_STATE_VERSION: u32 = 2;
/// File name of the trainer's part of a checkpoint.
pub const TRAINER_STATE: &str = "trainer.ron";
/// File in the checkpoints directory naming the latest complete checkpoint.
pub const LATEST: &str = "latest";

/// The trainer's own state at an iteration boundary (the policy and the potential save theirs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainerState {
    /// Format version.
    pub format_version: u32,
    /// Iterations done.
    pub iterations: usize,
    /// Position of the action-sampling RNG.
    pub action_rng: ChaCha8Rng,
    /// Seed of the next episode.
    pub next_episode_seed: u64,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Outcomes and the recorded success-rate curve.
    pub tracker: SuccessTracker,
    /// Every iteration so far (without poses and step records).
    pub logs: Vec<IterationLog>,
    /// Every PPO update so far.
    #[serde(default)]
    pub updates: Vec<super::UpdateLog>,
    /// The policies saved at `policy_marks` so far.
    #[serde(default)]
    pub marks: Vec<super::PolicyMark>,
    /// Wall-time split so far.
    pub timings: Timings,
    /// Wall time so far (s).
    pub wall_seconds: f64,
}

impl TrainerState {
    /// Reads `dir/trainer.ron`.
    pub fn load(dir: &Path) -> Result<TrainerState> {
        let path = dir.join(TRAINER_STATE);
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let state: TrainerState =
            ron::from_str(&text).map_err(|e| Error::Config { file: path.display().to_string(), message: e.to_string() })?;
        let bad = |message: String| Error::Config { file: path.display().to_string(), message };
        if state.format_version != TRAINER_STATE_VERSION {
            return Err(bad(format!("field `format_version`: {} (expected {TRAINER_STATE_VERSION})", state.format_version)));
        }
        if state.tracker.iterations() != state.iterations || state.logs.len() != state.iterations {
            return Err(bad(format!(
                "field `iterations` ({}) disagrees with `tracker` ({}) or `logs` ({})",
                state.iterations,
                state.tracker.iterations(),
                state.logs.len()
            )));
        }
        Ok(state)
    }
}

/// Where a run keeps its checkpoints, how often it writes one, and whether it resumes.
///
/// Each checkpoint is a directory `iter_NNNNNN/` holding `trainer.ron`, `policy/` (the PPO
/// agent with its optimiser and RNG) and `potential/` (the MN/CAML state). It is written
/// completely before the file `latest` is atomically switched to name it, and only then is
/// the previous one deleted: a `kill -9` at any moment leaves the last complete checkpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoints {
    /// The checkpoints directory (e.g. `<run>/checkpoint`).
    pub dir: PathBuf,
    /// Save every this many iterations (0: never).
    pub every: usize,
    /// Continue from the latest checkpoint if there is one.
    pub resume: bool,
}

impl Checkpoints {
    /// The latest complete checkpoint directory, if any.
    pub fn latest(&self) -> Result<Option<PathBuf>> {
        let pointer = self.dir.join(LATEST);
        match std::fs::read_to_string(&pointer) {
            Ok(name) => {
                let name = name.trim();
                if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
                    return Err(Error::Config {
                        file: pointer.display().to_string(),
                        message: format!("names `{name}`, not a checkpoint directory"),
                    });
                }
                Ok(Some(self.dir.join(name)))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io_err(&pointer)(e)),
        }
    }

    /// The iteration of the latest complete checkpoint, if any.
    pub fn latest_iteration(&self) -> Result<Option<usize>> {
        self.latest()?.map(|d| TrainerState::load(&d).map(|s| s.iterations)).transpose()
    }

    pub(crate) fn save(&self, state: &TrainerState, agent: &PpoAgent, potential: Option<&(dyn SavablePotential + Send)>) -> Result<()> {
        let name = format!("iter_{:06}", state.iterations);
        let dir = self.dir.join(&name);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io_err(&dir))?;
        }
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        agent.save(dir.join("policy"))?;
        if let Some(p) = potential {
            p.save_state(&dir.join("potential"))?;
        }
        let path = dir.join(TRAINER_STATE);
        let text = ron::ser::to_string_pretty(state, ron::ser::PrettyConfig::default())
            .map_err(|e| Error::Config { file: path.display().to_string(), message: e.to_string() })?;
        crate::output::write(&path, text.as_bytes()).map_err(io_err(&path))?;
        let previous = self.latest()?;
        crate::output::write(self.dir.join(LATEST), name.as_bytes()).map_err(io_err(self.dir.join(LATEST)))?;
        if let Some(old) = previous.filter(|p| *p != dir) {
            let _ = std::fs::remove_dir_all(old); // best effort: a leftover old checkpoint is harmless
        }
        Ok(())
    }
}

//! Bounded continuous action spaces.
//!
//! The policy is a Gaussian over an unbounded *raw* action `u` in a normalised space where the
//! box is [-1, 1]^d. The environment receives `low + (clip(u, -1, 1) + 1) / 2 · (high − low)`.
//! The unclipped `u` is what the buffer stores and what log π is evaluated on (CleanRL/SB3's
//! "clip on the env side"): the log-probability stays the exact Gaussian one, the entropy has a
//! closed form, and the 1 − tanh² correction of tanh squashing (which loses precision as actions
//! saturate at a bound — where a robot's v = 0 or v = v_max often is) is not needed.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The units the policy's Gaussian lives in ([`crate::PpoConfig::action_units`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ActionUnits {
    /// The box scaled to [-1, 1]^d: a zero mean is the box's centre (v = 0.4 m/s for the diff
    /// drive), and a unit of the mean head is half the box's width.
    #[default]
    Normalised,
    /// The environment's own units, clipped to the box (Stable-Baselines3's `MlpPolicy` on a `Box`
    /// space): a zero mean is the zero action (v = 0 for the diff drive, half of the first samples
    /// clipped to a standstill), and a unit of the mean head is a unit of the env. SB3's
    /// `log_std_init = c` is `log_std_init: c` here.
    Env,
}

/// A box `[low_i, high_i]` of continuous actions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpace {
    /// Lower bounds, one per action dimension.
    pub low: Vec<f32>,
    /// Upper bounds, one per action dimension.
    pub high: Vec<f32>,
}

impl ActionSpace {
    /// A box with the given bounds; `low < high` element-wise, both finite.
    pub fn new(low: Vec<f32>, high: Vec<f32>) -> Result<Self> {
        let s = Self { low, high };
        s.validate()?;
        Ok(s)
    }

    /// The paper's diff-drive robot: v ∈ [0, 0.8] m/s, ω ∈ [−0.5, 0.5] rad/s.
    pub fn diff_drive() -> Self {
        Self { low: vec![0.0, -0.5], high: vec![0.8, 0.5] }
    }

    /// Number of action dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Checks the bounds.
    pub fn validate(&self) -> Result<()> {
        if self.low.is_empty() || self.low.len() != self.high.len() {
            return Err(Error::Config(format!(
                "action space needs equally long non-empty low/high, got {} and {}",
                self.low.len(),
                self.high.len()
            )));
        }
        for (i, (&l, &h)) in self.low.iter().zip(&self.high).enumerate() {
            if !(l.is_finite() && h.is_finite() && l < h) {
                return Err(Error::Config(format!("action bound {i}: need finite low < high, got [{l}, {h}]")));
            }
        }
        Ok(())
    }

    /// Maps raw actions (rows of `dim()`) to the environment's box: clip to [-1, 1], then affine.
    pub fn to_env(&self, raw: &[f32]) -> Vec<f32> {
        let d = self.dim();
        raw.iter()
            .enumerate()
            .map(|(k, &u)| {
                let i = k % d;
                let c = u.clamp(-1.0, 1.0);
                self.low[i] + (c + 1.0) * 0.5 * (self.high[i] - self.low[i])
            })
            .collect()
    }

    /// Maps raw Gaussian samples in `units` to the environment's box: [`Self::to_env`] for
    /// [`ActionUnits::Normalised`], a clip to `[low, high]` for [`ActionUnits::Env`].
    pub fn raw_to_env(&self, raw: &[f32], units: ActionUnits) -> Vec<f32> {
        match units {
            ActionUnits::Normalised => self.to_env(raw),
            ActionUnits::Env => {
                let d = self.dim();
                raw.iter().enumerate().map(|(k, &u)| u.clamp(self.low[k % d], self.high[k % d])).collect()
            }
        }
    }

    /// The raw action in `units` that [`Self::raw_to_env`] maps to the environment action `env`
    /// (clipped to the box).
    pub fn env_to_raw(&self, env: &[f32], units: ActionUnits) -> Vec<f32> {
        match units {
            ActionUnits::Normalised => self.to_normalized(env),
            ActionUnits::Env => self.raw_to_env(env, ActionUnits::Env),
        }
    }

    /// Maps environment actions back to the normalised [-1, 1] box (inverse of [`Self::to_env`] on the box).
    pub fn to_normalized(&self, env: &[f32]) -> Vec<f32> {
        let d = self.dim();
        env.iter()
            .enumerate()
            .map(|(k, &a)| {
                let i = k % d;
                (2.0 * (a - self.low[i]) / (self.high[i] - self.low[i]) - 1.0).clamp(-1.0, 1.0)
            })
            .collect()
    }
}

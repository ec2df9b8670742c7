//! The network's shape and input scaling, and the fitting settings.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The widest input or layer a config may ask for (a corrupt config must not allocate gigabytes).
pub const MAX_WIDTH: usize = 4096;
/// The most hidden layers a config may ask for.
pub const MAX_LAYERS: usize = 8;

/// What the network sees and how big it is. Saved beside the weights (RON), so a checkpoint says
/// which laser it was trained for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostToGoConfig {
    /// Laser beams per scan.
    pub n_beams: usize,
    /// The laser's maximum range (m): ranges are divided by it and clipped to [0, 1].
    pub range_max: f32,
    /// The laser's field of view (degrees, centred forward; beam `i` of `n` at `−fov/2 + i·fov/(n−1)`).
    pub fov_deg: f32,
    /// Also give the network the scan re-sampled around the goal's direction (`n_beams` readings
    /// from −180° to 180° about the bearing, −1 where the laser does not look), so that "is the way
    /// to the goal blocked, and how far round" does not have to be learnt once per bearing.
    pub goal_aligned: bool,
    /// The goal distance is divided by this (m), so inputs stay near [0, 1] on indoor maps.
    pub distance_scale: f32,
    /// Hidden layer widths (tanh).
    pub hidden: Vec<usize>,
}

impl Default for CostToGoConfig {
    fn default() -> Self {
        CostToGoConfig { n_beams: 90, range_max: 10.0, fov_deg: 270.0, goal_aligned: true, distance_scale: 10.0, hidden: vec![128, 128] }
    }
}

impl CostToGoConfig {
    /// Width of the input: the scaled beams, the scaled goal distance, sin and cos of the bearing,
    /// and the goal-aligned beams when asked for.
    pub fn input_len(&self) -> usize {
        self.n_beams + 3 + if self.goal_aligned { self.n_beams } else { 0 }
    }

    /// The layer widths from input to output (1).
    pub fn widths(&self) -> Vec<usize> {
        std::iter::once(self.input_len()).chain(self.hidden.iter().copied()).chain(std::iter::once(1)).collect()
    }

    /// The number of weights and biases.
    pub fn parameter_count(&self) -> usize {
        self.widths().windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }

    /// Checks every field (a clear error naming it instead of a panic or a huge allocation later).
    pub fn validate(&self) -> Result<()> {
        if self.n_beams == 0 || self.n_beams > MAX_WIDTH {
            return Err(Error::Config { field: "n_beams", msg: format!("must be in 1..={MAX_WIDTH}, got {}", self.n_beams) });
        }
        if !(self.fov_deg.is_finite() && self.fov_deg > 0.0 && self.fov_deg <= 360.0) {
            return Err(Error::Config { field: "fov_deg", msg: format!("must be in (0, 360], got {}", self.fov_deg) });
        }
        for (field, v) in [("range_max", self.range_max), ("distance_scale", self.distance_scale)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config { field, msg: format!("must be finite and > 0, got {v}") });
            }
        }
        if self.hidden.is_empty() || self.hidden.len() > MAX_LAYERS {
            return Err(Error::Config { field: "hidden", msg: format!("needs 1..={MAX_LAYERS} layers, got {}", self.hidden.len()) });
        }
        if let Some(w) = self.hidden.iter().find(|&&w| w == 0 || w > MAX_WIDTH) {
            return Err(Error::Config { field: "hidden", msg: format!("every width must be in 1..={MAX_WIDTH}, got {w}") });
        }
        Ok(())
    }
}

/// How [`crate::fit`] trains: Adam on the mean squared error of the log detour, minibatches drawn
/// from a seeded shuffle, a held-out validation split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitConfig {
    /// Passes over the training split.
    pub epochs: usize,
    /// Samples per Adam step.
    pub batch_size: usize,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// The share of samples held out for validation (0 keeps none).
    pub validation_fraction: f64,
    /// Seed of the initial weights, the split and the shuffles.
    pub seed: u64,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig { epochs: 30, batch_size: 256, learning_rate: 1e-3, validation_fraction: 0.1, seed: 0 }
    }
}

impl FitConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if self.epochs == 0 || self.epochs > 100_000 {
            return Err(Error::Config { field: "epochs", msg: format!("must be in 1..=100000, got {}", self.epochs) });
        }
        if self.batch_size == 0 || self.batch_size > 1 << 20 {
            return Err(Error::Config { field: "batch_size", msg: format!("must be in 1..=2^20, got {}", self.batch_size) });
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0 && self.learning_rate <= 1.0) {
            return Err(Error::Config { field: "learning_rate", msg: format!("must be in (0, 1], got {}", self.learning_rate) });
        }
        if !(self.validation_fraction.is_finite() && (0.0..0.9).contains(&self.validation_fraction)) {
            return Err(Error::Config {
                field: "validation_fraction",
                msg: format!("must be in [0, 0.9), got {}", self.validation_fraction),
            });
        }
        Ok(())
    }
}

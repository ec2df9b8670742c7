//! Trajectories of per-step feature vectors (the data interface), samples, and a synthetic data set.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::EncoderConfig;
use crate::error::{check_finite, shape_err, Error, Result};

/// One recorded navigation episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// `len × n_beams` laser ranges in metres (0.1..=10; clamped by the encoder), row-major by step.
    pub scans: Vec<f32>,
    /// `len × n_extra` extra features per step: goal distance (m), goal bearing (rad, robot frame), ….
    pub extras: Vec<f32>,
    /// Number of steps.
    pub len: usize,
    /// Outcome label: reached the goal.
    pub success: bool,
    /// Map the episode was recorded on (for leave-one-map-out validation and the support policy).
    pub map: String,
}

impl Trajectory {
    /// Checks sizes (`len > 0`, no ragged buffers) and finiteness against `n_beams`/`n_extra`.
    pub fn validate(&self, n_beams: usize, n_extra: usize) -> Result<()> {
        if self.len == 0 {
            return Err(Error::Invalid(format!("trajectory on map `{}` has len 0", self.map)));
        }
        if self.scans.len() != self.len * n_beams {
            return Err(shape_err("trajectory scans (len × n_beams)", self.len * n_beams, self.scans.len()));
        }
        if self.extras.len() != self.len * n_extra {
            return Err(shape_err("trajectory extras (len × n_extra)", self.len * n_extra, self.extras.len()));
        }
        check_finite("trajectory scans", &self.scans)?;
        check_finite("trajectory extras", &self.extras)
    }
}

/// A labelled window: the history of trajectory `traj` ending at (0-based) step `t`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sample {
    /// Index of the trajectory in the slice it refers to.
    pub traj: usize,
    /// Last step of the window (`t < len`).
    pub t: usize,
}

/// A set of trajectories (e.g. the Pre-data set).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Dataset {
    /// The trajectories.
    pub trajectories: Vec<Trajectory>,
}

impl Dataset {
    /// Wraps trajectories.
    pub fn new(trajectories: Vec<Trajectory>) -> Self {
        Self { trajectories }
    }

    /// Validates every trajectory against the encoder configuration (error names the trajectory index).
    pub fn validate(&self, cfg: &EncoderConfig) -> Result<()> {
        for (i, t) in self.trajectories.iter().enumerate() {
            t.validate(cfg.n_beams, cfg.n_extra).map_err(|e| match e {
                Error::Shape { what, expected, got } => Error::Shape { what: format!("{what} of trajectory {i}"), expected, got },
                Error::NonFinite { what, index } => Error::NonFinite { what: format!("{what} of trajectory {i}"), index },
                e => e,
            })?;
        }
        Ok(())
    }

    /// Sorted distinct map names.
    pub fn maps(&self) -> Vec<String> {
        let mut m: Vec<String> = self.trajectories.iter().map(|t| t.map.clone()).collect();
        m.sort();
        m.dedup();
        m
    }

    /// Indices of (successes, failures), optionally restricted by a map predicate.
    pub fn class_indices(&self, keep: impl Fn(&str) -> bool) -> (Vec<usize>, Vec<usize>) {
        let (mut p, mut n) = (Vec::new(), Vec::new());
        for (i, t) in self.trajectories.iter().enumerate() {
            if keep(&t.map) {
                if t.success {
                    p.push(i)
                } else {
                    n.push(i)
                }
            }
        }
        (p, n)
    }

    /// The trajectories whose map satisfies `keep` (e.g. a leave-one-map-out split).
    pub fn filter_maps(&self, keep: impl Fn(&str) -> bool) -> Dataset {
        Dataset::new(self.trajectories.iter().filter(|t| keep(&t.map)).cloned().collect())
    }

    /// Number of trajectories.
    pub fn len(&self) -> usize {
        self.trajectories.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.trajectories.is_empty()
    }
}

/// A synthetic, learnable stand-in for the Pre-data set, for tests, docs and benchmarks.
///
/// Successes head for the goal (|bearing| < 0.5 rad, distance shrinking to ≈ 0.4 m, open space ahead);
/// failures wander (|bearing| > 0.9 rad, distance drifting) into an obstacle ahead whose range falls to 0.15 m
/// at the last step. Each map `k` has its own side-wall distance. Every single state is separable, so a
/// working matching network learns the task in a few dozen steps.
pub fn synthetic_dataset(n_maps: usize, per_class: usize, len_range: (usize, usize), n_beams: usize, seed: u64) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let (lo, hi) = (len_range.0.max(1), len_range.1.max(len_range.0.max(1)));
    for m in 0..n_maps {
        let wall = 1.0 + 0.6 * m as f32;
        for k in 0..2 * per_class {
            let success = k % 2 == 0;
            let len = rng.random_range(lo..=hi);
            let mut scans = Vec::with_capacity(len * n_beams);
            let mut extras = Vec::with_capacity(len * 2);
            let d0: f32 = rng.random_range(3.0..8.0);
            let mut bearing: f32 = if success { rng.random_range(-0.3..0.3) } else { rng.random_range(1.0..2.8) };
            if !success && rng.random_bool(0.5) {
                bearing = -bearing;
            }
            let mut d = d0;
            for s in 0..len {
                let frac = (s + 1) as f32 / len as f32;
                if success {
                    d = d0 + (0.4 - d0) * frac;
                    bearing = (bearing + rng.random_range(-0.05..0.05)).clamp(-0.5, 0.5);
                } else {
                    d = (d + rng.random_range(-0.05..0.1)).max(0.6);
                    let b: f32 = bearing.abs() + rng.random_range(-0.05..0.05);
                    bearing = bearing.signum() * b.clamp(0.9, 3.1);
                }
                let front = if success { 6.0 + 3.0 * (1.0 - frac) } else { 3.0 + (0.15 - 3.0) * frac };
                for i in 0..n_beams {
                    let ang = -2.356f32 + 4.712 * i as f32 / (n_beams.max(2) - 1) as f32;
                    let side = (wall / ang.sin().abs().max(1e-3)).min(10.0);
                    let r = if ang.abs() < 0.5 { front.min(side) } else { side };
                    let noise: f32 = rng.random_range(-0.03..0.03);
                    scans.push((r + noise).clamp(0.1, 10.0));
                }
                extras.push(d);
                extras.push(bearing);
            }
            out.push(Trajectory { scans, extras, len, success, map: format!("map{m}") });
        }
    }
    Dataset::new(out)
}

//! Labelled states and the network's input features.

use serde::{Deserialize, Serialize};

use crate::config::CostToGoConfig;
use crate::error::{Error, Result};

/// The shortest goal distance the log detour is computed from (m): nearer, the detour is 1.
pub const MIN_DISTANCE: f32 = 1e-3;

/// One state with its label: what the robot sees, and the geodesic distance to the goal that a
/// planner computed on the map (which the robot never sees).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Laser ranges (m).
    pub scan: Vec<f32>,
    /// Euclidean distance to the goal (m).
    pub goal_distance: f32,
    /// Bearing of the goal in the robot frame (rad).
    pub goal_bearing: f32,
    /// Geodesic distance to the goal around the map's obstacles (m), the label.
    pub geodesic: f32,
}

impl Sample {
    /// The regression target: ln(d_geo / d), at least 0 (a grid distance can fall a little short
    /// of the straight line; the network's output cannot).
    pub fn log_detour(&self) -> f32 {
        (self.geodesic / self.goal_distance.max(MIN_DISTANCE)).max(1.0).ln()
    }

    /// Checks the sample's width and that every number is finite and the distances ≥ 0.
    pub fn validate(&self, config: &CostToGoConfig, index: usize) -> Result<()> {
        if self.scan.len() != config.n_beams {
            return Err(Error::Shape { what: "sample scan", expected: config.n_beams, got: self.scan.len() });
        }
        if self.scan.iter().any(|r| !r.is_finite()) {
            return Err(Error::NonFinite { what: "sample scan", index });
        }
        for (what, v) in [("goal distance", self.goal_distance), ("goal bearing", self.goal_bearing), ("geodesic distance", self.geodesic)]
        {
            if !v.is_finite() || (what != "goal bearing" && v < 0.0) {
                return Err(Error::NonFinite { what, index });
            }
        }
        Ok(())
    }
}

/// Writes the network input of one observation into `out` (length [`CostToGoConfig::input_len`]):
/// ranges / range_max clipped to [0, 1], distance / distance_scale, sin and cos of the bearing (no
/// jump at ±π), then, with `goal_aligned`, the scaled range of the beam nearest to each of
/// `n_beams` directions spread evenly over the circle about the goal's bearing (−1 outside the
/// field of view).
pub fn write_features(config: &CostToGoConfig, scan: &[f32], goal_distance: f32, goal_bearing: f32, out: &mut [f32]) -> Result<()> {
    if scan.len() != config.n_beams {
        return Err(Error::Shape { what: "scan", expected: config.n_beams, got: scan.len() });
    }
    if out.len() != config.input_len() {
        return Err(Error::Shape { what: "feature buffer", expected: config.input_len(), got: out.len() });
    }
    if scan.iter().any(|r| !r.is_finite()) || !goal_distance.is_finite() || !goal_bearing.is_finite() {
        return Err(Error::NonFinite { what: "observation", index: 0 });
    }
    let inv = 1.0 / config.range_max;
    for (o, r) in out.iter_mut().zip(scan) {
        *o = (r * inv).clamp(0.0, 1.0);
    }
    let n = config.n_beams;
    out[n] = goal_distance / config.distance_scale;
    out[n + 1] = goal_bearing.sin();
    out[n + 2] = goal_bearing.cos();
    if config.goal_aligned {
        let fov = config.fov_deg.to_radians();
        let step = if n > 1 { fov / (n - 1) as f32 } else { 1.0 };
        let tau = std::f32::consts::TAU;
        for (k, o) in out[n + 3..].iter_mut().enumerate() {
            // Direction k about the goal, in the robot frame, wrapped to [−π, π).
            let offset = -std::f32::consts::PI + (k as f32 + 0.5) * tau / n as f32;
            let angle = (goal_bearing + offset + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI;
            let beam = ((angle + fov / 2.0) / step).round();
            *o = if (0.0..n as f32).contains(&beam) && angle.abs() <= fov / 2.0 + step / 2.0 {
                (scan[beam as usize] * inv).clamp(0.0, 1.0)
            } else {
                -1.0
            };
        }
    }
    Ok(())
}

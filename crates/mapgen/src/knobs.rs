//! The difficulty knobs and their presets.

use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Difficulty knobs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Knobs {
    /// Clutter obstacles (boxes, circles, convex polygons, short walls) per m² of floor.
    pub clutter_density: f32,
    /// Lower bound (m) on the free gap between any two obstacles (a trap's own walls excepted),
    /// and between an obstacle and the boundary. The robot's radius is 0.15 m and it collides
    /// when a laser reading drops below 0.2 m, so 0.4 m is the narrowest it can pass.
    pub narrowest_gap: f32,
    /// Concave traps (U-shapes, V-shaped dead ends) with their opening facing the start, on or
    /// near the straight start–goal line, so that greedy progress leads in.
    pub traps: usize,
    /// Speed (m/s) of one moving disc whose ping-pong path crosses the start–goal line; 0 means
    /// no mover.
    pub mover_speed: f32,
}

/// Largest clutter density: about 30 obstacles in the largest room, beyond which no gap fits.
pub const MAX_CLUTTER_DENSITY: f32 = 0.5;
/// Gap range (m).
pub const GAP_RANGE: (f32, f32) = (0.4, 3.0);
/// Most traps: more than three do not fit between 30 % and 75 % of the way.
pub const MAX_TRAPS: usize = 3;
/// Fastest mover (m/s), above the paper's 1.3 m/s.
pub const MAX_MOVER_SPEED: f32 = 2.0;

impl Knobs {
    /// Checks every knob: finite and within its range (the error names the field).
    pub fn validate(&self) -> Result<()> {
        let range = |field: &'static str, v: f32, lo: f32, hi: f32| {
            // `contains` is false for NaN, so NaN is rejected too.
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Error::InvalidKnob { field, reason: format!("must be in [{lo}, {hi}], got {v}") })
            }
        };
        range("knobs.clutter_density", self.clutter_density, 0.0, MAX_CLUTTER_DENSITY)?;
        range("knobs.narrowest_gap", self.narrowest_gap, GAP_RANGE.0, GAP_RANGE.1)?;
        if self.traps > MAX_TRAPS {
            return Err(Error::InvalidKnob { field: "knobs.traps", reason: format!("must be in 0..={MAX_TRAPS}, got {}", self.traps) });
        }
        range("knobs.mover_speed", self.mover_speed, 0.0, MAX_MOVER_SPEED)
    }

    /// The knobs as one line of RON (for headers and error messages).
    pub fn to_ron(&self) -> String {
        ron::to_string(self).expect("knobs always serialise")
    }
}

/// The three difficulty presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Difficulty {
    /// Sparse clutter, wide gaps, no traps: the greedy controller mostly arrives.
    Easy,
    /// Three times the clutter, narrower gaps, no traps: the greedy controller fails about
    /// half the time, on clutter alone.
    Medium,
    /// Two traps, dense clutter, narrow gaps and a mover: the greedy controller nearly always
    /// fails.
    Hard,
}

impl Difficulty {
    /// Every preset, easiest first.
    pub const ALL: [Difficulty; 3] = [Difficulty::Easy, Difficulty::Medium, Difficulty::Hard];

    /// The preset's knobs (tuned against the measured statistics in the crate README).
    pub fn knobs(self) -> Knobs {
        match self {
            Difficulty::Easy => Knobs { clutter_density: 0.03, narrowest_gap: 1.2, traps: 0, mover_speed: 0.0 },
            Difficulty::Medium => Knobs { clutter_density: 0.10, narrowest_gap: 0.8, traps: 0, mover_speed: 0.0 },
            Difficulty::Hard => Knobs { clutter_density: 0.10, narrowest_gap: 0.7, traps: 2, mover_speed: 0.6 },
        }
    }

    /// `"easy"`, `"medium"` or `"hard"`.
    pub fn name(self) -> &'static str {
        match self {
            Difficulty::Easy => "easy",
            Difficulty::Medium => "medium",
            Difficulty::Hard => "hard",
        }
    }
}

impl std::fmt::Display for Difficulty {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Difficulty {
    type Err = Error;

    fn from_str(s: &str) -> Result<Difficulty> {
        Difficulty::ALL.into_iter().find(|d| d.name() == s).ok_or_else(|| Error::UnknownDifficulty(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_names_round_trip() {
        for d in Difficulty::ALL {
            d.knobs().validate().unwrap();
            assert_eq!(d.name().parse::<Difficulty>().unwrap(), d);
        }
        let err = "extreme".parse::<Difficulty>().unwrap_err().to_string();
        assert!(err.contains("easy, medium, hard"), "{err}");
    }

    #[test]
    fn a_nan_gap_is_named() {
        let knobs = Knobs { narrowest_gap: f32::NAN, ..Difficulty::Easy.knobs() };
        assert_eq!(knobs.validate().unwrap_err().to_string(), "knobs.narrowest_gap must be in [0.4, 3], got NaN");
    }
}

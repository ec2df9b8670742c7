//! The greedy goal-seeking controller: head for the goal bearing, veer away from near laser
//! returns, slow down when something is close ahead. It has no map and no memory, so a concave
//! obstacle between the start and the goal (a U-shape, a dead end facing the start) traps it.
//!
//! It is the baseline that tells whether a map needs planning at all: the paper's T-MAPs are
//! meant to make greedy progress toward the goal a trap on part of the way (ER reaches only
//! 64 % and 74 % there), while the A* + DWA expert succeeds.

use navsim::{Action, Env};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::expert::Agent;

/// Greedy controller parameters. Speeds are fractions of the robot's limits, so the same
/// config drives any robot ([`navsim::RobotConfig`], map overrides applied).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GreedyConfig {
    /// Turn rate per radian of goal bearing (1/s), before clipping to the robot's limit.
    pub heading_gain: f32,
    /// Returns nearer than this (m) push the heading away from their side.
    pub avoid_range: f32,
    /// Turn rate per metre of intrusion into `avoid_range` (rad/s per m).
    pub avoid_gain: f32,
    /// Half-width of the forward sector (rad) whose nearest return sets the speed.
    pub front_half_angle: f32,
    /// Below this forward range (m) the robot creeps at `slow_fraction` of its top speed.
    pub slow_range: f32,
    /// Cruise speed as a fraction of the robot's `max_linear`.
    pub cruise_fraction: f32,
    /// Creep speed as a fraction of the robot's `max_linear`.
    pub slow_fraction: f32,
}

impl Default for GreedyConfig {
    fn default() -> Self {
        GreedyConfig {
            heading_gain: 1.0,
            avoid_range: 0.8,
            avoid_gain: 0.8,
            front_half_angle: 0.6,
            slow_range: 0.5,
            cruise_fraction: 0.75,
            slow_fraction: 0.125,
        }
    }
}

impl GreedyConfig {
    /// Checks every field: finite, non-negative, fractions in [0, 1].
    pub fn validate(&self) -> Result<()> {
        let fields = [
            ("greedy.heading_gain", self.heading_gain),
            ("greedy.avoid_range", self.avoid_range),
            ("greedy.avoid_gain", self.avoid_gain),
            ("greedy.front_half_angle", self.front_half_angle),
            ("greedy.slow_range", self.slow_range),
        ];
        for (field, v) in fields {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidConfig { field, reason: format!("must be finite and ≥ 0, got {v}") });
            }
        }
        for (field, v) in [("greedy.cruise_fraction", self.cruise_fraction), ("greedy.slow_fraction", self.slow_fraction)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::InvalidConfig { field, reason: format!("must be in [0, 1], got {v}") });
            }
        }
        Ok(())
    }
}

/// The greedy goal-seeking controller (see the module doc).
#[derive(Debug, Clone)]
pub struct GreedyAgent {
    config: GreedyConfig,
    angles: Vec<f32>,
}

impl GreedyAgent {
    /// A controller with `config` (validated).
    pub fn new(config: GreedyConfig) -> Result<GreedyAgent> {
        config.validate()?;
        Ok(GreedyAgent { config, angles: Vec::new() })
    }
}

impl Agent for GreedyAgent {
    type Error = Error;

    fn begin(&mut self, env: &Env) -> Result<()> {
        self.angles = env.laser().angles();
        Ok(())
    }

    fn act(&mut self, env: &Env) -> Result<Action> {
        if self.angles.len() != env.scan().len() {
            self.angles = env.laser().angles();
        }
        let c = &self.config;
        let robot = &env.config().robot;
        let observation = env.observation();
        let mut turn = c.heading_gain * observation.goal_bearing;
        let mut front = f32::INFINITY;
        for (&r, &a) in observation.scan.iter().zip(&self.angles) {
            if a.abs() < c.front_half_angle {
                front = front.min(r);
            }
            // Only returns beside and ahead push: a wall behind the robot is no reason to turn.
            if r < c.avoid_range && a.abs() < std::f32::consts::FRAC_PI_2 {
                turn -= a.signum() * (c.avoid_range - r) * c.avoid_gain;
            }
        }
        let fraction = if front < c.slow_range { c.slow_fraction } else { c.cruise_fraction };
        Ok(Action::new(fraction * robot.max_linear, turn.clamp(-robot.max_angular, robot.max_angular)))
    }
}

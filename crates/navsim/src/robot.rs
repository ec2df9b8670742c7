//! The robot's geometry and limits, and a map's overrides of them: plain data that maps, the env
//! and the planners share.

use serde::{Deserialize, Serialize};

/// The robot: a disc driven as a unicycle. Defaults are the paper's limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Radius (m). 0.15 m is a TurtleBot-sized base.
    pub radius: f32,
    /// Maximum linear speed v (m/s); v is clipped to `[0, max_linear]`.
    pub max_linear: f32,
    /// Maximum angular speed |w| (rad/s); w is clipped to `[−max_angular, max_angular]`.
    pub max_angular: f32,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig { radius: 0.15, max_linear: 0.8, max_angular: 0.5 }
    }
}

impl RobotConfig {
    /// Applies a map's overrides.
    pub fn with_overrides(mut self, o: Option<&RobotOverrides>) -> RobotConfig {
        if let Some(o) = o {
            self.radius = o.radius.unwrap_or(self.radius);
            self.max_linear = o.max_linear.unwrap_or(self.max_linear);
            self.max_angular = o.max_angular.unwrap_or(self.max_angular);
        }
        self
    }
}

/// Per-map robot overrides; absent fields keep [`RobotConfig`]'s defaults.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotOverrides {
    /// Robot radius (m).
    pub radius: Option<f32>,
    /// Maximum linear speed (m/s).
    pub max_linear: Option<f32>,
    /// Maximum angular speed (rad/s).
    pub max_angular: Option<f32>,
}

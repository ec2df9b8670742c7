//! The random agent that produces most negative trajectories.
//!
//! The default is a **smoothed random walk** (a discretised Ornstein–Uhlenbeck-like process on
//! v and w), not independent uniform commands. Independent uniform (v, w) every 0.5 s makes the
//! robot jitter around its start with a zero-mean turn rate; the walk instead produces smooth
//! arcs and straight runs like a real (bad) driver, so negatives cover collisions all over the
//! map and the matching network cannot tell positives from negatives by jerkiness alone —
//! it has to look at obstacles and the goal. [`RandomMode::Uniform`] is kept for comparison.

use navsim::{Action, Env, RobotConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::expert::Agent;

/// How random commands are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RandomMode {
    /// Independent uniform v ∈ [0, max_linear], w ∈ [−max_angular, max_angular] every step
    /// (the robot's limits).
    Uniform,
    /// `x ← clip(x + reversion · (mean − x) + U(−step, step))` for v and w, clipped to the
    /// robot's limits (see the module doc).
    SmoothedWalk,
}

/// Random agent parameters. The speed limits are not here: they are the robot's
/// ([`navsim::RobotConfig`], map overrides applied).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomAgentConfig {
    /// Uniform or smoothed walk.
    pub mode: RandomMode,
    /// Mean linear speed the walk reverts to (m/s).
    pub mean_v: f32,
    /// Fraction of the distance to the mean recovered per step (0 = pure random walk).
    pub reversion: f32,
    /// Half-width of the uniform v increment per step (m/s).
    pub step_v: f32,
    /// Half-width of the uniform w increment per step (rad/s).
    pub step_w: f32,
}

impl Default for RandomAgentConfig {
    fn default() -> Self {
        RandomAgentConfig { mode: RandomMode::SmoothedWalk, mean_v: 0.4, reversion: 0.15, step_v: 0.15, step_w: 0.25 }
    }
}

impl RandomAgentConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("random.mean_v", self.mean_v),
            ("random.reversion", self.reversion),
            ("random.step_v", self.step_v),
            ("random.step_w", self.step_w),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidConfig { field, reason: format!("must be finite and ≥ 0, got {v}") });
            }
        }
        if self.reversion > 1.0 {
            return Err(Error::InvalidConfig { field: "random.reversion", reason: format!("must be ≤ 1, got {}", self.reversion) });
        }
        Ok(())
    }
}

/// A seeded random driver; same seed, same commands.
#[derive(Debug, Clone)]
pub struct RandomAgent {
    config: RandomAgentConfig,
    /// The robot's maximum linear speed (m/s).
    max_v: f32,
    /// The robot's maximum |angular speed| (rad/s).
    max_w: f32,
    rng: ChaCha8Rng,
    v: f32,
    w: f32,
}

impl RandomAgent {
    /// Builds an agent for `robot` (e.g. `&env.config().robot`); fails on an invalid config or
    /// robot. [`Agent::begin`] takes the limits of the env it is about to drive.
    pub fn new(config: RandomAgentConfig, robot: &RobotConfig, seed: u64) -> Result<RandomAgent> {
        config.validate()?;
        let mut agent = RandomAgent { config, max_v: 0.0, max_w: 0.0, rng: ChaCha8Rng::seed_from_u64(seed), v: 0.0, w: 0.0 };
        agent.set_robot(robot)?;
        Ok(agent)
    }

    /// Takes the robot's speed limits.
    fn set_robot(&mut self, robot: &RobotConfig) -> Result<()> {
        for (field, v) in [("robot.max_linear", robot.max_linear), ("robot.max_angular", robot.max_angular)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidConfig { field, reason: format!("must be finite and ≥ 0, got {v}") });
            }
        }
        (self.max_v, self.max_w) = (robot.max_linear, robot.max_angular);
        Ok(())
    }

    /// The speed limits `(max_v, max_w)` the commands are clipped to: the robot's.
    pub fn limits(&self) -> (f32, f32) {
        (self.max_v, self.max_w)
    }

    /// The next command (independent of the env: the agent is blind).
    pub fn next_action(&mut self) -> Action {
        let c = &self.config;
        let (max_v, max_w) = (self.max_v, self.max_w);
        // `random::<f32>()` is in [0, 1); mapped to [−1, 1) so an empty range never occurs.
        let mut u = || self.rng.random::<f32>() * 2.0 - 1.0;
        match c.mode {
            RandomMode::Uniform => {
                let v = (u() * 0.5 + 0.5) * max_v;
                let w = u() * max_w;
                (self.v, self.w) = (v, w);
            }
            RandomMode::SmoothedWalk => {
                let (dv, dw) = (u() * c.step_v, u() * c.step_w);
                self.v = (self.v + c.reversion * (c.mean_v - self.v) + dv).clamp(0.0, max_v);
                self.w = (self.w - c.reversion * self.w + dw).clamp(-max_w, max_w);
            }
        }
        Action::new(self.v, self.w)
    }
}

impl Agent for RandomAgent {
    type Error = Error;

    fn begin(&mut self, env: &Env) -> Result<()> {
        self.set_robot(&env.config().robot)?;
        // Start from rest, like the robot.
        self.v = 0.0;
        self.w = 0.0;
        Ok(())
    }

    fn act(&mut self, _env: &Env) -> Result<Action> {
        Ok(self.next_action())
    }
}

//! The dynamic window approach (Fox, Burgard & Thrun 1997): sample the velocities reachable
//! within one control period, forward-simulate each as a constant-velocity arc, drop those that
//! come too close to an obstacle, and pick the best by a weighted score.
//!
//! Score of an admissible candidate (v, w); heading, clearance and speed lie in [0, 1], progress
//! in [−1, 1]:
//!
//! ```text
//! G(v, w) = heading_weight   · (1 − |bearing of the target from the pose after heading_periods · dt| / π)
//!         + clearance_weight · min(clearance along the arc − collision distance, cap) / cap
//!         + speed_weight     · v / max_v
//!         + progress_weight  · (d(now, target) − d(arc end, target)) / (max_v · horizon)
//! ```
//!
//! `max_v`, `max_w` and the control period `dt` are the robot's (navsim's `RobotConfig` and
//! `EnvConfig::dt`, map overrides applied), and so is the collision distance
//! ([`collision_distance`]): nothing here assumes the default robot.
//!
//! Default weights: heading 1.0, clearance 0.2 (cap 0.2 m), speed 0.2, progress 1.0. Heading and
//! progress dominate, so the robot follows the A* path; the clearance term only acts within
//! 0.2 m of the collision distance (a larger cap made the robot stop beside any wall near the
//! goal: slowing down kept more clearance than the speed term paid for); the progress term,
//! not in Fox et al.'s three (heading 2 : clearance 0.2 : velocity 0.2 there), removes the
//! remaining "stand still" optimum. On 500 random tasks per Pre-MAP these weights reach 100 %;
//! on 100 tasks, heading 1 : clearance 0.4 (cap 0.5 m) : speed 0.3 without progress reached
//! 58–82 %, and the defaults without progress 96–100 %. A candidate is
//! *inadmissible* when, within the horizon, its centre comes nearer than
//! `collision_distance + safety_margin` to any obstacle.

use navsim::geometry::wrap_angle;
use navsim::{integrate_unicycle, Action, EnvConfig, Pose, Vec2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// DWA parameters. The robot's limits are not here: [`Dwa::new`] takes them from navsim's
/// config (`robot.max_linear`, `robot.max_angular`, the control period `dt` and the collision
/// rule), so a map's `robot:` overrides reach the controller. The defaults were tuned on
/// navsim's default robot (v ∈ [0, 0.8] m/s, |w| ≤ 0.5 rad/s, 0.5 s steps).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DwaConfig {
    /// Minimum linear speed (m/s); navsim clips v to ≥ 0.
    pub min_v: f32,
    /// Half-width of the window of linear speeds as a fraction of the robot's maximum: the
    /// window is v₀ ± `v_window_fraction` · max_v (an acceleration limit of that over one
    /// control period). navsim applies commands instantly, so this is a smoothness choice: 0.75
    /// lets the robot stop from full speed in two steps (1.2 m/s² for the default robot).
    pub v_window_fraction: f32,
    /// Half-width of the window of angular speeds as a fraction of the robot's maximum: 2 spans
    /// the whole ±max_w in one step (2 rad/s² for the default robot).
    pub w_window_fraction: f32,
    /// Forward-simulation horizon (s).
    pub horizon: f32,
    /// Forward-simulation step (s).
    pub sim_step: f32,
    /// The heading term is measured at the pose reached after this many control periods, as in
    /// Fox et al. (who use one control interval): measured at the end of the whole horizon, fast
    /// arcs overshoot a near target point and look badly aimed, and the robot crawls.
    pub heading_periods: f32,
    /// Samples of v across the window (≥ 1).
    pub v_samples: usize,
    /// Samples of w across the window (≥ 1).
    pub w_samples: usize,
    /// Extra distance beyond the collision distance a candidate must keep within the horizon
    /// (m). The collision distance is navsim's: the larger of the robot radius (contact) and the
    /// laser collision range (0.2 m).
    pub safety_margin: f32,
    /// Clearance beyond the collision distance at which the clearance term saturates (m).
    pub clearance_cap: f32,
    /// Weight of the heading term.
    pub heading_weight: f32,
    /// Weight of the clearance term.
    pub clearance_weight: f32,
    /// Weight of the speed term.
    pub speed_weight: f32,
    /// Weight of the progress term: how much nearer to the target the arc's end is than the
    /// robot now, over the farthest any arc can go. It breaks the "stand still" equilibrium of
    /// the three classic terms beside an obstacle, where stopping keeps the clearance and the
    /// heading is already fine.
    pub progress_weight: f32,
}

impl Default for DwaConfig {
    fn default() -> Self {
        DwaConfig {
            min_v: 0.0,
            v_window_fraction: 0.75,
            w_window_fraction: 2.0,
            horizon: 1.5,
            sim_step: 0.1,
            heading_periods: 1.0,
            v_samples: 7,
            w_samples: 11,
            safety_margin: 0.03,
            clearance_cap: 0.2,
            heading_weight: 1.0,
            clearance_weight: 0.2,
            speed_weight: 0.2,
            progress_weight: 1.0,
        }
    }
}

impl DwaConfig {
    /// Checks every field (the robot's limits are checked by [`Dwa::new`]).
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        let nonneg = |v: f32| v.is_finite() && v >= 0.0;
        let pos = |v: f32| v.is_finite() && v > 0.0;
        if !nonneg(self.min_v) {
            return bad("dwa.min_v", format!("must be ≥ 0, got {}", self.min_v));
        }
        for (field, v) in [
            ("dwa.v_window_fraction", self.v_window_fraction),
            ("dwa.w_window_fraction", self.w_window_fraction),
            ("dwa.horizon", self.horizon),
            ("dwa.sim_step", self.sim_step),
            ("dwa.heading_periods", self.heading_periods),
            ("dwa.clearance_cap", self.clearance_cap),
        ] {
            if !pos(v) {
                return bad(field, format!("must be > 0, got {v}"));
            }
        }
        for (field, v) in [
            ("dwa.safety_margin", self.safety_margin),
            ("dwa.heading_weight", self.heading_weight),
            ("dwa.clearance_weight", self.clearance_weight),
            ("dwa.speed_weight", self.speed_weight),
            ("dwa.progress_weight", self.progress_weight),
        ] {
            if !nonneg(v) {
                return bad(field, format!("must be ≥ 0, got {v}"));
            }
        }
        if self.v_samples == 0 || self.w_samples == 0 {
            return bad("dwa.v_samples/w_samples", "need at least one sample each".into());
        }
        if self.horizon / self.sim_step > 10_000.0 {
            return bad("dwa.sim_step", "more than 10 000 simulation steps per candidate".into());
        }
        Ok(())
    }
}

/// The centre-to-surface distance at which navsim ends an episode: the disc touches a surface
/// (robot radius) or a laser reading falls below the collision range, whichever comes first.
pub fn collision_distance(env: &EnvConfig) -> f32 {
    env.robot.radius.max(env.collision_range)
}

/// The chosen command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwaChoice {
    /// The command.
    pub action: Action,
    /// Its score G(v, w).
    pub score: f32,
    /// Smallest centre-to-obstacle distance along its arc (m).
    pub clearance: f32,
    /// How many candidates were admissible.
    pub admissible: usize,
}

/// A DWA controller for one robot.
#[derive(Debug, Clone)]
pub struct Dwa {
    config: DwaConfig,
    max_v: f32,
    max_w: f32,
    dt: f32,
    collision_distance: f32,
}

impl Dwa {
    /// Builds a controller for the robot and control period of `env` (navsim's config, e.g.
    /// `EnvConfig::for_map(&map)`); fails on an invalid config or robot.
    pub fn new(config: DwaConfig, env: &EnvConfig) -> Result<Dwa> {
        config.validate()?;
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        let pos = |v: f32| v.is_finite() && v > 0.0;
        let robot = &env.robot;
        if !pos(robot.max_linear) || config.min_v > robot.max_linear {
            return bad("robot.max_linear", format!("must be > 0 and ≥ dwa.min_v ({}), got {}", config.min_v, robot.max_linear));
        }
        if !pos(robot.max_angular) {
            return bad("robot.max_angular", format!("must be > 0, got {}", robot.max_angular));
        }
        if !pos(env.dt) {
            return bad("dt", format!("must be > 0, got {}", env.dt));
        }
        let collision_distance = collision_distance(env);
        if !(collision_distance.is_finite() && collision_distance >= 0.0) {
            return bad("robot.radius/collision_range", format!("collision distance must be ≥ 0, got {collision_distance}"));
        }
        Ok(Dwa { config, max_v: robot.max_linear, max_w: robot.max_angular, dt: env.dt, collision_distance })
    }

    /// The configuration.
    pub fn config(&self) -> &DwaConfig {
        &self.config
    }

    /// Maximum linear speed (m/s): the robot's.
    pub fn max_v(&self) -> f32 {
        self.max_v
    }

    /// Maximum |angular speed| (rad/s): the robot's.
    pub fn max_w(&self) -> f32 {
        self.max_w
    }

    /// Control period (s): the time the chosen command is applied for.
    pub fn dt(&self) -> f32 {
        self.dt
    }

    /// Centre-to-surface distance that counts as a collision (m): see [`collision_distance`].
    pub fn collision_distance(&self) -> f32 {
        self.collision_distance
    }

    /// The dynamic window `((v_lo, v_hi), (w_lo, w_hi))` around the current velocity.
    pub fn window(&self, velocity: Action) -> ((f32, f32), (f32, f32)) {
        let c = &self.config;
        let (max_v, max_w) = (self.max_v, self.max_w);
        let v0 = velocity.v.clamp(c.min_v, max_v);
        let w0 = velocity.w.clamp(-max_w, max_w);
        let (dv, dw) = (c.v_window_fraction * max_v, c.w_window_fraction * max_w);
        let v = ((v0 - dv).max(c.min_v), (v0 + dv).min(max_v));
        let w = ((w0 - dw).max(-max_w), (w0 + dw).min(max_w));
        (v, w)
    }

    /// Chooses a command for a robot at `pose` moving at `velocity`, heading for `target` (all in
    /// the world frame). `clearance(p, τ)` is the distance from point `p` to the nearest
    /// obstacle τ seconds from now (laser points, the known map, predicted moving obstacles:
    /// the caller decides). `None` when no candidate is admissible.
    pub fn choose(&self, pose: Pose, velocity: Action, target: Vec2, clearance: &dyn Fn(Vec2, f32) -> f32) -> Option<DwaChoice> {
        let c = &self.config;
        let ((v_lo, v_hi), (w_lo, w_hi)) = self.window(velocity);
        let steps = (c.horizon / c.sim_step).ceil().max(1.0) as usize;
        let h = c.horizon / steps as f32;
        let heading_time = c.heading_periods * self.dt;
        let heading_step = ((heading_time / h).round() as usize).clamp(1, steps);
        let d_now = target.distance(pose.position());
        let reach = self.max_v * c.horizon;
        let reject_below = self.collision_distance + c.safety_margin;
        let lin = |lo: f32, hi: f32, n: usize, i: usize| if n == 1 { 0.5 * (lo + hi) } else { lo + (hi - lo) * i as f32 / (n - 1) as f32 };
        let mut best: Option<DwaChoice> = None;
        let mut admissible = 0;
        for iv in 0..c.v_samples {
            let v = lin(v_lo, v_hi, c.v_samples, iv);
            for iw in 0..c.w_samples {
                let w = lin(w_lo, w_hi, c.w_samples, iw);
                let a = Action::new(v, w);
                let mut p = pose;
                let mut min_clear = f32::INFINITY;
                let mut ok = true;
                let mut aim = pose;
                for k in 1..=steps {
                    p = integrate_unicycle(p, a, h);
                    if k == heading_step {
                        aim = p;
                    }
                    let d = clearance(p.position(), k as f32 * h);
                    min_clear = min_clear.min(d);
                    if d < reject_below {
                        ok = false;
                        break;
                    }
                }
                if !ok {
                    continue;
                }
                admissible += 1;
                let to_target = target - aim.position();
                let err = wrap_angle(to_target.y.atan2(to_target.x) - aim.theta).abs();
                let heading = 1.0 - err / std::f32::consts::PI;
                let clear = ((min_clear - self.collision_distance).min(c.clearance_cap) / c.clearance_cap).max(0.0);
                let speed = v / self.max_v;
                let progress = (d_now - target.distance(p.position())) / reach;
                let score = c.heading_weight * heading + c.clearance_weight * clear + c.speed_weight * speed + c.progress_weight * progress;
                // Strictly greater: the first of equal candidates wins, so choices are reproducible.
                if best.is_none_or(|b| score > b.score) {
                    best = Some(DwaChoice { action: a, score, clearance: min_clear, admissible: 0 });
                }
            }
        }
        best.map(|b| DwaChoice { admissible, ..b })
    }
}

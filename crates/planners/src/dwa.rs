//! The dynamic window approach (Fox, Burgard & Thrun 1997): sample the velocities reachable
//! within one control period, forward-simulate each as a constant-velocity arc, drop those that
//! come too close to an obstacle, and pick the best by a weighted score.
//!
//! Score of an admissible candidate (v, w); heading, clearance and speed lie in [0, 1], progress
//! in [−1, 1]:
//!
//! ```text
//! G(v, w) = heading_weight   · (1 − |bearing of the target from the pose at heading_time| / π)
//!         + clearance_weight · min(clearance along the arc − collision distance, cap) / cap
//!         + speed_weight     · v / max_v
//!         + progress_weight  · (d(now, target) − d(arc end, target)) / (max_v · horizon)
//! ```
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
use navsim::{integrate_unicycle, Action, Pose, Vec2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// DWA parameters. Defaults fit navsim's robot (v ∈ [0, 0.8] m/s, |w| ≤ 0.5 rad/s, 0.5 s steps).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DwaConfig {
    /// Minimum linear speed (m/s); navsim clips v to ≥ 0.
    pub min_v: f32,
    /// Maximum linear speed (m/s).
    pub max_v: f32,
    /// Maximum |angular speed| (rad/s).
    pub max_w: f32,
    /// Linear acceleration limit (m/s²): the window is v₀ ± acc_v · dt. navsim applies commands
    /// instantly, so this is a smoothness choice: 1.2 m/s² lets the robot stop from full speed
    /// in two steps.
    pub acc_v: f32,
    /// Angular acceleration limit (rad/s²): 2 rad/s² spans the whole ±0.5 rad/s in one step.
    pub acc_w: f32,
    /// Control period (s): the time the chosen command is applied for.
    pub dt: f32,
    /// Forward-simulation horizon (s).
    pub horizon: f32,
    /// Forward-simulation step (s).
    pub sim_step: f32,
    /// The heading term is measured at the pose reached after this time (s), as in Fox et al.
    /// (who use one control interval): measured at the end of the whole horizon, fast arcs
    /// overshoot a near target point and look badly aimed, and the robot crawls.
    pub heading_time: f32,
    /// Samples of v across the window (≥ 1).
    pub v_samples: usize,
    /// Samples of w across the window (≥ 1).
    pub w_samples: usize,
    /// Centre-to-surface distance that counts as a collision (m): navsim's laser rule, 0.2 m.
    pub collision_distance: f32,
    /// Extra distance a candidate must keep within the horizon (m).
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
            max_v: 0.8,
            max_w: 0.5,
            acc_v: 1.2,
            acc_w: 2.0,
            dt: 0.5,
            horizon: 1.5,
            sim_step: 0.1,
            heading_time: 0.5,
            v_samples: 7,
            w_samples: 11,
            collision_distance: 0.2,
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
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        let nonneg = |v: f32| v.is_finite() && v >= 0.0;
        let pos = |v: f32| v.is_finite() && v > 0.0;
        if !nonneg(self.min_v) || !pos(self.max_v) || self.min_v > self.max_v {
            return bad("dwa.min_v/max_v", format!("need 0 ≤ min_v ≤ max_v, max_v > 0; got {} and {}", self.min_v, self.max_v));
        }
        for (field, v) in [
            ("dwa.max_w", self.max_w),
            ("dwa.acc_v", self.acc_v),
            ("dwa.acc_w", self.acc_w),
            ("dwa.dt", self.dt),
            ("dwa.horizon", self.horizon),
            ("dwa.sim_step", self.sim_step),
            ("dwa.heading_time", self.heading_time),
            ("dwa.clearance_cap", self.clearance_cap),
        ] {
            if !pos(v) {
                return bad(field, format!("must be > 0, got {v}"));
            }
        }
        for (field, v) in [
            ("dwa.collision_distance", self.collision_distance),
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

/// A DWA controller.
#[derive(Debug, Clone)]
pub struct Dwa {
    config: DwaConfig,
}

impl Dwa {
    /// Builds a controller; fails on an invalid config.
    pub fn new(config: DwaConfig) -> Result<Dwa> {
        config.validate()?;
        Ok(Dwa { config })
    }

    /// The configuration.
    pub fn config(&self) -> &DwaConfig {
        &self.config
    }

    /// The dynamic window `((v_lo, v_hi), (w_lo, w_hi))` around the current velocity.
    pub fn window(&self, velocity: Action) -> ((f32, f32), (f32, f32)) {
        let c = &self.config;
        let v0 = velocity.v.clamp(c.min_v, c.max_v);
        let w0 = velocity.w.clamp(-c.max_w, c.max_w);
        let v = ((v0 - c.acc_v * c.dt).max(c.min_v), (v0 + c.acc_v * c.dt).min(c.max_v));
        let w = ((w0 - c.acc_w * c.dt).max(-c.max_w), (w0 + c.acc_w * c.dt).min(c.max_w));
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
        let heading_step = ((c.heading_time / h).round() as usize).clamp(1, steps);
        let d_now = target.distance(pose.position());
        let reach = c.max_v * c.horizon;
        let reject_below = c.collision_distance + c.safety_margin;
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
                let clear = ((min_clear - c.collision_distance).min(c.clearance_cap) / c.clearance_cap).max(0.0);
                let speed = v / c.max_v;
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

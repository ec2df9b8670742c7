//! Observations that carry motion (options of the observation, not new envs).
//!
//! The paper's observation is one scan, the goal's distance and bearing, and the previous action
//! ([`crate::Observation`]). A static wall and a box about to cross the robot's path look the same
//! in one scan, so a policy cannot tell that the 1.3 m/s obstacle of the dynamic map is coming.
//! [`ObservationConfig`] appends, after those `beams + 4` values and in this order:
//!
//! 1. `past_scans` earlier scans, newest first, each in the robot frame as it was seen (not
//!    re-projected into the current pose; the previous actions tell the robot's own motion). At an
//!    episode's start they repeat the first scan, as if the robot had stood still.
//! 2. with `scan_difference`, `scan_t − scan_{t−1}`, zero on the first step;
//! 3. privileged, with `movers: n`, the nearest `n` moving obstacles (by centre distance),
//!    `[present, x, y, vx, vy]` each: the centre in the robot frame (m) and its velocity relative to
//!    the robot's, in the robot frame (m/s); absent slots are zero. This is the ceiling, as the
//!    oracle is for potentials: what seeing motion perfectly gives.
//!
//! The default (all off) is the paper's observation, and an env configured so computes exactly
//! what it did before these options existed.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::{Mover, Pose, Vec2};

/// Values per mover slot: present, x, y, vx, vy.
pub const MOVER_FEATURES: usize = 5;

/// The most earlier scans an observation may stack (a bound on absurd sizes, not a tuning).
pub const MAX_PAST_SCANS: usize = 64;
/// The most mover slots an observation may carry.
pub const MAX_MOVER_SLOTS: usize = 64;

/// What the observation carries beyond the paper's (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationConfig {
    /// Earlier scans appended, newest first (0: none).
    pub past_scans: usize,
    /// Append `scan_t − scan_{t−1}`.
    pub scan_difference: bool,
    /// Privileged: slots for the nearest moving obstacles' relative position and velocity (0: none).
    pub movers: usize,
}

impl ObservationConfig {
    /// The paper's observation: nothing appended.
    pub fn is_paper(&self) -> bool {
        *self == ObservationConfig::default()
    }

    /// Values appended after the paper's `beams + 4`.
    pub fn extra_len(&self, beams: usize) -> usize {
        self.past_scans * beams + if self.scan_difference { beams } else { 0 } + self.movers * MOVER_FEATURES
    }

    /// Checks the sizes.
    pub fn validate(&self) -> Result<()> {
        if self.past_scans > MAX_PAST_SCANS {
            return Err(Error::InvalidConfig {
                field: "observation.past_scans",
                reason: format!("{} > {MAX_PAST_SCANS}", self.past_scans),
            });
        }
        if self.movers > MAX_MOVER_SLOTS {
            return Err(Error::InvalidConfig { field: "observation.movers", reason: format!("{} > {MAX_MOVER_SLOTS}", self.movers) });
        }
        Ok(())
    }

    /// A short name of the layout, for logs and checkpoints: `paper`, or e.g. `past_scans 3 +
    /// scan_difference + movers 1`.
    pub fn describe(&self) -> String {
        if self.is_paper() {
            return "paper".into();
        }
        let mut parts = vec![];
        if self.past_scans > 0 {
            parts.push(format!("past_scans {}", self.past_scans));
        }
        if self.scan_difference {
            parts.push("scan_difference".into());
        }
        if self.movers > 0 {
            parts.push(format!("movers {}", self.movers));
        }
        parts.join(" + ")
    }
}

/// An env's memory of its episode for the motion options: the earlier scans.
#[derive(Debug, Clone, Default)]
pub(crate) struct MotionMemory {
    /// The last `max(past_scans, scan_difference as usize)` scans before the current one, a ring
    /// whose newest is at `newest`.
    ring: Vec<f32>,
    newest: usize,
    slots: usize,
    beams: usize,
}

impl MotionMemory {
    pub(crate) fn new(config: &ObservationConfig, beams: usize) -> Self {
        let slots = config.past_scans.max(usize::from(config.scan_difference));
        Self { ring: vec![0.0; slots * beams], newest: 0, slots, beams }
    }

    /// An episode begins with `scan`: every earlier scan is taken to be it.
    pub(crate) fn reset(&mut self, scan: &[f32]) {
        for slot in self.ring.chunks_exact_mut(self.beams.max(1)) {
            slot.copy_from_slice(scan);
        }
        self.newest = 0;
    }

    /// `previous` (the scan before the one about to be taken) becomes the newest earlier scan.
    pub(crate) fn push(&mut self, previous: &[f32]) {
        if self.slots == 0 {
            return;
        }
        self.newest = (self.newest + self.slots - 1) % self.slots;
        let b = self.beams;
        self.ring[self.newest * b..(self.newest + 1) * b].copy_from_slice(previous);
    }

    /// The `k`-th earlier scan (0: the one before the current).
    fn past(&self, k: usize) -> &[f32] {
        let slot = (self.newest + k) % self.slots;
        &self.ring[slot * self.beams..(slot + 1) * self.beams]
    }

    /// Appends the earlier scans and the scan difference (the [module docs](self)' order) for the
    /// current `scan`.
    pub(crate) fn write_scans(&self, config: &ObservationConfig, scan: &[f32], out: &mut Vec<f32>) {
        for k in 0..config.past_scans {
            out.extend_from_slice(self.past(k));
        }
        if config.scan_difference {
            out.extend(scan.iter().zip(self.past(0)).map(|(now, before)| now - before));
        }
    }
}

/// The nearest `slots` movers' `[present, x, y, vx, vy]` in the robot frame at `pose`, moving at
/// `speed` (m/s, its actual linear velocity), with the movers at `clock`.
pub(crate) fn write_movers(slots: usize, pose: Pose, speed: f32, movers: &[Mover], clock: f32, out: &mut Vec<f32>) {
    let here = pose.position();
    let (sin, cos) = pose.theta.sin_cos();
    let robot_velocity = Vec2::new(speed * cos, speed * sin);
    let mut seen: Vec<(f32, Vec2, Vec2)> = movers
        .iter()
        .map(|m| {
            let offset = m.position_at(clock) - here;
            (offset.length(), offset, m.velocity_at(clock) - robot_velocity)
        })
        .collect();
    // nearest first; ties keep the map's order (a stable sort)
    seen.sort_by(|a, b| a.0.total_cmp(&b.0));
    for k in 0..slots {
        match seen.get(k) {
            Some(&(_, offset, relative)) => {
                let (p, v) = (offset.rotated(-pose.theta), relative.rotated(-pose.theta));
                out.extend([1.0, p.x, p.y, v.x, v.y]);
            }
            None => out.extend([0.0; MOVER_FEATURES]),
        }
    }
}

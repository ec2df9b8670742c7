//! Random tasks: the one rejection sampler of start/goal pairs, used by the env's resets on maps
//! with a [`TaskSpec::Random`](crate::map::TaskSpec::Random) task and by dataset collection
//! (through `Env::sample_task_for_any_phase`). It knows maps and geometry, not the env.
//!
//! # Draw order
//!
//! Reproducibility depends on it, so it is fixed: each attempt draws a point `p` as
//! `x = rng.random_range(lo.x..hi.x)` then `y = rng.random_range(lo.y..hi.y)` over the map's
//! bounds, and rejects it when its clearance is below [`TaskSampler::clearance`] (or NaN). The
//! first accepted point is the start; every later accepted point at least
//! [`TaskSampler::min_distance`] from the start is the goal, and then one more draw,
//! `rng.random_range(−π..π)`, is the start heading. Nothing else is drawn, and an accepted point
//! too near the start is simply skipped. After [`TaskSampler::attempts`] points without a goal
//! the sampler gives up.

use rand::Rng;

use crate::error::{Error, Result};
use crate::geometry::{Mover, Pose, StaticGeometry, Vec2};
use crate::map::Map;

/// A rejection sampler of random tasks: a start at least `min_distance` from the goal, both with
/// `clearance` from every obstacle, tried at most `attempts` times (see the module doc for the
/// order of the random draws).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSampler {
    /// Smallest start–goal distance (m).
    pub min_distance: f32,
    /// Smallest clearance of the start and the goal (m).
    pub clearance: f32,
    /// How many points are drawn before giving up; over-constrained maps fail, never hang.
    pub attempts: usize,
}

impl TaskSampler {
    /// The attempts bound of the env's resets.
    pub const ENV_ATTEMPTS: usize = 100_000;

    /// A sampler with the env's attempts bound, [`TaskSampler::ENV_ATTEMPTS`].
    pub fn new(min_distance: f32, clearance: f32) -> TaskSampler {
        TaskSampler { min_distance, clearance, attempts: TaskSampler::ENV_ATTEMPTS }
    }

    /// Builder: the attempts bound.
    pub fn with_attempts(mut self, attempts: usize) -> TaskSampler {
        self.attempts = attempts;
        self
    }

    /// Samples a task in the box `bounds = (lo, hi)` with `rng`; `clearance_at(p)` is the
    /// clearance of a point (negative inside obstacles). `None` when `attempts` points gave no
    /// task.
    pub fn sample(&self, bounds: (Vec2, Vec2), rng: &mut impl Rng, mut clearance_at: impl FnMut(Vec2) -> f32) -> Option<(Pose, Vec2)> {
        let (lo, hi) = bounds;
        let mut start = None;
        for _ in 0..self.attempts {
            let p = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
            // `>=` rather than `<`: a NaN clearance rejects the point.
            let free = clearance_at(p) >= self.clearance;
            if !free {
                continue;
            }
            match start {
                None => start = Some(p),
                Some(s) if s.distance(p) >= self.min_distance => {
                    let heading = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
                    return Some((Pose::new(s.x, s.y, heading), p));
                }
                Some(_) => {}
            }
        }
        None
    }

    /// Samples a task on `map` (compiled as `geometry`, with its `movers`) *before the episode's
    /// obstacle phase is known*: clearance
    /// from the static geometry and from each moving obstacle's whole swept path, so the task is
    /// free whatever the phase. This is what dataset collection uses, with its own generator
    /// (`ChaCha8Rng::seed_from_u64(seed)`) and 10,000 attempts. Fails with
    /// [`Error::TaskSampling`] naming the map when no task was found.
    pub fn sample_for_any_phase(&self, map: &Map, geometry: &StaticGeometry, movers: &[Mover], rng: &mut impl Rng) -> Result<(Pose, Vec2)> {
        let clearance_at = |p: Vec2| {
            // Static geometry first: a point it rejects needs no mover distances.
            let d = geometry.clearance(p);
            let statically_free = d >= self.clearance;
            if !statically_free {
                return d;
            }
            movers.iter().fold(d, |d, m| d.min(m.distance_to_swept_path(p)))
        };
        self.sample(map.bounds(), rng, clearance_at).ok_or_else(|| self.failure(map.name()))
    }

    /// The error of a sampler that found no task on map `map`.
    pub fn failure(&self, map: &str) -> Error {
        Error::TaskSampling { map: map.to_string(), attempts: self.attempts, min_distance: self.min_distance, clearance: self.clearance }
    }
}

//! The 2-D laser scanner and its angular-sweep kernel.
//!
//! Beam `i` of `n` points at `−fov/2 + i·fov/(n−1)` in the robot frame (beam 0 on the right,
//! the last on the left; one beam straight ahead when `n` is odd). Ranges are measured from the
//! robot's centre and clamped to `[range_min, range_max]`; a beam that hits nothing reads
//! `range_max`.
//!
//! The kernel visits each visible segment and disc once, works out the (few) beams whose
//! direction falls inside its angular span, and intersects only those: far fewer ray/edge tests
//! than casting every ray against every edge or through a BVH. `tests/support/reference.rs` holds
//! the rapier `cast_ray` scan it is tested against.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::{fast_atan2, Pose, Primitives, Vec2};

/// Per-map laser overrides; absent fields keep [`LaserConfig`]'s defaults.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaserOverrides {
    /// Number of beams.
    pub beams: Option<usize>,
    /// Field of view in degrees.
    pub fov_deg: Option<f32>,
    /// Minimum range (m).
    pub range_min: Option<f32>,
    /// Maximum range (m).
    pub range_max: Option<f32>,
    /// Standard deviation of Gaussian range noise (m).
    pub noise_std: Option<f32>,
}

/// Laser parameters. Defaults are the paper's: 270° field, 0.1–10 m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaserConfig {
    /// Number of beams (1 to [`MAX_BEAMS`]). 90 beams = one every ≈ 3°.
    pub beams: usize,
    /// Field of view in degrees, centred forward (0 < fov ≤ 360).
    pub fov_deg: f32,
    /// Minimum range (m).
    pub range_min: f32,
    /// Maximum range (m); beams that hit nothing read this.
    pub range_max: f32,
    /// Standard deviation of Gaussian range noise (m); 0 = noiseless.
    pub noise_std: f32,
}

/// The most beams a laser may have (real scanners have a few thousand); more would only be a
/// typo, and the per-beam buffers of an absurd count cannot be allocated.
pub const MAX_BEAMS: usize = 100_000;

impl Default for LaserConfig {
    fn default() -> Self {
        LaserConfig { beams: 90, fov_deg: 270.0, range_min: 0.1, range_max: 10.0, noise_std: 0.0 }
    }
}

impl LaserConfig {
    /// Applies a map's overrides.
    pub fn with_overrides(mut self, o: Option<&LaserOverrides>) -> LaserConfig {
        if let Some(o) = o {
            self.beams = o.beams.unwrap_or(self.beams);
            self.fov_deg = o.fov_deg.unwrap_or(self.fov_deg);
            self.range_min = o.range_min.unwrap_or(self.range_min);
            self.range_max = o.range_max.unwrap_or(self.range_max);
            self.noise_std = o.noise_std.unwrap_or(self.noise_std);
        }
        self
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        if self.beams == 0 {
            return bad("laser.beams", "must be at least 1".into());
        }
        if self.beams > MAX_BEAMS {
            return bad("laser.beams", format!("{} exceeds the limit of {MAX_BEAMS}", self.beams));
        }
        if !(self.fov_deg.is_finite() && self.fov_deg > 0.0 && self.fov_deg <= 360.0) {
            return bad("laser.fov_deg", format!("must be in (0, 360], got {}", self.fov_deg));
        }
        if !(self.range_min.is_finite() && self.range_min > 0.0) {
            return bad("laser.range_min", format!("must be > 0, got {}", self.range_min));
        }
        if !(self.range_max.is_finite() && self.range_max > self.range_min) {
            return bad("laser.range_max", format!("must be > range_min, got {}", self.range_max));
        }
        if !(self.noise_std.is_finite() && self.noise_std >= 0.0) {
            return bad("laser.noise_std", format!("must be ≥ 0, got {}", self.noise_std));
        }
        Ok(())
    }

    /// Beam angles in the robot frame (radians).
    pub fn beam_angles(&self) -> Vec<f32> {
        let fov = self.fov_deg.to_radians();
        if self.beams == 1 {
            return vec![0.0];
        }
        // A full circle would put the first and last beam on the same direction.
        let span = if self.fov_deg >= 360.0 { fov * (self.beams - 1) as f32 / self.beams as f32 } else { fov };
        (0..self.beams).map(|i| -span / 2.0 + span * i as f32 / (self.beams - 1) as f32).collect()
    }
}

/// A laser ready to scan: beam directions precomputed.
#[derive(Debug, Clone)]
pub struct Laser {
    config: LaserConfig,
    /// Robot-frame angle of beam 0.
    first: f32,
    /// Angle between beams (0 with one beam).
    step: f32,
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// Scratch: world-frame beam directions of the current scan. The per-beam intersection runs
    /// in f64: at grazing incidence an f32 solve loses 1e-4 m at 5 m, for no measurable speed-up.
    dir_x: Vec<f64>,
    dir_y: Vec<f64>,
}

/// Angular slack (rad) added to each primitive's span so that the approximate atan2 never
/// drops a beam; the exact intersection test rejects the extra candidates.
const SPAN_SLACK: f32 = 1e-3;

impl Laser {
    /// Builds a laser; fails on an invalid config.
    pub fn new(config: LaserConfig) -> Result<Laser> {
        config.validate()?;
        let angles = config.beam_angles();
        let first = angles[0];
        let step = if angles.len() > 1 { angles[1] - angles[0] } else { 0.0 };
        let cos = angles.iter().map(|&a| (a as f64).cos()).collect();
        let sin = angles.iter().map(|&a| (a as f64).sin()).collect();
        let n = config.beams;
        Ok(Laser { config, first, step, cos, sin, dir_x: vec![0.0; n], dir_y: vec![0.0; n] })
    }

    /// The configuration.
    pub fn config(&self) -> &LaserConfig {
        &self.config
    }

    /// Number of beams.
    pub fn beams(&self) -> usize {
        self.config.beams
    }

    /// Beam angles in the robot frame.
    pub fn angles(&self) -> Vec<f32> {
        self.config.beam_angles()
    }

    /// Noiseless scan from `pose` over several primitive sets (e.g. static + moving) into `out`.
    pub fn scan(&mut self, pose: Pose, sets: &[&Primitives], out: &mut [f32]) {
        let n = self.config.beams;
        assert_eq!(out.len(), n, "scan buffer must have one slot per beam");
        let (s, c) = (pose.theta as f64).sin_cos();
        for i in 0..n {
            let (ci, si) = (self.cos[i], self.sin[i]);
            self.dir_x[i] = ci * c - si * s;
            self.dir_y[i] = si * c + ci * s;
        }
        // Unclamped squared-free distances; start at "no hit".
        let far = self.config.range_max;
        out.iter_mut().for_each(|r| *r = far);
        let p = pose.position();
        for set in sets {
            self.sweep_segments(p, pose.theta, set, out);
            self.sweep_circles(p, pose.theta, set, out);
        }
        let lo = self.config.range_min;
        out.iter_mut().for_each(|r| *r = r.clamp(lo, far));
    }

    /// Calls `f(i)` for every beam whose robot-frame angle lies in `[lo, lo + span]` (mod 2π).
    #[inline]
    fn for_beams_in(&self, lo: f32, span: f32, mut f: impl FnMut(usize)) {
        use std::f32::consts::{PI, TAU};
        let n = self.config.beams;
        if n == 1 {
            let mut d = -lo;
            if d < 0.0 {
                d += TAU;
            }
            if d <= span {
                f(0);
            }
            return;
        }
        let last = self.first + self.step * (n - 1) as f32;
        let mut visit = |a: f32, b: f32| {
            // Beams with angle in [a, b] ∩ [first, last].
            if b < self.first || a > last {
                return;
            }
            let i0 = ((a - self.first) / self.step).ceil().max(0.0) as usize;
            let i1 = (((b - self.first) / self.step).floor() as isize).min(n as isize - 1);
            if i1 < 0 {
                return;
            }
            for i in i0..=(i1 as usize) {
                f(i);
            }
        };
        let hi = lo + span;
        if hi <= PI {
            visit(lo, hi);
        } else {
            visit(lo, PI);
            visit(-PI, hi - TAU);
        }
    }

    fn sweep_segments(&self, p: Vec2, theta: f32, set: &Primitives, out: &mut [f32]) {
        let seg = &set.segments;
        let (px, py) = (p.x as f64, p.y as f64);
        for k in 0..seg.len() {
            let (ax, ay) = (seg.ax[k] - p.x, seg.ay[k] - p.y);
            let (bx, by) = (seg.bx[k] - p.x, seg.by[k] - p.y);
            // Back-face cull: the segment is visible only when p is on its right.
            let side = (bx - ax) * (-ay) - (by - ay) * (-ax);
            if side >= 0.0 {
                continue;
            }
            // Seen from p, a visible segment runs clockwise from a to b: its span is [angle(b), angle(a)].
            let ang_a = fast_atan2(ay, ax) - theta;
            let ang_b = fast_atan2(by, bx) - theta;
            let lo = crate::geometry::wrap_angle(ang_b - SPAN_SLACK);
            let span = (ang_a - ang_b).rem_euclid(std::f32::consts::TAU) + 2.0 * SPAN_SLACK;
            let (ax, ay) = (seg.ax[k] as f64 - px, seg.ay[k] as f64 - py);
            let (ex, ey) = (seg.bx[k] as f64 - seg.ax[k] as f64, seg.by[k] as f64 - seg.ay[k] as f64);
            self.for_beams_in(lo, span, |i| {
                let (dx, dy) = (self.dir_x[i], self.dir_y[i]);
                // Solve p + t·d = a + u·e (coordinates relative to p).
                let denom = dx * ey - dy * ex;
                if denom.abs() < 1e-15 {
                    return;
                }
                let t = (ax * ey - ay * ex) / denom;
                let u = (ax * dy - ay * dx) / denom;
                if t > 0.0 && (-1e-9..=1.0 + 1e-9).contains(&u) && (t as f32) < out[i] {
                    out[i] = t as f32;
                }
            });
        }
    }

    fn sweep_circles(&self, p: Vec2, theta: f32, set: &Primitives, out: &mut [f32]) {
        let cir = &set.circles;
        for k in 0..cir.len() {
            let (cx, cy) = (cir.cx[k] as f64 - p.x as f64, cir.cy[k] as f64 - p.y as f64);
            let r = cir.r[k] as f64;
            let d2 = cx * cx + cy * cy;
            let r2 = r * r;
            if d2 <= r2 {
                continue; // inside the disc: it is a collision, not a reading
            }
            let half = (r / d2.sqrt()).asin() as f32;
            let centre = fast_atan2(cy as f32, cx as f32) - theta;
            let lo = crate::geometry::wrap_angle(centre - half - SPAN_SLACK);
            self.for_beams_in(lo, 2.0 * (half + SPAN_SLACK), |i| {
                let b = cx * self.dir_x[i] + cy * self.dir_y[i];
                let disc = b * b - (d2 - r2);
                if disc < 0.0 {
                    return;
                }
                let t = b - disc.sqrt();
                if t > 0.0 && (t as f32) < out[i] {
                    out[i] = t as f32;
                }
            });
        }
    }

    /// Brute force: every beam against every primitive. Slow; for tests and benchmarks.
    pub fn scan_brute_force(&self, pose: Pose, sets: &[&Primitives], out: &mut [f32]) {
        let angles = self.angles();
        for (i, a) in angles.iter().enumerate() {
            let (dy, dx) = (pose.theta + a).sin_cos();
            let mut best = self.config.range_max;
            for set in sets {
                for k in 0..set.segments.len() {
                    let (a0, b0) = set.segments.get(k);
                    let (ax, ay) = (a0.x - pose.x, a0.y - pose.y);
                    let (ex, ey) = (b0.x - a0.x, b0.y - a0.y);
                    let denom = dx * ey - dy * ex;
                    if denom.abs() < 1e-12 {
                        continue;
                    }
                    let t = (ax * ey - ay * ex) / denom;
                    let u = (ax * dy - ay * dx) / denom;
                    if t > 0.0 && (0.0..=1.0).contains(&u) {
                        best = best.min(t);
                    }
                }
                for k in 0..set.circles.len() {
                    let (cx, cy) = (set.circles.cx[k] - pose.x, set.circles.cy[k] - pose.y);
                    let r = set.circles.r[k];
                    let b = cx * dx + cy * dy;
                    let disc = b * b - (cx * cx + cy * cy - r * r);
                    if disc >= 0.0 && b - disc.sqrt() > 0.0 {
                        best = best.min(b - disc.sqrt());
                    }
                }
            }
            out[i] = best.clamp(self.config.range_min, self.config.range_max);
        }
    }
}

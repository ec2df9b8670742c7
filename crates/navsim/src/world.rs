//! The world profile: what makes the simulated world as untidy as a Gazebo one.
//!
//! A [`WorldConfig`] has one sub-config per source of randomness or lag, each off by default:
//!
//! * [`LaserNoise`] — Gaussian range noise, range quantisation, dropped returns;
//! * [`Actuation`] — linear and angular acceleration limits, multiplicative velocity noise;
//! * [`StepJitter`] — a random duration of each control step;
//! * [`StartNoise`] — a random start pose around a map's fixed start (the paper's Algorithm 2,
//!   line 4, "initializes the robot position").
//!
//! [`WorldConfig::ideal`] (the default) turns everything off: no extra random draws happen and
//! episodes are bit-identical to those of a navsim without world profiles.
//! [`WorldConfig::gazebo`] is a ROS + Gazebo TurtleBot 2-class robot with a Hokuyo-class laser,
//! each number documented with its source.
//!
//! # Draw order
//!
//! Everything is drawn from the env's one generator (`ChaCha8Rng`, re-seeded by
//! `Env::reset(Some(seed))`), so the same seed gives the same episode. A source that is off draws
//! nothing. The order is fixed:
//!
//! * **reset**: the obstacle phase (maps with `random_obstacle_phase`), then the task (a random
//!   task's draws, see [`crate::task`]; or, for a fixed task with [`StartNoise`], per attempt
//!   `dx` then `dy` until a position is accepted, then heading draws until one is accepted),
//!   then the first scan's noise;
//! * **step**: the linear then the angular actuation factor, then the step duration, then the
//!   scan's noise;
//! * **scan noise**, beam by beam from beam 0: the Gaussian range draw, then the dropout draw.
//!   Quantisation draws nothing.

use rand::Rng;
use rand_distr::{Bernoulli, Distribution, Normal, Uniform};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

fn invalid(field: &'static str, reason: String) -> Error {
    Error::InvalidConfig { field, reason }
}

/// `value` is finite and ≥ 0.
fn check_non_negative(field: &'static str, value: f32) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be a finite number ≥ 0, got {value}")))
    }
}

/// `value` is > 0; `+inf` is allowed (it means "no limit").
fn check_limit(field: &'static str, value: f32) -> Result<()> {
    if value > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be > 0 (inf = no limit), got {value}")))
    }
}

/// A zero-mean Gaussian, or `None` when `std` is 0 (the source is off and draws nothing).
fn gaussian(std: f32) -> Option<Normal<f32>> {
    (std > 0.0).then(|| Normal::new(0.0, std).expect("validated: std is finite and > 0"))
}

/// The laser's noise, applied to every beam of every scan in this order: add Gaussian noise,
/// round to the quantisation step, drop the return; then clamp to `[range_min, range_max]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaserNoise {
    /// Standard deviation of the Gaussian range noise (m); 0 = off.
    pub noise_std: f32,
    /// Ranges are rounded to the nearest multiple of this (m); 0 = off.
    pub quantisation_step: f32,
    /// Probability that a beam returns nothing; a dropped beam reads `range_max`, as a ROS
    /// `LaserScan` without a return is clamped by consumers. 0 = off.
    pub dropout_probability: f32,
}

impl Default for LaserNoise {
    fn default() -> Self {
        LaserNoise { noise_std: 0.0, quantisation_step: 0.0, dropout_probability: 0.0 }
    }
}

impl LaserNoise {
    /// Checks every field; errors name it (`world.laser.noise_std`, …).
    pub fn validate(&self) -> Result<()> {
        check_non_negative("world.laser.noise_std", self.noise_std)?;
        check_non_negative("world.laser.quantisation_step", self.quantisation_step)?;
        if !(0.0..=1.0).contains(&self.dropout_probability) {
            return Err(invalid("world.laser.dropout_probability", format!("must be in [0, 1], got {}", self.dropout_probability)));
        }
        Ok(())
    }

    /// Whether any of the three is on.
    pub fn is_on(&self) -> bool {
        self.noise_std > 0.0 || self.quantisation_step > 0.0 || self.dropout_probability > 0.0
    }

    /// The noise ready to apply (distributions built once); fails on an invalid config.
    pub fn model(&self) -> Result<LaserNoiseModel> {
        self.validate()?;
        Ok(LaserNoiseModel {
            gaussian: gaussian(self.noise_std),
            quantisation_step: self.quantisation_step,
            dropout: (self.dropout_probability > 0.0)
                .then(|| Bernoulli::new(self.dropout_probability as f64).expect("validated: probability in [0, 1]")),
        })
    }
}

/// A [`LaserNoise`] ready to apply to scans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserNoiseModel {
    gaussian: Option<Normal<f32>>,
    quantisation_step: f32,
    dropout: Option<Bernoulli>,
}

impl LaserNoiseModel {
    /// Whether applying it changes nothing and draws nothing.
    pub fn is_off(&self) -> bool {
        self.gaussian.is_none() && self.quantisation_step == 0.0 && self.dropout.is_none()
    }

    /// Applies the noise to the noise-free `scan` in place, drawing from `rng` in the documented
    /// order (per beam: Gaussian, then dropout), and clamps every reading to `[range_min,
    /// range_max]`. With the same generator state it gives the env's noisy scan bit for bit.
    pub fn apply(&self, scan: &mut [f32], range_min: f32, range_max: f32, rng: &mut impl Rng) {
        if self.is_off() {
            return;
        }
        for r in scan.iter_mut() {
            if let Some(g) = &self.gaussian {
                *r += g.sample(rng);
            }
            if self.quantisation_step > 0.0 {
                *r = (*r / self.quantisation_step).round() * self.quantisation_step;
            }
            if let Some(d) = &self.dropout {
                if d.sample(rng) {
                    *r = range_max;
                }
            }
            *r = r.clamp(range_min, range_max);
        }
    }
}

/// How the robot follows the commanded `(v, w)`.
///
/// Each step the (clipped) command is multiplied by `1 + N(0, std)` per component, once per
/// step, and clipped to the robot's limits again: that is the step's target velocity. With
/// acceleration limits the velocity approaches the target at that rate, so it ramps linearly
/// and may not reach the target within the step; without them it jumps to it.
///
/// Integration: a substep at the target velocity is the exact arc, as without limits. A substep
/// in which the velocity still changes is split into 4 pieces, each moved along the arc of the
/// piece's *mean* `(v, w)`, computed exactly for the ramp (which may reach the target inside the
/// piece). The heading and the distance travelled are therefore exact at every piece's end; the
/// position differs from the true curve (a clothoid while w ramps) by at most about
/// `v·α·p³/12` per piece of length p, i.e. `v·α·h³/192` per substep of length h: 1.7e-6 m at
/// v = 0.8 m/s, α = 3.2 rad/s², h = 0.05 s (`tests/world.rs` checks it against fine
/// integration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Actuation {
    /// Largest |dv/dt| (m/s²); `inf` = no limit.
    pub linear_acceleration: f32,
    /// Largest |dw/dt| (rad/s²); `inf` = no limit.
    pub angular_acceleration: f32,
    /// Standard deviation of the multiplicative noise on v (the factor is `1 + N(0, std)`); 0 = off.
    pub linear_noise_std: f32,
    /// Standard deviation of the multiplicative noise on w; 0 = off.
    pub angular_noise_std: f32,
}

impl Default for Actuation {
    fn default() -> Self {
        Actuation { linear_acceleration: f32::INFINITY, angular_acceleration: f32::INFINITY, linear_noise_std: 0.0, angular_noise_std: 0.0 }
    }
}

impl Actuation {
    /// Checks every field; errors name it (`world.actuation.linear_acceleration`, …).
    pub fn validate(&self) -> Result<()> {
        check_limit("world.actuation.linear_acceleration", self.linear_acceleration)?;
        check_limit("world.actuation.angular_acceleration", self.angular_acceleration)?;
        check_non_negative("world.actuation.linear_noise_std", self.linear_noise_std)?;
        check_non_negative("world.actuation.angular_noise_std", self.angular_noise_std)?;
        Ok(())
    }

    /// Whether either acceleration limit is finite.
    pub fn is_limited(&self) -> bool {
        self.linear_acceleration.is_finite() || self.angular_acceleration.is_finite()
    }
}

/// The distribution of a step's duration factor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum JitterShape {
    /// `1 + U(−spread, spread)`.
    #[default]
    Uniform,
    /// `1 + N(0, spread)`, clipped to `[1 − GAUSSIAN_CLIP, 1 + GAUSSIAN_CLIP]`
    /// ([`StepJitter::GAUSSIAN_CLIP`]): always positive, and symmetric so the mean stays `dt`.
    Gaussian,
}

/// Jitter of the control step's duration: a step lasts `dt · factor`, drawn once per step. The
/// moving obstacles run on the same jittered clock, and the step is split into
/// `ceil(substeps · factor)` substeps, so a substep is never longer than without jitter and the
/// contact test stays as continuous (no tunnelling through a 5 cm wall, even at a factor near 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepJitter {
    /// Uniform or Gaussian.
    pub shape: JitterShape,
    /// Half-width (uniform) or standard deviation (Gaussian) of the factor, in [0, 1); 0 = off.
    pub spread: f32,
}

impl Default for StepJitter {
    fn default() -> Self {
        StepJitter { shape: JitterShape::Uniform, spread: 0.0 }
    }
}

impl StepJitter {
    /// Gaussian factors are clipped to `1 ± GAUSSIAN_CLIP`.
    pub const GAUSSIAN_CLIP: f32 = 0.9;

    /// Checks the spread; errors name `world.step_jitter.spread`.
    pub fn validate(&self) -> Result<()> {
        if !(self.spread.is_finite() && (0.0..1.0).contains(&self.spread)) {
            return Err(invalid("world.step_jitter.spread", format!("must be in [0, 1) (a step never lasts ≤ 0 s), got {}", self.spread)));
        }
        Ok(())
    }

    /// The duration factor's sampler, `None` when off.
    pub(crate) fn sampler(&self) -> Option<JitterSampler> {
        (self.spread > 0.0).then(|| match self.shape {
            JitterShape::Uniform => JitterSampler::Uniform(Uniform::new(-self.spread, self.spread).expect("validated: 0 < spread < 1")),
            JitterShape::Gaussian => JitterSampler::Gaussian(Normal::new(0.0, self.spread).expect("validated: 0 < spread < 1")),
        })
    }
}

/// A prepared [`StepJitter`].
#[derive(Debug, Clone, Copy)]
pub(crate) enum JitterSampler {
    Uniform(Uniform<f32>),
    Gaussian(Normal<f32>),
}

impl JitterSampler {
    /// One step's duration factor (one draw).
    pub(crate) fn factor(&self, rng: &mut impl Rng) -> f32 {
        match self {
            JitterSampler::Uniform(u) => 1.0 + u.sample(rng),
            JitterSampler::Gaussian(g) => (1.0 + g.sample(rng)).clamp(1.0 - StepJitter::GAUSSIAN_CLIP, 1.0 + StepJitter::GAUSSIAN_CLIP),
        }
    }
}

/// Initialisation noise of a fixed task's start pose: the position moves by `N(0, position_std)`
/// in x and in y, the pair redrawn (at most [`StartNoise::ATTEMPTS`] times, then the map's start
/// is kept) until both offsets are within `truncation` standard deviations and the position has
/// the task's clearance from every obstacle, moving ones at the episode's phase included; the
/// heading turns by `N(0, heading_std)`, redrawn (as often) until within `truncation` standard
/// deviations. Random tasks are random already and are not perturbed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartNoise {
    /// Standard deviation of each position coordinate (m); 0 = off.
    pub position_std: f32,
    /// Standard deviation of the heading (rad); 0 = off.
    pub heading_std: f32,
    /// Offsets beyond this many standard deviations are redrawn; `inf` = no truncation.
    pub truncation: f32,
}

impl Default for StartNoise {
    fn default() -> Self {
        StartNoise { position_std: 0.0, heading_std: 0.0, truncation: f32::INFINITY }
    }
}

impl StartNoise {
    /// Positions drawn before the map's own start is kept: at a start with the task's clearance
    /// every draw within one clearance of it is accepted, so running out takes a position
    /// spread far wider than the free space around the start.
    pub const ATTEMPTS: usize = 1000;

    /// Checks both; errors name them (`world.start.position_std`, …).
    pub fn validate(&self) -> Result<()> {
        check_non_negative("world.start.position_std", self.position_std)?;
        check_non_negative("world.start.heading_std", self.heading_std)?;
        check_limit("world.start.truncation", self.truncation)
    }
}

/// The world profile of an env (see the [module docs](self)): laser noise, actuation, step
/// jitter, start noise. The default is [`WorldConfig::ideal`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Laser noise.
    pub laser: LaserNoise,
    /// How the robot follows commands.
    pub actuation: Actuation,
    /// Step-duration jitter.
    pub step_jitter: StepJitter,
    /// Start-pose initialisation noise.
    pub start: StartNoise,
}

impl WorldConfig {
    /// Everything off: today's noise-free, lag-free world, bit for bit.
    pub fn ideal() -> WorldConfig {
        WorldConfig::default()
    }

    /// A Gazebo-class world: the robot the paper's limits match (a TurtleBot 2 / Kobuki base,
    /// whose ROS velocity smoother caps v at the paper's 0.8 m/s) with a Hokuyo-class laser (the
    /// paper's 270°), as ROS + Gazebo simulate them. The paper names neither; each number below
    /// names its source, and the crate README's "World profiles" table gives them in full.
    /// Where no source gives a number the comment says so and how the value was derived.
    pub fn gazebo() -> WorldConfig {
        WorldConfig {
            laser: LaserNoise {
                // Gazebo laser <noise> stddev 0.01 m, "based on published spec for Hokuyo …
                // ±30 mm at < 10 m": ros-simulation/gazebo_ros_demos@64e9200
                // rrbot_description/urdf/rrbot.gazebo L58-66; the same 0.01 m in ROBOTIS
                // turtlebot3@4ae959e turtlebot3_description/urdf/turtlebot3_burger.gazebo.xacro
                // L122-126 and in Gazebo's sensor_noise tutorial.
                noise_std: 0.01,
                // The <range><resolution> 0.01 m every Hokuyo Gazebo model declares (rrbot.gazebo
                // L56, Gazebo's standard hokuyo model). Gazebo-classic reports it but does not
                // apply it (gazebo/sensors/RaySensor.cc); navsim applies the declared value.
                quantisation_step: 0.01,
                // Gazebo's ray sensor has no dropout model (gazebo-classic@a995d5a
                // gazebo/sensors/RaySensor.cc: noise and clamp only), so 0.
                dropout_probability: 0.0,
            },
            actuation: Actuation {
                // TurtleBot 2 velocity smoother accel_lim_v 1.0 m/s² (with speed_lim_v 0.8):
                // turtlebot/turtlebot@bd830d8 turtlebot_bringup/param/defaults/smoother.yaml
                // L6-10; its DWA params use the same (turtlebot_apps@4bbafc7
                // turtlebot_navigation/param/dwa_local_planner_params.yaml).
                linear_acceleration: 1.0,
                // The same smoother's accel_lim_w 2.0 rad/s² (smoother.yaml L10).
                angular_acceleration: 2.0,
                // No Gazebo source (gazebo_ros_diff_drive sets wheel speeds exactly). Indirect:
                // a real Kobuki-base LoCoBot's measured translation error, about 5.6 % of a move
                // (facebookresearch/habitat-sim@04edcb0
                // habitat_sim/agent/controls/pyrobot_noisy_controls.py, LoCoBot ILQR).
                linear_noise_std: 0.05,
                // Indirect, as above: the LoCoBot's rotation error, about 13 % of a 10° turn,
                // rounded down for continuous control.
                angular_noise_std: 0.10,
            },
            // No direct measurement: ±5 % of the step, the envelope of the diff-drive plugin's
            // 20–33 ms command-onset tick (gazebo_ros_diff_drive.cpp L264 at 30–50 Hz) and a
            // measured ±5 % real-time-factor spread (osrf/drcsim issue #197).
            step_jitter: StepJitter { shape: JitterShape::Uniform, spread: 0.05 },
            // No source gives noise around a fixed start; scaled from ROS AMCL's default
            // initial-pose covariance, σ_xy = 0.5 m and σ_yaw = π/12 (ros-planning/navigation
            // @c81a8b1 amcl/src/amcl_node.cpp L792-794): half its position σ, so starts stay in
            // the same corridor, its heading σ, both truncated at 2σ.
            start: StartNoise { position_std: 0.25, heading_std: std::f32::consts::PI / 12.0, truncation: 2.0 },
        }
    }

    /// A preset's config.
    pub fn preset(preset: WorldPreset) -> WorldConfig {
        match preset {
            WorldPreset::Ideal => WorldConfig::ideal(),
            WorldPreset::Gazebo => WorldConfig::gazebo(),
        }
    }

    /// Checks every sub-config; errors name the field (`world.laser.noise_std`, …).
    pub fn validate(&self) -> Result<()> {
        self.laser.validate()?;
        self.actuation.validate()?;
        self.step_jitter.validate()?;
        self.start.validate()
    }

    /// Whether this is [`WorldConfig::ideal`].
    pub fn is_ideal(&self) -> bool {
        *self == WorldConfig::ideal()
    }
}

/// The named world profiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum WorldPreset {
    /// [`WorldConfig::ideal`].
    #[default]
    Ideal,
    /// [`WorldConfig::gazebo`].
    Gazebo,
}

/// Overrides of [`LaserNoise`]; absent fields keep the preset's.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaserNoiseOverrides {
    /// As [`LaserNoise::noise_std`].
    pub noise_std: Option<f32>,
    /// As [`LaserNoise::quantisation_step`].
    pub quantisation_step: Option<f32>,
    /// As [`LaserNoise::dropout_probability`].
    pub dropout_probability: Option<f32>,
}

/// Overrides of [`Actuation`]; absent fields keep the preset's.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuationOverrides {
    /// As [`Actuation::linear_acceleration`].
    pub linear_acceleration: Option<f32>,
    /// As [`Actuation::angular_acceleration`].
    pub angular_acceleration: Option<f32>,
    /// As [`Actuation::linear_noise_std`].
    pub linear_noise_std: Option<f32>,
    /// As [`Actuation::angular_noise_std`].
    pub angular_noise_std: Option<f32>,
}

/// Overrides of [`StepJitter`]; absent fields keep the preset's.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepJitterOverrides {
    /// As [`StepJitter::shape`].
    pub shape: Option<JitterShape>,
    /// As [`StepJitter::spread`].
    pub spread: Option<f32>,
}

/// Overrides of [`StartNoise`]; absent fields keep the preset's.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartNoiseOverrides {
    /// As [`StartNoise::position_std`].
    pub position_std: Option<f32>,
    /// As [`StartNoise::heading_std`].
    pub heading_std: Option<f32>,
    /// As [`StartNoise::truncation`].
    pub truncation: Option<f32>,
}

/// The `world:` section of a map file: a preset and overrides of any of its fields.
///
/// ```ron
/// world: (preset: Gazebo, laser: (noise_std: 0.02), start: (heading_std: 0.0))
/// ```
///
/// An absent section, or `world: ()`, is [`WorldConfig::ideal`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldSection {
    /// The profile the overrides start from.
    pub preset: WorldPreset,
    /// Laser noise overrides.
    pub laser: Option<LaserNoiseOverrides>,
    /// Actuation overrides.
    pub actuation: Option<ActuationOverrides>,
    /// Step-jitter overrides.
    pub step_jitter: Option<StepJitterOverrides>,
    /// Start-noise overrides.
    pub start: Option<StartNoiseOverrides>,
}

impl WorldSection {
    /// The preset with the overrides applied (not validated: see [`WorldConfig::validate`]).
    pub fn resolve(&self) -> WorldConfig {
        let mut w = WorldConfig::preset(self.preset);
        if let Some(o) = &self.laser {
            let l = &mut w.laser;
            l.noise_std = o.noise_std.unwrap_or(l.noise_std);
            l.quantisation_step = o.quantisation_step.unwrap_or(l.quantisation_step);
            l.dropout_probability = o.dropout_probability.unwrap_or(l.dropout_probability);
        }
        if let Some(o) = &self.actuation {
            let a = &mut w.actuation;
            a.linear_acceleration = o.linear_acceleration.unwrap_or(a.linear_acceleration);
            a.angular_acceleration = o.angular_acceleration.unwrap_or(a.angular_acceleration);
            a.linear_noise_std = o.linear_noise_std.unwrap_or(a.linear_noise_std);
            a.angular_noise_std = o.angular_noise_std.unwrap_or(a.angular_noise_std);
        }
        if let Some(o) = &self.step_jitter {
            let j = &mut w.step_jitter;
            j.shape = o.shape.unwrap_or(j.shape);
            j.spread = o.spread.unwrap_or(j.spread);
        }
        if let Some(o) = &self.start {
            let s = &mut w.start;
            s.position_std = o.position_std.unwrap_or(s.position_std);
            s.heading_std = o.heading_std.unwrap_or(s.heading_std);
            s.truncation = o.truncation.unwrap_or(s.truncation);
        }
        w
    }
}

/// The prepared random sources of a validated [`WorldConfig`], as the env uses them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WorldModel {
    pub(crate) laser: LaserNoiseModel,
    pub(crate) linear_noise: Option<Normal<f32>>,
    pub(crate) angular_noise: Option<Normal<f32>>,
    pub(crate) linear_acceleration: f32,
    pub(crate) angular_acceleration: f32,
    /// Either acceleration is finite: the env then tracks the robot's velocity.
    pub(crate) accelerations_limited: bool,
    pub(crate) jitter: Option<JitterSampler>,
    pub(crate) start_position: Option<Normal<f32>>,
    pub(crate) start_heading: Option<Normal<f32>>,
    /// Largest accepted start offsets: `truncation` standard deviations (m, rad).
    pub(crate) start_position_bound: f32,
    pub(crate) start_heading_bound: f32,
}

impl WorldModel {
    /// Prepares `world`, whose laser noise is `laser` (the env folds its laser's own
    /// `noise_std` in); fails on an invalid config.
    pub(crate) fn new(world: &WorldConfig, laser: &LaserNoise) -> Result<WorldModel> {
        world.validate()?;
        let a = &world.actuation;
        Ok(WorldModel {
            laser: laser.model()?,
            linear_noise: gaussian(a.linear_noise_std),
            angular_noise: gaussian(a.angular_noise_std),
            linear_acceleration: a.linear_acceleration,
            angular_acceleration: a.angular_acceleration,
            accelerations_limited: a.is_limited(),
            jitter: world.step_jitter.sampler(),
            start_position: gaussian(world.start.position_std),
            start_heading: gaussian(world.start.heading_std),
            start_position_bound: world.start.truncation * world.start.position_std,
            start_heading_bound: world.start.truncation * world.start.heading_std,
        })
    }
}

/// One substep of a velocity approaching `target` at most at `acceleration` from `current`:
/// `(velocity at the end, mean velocity over the substep)`, both exact for the linear ramp that
/// stops at the target. With an infinite acceleration it is `(target, target)` exactly.
pub fn ramp(current: f32, target: f32, acceleration: f32, h: f32) -> (f32, f32) {
    if !acceleration.is_finite() {
        return (target, target);
    }
    let change = target - current;
    let reachable = acceleration * h;
    if change.abs() <= reachable {
        // The ramp reaches the target at tau, then holds it.
        let tau = change.abs() / acceleration;
        let mean = (tau * 0.5 * (current + target) + (h - tau) * target) / h;
        (target, mean)
    } else {
        let end = current + reachable.copysign(change);
        (end, 0.5 * (current + end))
    }
}

//! The Gymnasium-style environment: `reset(seed)` / `step(action)`.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::{wrap_angle, Mover, Pose, Primitives, StaticGeometry, Vec2};
use crate::laser::{Laser, LaserConfig};
use crate::map::{Map, TaskSpec};
use crate::observation::{MotionMemory, ObservationConfig};
pub use crate::outcome::{CollisionKind, Obstacle, Outcome};
pub use crate::robot::RobotConfig;
use crate::task::TaskSampler;
use crate::world::{ramp, LaserNoise, WorldConfig, WorldModel};

/// Arcs per substep while the velocity ramps under acceleration limits: the position error of
/// a mean-velocity arc falls with the square of its length (see [`crate::world::Actuation`]).
const RAMP_PIECES: u32 = 4;

/// Range (s) of the random obstacle phase drawn at reset on maps with `random_obstacle_phase`.
const OBSTACLE_CLOCK_RANGE: f32 = 100.0;

/// Environment configuration. [`EnvConfig::for_map`] applies a map's overrides to the defaults,
/// which are the paper's: 0.5 s steps, 200 steps, goal radius 0.5 m, collision at a laser
/// reading below 0.2 m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// Robot geometry and limits.
    pub robot: RobotConfig,
    /// Laser.
    pub laser: LaserConfig,
    /// Control period (s).
    pub dt: f32,
    /// Substeps per control period for motion and contact tests. 10 keeps the relative motion of
    /// the robot and a 1.3 m/s obstacle under 11 cm per substep, well inside the 0.35 m band in
    /// which a 0.15 m robot overlaps a 5 cm wall.
    pub substeps: u32,
    /// Step limit; reaching it truncates the episode.
    pub max_steps: u32,
    /// Arrival when the goal distance is below this (m).
    pub goal_radius: f32,
    /// Collision when the smallest laser reading is below this (m), as in the paper.
    pub collision_range: f32,
    /// The world profile: laser noise, actuation, step jitter, start noise (default: ideal).
    pub world: WorldConfig,
    /// What the observation carries beyond the paper's (default: nothing; see
    /// [`crate::observation`]). Left out of the serialised form when it is the paper's.
    #[serde(skip_serializing_if = "ObservationConfig::is_paper")]
    pub observation: ObservationConfig,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            robot: RobotConfig::default(),
            laser: LaserConfig::default(),
            dt: 0.5,
            substeps: 10,
            max_steps: 200,
            goal_radius: 0.5,
            collision_range: 0.2,
            world: WorldConfig::ideal(),
            observation: ObservationConfig::default(),
        }
    }
}

impl EnvConfig {
    /// The defaults with `map`'s robot, laser and world overrides applied (a map without a
    /// `world:` section gets [`WorldConfig::ideal`]).
    pub fn for_map(map: &Map) -> EnvConfig {
        let spec = map.spec();
        EnvConfig {
            robot: RobotConfig::default().with_overrides(spec.robot.as_ref()),
            laser: LaserConfig::default().with_overrides(spec.laser.as_ref()),
            world: spec.world.as_ref().map(|w| w.resolve()).unwrap_or_default(),
            ..EnvConfig::default()
        }
    }

    /// Builder: number of laser beams.
    pub fn with_beams(mut self, beams: usize) -> Self {
        self.laser.beams = beams;
        self
    }

    /// Builder: Gaussian laser range noise (m), as `laser.noise_std`. It replaces the world's
    /// `world.laser.noise_std` (set to 0), so the last of `with_noise` and
    /// [`with_world`](Self::with_world) wins; the draws are those of `world.laser.noise_std`.
    pub fn with_noise(mut self, std: f32) -> Self {
        self.laser.noise_std = std;
        self.world.laser.noise_std = 0.0;
        self
    }

    /// Builder: the world profile. When it has laser range noise, that replaces
    /// `laser.noise_std` (set to 0), so the last of [`with_noise`](Self::with_noise) and
    /// `with_world` wins.
    pub fn with_world(mut self, world: WorldConfig) -> Self {
        if world.laser.noise_std > 0.0 {
            self.laser.noise_std = 0.0;
        }
        self.world = world;
        self
    }

    /// The laser noise the env applies: `world.laser`, with the laser's own `laser.noise_std`
    /// (the older spelling of `world.laser.noise_std`) when the world sets none.
    pub fn laser_noise(&self) -> LaserNoise {
        let mut noise = self.world.laser.clone();
        if noise.noise_std == 0.0 {
            noise.noise_std = self.laser.noise_std;
        }
        noise
    }

    /// Builder: what the observation carries beyond the paper's (see [`crate::observation`]).
    pub fn with_observation(mut self, observation: ObservationConfig) -> Self {
        self.observation = observation;
        self
    }

    /// Length of the flat observation: the paper's `beams + 4`, then the observation options'.
    pub fn observation_len(&self) -> usize {
        Observation::flat_len(self.laser.beams) + self.observation.extra_len(self.laser.beams)
    }

    /// Builder: step limit.
    pub fn with_max_steps(mut self, steps: u32) -> Self {
        self.max_steps = steps;
        self
    }

    /// Builder: substeps per control step.
    pub fn with_substeps(mut self, substeps: u32) -> Self {
        self.substeps = substeps;
        self
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        self.laser.validate()?;
        self.world.validate()?;
        self.observation.validate()?;
        if self.laser.noise_std > 0.0 && self.world.laser.noise_std > 0.0 {
            return Err(Error::InvalidConfig {
                field: "world.laser.noise_std",
                reason: format!(
                    "{} m, but laser.noise_std is also set ({} m): set the range noise in one place",
                    self.world.laser.noise_std, self.laser.noise_std
                ),
            });
        }
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        let pos = |v: f32| v.is_finite() && v > 0.0;
        if !pos(self.robot.radius) {
            return bad("robot.radius", format!("must be > 0, got {}", self.robot.radius));
        }
        if !pos(self.robot.max_linear) {
            return bad("robot.max_linear", format!("must be > 0, got {}", self.robot.max_linear));
        }
        if !pos(self.robot.max_angular) {
            return bad("robot.max_angular", format!("must be > 0, got {}", self.robot.max_angular));
        }
        if !pos(self.dt) {
            return bad("dt", format!("must be > 0, got {}", self.dt));
        }
        if self.substeps == 0 {
            return bad("substeps", "must be at least 1".into());
        }
        if self.max_steps == 0 {
            return bad("max_steps", "must be at least 1".into());
        }
        if !pos(self.goal_radius) {
            return bad("goal_radius", format!("must be > 0, got {}", self.goal_radius));
        }
        if !(self.collision_range.is_finite() && self.collision_range >= 0.0) {
            return bad("collision_range", format!("must be ≥ 0, got {}", self.collision_range));
        }
        Ok(())
    }
}

/// A velocity command: linear `v` (m/s) and angular `w` (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Action {
    /// Linear velocity (m/s).
    pub v: f32,
    /// Angular velocity (rad/s), counter-clockwise positive.
    pub w: f32,
}

impl Action {
    /// Builds an action.
    pub const fn new(v: f32, w: f32) -> Action {
        Action { v, w }
    }
}

/// What the robot observes: the paper's state `⟨o_t, d_t⟩` plus the goal bearing and the previous
/// action (the policy input of Fig. 7).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Observation {
    /// Laser ranges (m), beam 0 on the right.
    pub scan: Vec<f32>,
    /// Euclidean distance to the goal (m).
    pub goal_distance: f32,
    /// Bearing of the goal in the robot frame (rad, (−π, π], positive = to the left).
    pub goal_bearing: f32,
    /// The action commanded in the previous step, clipped to the robot's limits (the paper's
    /// a_{t−1}); zero after reset. With a world's acceleration limits or actuation noise the
    /// robot's actual velocity differs and is not observed (it is [`StepInfo::velocity`]).
    pub prev_action: Action,
    /// What [`EnvConfig::observation`] appends (earlier scans, the scan difference, the movers),
    /// in [`crate::observation`]'s order; empty for the paper's observation.
    pub motion: Vec<f32>,
}

impl Observation {
    /// Length of the flat vector for `beams` beams: scan, distance, bearing, v, w.
    pub const fn flat_len(beams: usize) -> usize {
        beams + 4
    }

    /// Writes `[scan…, goal_distance, goal_bearing, prev_v, prev_w, motion…]` into `out` (of
    /// [`Observation::len`] values).
    pub fn write_flat(&self, out: &mut [f32]) {
        let n = self.scan.len();
        out[..n].copy_from_slice(&self.scan);
        out[n] = self.goal_distance;
        out[n + 1] = self.goal_bearing;
        out[n + 2] = self.prev_action.v;
        out[n + 3] = self.prev_action.w;
        out[n + 4..n + 4 + self.motion.len()].copy_from_slice(&self.motion);
    }

    /// Length of the flat vector: [`Observation::flat_len`] plus the motion options' values.
    pub fn len(&self) -> usize {
        Self::flat_len(self.scan.len()) + self.motion.len()
    }

    /// Whether the observation has no values at all (never, for an env's).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The flat vector (see [`Observation::write_flat`]).
    pub fn to_flat(&self) -> Vec<f32> {
        let mut v = vec![0.0; self.len()];
        self.write_flat(&mut v);
        v
    }
}

/// Diagnostics of one step. navsim computes no reward; these are what rewards are built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Goal distance before the step, d_{t−1}.
    pub prev_goal_distance: f32,
    /// Goal distance after the step, d_t.
    pub goal_distance: f32,
    /// Pose after the step.
    pub pose: Pose,
    /// Simulated time after the step (s).
    pub time: f32,
    /// Steps taken in this episode, this one included.
    pub steps: u32,
    /// Smallest laser reading after the step.
    pub min_range: f32,
    /// Set when the outcome is Collided.
    pub collision: Option<CollisionKind>,
    /// With a collision, what it was with: for a contact, what the disc touched (a mover when it
    /// touched both); for the laser rule, whichever is nearer the robot, the map's static geometry
    /// or the nearest mover.
    pub collided_with: Option<Obstacle>,
    /// The command after clipping to the robot's limits (what the next observation's
    /// `prev_action` carries). In the ideal world the robot moves at exactly this.
    pub applied_action: Action,
    /// The robot's velocity at the end of the step: `applied_action` in the ideal world; with
    /// actuation noise or acceleration limits, what the robot actually reached.
    pub velocity: Action,
    /// This step's duration (s): `dt`, or `dt · factor` with step jitter.
    pub duration: f32,
}

/// The result of [`Env::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub observation: Observation,
    /// How the step ended.
    pub outcome: Outcome,
    /// Goal reached or collision: do not bootstrap.
    pub terminated: bool,
    /// Step limit: bootstrap from `observation`.
    pub truncated: bool,
    /// Diagnostics.
    pub info: StepInfo,
}

/// One robot in one map. Cheap to clone (the map and its compiled geometry are shared).
#[derive(Debug, Clone)]
pub struct Env {
    map: Arc<Map>,
    config: EnvConfig,
    geometry: Arc<StaticGeometry>,
    movers: Arc<Vec<Mover>>,
    laser: Laser,
    /// The world profile's prepared random sources.
    world: WorldModel,
    moving: Primitives,
    rng: ChaCha8Rng,
    pose: Pose,
    start: Pose,
    goal: Vec2,
    time: f32,
    /// Added to `time` to place the moving obstacles (random per episode when the map asks).
    clock_offset: f32,
    steps: u32,
    prev_action: Action,
    /// The robot's actual velocity (differs from `prev_action` only with actuation effects).
    velocity: Action,
    scan: Vec<f32>,
    /// The earlier scans the observation options need (empty for the paper's).
    memory: MotionMemory,
    ended: Option<Outcome>,
}

impl Env {
    /// Builds an environment; `config` usually comes from [`EnvConfig::for_map`].
    pub fn new(map: Arc<Map>, config: EnvConfig) -> Result<Env> {
        config.validate()?;
        let geometry = Arc::new(map.static_geometry());
        let movers = Arc::new(map.spec().moving_obstacles.iter().map(crate::map::MovingObstacle::mover).collect());
        let laser = Laser::new(config.laser.clone())?;
        let world = WorldModel::new(&config.world, &config.laser_noise())?;
        let beams = config.laser.beams;
        let memory = MotionMemory::new(&config.observation, beams);
        let mut env = Env {
            map,
            config,
            geometry,
            movers,
            laser,
            world,
            moving: Primitives::default(),
            rng: ChaCha8Rng::seed_from_u64(0),
            pose: Pose::default(),
            start: Pose::default(),
            goal: Vec2::default(),
            time: 0.0,
            clock_offset: 0.0,
            steps: 0,
            prev_action: Action::default(),
            velocity: Action::default(),
            scan: vec![0.0; beams],
            memory,
            ended: None,
        };
        // Until the first reset the env sits at a valid task of seed 0.
        env.reset(Some(0))?;
        Ok(env)
    }

    /// Convenience: an env on `map` with [`EnvConfig::for_map`].
    pub fn for_map(map: Map) -> Result<Env> {
        let config = EnvConfig::for_map(&map);
        Env::new(Arc::new(map), config)
    }

    /// Starts an episode. With `Some(seed)` the env's random generator (random tasks, the world
    /// profile's noise) is re-seeded; with `None` it continues, so a sequence of resets after one
    /// seed is reproducible. The order of the draws is in [`crate::world`].
    pub fn reset(&mut self, seed: Option<u64>) -> Result<Observation> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        self.clock_offset = if self.map.spec().random_obstacle_phase { self.rng.random_range(0.0..OBSTACLE_CLOCK_RANGE) } else { 0.0 };
        let (start, goal) = match self.map.task().clone() {
            TaskSpec::Fixed { start, goal, clearance } => {
                let start = Pose::new(start.x, start.y, wrap_angle(start.heading_deg.to_radians()));
                (self.perturb_start(start, clearance), Vec2::new(goal.x, goal.y))
            }
            TaskSpec::Random { min_distance, clearance } => self.sample_task(min_distance, clearance)?,
        };
        self.begin(start, goal);
        Ok(self.observation())
    }

    /// Starts an episode from an explicit start pose and goal (e.g. a planner benchmark's task).
    /// Fails when either is outside the map or nearer than the robot radius to an obstacle, or
    /// the start is nearer than the collision range (it would collide on its first step). The
    /// world's start noise does not move an explicit start.
    pub fn reset_to(&mut self, start: Pose, goal: Vec2) -> Result<Observation> {
        for (field, p) in [("start", start.position()), ("goal", goal)] {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(Error::InvalidConfig { field, reason: "not finite".into() });
            }
            let clearance = self.free_clearance(p, self.clock_offset);
            // A start nearer than the collision range would end the episode on its first step.
            let needed =
                if field == "start" { self.config.robot.radius.max(self.config.collision_range) } else { self.config.robot.radius };
            if clearance < needed {
                return Err(Error::InvalidConfig {
                    field,
                    reason: format!("({:.3}, {:.3}) has clearance {clearance:.3} m < {needed} m", p.x, p.y),
                });
            }
        }
        if !start.theta.is_finite() {
            return Err(Error::InvalidConfig { field: "start", reason: "heading not finite".into() });
        }
        self.begin(start, goal);
        Ok(self.observation())
    }

    fn begin(&mut self, start: Pose, goal: Vec2) {
        self.start = start;
        self.pose = start;
        self.goal = goal;
        self.time = 0.0;
        self.steps = 0;
        self.prev_action = Action::default();
        self.velocity = Action::default();
        self.ended = None;
        self.update_scan();
        self.memory.reset(&self.scan);
    }

    /// Signed clearance of a point from static and moving obstacles at time `t`.
    fn free_clearance(&self, p: Vec2, t: f32) -> f32 {
        let mut d = self.geometry.clearance(p);
        for m in self.movers.iter() {
            d = d.min(m.distance_at(p, t));
        }
        d
    }

    /// The world's start noise around a fixed task's start (see [`crate::world::StartNoise`]):
    /// `dx`, `dy` per attempt until the position has `clearance`, then the heading. Draws
    /// nothing when the start noise is off.
    fn perturb_start(&mut self, nominal: Pose, clearance: f32) -> Pose {
        let mut start = nominal;
        let attempts = crate::world::StartNoise::ATTEMPTS;
        if let Some(position) = self.world.start_position {
            let bound = self.world.start_position_bound;
            for _ in 0..attempts {
                let (dx, dy) = (position.sample(&mut self.rng), position.sample(&mut self.rng));
                if dx.abs() > bound || dy.abs() > bound {
                    continue;
                }
                let p = Vec2::new(nominal.x + dx, nominal.y + dy);
                // `>=`: a NaN clearance rejects the point.
                if self.free_clearance(p, self.clock_offset) >= clearance {
                    start = Pose::new(p.x, p.y, nominal.theta);
                    break;
                }
            }
        }
        if let Some(heading) = self.world.start_heading {
            let bound = self.world.start_heading_bound;
            if let Some(offset) = (0..attempts).map(|_| heading.sample(&mut self.rng)).find(|d| d.abs() <= bound) {
                start.theta = wrap_angle(nominal.theta + offset);
            }
        }
        start
    }

    /// A random task at the episode's obstacle phase (see [`crate::task`] for the draw order).
    fn sample_task(&mut self, min_distance: f32, clearance: f32) -> Result<(Pose, Vec2)> {
        let sampler = TaskSampler::new(min_distance, clearance);
        let (geometry, movers, t) = (&self.geometry, &self.movers, self.clock_offset);
        let clearance_at = |p: Vec2| movers.iter().fold(geometry.clearance(p), |d, m| d.min(m.distance_at(p, t)));
        sampler.sample(self.map.bounds(), &mut self.rng, clearance_at).ok_or_else(|| sampler.failure(self.map.name()))
    }

    fn update_scan(&mut self) {
        self.moving.clear();
        for m in self.movers.iter() {
            m.push_primitives(self.time + self.clock_offset, &mut self.moving);
        }
        self.laser.scan(self.pose, &[&self.geometry.primitives, &self.moving], &mut self.scan);
        let (lo, hi) = (self.config.laser.range_min, self.config.laser.range_max);
        self.world.laser.apply(&mut self.scan, lo, hi, &mut self.rng);
    }

    /// Applies `action` for one control period. Out-of-range commands are clipped to the robot's
    /// limits (the clipped one is reported in `info.applied_action`); NaN or infinite ones are
    /// an error, as is stepping an episode that has ended. The world profile's actuation and step
    /// jitter act here (see [`crate::world`]).
    pub fn step(&mut self, action: Action) -> Result<Step> {
        if !action.v.is_finite() {
            return Err(Error::InvalidAction { field: "v", value: action.v });
        }
        if !action.w.is_finite() {
            return Err(Error::InvalidAction { field: "w", value: action.w });
        }
        if let Some(outcome) = self.ended {
            return Err(Error::EpisodeOver { outcome });
        }
        let robot = &self.config.robot;
        let clip = |a: Action| Action::new(a.v.clamp(0.0, robot.max_linear), a.w.clamp(-robot.max_angular, robot.max_angular));
        let applied = clip(action);
        let prev_goal_distance = self.pose.position().distance(self.goal);
        let radius = robot.radius;

        // The world's draws, in the documented order: v factor, w factor, duration factor.
        let mut target = applied;
        if let Some(noise) = self.world.linear_noise {
            target.v *= 1.0 + noise.sample(&mut self.rng);
        }
        if let Some(noise) = self.world.angular_noise {
            target.w *= 1.0 + noise.sample(&mut self.rng);
        }
        let target = clip(target);
        let start_time = self.time;
        let (duration, substeps, h) = match self.world.jitter {
            None => (self.config.dt, self.config.substeps, self.config.dt / self.config.substeps as f32),
            Some(jitter) => {
                let duration = self.config.dt * jitter.factor(&mut self.rng);
                // Substeps no longer than without jitter keep the contact test as continuous.
                let substeps = ((self.config.substeps as f32 * duration / self.config.dt).ceil() as u32).max(1);
                (duration, substeps, duration / substeps as f32)
            }
        };
        let limited = self.world.accelerations_limited;

        // Static contact is possible this step only if the robot can travel its clearance. With
        // acceleration limits the speed ramps monotonically between the current and the target.
        let top_speed = if limited { target.v.max(self.velocity.v) } else { target.v };
        let travel = top_speed * duration;
        let check_static = self.geometry.distance(self.pose.position()) - radius <= travel + 1e-4;

        let mut collision = None;
        let mut collided_with = None;
        for _ in 0..substeps {
            if limited && self.velocity != target {
                self.pose = self.ramp_substep(target, h);
            } else {
                self.pose = integrate_unicycle(self.pose, target, h);
            }
            self.time += h;
            let p = self.pose.position();
            let hit_static = check_static && self.geometry.distance(p) < radius;
            let clock = self.time + self.clock_offset;
            let hit_moving = self.movers.iter().any(|m| m.distance_at(p, clock) < radius);
            if hit_static || hit_moving {
                collision = Some(crate::CollisionKind::Contact);
                collided_with = Some(if hit_moving { Obstacle::Mover } else { Obstacle::Static });
                break;
            }
        }
        // Keep the clock on the control grid (or the jittered step's end) even when a contact
        // stopped the substeps early.
        self.steps += 1;
        self.time = if self.world.jitter.is_some() { start_time + duration } else { self.steps as f32 * self.config.dt };
        if !limited {
            self.velocity = target;
        }
        self.prev_action = applied;
        self.memory.push(&self.scan);
        self.update_scan();

        let min_range = self.scan.iter().copied().fold(f32::INFINITY, f32::min);
        if collision.is_none() && min_range < self.config.collision_range {
            collision = Some(crate::CollisionKind::Laser);
            let p = self.pose.position();
            let clock = self.obstacle_clock();
            let mover = self.movers.iter().map(|m| m.distance_at(p, clock)).fold(f32::INFINITY, f32::min);
            collided_with = Some(if mover < self.geometry.distance(p) { Obstacle::Mover } else { Obstacle::Static });
        }
        let goal_distance = self.pose.position().distance(self.goal);
        let outcome = if collision.is_some() {
            Outcome::Collided
        } else if goal_distance < self.config.goal_radius {
            Outcome::Arrived
        } else if self.steps >= self.config.max_steps {
            Outcome::TimedOut
        } else {
            Outcome::Running
        };
        if outcome.is_done() {
            self.ended = Some(outcome);
        }
        Ok(Step {
            observation: self.observation(),
            outcome,
            terminated: outcome.is_terminal(),
            truncated: outcome == Outcome::TimedOut,
            info: StepInfo {
                prev_goal_distance,
                goal_distance,
                pose: self.pose,
                time: self.time,
                steps: self.steps,
                min_range,
                collision,
                collided_with,
                applied_action: applied,
                velocity: self.velocity,
                duration,
            },
        })
    }

    /// One substep of length `h` while the velocity is still ramping toward `target`:
    /// [`RAMP_PIECES`] arcs, each at its exact mean `(v, w)` (see [`crate::world::Actuation`]).
    /// Updates the velocity; returns the pose.
    fn ramp_substep(&mut self, target: Action, h: f32) -> Pose {
        let piece = h / RAMP_PIECES as f32;
        let mut pose = self.pose;
        for _ in 0..RAMP_PIECES {
            let (v, mean_v) = ramp(self.velocity.v, target.v, self.world.linear_acceleration, piece);
            let (w, mean_w) = ramp(self.velocity.w, target.w, self.world.angular_acceleration, piece);
            self.velocity = Action::new(v, w);
            pose = integrate_unicycle(pose, Action::new(mean_v, mean_w), piece);
        }
        pose
    }

    /// The current observation.
    pub fn observation(&self) -> Observation {
        let mut out =
            Observation { scan: Vec::new(), goal_distance: 0.0, goal_bearing: 0.0, prev_action: self.prev_action, motion: Vec::new() };
        self.fill_observation(&mut out);
        out
    }

    /// Writes the current observation into `out`, reusing its scan allocation.
    pub fn fill_observation(&self, out: &mut Observation) {
        out.scan.clear();
        out.scan.extend_from_slice(&self.scan);
        let to_goal = self.goal - self.pose.position();
        out.goal_distance = to_goal.length();
        out.goal_bearing = wrap_angle(to_goal.y.atan2(to_goal.x) - self.pose.theta);
        out.prev_action = self.prev_action;
        out.motion.clear();
        self.write_motion(&mut out.motion);
    }

    /// Appends the observation options' values for the current state (nothing for the paper's).
    fn write_motion(&self, out: &mut Vec<f32>) {
        let config = &self.config.observation;
        self.memory.write_scans(config, &self.scan, out);
        if config.movers > 0 {
            crate::observation::write_movers(config.movers, self.pose, self.velocity.v, &self.movers, self.obstacle_clock(), out);
        }
    }

    /// Writes the current observation as a flat vector (see [`Observation::write_flat`]).
    pub fn write_flat_observation(&self, out: &mut [f32]) {
        let n = self.scan.len();
        out[..n].copy_from_slice(&self.scan);
        let to_goal = self.goal - self.pose.position();
        out[n] = to_goal.length();
        out[n + 1] = wrap_angle(to_goal.y.atan2(to_goal.x) - self.pose.theta);
        out[n + 2] = self.prev_action.v;
        out[n + 3] = self.prev_action.w;
        if !self.config.observation.is_paper() {
            let mut motion = Vec::with_capacity(self.config.observation.extra_len(n));
            self.write_motion(&mut motion);
            out[n + 4..n + 4 + motion.len()].copy_from_slice(&motion);
        }
    }

    /// The map.
    pub fn map(&self) -> &Arc<Map> {
        &self.map
    }
    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }
    /// The laser.
    pub fn laser(&self) -> &Laser {
        &self.laser
    }
    /// The compiled static geometry.
    pub fn geometry(&self) -> &StaticGeometry {
        &self.geometry
    }
    /// The moving obstacles.
    pub fn movers(&self) -> &[Mover] {
        &self.movers
    }

    /// [`TaskSampler::sample_for_any_phase`] on this env's map: a task free of the static
    /// obstacles and of each moving obstacle's whole path, whatever the episode's phase.
    pub fn sample_task_for_any_phase(&self, sampler: &TaskSampler, rng: &mut impl Rng) -> Result<(Pose, Vec2)> {
        sampler.sample_for_any_phase(&self.map, &self.geometry, &self.movers, rng)
    }
    /// Current pose.
    pub fn pose(&self) -> Pose {
        self.pose
    }
    /// This episode's start pose.
    pub fn start(&self) -> Pose {
        self.start
    }
    /// This episode's goal.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }
    /// Simulated time (s).
    pub fn time(&self) -> f32 {
        self.time
    }
    /// The clock that places the moving obstacles: `time()` plus this episode's random phase
    /// (0 unless the map sets `random_obstacle_phase`). Use it with [`Mover::position_at`] and
    /// for rendering.
    pub fn obstacle_clock(&self) -> f32 {
        self.time + self.clock_offset
    }
    /// The robot's actual velocity (see [`StepInfo::velocity`]); zero after reset.
    pub fn velocity(&self) -> Action {
        self.velocity
    }
    /// Steps taken this episode.
    pub fn steps(&self) -> u32 {
        self.steps
    }
    /// The current (possibly noisy) scan.
    pub fn scan(&self) -> &[f32] {
        &self.scan
    }
    /// How the episode ended, if it has.
    pub fn ended(&self) -> Option<Outcome> {
        self.ended
    }
    /// Length of the flat observation vector.
    pub fn observation_len(&self) -> usize {
        self.config.observation_len()
    }
}

/// The exact unicycle motion over `dt` at constant `(v, w)`: a circular arc (a line when w = 0).
pub fn integrate_unicycle(pose: Pose, a: Action, dt: f32) -> Pose {
    let theta1 = pose.theta + a.w * dt;
    let (x, y) = if a.w.abs() < 1e-6 {
        let (s, c) = pose.theta.sin_cos();
        (pose.x + a.v * dt * c, pose.y + a.v * dt * s)
    } else {
        let r = a.v / a.w;
        (pose.x + r * (theta1.sin() - pose.theta.sin()), pose.y - r * (theta1.cos() - pose.theta.cos()))
    };
    Pose::new(x, y, wrap_angle(theta1))
}

//! The expert: A* on the inflated grid once per episode, DWA to follow it, replanning when
//! blocked or stalled. It drives navsim through the ordinary [`Env::step`].

use std::sync::Arc;

use navsim::geometry::wrap_angle;
use navsim::{Action, Env, EnvConfig, Map, Outcome, Pose, RobotConfig, Vec2};
use serde::{Deserialize, Serialize};

use crate::astar::{plan, PlanConfig};
use crate::dwa::{collision_distance, Dwa, DwaConfig};
use crate::error::{Error, Result};
use crate::grid::{GridConfig, OccupancyGrid};

/// Expert parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExpertConfig {
    /// Rasterisation of the map for A*.
    pub grid: GridConfig,
    /// A* options.
    pub plan: PlanConfig,
    /// The local controller.
    pub dwa: DwaConfig,
    /// Distance along the path from the robot's projection to the DWA's target point (m).
    pub lookahead: f32,
    /// Laser points farther than this are ignored by the DWA (m): beyond the horizon's reach.
    pub laser_reach: f32,
    /// A laser point nearer than this to a static surface is explained by the known map (m);
    /// the map's clearance field covers it, including the laser's 90° blind sector behind.
    pub static_point_tolerance: f32,
    /// Predict the known moving obstacles along the DWA horizon (the expert knows the map, moving
    /// obstacles included). Off: laser points of moving obstacles are treated as static.
    pub predict_movers: bool,
    /// Replan after this many consecutive steps without an admissible DWA command.
    pub replan_after_blocked: u32,
    /// Replan when the goal distance has not improved by `stall_progress` in this many steps.
    pub stall_steps: u32,
    /// Progress (m) that resets the stall counter.
    pub stall_progress: f32,
}

impl Default for ExpertConfig {
    fn default() -> Self {
        ExpertConfig {
            grid: GridConfig::default(),
            plan: PlanConfig::default(),
            dwa: DwaConfig::default(),
            lookahead: 1.0,
            laser_reach: 3.0,
            static_point_tolerance: 0.08,
            predict_movers: true,
            replan_after_blocked: 2,
            stall_steps: 20,
            stall_progress: 0.2,
        }
    }
}

impl ExpertConfig {
    /// Checks every field (the combination with a robot is checked by [`Expert::new`]).
    pub fn validate(&self) -> Result<()> {
        self.grid.validate()?;
        self.dwa.validate()?;
        for (field, v) in [("expert.lookahead", self.lookahead), ("expert.laser_reach", self.laser_reach)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidConfig { field, reason: format!("must be > 0, got {v}") });
            }
        }
        for (field, v) in [("expert.static_point_tolerance", self.static_point_tolerance), ("expert.stall_progress", self.stall_progress)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidConfig { field, reason: format!("must be ≥ 0, got {v}") });
            }
        }
        if self.stall_steps == 0 || self.replan_after_blocked == 0 {
            return Err(Error::InvalidConfig { field: "expert.stall_steps/replan_after_blocked", reason: "must be ≥ 1".into() });
        }
        Ok(())
    }
}

/// Something that drives a navsim robot, the [`Expert`] or the [`RandomAgent`](crate::RandomAgent):
/// navsim's one-env controller, driven by navsim's one episode driver.
pub use navsim::rollout::Agent;

/// How an episode driven by [`run_episode`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeResult {
    /// The final outcome (never `Running`).
    pub outcome: Outcome,
    /// Steps taken.
    pub steps: u32,
}

/// Drives the env's current episode to its end with `agent` (call after `env.reset…`), through
/// navsim's episode driver ([`navsim::rollout::drive_agent`], which also records the episode).
pub fn run_episode(agent: &mut impl Agent<Error = Error>, env: &mut Env) -> Result<EpisodeResult> {
    let episode = navsim::rollout::drive_agent(env, agent)?;
    Ok(EpisodeResult { outcome: episode.outcome, steps: episode.steps() as u32 })
}

/// Counters of one expert episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExpertStats {
    /// Replans after the initial plan.
    pub replans: u32,
    /// Steps with no admissible DWA command.
    pub blocked_steps: u32,
}

/// A* + DWA. Build it once per map ([`Expert::for_map`] inflates the grid once) and reuse it
/// for every episode on that map.
#[derive(Debug, Clone)]
pub struct Expert {
    config: ExpertConfig,
    /// The robot, control period and collision range the expert was built for.
    built_for: (RobotConfig, f32, f32),
    /// Grid inflation for that robot (m).
    inflation: f32,
    dwa: Dwa,
    escape: Dwa,
    grid: Arc<OccupancyGrid>,
    path: Vec<Vec2>,
    segment: usize,
    last: Action,
    blocked: u32,
    best_distance: f32,
    since_progress: u32,
    stats: ExpertStats,
    points: Vec<Vec2>,
    /// Beam angles of the env's laser (robot frame), cached at `begin`.
    angles: Vec<f32>,
}

impl Expert {
    /// An expert on a prepared grid (share one `Arc` across experts on the same map) for the
    /// robot and control period of `env` (navsim's config, e.g. `EnvConfig::for_map(&map)`):
    /// the DWA's speed limits, control period and collision distance are the robot's, and the
    /// grid must have been inflated for it (see [`OccupancyGrid::from_geometry`]).
    pub fn new(grid: Arc<OccupancyGrid>, config: ExpertConfig, env: &EnvConfig) -> Result<Expert> {
        config.validate()?;
        let inflation = config.grid.inflation(&env.robot);
        // The DWA must accept the cells A* plans through, or it refuses to follow the path.
        let reject_below = collision_distance(env) + config.dwa.safety_margin;
        if reject_below >= inflation {
            return Err(Error::InvalidConfig {
                field: "expert.dwa.safety_margin",
                reason: format!("collision distance + safety margin ({reject_below} m) must be below the grid inflation ({inflation} m)"),
            });
        }
        let dwa = Dwa::new(config.dwa.clone(), env)?;
        // When every normal candidate is inadmissible (the robot has drifted inside the safety
        // margin, or a moving obstacle closes in), fall back to a controller that only refuses
        // actual collisions and mostly maximises clearance: it backs the robot out of the band,
        // with a window wide enough to stop at once.
        let escape = Dwa::new(
            DwaConfig {
                safety_margin: 0.005,
                heading_weight: 0.2,
                clearance_weight: 1.0,
                speed_weight: 0.0,
                v_window_fraction: config.dwa.v_window_fraction.max(1.0),
                ..config.dwa.clone()
            },
            env,
        )?;
        Ok(Expert {
            config,
            built_for: (env.robot.clone(), env.dt, env.collision_range),
            inflation,
            dwa,
            escape,
            grid,
            path: Vec::new(),
            segment: 0,
            last: Action::default(),
            blocked: 0,
            best_distance: f32::INFINITY,
            since_progress: 0,
            stats: ExpertStats::default(),
            points: Vec::new(),
            angles: Vec::new(),
        })
    }

    /// An expert for `map` and its robot (navsim's default robot with the map's `robot:`
    /// overrides, [`EnvConfig::for_map`]), rasterising the map with `config.grid`.
    pub fn for_map(map: &Map, config: ExpertConfig) -> Result<Expert> {
        let env = EnvConfig::for_map(map);
        let grid = Arc::new(OccupancyGrid::from_map(map, &config.grid)?);
        Expert::new(grid, config, &env)
    }

    /// The configuration.
    pub fn config(&self) -> &ExpertConfig {
        &self.config
    }
    /// The grid inflation the expert plans with (m): robot radius plus `config.grid.margin`.
    pub fn inflation(&self) -> f32 {
        self.inflation
    }
    /// The DWA controller (with the robot's limits).
    pub fn dwa(&self) -> &Dwa {
        &self.dwa
    }
    /// The static grid A* plans on.
    pub fn grid(&self) -> &Arc<OccupancyGrid> {
        &self.grid
    }
    /// The current path (world waypoints, robot position first).
    pub fn path(&self) -> &[Vec2] {
        &self.path
    }
    /// Counters of the current episode.
    pub fn stats(&self) -> ExpertStats {
        self.stats
    }

    /// Plans the episode's path from the env's pose to its goal. Errors: start or goal inside an
    /// inflated obstacle, goal unreachable, either outside the grid.
    pub fn plan_episode(&mut self, start: Vec2, goal: Vec2) -> Result<()> {
        let path = plan(&self.grid, start, goal, &self.config.plan)?;
        self.path = path.waypoints;
        self.segment = 0;
        self.last = Action::default();
        self.blocked = 0;
        self.best_distance = f32::INFINITY;
        self.since_progress = 0;
        self.stats = ExpertStats::default();
        Ok(())
    }

    /// Replans from the current pose on the static grid plus the unexplained laser points (static
    /// obstacles missing from the map); keeps the old path when that fails.
    fn replan(&mut self, env: &Env) {
        self.stats.replans += 1;
        let pos = env.pose().position();
        let mut grid = (*self.grid).clone();
        for &q in &self.points {
            grid.occupy_disc(q, self.inflation);
        }
        // Drifted into the inflation band: start from the nearest free cell instead.
        let Some(cell) = grid.world_to_cell(pos) else { return };
        let start = if grid.is_occupied(cell) {
            match grid.nearest_free(cell, 12) {
                Some(c) => grid.cell_center(c),
                None => return,
            }
        } else {
            pos
        };
        let planned = plan(&grid, start, env.goal(), &self.config.plan).or_else(|_| plan(&self.grid, start, env.goal(), &self.config.plan));
        if let Ok(p) = planned {
            let mut waypoints = p.waypoints;
            if start != pos {
                waypoints.insert(0, pos);
            }
            self.path = waypoints;
            self.segment = 0;
        }
    }

    /// The DWA's target: the farthest point at most `lookahead` metres along the path beyond the
    /// robot's projection on it that the robot can see along a line keeping the inflation
    /// clearance (less one cell). A fixed look-ahead cuts corners: its bearing then points into
    /// the obstacle the path goes round, forward arcs are inadmissible, turning worsens the
    /// heading, and the robot freezes.
    fn target(&mut self, pos: Vec2) -> Vec2 {
        let n = self.path.len();
        if n < 2 {
            return self.path.last().copied().unwrap_or(pos);
        }
        // Project on the remaining segments; never move backwards along the path.
        let (mut best_i, mut best_t, mut best_d) = (self.segment, 0.0, f32::INFINITY);
        for i in self.segment..n - 1 {
            let (a, b) = (self.path[i], self.path[i + 1]);
            let ab = b - a;
            let len2 = ab.dot(ab);
            let t = if len2 > 0.0 { ((pos - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
            let d = pos.distance(a + ab * t);
            if d < best_d - 1e-6 {
                (best_i, best_t, best_d) = (i, t, d);
            }
        }
        self.segment = best_i;
        // Walk along the path in small steps, keeping the last visible point.
        const STEP: f32 = 0.1;
        let (a, b) = (self.path[best_i], self.path[best_i + 1]);
        let mut from = a + (b - a) * best_t;
        let mut travelled = 0.0;
        let mut first = None;
        let mut last_visible = None;
        'walk: for i in best_i..n - 1 {
            let to = self.path[i + 1];
            let len = from.distance(to);
            let mut s = 0.0;
            while s < len {
                s = (s + STEP).min(len);
                travelled += STEP.min(len);
                let q = from + (to - from) * (s / len);
                first.get_or_insert(q);
                if travelled > self.config.lookahead {
                    break 'walk;
                }
                if self.visible(pos, q) {
                    last_visible = Some(q);
                }
            }
            from = to;
        }
        last_visible.or(first).unwrap_or(self.path[n - 1])
    }

    /// Whether the straight line `a → b` keeps the inflation clearance less one cell (the first
    /// 0.1 m excepted, so a robot already inside the band can still see out of it).
    fn visible(&self, a: Vec2, b: Vec2) -> bool {
        let need = self.inflation - self.grid.resolution();
        let len = a.distance(b);
        let k = (len / 0.05).ceil() as usize;
        (1..=k).all(|i| {
            let s = len * i as f32 / k as f32;
            s < 0.1 || self.grid.static_clearance(a + (b - a) * (s / len)).is_none_or(|d| d >= need)
        })
    }

    /// Laser points (world frame) not explained by the known static map or predicted movers.
    fn collect_points(&mut self, env: &Env) {
        self.points.clear();
        let pose = env.pose();
        let range_max = env.config().laser.range_max;
        // Movers are placed by the obstacle clock (time plus the episode's random phase).
        let t = env.obstacle_clock();
        if self.angles.len() != env.scan().len() {
            self.angles = env.laser().angles();
        }
        for (&r, &a) in env.scan().iter().zip(self.angles.iter()) {
            if r >= range_max - 1e-3 || r > self.config.laser_reach {
                continue;
            }
            let q = pose.position() + Vec2::new((pose.theta + a).cos(), (pose.theta + a).sin()) * r;
            let static_d = match self.grid.static_clearance(q) {
                Some(d) => d,
                None => env.geometry().distance(q),
            };
            if static_d < self.config.static_point_tolerance {
                continue;
            }
            if self.config.predict_movers && env.movers().iter().any(|m| m.distance_at(q, t) < 0.05) {
                continue;
            }
            self.points.push(q);
        }
    }

    fn clearance_at(&self, env: &Env, p: Vec2, tau: f32) -> f32 {
        let mut d = match self.grid.static_clearance(p) {
            Some(d) => d,
            None => env.geometry().distance(p),
        };
        for q in &self.points {
            d = d.min(p.distance(*q));
        }
        if self.config.predict_movers {
            let t = env.obstacle_clock() + tau;
            for m in env.movers() {
                d = d.min(m.distance_at(p, t));
            }
        }
        d
    }
}

impl Agent for Expert {
    type Error = Error;

    fn begin(&mut self, env: &Env) -> Result<()> {
        // The grid is inflated and the DWA limited for one robot: another one is a caller error.
        let c = env.config();
        let (robot, dt, collision_range) = &self.built_for;
        if (robot, *dt, *collision_range) != (&c.robot, c.dt, c.collision_range) {
            return Err(Error::RobotMismatch {
                built_for: describe_robot(robot, *dt, *collision_range),
                env: describe_robot(&c.robot, c.dt, c.collision_range),
            });
        }
        self.angles = env.laser().angles();
        self.plan_episode(env.pose().position(), env.goal())
    }

    fn act(&mut self, env: &Env) -> Result<Action> {
        let pose: Pose = env.pose();
        let pos = pose.position();
        let goal_distance = pos.distance(env.goal());
        if goal_distance < self.best_distance - self.config.stall_progress {
            self.best_distance = goal_distance;
            self.since_progress = 0;
        } else {
            self.since_progress += 1;
        }
        self.collect_points(env);
        if self.since_progress >= self.config.stall_steps {
            self.replan(env);
            self.since_progress = 0;
            self.best_distance = goal_distance;
        }
        let target = self.target(pos);
        let (choice, fallback) = {
            let clearance = |p: Vec2, tau: f32| self.clearance_at(env, p, tau);
            match self.dwa.choose(pose, self.last, target, &clearance) {
                Some(c) => (Some(c), None),
                None => (None, self.escape.choose(pose, self.last, target, &clearance)),
            }
        };
        let action = match (choice, fallback) {
            (Some(c), _) => {
                self.blocked = 0;
                c.action
            }
            (None, escape) => {
                self.blocked += 1;
                self.stats.blocked_steps += 1;
                match escape {
                    Some(c) => c.action,
                    None => {
                        // Nothing is safe: stop and turn towards the target.
                        let to = target - pos;
                        let err = wrap_angle(to.y.atan2(to.x) - pose.theta);
                        Action::new(0.0, self.dwa.max_w().copysign(err))
                    }
                }
            }
        };
        if self.blocked >= self.config.replan_after_blocked {
            self.replan(env);
            self.blocked = 0;
        }
        self.last = action;
        Ok(action)
    }
}

/// A robot in words, for [`Error::RobotMismatch`].
fn describe_robot(robot: &RobotConfig, dt: f32, collision_range: f32) -> String {
    format!(
        "radius {} m, max_linear {} m/s, max_angular {} rad/s, dt {} s, collision_range {} m",
        robot.radius, robot.max_linear, robot.max_angular, dt, collision_range
    )
}

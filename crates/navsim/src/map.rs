//! Map files: the RON schema, parsing and validation.
//!
//! The schema is documented in `docs/maps.md`. Coordinates are metres in the world frame,
//! angles are degrees in files (radians everywhere in the API). Unknown fields are rejected.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::{self, Mover, StaticGeometry, StaticShape, Vec2};
pub use crate::geometry::{MovingShape, PathMode};
use crate::laser::LaserConfig;
pub use crate::laser::LaserOverrides;
use crate::robot::RobotConfig;
pub use crate::robot::RobotOverrides;
use crate::world::WorldSection;

/// A 2-D point `(x, y)` in metres, as written in map files.
pub type Point = (f32, f32);

/// A static obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Obstacle {
    /// A box (rectangle) rotated about its centre.
    Box {
        /// Centre of the box.
        center: Point,
        /// Half width and half height before rotation.
        half_extents: Point,
        /// Counter-clockwise rotation in degrees.
        #[serde(default)]
        rotation_deg: f32,
    },
    /// A disc.
    Circle {
        /// Centre.
        center: Point,
        /// Radius (> 0).
        radius: f32,
    },
    /// A strictly convex polygon, vertices in either winding order.
    Polygon {
        /// Vertices (at least three).
        points: Vec<Point>,
    },
    /// A straight wall of some thickness between two points (a thin rotated box).
    Wall {
        /// One end of the wall's centre line.
        from: Point,
        /// The other end.
        to: Point,
        /// Thickness (> 0).
        thickness: f32,
    },
}

/// An obstacle moving at constant speed along a waypoint path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovingObstacle {
    /// Its shape.
    pub shape: MovingShape,
    /// Waypoints (at least two).
    pub path: Vec<Point>,
    /// Speed along the path in m/s (> 0). The paper's obstacle moves at 1.3 m/s.
    pub speed: f32,
    /// Loop or ping-pong.
    pub mode: PathMode,
    /// Distance along the path (m) at which the obstacle is at time 0.
    #[serde(default)]
    pub phase: f32,
}

impl Obstacle {
    /// The obstacle as geometry: boxes and walls become counter-clockwise polygons.
    pub fn shape(&self) -> StaticShape {
        match self {
            Obstacle::Box { center, half_extents, rotation_deg } => {
                StaticShape::Polygon(geometry::box_corners(Vec2::from(*center), Vec2::from(*half_extents), rotation_deg.to_radians()))
            }
            Obstacle::Circle { center, radius } => StaticShape::Circle { center: Vec2::from(*center), radius: *radius },
            Obstacle::Polygon { points } => {
                let mut pts: Vec<Vec2> = points.iter().map(|&p| Vec2::from(p)).collect();
                if geometry::signed_area(&pts) < 0.0 {
                    pts.reverse();
                }
                StaticShape::Polygon(pts)
            }
            Obstacle::Wall { from, to, thickness } => {
                let (a, b) = (Vec2::from(*from), Vec2::from(*to));
                let d = b - a;
                let center = (a + b) * 0.5;
                StaticShape::Polygon(geometry::box_corners(center, Vec2::new(d.length() * 0.5, thickness * 0.5), d.y.atan2(d.x)))
            }
        }
    }

    /// How many vertices the obstacle counts for in [`MAX_MAP_VERTICES`]: a polygon's own, 4
    /// for a box or a wall, 1 for a circle.
    pub fn vertex_count(&self) -> usize {
        match self {
            Obstacle::Polygon { points } => points.len(),
            Obstacle::Circle { .. } => 1,
            Obstacle::Box { .. } | Obstacle::Wall { .. } => 4,
        }
    }
}

impl MovingObstacle {
    /// The obstacle as a function of time.
    pub fn mover(&self) -> Mover {
        let path: Vec<Vec2> = self.path.iter().map(|&p| Vec2::from(p)).collect();
        Mover::new(self.shape.clone(), &path, self.speed, self.mode, self.phase)
    }
}

/// A robot pose in a map file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
    /// Heading in degrees, counter-clockwise from +x.
    #[serde(default)]
    pub heading_deg: f32,
}

/// A goal position in a map file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalPoint {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
}

fn default_clearance() -> f32 {
    0.3
}

/// The navigation task of a map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum TaskSpec {
    /// The same start and goal every episode (T-, GT- and dynamic maps).
    Fixed {
        /// Start pose.
        start: StartPose,
        /// Goal position.
        goal: GoalPoint,
        /// Minimum distance from start and goal to any obstacle, checked at load time.
        #[serde(default = "default_clearance")]
        clearance: f32,
    },
    /// A fresh random start pose and goal every episode (Pre-MAPs).
    Random {
        /// Minimum straight-line start–goal distance (m).
        min_distance: f32,
        /// Minimum distance from start and goal to any obstacle (m).
        #[serde(default = "default_clearance")]
        clearance: f32,
    },
}

impl TaskSpec {
    /// The clearance required around start and goal.
    pub fn clearance(&self) -> f32 {
        match self {
            TaskSpec::Fixed { clearance, .. } | TaskSpec::Random { clearance, .. } => *clearance,
        }
    }
}

/// A map as written in a RON file. Build a validated [`Map`] from it with [`Map::from_spec`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// Short identifier, e.g. `t_map_1`.
    pub name: String,
    /// One line saying what the map is for.
    #[serde(default)]
    pub description: String,
    /// The outer wall: a simple polygon, either winding.
    pub boundary: Vec<Point>,
    /// Static obstacles.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Moving obstacles.
    #[serde(default)]
    pub moving_obstacles: Vec<MovingObstacle>,
    /// The task.
    pub task: TaskSpec,
    /// Start every episode at a random phase of the moving obstacles (a random offset of their
    /// clock), instead of all at their `phase`. Start and goal must then clear their whole paths.
    #[serde(default)]
    pub random_obstacle_phase: bool,
    /// Optional robot overrides.
    #[serde(default)]
    pub robot: Option<RobotOverrides>,
    /// Optional laser overrides.
    #[serde(default)]
    pub laser: Option<LaserOverrides>,
    /// Optional world profile: a preset and overrides, e.g. `world: (preset: Gazebo)`. Absent
    /// means [`WorldConfig::ideal`](crate::world::WorldConfig::ideal).
    #[serde(default)]
    pub world: Option<WorldSection>,
}

impl MapSpec {
    /// A map of just a boundary and a task: no obstacles, no movers, no overrides (add them by
    /// setting the fields).
    pub fn new(name: impl Into<String>, boundary: Vec<(f32, f32)>, task: TaskSpec) -> MapSpec {
        MapSpec {
            name: name.into(),
            description: String::new(),
            boundary,
            obstacles: Vec::new(),
            moving_obstacles: Vec::new(),
            task,
            random_obstacle_phase: false,
            robot: None,
            laser: None,
            world: None,
        }
    }
}

/// A validated map: the spec plus its origin (file name or label) for error messages.
///
/// Construct with [`Map::load`], [`Map::from_ron_str`], [`Map::from_spec`] or
/// [`builtin`](crate::builtin::map).
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    spec: MapSpec,
    origin: String,
    /// Boundary, normalised to counter-clockwise winding.
    boundary_ccw: Vec<Vec2>,
}

fn ron_options() -> ron::Options {
    // `implicit_some` lets files write `robot: (radius: 0.2)` instead of `Some((radius: Some(0.2)))`.
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

impl Map {
    /// Reads and validates a RON map file.
    pub fn load(path: impl AsRef<Path>) -> Result<Map> {
        let path = path.as_ref();
        let text = crate::read::read_text(path)?;
        Map::from_ron_str(&text, &path.display().to_string())
    }

    /// Parses and validates a RON map; `origin` names the source in error messages.
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Map> {
        let spec: MapSpec = ron_options().from_str(text).map_err(|e| Error::Parse {
            file: origin.to_string(),
            line: e.position.line,
            column: e.position.col,
            message: e.code.to_string(),
        })?;
        Map::from_spec(spec, origin)
    }

    /// Validates a spec built in code.
    pub fn from_spec(spec: MapSpec, origin: &str) -> Result<Map> {
        let boundary_ccw = validate(&spec, origin)?;
        Ok(Map { spec, origin: origin.to_string(), boundary_ccw })
    }

    /// Serialises the spec back to pretty RON.
    pub fn to_ron_string(&self) -> String {
        ron_options().to_string_pretty(&self.spec, ron::ser::PrettyConfig::default()).expect("map specs always serialise")
    }

    /// The spec as parsed.
    pub fn spec(&self) -> &MapSpec {
        &self.spec
    }

    /// The map's name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// Where the map came from (file path or label).
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The boundary polygon, counter-clockwise.
    pub fn boundary(&self) -> &[Vec2] {
        &self.boundary_ccw
    }

    /// Axis-aligned bounds of the boundary: `(min, max)`.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        geometry::bounds(&self.boundary_ccw)
    }

    /// The task.
    pub fn task(&self) -> &TaskSpec {
        &self.spec.task
    }

    /// The static boundary and obstacles compiled for distance and containment queries.
    pub fn static_geometry(&self) -> StaticGeometry {
        StaticGeometry::new(&self.boundary_ccw, self.spec.obstacles.iter().map(Obstacle::shape).collect())
    }
}

struct Validator<'a> {
    origin: &'a str,
}

impl Validator<'_> {
    fn err(&self, field: impl Into<String>, reason: impl Into<String>) -> Error {
        Error::InvalidMap { file: self.origin.to_string(), field: field.into(), reason: reason.into() }
    }

    /// Finite and within ±[`MAX_COORDINATE`] (beyond it f32 geometry overflows: areas, squared
    /// distances and sampling ranges become infinite).
    fn finite(&self, field: &str, values: &[f32]) -> Result<()> {
        if !values.iter().all(|v| v.is_finite()) {
            return Err(self.err(field, "contains a NaN or infinite number"));
        }
        self.bounded(field, values)
    }

    fn bounded(&self, field: &str, values: &[f32]) -> Result<()> {
        match values.iter().find(|v| v.abs() > MAX_COORDINATE) {
            Some(v) => Err(self.err(field, format!("{v} is beyond ±{MAX_COORDINATE:e}, the largest magnitude a map may use"))),
            None => Ok(()),
        }
    }

    fn positive(&self, field: &str, value: f32) -> Result<()> {
        if !(value.is_finite() && value > 0.0) {
            return Err(self.err(field, format!("must be a finite number > 0, got {value}")));
        }
        self.bounded(field, &[value])
    }
}

const INSIDE_TOLERANCE: f32 = 1e-3;

/// The largest magnitude (metres, degrees, m/s) of any number in a map: 1000 km is far beyond any
/// indoor map, and keeps every area, squared distance and sampling range finite in f32.
pub const MAX_COORDINATE: f32 = 1e6;

/// The most vertices one polygon of a map may have: the boundary, a polygon obstacle, or a
/// moving obstacle's path. A hand-drawn or traced indoor map has hundreds.
pub const MAX_POLYGON_VERTICES: usize = 65_536;

/// The most vertices a whole map may have, counting the boundary, each polygon's points, 4 for
/// a box or a wall, 1 for a circle, and every moving obstacle's waypoints. A map_server map of
/// [`crate::map_server::MAX_BOXES`] boxes fits.
pub const MAX_MAP_VERTICES: usize = 262_144;

/// The most edge tests the containment checks (obstacles and paths inside the boundary) may
/// make. On ordinary maps they make a few per obstacle vertex; only a map built to defeat the
/// edge index (many long boundary edges whose boxes overlap, with many obstacles among them)
/// comes near, and then validation stops with an error instead of running for minutes.
pub const MAX_CONTAINMENT_TESTS: u64 = 1 << 24;

fn check_sizes(spec: &MapSpec, v: &Validator) -> Result<()> {
    let per_polygon = |field: String, n: usize| {
        if n > MAX_POLYGON_VERTICES {
            return Err(v.err(field, format!("has {n} points, more than the limit of {MAX_POLYGON_VERTICES} per polygon")));
        }
        Ok(())
    };
    let per_map = |field: String, total: usize| {
        if total > MAX_MAP_VERTICES {
            return Err(v.err(
                field,
                format!(
                    "brings the map to {total} vertices, more than the limit of {MAX_MAP_VERTICES} per map \
                     (boxes and walls count 4, circles 1)"
                ),
            ));
        }
        Ok(())
    };
    per_polygon("boundary".into(), spec.boundary.len())?;
    let mut total = spec.boundary.len();
    for (i, obstacle) in spec.obstacles.iter().enumerate() {
        if let Obstacle::Polygon { points } = obstacle {
            per_polygon(format!("obstacles[{i}].points"), points.len())?;
        }
        total += obstacle.vertex_count();
        per_map(format!("obstacles[{i}]"), total)?;
    }
    for (i, mover) in spec.moving_obstacles.iter().enumerate() {
        per_polygon(format!("moving_obstacles[{i}].path"), mover.path.len())?;
        total += mover.path.len();
        per_map(format!("moving_obstacles[{i}]"), total)?;
    }
    Ok(())
}

/// Every check is O(n log n) in the map's vertices or better, within the caps above: the
/// boundary's simplicity and every point's side of it are exact sweeps
/// ([`geometry::sweep`]); the tolerance and crossing tests near the boundary ask an R-tree
/// ([`geometry::edge_index`]), bounded by [`MAX_CONTAINMENT_TESTS`].
fn validate(spec: &MapSpec, origin: &str) -> Result<Vec<Vec2>> {
    let v = Validator { origin };
    if spec.name.trim().is_empty() {
        return Err(v.err("name", "must not be empty"));
    }
    check_sizes(spec, &v)?;

    // Boundary: a simple polygon with positive area.
    if spec.boundary.len() < 3 {
        return Err(v.err("boundary", format!("needs at least 3 points, got {}", spec.boundary.len())));
    }
    let flat: Vec<f32> = spec.boundary.iter().flat_map(|&(x, y)| [x, y]).collect();
    v.finite("boundary", &flat)?;
    let mut boundary: Vec<Vec2> = spec.boundary.iter().map(|&p| Vec2::from(p)).collect();
    let area = geometry::signed_area(&boundary);
    if area.abs() < 1e-6 {
        return Err(v.err("boundary", "has zero area"));
    }
    if let Some(crossing) = geometry::sweep::polygon_crossing(&boundary) {
        use geometry::sweep::Crossing;
        let reason = match crossing {
            Crossing::Edges(i, j) => format!("is not a simple polygon: edge {i} crosses edge {j}"),
            Crossing::RepeatedVertex { vertex, .. } => {
                let p = boundary[vertex];
                format!("is not a simple polygon: points {vertex} and {} are the same, ({}, {})", (vertex + 1) % boundary.len(), p.x, p.y)
            }
            Crossing::Fold { vertex, edges: (i, j) } => {
                format!("is not a simple polygon: it folds back on itself at point {vertex} (edge {i} touches edge {j})")
            }
        };
        return Err(v.err("boundary", reason));
    }
    if area < 0.0 {
        boundary.reverse();
    }

    // Static obstacles: their own numbers and shapes first.
    for (i, obstacle) in spec.obstacles.iter().enumerate() {
        let field = |name: &str| format!("obstacles[{i}].{name}");
        match obstacle {
            Obstacle::Box { center, half_extents, rotation_deg } => {
                v.finite(&field("center"), &[center.0, center.1, *rotation_deg])?;
                v.positive(&field("half_extents.0"), half_extents.0)?;
                v.positive(&field("half_extents.1"), half_extents.1)?;
            }
            Obstacle::Circle { center, radius } => {
                v.finite(&field("center"), &[center.0, center.1])?;
                v.positive(&field("radius"), *radius)?;
            }
            Obstacle::Polygon { points } => {
                if points.len() < 3 {
                    return Err(v.err(field("points"), format!("needs at least 3 points, got {}", points.len())));
                }
                let flat: Vec<f32> = points.iter().flat_map(|&(x, y)| [x, y]).collect();
                v.finite(&field("points"), &flat)?;
                let pts: Vec<Vec2> = points.iter().map(|&p| Vec2::from(p)).collect();
                if !geometry::is_strictly_convex(&pts) {
                    return Err(v.err(field("points"), "polygon is not strictly convex (or has repeated/collinear vertices)"));
                }
            }
            Obstacle::Wall { from, to, thickness } => {
                v.finite(&field("from"), &[from.0, from.1, to.0, to.1])?;
                v.positive(&field("thickness"), *thickness)?;
                if Vec2::from(*from).distance(Vec2::from(*to)) < 1e-6 {
                    return Err(v.err(field("to"), "wall has zero length (from == to)"));
                }
            }
        }
    }

    // Moving obstacles: their own numbers.
    for (i, mover) in spec.moving_obstacles.iter().enumerate() {
        let field = |name: &str| format!("moving_obstacles[{i}].{name}");
        match &mover.shape {
            MovingShape::Circle { radius } => v.positive(&field("shape.radius"), *radius)?,
            MovingShape::Box { half_extents, rotation_deg } => {
                v.positive(&field("shape.half_extents.0"), half_extents.0)?;
                v.positive(&field("shape.half_extents.1"), half_extents.1)?;
                v.finite(&field("shape.rotation_deg"), &[*rotation_deg])?;
            }
        }
        v.positive(&field("speed"), mover.speed)?;
        v.finite(&field("phase"), &[mover.phase])?;
        if mover.path.len() < 2 {
            return Err(v.err(field("path"), format!("needs at least 2 waypoints, got {}", mover.path.len())));
        }
        let flat: Vec<f32> = mover.path.iter().flat_map(|&(x, y)| [x, y]).collect();
        v.finite(&field("path"), &flat)?;
        let length: f32 = mover.path.windows(2).map(|w| Vec2::from(w[0]).distance(Vec2::from(w[1]))).sum();
        if length < 1e-6 {
            return Err(v.err(field("path"), "has zero length"));
        }
    }

    let shapes: Vec<StaticShape> = spec.obstacles.iter().map(Obstacle::shape).collect();
    check_containment(spec, &shapes, &boundary, &v)?;
    // Overrides.
    let robot_radius = RobotConfig::default().with_overrides(spec.robot.as_ref()).radius;
    if let Some(robot) = &spec.robot {
        for (name, value) in [("radius", robot.radius), ("max_linear", robot.max_linear), ("max_angular", robot.max_angular)] {
            if let Some(value) = value {
                v.positive(&format!("robot.{name}"), value)?;
            }
        }
    }
    if let Some(laser) = &spec.laser {
        if laser.beams == Some(0) {
            return Err(v.err("laser.beams", "must be at least 1"));
        }
        let cfg = LaserConfig::default().with_overrides(Some(laser));
        cfg.validate().map_err(|e| match e {
            Error::InvalidConfig { field, reason } => v.err(field, reason),
            other => other,
        })?;
    }
    if let Some(world) = &spec.world {
        let world = world.resolve();
        world.validate().map_err(|e| match e {
            Error::InvalidConfig { field, reason } => v.err(field, reason),
            other => other,
        })?;
        let laser_noise = spec.laser.as_ref().and_then(|l| l.noise_std).unwrap_or(0.0);
        if laser_noise > 0.0 && world.laser.noise_std > 0.0 {
            return Err(v.err(
                "world.laser.noise_std",
                format!("{} m, but laser.noise_std is also set ({laser_noise} m): set the range noise in one place", world.laser.noise_std),
            ));
        }
    }

    // Task: start and goal must be free with the required clearance.
    let world = StaticGeometry::new(&boundary, shapes);
    let movers: Vec<Mover> = spec.moving_obstacles.iter().map(MovingObstacle::mover).collect();
    let clearance_at = |p: Vec2| {
        let mut d = world.distance(p);
        for m in &movers {
            // With a random phase the obstacle may be anywhere on its path at t = 0.
            let dm = if spec.random_obstacle_phase { m.distance_to_swept_path(p) } else { m.distance_at(p, 0.0) };
            d = d.min(dm);
        }
        d
    };
    match &spec.task {
        TaskSpec::Fixed { start, goal, clearance } => {
            v.finite("task.start", &[start.x, start.y, start.heading_deg])?;
            v.finite("task.goal", &[goal.x, goal.y])?;
            v.positive("task.clearance", *clearance)?;
            if *clearance < robot_radius {
                return Err(v.err("task.clearance", format!("{clearance} m is less than the robot radius {robot_radius} m")));
            }
            for (name, p) in [("task.start", Vec2::new(start.x, start.y)), ("task.goal", Vec2::new(goal.x, goal.y))] {
                if !geometry::point_in_polygon(p, &boundary) {
                    return Err(v.err(name, format!("({:.3}, {:.3}) is outside the boundary", p.x, p.y)));
                }
                if world.contains(p) {
                    return Err(v.err(name, format!("({:.3}, {:.3}) is inside an obstacle", p.x, p.y)));
                }
                let d = clearance_at(p);
                if d < *clearance {
                    return Err(v.err(
                        name,
                        format!("({:.3}, {:.3}) is {d:.3} m from the nearest obstacle, nearer than the clearance {clearance} m", p.x, p.y),
                    ));
                }
            }
        }
        TaskSpec::Random { min_distance, clearance } => {
            v.positive("task.min_distance", *min_distance)?;
            v.positive("task.clearance", *clearance)?;
            if *clearance < robot_radius {
                return Err(v.err("task.clearance", format!("{clearance} m is less than the robot radius {robot_radius} m")));
            }
            let (lo, hi) = geometry::bounds(&boundary);
            if lo.distance(hi) < *min_distance {
                return Err(v.err("task.min_distance", format!("{min_distance} m is longer than the map's diagonal")));
            }
        }
    }
    Ok(boundary)
}

/// Every static obstacle and every moving obstacle's path inside the boundary (obstacles may
/// touch it, within [`INSIDE_TOLERANCE`]): one exact sweep finds each point's side of the
/// boundary, and an edge index answers the tolerance and crossing tests near it.
fn check_containment(spec: &MapSpec, shapes: &[StaticShape], boundary: &[Vec2], v: &Validator) -> Result<()> {
    use geometry::sweep::Side;
    let mut probes: Vec<Vec2> = Vec::new();
    for shape in shapes {
        match shape {
            StaticShape::Polygon(pts) => probes.extend_from_slice(pts),
            StaticShape::Circle { center, .. } => probes.push(*center),
        }
    }
    for mover in &spec.moving_obstacles {
        probes.extend(mover.path.iter().map(|&p| Vec2::from(p)));
    }
    let sides = geometry::sweep::points_in_simple_polygon(boundary, &probes);
    let index = geometry::edge_index::EdgeIndex::new(boundary);
    let budget = |field: String| {
        if index.tests() > MAX_CONTAINMENT_TESTS {
            return Err(v.err(
                field,
                format!(
                    "checking that the obstacles lie inside the boundary took more than {MAX_CONTAINMENT_TESTS} edge tests: \
                     the boundary's {} edges overlap too much around the obstacles; simplify the boundary",
                    boundary.len()
                ),
            ));
        }
        Ok(())
    };
    let inside = |k: usize, p: Vec2| sides[k] != Side::Outside || index.any_distance(p, INSIDE_TOLERANCE, |d| d <= INSIDE_TOLERANCE);
    let mut k = 0;
    for (i, shape) in shapes.iter().enumerate() {
        let field = |name: &str| format!("obstacles[{i}].{name}");
        match shape {
            StaticShape::Circle { center, radius } => {
                let reaches_boundary = index.any_distance(*center, *radius, |d| d + INSIDE_TOLERANCE < *radius);
                if sides[k] == Side::Outside || reaches_boundary {
                    return Err(v.err(field("center"), "circle is not inside the boundary"));
                }
                k += 1;
            }
            StaticShape::Polygon(pts) => {
                for (j, &p) in pts.iter().enumerate() {
                    if !inside(k + j, p) {
                        return Err(v.err(field("shape"), format!("vertex {j} at ({:.3}, {:.3}) is outside the boundary", p.x, p.y)));
                    }
                    budget(format!("obstacles[{i}]"))?;
                }
                for j in 0..pts.len() {
                    if index.crosses(pts[j], pts[(j + 1) % pts.len()], INSIDE_TOLERANCE) {
                        return Err(v.err(field("shape"), "crosses the boundary"));
                    }
                    budget(format!("obstacles[{i}]"))?;
                }
                k += pts.len();
            }
        }
        budget(format!("obstacles[{i}]"))?;
    }
    for (i, mover) in spec.moving_obstacles.iter().enumerate() {
        for (j, &p) in mover.path.iter().enumerate() {
            if !inside(k + j, Vec2::from(p)) {
                return Err(
                    v.err(format!("moving_obstacles[{i}].path"), format!("waypoint {j} ({:.3}, {:.3}) is outside the boundary", p.0, p.1))
                );
            }
            budget(format!("moving_obstacles[{i}]"))?;
        }
        k += mover.path.len();
        budget(format!("moving_obstacles[{i}]"))?;
    }
    Ok(())
}

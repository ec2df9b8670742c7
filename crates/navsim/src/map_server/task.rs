//! The RON task file beside a map_server map, and the validated [`Map`] built from both.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::grid::{random_task_impossible, reachable, OccupancyImage};
use super::yaml::MapYaml;
use super::{yaml_err, MAX_BOXES};
use crate::error::{Error, Result};
use crate::geometry::Vec2;
use crate::map::{LaserOverrides, Map, MapSpec, MovingObstacle, RobotOverrides, TaskSpec};
use crate::world::WorldSection;

/// The task file beside a map_server map (RON, unknown fields rejected): everything a navsim
/// [`MapSpec`] has that the image does not. See `docs/maps.md`.
///
/// ```ron
/// (
///     name: "office",                 // optional: defaults to the YAML file's stem
///     description: "one line",        // optional
///     task: Fixed(start: (x: -0.5, y: 5.3, heading_deg: -90.0), goal: (x: 4.5, y: 5.3)),
///     moving_obstacles: [],           // optional, as in RON maps
///     random_obstacle_phase: false,   // optional
///     robot: (radius: 0.15),          // optional overrides
///     laser: (beams: 90),             // optional overrides
///     world: (preset: Gazebo),        // optional world profile
/// )
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapTask {
    /// The map's name; `None` takes the YAML file's stem.
    #[serde(default)]
    pub name: Option<String>,
    /// One line saying what the map is for.
    #[serde(default)]
    pub description: String,
    /// The task, in map-frame coordinates.
    pub task: TaskSpec,
    /// Moving obstacles.
    #[serde(default)]
    pub moving_obstacles: Vec<MovingObstacle>,
    /// As [`MapSpec::random_obstacle_phase`].
    #[serde(default)]
    pub random_obstacle_phase: bool,
    /// Optional robot overrides.
    #[serde(default)]
    pub robot: Option<RobotOverrides>,
    /// Optional laser overrides.
    #[serde(default)]
    pub laser: Option<LaserOverrides>,
    /// Optional world profile, as [`MapSpec::world`].
    #[serde(default)]
    pub world: Option<WorldSection>,
}

impl MapTask {
    /// Parses a task file's RON text; `origin` names it in errors ([`Error::Parse`]).
    pub fn from_ron_str(text: &str, origin: &str) -> Result<MapTask> {
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME).from_str(text).map_err(|e| {
            Error::Parse { file: origin.to_string(), line: e.position.line, column: e.position.col, message: e.code.to_string() }
        })
    }

    /// Reads and parses a task file.
    pub fn load(path: impl AsRef<Path>) -> Result<MapTask> {
        let path = path.as_ref();
        let text = crate::read::read_text(path)?;
        MapTask::from_ron_str(&text, &path.display().to_string())
    }
}

/// A loaded map_server map: the validated [`Map`] and the grid and metadata it was built from.
#[derive(Debug, Clone)]
pub struct MapServerMap {
    /// The validated map (boundary = image extent, one box per merged rectangle).
    pub map: Map,
    /// The classified cells, for planners that want them at native resolution.
    pub occupancy: OccupancyImage,
    /// The YAML metadata.
    pub yaml: MapYaml,
}

/// Task-file fields keep their names in [`Map::from_spec`]'s errors; these prefixes say which.
fn from_task_file(field: &str) -> bool {
    ["task", "moving_obstacles", "robot", "laser", "world", "name", "random_obstacle_phase"].iter().any(|p| field.starts_with(p))
}

/// Builds and validates the navsim map of `occupancy` with `task`. `yaml_origin` becomes the
/// map's origin and names the YAML file in errors; `task_origin` names the task file in errors
/// about its fields. A fixed task whose goal the robot disc cannot reach through the cells is an
/// [`Error::InvalidMap`] on `task.goal`.
pub fn build_map(occupancy: &OccupancyImage, task: &MapTask, yaml_origin: &str, task_origin: &str) -> Result<Map> {
    let rects = occupancy.merge_rects(MAX_BOXES).map_err(|_| {
        yaml_err(
            yaml_origin,
            "image",
            format!("the blocked cells merge into more than {MAX_BOXES} boxes: clean (e.g. remove speckle) or downsample the map"),
        )
    })?;
    let (lo, hi) = occupancy.extent();
    let name = task.name.clone().unwrap_or_else(|| {
        Path::new(yaml_origin).file_stem().and_then(|s| s.to_str()).filter(|s| !s.is_empty()).unwrap_or("map_server").to_string()
    });
    let spec = MapSpec {
        name,
        description: task.description.clone(),
        boundary: vec![(lo.x, lo.y), (hi.x, lo.y), (hi.x, hi.y), (lo.x, hi.y)],
        obstacles: occupancy.rects_to_obstacles(&rects),
        moving_obstacles: task.moving_obstacles.clone(),
        task: task.task.clone(),
        random_obstacle_phase: task.random_obstacle_phase,
        robot: task.robot.clone(),
        laser: task.laser.clone(),
        world: task.world.clone(),
    };
    let map = Map::from_spec(spec, yaml_origin).map_err(|e| match e {
        Error::InvalidMap { field, reason, .. } if from_task_file(&field) => {
            Error::InvalidMap { file: task_origin.to_string(), field, reason }
        }
        other => other,
    })?;
    if let TaskSpec::Fixed { start, goal, .. } = map.task() {
        let radius = crate::robot::RobotConfig::default().with_overrides(map.spec().robot.as_ref()).radius;
        let (s, g) = (Vec2::new(start.x, start.y), Vec2::new(goal.x, goal.y));
        if !reachable(occupancy, s, g, radius) {
            return Err(Error::InvalidMap {
                file: task_origin.to_string(),
                field: "task.goal".into(),
                reason: format!(
                    "({:.3}, {:.3}) cannot be reached from the start ({:.3}, {:.3}) by a robot of radius {radius} m: \
                     no chain of image cells with that clearance joins them",
                    g.x, g.y, s.x, s.y
                ),
            });
        }
    }
    // A random task no cell can host fails fast here: the env's rejection sampler would spend
    // 100 000 attempts, each over every box of the map (seconds to a minute on a large map).
    if let TaskSpec::Random { min_distance, clearance } = map.task() {
        if let Some((field, reason)) = random_task_impossible(occupancy, *min_distance, *clearance) {
            return Err(Error::InvalidMap { file: task_origin.to_string(), field: field.into(), reason });
        }
    }
    Ok(map)
}

//! A map's design figures, computed without any learning: how often the greedy goal-seeking
//! controller fails and the A* + DWA expert succeeds from the env's initialised starts, how much
//! free space the robot can reach, and how much the expert's path changes against another map.
//! `mapless maps check` prints them; issue 13's maps are designed against them.

use std::collections::VecDeque;
use std::sync::Arc;

use navsim::map::TaskSpec;
use navsim::{Env, EnvConfig, Map, Outcome, Vec2};
use serde::{Deserialize, Serialize};

use crate::astar::{plan, PlanConfig};
use crate::error::{Error, Result};
use crate::expert::{run_episode, Expert, ExpertConfig};
use crate::greedy::{GreedyAgent, GreedyConfig};
use crate::grid::{Cell, GridConfig, OccupancyGrid};
use navsim::rollout::drive_agent;

/// How to check a map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapCheckConfig {
    /// Episodes per controller; episode k is reset with `seed + k`, so the world's start-pose
    /// initialisation (and a random task) varies the start.
    pub episodes: usize,
    /// Seed of the first episode.
    pub seed: u64,
    /// The greedy controller.
    pub greedy: GreedyConfig,
    /// The expert.
    pub expert: ExpertConfig,
    /// The grid of the free-area and path figures (inflated by the robot radius and its margin).
    pub grid: GridConfig,
}

impl Default for MapCheckConfig {
    fn default() -> Self {
        MapCheckConfig {
            episodes: 100,
            seed: 0,
            greedy: GreedyConfig::default(),
            expert: ExpertConfig::default(),
            grid: GridConfig::default(),
        }
    }
}

/// Outcome counts of one controller over the check's episodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct OutcomeCounts {
    /// Reached the goal.
    pub arrived: usize,
    /// Collided.
    pub collided: usize,
    /// Hit the step limit.
    pub timed_out: usize,
    /// Episodes the controller could not start (the expert finds no plan).
    pub infeasible: usize,
}

impl OutcomeCounts {
    fn push(&mut self, outcome: Outcome) {
        match outcome {
            Outcome::Arrived => self.arrived += 1,
            Outcome::Collided => self.collided += 1,
            _ => self.timed_out += 1,
        }
    }

    /// Episodes counted.
    pub fn total(&self) -> usize {
        self.arrived + self.collided + self.timed_out + self.infeasible
    }

    /// Fraction that arrived (infeasible episodes count as failures).
    pub fn success_rate(&self) -> f64 {
        self.arrived as f64 / self.total().max(1) as f64
    }
}

/// A map's design figures.
#[derive(Debug, Clone, PartialEq)]
pub struct MapCheck {
    /// The map's name.
    pub map: String,
    /// The greedy controller's outcomes.
    pub greedy: OutcomeCounts,
    /// The expert's outcomes.
    pub expert: OutcomeCounts,
    /// Area the robot's centre can reach from the map's start (m²): the free cells of the
    /// inflated grid connected to the start cell.
    pub free_area: f64,
    /// The A* path from the map's start to its goal (the reset of `seed`), for comparisons.
    pub reference_path: Vec<Vec2>,
    /// Distance (m) the expert drove in each episode, in episode order (0 for an infeasible one).
    pub expert_distances: Vec<f32>,
}

impl MapCheck {
    /// Fraction of episodes the greedy controller did not finish at the goal.
    pub fn greedy_failure_rate(&self) -> f64 {
        1.0 - self.greedy.success_rate()
    }
}

/// Checks `map` in the world of `env_config` (its start-pose noise spreads the starts).
pub fn check_map(map: &Map, env_config: &EnvConfig, config: &MapCheckConfig) -> Result<MapCheck> {
    if config.episodes == 0 || config.episodes > 1_000_000 {
        return Err(Error::InvalidConfig { field: "check.episodes", reason: format!("must be in 1..=1000000, got {}", config.episodes) });
    }
    let map = Arc::new(map.clone());
    let mut env = Env::new(map.clone(), env_config.clone())?;
    let mut expert = Expert::for_map(&map, config.expert.clone())?;
    let mut greedy = GreedyAgent::new(config.greedy.clone())?;
    let (mut greedy_counts, mut expert_counts) = (OutcomeCounts::default(), OutcomeCounts::default());
    let mut expert_distances = Vec::with_capacity(config.episodes);
    for k in 0..config.episodes as u64 {
        let seed = config.seed.wrapping_add(k);
        env.reset(Some(seed))?;
        greedy_counts.push(run_episode(&mut greedy, &mut env)?.outcome);
        env.reset(Some(seed))?;
        // `drive_agent` rather than `run_episode`: the record gives the distance driven.
        match drive_agent(&mut env, &mut expert) {
            Ok(record) => {
                expert_counts.push(record.outcome);
                expert_distances.push(record.path_length());
            }
            Err(Error::StartBlocked { .. } | Error::GoalBlocked { .. } | Error::Unreachable { .. } | Error::OutOfGrid { .. }) => {
                expert_counts.infeasible += 1;
                expert_distances.push(0.0);
            }
            Err(e) => return Err(e),
        }
    }
    env.reset(Some(config.seed))?;
    let grid = OccupancyGrid::from_map(&map, &config.grid)?;
    let start = env.pose().position();
    let reference_path = plan(&grid, start, env.goal(), &PlanConfig::default())?.waypoints;
    Ok(MapCheck {
        map: map.name().to_string(),
        greedy: greedy_counts,
        expert: expert_counts,
        free_area: reachable_area(&grid, start),
        reference_path,
        expert_distances,
    })
}

/// Length (m) of the A* path ([`plan`] with its default line-of-sight pruning, summed over the
/// waypoints' segments) from a fixed task's start, as the map file gives it (no start noise), to
/// its goal on [`OccupancyGrid::from_map`]`(map, grid)`: the geodesic a planner would follow.
/// Errors: a random task ([`Error::InvalidConfig`] naming `task`), a blocked or unreachable goal
/// (the errors of [`plan`]).
pub fn shortest_path_length(map: &Map, grid: &GridConfig) -> Result<f32> {
    let TaskSpec::Fixed { start, goal, .. } = map.task() else {
        return Err(Error::InvalidConfig {
            field: "task",
            reason: format!("map `{}` has a random task: a shortest path needs a fixed start and goal", map.name()),
        });
    };
    let grid = OccupancyGrid::from_map(map, grid)?;
    Ok(plan(&grid, Vec2::new(start.x, start.y), Vec2::new(goal.x, goal.y), &PlanConfig::default())?.length)
}

/// Area (m²) of the free cells of `grid` 8-connected to the cell of `from` (0 if it is blocked).
pub fn reachable_area(grid: &OccupancyGrid, from: Vec2) -> f64 {
    let Some(start) = grid.world_to_cell(from).filter(|&c| !grid.is_occupied(c)) else { return 0.0 };
    let mut seen = vec![false; grid.width() * grid.height()];
    let mut queue = VecDeque::from([start]);
    seen[grid.index(start)] = true;
    let mut count = 0usize;
    while let Some(c) = queue.pop_front() {
        count += 1;
        for (dx, dy) in [(-1i64, -1i64), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (x, y) = (c.x as i64 + dx, c.y as i64 + dy);
            if x < 0 || y < 0 {
                continue;
            }
            let n = Cell { x: x as usize, y: y as usize };
            if grid.in_bounds(n) && !grid.is_occupied(n) && !seen[grid.index(n)] {
                seen[grid.index(n)] = true;
                queue.push_back(n);
            }
        }
    }
    let res = f64::from(grid.resolution());
    count as f64 * res * res
}

/// How far apart two paths run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PathChange {
    /// Mean distance (m) from a point of either path to the other path (symmetrised: the larger
    /// of the two directed means), with both paths resampled every 5 cm.
    pub mean_deviation: f64,
    /// Largest such distance (the Hausdorff distance, m).
    pub max_deviation: f64,
    /// Length of the new path over the reference's.
    pub length_ratio: f64,
}

/// The change from the `reference` path to `path`.
pub fn path_change(reference: &[Vec2], path: &[Vec2]) -> PathChange {
    let (a, b) = (resample(reference, 0.05), resample(path, 0.05));
    let directed = |from: &[Vec2], to: &[Vec2]| {
        let distances: Vec<f64> = from.iter().map(|&p| f64::from(distance_to_polyline(p, to))).collect();
        let mean = distances.iter().sum::<f64>() / distances.len().max(1) as f64;
        (mean, distances.iter().copied().fold(0.0, f64::max))
    };
    let ((mean_ab, max_ab), (mean_ba, max_ba)) = (directed(&a, &b), directed(&b, &a));
    let ratio = f64::from(polyline_length(path)) / f64::from(polyline_length(reference)).max(1e-9);
    PathChange { mean_deviation: mean_ab.max(mean_ba), max_deviation: max_ab.max(max_ba), length_ratio: ratio }
}

fn polyline_length(p: &[Vec2]) -> f32 {
    p.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// Points along the polyline every `step` metres, its vertices included.
fn resample(p: &[Vec2], step: f32) -> Vec<Vec2> {
    let mut out = Vec::new();
    for w in p.windows(2) {
        let n = (w[0].distance(w[1]) / step).ceil().max(1.0) as usize;
        out.extend((0..n).map(|i| w[0] + (w[1] - w[0]) * (i as f32 / n as f32)));
    }
    out.extend(p.last().copied());
    out
}

fn distance_to_polyline(q: Vec2, p: &[Vec2]) -> f32 {
    if p.len() == 1 {
        return q.distance(p[0]);
    }
    p.windows(2)
        .map(|w| {
            let d = w[1] - w[0];
            let t = ((q - w[0]).dot(d) / d.dot(d).max(1e-12)).clamp(0.0, 1.0);
            q.distance(w[0] + d * t)
        })
        .fold(f32::INFINITY, f32::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use navsim::map::{GoalPoint, MapSpec, StartPose};

    fn task_map(task: TaskSpec) -> Map {
        Map::from_spec(MapSpec::new("empty", vec![(0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (0.0, 5.0)], task), "test").unwrap()
    }

    #[test]
    fn the_shortest_path_in_an_empty_room_is_the_straight_line_and_a_random_task_is_an_error() {
        let fixed =
            TaskSpec::Fixed { start: StartPose { x: 1.0, y: 1.0, heading_deg: 0.0 }, goal: GoalPoint { x: 7.0, y: 4.0 }, clearance: 0.3 };
        let length = shortest_path_length(&task_map(fixed), &GridConfig::default()).unwrap();
        let straight = 45f32.sqrt();
        assert!((length / straight - 1.0).abs() < 0.03, "{length} vs {straight}");
        let random = TaskSpec::Random { min_distance: 3.0, clearance: 0.3 };
        let err = shortest_path_length(&task_map(random), &GridConfig::default()).unwrap_err();
        assert!(err.to_string().contains("task"), "{err}");
    }

    #[test]
    fn a_path_against_itself_has_no_change_and_a_shifted_one_its_offset() {
        let a = [Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0)];
        let same = path_change(&a, &a);
        assert_eq!((same.mean_deviation, same.max_deviation, same.length_ratio), (0.0, 0.0, 1.0));
        let shifted = path_change(&a, &[Vec2::new(0.0, 0.5), Vec2::new(4.0, 0.5)]);
        assert!((shifted.mean_deviation - 0.5).abs() < 1e-6 && (shifted.max_deviation - 0.5).abs() < 1e-6, "{shifted:?}");
    }
}

//! A* on the occupancy grid: 8-connected, octile heuristic, no corner cutting, optional
//! line-of-sight pruning of the result.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use navsim::Vec2;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::grid::{Cell, OccupancyGrid};

/// Cost of a diagonal move, in cell sides.
pub const DIAGONAL: f64 = std::f64::consts::SQRT_2;

/// The eight moves, orthogonal first (the order only breaks ties, deterministically).
const MOVES: [(i64, i64); 8] = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)];

/// The octile distance between two cells (cell sides): the exact cost on an empty 8-connected
/// grid, hence an admissible and consistent heuristic.
pub fn octile(a: Cell, b: Cell) -> f64 {
    let dx = (a.x as f64 - b.x as f64).abs();
    let dy = (a.y as f64 - b.y as f64).abs();
    dx.max(dy) + (DIAGONAL - 1.0) * dx.min(dy)
}

/// The 8-connected neighbours of `c` reachable in one move, with their move cost: free cells
/// only, and a diagonal move only when both orthogonal cells beside it are free (no corner
/// cutting). Shared by [`astar`] and the tests that compare it with other implementations.
pub fn neighbours(grid: &OccupancyGrid, c: Cell) -> impl Iterator<Item = (Cell, f64)> + '_ {
    MOVES.iter().filter_map(move |&(dx, dy)| {
        let free = |x: i64, y: i64| x >= 0 && y >= 0 && !grid.is_occupied(Cell::new(x as usize, y as usize));
        let (x, y) = (c.x as i64 + dx, c.y as i64 + dy);
        if !free(x, y) {
            return None;
        }
        if dx != 0 && dy != 0 {
            if !free(c.x as i64 + dx, c.y as i64) || !free(c.x as i64, c.y as i64 + dy) {
                return None;
            }
            Some((Cell::new(x as usize, y as usize), DIAGONAL))
        } else {
            Some((Cell::new(x as usize, y as usize), 1.0))
        }
    })
}

/// An optimal path on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// Cells from start to goal, both included.
    pub cells: Vec<Cell>,
    /// Cost in cell sides (1 per orthogonal move, √2 per diagonal move).
    pub cost: f64,
    /// Cells expanded by the search.
    pub expanded: usize,
}

/// A* from `start` to `goal`. Errors: a cell outside the grid ([`Error::OutOfGrid`], with the
/// cell's column and row), an occupied start ([`Error::StartBlocked`]) or goal
/// ([`Error::GoalBlocked`]), no path ([`Error::Unreachable`]).
pub fn astar(grid: &OccupancyGrid, start: Cell, goal: Cell) -> Result<GridPath> {
    for (what, c) in [("start", start), ("goal", goal)] {
        if !grid.in_bounds(c) {
            return Err(Error::OutOfGrid { what, x: c.x as f32, y: c.y as f32 });
        }
    }
    if grid.is_occupied(start) {
        return Err(Error::StartBlocked { x: start.x as f32, y: start.y as f32 });
    }
    if grid.is_occupied(goal) {
        return Err(Error::GoalBlocked { x: goal.x as f32, y: goal.y as f32 });
    }
    let n = grid.width() * grid.height();
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![u32::MAX; n];
    let mut closed = vec![false; n];
    // Min-heap on (f, h, insertion order): non-negative f64 bit patterns order like the values;
    // preferring small h among equal f heads for the goal, the counter makes ties deterministic.
    let mut open = BinaryHeap::new();
    let mut counter = 0u64;
    let si = grid.index(start);
    g[si] = 0.0;
    let h0 = octile(start, goal);
    open.push(Reverse((h0.to_bits(), h0.to_bits(), counter, si as u32)));
    let mut expanded = 0usize;
    while let Some(Reverse((_, _, _, ci))) = open.pop() {
        let ci = ci as usize;
        if closed[ci] {
            continue;
        }
        closed[ci] = true;
        expanded += 1;
        let c = Cell::new(ci % grid.width(), ci / grid.width());
        if c == goal {
            let mut cells = vec![c];
            let mut i = ci;
            while parent[i] != u32::MAX {
                i = parent[i] as usize;
                cells.push(Cell::new(i % grid.width(), i / grid.width()));
            }
            cells.reverse();
            return Ok(GridPath { cells, cost: g[ci], expanded });
        }
        for (nb, step) in neighbours(grid, c) {
            let ni = grid.index(nb);
            if closed[ni] {
                continue;
            }
            let tentative = g[ci] + step;
            if tentative < g[ni] {
                g[ni] = tentative;
                parent[ni] = ci as u32;
                let h = octile(nb, goal);
                counter += 1;
                open.push(Reverse(((tentative + h).to_bits(), h.to_bits(), counter, ni as u32)));
            }
        }
    }
    Err(Error::Unreachable { start_x: start.x as f32, start_y: start.y as f32, goal_x: goal.x as f32, goal_y: goal.y as f32, expanded })
}

/// Options of [`plan`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanConfig {
    /// Drop waypoints that the previous kept waypoint can see in a straight free line: fewer,
    /// longer segments that the DWA follows without zig-zags.
    pub line_of_sight: bool,
}

impl Default for PlanConfig {
    fn default() -> Self {
        PlanConfig { line_of_sight: true }
    }
}

/// A world-frame path: what [`plan`] returns (the cells A* found are a [`GridPath`]).
#[derive(Debug, Clone, PartialEq)]
pub struct WorldPath {
    /// Waypoints from the exact start to the exact goal (m).
    pub waypoints: Vec<Vec2>,
    /// Cost of the grid path (m): optimal on the grid, before pruning.
    pub grid_cost: f32,
    /// Length of the polyline through the waypoints (m).
    pub length: f32,
}

/// Plans from world point `start` to world point `goal`: A* between their cells, cell centres as
/// waypoints (the first and last replaced by the exact points), optionally pruned by line of
/// sight. Errors as [`astar`], with world coordinates.
pub fn plan(grid: &OccupancyGrid, start: Vec2, goal: Vec2, config: &PlanConfig) -> Result<WorldPath> {
    let sc = grid.world_to_cell(start).ok_or(Error::OutOfGrid { what: "start", x: start.x, y: start.y })?;
    let gc = grid.world_to_cell(goal).ok_or(Error::OutOfGrid { what: "goal", x: goal.x, y: goal.y })?;
    let path = astar(grid, sc, gc).map_err(|e| match e {
        Error::StartBlocked { .. } => Error::StartBlocked { x: start.x, y: start.y },
        Error::GoalBlocked { .. } => Error::GoalBlocked { x: goal.x, y: goal.y },
        Error::Unreachable { expanded, .. } => {
            Error::Unreachable { start_x: start.x, start_y: start.y, goal_x: goal.x, goal_y: goal.y, expanded }
        }
        other => other,
    })?;
    let mut points: Vec<Vec2> = path.cells.iter().map(|&c| grid.cell_center(c)).collect();
    let last = points.len() - 1;
    points[0] = start;
    points[last] = goal;
    let waypoints = if config.line_of_sight { prune(grid, &points) } else { points };
    let length = waypoints.windows(2).map(|w| w[0].distance(w[1])).sum();
    Ok(WorldPath { waypoints, grid_cost: path.cost as f32 * grid.resolution(), length })
}

/// Greedy line-of-sight pruning: keep a waypoint only when the last kept one cannot see the
/// next one through free cells ([`OccupancyGrid::segment_free`]).
pub fn prune(grid: &OccupancyGrid, points: &[Vec2]) -> Vec<Vec2> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let mut out = vec![points[0]];
    let mut anchor = points[0];
    for k in 1..points.len() - 1 {
        if !grid.segment_free(anchor, points[k + 1]) {
            out.push(points[k]);
            anchor = points[k];
        }
    }
    out.push(points[points.len() - 1]);
    out
}

//! The geodesic distance to a goal over the whole grid: Dijkstra from the goal with the moves and
//! costs of [`crate::astar()`] (8-connected, octile, no corner cutting).
//!
//! It is what a privileged potential needs: the distance still to travel around the static
//! obstacles from wherever the robot is, not the straight line. On a grid free of obstacles the
//! field is the octile distance between cells, which is the exact cost of the 8-connected grid
//! (it exceeds the Euclidean distance by at most 8.2 %, along 22.5° lines).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use navsim::Vec2;

use crate::astar::neighbours;
use crate::error::{Error, Result};
use crate::grid::{Cell, OccupancyGrid};

/// How far (in cells) a point in the inflation band may be from a free cell and still get a
/// distance: the robot may drive closer to a wall than the grid's inflation before it collides.
pub const MAX_SNAP_CELLS: usize = 20;

/// The geodesic distance (m) from every free cell to one goal.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceField {
    grid_width: usize,
    resolution: f32,
    goal: Vec2,
    /// Distance in metres per cell (`f32::INFINITY` where the goal cannot be reached).
    metres: Vec<f32>,
    reachable: usize,
}

impl DistanceField {
    /// Dijkstra from `goal` over `grid`. An occupied goal cell is replaced by the nearest free
    /// one (within [`MAX_SNAP_CELLS`]). Errors: a goal outside the grid, or no free cell near it.
    pub fn from_goal(grid: &OccupancyGrid, goal: Vec2) -> Result<DistanceField> {
        let cell = grid.world_to_cell(goal).ok_or(Error::OutOfGrid { what: "goal", x: goal.x, y: goal.y })?;
        let start = grid.nearest_free(cell, MAX_SNAP_CELLS).ok_or(Error::GoalBlocked { x: goal.x, y: goal.y })?;
        let n = grid.width() * grid.height();
        let mut cost = vec![f64::INFINITY; n];
        let mut done = vec![false; n];
        let mut open = BinaryHeap::new();
        let si = grid.index(start);
        cost[si] = 0.0;
        // Non-negative f64 bit patterns order like the values; the index breaks ties.
        open.push(Reverse((0f64.to_bits(), si as u32)));
        let mut reachable = 0usize;
        while let Some(Reverse((_, ci))) = open.pop() {
            let ci = ci as usize;
            if done[ci] {
                continue;
            }
            done[ci] = true;
            reachable += 1;
            let c = Cell::new(ci % grid.width(), ci / grid.width());
            for (nb, step) in neighbours(grid, c) {
                let ni = grid.index(nb);
                let tentative = cost[ci] + step;
                if tentative < cost[ni] {
                    cost[ni] = tentative;
                    open.push(Reverse((tentative.to_bits(), ni as u32)));
                }
            }
        }
        let res = grid.resolution();
        let metres = cost.iter().map(|&c| if c.is_finite() { (c * res as f64) as f32 } else { f32::INFINITY }).collect();
        Ok(DistanceField { grid_width: grid.width(), resolution: res, goal, metres, reachable })
    }

    /// The goal the field was built for.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }

    /// Number of cells from which the goal can be reached.
    pub fn reachable_cells(&self) -> usize {
        self.reachable
    }

    /// The distance (m) stored for a cell (`INFINITY` when unreachable or occupied).
    pub fn cell_distance(&self, c: Cell) -> f32 {
        self.metres[c.y * self.grid_width + c.x]
    }

    /// The geodesic distance (m) from the world point `p`: the field at `p`'s cell, or, when that
    /// cell is in the inflation band, at the nearest free cell (within [`MAX_SNAP_CELLS`]) plus the
    /// straight distance to that cell's centre. `None` outside the grid or where the goal cannot
    /// be reached from `p`.
    pub fn distance(&self, grid: &OccupancyGrid, p: Vec2) -> Option<f32> {
        let cell = grid.world_to_cell(p)?;
        let free = grid.nearest_free(cell, MAX_SNAP_CELLS)?;
        let d = self.cell_distance(free);
        if !d.is_finite() {
            return None;
        }
        let snap = if free == cell { 0.0 } else { (grid.cell_center(free) - p).length() };
        Some(d + snap)
    }

    /// Cell side (m).
    pub fn resolution(&self) -> f32 {
        self.resolution
    }
}

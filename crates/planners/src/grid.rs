//! The occupancy grid: a map rasterised into square cells, obstacles inflated so that the robot
//! can be planned as a point.

use navsim::geometry::StaticGeometry;
use navsim::map_server::OccupancyImage;
use navsim::{EnvConfig, Map, RobotConfig, Vec2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How a map is rasterised. The robot radius is not here: it is the robot's
/// ([`navsim::RobotConfig::radius`], with the map's `robot:` overrides applied).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GridConfig {
    /// Cell side (m). 5 cm keeps the 8 m × 5 m Pre-MAPs at 160 × 100 cells.
    pub resolution: f32,
    /// Extra inflation beyond the robot radius (m). navsim declares a collision when the disc
    /// touches a surface or a laser reading (measured from the robot's centre) drops below
    /// 0.2 m, so the default 0.15 m robot's centre must stay 0.2 m from every surface; 0.15 m of
    /// margin leaves it 0.1 m more for the DWA to track the path.
    pub margin: f32,
}

impl Default for GridConfig {
    fn default() -> Self {
        GridConfig { resolution: 0.05, margin: 0.15 }
    }
}

impl GridConfig {
    /// Total inflation for `robot`: a cell is occupied when its centre is nearer than the robot
    /// radius plus [`GridConfig::margin`] to a surface.
    pub fn inflation(&self, robot: &RobotConfig) -> f32 {
        robot.radius + self.margin
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return bad("grid.resolution", format!("must be > 0, got {}", self.resolution));
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return bad("grid.margin", format!("must be ≥ 0, got {}", self.margin));
        }
        Ok(())
    }

    /// Checks the fields and the robot radius the grid is inflated for.
    fn validate_for(&self, robot: &RobotConfig) -> Result<()> {
        self.validate()?;
        if !(robot.radius.is_finite() && robot.radius >= 0.0) {
            return Err(Error::InvalidConfig { field: "robot.radius", reason: format!("must be ≥ 0, got {}", robot.radius) });
        }
        Ok(())
    }
}

/// A grid cell: column `x`, row `y` (row 0 at the bottom, the map's minimum y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Cell {
    /// Column.
    pub x: usize,
    /// Row.
    pub y: usize,
}

impl Cell {
    /// Builds a cell.
    pub const fn new(x: usize, y: usize) -> Cell {
        Cell { x, y }
    }
}

/// A rectangular occupancy grid over the world, optionally with the static clearance (distance
/// to the nearest surface, not inflated) of every cell centre.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    resolution: f32,
    origin: Vec2,
    occupied: Vec<bool>,
    clearance: Option<Vec<f32>>,
}

impl OccupancyGrid {
    /// A grid from explicit cells (`occupied[y * width + x]`), e.g. for tests. `origin` is the
    /// world position of cell (0, 0)'s lower-left corner.
    pub fn from_cells(width: usize, height: usize, resolution: f32, origin: Vec2, occupied: Vec<bool>) -> Result<OccupancyGrid> {
        if width == 0 || height == 0 {
            return Err(Error::InvalidConfig { field: "grid size", reason: format!("{width} × {height} has no cells") });
        }
        if occupied.len() != width * height {
            return Err(Error::InvalidConfig {
                field: "grid cells",
                reason: format!("expected {} cells ({width} × {height}), got {}", width * height, occupied.len()),
            });
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::InvalidConfig { field: "grid.resolution", reason: format!("must be > 0, got {resolution}") });
        }
        Ok(OccupancyGrid { width, height, resolution, origin, occupied, clearance: None })
    }

    /// Rasterises a map for its own robot (navsim's default robot with the map's `robot:`
    /// overrides, as [`EnvConfig::for_map`] has it): a cell is occupied when its centre lies in
    /// an obstacle, outside the boundary, or nearer than [`GridConfig::inflation`] to any static
    /// surface. Moving obstacles are not in the grid (the DWA sees them through the laser).
    pub fn from_map(map: &Map, config: &GridConfig) -> Result<OccupancyGrid> {
        OccupancyGrid::from_geometry(&map.static_geometry(), map.bounds(), &EnvConfig::for_map(map).robot, config)
    }

    /// As [`OccupancyGrid::from_map`], from already compiled geometry (e.g. `env.geometry()`)
    /// covering `bounds` = (min, max), inflated for `robot` (e.g. `&env.config().robot`).
    pub fn from_geometry(
        geometry: &StaticGeometry,
        bounds: (Vec2, Vec2),
        robot: &RobotConfig,
        config: &GridConfig,
    ) -> Result<OccupancyGrid> {
        config.validate_for(robot)?;
        let (lo, hi) = bounds;
        let res = config.resolution;
        let width = (((hi.x - lo.x) / res).ceil() as usize).max(1);
        let height = (((hi.y - lo.y) / res).ceil() as usize).max(1);
        if width.saturating_mul(height) > 50_000_000 {
            return Err(Error::InvalidConfig { field: "grid.resolution", reason: format!("{width} × {height} cells is too many") });
        }
        let inflation = config.inflation(robot);
        let mut clearance = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let p = Vec2::new(lo.x + (x as f32 + 0.5) * res, lo.y + (y as f32 + 0.5) * res);
                clearance.push(geometry.clearance(p));
            }
        }
        let occupied = clearance.iter().map(|&c| c < inflation).collect();
        Ok(OccupancyGrid { width, height, resolution: res, origin: lo, occupied, clearance: Some(clearance) })
    }

    /// A ROS map_server occupancy image at its own resolution, one grid cell per image cell: a
    /// cell is occupied when the image has it occupied or unknown, or its centre is nearer than
    /// [`GridConfig::inflation`] to such a cell or to the image's edge. That is what
    /// [`OccupancyGrid::from_map`] gives on the map built from the image at the same resolution
    /// and origin, clearance field included, but in O(cells) (a distance transform) instead of
    /// O(cells × obstacle edges), which matters for 4000 × 4000 SLAM maps. `config.resolution`
    /// is not used: resampling would blur thin walls. `robot` is the robot the grid is inflated
    /// for, e.g. `&EnvConfig::for_map(&loaded.map).robot`.
    pub fn from_map_server(image: &OccupancyImage, robot: &RobotConfig, config: &GridConfig) -> Result<OccupancyGrid> {
        config.validate_for(robot)?;
        let clearance = image.clearance_field();
        let inflation = config.inflation(robot);
        let occupied = clearance.iter().map(|&c| c < inflation).collect();
        Ok(OccupancyGrid {
            width: image.width(),
            height: image.height(),
            resolution: image.resolution(),
            origin: image.origin(),
            occupied,
            clearance: Some(clearance),
        })
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Cell side (m).
    pub fn resolution(&self) -> f32 {
        self.resolution
    }
    /// World position of cell (0, 0)'s lower-left corner.
    pub fn origin(&self) -> Vec2 {
        self.origin
    }
    /// Row-major occupancy (`[y * width + x]`).
    pub fn cells(&self) -> &[bool] {
        &self.occupied
    }

    /// Index of a cell in [`OccupancyGrid::cells`].
    pub fn index(&self, c: Cell) -> usize {
        c.y * self.width + c.x
    }

    /// Whether the cell exists.
    pub fn in_bounds(&self, c: Cell) -> bool {
        c.x < self.width && c.y < self.height
    }

    /// Whether the cell is occupied; cells outside the grid count as occupied.
    pub fn is_occupied(&self, c: Cell) -> bool {
        !self.in_bounds(c) || self.occupied[self.index(c)]
    }

    /// Marks a cell (no-op outside the grid).
    pub fn set_occupied(&mut self, c: Cell, occupied: bool) {
        if self.in_bounds(c) {
            let i = self.index(c);
            self.occupied[i] = occupied;
        }
    }

    /// Marks every cell whose centre is within `radius` of `p` as occupied (used to add
    /// obstacles seen by the laser before replanning).
    pub fn occupy_disc(&mut self, p: Vec2, radius: f32) {
        let res = self.resolution;
        let r_cells = (radius / res).ceil() as i64 + 1;
        let cx = ((p.x - self.origin.x) / res).floor() as i64;
        let cy = ((p.y - self.origin.y) / res).floor() as i64;
        for y in (cy - r_cells)..=(cy + r_cells) {
            for x in (cx - r_cells)..=(cx + r_cells) {
                if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
                    continue;
                }
                let c = Cell::new(x as usize, y as usize);
                if self.cell_center(c).distance(p) <= radius {
                    self.set_occupied(c, true);
                }
            }
        }
    }

    /// The cell containing a world point, if any.
    pub fn world_to_cell(&self, p: Vec2) -> Option<Cell> {
        let fx = (p.x - self.origin.x) / self.resolution;
        let fy = (p.y - self.origin.y) / self.resolution;
        if !(fx.is_finite() && fy.is_finite()) || fx < 0.0 || fy < 0.0 {
            return None;
        }
        let c = Cell::new(fx as usize, fy as usize);
        self.in_bounds(c).then_some(c)
    }

    /// World position of a cell's centre.
    pub fn cell_center(&self, c: Cell) -> Vec2 {
        Vec2::new(self.origin.x + (c.x as f32 + 0.5) * self.resolution, self.origin.y + (c.y as f32 + 0.5) * self.resolution)
    }

    /// A conservative lower bound on the static clearance at `p` (m), from the stored cell-centre
    /// clearance minus half a cell diagonal (clearance is 1-Lipschitz). `None` for grids built
    /// without geometry; `Some(0.0)` outside the grid.
    pub fn static_clearance(&self, p: Vec2) -> Option<f32> {
        let field = self.clearance.as_ref()?;
        Some(match self.world_to_cell(p) {
            Some(c) => field[self.index(c)] - self.resolution * std::f32::consts::FRAC_1_SQRT_2,
            None => 0.0,
        })
    }

    /// The free cell nearest to `c` (breadth-first, 8-connected), within `max_radius` cells.
    /// Used to restart planning when the robot has drifted into the inflation band.
    pub fn nearest_free(&self, c: Cell, max_radius: usize) -> Option<Cell> {
        if !self.in_bounds(c) {
            return None;
        }
        if !self.is_occupied(c) {
            return Some(c);
        }
        // Rings of growing Chebyshev radius; within a ring the nearest centre wins, ties broken
        // by scan order so the result is deterministic.
        for r in 1..=max_radius as i64 {
            let mut best: Option<(i64, Cell)> = None;
            for dy in -r..=r {
                for dx in -r..=r {
                    if dx.abs() != r && dy.abs() != r {
                        continue;
                    }
                    let (x, y) = (c.x as i64 + dx, c.y as i64 + dy);
                    if x < 0 || y < 0 {
                        continue;
                    }
                    let n = Cell::new(x as usize, y as usize);
                    if self.in_bounds(n) && !self.is_occupied(n) {
                        let d2 = dx * dx + dy * dy;
                        if best.is_none_or(|(b, _)| d2 < b) {
                            best = Some((d2, n));
                        }
                    }
                }
            }
            if let Some((_, n)) = best {
                return Some(n);
            }
        }
        None
    }

    /// Whether the straight segment `a → b` (world coordinates) crosses only free cells. Every
    /// cell the segment touches is tested (a supercover walk); where it passes exactly through a
    /// cell corner both side cells must be free, so diagonal corner cutting is refused too.
    pub fn segment_free(&self, a: Vec2, b: Vec2) -> bool {
        let res = self.resolution;
        let (ax, ay) = ((a.x - self.origin.x) / res, (a.y - self.origin.y) / res);
        let (bx, by) = ((b.x - self.origin.x) / res, (b.y - self.origin.y) / res);
        if !(ax.is_finite() && ay.is_finite() && bx.is_finite() && by.is_finite()) {
            return false;
        }
        let (mut cx, mut cy) = (ax.floor() as i64, ay.floor() as i64);
        let (ex, ey) = (bx.floor() as i64, by.floor() as i64);
        let free = |x: i64, y: i64| x >= 0 && y >= 0 && !self.is_occupied(Cell::new(x as usize, y as usize));
        let (dx, dy) = (bx - ax, by - ay);
        let sx: i64 = if dx > 0.0 { 1 } else { -1 };
        let sy: i64 = if dy > 0.0 { 1 } else { -1 };
        let t_delta_x = if dx != 0.0 { 1.0 / dx.abs() } else { f32::INFINITY };
        let t_delta_y = if dy != 0.0 { 1.0 / dy.abs() } else { f32::INFINITY };
        let mut t_max_x = if dx > 0.0 {
            (cx as f32 + 1.0 - ax) / dx
        } else if dx < 0.0 {
            (cx as f32 - ax) / dx
        } else {
            f32::INFINITY
        };
        let mut t_max_y = if dy > 0.0 {
            (cy as f32 + 1.0 - ay) / dy
        } else if dy < 0.0 {
            (cy as f32 - ay) / dy
        } else {
            f32::INFINITY
        };
        let limit = (ex - cx).abs() + (ey - cy).abs() + 2;
        for _ in 0..=limit {
            if !free(cx, cy) {
                return false;
            }
            if cx == ex && cy == ey {
                return true;
            }
            if (t_max_x - t_max_y).abs() < 1e-6 {
                // Through a corner: both side cells must be free.
                if !free(cx + sx, cy) || !free(cx, cy + sy) {
                    return false;
                }
                cx += sx;
                cy += sy;
                t_max_x += t_delta_x;
                t_max_y += t_delta_y;
            } else if t_max_x < t_max_y {
                cx += sx;
                t_max_x += t_delta_x;
            } else {
                cy += sy;
                t_max_y += t_delta_y;
            }
        }
        // Rounding walked past the end cell: treat as blocked rather than guess.
        false
    }
}

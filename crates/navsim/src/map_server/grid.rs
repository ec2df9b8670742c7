//! The classified occupancy grid: cells, merged obstacle boxes, the clearance field and
//! reachability of the robot disc.

use super::image::DecodedImage;
use super::yaml::{MapMode, MapYaml};
use super::MAX_SIDE;
use crate::error::{Error, Result};
use crate::geometry::Vec2;
use crate::map::Obstacle;

/// The state of one cell of an [`OccupancyImage`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellState {
    /// Known free space.
    Free,
    /// An obstacle.
    Occupied,
    /// Never observed; navsim treats it as an obstacle.
    Unknown,
}

impl CellState {
    /// Occupied or unknown: what becomes an obstacle.
    pub fn is_blocked(self) -> bool {
        self != CellState::Free
    }
}

/// A rectangle of cells: columns `x..x + width`, rows `y..y + height` (row 0 at the bottom).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CellRect {
    /// First column.
    pub x: usize,
    /// First row (from the bottom).
    pub y: usize,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

/// A map_server occupancy grid in the map frame: cell `(x, y)` (row 0 at the bottom, i.e. the
/// image's last row) covers `origin + [x, x + 1) × [y, y + 1) · resolution`.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyImage {
    width: usize,
    height: usize,
    resolution: f32,
    origin: Vec2,
    cells: Vec<CellState>,
}

impl OccupancyImage {
    /// A grid from explicit cells (`cells[y * width + x]`, row 0 at the bottom), e.g. for tests.
    pub fn from_cells(width: usize, height: usize, resolution: f32, origin: Vec2, cells: Vec<CellState>) -> Result<OccupancyImage> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return bad("occupancy.width/height", format!("{width} × {height} must be between 1 and {MAX_SIDE} a side"));
        }
        if cells.len() != width * height {
            return bad("occupancy.cells", format!("expected {} cells ({width} × {height}), got {}", width * height, cells.len()));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return bad("occupancy.resolution", format!("must be > 0, got {resolution}"));
        }
        if !(origin.x.is_finite() && origin.y.is_finite()) {
            return bad("occupancy.origin", "must be finite".into());
        }
        Ok(OccupancyImage { width, height, resolution, origin, cells })
    }

    /// Classifies a decoded image with a YAML file's thresholds, negation and mode.
    pub fn from_image(image: &DecodedImage, yaml: &MapYaml) -> OccupancyImage {
        let (w, h) = (image.width, image.height);
        let mut cells = Vec::with_capacity(w * h);
        for y in 0..h {
            let row = h - 1 - y; // image row 0 is the top
            for x in 0..w {
                let i = row * w + x;
                let opaque = image.opaque.as_ref().is_none_or(|o| o[i]);
                cells.push(classify(image, i, opaque, yaml));
            }
        }
        OccupancyImage {
            width: w,
            height: h,
            resolution: yaml.resolution as f32,
            origin: Vec2::new(yaml.origin[0] as f32, yaml.origin[1] as f32),
            cells,
        }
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
    /// Map-frame position of cell (0, 0)'s lower-left corner (the YAML's origin).
    pub fn origin(&self) -> Vec2 {
        self.origin
    }
    /// Row-major cells, `[y * width + x]`, row 0 at the bottom.
    pub fn cells(&self) -> &[CellState] {
        &self.cells
    }
    /// The cell at column `x`, row `y` (from the bottom), if it exists.
    pub fn get(&self, x: usize, y: usize) -> Option<CellState> {
        (x < self.width && y < self.height).then(|| self.cells[y * self.width + x])
    }
    /// Whether the cell is occupied or unknown; cells outside the image count as blocked.
    pub fn is_blocked(&self, x: usize, y: usize) -> bool {
        self.get(x, y).is_none_or(CellState::is_blocked)
    }
    /// How many cells are in `state`.
    pub fn count(&self, state: CellState) -> usize {
        self.cells.iter().filter(|&&c| c == state).count()
    }
    /// Map-frame centre of a cell.
    pub fn cell_center(&self, x: usize, y: usize) -> Vec2 {
        let res = f64::from(self.resolution);
        Vec2::new((f64::from(self.origin.x) + (x as f64 + 0.5) * res) as f32, (f64::from(self.origin.y) + (y as f64 + 0.5) * res) as f32)
    }
    /// The cell `(x, y)` containing a map-frame point, if any.
    pub fn world_to_cell(&self, p: Vec2) -> Option<(usize, usize)> {
        let fx = (f64::from(p.x) - f64::from(self.origin.x)) / f64::from(self.resolution);
        let fy = (f64::from(p.y) - f64::from(self.origin.y)) / f64::from(self.resolution);
        if !(fx.is_finite() && fy.is_finite()) || fx < 0.0 || fy < 0.0 {
            return None;
        }
        let (x, y) = (fx as usize, fy as usize);
        (x < self.width && y < self.height).then_some((x, y))
    }
    /// The image's extent `(min, max)` in the map frame: the map's boundary.
    pub fn extent(&self) -> (Vec2, Vec2) {
        let corner = |cx: usize, cy: usize| {
            let res = f64::from(self.resolution);
            Vec2::new((f64::from(self.origin.x) + cx as f64 * res) as f32, (f64::from(self.origin.y) + cy as f64 * res) as f32)
        };
        (corner(0, 0), corner(self.width, self.height))
    }

    /// The blocked (occupied or unknown) cells as disjoint rectangles covering exactly them.
    ///
    /// Greedy: from the lowest, then leftmost uncovered blocked cell, the larger of the
    /// rectangle grown right-then-up and the one grown up-then-right. Not minimal (that is
    /// NP-hard for rectangles with holes, and not needed), but walls become one box per straight
    /// piece.
    pub fn blocked_rects(&self) -> Vec<CellRect> {
        self.merge_rects(usize::MAX).unwrap_or_default()
    }

    /// The greedy merge of [`OccupancyImage::blocked_rects`]; `Err(limit + 1)` as soon as it
    /// needs more than `limit` rectangles (noise images would otherwise allocate millions).
    pub(super) fn merge_rects(&self, limit: usize) -> std::result::Result<Vec<CellRect>, usize> {
        let (w, h) = (self.width, self.height);
        // Blocked and not yet in a rectangle.
        let mut todo: Vec<bool> = self.cells.iter().map(|c| c.is_blocked()).collect();
        let open = |todo: &[bool], x: usize, y: usize| todo[y * w + x];
        let mut rects = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if !open(&todo, x, y) {
                    continue;
                }
                // Right, then up.
                let mut x1 = x + 1;
                while x1 < w && open(&todo, x1, y) {
                    x1 += 1;
                }
                let mut y1 = y + 1;
                while y1 < h && (x..x1).all(|xx| open(&todo, xx, y1)) {
                    y1 += 1;
                }
                let a = CellRect { x, y, width: x1 - x, height: y1 - y };
                // Up, then right.
                let mut y2 = y + 1;
                while y2 < h && open(&todo, x, y2) {
                    y2 += 1;
                }
                let mut x2 = x + 1;
                while x2 < w && (y..y2).all(|yy| open(&todo, x2, yy)) {
                    x2 += 1;
                }
                let b = CellRect { x, y, width: x2 - x, height: y2 - y };
                let r = if b.width * b.height > a.width * a.height { b } else { a };
                for yy in r.y..r.y + r.height {
                    todo[yy * w + r.x..yy * w + r.x + r.width].fill(false);
                }
                rects.push(r);
                if rects.len() > limit {
                    return Err(rects.len());
                }
            }
        }
        Ok(rects)
    }

    /// [`OccupancyImage::blocked_rects`] as map-frame [`Obstacle::Box`]es.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        self.rects_to_obstacles(&self.blocked_rects())
    }

    pub(super) fn rects_to_obstacles(&self, rects: &[CellRect]) -> Vec<Obstacle> {
        let (res, ox, oy) = (f64::from(self.resolution), f64::from(self.origin.x), f64::from(self.origin.y));
        rects
            .iter()
            .map(|r| {
                let (hw, hh) = (r.width as f64 * 0.5, r.height as f64 * 0.5);
                Obstacle::Box {
                    center: ((ox + (r.x as f64 + hw) * res) as f32, (oy + (r.y as f64 + hh) * res) as f32),
                    half_extents: ((hw * res) as f32, (hh * res) as f32),
                    rotation_deg: 0.0,
                }
            })
            .collect()
    }

    /// Signed clearance (m) of every cell centre (`[y * width + x]`): the exact distance to the
    /// nearest blocked cell (a square) or the image's edge for free cells, minus the distance to
    /// the nearest free cell or the edge for blocked ones. It equals what
    /// [`StaticGeometry::clearance`](crate::geometry::StaticGeometry::clearance) gives at free cell
    /// centres of the map built from this image, in O(cells) (two distance-transform passes).
    pub fn clearance_field(&self) -> Vec<f32> {
        let (w, h) = (self.width, self.height);
        let res = f64::from(self.resolution);
        let edge = |i: usize| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            (x + 0.5).min(w as f64 - x - 0.5).min(y + 0.5).min(h as f64 - y - 0.5)
        };
        let mut out = vec![0f32; w * h];
        // One transform at a time: each is 8 bytes a cell (128 MiB at 4096²).
        for blocked_side in [false, true] {
            let sites: Vec<bool> = self.cells.iter().map(|c| c.is_blocked() != blocked_side).collect();
            let d2 = square_distance_transform(w, h, &sites);
            for (i, o) in out.iter_mut().enumerate() {
                if self.cells[i].is_blocked() == blocked_side {
                    let d = (d2[i].sqrt().min(edge(i)) * res) as f32;
                    *o = if blocked_side { -d } else { d };
                }
            }
        }
        out
    }
}

fn classify(image: &DecodedImage, i: usize, opaque: bool, yaml: &MapYaml) -> CellState {
    let by_thresholds = |p: f64| {
        if p > yaml.occupied_thresh {
            CellState::Occupied
        } else if p < yaml.free_thresh {
            CellState::Free
        } else {
            CellState::Unknown
        }
    };
    match yaml.mode {
        MapMode::Trinary => by_thresholds(image.occupancy(i, yaml.negate)),
        MapMode::Scale if !opaque => CellState::Unknown,
        MapMode::Scale => by_thresholds(image.occupancy(i, yaml.negate)),
        MapMode::Raw => {
            // The raw 8-bit value (ROS 1 negates it first), rounded from deeper images.
            let shade = f64::from(image.sums[i]) / f64::from(image.maxval * image.channels);
            let shade = if yaml.negate { 1.0 - shade } else { shade };
            let v = (shade * 255.0).round();
            if v > 100.0 {
                CellState::Unknown
            } else {
                by_thresholds(v / 100.0)
            }
        }
    }
}

/// For every cell centre, the squared distance (in cells) to the nearest `site` cell's square
/// (0 on sites, infinity without sites). Separable: per column the nearest site, then per row
/// the lower envelope of parabolas (Felzenszwalb & Huttenlocher 2012). The distance from a
/// centre to a square `k` cells away along an axis is `k − ½` (0 for `k = 0`), so the row pass
/// queries the envelope half a cell to either side.
fn square_distance_transform(w: usize, h: usize, site: &[bool]) -> Vec<f64> {
    let f = |k: f64| if k == 0.0 { 0.0 } else { (k - 0.5).powi(2) };
    // Column pass, swept row by row (cache-friendly): first the distance to the nearest site at
    // or below, then at or above, then g = f(distance).
    let mut g = vec![f64::INFINITY; w * h];
    let mut last = vec![f64::NAN; w];
    for y in 0..h {
        let cells = site[y * w..(y + 1) * w].iter().zip(&mut g[y * w..(y + 1) * w]);
        for ((&is_site, gv), l) in cells.zip(last.iter_mut()) {
            if is_site {
                *l = y as f64;
            }
            if !l.is_nan() {
                *gv = y as f64 - *l;
            }
        }
    }
    last.fill(f64::NAN);
    for y in (0..h).rev() {
        let cells = site[y * w..(y + 1) * w].iter().zip(&mut g[y * w..(y + 1) * w]);
        for ((&is_site, gv), l) in cells.zip(last.iter_mut()) {
            if is_site {
                *l = y as f64;
            }
            let k = if l.is_nan() { *gv } else { gv.min(*l - y as f64) };
            *gv = if k.is_finite() { f(k) } else { f64::INFINITY };
        }
    }
    // Row pass, in place.
    let mut row = vec![0f64; w];
    let mut v = vec![0usize; w];
    let mut z = vec![0f64; w + 1];
    let mut envelope = vec![f64::INFINITY; w + 1];
    for y in 0..h {
        row.copy_from_slice(&g[y * w..(y + 1) * w]);
        // Lower envelope of the parabolas (q − s)² + row[s] over the sites with a finite value.
        let mut k: isize = -1;
        for s in (0..w).filter(|&s| row[s].is_finite()) {
            let sf = s as f64;
            loop {
                if k < 0 {
                    k = 0;
                    v[0] = s;
                    z[0] = f64::NEG_INFINITY;
                    z[1] = f64::INFINITY;
                    break;
                }
                let p = v[k as usize];
                let pf = p as f64;
                let cross = ((row[s] + sf * sf) - (row[p] + pf * pf)) / (2.0 * sf - 2.0 * pf);
                if cross <= z[k as usize] {
                    k -= 1;
                } else {
                    k += 1;
                    v[k as usize] = s;
                    z[k as usize] = cross;
                    z[k as usize + 1] = f64::INFINITY;
                    break;
                }
            }
        }
        // envelope[j] = min over sites of (j − ½ − s)² + row[s], j = 0..=w (ascending queries).
        if k < 0 {
            continue; // no site in reach of this row: g stays infinite
        }
        let mut j = 0usize;
        for (qi, e) in envelope.iter_mut().enumerate() {
            let q = qi as f64 - 0.5;
            while z[j + 1] < q {
                j += 1;
            }
            let d = q - v[j] as f64;
            *e = d * d + row[v[j]];
        }
        for x in 0..w {
            g[y * w + x] = row[x].min(envelope[x]).min(envelope[x + 1]);
        }
    }
    g
}

/// Why no start–goal pair of a random task fits the image, if that is certain: no cell centre
/// within `res/√2` of the clearance (clearance is 1-Lipschitz), or those cells spanning less
/// than `min_distance`.
pub(super) fn random_task_impossible(occupancy: &OccupancyImage, min_distance: f32, clearance: f32) -> Option<(&'static str, String)> {
    let need = clearance - occupancy.resolution * std::f32::consts::FRAC_1_SQRT_2;
    let field = occupancy.clearance_field();
    let (mut lo, mut hi) = (Vec2::new(f32::INFINITY, f32::INFINITY), Vec2::new(f32::NEG_INFINITY, f32::NEG_INFINITY));
    for (i, &c) in field.iter().enumerate() {
        if c >= need && !occupancy.cells[i].is_blocked() {
            let p = occupancy.cell_center(i % occupancy.width, i / occupancy.width);
            (lo, hi) = (Vec2::new(lo.x.min(p.x), lo.y.min(p.y)), Vec2::new(hi.x.max(p.x), hi.y.max(p.y)));
        }
    }
    if lo.x > hi.x {
        return Some(("task.clearance", format!("no free cell of the image has {clearance} m of clearance")));
    }
    let span = lo.distance(hi) + 2.0 * occupancy.resolution;
    (span < min_distance).then(|| {
        (
            "task.min_distance",
            format!("the cells with {clearance} m of clearance span {span:.3} m, less than min_distance {min_distance} m"),
        )
    })
}

/// Whether a disc of `radius` can move from `start` to `goal` through the image. A cell whose
/// centre clearance is below `radius − res/√2` holds no point with clearance `radius` (clearance
/// is 1-Lipschitz), and a continuous path crosses an 8-connected chain of cells, so `false` is a
/// proof that the task is impossible; `true` may still hide a passage a hair too narrow.
pub(super) fn reachable(occupancy: &OccupancyImage, start: Vec2, goal: Vec2, radius: f32) -> bool {
    let (Some(s), Some(g)) = (occupancy.world_to_cell(start), occupancy.world_to_cell(goal)) else { return false };
    let clearance = occupancy.clearance_field();
    let need = radius - occupancy.resolution * std::f32::consts::FRAC_1_SQRT_2;
    let passable = |i: usize| !occupancy.cells[i].is_blocked() && clearance[i] >= need;
    grid_path_exists(occupancy.width, occupancy.height, s, g, passable)
}

/// Whether an 8-connected chain of `passable` cells (`[y * width + x]`) joins cell `start` to
/// cell `goal` (the goal cell itself need not be passable). Breadth-first, O(cells).
pub(crate) fn grid_path_exists(
    width: usize,
    height: usize,
    start: (usize, usize),
    goal: (usize, usize),
    passable: impl Fn(usize) -> bool,
) -> bool {
    let (w, h, s, g) = (width, height, start, goal);
    let mut seen = vec![false; w * h];
    let mut queue = std::collections::VecDeque::from([s]);
    seen[s.1 * w + s.0] = true;
    while let Some((x, y)) = queue.pop_front() {
        if (x, y) == g {
            return true;
        }
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    continue;
                }
                let i = ny as usize * w + nx as usize;
                if !seen[i] && (passable(i) || (nx as usize, ny as usize) == g) {
                    seen[i] = true;
                    queue.push_back((nx as usize, ny as usize));
                }
            }
        }
    }
    false
}

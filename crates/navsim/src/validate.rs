//! Checks beyond what [`Map::from_spec`] enforces, for `maps validate`: they prove a map unusable
//! rather than malformed, so loading does not run them (a map that loads today keeps loading).

use crate::error::{Error, Result};
use crate::geometry::Vec2;
use crate::map::{Map, TaskSpec};
use crate::map_server::grid_path_exists;
use crate::robot::RobotConfig;

/// Finest grid [`reachability`] uses (m per cell).
pub const REACHABILITY_RESOLUTION: f32 = 0.02;

/// Upper bound on clearance evaluations × static segments in [`reachability`] (about 25 ms on one
/// core, so `maps validate` of a 20,000-vertex map stays under 0.1 s); a map with more
/// edges gets a coarser grid (a weaker, still sound check) instead of a slow one.
const REACHABILITY_WORK: f64 = 2e7;

/// Checks that the robot disc (the map's `robot.radius`, or the default) can drive from a fixed
/// task's start to its goal past the static obstacles, as the map_server loader checks its maps.
/// Random tasks and moving obstacles are not checked (a mover only blocks a passage for a while).
///
/// The check grids the map's bounds (cells of [`REACHABILITY_RESOLUTION`], coarser on maps with
/// very many edges) and keeps the cells whose centre's clearance is at least `radius − res/√2`:
/// clearance is 1-Lipschitz, so any other cell holds no point the disc's centre can occupy, and
/// a continuous path crosses an 8-connected chain of cells. An error is therefore a proof that no
/// path exists; `Ok` may still hide a passage a hair too narrow.
///
/// Errors are [`Error::InvalidMap`] naming the map's origin and the field `task.goal`.
///
/// ```
/// for name in navsim::builtin::NAMES {
///     let map = navsim::builtin::map(name)?;
///     let _verdict = navsim::validate::reachability(&map);
/// }
/// # Ok::<(), navsim::Error>(())
/// ```
pub fn reachability(map: &Map) -> Result<()> {
    let TaskSpec::Fixed { start, goal, .. } = map.task() else { return Ok(()) };
    let radius = RobotConfig::default().with_overrides(map.spec().robot.as_ref()).radius;
    let geometry = map.static_geometry();
    let (lo, hi) = map.bounds();
    let (sx, sy) = (f64::from(hi.x - lo.x), f64::from(hi.y - lo.y));
    let segments = (geometry.primitives.segments.len() + geometry.primitives.circles.r.len()).max(1) as f64;
    let coarsest_for_budget = (sx * sy * segments / REACHABILITY_WORK).sqrt();
    let res = f64::from(REACHABILITY_RESOLUTION).max(coarsest_for_budget);
    let (w, h) = (((sx / res).ceil() as usize).max(1), ((sy / res).ceil() as usize).max(1));
    let cell_of = |p: Vec2| {
        let x = ((f64::from(p.x - lo.x) / res) as usize).min(w - 1);
        let y = ((f64::from(p.y - lo.y) / res) as usize).min(h - 1);
        (x, y)
    };
    let need = radius - (res * std::f64::consts::FRAC_1_SQRT_2) as f32;
    let passable: Vec<bool> = (0..w * h)
        .map(|i| {
            let c =
                Vec2::new((f64::from(lo.x) + ((i % w) as f64 + 0.5) * res) as f32, (f64::from(lo.y) + ((i / w) as f64 + 0.5) * res) as f32);
            geometry.clearance(c) >= need
        })
        .collect();
    let (s, g) = (Vec2::new(start.x, start.y), Vec2::new(goal.x, goal.y));
    if grid_path_exists(w, h, cell_of(s), cell_of(g), |i| passable[i]) {
        return Ok(());
    }
    Err(Error::InvalidMap {
        file: map.origin().to_string(),
        field: "task.goal".into(),
        reason: format!(
            "({:.3}, {:.3}) cannot be reached from the start ({:.3}, {:.3}) by a robot of radius {radius} m: \
             no passage past the static obstacles has that clearance",
            g.x, g.y, s.x, s.y
        ),
    })
}

impl Map {
    /// [`reachability`]: whether the robot disc can reach a fixed goal from the start.
    pub fn check_reachable(&self) -> Result<()> {
        reachability(self)
    }
}

//! Clutter: rotated boxes, discs, convex polygons and short walls scattered over the floor.

use navsim::map::Obstacle;
use navsim::Vec2;
use rand::Rng;

use crate::layout::Layout;
use crate::shapes::{cm, cm_point, deci_deg, unit, Footprint};

/// Clutter keeps this far (m) from start and goal.
const END_CLEARANCE: f32 = 0.6;
/// Positions tried per item before giving the candidate up.
const TRIES: usize = 60;

/// Adds `count` clutter items to `layout`, or `None` when one does not fit.
pub(crate) fn place_clutter(layout: &mut Layout, count: usize, rng: &mut impl Rng) -> Option<()> {
    let (lo, hi) = navsim::geometry::bounds(&layout.room.boundary);
    for _ in 0..count {
        let kind = rng.random_range(0..4);
        let placed = (0..TRIES).find_map(|_| {
            let at = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
            let item = draw_item(kind, at, rng)?;
            layout.fits(&[Footprint::of(&item)], END_CLEARANCE).then_some(item)
        })?;
        layout.push_group(vec![placed]);
    }
    Some(())
}

/// One item of `kind` centred at `at`, rounded; `None` if rounding spoilt a polygon's convexity.
fn draw_item(kind: u32, at: Vec2, rng: &mut impl Rng) -> Option<Obstacle> {
    let center = cm_point(at);
    Some(match kind {
        0 => Obstacle::Box {
            center,
            half_extents: (cm(rng.random_range(0.15..0.5)), cm(rng.random_range(0.15..0.35))),
            rotation_deg: deci_deg(rng.random_range(0.0..180.0)),
        },
        1 => Obstacle::Circle { center, radius: cm(rng.random_range(0.15..0.4)) },
        2 => {
            // 5 or 6 vertices on an ellipse, angles jittered: always convex before rounding.
            let n = rng.random_range(5..=6);
            let (a, b) = (rng.random_range(0.25..0.5f32), rng.random_range(0.2..0.4f32));
            let turn = rng.random_range(0.0..std::f32::consts::PI);
            let step = std::f32::consts::TAU / n as f32;
            let points: Vec<(f32, f32)> = (0..n)
                .map(|k| {
                    let phi = k as f32 * step + rng.random_range(-0.2..0.2) * step;
                    cm_point(at + Vec2::new(a * phi.cos(), b * phi.sin()).rotated(turn))
                })
                .collect();
            let pts: Vec<Vec2> = points.iter().map(|&p| Vec2::from(p)).collect();
            if !navsim::geometry::is_strictly_convex(&pts) {
                return None;
            }
            Obstacle::Polygon { points }
        }
        _ => {
            let half = unit(rng.random_range(0.0..std::f32::consts::PI)) * (rng.random_range(0.6..1.4) / 2.0);
            Obstacle::Wall { from: cm_point(at - half), to: cm_point(at + half), thickness: cm(rng.random_range(0.1..0.2)) }
        }
    })
}

//! Traps for the greedy controller: U-shapes (three walls) and V-shaped dead ends (two walls
//! meeting at an apex), their opening toward the start, centred near the start–goal line, so
//! that heading for the goal leads into them.

use navsim::map::Obstacle;
use navsim::Vec2;
use rand::Rng;

use crate::layout::Layout;
use crate::shapes::{cm_point, normalized, perp, unit, Footprint};

/// Which shape a trap has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TrapKind {
    /// Back wall and two side walls.
    U,
    /// Two walls meeting at an apex.
    V,
}

/// Trap mouth width (m): from a little wider than the robot's avoid range to the paper's V.
const WIDTH: (f32, f32) = (1.2, 2.4);
/// Largest offset of a trap's centre from the start–goal line, as a fraction of its width.
const OFFSET: f32 = 0.45;
/// Wall thickness (m), as the paper's maps.
const THICKNESS: f32 = 0.15;
/// Traps keep this far (m) from start and goal, so the Gazebo start noise (≤ 0.5 m a side)
/// does not start the robot in a mouth and the goal is never tucked behind one.
const END_CLEARANCE: f32 = 0.8;
/// Where trap centres go, as fractions of the way from start to goal.
const WINDOW: (f32, f32) = (0.3, 0.75);
/// The shallowest U (m).
const MIN_DEPTH: f32 = 0.8;
/// Placements tried per trap before giving the candidate up.
const TRIES: usize = 100;

/// Adds one trap to `layout`, or `None` when it does not fit. Traps and the mover go in order
/// along the line: each beyond the last, leaving `reserve` metres of the window for the rest
/// ([`Layout::draw_along`]).
pub(crate) fn place_trap(layout: &mut Layout, reserve: f32, rng: &mut impl Rng) -> Option<TrapKind> {
    let length = layout.room.start.distance(layout.room.goal);
    let kind = if rng.random_bool(0.5) { TrapKind::U } else { TrapKind::V };
    let (walls, t, depth) = (0..TRIES).find_map(|_| {
        let depth = match kind {
            TrapKind::U => rng.random_range(MIN_DEPTH..1.4),
            TrapKind::V => rng.random_range(0.9..1.6),
        };
        let t = layout.draw_along(WINDOW, depth / 2.0 + THICKNESS, layout.gap, reserve, rng)?;
        let walls = draw_trap(layout, kind, t, depth, rng);
        let footprints: Vec<Footprint> = walls.iter().map(Footprint::of).collect();
        layout.fits(&footprints, END_CLEARANCE).then_some((walls, t, depth))
    })?;
    layout.push_group(walls);
    layout.advance(t * length + depth / 2.0 + THICKNESS, layout.gap);
    Some(kind)
}

/// The walls of a trap `depth` deep centred `t` of the way along the line.
fn draw_trap(layout: &Layout, kind: TrapKind, t: f32, depth: f32, rng: &mut impl Rng) -> Vec<Obstacle> {
    let width = rng.random_range(WIDTH.0..WIDTH.1);
    // The line always enters the mouth, but off its middle the greedy controller's wall
    // avoidance may slide it out again: traps catch it often, not always.
    let offset = rng.random_range(-OFFSET..OFFSET) * width;
    let center = layout.along(t, offset);
    // The axis points from the trap to the start (its opening), turned by up to ±10°.
    let to_start = normalized(layout.room.start - center);
    let u = unit(to_start.y.atan2(to_start.x) + rng.random_range(-10f32..10.0).to_radians());
    let v = perp(u);
    let wall = |from: Vec2, to: Vec2| Obstacle::Wall { from: cm_point(from), to: cm_point(to), thickness: THICKNESS };
    match kind {
        TrapKind::U => {
            let back = center - u * (depth / 2.0);
            let (left, right) = (back + v * (width / 2.0), back - v * (width / 2.0));
            vec![wall(left, right), wall(left, left + u * depth), wall(right, right + u * depth)]
        }
        TrapKind::V => {
            let apex = center - u * (depth / 2.0);
            let mouth = apex + u * depth;
            vec![wall(apex, mouth + v * (width / 2.0)), wall(apex, mouth - v * (width / 2.0))]
        }
    }
}

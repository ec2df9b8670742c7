//! The moving obstacle: a disc on a ping-pong path across the start–goal line.

use navsim::map::{MovingObstacle, MovingShape, PathMode};
use navsim::Vec2;
use rand::Rng;

use crate::layout::{Layout, MOVER_GAP_CAP};
use crate::shapes::{cm, cm_point, normalized, perp, unit, Footprint};

/// The mover's path keeps this far (m) from start and goal: navsim needs only the task's
/// clearance (0.3 m) with a random phase, but a mover that grazes the start ends episodes before
/// they begin.
const END_CLEARANCE: f32 = 1.0;
/// The mover keeps this far (m) from the walls.
const WALL_MARGIN: f32 = 0.1;
/// Where the path crosses the line, as fractions of the way from start to goal.
const WINDOW: (f32, f32) = (0.3, 0.7);
/// How far (m) the tilt of the path moves it along the line near the line.
const TILT_ALLOWANCE: f32 = 0.2;
/// Placements tried before giving the candidate up.
const TRIES: usize = 100;

/// Draws the mover and records its swept path in `layout`, leaving `reserve` metres of the
/// window for the items after it (see [`place_trap`](crate::traps::place_trap)), or `None`
/// when none fits.
pub(crate) fn place_mover(layout: &mut Layout, speed: f32, reserve: f32, rng: &mut impl Rng) -> Option<MovingObstacle> {
    let radius = cm(rng.random_range(0.25..0.35));
    let length = layout.room.start.distance(layout.room.goal);
    for _ in 0..TRIES {
        // Its half-width along the line, tilt included.
        let half = radius + TILT_ALLOWANCE;
        let t = layout.draw_along(WINDOW, half, MOVER_GAP_CAP, reserve, rng)?;
        let crossing = layout.along(t, 0.0);
        let line = normalized(layout.room.goal - layout.room.start);
        let n = perp(line);
        let dir = unit(n.y.atan2(n.x) + rng.random_range(-15f32..15.0).to_radians());
        // Each half of the path runs 1–2.5 m, stopping short of walls and obstacles.
        let reach = |sign: f32| free_run(layout, crossing, dir * sign, radius);
        let (a_max, b_max) = (reach(1.0), reach(-1.0));
        let (a_len, b_len) = (rng.random_range(1.0..2.5f32).min(a_max), rng.random_range(1.0..2.5f32).min(b_max));

        if a_len < 0.8 || b_len < 0.8 {
            continue;
        }
        let (a, b) = (cm_point(crossing + dir * a_len), cm_point(crossing - dir * b_len));
        let swept = Footprint::capsule(Vec2::from(a), Vec2::from(b), radius);
        if layout.mover_fits(&swept, END_CLEARANCE) {
            layout.mover = Some(swept);
            layout.advance(t * length + half, MOVER_GAP_CAP);
            return Some(MovingObstacle {
                shape: MovingShape::Circle { radius },
                path: vec![a, b],
                speed,
                mode: PathMode::PingPong,
                phase: 0.0,
            });
        }
    }
    None
}

/// How far (m, ≤ 3) from `from` along unit `dir` the disc stays clear (0 if it is not clear at
/// `from`), in 5 cm steps: 0.1 m from the walls, the mover's gap from obstacles.
fn free_run(layout: &Layout, from: Vec2, dir: Vec2, radius: f32) -> f32 {
    if !layout.disc_clear(from, radius, WALL_MARGIN) {
        return 0.0;
    }
    let mut s = 0.0;
    while s < 3.0 && layout.disc_clear(from + dir * (s + 0.05), radius, WALL_MARGIN) {
        s += 0.05;
    }
    s
}

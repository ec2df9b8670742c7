//! Rooms: the boundary polygon and the start and goal at its two ends.

use navsim::Vec2;
use rand::Rng;

use crate::shapes::{cm, distance_to_boundary, perp};

/// The room shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RoomKind {
    Rectangle,
    Trapezoid,
    LShape,
    Dumbbell,
}

impl RoomKind {
    pub fn name(self) -> &'static str {
        match self {
            RoomKind::Rectangle => "rectangle",
            RoomKind::Trapezoid => "trapezoid",
            RoomKind::LShape => "L-shaped room",
            RoomKind::Dumbbell => "two rooms joined by a corridor",
        }
    }
}

/// A room with its task.
#[derive(Debug, Clone)]
pub(crate) struct Room {
    pub kind: RoomKind,
    pub boundary: Vec<Vec2>,
    pub start: Vec2,
    pub goal: Vec2,
    /// Overall size (m), for the description.
    pub size: (f32, f32),
}

/// Least straight start–goal distance (m).
pub(crate) const MIN_STRAIGHT: f32 = 5.0;
/// The longest line a caller may ask for (m): rooms are at most 10 m long.
const MAX_STRAIGHT_ASKED: f32 = 7.5;
/// Start and goal keep this far from the walls: the Gazebo world's start noise moves the start
/// up to 0.5 m, and the task's clearance is 0.3 m.
const END_WALL_CLEARANCE: f32 = 0.8;
/// The straight line keeps this far from the walls, so it runs through the room (and through
/// a dumbbell's corridor) rather than along a wall.
const LINE_WALL_CLEARANCE: f32 = 0.5;
/// Draws of start and goal per room before giving the room up.
const TASK_TRIES: usize = 30;

/// Draws a room and a task in it whose straight line is at least `min_straight` long (≥
/// [`MIN_STRAIGHT`]; longer lines make room for traps and a mover), or `None` when no task in
/// the drawn room passes (the caller draws the next candidate). Coordinates are rounded to the
/// centimetre.
///
/// With `central` the start and goal keep to the middle 40 % of their ends' height, so that
/// traps (up to 2.4 m wide) straddling the line keep their gap from the walls.
pub(crate) fn sample_room(rng: &mut impl Rng, corridor_min: f32, min_straight: f32, central: bool) -> Option<Room> {
    let min_straight = min_straight.clamp(MIN_STRAIGHT, MAX_STRAIGHT_ASKED);
    let kind = match rng.random_range(0..4) {
        0 => RoomKind::Rectangle,
        1 => RoomKind::Trapezoid,
        2 => RoomKind::LShape,
        _ => RoomKind::Dumbbell,
    };
    // Long enough for the line: the ends sit 0.7–1.3 m from the end walls.
    let w = cm(rng.random_range((min_straight + 2.0).max(7.0)..10.0));
    let h = cm(rng.random_range(4.5..6.5));
    let p = |x: f32, y: f32| Vec2::new(cm(x), cm(y));
    // The start end is x ≈ 0 and the goal end x ≈ w; `band` is the y range of each end's task.
    let (boundary, start_band, goal_band) = match kind {
        RoomKind::Rectangle => (vec![p(0.0, 0.0), p(w, 0.0), p(w, h), p(0.0, h)], (0.0, h), (0.0, h)),
        RoomKind::Trapezoid => {
            // The start end narrower, centred on the wide end's axis.
            let narrow = rng.random_range(0.6..0.85) * h;
            let lo = (h - narrow) / 2.0;
            (vec![p(0.0, lo), p(w, 0.0), p(w, h), p(0.0, lo + narrow)], (lo, lo + narrow), (0.0, h))
        }
        RoomKind::LShape => {
            // The goal end's upper corner cut away.
            let (nw, nh) = (rng.random_range(0.3..0.45) * w, rng.random_range(0.3..0.45) * h);
            (vec![p(0.0, 0.0), p(w, 0.0), p(w, h - nh), p(w - nw, h - nh), p(w - nw, h), p(0.0, h)], (0.0, h), (0.0, h - nh))
        }
        RoomKind::Dumbbell => {
            let corridor_width = rng.random_range(corridor_min..corridor_min + 0.6);
            let corridor_length = rng.random_range(1.0..2.2);
            let left = rng.random_range(0.4..0.6) * (w - corridor_length);
            let right_x = left + corridor_length;
            let mid = rng.random_range(0.35..0.65) * h;
            let (c0, c1) = (mid - corridor_width / 2.0, mid + corridor_width / 2.0);
            let boundary = vec![
                p(0.0, 0.0),
                p(left, 0.0),
                p(left, c0),
                p(right_x, c0),
                p(right_x, 0.0),
                p(w, 0.0),
                p(w, h),
                p(right_x, h),
                p(right_x, c1),
                p(left, c1),
                p(left, h),
                p(0.0, h),
            ];
            // Ends in line with the corridor, so that the straight line runs through it.
            let band = (mid - 0.15, mid + 0.15);
            (boundary, band, band)
        }
    };
    let shrink = |(lo, hi): (f32, f32)| if central { (lo + 0.3 * (hi - lo), hi - 0.3 * (hi - lo)) } else { (lo, hi) };
    let (start_band, goal_band) = (shrink(start_band), shrink(goal_band));
    for _ in 0..TASK_TRIES {
        let start = p(rng.random_range(0.7..1.3), rng.random_range(start_band.0..start_band.1));
        let goal = p(w - rng.random_range(0.7..1.3), rng.random_range(goal_band.0..goal_band.1));
        if start.distance(goal) >= min_straight && task_fits(&boundary, start, goal) {
            let mut room = Room { kind, boundary, start, goal, size: (w, h) };
            mirror(&mut room, rng.random_bool(0.5), rng.random_bool(0.5));
            return Some(room);
        }
    }
    None
}

fn task_fits(boundary: &[Vec2], start: Vec2, goal: Vec2) -> bool {
    if start.distance(goal) < MIN_STRAIGHT {
        return false;
    }
    let inside =
        |q: Vec2, clearance: f32| navsim::geometry::point_in_polygon(q, boundary) && distance_to_boundary(q, boundary) >= clearance;
    if !inside(start, END_WALL_CLEARANCE) || !inside(goal, END_WALL_CLEARANCE) {
        return false;
    }
    let steps = (start.distance(goal) / 0.1).ceil() as usize;
    (0..=steps).all(|k| inside(start + (goal - start) * (k as f32 / steps as f32), LINE_WALL_CLEARANCE))
}

/// Mirrors the room in x and/or y (within its own bounds), so the start is not always on the
/// left and the L's notch and the trapezoid's slant take any corner.
fn mirror(room: &mut Room, in_x: bool, in_y: bool) {
    let (w, h) = room.size;
    let f = |q: Vec2| Vec2::new(if in_x { cm(w - q.x) } else { q.x }, if in_y { cm(h - q.y) } else { q.y });
    room.boundary.iter_mut().for_each(|q| *q = f(*q));
    room.start = f(room.start);
    room.goal = f(room.goal);
}

/// The point `t` of the way from start to goal, `offset` metres to the left of the line.
pub(crate) fn along(room: &Room, t: f32, offset: f32) -> Vec2 {
    let d = room.goal - room.start;
    room.start + d * t + perp(d) * (offset / d.length())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn every_kind_is_drawn_and_its_task_is_long_enough() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut kinds = std::collections::BTreeSet::new();
        for _ in 0..200 {
            let central = rng.random_bool(0.5);
            if let Some(room) = sample_room(&mut rng, 1.2, 0.0, central) {
                assert!(room.start.distance(room.goal) >= MIN_STRAIGHT);
                assert!(navsim::geometry::self_intersection(&room.boundary).is_none());
                kinds.insert(room.kind.name());
            }
        }
        assert_eq!(kinds.len(), 4, "{kinds:?}");
    }
}

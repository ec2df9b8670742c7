//! The obstacles of a candidate so far, and the spacing rule every new one must keep.

use navsim::map::Obstacle;
use navsim::Vec2;
use rand::Rng;

use crate::rooms::Room;
use crate::shapes::Footprint;

/// A mover may pass this near static obstacles even when the gap knob is wider: it is gone a
/// moment later, and a robot (0.3 m across) squeezed there can wait for it to pass.
pub(crate) const MOVER_GAP_CAP: f32 = 0.3;

/// What goes along the start–goal line, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Item {
    Trap,
    Mover,
}

/// The least extent (m) of an item along the line on either side of its centre: half the
/// shallowest U and a wall; the smallest mover and its tilt allowance.
fn min_half(item: Item) -> f32 {
    match item {
        Item::Trap => 0.55,
        Item::Mover => 0.45,
    }
}

/// The least gap (m) between neighbours along the line.
fn pair_gap(a: Item, b: Item, gap: f32) -> f32 {
    if a == Item::Mover || b == Item::Mover {
        gap.min(MOVER_GAP_CAP)
    } else {
        gap
    }
}

/// The least distance (m) from the centre of `items[i]` to the centre of the last item: what
/// item `i` must leave free of the window for the others to fit at all.
pub(crate) fn reserve(items: &[Item], i: usize, gap: f32) -> f32 {
    (i + 1..items.len()).map(|j| min_half(items[j - 1]) + pair_gap(items[j - 1], items[j], gap) + min_half(items[j])).sum()
}

/// A candidate's room and obstacles, with their footprints for the spacing checks.
pub(crate) struct Layout<'r> {
    pub room: &'r Room,
    pub gap: f32,
    /// Static obstacles with the group they belong to (a trap's walls share one and may touch).
    pub obstacles: Vec<(usize, Obstacle)>,
    footprints: Vec<(usize, Footprint)>,
    pub mover: Option<Footprint>,
    groups: usize,
    /// Where (m along the line from the start) the last trap or mover placed ends, and the gap
    /// it needs from the next.
    cursor: (f32, f32),
}

impl<'r> Layout<'r> {
    pub fn new(room: &'r Room, gap: f32) -> Layout<'r> {
        Layout { room, gap, obstacles: Vec::new(), footprints: Vec::new(), mover: None, groups: 0, cursor: (0.0, 0.0) }
    }

    /// Whether a new group of obstacles keeps the gap from the boundary and every other group
    /// (and the mover's swept path), and keeps `end_clearance` from start and goal.
    pub fn fits(&self, group: &[Footprint], end_clearance: f32) -> bool {
        let mover_gap = self.gap.min(MOVER_GAP_CAP);
        group.iter().all(|f| {
            f.boundary_distance(&self.room.boundary) >= self.gap
                && f.distance_to_point(self.room.start) >= end_clearance
                && f.distance_to_point(self.room.goal) >= end_clearance
                && self.footprints.iter().all(|(_, other)| f.distance(other) >= self.gap)
                && self.mover.as_ref().is_none_or(|m| f.distance(m) >= mover_gap)
        })
    }

    /// Whether the mover's swept path keeps its (capped) gap from every static obstacle and
    /// `end_clearance` from start and goal.
    pub fn mover_fits(&self, swept: &Footprint, end_clearance: f32) -> bool {
        let mover_gap = self.gap.min(MOVER_GAP_CAP);
        swept.distance_to_point(self.room.start) >= end_clearance
            && swept.distance_to_point(self.room.goal) >= end_clearance
            && self.footprints.iter().all(|(_, other)| swept.distance(other) >= mover_gap)
    }

    /// Whether a disc of `radius` at `q` keeps the mover's (capped) gap from every static
    /// obstacle and `margin` from the walls.
    pub fn disc_clear(&self, q: Vec2, radius: f32, margin: f32) -> bool {
        let boundary = &self.room.boundary;
        navsim::geometry::point_in_polygon(q, boundary)
            && crate::shapes::distance_to_boundary(q, boundary) >= radius + margin
            && self.footprints.iter().all(|(_, f)| f.distance_to_point(q) >= radius + self.gap.min(MOVER_GAP_CAP))
    }

    /// Draws where the next item along the line goes, as a fraction of the way within `window`:
    /// `half` metres (its extent toward the start) and the smaller of its `gap` and the last
    /// item's beyond the last item, leaving `reserve` metres of the window for the items after
    /// it. `None` when no room is left.
    pub fn draw_along(&self, window: (f32, f32), half: f32, gap: f32, reserve: f32, rng: &mut impl Rng) -> Option<f32> {
        let length = self.room.start.distance(self.room.goal);
        let lo = (window.0 * length).max(self.cursor.0 + self.cursor.1.min(gap) + half);
        let hi = window.1 * length;
        if lo > hi {
            return None;
        }
        Some(rng.random_range(lo..=(hi - reserve).max(lo)) / length)
    }

    /// Records that the last item along the line ends `end` metres from the start and needs
    /// `gap` from the next.
    pub fn advance(&mut self, end: f32, gap: f32) {
        self.cursor = (end, gap);
    }

    /// Adds a group of obstacles (one clutter item, or a trap's walls).
    pub fn push_group(&mut self, group: Vec<Obstacle>) {
        for obstacle in group {
            self.footprints.push((self.groups, Footprint::of(&obstacle)));
            self.obstacles.push((self.groups, obstacle));
        }
        self.groups += 1;
    }

    /// The point `t` of the way from start to goal, `offset` metres to its left.
    pub fn along(&self, t: f32, offset: f32) -> Vec2 {
        crate::rooms::along(self.room, t, offset)
    }
}

//! Footprints for spacing obstacles: a point, segment or convex polygon grown by a radius, with
//! exact distances between them (the gap rule needs walls as walls, not bounding circles).

use navsim::geometry::{point_in_polygon, point_segment_distance, segments_intersect, StaticShape};
use navsim::map::Obstacle;
use navsim::Vec2;

/// Points (one: a disc; two: a capsule; three or more: a convex polygon) grown by `radius`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Footprint {
    pub points: Vec<Vec2>,
    pub radius: f32,
}

impl Footprint {
    /// The exact footprint of a static obstacle.
    pub fn of(obstacle: &Obstacle) -> Footprint {
        match obstacle.shape() {
            StaticShape::Polygon(points) => Footprint { points, radius: 0.0 },
            StaticShape::Circle { center, radius } => Footprint { points: vec![center], radius },
        }
    }

    /// A segment swept by a disc (a mover's path).
    pub fn capsule(a: Vec2, b: Vec2, radius: f32) -> Footprint {
        Footprint { points: vec![a, b], radius }
    }

    fn edges(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        let n = self.points.len();
        let closed = n >= 3;
        let count = if closed { n } else { 1 };
        (0..count).map(move |i| (self.points[i], self.points[(i + 1) % n]))
    }

    fn area_contains(&self, p: Vec2) -> bool {
        self.points.len() >= 3 && point_in_polygon(p, &self.points)
    }

    /// Surface-to-surface distance (≤ 0 when they touch or overlap).
    pub fn distance(&self, other: &Footprint) -> f32 {
        // Containment leaves no edges crossing, so test a vertex of each inside the other.
        if self.area_contains(other.points[0]) || other.area_contains(self.points[0]) {
            return -(self.radius + other.radius);
        }
        let mut d = f32::INFINITY;
        for (a, b) in self.edges() {
            for (c, e) in other.edges() {
                d = d.min(segment_distance(a, b, c, e));
            }
        }
        d - self.radius - other.radius
    }

    /// Distance from the surface to point `p` (≤ 0 inside).
    pub fn distance_to_point(&self, p: Vec2) -> f32 {
        if self.area_contains(p) {
            return -self.radius;
        }
        self.edges().map(|(a, b)| point_segment_distance(p, a, b)).fold(f32::INFINITY, f32::min) - self.radius
    }

    /// Distance from the surface to the walls of `boundary` (negative when any part is outside).
    pub fn boundary_distance(&self, boundary: &[Vec2]) -> f32 {
        if !self.points.iter().all(|&p| point_in_polygon(p, boundary)) {
            return -1.0;
        }
        let n = boundary.len();
        let mut d = f32::INFINITY;
        for i in 0..n {
            for (a, b) in self.edges() {
                d = d.min(segment_distance(a, b, boundary[i], boundary[(i + 1) % n]));
            }
        }
        d - self.radius
    }
}

/// Distance between segments `ab` and `cd` (0 when they cross).
pub(crate) fn segment_distance(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f32 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Shortest distance from point `p` to the closed polygon's edges.
pub(crate) fn distance_to_boundary(p: Vec2, boundary: &[Vec2]) -> f32 {
    navsim::geometry::distance_to_polyline_closed(p, boundary)
}

/// Shoelace area (m², positive).
pub(crate) fn area(polygon: &[Vec2]) -> f32 {
    navsim::geometry::signed_area(polygon).abs()
}

/// Rounds to the centimetre, the resolution of every coordinate the generator writes.
pub(crate) fn cm(v: f32) -> f32 {
    (v * 100.0).round() / 100.0
}

/// A point rounded to the centimetre, as a map-file pair.
pub(crate) fn cm_point(p: Vec2) -> (f32, f32) {
    (cm(p.x), cm(p.y))
}

/// Degrees rounded to a tenth.
pub(crate) fn deci_deg(v: f32) -> f32 {
    (v * 10.0).round() / 10.0
}

/// The unit vector at `angle` (rad).
pub(crate) fn unit(angle: f32) -> Vec2 {
    Vec2::new(angle.cos(), angle.sin())
}

/// `v` scaled to unit length.
pub(crate) fn normalized(v: Vec2) -> Vec2 {
    v * (1.0 / v.length().max(1e-9))
}

/// `v` turned a quarter counter-clockwise.
pub(crate) fn perp(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_of_discs_walls_and_boxes() {
        let disc = Footprint { points: vec![Vec2::new(0.0, 0.0)], radius: 0.5 };
        let wall = Footprint::of(&Obstacle::Wall { from: (2.0, -1.0), to: (2.0, 1.0), thickness: 0.2 });
        assert!((disc.distance(&wall) - 1.4).abs() < 1e-5);
        let big = Footprint::of(&Obstacle::Box { center: (0.0, 0.0), half_extents: (3.0, 3.0), rotation_deg: 0.0 });
        assert!(big.distance(&disc) < 0.0 && disc.distance(&big) < 0.0);
        let room = [Vec2::new(-1.0, -1.0), Vec2::new(4.0, -1.0), Vec2::new(4.0, 2.0), Vec2::new(-1.0, 2.0)];
        assert!((disc.boundary_distance(&room) - 0.5).abs() < 1e-5);
        assert!(big.boundary_distance(&room) < 0.0);
    }
}

//! Plain 2-D geometry: vectors, poses, polygons, and the compiled struct-of-arrays world
//! (segments and circles) that the laser kernel and the collision test run on.
//!
//! Kept free of dynamics: moving obstacles are pure functions of time ([`Mover`]). Knows nothing
//! of map files: `map` turns its schema into these types ([`crate::map::Obstacle::shape`],
//! [`crate::Map::static_geometry`], [`crate::map::MovingObstacle::mover`]). [`sweep`] has the
//! O(n log n) polygon checks that map validation runs.

use serde::{Deserialize, Serialize};

pub mod edge_index;
pub mod sweep;

/// The shape of a moving obstacle (centred on its path point).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum MovingShape {
    /// A disc of this radius.
    Circle {
        /// Radius (> 0).
        radius: f32,
    },
    /// A box with these half extents and a fixed rotation.
    Box {
        /// Half width and half height.
        half_extents: (f32, f32),
        /// Counter-clockwise rotation in degrees (constant along the path).
        #[serde(default)]
        rotation_deg: f32,
    },
}

/// How a moving obstacle traverses its waypoint path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PathMode {
    /// Last waypoint back to the first, round and round.
    Loop,
    /// First to last, then back, and so on.
    PingPong,
}

/// A 2-D vector / point in metres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec2 {
    /// x component.
    pub x: f32,
    /// y component.
    pub y: f32,
}

impl Vec2 {
    /// Builds a vector.
    pub const fn new(x: f32, y: f32) -> Vec2 {
        Vec2 { x, y }
    }
    /// Dot product.
    pub fn dot(self, o: Vec2) -> f32 {
        self.x * o.x + self.y * o.y
    }
    /// z of the 3-D cross product (positive when `o` is counter-clockwise of `self`).
    pub fn cross(self, o: Vec2) -> f32 {
        self.x * o.y - self.y * o.x
    }
    /// Euclidean length.
    pub fn length(self) -> f32 {
        self.dot(self).sqrt()
    }
    /// Distance to another point.
    pub fn distance(self, o: Vec2) -> f32 {
        (self - o).length()
    }
    /// Rotated counter-clockwise by `angle` radians.
    pub fn rotated(self, angle: f32) -> Vec2 {
        let (s, c) = angle.sin_cos();
        Vec2::new(c * self.x - s * self.y, s * self.x + c * self.y)
    }
}

impl From<(f32, f32)> for Vec2 {
    fn from((x, y): (f32, f32)) -> Vec2 {
        Vec2 { x, y }
    }
}

impl std::ops::Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}
impl std::ops::Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}
impl std::ops::Mul<f32> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f32) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

/// A robot pose: position (m) and heading (rad, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
    /// Heading (rad), kept in (−π, π].
    pub theta: f32,
}

impl Pose {
    /// Builds a pose.
    pub const fn new(x: f32, y: f32, theta: f32) -> Pose {
        Pose { x, y, theta }
    }
    /// The position.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let mut a = a % TAU;
    if a <= -PI {
        a += TAU;
    } else if a > PI {
        a -= TAU;
    }
    a
}

/// Shoelace signed area (positive for counter-clockwise).
pub fn signed_area(poly: &[Vec2]) -> f32 {
    let n = poly.len();
    (0..n).map(|i| poly[i].cross(poly[(i + 1) % n])).sum::<f32>() * 0.5
}

/// Axis-aligned bounds `(min, max)` of a point set.
pub fn bounds(points: &[Vec2]) -> (Vec2, Vec2) {
    let mut lo = Vec2::new(f32::INFINITY, f32::INFINITY);
    let mut hi = Vec2::new(f32::NEG_INFINITY, f32::NEG_INFINITY);
    for p in points {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    (lo, hi)
}

/// Whether segments `ab` and `cd` intersect, touching included.
pub fn segments_intersect(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let d1 = (b - a).cross(c - a);
    let d2 = (b - a).cross(d - a);
    let d3 = (d - c).cross(a - c);
    let d4 = (d - c).cross(b - c);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    let on = |p: Vec2, q: Vec2, r: Vec2, cr: f32| {
        cr == 0.0 && r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    on(a, b, c, d1) || on(a, b, d, d2) || on(c, d, a, d3) || on(c, d, b, d4)
}

/// A pair `(i, j)`, `i < j`, of non-adjacent edges of a closed polygon that share a point
/// (touching included), if any; edge `i` runs from vertex `i` to `i + 1`. A repeated vertex or
/// an edge folding back onto the next one counts (the edges either side touch).
///
/// [`sweep::polygon_crossing`] with exact predicates: O(n log n) for any polygon, one that crosses
/// itself everywhere included (it stops at the first crossing the sweep meets, which need not be
/// the lowest-index pair). Use that function for why the polygon is not simple.
pub fn self_intersection(poly: &[Vec2]) -> Option<(usize, usize)> {
    sweep::polygon_crossing(poly).map(sweep::Crossing::edges)
}

/// Even–odd point-in-polygon test.
pub fn point_in_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Distance from `p` to segment `ab`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let len2 = ab.dot(ab);
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + ab * t)
}

/// Distance from `p` to the edges of a closed polygon.
pub fn distance_to_polyline_closed(p: Vec2, poly: &[Vec2]) -> f32 {
    let n = poly.len();
    (0..n).map(|i| point_segment_distance(p, poly[i], poly[(i + 1) % n])).fold(f32::INFINITY, f32::min)
}

/// Whether segment `ab` properly crosses segment `cd`: they cross at a point more than `tol`
/// from either segment's ends (parallel segments never cross).
pub fn segment_crosses_segment(a: Vec2, b: Vec2, c: Vec2, d: Vec2, tol: f32) -> bool {
    let ab = b - a;
    let cd = d - c;
    let denom = ab.cross(cd);
    if denom.abs() < 1e-12 {
        return false;
    }
    let t = (c - a).cross(cd) / denom;
    let u = (c - a).cross(ab) / denom;
    let t_tol = tol / ab.length().max(1e-9);
    let u_tol = tol / cd.length().max(1e-9);
    t > t_tol && t < 1.0 - t_tol && u > u_tol && u < 1.0 - u_tol
}

/// Whether the polygon is strictly convex: parry's convex hull keeps every vertex.
pub fn is_strictly_convex(points: &[Vec2]) -> bool {
    if points.len() < 3 || signed_area(points).abs() < 1e-9 {
        return false;
    }
    let pts: Vec<parry2d::math::Vector> = points.iter().map(|p| parry2d::math::Vector::new(p.x, p.y)).collect();
    let hull = parry2d::transformation::convex_hull(&pts);
    hull.len() == points.len() && self_intersection(points).is_none()
}

/// Counter-clockwise corners of a box.
pub fn box_corners(center: Vec2, half: Vec2, rotation: f32) -> Vec<Vec2> {
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|&(sx, sy)| center + Vec2::new(sx * half.x, sy * half.y).rotated(rotation))
        .collect()
}

/// A static obstacle reduced to primitives: a counter-clockwise convex polygon or a disc.
#[derive(Debug, Clone, PartialEq)]
pub enum StaticShape {
    /// Counter-clockwise convex polygon.
    Polygon(Vec<Vec2>),
    /// Disc.
    Circle {
        /// Centre.
        center: Vec2,
        /// Radius.
        radius: f32,
    },
}

/// Line segments in struct-of-arrays layout. Each segment is *visible* only from its right-hand
/// side (`cross(b − a, p − a) < 0`): obstacle edges run counter-clockwise, boundary edges
/// clockwise, so the side facing free space is always the right.
#[derive(Debug, Clone, Default)]
pub struct Segments {
    /// Start x.
    pub ax: Vec<f32>,
    /// Start y.
    pub ay: Vec<f32>,
    /// End x.
    pub bx: Vec<f32>,
    /// End y.
    pub by: Vec<f32>,
}

impl Segments {
    /// Number of segments.
    pub fn len(&self) -> usize {
        self.ax.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ax.is_empty()
    }
    /// Removes all segments, keeping capacity.
    pub fn clear(&mut self) {
        self.ax.clear();
        self.ay.clear();
        self.bx.clear();
        self.by.clear();
    }
    /// Appends a segment.
    pub fn push(&mut self, a: Vec2, b: Vec2) {
        self.ax.push(a.x);
        self.ay.push(a.y);
        self.bx.push(b.x);
        self.by.push(b.y);
    }
    /// Appends the edges of a counter-clockwise polygon seen from outside.
    pub fn push_polygon_outside(&mut self, ccw: &[Vec2]) {
        let n = ccw.len();
        for i in 0..n {
            self.push(ccw[i], ccw[(i + 1) % n]);
        }
    }
    /// Segment `i`'s end points.
    pub fn get(&self, i: usize) -> (Vec2, Vec2) {
        (Vec2::new(self.ax[i], self.ay[i]), Vec2::new(self.bx[i], self.by[i]))
    }
    /// Minimum distance from `p` to any segment.
    pub fn distance(&self, p: Vec2) -> f32 {
        let mut best = f32::INFINITY;
        for i in 0..self.len() {
            let (ax, ay) = (self.ax[i], self.ay[i]);
            let (ex, ey) = (self.bx[i] - ax, self.by[i] - ay);
            let (px, py) = (p.x - ax, p.y - ay);
            let len2 = ex * ex + ey * ey;
            let t = ((px * ex + py * ey) / len2).clamp(0.0, 1.0);
            let (dx, dy) = (px - t * ex, py - t * ey);
            best = best.min(dx * dx + dy * dy);
        }
        best.sqrt()
    }
}

/// Discs in struct-of-arrays layout.
#[derive(Debug, Clone, Default)]
pub struct Circles {
    /// Centre x.
    pub cx: Vec<f32>,
    /// Centre y.
    pub cy: Vec<f32>,
    /// Radius.
    pub r: Vec<f32>,
}

impl Circles {
    /// Number of discs.
    pub fn len(&self) -> usize {
        self.cx.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.cx.is_empty()
    }
    /// Removes all discs, keeping capacity.
    pub fn clear(&mut self) {
        self.cx.clear();
        self.cy.clear();
        self.r.clear();
    }
    /// Appends a disc.
    pub fn push(&mut self, c: Vec2, r: f32) {
        self.cx.push(c.x);
        self.cy.push(c.y);
        self.r.push(r);
    }
    /// Minimum distance from `p` to any disc's surface (negative inside).
    pub fn distance(&self, p: Vec2) -> f32 {
        let mut best = f32::INFINITY;
        for i in 0..self.len() {
            let d = ((p.x - self.cx[i]).powi(2) + (p.y - self.cy[i]).powi(2)).sqrt() - self.r[i];
            best = best.min(d);
        }
        best
    }
}

/// Geometry the laser and the collision test see: segments plus discs.
#[derive(Debug, Clone, Default)]
pub struct Primitives {
    /// Visible-side segments.
    pub segments: Segments,
    /// Discs.
    pub circles: Circles,
}

impl Primitives {
    /// Removes everything, keeping capacity.
    pub fn clear(&mut self) {
        self.segments.clear();
        self.circles.clear();
    }
    /// Distance from `p` to the nearest surface.
    pub fn distance(&self, p: Vec2) -> f32 {
        self.segments.distance(p).min(self.circles.distance(p))
    }
}

/// The static part of a map compiled for fast queries.
#[derive(Debug, Clone)]
pub struct StaticGeometry {
    /// Boundary (clockwise edges, visible from inside) and obstacle edges and discs.
    pub primitives: Primitives,
    /// Obstacles as shapes, for containment tests.
    pub shapes: Vec<StaticShape>,
    /// Counter-clockwise boundary.
    pub boundary: Vec<Vec2>,
}

impl StaticGeometry {
    /// Compiles a counter-clockwise boundary and the obstacles' shapes (a map's are
    /// [`crate::Map::static_geometry`]).
    pub fn new(boundary_ccw: &[Vec2], shapes: Vec<StaticShape>) -> StaticGeometry {
        let mut primitives = Primitives::default();
        let n = boundary_ccw.len();
        for i in 0..n {
            // Reverse the edge so free space (inside) is on its right.
            primitives.segments.push(boundary_ccw[(i + 1) % n], boundary_ccw[i]);
        }
        for shape in &shapes {
            match shape {
                StaticShape::Polygon(pts) => primitives.segments.push_polygon_outside(pts),
                StaticShape::Circle { center, radius } => primitives.circles.push(*center, *radius),
            }
        }
        StaticGeometry { primitives, shapes, boundary: boundary_ccw.to_vec() }
    }

    /// Distance from `p` to the nearest static surface (boundary or obstacle).
    pub fn distance(&self, p: Vec2) -> f32 {
        self.primitives.distance(p)
    }

    /// Whether `p` is inside a static obstacle or outside the boundary.
    pub fn contains(&self, p: Vec2) -> bool {
        if !point_in_polygon(p, &self.boundary) {
            return true;
        }
        self.shapes.iter().any(|s| match s {
            StaticShape::Polygon(pts) => point_in_polygon(p, pts),
            StaticShape::Circle { center, radius } => p.distance(*center) < *radius,
        })
    }

    /// Signed clearance: distance to the nearest surface, negative when `p` is not in free space.
    pub fn clearance(&self, p: Vec2) -> f32 {
        let d = self.distance(p);
        if self.contains(p) {
            -d.abs()
        } else {
            d
        }
    }
}

/// A moving obstacle as a pure function of time.
#[derive(Debug, Clone)]
pub struct Mover {
    points: Vec<Vec2>,
    /// Cumulative arc length at each point (the loop's closing edge included for `Loop`).
    cumulative: Vec<f32>,
    length: f32,
    speed: f32,
    phase: f32,
    mode: PathMode,
    shape: MovingShape,
}

impl Mover {
    /// An obstacle of `shape` moving at `speed` (m/s) along the waypoints `path` (at least
    /// two), `phase` metres along it at time 0 (a map's are [`crate::map::MovingObstacle::mover`]).
    pub fn new(shape: MovingShape, path: &[Vec2], speed: f32, mode: PathMode, phase: f32) -> Mover {
        let mut points: Vec<Vec2> = path.to_vec();
        if mode == PathMode::Loop {
            points.push(points[0]);
        }
        let mut cumulative = vec![0.0];
        for w in points.windows(2) {
            cumulative.push(cumulative.last().unwrap() + w[0].distance(w[1]));
        }
        let length = *cumulative.last().unwrap();
        Mover { points, cumulative, length, speed, phase, mode, shape }
    }

    /// The obstacle's shape.
    pub fn shape(&self) -> &MovingShape {
        &self.shape
    }

    /// Speed along the path (m/s).
    pub fn speed(&self) -> f32 {
        self.speed
    }

    /// Centre at time `t` (s).
    pub fn position_at(&self, t: f32) -> Vec2 {
        let travelled = self.phase + self.speed * t;
        let s = match self.mode {
            PathMode::Loop => travelled.rem_euclid(self.length),
            PathMode::PingPong => {
                let m = travelled.rem_euclid(2.0 * self.length);
                if m > self.length {
                    2.0 * self.length - m
                } else {
                    m
                }
            }
        };
        let k = self.cumulative.partition_point(|&c| c <= s).clamp(1, self.points.len() - 1);
        let (c0, c1) = (self.cumulative[k - 1], self.cumulative[k]);
        let f = if c1 > c0 { (s - c0) / (c1 - c0) } else { 0.0 };
        self.points[k - 1] + (self.points[k] - self.points[k - 1]) * f
    }

    /// Velocity (m/s) at time `t`: `speed` along the path segment the centre is on, reversed on
    /// a ping-pong's way back (a waypoint is taken as the start of its outgoing segment).
    pub fn velocity_at(&self, t: f32) -> Vec2 {
        let travelled = self.phase + self.speed * t;
        let (s, sign) = match self.mode {
            PathMode::Loop => (travelled.rem_euclid(self.length), 1.0),
            PathMode::PingPong => {
                let m = travelled.rem_euclid(2.0 * self.length);
                if m > self.length {
                    (2.0 * self.length - m, -1.0)
                } else {
                    (m, 1.0)
                }
            }
        };
        let k = self.cumulative.partition_point(|&c| c <= s).clamp(1, self.points.len() - 1);
        let along = self.points[k] - self.points[k - 1];
        let len = along.length();
        if len > 0.0 {
            along * (sign * self.speed / len)
        } else {
            Vec2::default()
        }
    }

    /// A lower bound of the distance from `p` to the obstacle anywhere along its path (path
    /// distance minus the shape's bounding radius).
    pub fn distance_to_swept_path(&self, p: Vec2) -> f32 {
        let bounding = match &self.shape {
            MovingShape::Circle { radius } => *radius,
            MovingShape::Box { half_extents, .. } => Vec2::from(*half_extents).length(),
        };
        let path = self.points.windows(2).map(|w| point_segment_distance(p, w[0], w[1])).fold(f32::INFINITY, f32::min);
        path - bounding
    }

    /// Adds the obstacle's surface at time `t` to `out`.
    pub fn push_primitives(&self, t: f32, out: &mut Primitives) {
        let c = self.position_at(t);
        match &self.shape {
            MovingShape::Circle { radius } => out.circles.push(c, *radius),
            MovingShape::Box { half_extents, rotation_deg } => {
                let corners = box_corners(c, Vec2::from(*half_extents), rotation_deg.to_radians());
                out.segments.push_polygon_outside(&corners);
            }
        }
    }

    /// Distance from `p` to the obstacle's surface at time `t` (negative inside a disc;
    /// 0 inside a box).
    pub fn distance_at(&self, p: Vec2, t: f32) -> f32 {
        let c = self.position_at(t);
        match &self.shape {
            MovingShape::Circle { radius } => p.distance(c) - radius,
            MovingShape::Box { half_extents, rotation_deg } => {
                // Distance to a rotated box in its local frame.
                let local = (p - c).rotated(-rotation_deg.to_radians());
                let qx = local.x.abs() - half_extents.0;
                let qy = local.y.abs() - half_extents.1;
                Vec2::new(qx.max(0.0), qy.max(0.0)).length() + qx.max(qy).min(0.0)
            }
        }
    }
}

/// Fast `atan2` (max error ≈ 1e-5 rad); used only to choose candidate beams, never for ranges.
#[inline]
pub fn fast_atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let ax = x.abs();
    let ay = y.abs();
    if ax == 0.0 && ay == 0.0 {
        return 0.0;
    }
    let (num, den, swap) = if ay > ax { (ax, ay, true) } else { (ay, ax, false) };
    let z = num / den;
    let z2 = z * z;
    // Abramowitz & Stegun 4.4.49 on [0, 1].
    let mut a = z * (0.999_866 + z2 * (-0.330_299_5 + z2 * (0.180_141 + z2 * (-0.085_133 + z2 * 0.020_835_1))));
    if swap {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_is_accurate() {
        let mut worst = 0.0f32;
        for i in 0..10_000 {
            let a = i as f32 * 0.000_7 - 3.5;
            for r in [0.01f32, 1.0, 7.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2e-5, "worst error {worst}");
    }

    #[test]
    fn mover_ping_pong_and_loop() {
        let path = [Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0)];
        let spec = |mode| Mover::new(MovingShape::Circle { radius: 0.2 }, &path, 1.0, mode, 0.0);
        let pp = spec(PathMode::PingPong);
        assert!((pp.position_at(1.5).x - 1.5).abs() < 1e-6);
        assert!((pp.position_at(2.5).x - 1.5).abs() < 1e-6);
        assert!((pp.position_at(4.0).x - 0.0).abs() < 1e-6);
        let lp = spec(PathMode::Loop);
        assert!((lp.position_at(3.0).x - 1.0).abs() < 1e-6); // on the way back along the closing edge
        assert!((lp.position_at(4.5).x - 0.5).abs() < 1e-5);
    }

    #[test]
    fn convexity() {
        let square = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)];
        assert!(is_strictly_convex(&square));
        let dart = [Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(0.5, 0.5), Vec2::new(0.0, 2.0)];
        assert!(!is_strictly_convex(&dart));
        let collinear = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(1.0, 1.0)];
        assert!(!is_strictly_convex(&collinear));
    }
}

//! The rapier2d world of a map: the reference the fast kernels are tested against (shared by
//! `tests/laser.rs` and `benches/navsim.rs` through `#[path]`; rapier2d is a dev-dependency only).
//!
//! Every static obstacle becomes a fixed collider (cuboid, ball or convex hull), the boundary a
//! ring of thin walls outside its edges, and each moving obstacle a collider placed where it is at the requested
//! time. Scans use rapier's BVH `cast_ray`; contact uses `intersect_shape` with the robot's
//! disc. Building one costs tens of microseconds, so the simulator's hot path does not use it.

use rapier2d::prelude::*;

use navsim::geometry::Pose as NavPose;
use navsim::map::{Map, MovingShape, Obstacle};
use navsim::LaserConfig;

/// A rapier2d world frozen at one instant.
pub struct ReferenceWorld {
    world: PhysicsWorld,
}

/// Thickness of the reference world's boundary walls (m).
const WALL: f32 = 0.1;

fn v(p: (f32, f32)) -> Vector {
    Vector::new(p.0, p.1)
}

impl ReferenceWorld {
    /// Builds the world of `map` with its moving obstacles where they are at time `t`.
    pub fn new(map: &Map, t: f32) -> ReferenceWorld {
        let mut world = PhysicsWorld::new();
        let spec = map.spec();
        // The boundary as walls: a thin cuboid outside each edge, its inner face on the edge
        // (rapier's polyline ray cast drifts by >1e-4 m on long edges in f32; cuboids do not).
        let b = map.boundary();
        let n = b.len();
        for i in 0..n {
            let (prev, a, c, next) = (b[(i + n - 1) % n], b[i], b[(i + 1) % n], b[(i + 2) % n]);
            let d = c - a;
            let len = d.length();
            let out = navsim::Vec2::new(d.y / len, -d.x / len);
            // Extend past convex corners so the walls close; at reflex corners that would poke inside.
            let ext_a = if (a - prev).cross(d) > 0.0 { WALL } else { 0.0 };
            let ext_c = if d.cross(next - c) > 0.0 { WALL } else { 0.0 };
            let along = d * (1.0 / len);
            let centre = (a + c) * 0.5 + out * (WALL / 2.0) + along * ((ext_c - ext_a) / 2.0);
            let cuboid = ColliderBuilder::cuboid((len + ext_a + ext_c) / 2.0, WALL / 2.0)
                .translation(Vector::new(centre.x, centre.y))
                .rotation(d.y.atan2(d.x));
            world.insert_collider(cuboid, None);
        }
        for obstacle in &spec.obstacles {
            let collider = match obstacle {
                Obstacle::Box { center, half_extents, rotation_deg } => {
                    ColliderBuilder::cuboid(half_extents.0, half_extents.1).translation(v(*center)).rotation(rotation_deg.to_radians())
                }
                Obstacle::Circle { center, radius } => ColliderBuilder::ball(*radius).translation(v(*center)),
                Obstacle::Polygon { points } => {
                    let pts: Vec<Vector> = points.iter().map(|&p| v(p)).collect();
                    ColliderBuilder::convex_hull(&pts).expect("validated maps have convex polygons")
                }
                Obstacle::Wall { from, to, thickness } => {
                    let (a, b) = (v(*from), v(*to));
                    let d = b - a;
                    ColliderBuilder::cuboid(d.length() / 2.0, thickness / 2.0).translation((a + b) * 0.5).rotation(d.y.atan2(d.x))
                }
            };
            world.insert_collider(collider, None);
        }
        for mover_spec in &spec.moving_obstacles {
            let mover = mover_spec.mover();
            let c = mover.position_at(t);
            let collider = match mover.shape() {
                MovingShape::Circle { radius } => ColliderBuilder::ball(*radius),
                MovingShape::Box { half_extents, rotation_deg } => {
                    ColliderBuilder::cuboid(half_extents.0, half_extents.1).rotation(rotation_deg.to_radians())
                }
            };
            world.insert_collider(collider.translation(Vector::new(c.x, c.y)), None);
        }
        // New colliders are invisible to queries until the broad phase has seen them.
        world.detect_collisions(&(), &());
        ReferenceWorld { world }
    }

    /// Casts every beam with rapier's `cast_ray` (solid) and writes clamped ranges to `out`.
    pub fn scan(&self, laser: &LaserConfig, pose: NavPose, out: &mut [f32]) {
        let qp = self.world.query_pipeline();
        let origin = Vector::new(pose.x, pose.y);
        for (i, a) in laser.beam_angles().iter().enumerate() {
            let (s, c) = (pose.theta + a).sin_cos();
            let ray = Ray::new(origin, Vector::new(c, s));
            let toi = qp.cast_ray(&ray, laser.range_max, true).map_or(laser.range_max, |(_, toi)| toi);
            out[i] = toi.clamp(laser.range_min, laser.range_max);
        }
    }

    /// Whether a disc of `radius` at `pose` touches any collider.
    #[allow(dead_code)] // tests/laser.rs uses it; the benchmarks scan only
    pub fn robot_intersects(&self, pose: NavPose, radius: f32) -> bool {
        let qp = self.world.query_pipeline();
        let ball = Ball::new(radius);
        let shape_pose = Pose::new(Vector::new(pose.x, pose.y), 0.0);
        let hit = qp.intersect_shape(shape_pose, &ball).next().is_some();
        hit
    }
}

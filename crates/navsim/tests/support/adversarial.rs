//! Hostile maps at the validation caps (`MAX_POLYGON_VERTICES` per polygon, `MAX_MAP_VERTICES`
//! per map), shared by `tests/validate.rs` (which asserts the verdicts) and
//! `benches/validate.rs` (which times them). Each builds a `MapSpec`; `what` says what a correct
//! validator must answer.

#![allow(dead_code)]

use navsim::map::{MapSpec, MovingObstacle, Obstacle, PathMode, TaskSpec};
use navsim::map::{MAX_MAP_VERTICES, MAX_POLYGON_VERTICES};

/// One hostile map and the verdict it must get.
pub struct Case {
    /// Short name (the benchmark's id).
    pub name: &'static str,
    /// The map.
    pub spec: MapSpec,
    /// `None`: valid; `Some(field)`: rejected, naming this field.
    pub rejected_at: Option<&'static str>,
}

fn random_task() -> TaskSpec {
    TaskSpec::Random { min_distance: 0.5, clearance: 0.2 }
}

fn polar(r: f64, a: f64) -> (f32, f32) {
    ((r * a.cos()) as f32, (r * a.sin()) as f32)
}

/// Obstacle boxes of half-size `h` centred at `centres`, as many as fit the per-map cap.
fn boxes(centres: impl Iterator<Item = (f32, f32)>, h: f32, room: usize) -> Vec<Obstacle> {
    centres.take(room / 4).map(|center| Obstacle::Box { center, half_extents: (h, h), rotation_deg: 0.0 }).collect()
}

/// A star polygon {n/k}: n points on a circle joined every k-th, so every edge crosses about
/// 2(k − 1) others (the "crosses itself many times", at the cap).
pub fn many_crossings() -> Case {
    let n = MAX_POLYGON_VERTICES - 1; // 3·5·17·257, coprime to k = 7·11·13: {n/k} visits every point
    let k = 1001;
    let boundary = (0..n).map(|i| polar(50.0, (i * k % n) as f64 / n as f64 * std::f64::consts::TAU)).collect();
    Case { name: "many_crossings", spec: MapSpec::new("many_crossings", boundary, random_task()), rejected_at: Some("boundary") }
}

/// A simple 2^16-gon with every point written twice.
pub fn duplicate_points() -> Case {
    let n = MAX_POLYGON_VERTICES / 2;
    let boundary = (0..n)
        .flat_map(|i| {
            let p = polar(if i % 2 == 0 { 50.0 } else { 45.0 }, i as f64 / n as f64 * std::f64::consts::TAU);
            [p, p]
        })
        .collect();
    Case { name: "duplicate_points", spec: MapSpec::new("duplicate_points", boundary, random_task()), rejected_at: Some("boundary") }
}

/// A simple 2^16-gon that passes through one point twice, far apart in its vertex order (a
/// pinch: not simple, with no repeated consecutive point).
pub fn pinched() -> Case {
    let n = MAX_POLYGON_VERTICES;
    let mut boundary: Vec<(f32, f32)> =
        (0..n).map(|i| polar(if i % 2 == 0 { 50.0 } else { 45.0 }, i as f64 / n as f64 * std::f64::consts::TAU)).collect();
    boundary[n / 2 + 1] = (0.0, 0.0);
    boundary[1] = (0.0, 0.0);
    Case { name: "pinched", spec: MapSpec::new("pinched", boundary, random_task()), rejected_at: Some("boundary") }
}

/// A 100 m square whose sides are runs of 2^14 collinear points each, filled with boxes up to
/// the per-map cap (valid).
pub fn collinear_runs() -> Case {
    let per_side = MAX_POLYGON_VERTICES / 4;
    let side = 100.0f32;
    let t = |i: usize| i as f32 / per_side as f32 * side;
    let mut boundary = Vec::with_capacity(4 * per_side);
    boundary.extend((0..per_side).map(|i| (t(i), 0.0)));
    boundary.extend((0..per_side).map(|i| (side, t(i))));
    boundary.extend((0..per_side).map(|i| (side - t(i), side)));
    boundary.extend((0..per_side).map(|i| (0.0, side - t(i))));
    let grid = (0..).map(|k: usize| (0.25 + 0.4 * (k % 240) as f32, 0.25 + 0.4 * (k / 240) as f32));
    let mut spec = MapSpec::new("collinear_runs", boundary, random_task());
    spec.obstacles = boxes(grid, 0.1, MAX_MAP_VERTICES - MAX_POLYGON_VERTICES);
    Case { name: "collinear_runs", spec, rejected_at: None }
}

/// A spiral corridor of 2^16 points (100 turns, so a point in it has up to 200 walls on either
/// side) with boxes along it up to the per-map cap, and a mover's path of 2^15 waypoints along
/// it (valid).
pub fn deep_spiral() -> Case {
    let per_wall = MAX_POLYGON_VERTICES / 2;
    let turns = 100.0;
    let (pitch, width) = (1.0, 0.6); // metres between turns, corridor width
    let theta = |i: usize| i as f64 / per_wall as f64 * turns * std::f64::consts::TAU;
    let r_outer = |a: f64| 2.0 + pitch * a / std::f64::consts::TAU;
    let mut boundary: Vec<(f32, f32)> = (0..per_wall).map(|i| polar(r_outer(theta(i)), theta(i))).collect();
    boundary.extend((0..per_wall).rev().map(|i| polar(r_outer(theta(i)) - width, theta(i))));
    let mut spec = MapSpec::new("deep_spiral", boundary, random_task());
    let path_points = MAX_POLYGON_VERTICES / 2;
    let along = |k: usize, count: usize| {
        let a = theta(per_wall / 50) + (k as f64 + 0.5) / count as f64 * (theta(per_wall - 1) - theta(per_wall / 50));
        polar(r_outer(a) - width / 2.0, a)
    };
    let room = MAX_MAP_VERTICES - MAX_POLYGON_VERTICES - path_points;
    spec.obstacles = boxes((0..room / 4).map(|k| along(k, room / 4)), 0.05, room);
    spec.moving_obstacles = vec![MovingObstacle {
        shape: navsim::map::MovingShape::Circle { radius: 0.1 },
        path: (0..path_points).map(|k| along(k, path_points)).collect(),
        speed: 1.0,
        mode: PathMode::PingPong,
        phase: 0.0,
    }];
    Case { name: "deep_spiral", spec, rejected_at: None }
}

/// 2^16 boxes nested inside one another in a square room (obstacles may overlap: valid).
pub fn nested_boxes() -> Case {
    let count = (MAX_MAP_VERTICES - 4) / 4;
    let boundary = vec![(-60.0, -60.0), (60.0, -60.0), (60.0, 60.0), (-60.0, 60.0)];
    let mut spec = MapSpec::new("nested_boxes", boundary, random_task());
    spec.obstacles = (0..count)
        .map(|k| {
            let h = 40.0 * (1.0 - k as f32 / count as f32) + 0.01;
            Obstacle::Box { center: (0.0, 0.0), half_extents: (h, h), rotation_deg: (k % 90) as f32 }
        })
        .collect();
    Case { name: "nested_boxes", spec, rejected_at: None }
}

/// The edge index's worst case: a fan of 2^15 long spikes whose edges' boxes all overlap, with
/// small boxes inside the spikes up to the per-map cap. Valid, but a map like this exceeds
/// `MAX_CONTAINMENT_TESTS` and is rejected at the obstacles (the documented limit).
pub fn overlapping_spikes() -> Case {
    let spikes = MAX_POLYGON_VERTICES / 2 - 1;
    let (inner, outer) = (5.0e4, 1.0e5);
    let quarter = std::f64::consts::FRAC_PI_2;
    let angle = |k: f64| k / spikes as f64 * quarter;
    let mut boundary = vec![(0.0, 0.0)];
    for k in 0..spikes {
        boundary.push(polar(inner, angle(k as f64)));
        boundary.push(polar(outer, angle(k as f64 + 0.5)));
    }
    boundary.push(polar(inner, quarter));
    let room = MAX_MAP_VERTICES - boundary.len();
    let centres = (0..spikes).map(|k| polar(0.75 * outer, angle(k as f64 + 0.5)));
    let mut spec = MapSpec::new("overlapping_spikes", boundary, random_task());
    spec.obstacles = boxes(centres.cycle(), 0.1, room);
    Case { name: "overlapping_spikes", spec, rejected_at: Some("obstacles") }
}

/// Every case, in the benchmark's order.
pub fn all() -> Vec<Case> {
    vec![many_crossings(), duplicate_points(), pinched(), collinear_runs(), deep_spiral(), nested_boxes(), overlapping_spikes()]
}

//! The maps-v2 design criteria of docs/PROTOCOL.md ("Maps v2"), one test per row of its table,
//! with exactly the stated thresholds: 100 starts (reset seeds 0–99) in the `gazebo` world, whose
//! start-pose noise spreads the fixed start. `mapless maps check MAP --world gazebo` prints the
//! same figures.

use mapless::config::env_config;
use navsim::builtin;
use navsim::map::{Obstacle, Point, TaskSpec};
use navsim::world::WorldSection;
use navsim::{Map, Vec2, WorldPreset};
use planners::{check_map, path_change, MapCheck, MapCheckConfig};

/// Tolerance of "the same obstacle" (m): same kind and every coordinate within it.
const SAME_OBSTACLE_TOLERANCE: f32 = 0.3;

fn map(name: &str) -> Map {
    builtin::map(name).unwrap()
}

/// The check with 100 starts, seeds 0–99, in the gazebo world.
fn gazebo_check(name: &str) -> MapCheck {
    let map = map(name);
    let world = WorldSection { preset: WorldPreset::Gazebo, ..Default::default() };
    let config = MapCheckConfig { episodes: 100, seed: 0, ..Default::default() };
    let check = check_map(&map, &env_config(&map, Some(&world)), &config).unwrap();
    println!(
        "{name}: greedy fails {:.0} %, expert succeeds {:.0} % ({:?}), free area {:.2} m²",
        100.0 * check.greedy_failure_rate(),
        100.0 * check.expert.success_rate(),
        check.expert,
        check.free_area
    );
    check
}

fn close(a: Point, b: Point) -> bool {
    (a.0 - b.0).abs() <= SAME_OBSTACLE_TOLERANCE && (a.1 - b.1).abs() <= SAME_OBSTACLE_TOLERANCE
}

fn near(a: f32, b: f32) -> bool {
    (a - b).abs() <= SAME_OBSTACLE_TOLERANCE
}

/// Same kind and every coordinate (position and size) within 0.3 m. Rotations are not compared,
/// so two boxes that differ only in rotation count as the same: the stricter reading. Walls match
/// with their ends in either order, polygons with their vertices from any start, either way round.
fn same_obstacle(a: &Obstacle, b: &Obstacle) -> bool {
    match (a, b) {
        (Obstacle::Box { center: c1, half_extents: h1, .. }, Obstacle::Box { center: c2, half_extents: h2, .. }) => {
            close(*c1, *c2) && close(*h1, *h2)
        }
        (Obstacle::Circle { center: c1, radius: r1 }, Obstacle::Circle { center: c2, radius: r2 }) => close(*c1, *c2) && near(*r1, *r2),
        (Obstacle::Wall { from: f1, to: t1, thickness: w1 }, Obstacle::Wall { from: f2, to: t2, thickness: w2 }) => {
            near(*w1, *w2) && ((close(*f1, *f2) && close(*t1, *t2)) || (close(*f1, *t2) && close(*t1, *f2)))
        }
        (Obstacle::Polygon { points: p1 }, Obstacle::Polygon { points: p2 }) => {
            let n = p1.len();
            n == p2.len()
                && (0..n)
                    .any(|shift| (0..n).all(|i| close(p1[i], p2[(i + shift) % n])) || (0..n).all(|i| close(p1[i], p2[(shift + n - i) % n])))
        }
        _ => false,
    }
}

fn fixed_task(map: &Map) -> (f32, f32, f32, f32, f32) {
    let TaskSpec::Fixed { start, goal, .. } = map.task() else { panic!("{} has no fixed task", map.name()) };
    (start.x, start.y, start.heading_deg, goal.x, goal.y)
}

/// Points along the polyline every `step` metres, its vertices included.
fn resample(path: &[Vec2], step: f32) -> Vec<Vec2> {
    let mut out = Vec::new();
    for w in path.windows(2) {
        let n = (w[0].distance(w[1]) / step).ceil().max(1.0) as usize;
        out.extend((0..n).map(|i| w[0] + (w[1] - w[0]) * (i as f32 / n as f32)));
    }
    out.extend(path.last().copied());
    out
}

fn cross(a: Vec2, b: Vec2) -> f32 {
    a.x * b.y - a.y * b.x
}

/// Whether segments p1–p2 and q1–q2 intersect (touching counts).
fn segments_intersect(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> bool {
    let (d1, d2) = (cross(p2 - p1, q1 - p1), cross(p2 - p1, q2 - p1));
    let (d3, d4) = (cross(q2 - q1, p1 - q1), cross(q2 - q1, p2 - q1));
    (d1 * d2 <= 0.0) && (d3 * d4 <= 0.0) && !(d1 == 0.0 && d2 == 0.0 && d3 == 0.0 && d4 == 0.0)
}

#[test]
fn t_maps_trap_greedy_from_half_the_starts_and_the_expert_succeeds_from_95_percent() {
    for name in ["t_map_1_v2", "t_map_2_v2"] {
        let check = gazebo_check(name);
        assert_eq!(check.greedy.total(), 100);
        assert!(check.greedy_failure_rate() >= 0.5, "{name}: greedy fails only {:.0} %", 100.0 * check.greedy_failure_rate());
        assert!(check.expert.success_rate() >= 0.95, "{name}: expert succeeds only {:.0} %", 100.0 * check.expert.success_rate());
    }
}

#[test]
fn t_maps_repeat_no_pre_map_obstacle() {
    for name in ["t_map_1_v2", "t_map_2_v2"] {
        for (i, obstacle) in map(name).spec().obstacles.iter().enumerate() {
            for pre in builtin::PRE_MAPS {
                for (j, other) in map(pre).spec().obstacles.iter().enumerate() {
                    assert!(!same_obstacle(obstacle, other), "{name} obstacles[{i}] repeats {pre} obstacles[{j}]: {obstacle:?}");
                }
            }
        }
    }
}

#[test]
fn t_map_2_v2_is_a_trapezoid() {
    let m = map("t_map_2_v2");
    let b: Vec<Vec2> = m.spec().boundary.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
    assert_eq!(b.len(), 4, "a trapezoid has 4 vertices");
    let side = |i: usize| b[(i + 1) % 4] - b[i];
    let parallel = |i: usize, j: usize| cross(side(i), side(j)).abs() <= 1e-6 * side(i).length() * side(j).length();
    let pairs = [parallel(0, 2), parallel(1, 3)];
    assert_eq!(pairs.iter().filter(|&&p| p).count(), 1, "exactly one pair of parallel sides: {pairs:?}");
}

#[test]
fn gt_map_1_v2_changes_the_path_with_at_most_two_obstacles_and_keeps_wide_routes() {
    let (t, gt) = (map("t_map_1_v2"), map("gt_map_1_v2"));
    assert_eq!(gt.spec().boundary, t.spec().boundary, "same boundary");
    assert_eq!(fixed_task(&gt), fixed_task(&t), "same start and goal");
    let (t_obstacles, gt_obstacles) = (&t.spec().obstacles, &gt.spec().obstacles);
    // Moved, resized or added: obstacles of gt_map_1_v2 that t_map_1_v2 does not have exactly;
    // a t_map_1_v2 obstacle that is gone must be one of them (moved or resized), not a removal.
    let changed = gt_obstacles.iter().filter(|o| !t_obstacles.contains(o)).count();
    let gone = t_obstacles.iter().filter(|o| !gt_obstacles.contains(o)).count();
    assert!(changed <= 2 && gone <= changed, "{changed} obstacles moved, resized or added, {gone} gone");

    let (t_check, gt_check) = (gazebo_check("t_map_1_v2"), gazebo_check("gt_map_1_v2"));
    assert!(gt_check.expert.success_rate() >= 0.95, "expert succeeds only {:.0} %", 100.0 * gt_check.expert.success_rate());
    let change = path_change(&t_check.reference_path, &gt_check.reference_path);
    println!("gt_map_1_v2 against t_map_1_v2: {change:?}");
    assert!(change.mean_deviation >= 0.3, "the A* path moves only {:.2} m on average", change.mean_deviation);
    // The start (1, 2.5) and the goal (7, 2.5) are more than 0.3 m from every surface, so the whole
    // path is checked, its ends included.
    let geometry = gt.static_geometry();
    let points = resample(&gt_check.reference_path, 0.05);
    let (worst, at) =
        points.iter().map(|&p| (geometry.clearance(p), p)).fold((f32::INFINITY, Vec2::new(0.0, 0.0)), |a, b| if b.0 < a.0 { b } else { a });
    println!("gt_map_1_v2: least clearance along its A* path {worst:.3} m at {at:?} ({} points)", points.len());
    assert!(worst >= 0.3, "clearance {worst:.3} m < 0.3 m at {at:?}");
}

#[test]
fn gt_map_2_v2_narrows_the_free_area_with_new_obstacles_and_path() {
    let (t, gt) = (map("t_map_1_v2"), map("gt_map_2_v2"));
    assert_eq!(gt.bounds(), t.bounds(), "same bounding box");
    assert_eq!(fixed_task(&gt), fixed_task(&t), "same start and goal");
    for (i, obstacle) in gt.spec().obstacles.iter().enumerate() {
        for (j, other) in t.spec().obstacles.iter().enumerate() {
            assert!(!same_obstacle(obstacle, other), "gt_map_2_v2 obstacles[{i}] keeps t_map_1_v2 obstacles[{j}]: {obstacle:?}");
        }
    }
    let (t_check, gt_check) = (gazebo_check("t_map_1_v2"), gazebo_check("gt_map_2_v2"));
    let ratio = gt_check.free_area / t_check.free_area;
    println!("gt_map_2_v2: free area ratio {ratio:.3}");
    assert!(ratio <= 0.75, "free area {:.2} m² is {:.1} % of t_map_1_v2's", gt_check.free_area, 100.0 * ratio);
    let change = path_change(&t_check.reference_path, &gt_check.reference_path);
    println!("gt_map_2_v2 against t_map_1_v2: {change:?}");
    assert!(change.mean_deviation >= 0.3, "the A* path moves only {:.2} m on average", change.mean_deviation);
    assert!(gt_check.expert.success_rate() >= 0.95, "expert succeeds only {:.0} %", 100.0 * gt_check.expert.success_rate());
}

#[test]
fn dynamic_map_v2_mover_at_1_3_m_s_crosses_the_expert_path_and_the_expert_succeeds_from_80_percent() {
    let m = map("dynamic_map_v2");
    let movers = &m.spec().moving_obstacles;
    assert!(!movers.is_empty());
    let check = gazebo_check("dynamic_map_v2");
    let path = &check.reference_path;
    let crossing = movers.iter().any(|mover| {
        mover.speed == 1.3 && {
            let mut polyline: Vec<Vec2> = mover.path.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
            if mover.mode == navsim::map::PathMode::Loop {
                polyline.push(polyline[0]);
            }
            polyline.windows(2).any(|m| path.windows(2).any(|p| segments_intersect(m[0], m[1], p[0], p[1])))
        }
    });
    assert!(crossing, "no 1.3 m/s mover's path crosses the expert's A* path {path:?}");
    assert!(check.expert.success_rate() >= 0.80, "expert succeeds only {:.0} %", 100.0 * check.expert.success_rate());
}

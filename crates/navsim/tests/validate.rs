//! `maps validate` support: a fixed goal the robot disc cannot reach is reported (without
//! `Map::load` rejecting it), and a 20,000-vertex boundary validates quickly (the simple-polygon
//! check is a sweep; `examples/validate_timing.rs` measures it) while a self-intersecting one is
//! still rejected with the first crossing pair.

use navsim::map::{MapSpec, TaskSpec};
use navsim::{builtin, Error, Map};

const ROOM: &str = r#"(
    name: "sealed",
    boundary: [(0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0)],
    obstacles: [Wall(from: (3.0, 0.0), to: (3.0, GAP_END), thickness: 0.1)],
    task: Fixed(start: (x: 1.0, y: 2.0), goal: (x: 5.0, y: 2.0)),
)"#;

fn room(gap: f32) -> Map {
    Map::from_ron_str(&ROOM.replace("GAP_END", &format!("{:.3}", 4.0 - gap)), "maps/sealed.ron").unwrap()
}

#[test]
fn a_sealed_goal_is_reported_naming_the_file_and_the_field() {
    // A wall across the room leaving 0.15 m: the map loads (as today), but the check fails.
    let sealed = room(0.15);
    let err = sealed.check_reachable().unwrap_err();
    assert!(matches!(&err, Error::InvalidMap { file, field, .. } if file == "maps/sealed.ron" && field == "task.goal"), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("maps/sealed.ron") && msg.contains("task.goal") && msg.contains("cannot be reached"), "{msg}");
    // A 0.5 m gap lets the 0.3 m disc through; a bigger robot is stuck again.
    room(0.5).check_reachable().unwrap();
    let big = ROOM
        .replace("GAP_END", "3.5")
        .replace("goal: (x: 5.0, y: 2.0))", "goal: (x: 5.0, y: 2.0), clearance: 0.3),\n    robot: (radius: 0.3)");
    let big = Map::from_ron_str(&big, "maps/big.ron").unwrap();
    assert!(navsim::validate::reachability(&big).unwrap_err().to_string().contains("radius 0.3 m"));
}

#[test]
fn every_built_in_map_is_checked() {
    for name in builtin::NAMES {
        let map = builtin::map(name).unwrap();
        match navsim::validate::reachability(&map) {
            Ok(()) => println!("{name}: reachable (or a random task)"),
            Err(e) => println!("{name}: {e}"),
        }
    }
}

/// A star-shaped simple polygon of `n` vertices (radius alternating 9 and 10 m).
fn star(n: usize) -> Vec<(f32, f32)> {
    (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            let r = if i % 2 == 0 { 10.0 } else { 9.0 };
            ((r * a.cos()) as f32, (r * a.sin()) as f32)
        })
        .collect()
}

fn map_with_boundary(boundary: Vec<(f32, f32)>) -> navsim::Result<Map> {
    Map::from_spec(MapSpec::new("big", boundary, TaskSpec::Random { min_distance: 1.0, clearance: 0.3 }), "maps/big.ron")
}

#[test]
fn a_20k_vertex_simple_boundary_validates_and_a_crossing_one_is_rejected() {
    let simple = star(20_000);
    map_with_boundary(simple.clone()).unwrap();
    // Swap two far-apart vertices: their edges cross others.
    let mut crossing = simple.clone();
    crossing.swap(100, 10_100);
    let err = map_with_boundary(crossing.clone()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(&err, Error::InvalidMap { field, .. } if field == "boundary") && msg.contains("not a simple polygon"), "{msg}");
    // The sweep reports the same first pair as the all-pairs scan.
    let pts: Vec<navsim::Vec2> = crossing.iter().map(|&p| p.into()).collect();
    let n = pts.len();
    let all_pairs = (0..n).find_map(|i| {
        (i + 1..n).find_map(|j| {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            (!adjacent && navsim::geometry::segments_intersect(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])).then_some((i, j))
        })
    });
    assert_eq!(navsim::geometry::self_intersection(&pts), all_pairs);
    assert!(msg.contains(&format!("edge {} crosses edge {}", all_pairs.unwrap().0, all_pairs.unwrap().1)), "{msg}");
}

#[test]
fn the_sweep_agrees_with_all_pairs_on_small_random_polygons() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    for _ in 0..2000 {
        let n = rng.random_range(3..12);
        let pts: Vec<navsim::Vec2> =
            (0..n).map(|_| navsim::Vec2::new(rng.random_range(0..5) as f32, rng.random_range(0..5) as f32)).collect();
        let all_pairs = (0..n).find_map(|i| {
            (i + 1..n).find_map(|j| {
                let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                (!adjacent && navsim::geometry::segments_intersect(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])).then_some((i, j))
            })
        });
        assert_eq!(navsim::geometry::self_intersection(&pts), all_pairs, "{pts:?}");
    }
}

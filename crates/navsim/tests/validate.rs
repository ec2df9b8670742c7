//! Map validation: a fixed goal the robot disc cannot reach is reported (without `Map::load`
//! rejecting it); the simple-polygon sweep and the point-location sweep agree with brute force;
//! hostile maps at the caps get the right verdict and maps over them a clear error
//! (`benches/validate.rs` times the hostile maps).

use navsim::geometry::sweep::segments_intersect_exact;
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

/// The first pair of non-adjacent edges that intersect, by the exact predicate over all pairs.
fn all_pairs(pts: &[navsim::Vec2]) -> Option<(usize, usize)> {
    let n = pts.len();
    (0..n).find_map(|i| {
        (i + 1..n).find_map(|j| {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            (!adjacent && segments_intersect_exact(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])).then_some((i, j))
        })
    })
}

/// `pair` is a pair of non-adjacent edges of `pts` that intersect.
fn is_a_crossing(pts: &[navsim::Vec2], (i, j): (usize, usize)) -> bool {
    let n = pts.len();
    let adjacent = j == i + 1 || (i == 0 && j == n - 1);
    i < j && j < n && !adjacent && segments_intersect_exact(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])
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
    // The sweep names a pair that does cross, and the message names it.
    let pts: Vec<navsim::Vec2> = crossing.iter().map(|&p| p.into()).collect();
    let (i, j) = navsim::geometry::self_intersection(&pts).expect("a crossing");
    assert!(is_a_crossing(&pts, (i, j)), "({i}, {j})");
    assert!(msg.contains(&format!("edge {i} crosses edge {j}")), "{msg}");
}

#[test]
fn the_sweep_agrees_with_all_pairs_on_small_random_polygons() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let (mut simple, mut not_simple) = (0, 0);
    // Integer coordinates in a 5 × 5 grid: repeated points, collinear runs, folds and touching
    // vertices on almost every polygon.
    for _ in 0..20_000 {
        let n = rng.random_range(3..12);
        let pts: Vec<navsim::Vec2> =
            (0..n).map(|_| navsim::Vec2::new(rng.random_range(0..5) as f32, rng.random_range(0..5) as f32)).collect();
        let sweep = navsim::geometry::self_intersection(&pts);
        assert_eq!(sweep.is_some(), all_pairs(&pts).is_some(), "{pts:?}: sweep {sweep:?}");
        if let Some(pair) = sweep {
            assert!(is_a_crossing(&pts, pair), "{pts:?}: {pair:?}");
            not_simple += 1;
        } else {
            simple += 1;
        }
    }
    assert!(simple > 1000 && not_simple > 1000, "{simple} simple, {not_simple} not");
}

#[test]
fn the_sweep_agrees_with_all_pairs_on_random_simple_polygons_with_a_moved_vertex() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..300 {
        let n = rng.random_range(20..200);
        let mut pts: Vec<navsim::Vec2> = star(n).into_iter().map(Into::into).collect();
        let k = rng.random_range(0..n);
        pts[k] = navsim::Vec2::new(rng.random_range(-12.0..12.0), rng.random_range(-12.0..12.0));
        let sweep = navsim::geometry::self_intersection(&pts);
        assert_eq!(sweep.is_some(), all_pairs(&pts).is_some(), "{pts:?}");
        assert!(sweep.is_none_or(|pair| is_a_crossing(&pts, pair)));
    }
}

#[test]
fn point_location_agrees_with_the_even_odd_test_away_from_the_boundary() {
    use navsim::geometry::sweep::{points_in_simple_polygon, Side};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
    let boundary: Vec<navsim::Vec2> = star(2_000).into_iter().map(Into::into).collect();
    let points: Vec<navsim::Vec2> =
        (0..20_000).map(|_| navsim::Vec2::new(rng.random_range(-11.0..11.0), rng.random_range(-11.0..11.0))).collect();
    let sides = points_in_simple_polygon(&boundary, &points);
    for (p, side) in points.iter().zip(sides) {
        if navsim::geometry::distance_to_polyline_closed(*p, &boundary) > 1e-3 {
            let expected = if navsim::geometry::point_in_polygon(*p, &boundary) { Side::Inside } else { Side::Outside };
            assert_eq!(side, expected, "{p:?}");
        }
    }
}

use crate::support::adversarial;

/// The hostile maps at the caps get their verdicts (their time is measured by
/// `benches/validate.rs`, not asserted here).
#[test]
fn hostile_maps_at_the_caps_get_the_right_verdict() {
    for case in adversarial::all() {
        let result = Map::from_spec(case.spec, "maps/hostile.ron");
        match (case.rejected_at, result) {
            (None, Ok(_)) => {}
            (Some(want), Err(Error::InvalidMap { file, field, reason })) => {
                assert_eq!(file, "maps/hostile.ron", "{}", case.name);
                assert!(field.starts_with(want), "{}: field {field}: {reason}", case.name);
            }
            (want, got) => panic!("{}: wanted rejection at {want:?}, got {:?}", case.name, got.map(|m| m.name().to_string())),
        }
    }
}

#[test]
fn maps_over_the_caps_are_rejected_naming_the_field_and_the_cap() {
    use navsim::map::{Obstacle, MAX_MAP_VERTICES, MAX_POLYGON_VERTICES};
    let big = star(MAX_POLYGON_VERTICES + 2);
    let err = map_with_boundary(big).unwrap_err().to_string();
    assert!(err.contains("maps/big.ron") && err.contains("`boundary`") && err.contains(&MAX_POLYGON_VERTICES.to_string()), "{err}");
    let mut spec = MapSpec::new("many", star(100), TaskSpec::Random { min_distance: 1.0, clearance: 0.3 });
    spec.obstacles = vec![Obstacle::Circle { center: (0.0, 0.0), radius: 0.1 }; MAX_MAP_VERTICES];
    let err = Map::from_spec(spec, "maps/many.ron").unwrap_err().to_string();
    let first_over = MAX_MAP_VERTICES - 100;
    assert!(err.contains(&format!("`obstacles[{first_over}]`")) && err.contains(&MAX_MAP_VERTICES.to_string()), "{err}");
    let mut spec = MapSpec::new("poly", star(100), TaskSpec::Random { min_distance: 1.0, clearance: 0.3 });
    spec.obstacles = vec![Obstacle::Polygon { points: star(MAX_POLYGON_VERTICES + 1) }];
    let err = Map::from_spec(spec, "maps/poly.ron").unwrap_err().to_string();
    assert!(err.contains("`obstacles[0].points`"), "{err}");
}

//! Bad input gets an `Error` naming the file and the field, never a panic.

use navsim::{Env, EnvConfig, Error, Map, Pose, Vec2};

const ROOM: &str = "boundary: [(0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (0.0, 5.0)]";
const TASK: &str = "task: Fixed(start: (x: 1.0, y: 1.0), goal: (x: 7.0, y: 4.0))";

fn parse(body: &str) -> Result<Map, Error> {
    Map::from_ron_str(&format!("(name: \"bad\", {body})"), "maps/bad.ron")
}

/// Asserts an `InvalidMap` error on `field` whose message names the file.
fn expect_invalid(body: &str, field: &str) -> String {
    match parse(body) {
        Err(e @ Error::InvalidMap { .. }) => {
            let msg = e.to_string();
            let Error::InvalidMap { file, field: f, .. } = &e else { unreachable!() };
            assert_eq!(file, "maps/bad.ron");
            assert_eq!(f, field, "{msg}");
            assert!(msg.contains("maps/bad.ron") && msg.contains(field), "{msg}");
            msg
        }
        other => panic!("expected InvalidMap on `{field}`, got {other:?}"),
    }
}

#[test]
fn malformed_ron_reports_line_and_column() {
    let err = Map::from_ron_str("(\n  name: \"x\",\n  boundary: [(0.0, 0.0), (1.0 0.0)],\n)", "maps/broken.ron").unwrap_err();
    match &err {
        Error::Parse { file, line, column, .. } => {
            assert_eq!(file, "maps/broken.ron");
            assert_eq!(*line, 3);
            assert!(*column > 1);
        }
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().starts_with("maps/broken.ron:3:"), "{err}");
}

#[test]
fn unknown_fields_are_rejected() {
    let err = parse(&format!("{ROOM}, {TASK}, colour: \"red\"")).unwrap_err();
    assert!(matches!(err, Error::Parse { .. }), "{err:?}");
    assert!(err.to_string().contains("colour"), "{err}");
    let err = parse(&format!("{ROOM}, {TASK}, obstacles: [Circle(center: (2.0, 2.0), radius: 0.3, height: 1.0)]")).unwrap_err();
    assert!(err.to_string().contains("height"), "{err}");
}

#[test]
fn missing_file_names_the_path() {
    let err = Map::load("/nonexistent/dir/map.ron").unwrap_err();
    assert!(matches!(err, Error::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/dir/map.ron"), "{err}");
}

#[test]
fn obstacle_outside_the_boundary() {
    expect_invalid(&format!("{ROOM}, {TASK}, obstacles: [Box(center: (9.0, 2.0), half_extents: (0.3, 0.3))]"), "obstacles[0].shape");
    expect_invalid(
        &format!("{ROOM}, {TASK}, obstacles: [Circle(center: (2.0, 2.0), radius: 0.3), Circle(center: (7.9, 2.0), radius: 0.5)]"),
        "obstacles[1].center",
    );
    // Poking through the boundary with every vertex inside a non-convex boundary.
    let u = "boundary: [(0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (5.0, 5.0), (5.0, 2.0), (3.0, 2.0), (3.0, 5.0), (0.0, 5.0)]";
    expect_invalid(&format!("{u}, {TASK}, obstacles: [Box(center: (4.0, 3.0), half_extents: (1.5, 0.2))]"), "obstacles[0].shape");
}

#[test]
fn start_or_goal_inside_an_obstacle_or_too_close() {
    let msg = expect_invalid(&format!("{ROOM}, {TASK}, obstacles: [Circle(center: (1.0, 1.0), radius: 0.3)]"), "task.start");
    assert!(msg.contains("inside an obstacle"), "{msg}");
    let msg = expect_invalid(&format!("{ROOM}, {TASK}, obstacles: [Circle(center: (1.5, 1.0), radius: 0.3)]"), "task.start");
    assert!(msg.contains("nearer than the clearance"), "{msg}");
    expect_invalid(&format!("{ROOM}, {TASK}, obstacles: [Box(center: (7.0, 4.0), half_extents: (0.2, 0.2))]"), "task.goal");
    expect_invalid(&format!("{ROOM}, task: Fixed(start: (x: 9.0, y: 1.0), goal: (x: 7.0, y: 4.0))"), "task.start");
    // The boundary itself counts: 0.2 m from a wall with a 0.3 m clearance.
    expect_invalid(&format!("{ROOM}, task: Fixed(start: (x: 0.2, y: 1.0), goal: (x: 7.0, y: 4.0))"), "task.start");
    // A moving obstacle's position at t = 0 counts too.
    expect_invalid(
        &format!(
            "{ROOM}, {TASK}, moving_obstacles: [(shape: Circle(radius: 0.3), path: [(1.2, 1.0), (4.0, 1.0)], speed: 1.0, mode: Loop)]"
        ),
        "task.start",
    );
}

#[test]
fn non_convex_polygon() {
    let dart = "Polygon(points: [(2.0, 2.0), (4.0, 2.0), (2.5, 2.5), (2.0, 4.0)])";
    let msg = expect_invalid(&format!("{ROOM}, {TASK}, obstacles: [{dart}]"), "obstacles[0].points");
    assert!(msg.contains("convex"), "{msg}");
    expect_invalid(&format!("{ROOM}, {TASK}, obstacles: [Polygon(points: [(2.0, 2.0), (3.0, 2.0)])]"), "obstacles[0].points");
}

#[test]
fn non_positive_sizes_and_speeds() {
    let mover = |speed: &str| {
        format!("{ROOM}, {TASK}, moving_obstacles: [(shape: Circle(radius: 0.3), path: [(4.0, 1.0), (4.0, 4.0)], speed: {speed}, mode: PingPong)]")
    };
    expect_invalid(&mover("0.0"), "moving_obstacles[0].speed");
    expect_invalid(&mover("-1.3"), "moving_obstacles[0].speed");
    expect_invalid(&mover("inf"), "moving_obstacles[0].speed");
    expect_invalid(&format!("{ROOM}, {TASK}, obstacles: [Circle(center: (4.0, 2.0), radius: 0.0)]"), "obstacles[0].radius");
    expect_invalid(
        &format!("{ROOM}, {TASK}, obstacles: [Wall(from: (4.0, 2.0), to: (4.0, 3.0), thickness: -0.1)]"),
        "obstacles[0].thickness",
    );
    expect_invalid(
        &format!("{ROOM}, {TASK}, obstacles: [Box(center: (4.0, 2.0), half_extents: (NaN, 0.2))]"),
        "obstacles[0].half_extents.0",
    );
}

#[test]
fn bad_boundary() {
    expect_invalid(&format!("boundary: [(0.0, 0.0), (8.0, 0.0)], {TASK}"), "boundary");
    expect_invalid(&format!("boundary: [(0.0, 0.0), (8.0, 5.0), (8.0, 0.0), (0.0, 5.0)], {TASK}"), "boundary");
}

#[test]
fn zero_beams() {
    expect_invalid(&format!("{ROOM}, {TASK}, laser: (beams: 0)"), "laser.beams");
    let map = parse(&format!("{ROOM}, {TASK}")).unwrap();
    let err = Env::new(map.into(), EnvConfig::default().with_beams(0)).unwrap_err();
    assert!(matches!(err, Error::InvalidConfig { field: "laser.beams", .. }), "{err:?}");
    // Overrides apply when valid.
    let map = parse(&format!("{ROOM}, {TASK}, laser: (beams: 36, noise_std: 0.01), robot: (radius: 0.2)")).unwrap();
    let config = EnvConfig::for_map(&map);
    assert_eq!((config.laser.beams, config.laser.noise_std, config.robot.radius), (36, 0.01, 0.2));
}

#[test]
fn reset_to_an_occupied_start_is_an_error() {
    let map = parse(&format!("{ROOM}, {TASK}, obstacles: [Circle(center: (4.0, 2.5), radius: 0.5)]")).unwrap();
    let mut env = Env::for_map(map).unwrap();
    assert!(env.reset_to(Pose::new(4.0, 2.5, 0.0), Vec2::new(7.0, 4.0)).is_err());
    assert!(env.reset_to(Pose::new(1.0, 1.0, 0.0), Vec2::new(4.2, 2.5)).is_err());
    assert!(env.reset_to(Pose::new(f32::NAN, 1.0, 0.0), Vec2::new(7.0, 4.0)).is_err());
    assert!(env.reset_to(Pose::new(1.0, 1.0, 0.0), Vec2::new(7.0, 4.0)).is_ok());
    // 0.17 m from the wall: the robot fits, but the laser rule (< 0.2 m) would fire at once.
    assert!(env.reset_to(Pose::new(0.17, 2.5, 0.0), Vec2::new(7.0, 4.0)).is_err());
    assert!(env.reset_to(Pose::new(0.25, 2.5, 0.0), Vec2::new(7.0, 4.0)).is_ok());
    assert!(env.step(navsim::Action::new(0.0, 0.0)).unwrap().outcome == navsim::Outcome::Running);
}

#[test]
fn impossible_random_task_is_an_error_not_a_hang() {
    // 6 m apart is only possible near opposite corners, and the clearance forbids the corners.
    let err = parse("boundary: [(0.0, 0.0), (5.0, 0.0), (5.0, 4.0), (0.0, 4.0)], task: Random(min_distance: 6.2, clearance: 0.5)")
        .and_then(Env::for_map)
        .unwrap_err();
    assert!(matches!(err, Error::TaskSampling { .. }), "{err:?}");
}

#[test]
fn an_absurdly_large_file_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.ron");
    // A sparse file: no disk is used, but its length is past the limit.
    std::fs::File::create(&path).unwrap().set_len(navsim::read::MAX_TEXT_FILE_BYTES + 1).unwrap();
    let err = Map::load(&path).unwrap_err();
    assert!(matches!(&err, Error::FileTooLarge { file, .. } if file == &path), "{err:?}");
    assert!(err.to_string().contains("huge.ron") && err.to_string().contains("limit"), "{err}");
}

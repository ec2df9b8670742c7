//! Inputs that crashed the `map_ron` fuzz target's body (`fuzz/src/lib.rs`) before they were
//! fixed; each must now be an error naming the file and the field (see `fuzz/README.md`).

use std::sync::Arc;

use navsim::{Env, EnvConfig, Error, LaserConfig, Map};

fn invalid_field(text: &str) -> (String, String) {
    match Map::from_ron_str(text, "maps/fuzz.ron") {
        Err(e @ Error::InvalidMap { .. }) => {
            let msg = e.to_string();
            let Error::InvalidMap { file, field, .. } = e else { unreachable!() };
            assert_eq!(file, "maps/fuzz.ron");
            (field, msg)
        }
        other => panic!("expected InvalidMap, got {other:?}"),
    }
}

/// Coordinates near f32::MAX validated, then `Env::new` panicked in `random_range` (the
/// sampling range's width overflowed to infinity). Now every number in a map is bounded.
#[test]
fn coordinates_near_f32_max_are_an_error() {
    let text = "(name: \"r\", boundary: [(-3.4e38, -3.4e38), (3.4e38, -3.4e38), (3.4e38, 3.4e38)], task: Random(min_distance: 1.0))";
    let (field, msg) = invalid_field(text);
    assert_eq!(field, "boundary", "{msg}");
    assert!(msg.contains("1e6"), "{msg}");
    // The same for a fixed task far out, obstacles and sizes.
    let room = "boundary: [(0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (0.0, 5.0)]";
    let task = "task: Fixed(start: (x: 1.0, y: 1.0), goal: (x: 7.0, y: 4.0))";
    assert_eq!(
        invalid_field(&format!("(name: \"r\", {room}, task: Fixed(start: (x: 1.0, y: 1.0), goal: (x: 7.0, y: 2e6)))")).0,
        "task.goal"
    );
    assert_eq!(
        invalid_field(&format!("(name: \"r\", {room}, {task}, obstacles: [Circle(center: (2.0, 2.0), radius: 3e38)])")).0,
        "obstacles[0].radius"
    );
    assert_eq!(
        invalid_field(&format!("(name: \"r\", {room}, {task}, moving_obstacles: [(shape: Circle(radius: 0.2), path: [(4.0, 1.0), (4.0, 4.0)], speed: 1e30, mode: Loop)])")).0,
        "moving_obstacles[0].speed"
    );
    // 1e6 itself is allowed.
    let big = "(name: \"big\", boundary: [(-1e6, -1e6), (1e6, -1e6), (1e6, 1e6), (-1e6, 1e6)], task: Random(min_distance: 1.0))";
    let map = Map::from_ron_str(big, "maps/big.ron").unwrap();
    let mut env = Env::for_map(map).unwrap();
    env.reset(Some(3)).unwrap();
}

/// `laser: (beams: 1000000000000)` validated, then `Laser::new` aborted allocating 36 TB of beam
/// buffers. Now the beam count is bounded by `navsim::laser::MAX_BEAMS`, in maps and configs.
#[test]
fn absurd_beam_counts_are_an_error() {
    let text =
        "(name: \"r\", boundary: [(0.0, 0.0), (3.0, 0.0), (3.0, 3.0)], laser: (beams: 1000000000000), task: Random(min_distance: 1.0))";
    let (field, msg) = invalid_field(text);
    assert_eq!(field, "laser.beams", "{msg}");
    assert!(msg.contains("100000"), "{msg}");
    let map = navsim::builtin::map("t_map_1").unwrap();
    let config = EnvConfig::for_map(&map).with_beams(usize::MAX);
    assert!(matches!(Env::new(Arc::new(map), config), Err(Error::InvalidConfig { field: "laser.beams", .. })));
    let cfg = LaserConfig { beams: navsim::laser::MAX_BEAMS + 1, ..LaserConfig::default() };
    assert!(cfg.validate().is_err());
    assert!(LaserConfig { beams: navsim::laser::MAX_BEAMS, ..LaserConfig::default() }.validate().is_ok());
}

/// A map_server image of 1-cell stripes (2048 boxes at 4096², here 200 at 400 × 40) with a
/// random task no cell can host: the map validated, then every `Env` reset spent its 100 000
/// sampling attempts over every box before failing (2 s per reset in release at 4096², over the
/// fuzzer's 10 s timeout under ASan). Now `build_map` refuses it from the image's clearance field.
#[test]
fn impossible_random_tasks_on_map_server_images_fail_fast() {
    let (w, h) = (400usize, 40usize);
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    pgm.extend((0..w * h).map(|i| if i % 2 == 1 || i / w == 0 || i / w == h - 1 { 0u8 } else { 254 }));
    let yaml = "image: s.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    let t0 = std::time::Instant::now();
    let err = navsim::map_server::from_memory(yaml, "s.yaml", &pgm, "s.pgm", "(task: Random(min_distance: 0.5))", "s.task.ron")
        .map(|_| ())
        .unwrap_err();
    assert!(t0.elapsed().as_secs_f32() < 1.0, "took {:?}", t0.elapsed());
    match err {
        Error::InvalidMap { file, field, reason } => {
            assert_eq!((file.as_str(), field.as_str()), ("s.task.ron", "task.clearance"), "{reason}");
        }
        other => panic!("expected InvalidMap on task.clearance, got {other}"),
    }
    // The same image with room to spare: min_distance longer than the free cells span.
    let mut room = format!("P5\n{w} {h}\n255\n").into_bytes();
    room.extend((0..w * h).map(|i| if i % w < 20 && i / w > 5 && i / w < h - 5 { 254u8 } else { 0 }));
    let err = navsim::map_server::from_memory(yaml, "s.yaml", &room, "s.pgm", "(task: Random(min_distance: 3.0))", "s.task.ron")
        .map(|_| ())
        .unwrap_err();
    assert!(matches!(&err, Error::InvalidMap { field, .. } if field == "task.min_distance"), "{err}");
}

//! The angular-sweep scan kernel against rapier's `cast_ray` (the reference) and brute force.

use crate::support::reference;
use navsim::geometry::{Mover, Primitives, StaticGeometry, Vec2};
use navsim::{builtin, Laser, LaserConfig, Map, Pose};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reference::ReferenceWorld;

/// A random pose whose robot disc is in free space at time `t`.
fn random_free_pose(rng: &mut ChaCha8Rng, map: &Map, geometry: &StaticGeometry, movers: &[Mover], t: f32) -> Pose {
    let (lo, hi) = map.bounds();
    loop {
        let p = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
        let free = geometry.clearance(p) > 0.15 && movers.iter().all(|m| m.distance_at(p, t) > 0.15);
        if free {
            return Pose::new(p.x, p.y, rng.random_range(-std::f32::consts::PI..std::f32::consts::PI));
        }
    }
}

/// Exact range in f64 over the same primitives: the arbiter when rapier's own f32 error shows.
fn exact_range(pose: Pose, angle: f32, sets: &[&Primitives], config: &LaserConfig) -> f32 {
    let (px, py) = (pose.x as f64, pose.y as f64);
    let d = pose.theta as f64 + angle as f64;
    let (dx, dy) = (d.cos(), d.sin());
    let mut best = config.range_max as f64;
    for set in sets {
        for k in 0..set.segments.len() {
            let (a, b) = set.segments.get(k);
            let (ax, ay) = (a.x as f64 - px, a.y as f64 - py);
            let (ex, ey) = ((b.x - a.x) as f64, (b.y - a.y) as f64);
            let den = dx * ey - dy * ex;
            if den.abs() < 1e-15 {
                continue;
            }
            let (t, u) = ((ax * ey - ay * ex) / den, (ax * dy - ay * dx) / den);
            if t > 0.0 && (0.0..=1.0).contains(&u) {
                best = best.min(t);
            }
        }
        for k in 0..set.circles.len() {
            let (cx, cy) = (set.circles.cx[k] as f64 - px, set.circles.cy[k] as f64 - py);
            let r = set.circles.r[k] as f64;
            let b = cx * dx + cy * dy;
            let disc = b * b - (cx * cx + cy * cy - r * r);
            if disc >= 0.0 && b - disc.sqrt() > 0.0 {
                best = best.min(b - disc.sqrt());
            }
        }
    }
    best.clamp(config.range_min as f64, config.range_max as f64) as f32
}

/// Compares kernel and rapier on random free poses. Returns the worst kernel–rapier difference
/// and the number of beams where the comparison is not meaningful at 1e-4: either
/// *ill-conditioned* (near grazing incidence the true range changes by more than 1e-4 m when the
/// beam turns by 1 µrad, the f32 round-off of its angle) or rapier's own f32 answer is more than
/// 1e-4 from the exact (f64) range while the kernel is within 1e-5 of it.
fn compare_on_map(map: &Map, config: LaserConfig, poses: usize, seed: u64) -> (f32, usize) {
    let geometry = map.static_geometry();
    let movers: Vec<Mover> = map.spec().moving_obstacles.iter().map(navsim::map::MovingObstacle::mover).collect();
    let mut laser = Laser::new(config.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let static_reference = movers.is_empty().then(|| ReferenceWorld::new(map, 0.0));
    let (mut kernel, mut reference) = (vec![0.0; config.beams], vec![0.0; config.beams]);
    let mut worst = 0.0f32;
    let mut reference_off = 0;
    let mut moving = Primitives::default();
    for _ in 0..poses {
        let t = if movers.is_empty() { 0.0 } else { rng.random_range(0.0..60.0) };
        let pose = random_free_pose(&mut rng, map, &geometry, &movers, t);
        moving.clear();
        movers.iter().for_each(|m| m.push_primitives(t, &mut moving));
        laser.scan(pose, &[&geometry.primitives, &moving], &mut kernel);
        match &static_reference {
            Some(world) => world.scan(&config, pose, &mut reference),
            None => ReferenceWorld::new(map, t).scan(&config, pose, &mut reference),
        }
        let angles = config.beam_angles();
        for (i, (k, r)) in kernel.iter().zip(&reference).enumerate() {
            let err = (k - r).abs();
            if err > 1e-4 {
                let sets = [&geometry.primitives, &moving];
                let exact = exact_range(pose, angles[i], &sets, &config);
                let wobble =
                    [-1e-6f32, 1e-6].iter().map(|da| (exact_range(pose, angles[i] + da, &sets, &config) - exact).abs()).fold(0.0, f32::max);
                // Either the beam is ill-conditioned, or rapier's own f32 solve is what is off
                // (its ray–disc quadratic cancels badly near tangency) and the kernel is exact.
                let reference_imprecise = (r - exact).abs() > 1e-4 && (k - exact).abs() <= 1e-5;
                assert!(
                    wobble > 1e-4 || reference_imprecise,
                    "{}: beam {i} at {pose:?} t={t}: kernel {k} vs rapier {r} (exact {exact}, well-conditioned)",
                    map.name()
                );
                reference_off += 1;
                continue;
            }
            worst = worst.max(err);
        }
    }
    (worst, reference_off)
}

#[test]
fn kernel_equals_rapier_cast_ray_on_10k_poses_in_every_map() {
    for (m, map) in builtin::all().unwrap().iter().enumerate() {
        let (worst, reference_off) = compare_on_map(map, LaserConfig::default(), 10_000, 100 + m as u64);
        println!("{}: worst kernel-rapier difference {worst:.2e} m; {reference_off} of 900000 beams where rapier's f32 answer is ill-conditioned or off the exact range", map.name());
        assert!(worst <= 1e-4);
        assert!(reference_off <= 90, "{}: {reference_off} grazing beams: more than 0.1 %", map.name());
    }
}

#[test]
fn kernel_equals_rapier_at_other_beam_counts_and_fields_of_view() {
    let map = builtin::map("dynamic_map").unwrap();
    for (beams, fov) in [(1, 270.0), (36, 270.0), (180, 270.0), (1080, 270.0), (64, 360.0), (17, 90.0)] {
        let config = LaserConfig { beams, fov_deg: fov, ..LaserConfig::default() };
        compare_on_map(&map, config, 300, beams as u64);
    }
}

#[test]
fn kernel_equals_brute_force() {
    let map = builtin::map("pre_map_4").unwrap();
    let geometry = map.static_geometry();
    let mut laser = Laser::new(LaserConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut a, mut b) = (vec![0.0; 90], vec![0.0; 90]);
    for _ in 0..2000 {
        let pose = random_free_pose(&mut rng, &map, &geometry, &[], 0.0);
        laser.scan(pose, &[&geometry.primitives], &mut a);
        laser.scan_brute_force(pose, &[&geometry.primitives], &mut b);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-4, "kernel {x} vs brute force {y} at {pose:?}");
        }
    }
}

#[test]
fn ranges_are_clamped_and_beams_are_ordered_right_to_left() {
    let config = LaserConfig::default();
    let angles = config.beam_angles();
    assert_eq!(angles.len(), 90);
    assert!((angles[0] + 135f32.to_radians()).abs() < 1e-6);
    assert!((angles[89] - 135f32.to_radians()).abs() < 1e-6);
    // A robot facing +x 0.5 m from the right-hand wall of a 20 m room: the beam pointing right
    // (−90°) reads ~0.5 m, far beams are clamped to 10 m.
    let map = Map::from_ron_str(
        "(name: \"big\", boundary: [(0.0, 0.0), (20.0, 0.0), (20.0, 20.0), (0.0, 20.0)], task: Fixed(start: (x: 10.0, y: 0.5), goal: (x: 10.0, y: 10.0)))",
        "test",
    )
    .unwrap();
    let geometry = map.static_geometry();
    let mut laser = Laser::new(LaserConfig { beams: 91, ..config.clone() }).unwrap();
    let mut out = vec![0.0; 91];
    laser.scan(Pose::new(10.0, 0.5, 0.0), &[&geometry.primitives], &mut out);
    let right = (-90.0f32 + 135.0) / 3.0; // beam index of −90°
    assert!((out[right as usize] - 0.5).abs() < 1e-4, "{}", out[right as usize]);
    assert_eq!(out[45], 10.0, "straight ahead is 10 m away: clamped to range_max");
    assert!(out.iter().all(|&r| (0.1..=10.0).contains(&r)));
}

#[test]
fn reference_contact_agrees_with_the_static_clearance() {
    // The oracle's disc test against the compiled geometry, away from the 1e-3 m ambiguity band.
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let static_maps = builtin::all().unwrap().into_iter().filter(|m| m.spec().moving_obstacles.is_empty());
    for map in static_maps.take(4) {
        let name = map.name().to_string();
        let world = ReferenceWorld::new(&map, 0.0);
        let geometry = map.static_geometry();
        let (lo, hi) = map.bounds();
        let mut checked = 0;
        while checked < 2000 {
            let p = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
            let c = geometry.clearance(p);
            if c < 0.0 || (c - 0.15).abs() < 1e-3 {
                continue;
            }
            assert_eq!(world.robot_intersects(Pose::new(p.x, p.y, 0.0), 0.15), c < 0.15, "{name} at {p:?}: clearance {c}");
            checked += 1;
        }
    }
}

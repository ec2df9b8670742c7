//! The world profile (`navsim::world`): the ideal default, each noise source's statistics, the
//! acceleration ramp, continuity of contact under step jitter, the noisy laser against the
//! reference, seeding, and bad input.

use std::sync::Arc;

use navsim::rollout::drive_agent;
use navsim::world::{Actuation, JitterShape, LaserNoise, StartNoise, StepJitter, WorldConfig, WorldPreset, WorldSection};
use navsim::{builtin, Action, CollisionKind, Env, EnvConfig, Error, Map, Outcome, Pose, Vec2, VecEnv};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::support::reference;

fn map(ron: &str) -> Map {
    Map::from_ron_str(ron, "test").unwrap()
}

/// An empty 8 m × 8 m room with the start in the middle, far from every wall: ranges of 4–5.7 m,
/// away from both clamps, and start noise is (almost) never rejected.
fn room() -> Map {
    map("(name: \"room\", boundary: [(0.0, 0.0), (8.0, 0.0), (8.0, 8.0), (0.0, 8.0)],
          task: Fixed(start: (x: 4.0, y: 4.0), goal: (x: 7.0, y: 7.0)))")
}

fn env_with(map: &Map, world: WorldConfig) -> Env {
    Env::new(Arc::new(map.clone()), EnvConfig::for_map(map).with_world(world)).unwrap()
}

/// The noise-free scan of `env`'s static map at its current pose (the room has no movers).
fn noise_free_scan(env: &Env) -> Vec<f32> {
    let mut laser = env.laser().clone();
    let mut out = vec![0.0; laser.beams()];
    laser.scan(env.pose(), &[&env.geometry().primitives], &mut out);
    out
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

fn assert_within_5_percent(what: &str, measured: f64, setting: f64) {
    let rel = (measured - setting).abs() / setting;
    assert!(rel < 0.05, "{what}: measured {measured:.5}, setting {setting:.5} ({:.1} % off)", rel * 100.0);
}

/// A world with only the given laser noise.
fn laser_world(laser: LaserNoise) -> WorldConfig {
    WorldConfig { laser, ..WorldConfig::ideal() }
}

/// Wide start noise, so the laser tests see many different poses and ranges.
const SPREAD_STARTS: StartNoise = StartNoise { position_std: 0.5, heading_std: 3.0, truncation: f32::INFINITY };

#[test]
fn the_default_world_is_ideal_and_so_is_a_map_without_a_world_section() {
    assert_eq!(EnvConfig::default().world, WorldConfig::ideal());
    assert!(WorldConfig::ideal().is_ideal());
    for name in builtin::NAMES {
        let m = builtin::map(name).unwrap();
        assert_eq!(m.spec().world, None, "{name}");
        assert_eq!(EnvConfig::for_map(&m).world, WorldConfig::ideal(), "{name}");
    }
    assert_eq!(EnvConfig::for_map(&room()).world, WorldConfig::ideal());
    assert!(!WorldConfig::ideal().laser.is_on() && !WorldConfig::ideal().actuation.is_limited());
}

#[test]
fn a_map_world_section_selects_a_preset_with_overrides() {
    let with = |world: &str| {
        map(&format!(
            "(name: \"room\", boundary: [(0.0, 0.0), (8.0, 0.0), (8.0, 8.0), (0.0, 8.0)],
              task: Fixed(start: (x: 4.0, y: 4.0), goal: (x: 7.0, y: 7.0)), {world})"
        ))
    };
    assert_eq!(EnvConfig::for_map(&with("world: ()")).world, WorldConfig::ideal());
    assert_eq!(EnvConfig::for_map(&with("world: (preset: Gazebo)")).world, WorldConfig::gazebo());
    let tuned = EnvConfig::for_map(&with("world: (preset: Gazebo, laser: (noise_std: 0.02), step_jitter: (shape: Gaussian))")).world;
    let mut want = WorldConfig::gazebo();
    want.laser.noise_std = 0.02;
    want.step_jitter.shape = JitterShape::Gaussian;
    assert_eq!(tuned, want);
    let ideal_plus = EnvConfig::for_map(&with("world: (actuation: (linear_acceleration: 1.0), start: (position_std: 0.1))")).world;
    assert_eq!(ideal_plus.actuation.linear_acceleration, 1.0);
    assert_eq!(ideal_plus.actuation.angular_acceleration, f32::INFINITY);
    assert_eq!(ideal_plus.start.position_std, 0.1);
    // A map with a world section round-trips through RON, infinite accelerations included.
    let m = with("world: (preset: Gazebo, actuation: (angular_acceleration: inf))");
    let again = Map::from_ron_str(&m.to_ron_string(), "again").unwrap();
    assert_eq!(again.spec().world, m.spec().world);
    // Unknown fields are rejected, naming the line.
    assert!(matches!(Map::from_ron_str(&m.to_ron_string().replace("preset", "preest"), "typo"), Err(Error::Parse { .. })));
    assert_eq!(WorldSection { preset: WorldPreset::Gazebo, ..WorldSection::default() }.resolve(), WorldConfig::gazebo());
    // The env config round-trips through RON as well.
    let config = EnvConfig::default().with_world(WorldConfig::gazebo());
    let text = ron::to_string(&config).unwrap();
    assert_eq!(ron::from_str::<EnvConfig>(&text).unwrap(), config);
}

#[test]
fn with_noise_and_the_world_laser_noise_draw_the_same() {
    let m = builtin::map("pre_map_2").unwrap();
    let legacy = EnvConfig::for_map(&m).with_noise(0.05);
    let world = EnvConfig::for_map(&m).with_world(laser_world(LaserNoise { noise_std: 0.05, ..LaserNoise::default() }));
    assert_eq!(legacy.laser_noise(), world.laser_noise());
    let run = |config: EnvConfig| {
        let mut env = Env::new(Arc::new(m.clone()), config).unwrap();
        (0..5u64).map(|seed| (env.reset(Some(seed)).unwrap().scan, drive_agent(&mut env, &mut Reactive).unwrap().poses)).collect::<Vec<_>>()
    };
    assert_eq!(run(legacy), run(world));
    // The last of the two builders wins.
    let both = EnvConfig::default().with_world(WorldConfig::gazebo()).with_noise(0.03);
    assert_eq!((both.laser.noise_std, both.world.laser.noise_std), (0.03, 0.0));
    let both = EnvConfig::default().with_noise(0.03).with_world(WorldConfig::gazebo());
    assert_eq!((both.laser.noise_std, both.world.laser.noise_std), (0.0, WorldConfig::gazebo().laser.noise_std));
}

#[test]
fn laser_noise_std_is_the_setting() {
    let std = 0.05;
    let mut env =
        env_with(&room(), WorldConfig { start: SPREAD_STARTS, ..laser_world(LaserNoise { noise_std: std, ..LaserNoise::default() }) });
    let mut errors = Vec::new();
    for seed in 0..150 {
        env.reset(Some(seed)).unwrap();
        let reference = noise_free_scan(&env);
        errors.extend(env.scan().iter().zip(&reference).map(|(&r, &r0)| (r - r0) as f64));
    }
    assert!(errors.len() >= 10_000);
    let (mean, measured) = mean_std(&errors);
    assert!(mean.abs() < 0.05 * std as f64, "mean {mean}");
    assert_within_5_percent("laser noise std", measured, std as f64);
}

#[test]
fn laser_quantisation_rounds_to_the_step() {
    let step = 0.05_f32;
    let mut env = env_with(
        &room(),
        WorldConfig { start: SPREAD_STARTS, ..laser_world(LaserNoise { quantisation_step: step, ..LaserNoise::default() }) },
    );
    let mut errors = Vec::new();
    for seed in 0..150 {
        env.reset(Some(seed)).unwrap();
        let reference = noise_free_scan(&env);
        for (&r, &r0) in env.scan().iter().zip(&reference) {
            let k = r / step;
            assert!((k - k.round()).abs() < 1e-3, "{r} is not a multiple of {step}");
            assert!((r - r0).abs() <= step / 2.0 + 1e-5, "{r} is not the nearest multiple to {r0}");
            errors.push((r - r0) as f64);
        }
    }
    assert!(errors.len() >= 10_000);
    // Rounding a continuum of ranges leaves an error uniform on ±step/2: std step/√12.
    let (_, measured) = mean_std(&errors);
    assert_within_5_percent("quantisation error std", measured, step as f64 / 12f64.sqrt());
}

#[test]
fn laser_dropout_rate_is_the_setting() {
    let p = 0.1;
    let mut env = env_with(
        &room(),
        WorldConfig { start: SPREAD_STARTS, ..laser_world(LaserNoise { dropout_probability: p, ..LaserNoise::default() }) },
    );
    let range_max = env.config().laser.range_max;
    let (mut dropped, mut beams) = (0usize, 0usize);
    for seed in 0..500 {
        env.reset(Some(seed)).unwrap();
        let reference = noise_free_scan(&env);
        for (&r, &r0) in env.scan().iter().zip(&reference) {
            assert!(r == r0 || r == range_max, "a beam is either untouched or dropped: {r} vs {r0}");
            beams += 1;
            dropped += (r == range_max) as usize;
        }
    }
    assert!(beams >= 10_000);
    assert_within_5_percent("dropout rate", dropped as f64 / beams as f64, p as f64);
}

/// The noisy scan is the reference (noise-free kernel, and rapier's `cast_ray`) plus the noise
/// drawn from a fresh generator of the same seed: a fixed task without start noise draws nothing
/// before the first scan.
#[test]
fn noisy_scan_equals_the_reference_plus_the_same_seeds_noise() {
    let m = builtin::map("t_map_1").unwrap();
    // All three sources on: the gazebo preset's noise and rounding, plus dropout.
    let world = laser_world(LaserNoise { dropout_probability: 0.05, ..WorldConfig::gazebo().laser });
    let mut env = env_with(&m, world.clone());
    let model = env.config().laser_noise().model().unwrap();
    let laser = env.config().laser.clone();
    let rapier = reference::ReferenceWorld::new(&m, 0.0);
    for seed in 0..50u64 {
        env.reset(Some(seed)).unwrap();
        let mut expected = noise_free_scan(&env);
        model.apply(&mut expected, laser.range_min, laser.range_max, &mut ChaCha8Rng::seed_from_u64(seed));
        assert_eq!(env.scan(), &expected[..], "seed {seed}: kernel + noise");

        // Against rapier, with the same draws (quantisation off: a 1e-5 m kernel–rapier
        // difference may flip a rounding).
        let no_rounding = LaserNoise { quantisation_step: 0.0, ..world.laser.clone() };
        let mut env2 = env_with(&m, laser_world(no_rounding.clone()));
        env2.reset(Some(seed)).unwrap();
        let mut rapier_scan = vec![0.0; laser.beams];
        rapier.scan(&laser, env2.pose(), &mut rapier_scan);
        no_rounding.model().unwrap().apply(&mut rapier_scan, laser.range_min, laser.range_max, &mut ChaCha8Rng::seed_from_u64(seed));
        for (i, (a, b)) in env2.scan().iter().zip(&rapier_scan).enumerate() {
            assert!((a - b).abs() < 1e-4, "seed {seed} beam {i}: kernel+noise {a} vs rapier+noise {b}");
        }
    }
}

/// Steps the room with one constant command from the start, one step per episode, and returns
/// the step infos.
fn one_step_infos(world: WorldConfig, command: Action, episodes: u64) -> Vec<navsim::StepInfo> {
    let mut env = env_with(&room(), world);
    (0..episodes)
        .map(|seed| {
            env.reset(Some(seed)).unwrap();
            env.step(command).unwrap().info
        })
        .collect()
}

#[test]
fn actuation_noise_std_is_the_setting() {
    let (sv, sw) = (0.1, 0.08);
    let world = WorldConfig {
        actuation: Actuation { linear_noise_std: sv, angular_noise_std: sw, ..Actuation::default() },
        ..WorldConfig::ideal()
    };
    let command = Action::new(0.4, 0.2);
    let infos = one_step_infos(world, command, 10_000);
    let fv: Vec<f64> = infos.iter().map(|i| (i.velocity.v / command.v) as f64 - 1.0).collect();
    let fw: Vec<f64> = infos.iter().map(|i| (i.velocity.w / command.w) as f64 - 1.0).collect();
    assert!(infos.iter().all(|i| i.applied_action == command), "the observation carries the command, not the noisy velocity");
    let (mv, measured_v) = mean_std(&fv);
    let (mw, measured_w) = mean_std(&fw);
    assert!(mv.abs() < 0.05 * sv as f64 && mw.abs() < 0.05 * sw as f64, "means {mv} {mw}");
    assert_within_5_percent("linear actuation noise std", measured_v, sv as f64);
    assert_within_5_percent("angular actuation noise std", measured_w, sw as f64);
}

#[test]
fn step_jitter_spread_is_the_setting() {
    let dt = EnvConfig::default().dt as f64;
    for (shape, spread, expected_std) in [(JitterShape::Uniform, 0.2, 0.2 / 3f64.sqrt()), (JitterShape::Gaussian, 0.1, 0.1)] {
        let world = WorldConfig { step_jitter: StepJitter { shape, spread: spread as f32 }, ..WorldConfig::ideal() };
        let infos = one_step_infos(world, Action::new(0.3, 0.1), 10_000);
        let factors: Vec<f64> = infos.iter().map(|i| i.duration as f64 / dt - 1.0).collect();
        // The clock is the jittered one.
        assert!(infos.iter().all(|i| i.time == i.duration));
        if shape == JitterShape::Uniform {
            assert!(factors.iter().all(|f| f.abs() <= spread + 1e-6));
        }
        let (mean, measured) = mean_std(&factors);
        assert!(mean.abs() < 0.05 * spread, "{shape:?} mean {mean}");
        assert_within_5_percent(&format!("{shape:?} jitter std"), measured, expected_std);
    }
}

/// The start offsets (dx, dy, dheading) of 10,000 seeded resets in the room.
fn start_offsets(start: StartNoise) -> [Vec<f64>; 3] {
    let mut env = env_with(&room(), WorldConfig { start, ..WorldConfig::ideal() });
    let (mut dx, mut dy, mut dh) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..10_000 {
        env.reset(Some(seed)).unwrap();
        let s = env.start();
        assert_eq!(s, env.pose());
        dx.push(s.x as f64 - 4.0);
        dy.push(s.y as f64 - 4.0);
        dh.push(s.theta as f64);
    }
    [dx, dy, dh]
}

#[test]
fn start_noise_std_is_the_setting() {
    let (sp, sh) = (0.2_f32, 0.3_f32);
    let [dx, dy, dh] = start_offsets(StartNoise { position_std: sp, heading_std: sh, ..StartNoise::default() });
    for (what, xs, setting) in [("start x", &dx, sp), ("start y", &dy, sp), ("start heading", &dh, sh)] {
        let (mean, measured) = mean_std(xs);
        assert!(mean.abs() < 0.05 * setting as f64, "{what} mean {mean}");
        assert_within_5_percent(what, measured, setting as f64);
    }
    // Truncated at 2σ (the gazebo preset's): every offset within 2σ, and the std of a normal
    // truncated at ±2σ, σ·√(1 − 2·2·φ(2)/(2Φ(2) − 1)) = 0.8796·σ.
    let truncated = StartNoise { position_std: sp, heading_std: sh, truncation: 2.0 };
    let [dx, dy, dh] = start_offsets(truncated);
    for (what, xs, setting) in [("truncated start x", &dx, sp), ("truncated start y", &dy, sp), ("truncated start heading", &dh, sh)] {
        assert!(xs.iter().all(|d| d.abs() <= 2.0 * setting as f64 + 1e-6), "{what}: an offset beyond 2σ");
        let (_, measured) = mean_std(xs);
        assert_within_5_percent(what, measured, 0.8796 * setting as f64);
    }
}

#[test]
fn start_noise_keeps_the_start_clear_of_obstacles() {
    // A start 0.35 m from a wall, with a 0.3 m clearance and a 0.3 m spread: many draws are
    // rejected, and every accepted start keeps the clearance.
    let m = map("(name: \"corner\", boundary: [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)],
          obstacles: [Box(center: (2.0, 3.0), half_extents: (0.5, 0.5))],
          task: Fixed(start: (x: 2.0, y: 2.15), goal: (x: 3.5, y: 0.5), clearance: 0.3))");
    let mut env = env_with(
        &m,
        WorldConfig { start: StartNoise { position_std: 0.3, heading_std: 0.0, ..StartNoise::default() }, ..WorldConfig::ideal() },
    );
    let mut moved = 0;
    for seed in 0..2000 {
        env.reset(Some(seed)).unwrap();
        let p = env.start().position();
        assert!(env.geometry().clearance(p) >= 0.3, "seed {seed}: start {p:?} is nearer than the clearance");
        assert_eq!(env.start().theta, 0.0);
        moved += (p != Vec2::new(2.0, 2.15)) as usize;
    }
    assert!(moved > 1900, "start noise moved only {moved} of 2000 starts");
}

#[test]
fn saturated_acceleration_changes_the_velocity_by_accel_times_dt() {
    let (a, alpha) = (0.4_f32, 0.5_f32);
    let dt = EnvConfig::default().dt;
    let world = WorldConfig {
        actuation: Actuation { linear_acceleration: a, angular_acceleration: alpha, ..Actuation::default() },
        ..WorldConfig::ideal()
    };
    let mut env = env_with(&room(), world);
    let mut changes = Vec::new();
    for seed in 0..2500 {
        env.reset(Some(seed)).unwrap();
        let mut prev = Action::default();
        // From rest, full command: v saturates for 4 steps (0.8 / (0.4 · 0.5)), w for 2.
        for k in 0..4 {
            let info = env.step(Action::new(0.8, 0.5)).unwrap().info;
            assert_eq!(info.applied_action, Action::new(0.8, 0.5), "the observation carries the command");
            changes.push((info.velocity.v - prev.v) as f64);
            assert!((info.velocity.v - prev.v - a * dt).abs() < 1e-5, "step {k}: dv {}", info.velocity.v - prev.v);
            if k < 2 {
                assert!((info.velocity.w - prev.w - alpha * dt).abs() < 1e-5, "step {k}: dw {}", info.velocity.w - prev.w);
            } else {
                assert_eq!(info.velocity.w, 0.5, "w has reached the command");
            }
            prev = info.velocity;
        }
    }
    assert!(changes.len() >= 10_000);
    let (mean, _) = mean_std(&changes);
    assert_within_5_percent("velocity change per saturated step", mean, (a * dt) as f64);

    // The distance and the heading of a ramp from rest are exact: a·t²/2 and α·t²/2.
    let mut env = env_with(
        &room(),
        WorldConfig {
            actuation: Actuation { linear_acceleration: a, angular_acceleration: alpha, ..Actuation::default() },
            ..WorldConfig::ideal()
        },
    );
    env.reset_to(Pose::new(2.0, 4.0, 0.0), Vec2::new(7.0, 7.0)).unwrap();
    let info = env.step(Action::new(0.8, 0.0)).unwrap().info;
    assert!((info.pose.x - 2.0 - a * dt * dt / 2.0).abs() < 1e-6, "{:?}", info.pose);
    env.reset_to(Pose::new(2.0, 4.0, 0.0), Vec2::new(7.0, 7.0)).unwrap();
    let info = env.step(Action::new(0.0, 0.5)).unwrap().info;
    assert!((info.pose.theta - alpha * dt * dt / 2.0).abs() < 1e-6, "{:?}", info.pose);
}

#[test]
fn the_acceleration_ramp_matches_fine_integration() {
    let (a, alpha) = (2.5_f32, 3.2_f32);
    let world = WorldConfig {
        actuation: Actuation { linear_acceleration: a, angular_acceleration: alpha, ..Actuation::default() },
        ..WorldConfig::ideal()
    };
    let mut env = env_with(&room(), world);
    env.reset_to(Pose::new(2.0, 2.0, 0.3), Vec2::new(7.0, 7.0)).unwrap();
    let commands = [Action::new(0.8, 0.5), Action::new(0.2, -0.5), Action::new(0.6, 0.1), Action::new(0.0, 0.0)];
    // Ground truth: the same ramps, integrated by Euler in f64 with 100,000 steps per step.
    let (mut x, mut y, mut th, mut v, mut w) = (2.0f64, 2.0f64, 0.3f64, 0.0f64, 0.0f64);
    for c in commands {
        let info = env.step(c).unwrap().info;
        let h = 0.5 / 100_000.0;
        for _ in 0..100_000 {
            let v1 = v + (c.v as f64 - v).clamp(-(a as f64) * h, a as f64 * h);
            let w1 = w + (c.w as f64 - w).clamp(-(alpha as f64) * h, alpha as f64 * h);
            let (vm, wm) = ((v + v1) / 2.0, (w + w1) / 2.0);
            x += vm * h * th.cos();
            y += vm * h * th.sin();
            th += wm * h;
            (v, w) = (v1, w1);
        }
        let p = info.pose;
        assert!((p.x as f64 - x).abs() < 2e-5 && (p.y as f64 - y).abs() < 2e-5, "{c:?}: {p:?} vs ({x}, {y})");
        assert!((p.theta as f64 - th).abs() < 1e-4, "{c:?}: heading {} vs {th}", p.theta);
        assert!((info.velocity.v as f64 - v).abs() < 1e-5 && (info.velocity.w as f64 - w).abs() < 1e-5);
    }
}

/// The largest allowed jitter: a step lasts up to (almost) twice dt.
fn largest_jitter(shape: JitterShape) -> WorldConfig {
    WorldConfig { step_jitter: StepJitter { shape, spread: 0.999 }, ..WorldConfig::ideal() }
}

#[test]
fn at_the_largest_jitter_the_robot_never_passes_through_a_5cm_wall() {
    let m = map("(name: \"thin\", boundary: [(0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (0.0, 4.0)],
          obstacles: [Wall(from: (5.0, 0.0), to: (5.0, 3.0), thickness: 0.05)],
          task: Fixed(start: (x: 1.0, y: 1.5), goal: (x: 9.0, y: 1.5)))");
    for shape in [JitterShape::Uniform, JitterShape::Gaussian] {
        // Only geometric contact counts, so the substep test itself is exercised.
        let config = EnvConfig { collision_range: 0.0, ..EnvConfig::for_map(&m) }.with_world(largest_jitter(shape));
        let mut env = Env::new(Arc::new(m.clone()), config).unwrap();
        let mut longest = 0.0_f32;
        for k in 0..400u64 {
            let x0 = 3.0 + (k % 200) as f32 * 0.004;
            env.reset(Some(k)).unwrap();
            env.reset_to(Pose::new(x0, 1.5, 0.0), Vec2::new(9.0, 1.5)).unwrap();
            let last = loop {
                let step = env.step(Action::new(0.8, 0.0)).unwrap();
                longest = longest.max(step.info.duration);
                assert!(step.info.pose.x < 5.0, "{shape:?} start {x0}: robot went through the wall to {:?}", step.info.pose);
                if step.outcome != Outcome::Running {
                    break step;
                }
            };
            assert_eq!(last.info.collision, Some(CollisionKind::Contact));
        }
        assert!(longest > 0.9, "{shape:?}: the test never saw a long step ({longest} s)");
    }
}

#[test]
fn at_the_largest_jitter_a_fast_mover_never_passes_through_the_robot() {
    let m = map("(name: \"mover\", boundary: [(0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (0.0, 5.0)],
          moving_obstacles: [(shape: Box(half_extents: (0.025, 0.5)), path: [(0.5, 2.5), (7.5, 2.5)], speed: 1.3, mode: PingPong)],
          task: Fixed(start: (x: 4.0, y: 1.0), goal: (x: 4.0, y: 4.5)))");
    for shape in [JitterShape::Uniform, JitterShape::Gaussian] {
        let config = EnvConfig { collision_range: 0.0, ..EnvConfig::for_map(&m) }.with_world(largest_jitter(shape));
        let mut env = Env::new(Arc::new(m.clone()), config).unwrap();
        for k in 0..200u64 {
            let x = 1.5 + (k % 100) as f32 * 0.05;
            env.reset(Some(k)).unwrap();
            env.reset_to(Pose::new(x, 2.5, 0.0), Vec2::new(4.0, 4.5)).unwrap();
            let hit = (0..30).any(|_| {
                let step = env.step(Action::new(0.0, 0.0)).unwrap();
                step.outcome == Outcome::Collided && step.info.collision == Some(CollisionKind::Contact)
            });
            assert!(hit, "{shape:?}: robot at x = {x} was never hit by the bar sweeping through it");
        }
    }
}

use crate::support::reactive;
use reactive::Reactive;

#[test]
fn same_seed_same_gazebo_episode_and_different_seeds_differ() {
    for name in ["t_map_1", "dynamic_map", "pre_map_1"] {
        let m = builtin::map(name).unwrap();
        let mut env = env_with(&m, WorldConfig::gazebo());
        let mut episode = |seed| {
            let obs = env.reset(Some(seed)).unwrap();
            let record = drive_agent(&mut env, &mut Reactive).unwrap();
            (obs.scan, env.start(), record.poses, record.outcome, env.time())
        };
        let a = episode(3);
        assert_eq!(a, episode(3), "{name}: same seed, different episode");
        let b = episode(4);
        assert_ne!(a.0, b.0, "{name}: different seeds, same first scan");
        assert_ne!(a.2, b.2, "{name}: different seeds, same trajectory");
    }
    // The vector env's parallel stepping stays equal to sequential in the gazebo world.
    let m = Arc::new(builtin::map("dynamic_map").unwrap());
    let config = EnvConfig::for_map(&m).with_world(WorldConfig::gazebo());
    let run = |threads| {
        let mut venv = VecEnv::new(m.clone(), config.clone(), 4).unwrap().with_threads(threads).unwrap();
        venv.reset(11).unwrap();
        let mut obs = Vec::new();
        for k in 0..60 {
            let actions: Vec<Action> = (0..4).map(|i| Action::new(0.2 + 0.1 * i as f32, 0.3 * ((k + i) % 3) as f32 - 0.3)).collect();
            obs.extend_from_slice(venv.step(&actions).unwrap().observations);
        }
        obs
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn the_gazebo_start_noise_moves_a_fixed_start() {
    let m = builtin::map("t_map_1").unwrap();
    let mut env = env_with(&m, WorldConfig::gazebo());
    let starts: Vec<Pose> = (0..20)
        .map(|seed| {
            env.reset(Some(seed)).unwrap();
            env.start()
        })
        .collect();
    assert!(starts.windows(2).all(|w| w[0] != w[1]), "{starts:?}");
}

fn config_error(world: WorldConfig) -> String {
    match EnvConfig::default().with_world(world.clone()).validate() {
        Err(Error::InvalidConfig { field, .. }) => {
            // Env::new refuses it the same way.
            assert!(matches!(
                Env::new(Arc::new(room()), EnvConfig::default().with_world(world)),
                Err(Error::InvalidConfig { field: f, .. }) if f == field
            ));
            field.to_string()
        }
        other => panic!("expected an InvalidConfig error, got {other:?}"),
    }
}

#[test]
fn bad_world_settings_are_errors_naming_the_field() {
    let ideal = WorldConfig::ideal;
    let laser = |l: LaserNoise| WorldConfig { laser: l, ..ideal() };
    let actuation = |a: Actuation| WorldConfig { actuation: a, ..ideal() };
    let cases: Vec<(WorldConfig, &str)> = vec![
        (laser(LaserNoise { noise_std: f32::NAN, ..LaserNoise::default() }), "world.laser.noise_std"),
        (laser(LaserNoise { noise_std: -0.01, ..LaserNoise::default() }), "world.laser.noise_std"),
        (laser(LaserNoise { noise_std: f32::INFINITY, ..LaserNoise::default() }), "world.laser.noise_std"),
        (laser(LaserNoise { quantisation_step: -1.0, ..LaserNoise::default() }), "world.laser.quantisation_step"),
        (laser(LaserNoise { dropout_probability: 1.5, ..LaserNoise::default() }), "world.laser.dropout_probability"),
        (laser(LaserNoise { dropout_probability: f32::NAN, ..LaserNoise::default() }), "world.laser.dropout_probability"),
        (actuation(Actuation { linear_acceleration: 0.0, ..Actuation::default() }), "world.actuation.linear_acceleration"),
        (actuation(Actuation { angular_acceleration: f32::NAN, ..Actuation::default() }), "world.actuation.angular_acceleration"),
        (actuation(Actuation { linear_noise_std: -0.1, ..Actuation::default() }), "world.actuation.linear_noise_std"),
        (actuation(Actuation { angular_noise_std: f32::NAN, ..Actuation::default() }), "world.actuation.angular_noise_std"),
        (WorldConfig { step_jitter: StepJitter { shape: JitterShape::Uniform, spread: 1.0 }, ..ideal() }, "world.step_jitter.spread"),
        (WorldConfig { step_jitter: StepJitter { shape: JitterShape::Gaussian, spread: 2.0 }, ..ideal() }, "world.step_jitter.spread"),
        (WorldConfig { step_jitter: StepJitter { shape: JitterShape::Uniform, spread: -0.1 }, ..ideal() }, "world.step_jitter.spread"),
        (WorldConfig { start: StartNoise { position_std: f32::NAN, ..StartNoise::default() }, ..ideal() }, "world.start.position_std"),
        (WorldConfig { start: StartNoise { heading_std: -1.0, ..StartNoise::default() }, ..ideal() }, "world.start.heading_std"),
        (WorldConfig { start: StartNoise { truncation: 0.0, ..StartNoise::default() }, ..ideal() }, "world.start.truncation"),
    ];
    for (world, field) in cases {
        assert_eq!(config_error(world.clone()), field, "{world:?}");
    }
    // Range noise set in both places.
    let mut both = EnvConfig::default().with_world(WorldConfig::gazebo());
    both.laser.noise_std = 0.02;
    assert!(matches!(both.validate(), Err(Error::InvalidConfig { field: "world.laser.noise_std", .. })));

    // The same in a map file: the error names the file and the field.
    let with = |world: &str| {
        Map::from_ron_str(
            &format!(
                "(name: \"room\", boundary: [(0.0, 0.0), (8.0, 0.0), (8.0, 8.0), (0.0, 8.0)],
                  task: Fixed(start: (x: 4.0, y: 4.0), goal: (x: 7.0, y: 7.0)), {world})"
            ),
            "bad.ron",
        )
    };
    for (world, field) in [
        ("world: (laser: (dropout_probability: 1.01))", "world.laser.dropout_probability"),
        ("world: (preset: Gazebo, step_jitter: (spread: 1.0))", "world.step_jitter.spread"),
        ("world: (start: (position_std: -0.5))", "world.start.position_std"),
        ("world: (actuation: (linear_acceleration: NaN))", "world.actuation.linear_acceleration"),
        ("world: (preset: Gazebo), laser: (noise_std: 0.02)", "world.laser.noise_std"),
    ] {
        match with(world) {
            Err(Error::InvalidMap { file, field: f, .. }) => assert_eq!((file.as_str(), f.as_str()), ("bad.ron", field), "{world}"),
            other => panic!("{world}: expected an InvalidMap error, got {other:?}"),
        }
    }
    assert!(matches!(with("world: (preset: Gazebo, laser: (noise: 0.1))"), Err(Error::Parse { .. })));
    assert!(matches!(with("world: (preset: Gazeboo)"), Err(Error::Parse { .. })));
}

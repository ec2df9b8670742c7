//! Motion, collisions, outcomes, determinism and the vector env.

use std::sync::Arc;

use navsim::{builtin, integrate_unicycle, Action, CollisionKind, Env, EnvConfig, Map, Outcome, Pose, Vec2, VecEnv};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn map(ron: &str) -> Map {
    Map::from_ron_str(ron, "test").unwrap()
}

/// A 10 m × 4 m room with a 5 cm wall across it at x = 5 (a gap at the top so tasks exist).
fn thin_wall_map() -> Map {
    map("(name: \"thin\", boundary: [(0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (0.0, 4.0)],
          obstacles: [Wall(from: (5.0, 0.0), to: (5.0, 3.0), thickness: 0.05)],
          task: Fixed(start: (x: 1.0, y: 1.5), goal: (x: 9.0, y: 1.5)))")
}

fn laser_rule_off(map: &Map) -> EnvConfig {
    // Only geometric contact counts, so the tests below exercise the substep test itself.
    EnvConfig { collision_range: 0.0, ..EnvConfig::for_map(map) }
}

#[test]
fn unicycle_arc_is_exact() {
    let start = Pose::new(1.0, 2.0, 0.3);
    for a in [Action::new(0.8, 0.5), Action::new(0.5, -0.37), Action::new(0.6, 0.0), Action::new(0.0, 0.5)] {
        let exact = integrate_unicycle(start, a, 0.5);
        // Fine Euler integration in f64 as ground truth.
        let (mut x, mut y, mut th) = (start.x as f64, start.y as f64, start.theta as f64);
        let h = 0.5 / 100_000.0;
        for _ in 0..100_000 {
            x += a.v as f64 * h * th.cos();
            y += a.v as f64 * h * th.sin();
            th += a.w as f64 * h;
        }
        let euler = Pose::new(x as f32, y as f32, th as f32);
        assert!((exact.x - euler.x).abs() < 1e-4 && (exact.y - euler.y).abs() < 1e-4, "{a:?}: {exact:?} vs {euler:?}");
        assert!((exact.theta - euler.theta).abs() < 1e-4);
        // Composition: two half steps equal one step.
        let half = integrate_unicycle(integrate_unicycle(start, a, 0.25), a, 0.25);
        assert!((half.x - exact.x).abs() < 1e-5 && (half.y - exact.y).abs() < 1e-5);
    }
}

#[test]
fn robot_never_passes_through_a_5cm_wall() {
    let m = thin_wall_map();
    let config = laser_rule_off(&m);
    let mut env = Env::new(Arc::new(m.clone()), config.clone()).unwrap();
    // Many start offsets, so every phase of the 0.4 m step relative to the wall is tried.
    for k in 0..200 {
        let x0 = 3.0 + k as f32 * 0.002;
        env.reset_to(Pose::new(x0, 1.5, 0.0), Vec2::new(9.0, 1.5)).unwrap();
        let outcome = loop {
            let step = env.step(Action::new(0.8, 0.0)).unwrap();
            assert!(step.info.pose.x < 5.0, "start {x0}: robot went through the wall to {:?}", step.info.pose);
            if step.outcome != Outcome::Running {
                break step;
            }
        };
        assert_eq!(outcome.outcome, Outcome::Collided);
        assert_eq!(outcome.info.collision, Some(CollisionKind::Contact));
        assert!(outcome.info.pose.x > 5.0 - 0.025 - 0.15 - 0.05, "stopped at contact, not before: {:?}", outcome.info.pose);
    }
    // The same test with a single substep tunnels for some offsets: substeps are what prevent it.
    let mut coarse = Env::new(Arc::new(m), config.with_substeps(1)).unwrap();
    let tunnelled = (0..200).any(|k| {
        coarse.reset_to(Pose::new(3.0 + k as f32 * 0.002, 1.5, 0.0), Vec2::new(9.0, 1.5)).unwrap();
        (0..20).any(|_| match coarse.step(Action::new(0.8, 0.0)) {
            Ok(step) => step.info.pose.x > 5.2,
            Err(_) => false,
        })
    });
    assert!(tunnelled, "with one substep a 0.4 m step should be able to jump the 0.35 m contact band");
}

#[test]
fn fast_moving_obstacle_cannot_pass_through_the_robot() {
    // A 5 cm thick bar crossing at 1.3 m/s; the robot stands still in its way.
    let m = map("(name: \"mover\", boundary: [(0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (0.0, 5.0)],
          moving_obstacles: [(shape: Box(half_extents: (0.025, 0.5)), path: [(0.5, 2.5), (7.5, 2.5)], speed: 1.3, mode: PingPong)],
          task: Fixed(start: (x: 4.0, y: 1.0), goal: (x: 4.0, y: 4.5)))");
    let mut env = Env::new(Arc::new(m.clone()), laser_rule_off(&m)).unwrap();
    for k in 0..100 {
        let x = 1.5 + k as f32 * 0.05;
        // In the bar's lane, ahead of it (the bar starts at x = 0.5).
        env.reset_to(Pose::new(x, 2.5, 0.0), Vec2::new(4.0, 4.5)).unwrap();
        let mut hit = false;
        for _ in 0..30 {
            let step = env.step(Action::new(0.0, 0.0)).unwrap();
            if step.outcome == Outcome::Collided {
                assert_eq!(step.info.collision, Some(CollisionKind::Contact));
                hit = true;
                break;
            }
        }
        assert!(hit, "robot at x = {x} was never hit by the bar sweeping through it");
    }
}

#[test]
fn laser_rule_declares_collision_below_0_2_m() {
    let m = thin_wall_map();
    let mut env = Env::new(Arc::new(m), EnvConfig::for_map(&thin_wall_map())).unwrap();
    env.reset_to(Pose::new(4.0, 1.5, 0.0), Vec2::new(9.0, 1.5)).unwrap();
    let last = loop {
        let step = env.step(Action::new(0.1, 0.0)).unwrap();
        if step.outcome != Outcome::Running {
            break step;
        }
        assert!(step.info.min_range >= 0.2);
    };
    assert_eq!(last.outcome, Outcome::Collided);
    assert_eq!(last.info.collision, Some(CollisionKind::Laser));
    assert!(last.info.min_range < 0.2 && last.terminated && !last.truncated);
}

#[test]
fn step_limit_truncates_and_arrival_terminates() {
    let mut env = Env::for_map(builtin::map("t_map_1").unwrap()).unwrap();
    env.reset(Some(1)).unwrap();
    for i in 1..=200 {
        let step = env.step(Action::new(0.0, 0.5)).unwrap(); // spin in place
        if i < 200 {
            assert_eq!(step.outcome, Outcome::Running);
            assert!(!step.terminated && !step.truncated);
        } else {
            assert_eq!(step.outcome, Outcome::TimedOut);
            assert!(step.truncated && !step.terminated, "the step limit truncates, it does not terminate");
            assert_eq!(step.info.steps, 200);
        }
    }
    assert!(matches!(env.step(Action::new(0.1, 0.0)), Err(navsim::Error::EpisodeOver { outcome: Outcome::TimedOut })));

    env.reset_to(Pose::new(5.5, 4.0, 0.0), Vec2::new(7.0, 4.0)).unwrap();
    let step = loop {
        let step = env.step(Action::new(0.8, 0.0)).unwrap();
        if step.outcome != Outcome::Running {
            break step;
        }
    };
    assert_eq!(step.outcome, Outcome::Arrived);
    assert!(step.terminated && !step.truncated && step.info.goal_distance < 0.5);
    assert!(step.info.prev_goal_distance > step.info.goal_distance);
}

#[test]
fn observation_goal_frame_and_clipping() {
    let mut env = Env::for_map(builtin::map("t_map_1").unwrap()).unwrap();
    let obs = env.reset(None).unwrap();
    // Start (1, 1) facing +x, goal (7, 4): bearing atan2(3, 6) to the left.
    assert!((obs.goal_distance - (36.0f32 + 9.0).sqrt()).abs() < 1e-5);
    assert!((obs.goal_bearing - (3.0f32).atan2(6.0)).abs() < 1e-5);
    assert_eq!(obs.prev_action, Action::default());
    let step = env.step(Action::new(5.0, -3.0)).unwrap();
    assert_eq!(step.info.applied_action, Action::new(0.8, -0.5), "commands are clipped to the robot's limits");
    assert_eq!(step.observation.prev_action, Action::new(0.8, -0.5));
    assert_eq!(step.observation.to_flat().len(), 94);
}

#[test]
fn nan_and_infinite_actions_are_errors() {
    let mut env = Env::for_map(builtin::map("t_map_1").unwrap()).unwrap();
    assert!(matches!(env.step(Action::new(f32::NAN, 0.0)), Err(navsim::Error::InvalidAction { field: "v", .. })));
    assert!(matches!(env.step(Action::new(0.1, f32::INFINITY)), Err(navsim::Error::InvalidAction { field: "w", .. })));
    // The env is untouched and still usable.
    assert_eq!(env.steps(), 0);
    env.step(Action::new(0.1, 0.0)).unwrap();
}

fn random_rollout(seed: u64, noise: f32) -> Vec<(Pose, Vec<f32>, Outcome)> {
    let m = builtin::map("pre_map_3").unwrap();
    let mut env = Env::new(Arc::new(m.clone()), EnvConfig::for_map(&m).with_noise(noise)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    env.reset(Some(seed)).unwrap();
    let mut out = Vec::new();
    for _ in 0..5 {
        loop {
            let a = Action::new(rng.random_range(0.0..0.8), rng.random_range(-0.5..0.5));
            let s = env.step(a).unwrap();
            out.push((s.info.pose, s.observation.scan.clone(), s.outcome));
            if s.outcome.is_done() {
                env.reset(None).unwrap();
                break;
            }
        }
    }
    out
}

#[test]
fn same_seed_same_trajectories() {
    assert_eq!(random_rollout(11, 0.02), random_rollout(11, 0.02));
    assert_ne!(random_rollout(11, 0.02), random_rollout(12, 0.02));
    // Noise is seeded too: same poses, different scans than the noiseless run.
    let (noisy, clean) = (random_rollout(11, 0.02), random_rollout(11, 0.0));
    assert_ne!(noisy[0].1, clean[0].1);
}

#[test]
fn vec_env_parallel_equals_sequential_with_autoreset() {
    let m = Arc::new(builtin::map("dynamic_map").unwrap());
    let config = EnvConfig::for_map(&m);
    let run = |threads: usize| {
        let mut venv = VecEnv::new(m.clone(), config.clone(), 8).unwrap().with_threads(threads).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut log = vec![venv.reset(40).unwrap().to_vec()];
        let mut dones = 0;
        for _ in 0..300 {
            let actions: Vec<Action> = (0..8).map(|_| Action::new(rng.random_range(0.0..0.8), rng.random_range(-0.5..0.5))).collect();
            let step = venv.step(&actions).unwrap();
            for (i, r) in step.results.iter().enumerate() {
                assert_eq!(r.final_observation.is_some(), r.outcome.is_done());
                if let Some(last) = &r.final_observation {
                    dones += 1;
                    // The buffer row is the next episode's first observation, not the last one.
                    let row = &step.observations[i * 94..(i + 1) * 94];
                    assert_eq!(row[92..94], [0.0, 0.0], "a fresh episode has no previous action");
                    assert_ne!(row, last.to_flat().as_slice());
                }
            }
            log.push(step.observations.to_vec());
        }
        (log, dones)
    };
    let (sequential, dones) = run(1);
    assert!(dones > 8, "episodes should end and autoreset ({dones})");
    assert_eq!(sequential, run(2).0);
}

/// A vector env over a map pool: vector episode e runs on map e mod pool, autoreset moves an env
/// to its next map, and threads change nothing.
#[test]
fn vec_env_over_a_map_pool_cycles_the_maps_and_is_thread_independent() {
    let names = ["t_map_1", "t_map_2", "gt_map_1"];
    let maps: Vec<Arc<Map>> = names.iter().map(|m| Arc::new(builtin::map(m).unwrap())).collect();
    let config = EnvConfig::for_map(&maps[0]);
    let run = |threads: usize| {
        let mut venv = VecEnv::over_maps(maps.clone(), config.clone(), 4).unwrap().with_threads(threads).unwrap();
        venv.reset(9).unwrap();
        let mut visits: Vec<Vec<String>> = venv.envs().iter().map(|e| vec![e.map().name().to_string()]).collect();
        let mut log = Vec::new();
        for _ in 0..400 {
            let step = venv.step(&[Action::new(0.8, 0.1); 4]).unwrap();
            log.push(step.observations.to_vec());
            let ended: Vec<usize> = step.results.iter().enumerate().filter(|(_, r)| r.outcome.is_done()).map(|(i, _)| i).collect();
            for i in ended {
                visits[i].push(venv.envs()[i].map().name().to_string());
            }
        }
        (visits, log)
    };
    let (visits, log) = run(1);
    for (i, v) in visits.iter().enumerate() {
        assert!(v.len() >= 3, "env {i} should finish episodes: {v:?}");
        for (k, name) in v.iter().enumerate() {
            assert_eq!(name, names[(i + 4 * k) % 3], "env {i}, episode {k}");
        }
    }
    assert_eq!(log, run(2).1, "parallel stepping must match sequential");
    let odd = Arc::new(builtin::map("t_map_1").unwrap());
    assert!(VecEnv::over_maps(vec![], config.clone(), 2).is_err());
    assert!(VecEnv::over_maps(vec![odd], config, 0).is_err());
}

#[test]
fn vec_env_rejects_wrong_action_count() {
    let m = Arc::new(builtin::map("t_map_1").unwrap());
    let mut venv = VecEnv::new(m.clone(), EnvConfig::for_map(&m), 3).unwrap();
    assert!(matches!(venv.step(&[Action::default()]), Err(navsim::Error::ActionCount { expected: 3, got: 1 })));
}

#[test]
fn random_obstacle_phase_is_seeded_per_episode() {
    let m = builtin::map("dynamic_map").unwrap();
    assert!(m.spec().random_obstacle_phase);
    let mut env = Env::for_map(m).unwrap();
    let mover_at_reset = |env: &mut Env, seed: Option<u64>| {
        env.reset(seed).unwrap();
        env.movers()[0].position_at(env.obstacle_clock())
    };
    let a = mover_at_reset(&mut env, Some(1));
    let b = mover_at_reset(&mut env, None);
    assert_ne!(a, b, "consecutive episodes start at different phases");
    assert_eq!(a, mover_at_reset(&mut env, Some(1)), "the same seed gives the same phase");
    // The scan sees the obstacle where the clock puts it.
    assert_eq!(env.time(), 0.0);
}

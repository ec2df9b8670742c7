//! Observations that carry motion (issue 40): the stack of earlier scans, the scan difference and
//! the privileged mover slots, after reset, along an episode and across a vector env's autoreset.

use std::sync::Arc;

use navsim::observation::{ObservationConfig, MOVER_FEATURES};
use navsim::{builtin, Action, Env, EnvConfig, Error, Vec2, VecEnv};

const BEAMS: usize = 90;

fn env_with(map: &str, observation: ObservationConfig) -> Env {
    let m = Arc::new(builtin::map(map).unwrap());
    let config = EnvConfig::for_map(&m).with_observation(observation);
    Env::new(m, config).unwrap()
}

/// The `k`-th block of `BEAMS` values after the paper's `BEAMS + 4`.
fn block(flat: &[f32], k: usize) -> &[f32] {
    let start = BEAMS + 4 + k * BEAMS;
    &flat[start..start + BEAMS]
}

#[test]
fn the_default_is_the_papers_observation_and_is_not_serialised() {
    let m = builtin::map("t_map_1_v2").unwrap();
    let config = EnvConfig::for_map(&m);
    assert!(config.observation.is_paper());
    assert_eq!(config.observation_len(), BEAMS + 4);
    let mut env = Env::new(Arc::new(m), config.clone()).unwrap();
    let obs = env.reset(Some(3)).unwrap();
    assert!(obs.motion.is_empty());
    assert_eq!(obs.to_flat().len(), BEAMS + 4);
    let text = ron::to_string(&config).unwrap();
    assert!(!text.contains("observation"), "{text}");
    let back: EnvConfig = ron::from_str(&text).unwrap();
    assert_eq!(back, config);
}

#[test]
fn earlier_scans_repeat_the_first_after_reset_then_shift_newest_first() {
    let observation = ObservationConfig { past_scans: 2, scan_difference: true, movers: 0 };
    let mut env = env_with("t_map_1_v2", observation);
    assert_eq!(env.observation_len(), BEAMS + 4 + 3 * BEAMS);
    let s0 = env.reset(Some(7)).unwrap().to_flat();
    assert_eq!(s0.len(), BEAMS + 4 + 3 * BEAMS);
    let scan0 = s0[..BEAMS].to_vec();
    assert_eq!(block(&s0, 0), &scan0[..], "t = 0: the earlier scans are the first one");
    assert_eq!(block(&s0, 1), &scan0[..]);
    assert!(block(&s0, 2).iter().all(|&d| d == 0.0), "t = 0: no difference");
    let mut scans = vec![scan0];
    for t in 1..=4 {
        let step = env.step(Action::new(0.8, 0.3)).unwrap();
        let flat = step.observation.to_flat();
        assert_eq!(flat, env.observation().to_flat(), "the step's observation is the env's");
        let mut written = vec![0.0; env.observation_len()];
        env.write_flat_observation(&mut written);
        assert_eq!(written, flat, "write_flat_observation writes the same");
        let now = flat[..BEAMS].to_vec();
        assert_ne!(now, scans[t - 1], "the robot moved, so the scan changed (else the test means nothing)");
        assert_eq!(block(&flat, 0), &scans[t - 1][..], "t = {t}: newest earlier scan");
        assert_eq!(block(&flat, 1), &scans[t.saturating_sub(2)][..], "t = {t}: the one before");
        let diff: Vec<f32> = now.iter().zip(&scans[t - 1]).map(|(a, b)| a - b).collect();
        assert_eq!(block(&flat, 2), &diff[..], "t = {t}: scan difference");
        scans.push(now);
    }
    // a new episode forgets the old one
    let fresh = env.reset(Some(8)).unwrap().to_flat();
    assert_eq!(block(&fresh, 0), &fresh[..BEAMS]);
    assert_eq!(block(&fresh, 1), &fresh[..BEAMS]);
}

#[test]
fn a_vector_env_resets_the_stack_on_autoreset() {
    let m = Arc::new(builtin::map("dynamic_map_v2").unwrap());
    let observation = ObservationConfig { past_scans: 3, scan_difference: false, movers: 0 };
    let config = EnvConfig::for_map(&m).with_observation(observation);
    let width = BEAMS + 4 + 3 * BEAMS;
    let mut venv = VecEnv::new(m, config, 4).unwrap();
    assert_eq!(venv.observation_len(), width);
    venv.reset(11).unwrap();
    let mut autoresets = 0;
    for t in 0..400 {
        // full speed ahead: episodes end by collision or arrival, and autoreset
        let step = venv.step(&[Action::new(0.8, if t % 20 < 10 { 0.4 } else { -0.4 }); 4]).unwrap();
        for (i, r) in step.results.iter().enumerate() {
            let row = &step.observations[i * width..(i + 1) * width];
            if let Some(last) = &r.final_observation {
                autoresets += 1;
                assert_eq!(last.motion.len(), 3 * BEAMS, "the final observation keeps its stack");
                for k in 0..3 {
                    assert_eq!(block(row, k), &row[..BEAMS], "env {i}: the next episode's stack is its first scan");
                }
            }
        }
    }
    assert!(autoresets >= 4, "episodes must end for the test to mean anything ({autoresets})");
}

#[test]
fn mover_slots_give_the_nearest_movers_relative_position_and_velocity() {
    let observation = ObservationConfig { past_scans: 0, scan_difference: false, movers: 2 };
    let mut env = env_with("dynamic_map_v2", observation);
    assert_eq!(env.movers().len(), 1, "the dynamic map has one mover");
    env.reset(Some(5)).unwrap();
    for _ in 0..6 {
        let flat = env.step(Action::new(0.4, 0.2)).unwrap().observation.to_flat();
        let slot = &flat[BEAMS + 4..BEAMS + 4 + MOVER_FEATURES];
        let mover = &env.movers()[0];
        let clock = env.obstacle_clock();
        let pose = env.pose();
        let offset = (mover.position_at(clock) - pose.position()).rotated(-pose.theta);
        let robot = Vec2::new(env.velocity().v * pose.theta.cos(), env.velocity().v * pose.theta.sin());
        let relative = (mover.velocity_at(clock) - robot).rotated(-pose.theta);
        assert_eq!(slot, [1.0, offset.x, offset.y, relative.x, relative.y]);
        assert!(relative.length() > 0.5, "the box moves at 1.3 m/s");
        assert_eq!(flat[BEAMS + 4 + MOVER_FEATURES..], [0.0; MOVER_FEATURES], "an absent mover's slot is zero");
    }
    let mut still = env_with("t_map_1_v2", observation);
    let flat = still.reset(Some(1)).unwrap().to_flat();
    assert!(flat[BEAMS + 4..].iter().all(|&v| v == 0.0), "a map without movers fills no slot");
}

#[test]
fn a_movers_velocity_is_its_speed_along_its_segment() {
    let env = env_with("dynamic_map_v2", ObservationConfig::default());
    let mover = &env.movers()[0];
    let mut checked = 0;
    for k in 0..200 {
        let t = 0.05 * k as f32;
        let (a, b) = (mover.position_at(t - 1e-2), mover.position_at(t + 1e-2));
        let finite = (b - a) * (1.0 / 2e-2);
        let v = mover.velocity_at(t);
        // away from a turn, the finite difference is the velocity
        if (finite.length() - v.length()).abs() < 1e-2 {
            assert!((finite - v).length() < 0.05, "t = {t}: {v:?} against {finite:?}");
            checked += 1;
        }
    }
    assert!(checked > 150, "{checked}");
}

#[test]
fn absurd_sizes_are_errors_that_name_the_field() {
    let m = Arc::new(builtin::map("t_map_1_v2").unwrap());
    for (observation, field) in [
        (ObservationConfig { past_scans: 65, ..Default::default() }, "observation.past_scans"),
        (ObservationConfig { movers: 1000, ..Default::default() }, "observation.movers"),
    ] {
        let config = EnvConfig::for_map(&m).with_observation(observation);
        match Env::new(m.clone(), config) {
            Err(Error::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
            other => panic!("expected an error naming {field}, got {other:?}"),
        }
    }
    let text = "(observation: (past_scans: 2, stack: 3))";
    let err = ron::from_str::<EnvConfig>(text).unwrap_err().to_string();
    assert!(err.contains("stack"), "{err}");
}

/// Every collision says what it was with: on a map without movers always the static geometry; on
/// the dynamic map both kinds occur, and a collision put down to the mover is one where the mover
/// is the nearer obstacle (or was touched).
#[test]
fn a_collision_says_whether_it_was_with_the_mover() {
    use navsim::{Obstacle, Outcome};
    let mut kinds = std::collections::HashMap::new();
    for map in ["t_map_1_v2", "dynamic_map_v2"] {
        let mut env = env_with(map, ObservationConfig::default());
        for seed in 0..120u64 {
            env.reset(Some(seed)).unwrap();
            let turn = if seed % 2 == 0 { 0.25 } else { -0.25 };
            loop {
                let step = env.step(Action::new(0.8, turn)).unwrap();
                if step.outcome == Outcome::Collided {
                    let with = step.info.collided_with.expect("a collision names what it hit");
                    if with == Obstacle::Mover {
                        let p = env.pose().position();
                        let mover = env.movers()[0].distance_at(p, env.obstacle_clock());
                        assert!(mover <= env.geometry().distance(p) + 1e-4, "{map} seed {seed}: the mover is the nearer obstacle");
                    }
                    *kinds.entry((map, with)).or_insert(0) += 1;
                } else {
                    assert_eq!(step.info.collided_with, None);
                }
                if step.outcome.is_done() {
                    break;
                }
            }
        }
    }
    assert_eq!(kinds.get(&("t_map_1_v2", Obstacle::Mover)), None, "{kinds:?}");
    assert!(kinds.contains_key(&("t_map_1_v2", Obstacle::Static)), "{kinds:?}");
    assert!(kinds.get(&("dynamic_map_v2", Obstacle::Mover)).copied().unwrap_or(0) >= 3, "{kinds:?}");
    assert!(kinds.contains_key(&("dynamic_map_v2", Obstacle::Static)), "{kinds:?}");
}

//! The one task sampler (`navsim::task::TaskSampler`): the swept-path variant gives exactly what
//! the dataset's former copy gave (same draws, same answers, 10,000 attempts, `None` → error),
//! and the env's resets are unchanged (`tests/episodes_unchanged.rs` pins them bit for bit).

use navsim::task::TaskSampler;
use navsim::{builtin, Env, Error, Pose, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The dataset's former `sample_task` (root package, `src/dataset.rs`), verbatim but for names.
fn reference_dataset_sampler(env: &Env, seed: u64, min_distance: f32, clearance: f32) -> Option<(Pose, Vec2)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (lo, hi) = env.map().bounds();
    let free = |p: Vec2| env.geometry().clearance(p) >= clearance && env.movers().iter().all(|m| m.distance_to_swept_path(p) >= clearance);
    let mut start = None;
    for _ in 0..10_000 {
        let p = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
        if !free(p) {
            continue;
        }
        match start {
            None => start = Some(p),
            Some(s) if s.distance(p) >= min_distance => {
                let heading = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
                return Some((Pose::new(s.x, s.y, heading), p));
            }
            Some(_) => {}
        }
    }
    None
}

#[test]
fn the_swept_variant_equals_the_datasets_former_copy() {
    let mut compared = 0;
    for name in builtin::NAMES {
        let env = Env::for_map(builtin::map(name).unwrap()).unwrap();
        for (min_distance, clearance) in [(1.0, 0.3), (3.0, 0.5), (6.0, 0.8)] {
            let sampler = TaskSampler::new(min_distance, clearance).with_attempts(10_000);
            for seed in 0..60 {
                let want = reference_dataset_sampler(&env, seed, min_distance, clearance);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let got = env.sample_task_for_any_phase(&sampler, &mut rng).ok();
                assert_eq!(got, want, "{name} seed {seed} ({min_distance}, {clearance})");
                compared += 1;
            }
        }
    }
    assert_eq!(compared, builtin::NAMES.len() * 3 * 60);
}

#[test]
fn an_impossible_task_is_an_error_naming_the_map() {
    let env = Env::for_map(builtin::map("pre_map_1").unwrap()).unwrap();
    let sampler = TaskSampler::new(1.0, 50.0).with_attempts(10_000);
    assert_eq!(reference_dataset_sampler(&env, 3, 1.0, 50.0), None);
    let err = env.sample_task_for_any_phase(&sampler, &mut ChaCha8Rng::seed_from_u64(3)).unwrap_err();
    assert!(matches!(&err, Error::TaskSampling { map, attempts: 10_000, .. } if map == "pre_map_1"), "{err:?}");
    assert!(err.to_string().contains("pre_map_1"), "{err}");
}

#[test]
fn the_generic_sampler_follows_the_documented_draw_order() {
    // On an empty 10 × 10 box every point is free: the first two draws are the start, the next
    // two the goal (if far enough), the fifth the heading.
    let bounds = (Vec2::new(0.0, 0.0), Vec2::new(10.0, 10.0));
    let sampler = TaskSampler::new(0.0, 0.0);
    let (start, goal) = sampler.sample(bounds, &mut ChaCha8Rng::seed_from_u64(9), |_| 1.0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let s = Vec2::new(rng.random_range(0.0..10.0), rng.random_range(0.0..10.0));
    let g = Vec2::new(rng.random_range(0.0..10.0), rng.random_range(0.0..10.0));
    let heading = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
    assert_eq!((start, goal), (Pose::new(s.x, s.y, heading), g));
    // A NaN clearance rejects the point; no attempts, no task.
    assert_eq!(sampler.sample(bounds, &mut rng, |_| f32::NAN), None);
    assert_eq!(sampler.with_attempts(0).sample(bounds, &mut rng, |_| 1.0), None);
}

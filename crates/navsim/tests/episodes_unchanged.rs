//! Before/after evidence for restructurings: the reset tasks and the final states of a few
//! episodes, bit for bit, as recorded before the task sampler moved to `navsim::task` (issue 12).
//! A change to the laser, the physics, the sampler's draws or the episode loop shows up here.

use navsim::rollout::drive_agent;
use navsim::{builtin, Env, EnvConfig, Outcome};

/// FNV-1a over the bits of `values` (a stable digest for the expected values).
fn digest(values: &[f32]) -> u64 {
    use std::hash::Hasher;
    let mut h = fnv::FnvHasher::default();
    for v in values {
        h.write(&v.to_bits().to_le_bytes());
    }
    h.finish()
}

use crate::support::reactive;
use reactive::Reactive;

/// Start pose, goal, final pose, steps and outcome of one episode with a reactive controller,
/// through the one episode driver (the digests were recorded with a hand-written loop before it).
fn episode(env: &mut Env, seed: u64) -> (Vec<f32>, u32, Outcome) {
    env.reset(Some(seed)).unwrap();
    let (s, g) = (env.start(), env.goal());
    let record = drive_agent(env, &mut Reactive).unwrap();
    let p = env.pose();
    assert_eq!(record.poses.last(), Some(&p));
    (vec![s.x, s.y, s.theta, g.x, g.y, p.x, p.y, p.theta], env.steps(), record.outcome)
}

/// The maps the digests were recorded on: the ten v1 maps (the v2 maps came later).
const V1_MAPS: &[&str] =
    &["pre_map_1", "pre_map_2", "pre_map_3", "pre_map_4", "pre_map_5", "t_map_1", "t_map_2", "gt_map_1", "gt_map_2", "dynamic_map"];

fn all_episodes(noise: f32) -> Vec<String> {
    let mut lines = Vec::new();
    for name in V1_MAPS {
        let map = builtin::map(name).unwrap();
        let config = EnvConfig::for_map(&map).with_noise(noise);
        let mut env = Env::new(std::sync::Arc::new(map), config).unwrap();
        for seed in [0u64, 1, 17] {
            let (values, steps, outcome) = episode(&mut env, seed);
            lines.push(format!("{name} {seed}: {:016x} {steps} {outcome:?}", digest(&values)));
        }
    }
    lines
}

/// 200 successive resets after one seed on every map with a random task (or obstacle phase).
fn reset_digest(name: &str) -> u64 {
    let map = builtin::map(name).unwrap();
    let mut env = Env::for_map(map).unwrap();
    env.reset(Some(12345)).unwrap();
    let mut values = Vec::new();
    for _ in 0..200 {
        env.reset(None).unwrap();
        let (s, g) = (env.start(), env.goal());
        values.extend([s.x, s.y, s.theta, g.x, g.y, env.obstacle_clock()]);
    }
    digest(&values)
}

#[test]
#[ignore = "prints the values to record; run with --ignored --nocapture"]
fn print_current_values() {
    for l in all_episodes(0.0) {
        println!("\"{l}\",");
    }
    for l in all_episodes(0.05) {
        println!("noise \"{l}\",");
    }
    for name in ["pre_map_1", "pre_map_2", "pre_map_3", "pre_map_4", "pre_map_5", "dynamic_map"] {
        println!("(\"{name}\", 0x{:016x}),", reset_digest(name));
    }
}

/// Recorded at commit 87ab25e (before issue 12's changes to navsim).
const EPISODES: &[&str] = &[
    "pre_map_1 0: eccff51d9dfd6b55 41 Arrived",
    "pre_map_1 1: 09f9fd0fc92b24f7 5 Collided",
    "pre_map_1 17: fb51f4a8f188f6f7 2 Collided",
    "pre_map_2 0: 0429cfade74a69c0 12 Arrived",
    "pre_map_2 1: 09788543c75efca1 14 Arrived",
    "pre_map_2 17: df6c104887b30415 10 Collided",
    "pre_map_3 0: df49691cd3707674 4 Collided",
    "pre_map_3 1: c6ecba93c18ed7fa 5 Collided",
    "pre_map_3 17: bdd4fd98174c7236 5 Collided",
    "pre_map_4 0: 96f1d487348e7572 22 Arrived",
    "pre_map_4 1: f31d7ca450633c6a 10 Collided",
    "pre_map_4 17: da4ea150cfc957e9 8 Collided",
    "pre_map_5 0: c030c00fc94e3a1c 6 Collided",
    "pre_map_5 1: 4a229103c0d9b179 12 Collided",
    "pre_map_5 17: a716eecde9c9d79b 16 Collided",
    "t_map_1 0: 482f9f1db0999f77 11 Collided",
    "t_map_1 1: 482f9f1db0999f77 11 Collided",
    "t_map_1 17: 482f9f1db0999f77 11 Collided",
    "t_map_2 0: bd78745ece6a4e3c 18 Collided",
    "t_map_2 1: bd78745ece6a4e3c 18 Collided",
    "t_map_2 17: bd78745ece6a4e3c 18 Collided",
    "gt_map_1 0: b107fc2442498402 12 Collided",
    "gt_map_1 1: b107fc2442498402 12 Collided",
    "gt_map_1 17: b107fc2442498402 12 Collided",
    "gt_map_2 0: f5a295fec2ab5a2f 5 Collided",
    "gt_map_2 1: f5a295fec2ab5a2f 5 Collided",
    "gt_map_2 17: f5a295fec2ab5a2f 5 Collided",
    "dynamic_map 0: 7f639a780388ea38 7 Collided",
    "dynamic_map 1: 7f639a780388ea38 7 Collided",
    "dynamic_map 17: 7f639a780388ea38 7 Collided",
];

/// The same with 5 cm of laser noise (the noise draws share the env's generator with the sampler).
const NOISY_EPISODES: &[&str] = &[
    "pre_map_1 0: eccff51d9dfd6b55 41 Arrived",
    "pre_map_1 1: 09f9fd0fc92b24f7 5 Collided",
    "pre_map_1 17: a4a9da33771588e2 4 Collided",
    "pre_map_2 0: ed9ba6f61a9e8c35 13 Arrived",
    "pre_map_2 1: 08aa8325977a05c2 16 Arrived",
    "pre_map_2 17: 7cdb8afa5003ce32 17 Collided",
    "pre_map_3 0: 2847d0e210ea6120 3 Collided",
    "pre_map_3 1: edf38b22dd7649f8 4 Collided",
    "pre_map_3 17: bdd4fd98174c7236 5 Collided",
    "pre_map_4 0: b95735a204e65156 14 Collided",
    "pre_map_4 1: f18502bf157b93dc 10 Collided",
    "pre_map_4 17: 538ffa23743e353e 7 Collided",
    "pre_map_5 0: d3ec138d226e1028 8 Collided",
    "pre_map_5 1: 6020f8c221fbbbe1 11 Collided",
    "pre_map_5 17: da685709e3787ca5 14 Collided",
    "t_map_1 0: 8fa03e08554f11a2 13 Collided",
    "t_map_1 1: 8fa03e08554f11a2 13 Collided",
    "t_map_1 17: 8fa03e08554f11a2 13 Collided",
    "t_map_2 0: 77ce570c331fd912 19 Collided",
    "t_map_2 1: b922efda852b2518 8 Collided",
    "t_map_2 17: 9f1fb8f23f47bee7 17 Collided",
    "gt_map_1 0: c032eb5aec531bd3 14 Collided",
    "gt_map_1 1: c032eb5aec531bd3 14 Collided",
    "gt_map_1 17: 1eed5675c4e88bb0 12 Collided",
    "gt_map_2 0: f5a295fec2ab5a2f 5 Collided",
    "gt_map_2 1: e9d9928551d2c487 4 Collided",
    "gt_map_2 17: e9d9928551d2c487 4 Collided",
    "dynamic_map 0: ba9708908a7be66a 9 Collided",
    "dynamic_map 1: ba9708908a7be66a 9 Collided",
    "dynamic_map 17: ba9708908a7be66a 9 Collided",
];

/// Digests of 200 successive reset tasks (start, goal, obstacle clock) after seed 12345.
const RESETS: &[(&str, u64)] = &[
    ("pre_map_1", 0xcccf2e585e9c82e6),
    ("pre_map_2", 0x6ff5bd48a6003516),
    ("pre_map_3", 0x581ad57d36072451),
    ("pre_map_4", 0xf5612da8d4a450ec),
    ("pre_map_5", 0x3e706f078afbca28),
    ("dynamic_map", 0xab5c09eff6d874ea),
];

#[test]
fn episodes_are_bit_identical_to_the_recorded_ones() {
    assert_eq!(all_episodes(0.0), EPISODES);
    assert_eq!(all_episodes(0.05), NOISY_EPISODES);
}

#[test]
fn reset_tasks_are_bit_identical_to_the_recorded_ones() {
    for &(name, want) in RESETS {
        assert_eq!(reset_digest(name), want, "{name}");
    }
}

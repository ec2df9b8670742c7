//! A small trap map where the strong oracle beats ER, in a learning test (issue 37): greedy
//! progress toward the goal leads into a U whose mouth faces the start, so ER's reward pulls the
//! policy into the dead end, while the oracle's geodesic potential, paid in metres at weight 4,
//! pays for the way round. If the weight's form or the oracle's d₀ broke, the two would learn alike.

use mapless::config::{Rollout, RunSpec, TrainConfig};
use mapless::train::{evaluate, train_run};
use shaping::{PotentialUnits, RewardKind};

/// A 5.5 m × 3.2 m room; a U of three walls whose mouth faces the start stands on the straight
/// line to the goal, with 0.75 m passages above and below it.
const TRAP: &str = r#"(
    name: "small_trap",
    description: "a U facing the start on the straight line to the goal",
    boundary: [(0.0, 0.0), (5.5, 0.0), (5.5, 3.2), (0.0, 3.2)],
    obstacles: [
        Wall(from: (3.2, 0.9), to: (3.2, 2.3), thickness: 0.15),
        Wall(from: (2.2, 0.9), to: (3.2, 0.9), thickness: 0.15),
        Wall(from: (2.2, 2.3), to: (3.2, 2.3), thickness: 0.15),
    ],
    task: Fixed(start: (x: 0.8, y: 1.6, heading_deg: 0.0), goal: (x: 4.7, y: 1.6)),
)"#;

/// Learner S at a small budget (v3's settings but for 4 envs × 128 steps and 40k env steps).
fn settings() -> TrainConfig {
    let mut s = TrainConfig {
        rollout: Rollout::Steps { num_envs: 4, n_steps: 128 },
        max_iterations: 10_000_000,
        max_env_steps: Some(40_960),
        stop_when_solved: false,
        checkpoint_every: 0,
        gamma: 0.96,
        reward_scale: 0.01,
        ..TrainConfig::default()
    };
    s.ppo = s
        .ppo
        .minibatch_size(128)
        .action_units(ppo::ActionUnits::Env)
        .log_std_init(0.0_f32)
        .hidden(vec![64, 64])
        .activation(ppo::Activation::Tanh);
    s
}

#[test]
fn on_a_small_trap_the_oracle_at_weight_4_beats_er() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("small_trap.ron");
    std::fs::write(&map, TRAP).unwrap();
    let map = map.display().to_string();
    let mut results = Vec::new();
    for method in [RewardKind::Er, RewardKind::ErOracle] {
        let mut s = settings();
        s.reward.potential_units = PotentialUnits::Metres;
        s.reward.potential_scale = 400.0;
        for seed in [1, 2, 3] {
            let spec = RunSpec { map: map.clone(), method, seed, dir: dir.path().join(format!("{method:?}_{seed}")) };
            let run = train_run(&spec, &s, None, &mut |_| {}).unwrap();
            let e = evaluate(&run.agent, &map, 20, false, 1_000_000).unwrap();
            println!("{method} seed {seed}: success {:.2} after {} env steps", e.success_rate, run.env_steps);
            results.push((method, e.success_rate));
        }
    }
    let mean = |m: RewardKind| results.iter().filter(|r| r.0 == m).map(|r| r.1).sum::<f64>() / 3.0;
    let (er, oracle) = (mean(RewardKind::Er), mean(RewardKind::ErOracle));
    println!("mean success: ER {er:.2}, oracle w 4 {oracle:.2}");
    assert!(oracle >= 0.6 && oracle >= er + 0.4, "the oracle at w 4 ({oracle:.2}) must beat ER ({er:.2}) on the trap");
}

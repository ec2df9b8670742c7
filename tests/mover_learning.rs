//! A small moving-obstacle task where a motion observation beats the single scan, in a learning
//! test (issue 40): a 1.3 m/s disc sweeps the whole width of a room across the straight line to the
//! goal, faster than the robot's 0.8 m/s, so the policy must time its crossing. In one scan a disc
//! 0.7 m above the line looks the same whether it is leaving (cross now) or coming (wait); the
//! scan difference and the privileged mover slot tell them apart. If the motion features broke
//! (stale, zero, or the wrong scan), the three would learn alike.

use mapless::config::{Rollout, RunSpec, TrainConfig};
use mapless::train::{evaluate, train_run};
use navsim::ObservationConfig;
use shaping::RewardKind;

/// A 6 m × 3 m room; the disc's ping-pong path spans its width at x = 3 m, from a random phase.
const CROSSING: &str = r#"(
    name: "crossing",
    description: "a 1.3 m/s disc sweeping the whole width of a room across the straight line to the goal",
    boundary: [(0.0, 0.0), (6.0, 0.0), (6.0, 3.0), (0.0, 3.0)],
    obstacles: [],
    moving_obstacles: [
        (shape: Circle(radius: 0.3), path: [(3.0, 0.35), (3.0, 2.65)], speed: 1.3, mode: PingPong),
    ],
    random_obstacle_phase: true,
    task: Fixed(start: (x: 0.7, y: 1.5, heading_deg: 0.0), goal: (x: 5.3, y: 1.5)),
)"#;

/// Learner S at a small budget (v3's settings but for 4 envs × 128 steps and 80k env steps).
fn settings(observation: ObservationConfig) -> TrainConfig {
    let mut s = TrainConfig {
        rollout: Rollout::Steps { num_envs: 4, n_steps: 128 },
        max_iterations: 10_000_000,
        max_env_steps: Some(81_920),
        stop_when_solved: false,
        checkpoint_every: 0,
        gamma: 0.96,
        reward_scale: 0.01,
        observation,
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
fn on_a_crossing_a_motion_observation_beats_the_single_scan() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("crossing.ron");
    std::fs::write(&map, CROSSING).unwrap();
    let map = map.display().to_string();
    let arms = [
        ("paper", ObservationConfig::default()),
        ("scan_difference", ObservationConfig { scan_difference: true, ..Default::default() }),
        ("movers_1", ObservationConfig { movers: 1, ..Default::default() }),
    ];
    let mut means = Vec::new();
    for (name, observation) in arms {
        let mut rates = Vec::new();
        for seed in 1..=6 {
            let spec = RunSpec { map: map.clone(), method: RewardKind::Er, seed, dir: dir.path().join(format!("{name}_{seed}")) };
            let run = train_run(&spec, &settings(observation), None, &mut |_| {}).unwrap();
            let e = evaluate(&run.agent, &map, 100, false, 1_000_000).unwrap();
            println!(
                "{name} seed {seed}: success {:.2} (with the mover {:.2}) after {} env steps",
                e.success_rate, e.mover_collision_rate, run.env_steps
            );
            rates.push(e.success_rate);
        }
        means.push(rates.iter().sum::<f64>() / rates.len() as f64);
    }
    let [paper, difference, movers] = [means[0], means[1], means[2]];
    println!("mean success: paper {paper:.3}, scan_difference {difference:.3}, movers_1 {movers:.3}");
    // Measured (2026-12-24): 0.785, 0.927 and 0.958; the margins leave about two standard errors.
    assert!(difference >= 0.85, "the scan difference reaches {difference:.2} < 0.85");
    assert!(difference >= paper + 0.08, "the scan difference ({difference:.2}) must beat the single scan ({paper:.2}) by 8 points");
    assert!(movers >= paper + 0.08, "the mover slot ({movers:.2}) must beat the single scan ({paper:.2}) by 8 points");
}

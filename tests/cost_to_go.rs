//! ER+CostToGo: the labelled states come from the training maps' geometry, the network trains and
//! is reused deterministically, and in the trainer φ is 1 − d̂(s)/d̂(s₀) of the network's own
//! distance at every step, in both rollout regimes, shaped as the oracle is (φ = 0 at termination).

use costtogo::{CostToGo, CostToGoConfig, CostToGoNet, FitConfig};
use mapless::config::{Rollout, RunSpec, TrainConfig};
use mapless::train::cost_to_go::{labelled_states, train_cost_to_go, CHECKPOINT};
use mapless::train::{train_run, CostToGoPlan, IterationLog};
use navsim::{Env, Outcome};
use shaping::RewardKind;

const GAMMA: f32 = 0.96;

fn tiny_plan(seed: u64) -> CostToGoPlan {
    CostToGoPlan {
        maps: vec!["pre_map_1".into()],
        goals_per_map: 4,
        states_per_goal: 15,
        seed,
        hidden: vec![16],
        fit: FitConfig { epochs: 3, batch_size: 16, ..FitConfig::default() },
        ..CostToGoPlan::default()
    }
}

#[test]
fn labelled_states_are_seeded_and_never_much_shorter_than_the_straight_line() {
    let (a, config) = labelled_states(&tiny_plan(3)).unwrap();
    let (b, _) = labelled_states(&tiny_plan(3)).unwrap();
    let (c, _) = labelled_states(&tiny_plan(4)).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert!(a.len() >= 30, "{} states", a.len());
    assert_eq!((config.n_beams, config.range_max, config.fov_deg), (90, 10.0, 270.0));
    for s in &a {
        assert_eq!(s.scan.len(), 90);
        // The grid snaps both ends to 5 cm cells: a little shorter than the line at most.
        assert!(s.geodesic >= s.goal_distance - 0.1, "d_geo {} < d {}", s.geodesic, s.goal_distance);
    }
    assert!(a.iter().any(|s| s.geodesic > 1.2 * s.goal_distance), "pre_map_1 has walls in the way of some goals");
    let empty = CostToGoPlan { goals_per_map: 0, ..tiny_plan(3) };
    assert!(labelled_states(&empty).unwrap_err().to_string().contains("goals_per_map"));
}

#[test]
fn training_writes_its_files_reuses_them_and_retrains_to_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ctg");
    let first = train_cost_to_go(&tiny_plan(5), &out, false).unwrap();
    assert!(!first.reused && first.samples >= 30 && first.last_epoch.epoch == 3);
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert_eq!(history.lines().count(), 4, "{history}");
    let bytes = std::fs::read(out.join(CHECKPOINT)).unwrap();
    assert!(train_cost_to_go(&tiny_plan(5), &out, false).unwrap().reused);
    assert!(!train_cost_to_go(&tiny_plan(5), &out, true).unwrap().reused);
    assert_eq!(std::fs::read(out.join(CHECKPOINT)).unwrap(), bytes, "the same plan retrains to the same weights");
    let held_out = CostToGoPlan { validation_map: Some("t_map_1".into()), ..tiny_plan(5) };
    let err = train_cost_to_go(&held_out, &dir.path().join("bad"), false).unwrap_err().to_string();
    assert!(err.contains("validation_map"), "{err}");
}

fn settings(checkpoint: &std::path::Path) -> TrainConfig {
    let mut s = TrainConfig { max_iterations: 10, stop_when_solved: false, record_steps: true, gamma: GAMMA, ..TrainConfig::default() };
    s.ppo = s.ppo.hidden(vec![16]).epochs(1);
    s.cost_to_go.checkpoint = checkpoint.to_path_buf();
    s
}

/// Checks every step's φ against the network's distance at the logged poses, and the shaping term.
fn check(logs: &[IterationLog], map: &str, net: &CostToGo) -> usize {
    let map = std::sync::Arc::new(mapless::config::load_map(map).unwrap());
    let mut env = Env::new(map.clone(), navsim::EnvConfig::for_map(&map)).unwrap();
    let goal = env.goal();
    let mut distance = |pose: navsim::Pose| {
        let obs = env.reset_to(pose, goal).ok()?;
        Some(net.distance(&obs.scan, obs.goal_distance, obs.goal_bearing).unwrap())
    };
    let mut checked = 0;
    for log in logs {
        assert!(log.phi_first.abs() < 1e-6, "φ(s₀) = {}", log.phi_first);
        let Some(d0) = distance(log.poses[0]) else { continue };
        for (t, record) in log.step_records.iter().enumerate() {
            let terminal = t + 1 == log.step_records.len() && log.outcome != Outcome::TimedOut;
            if let Some(d) = distance(log.poses[t + 1]) {
                let want = 1.0 - d / d0.max(0.05);
                assert!((record.phi_next - want).abs() < 1e-4, "iteration {}, step {t}: φ {} vs {want}", log.iteration, record.phi_next);
                checked += 1;
            }
            let phi_next = if terminal { 0.0 } else { record.phi_next };
            let want = 100.0 * (GAMMA * phi_next - record.phi_prev);
            assert!((record.terms.potential - want).abs() < 1e-3, "step {t}: shaping {} vs {want}", record.terms.potential);
        }
    }
    checked
}

#[test]
fn er_cost_to_go_shapes_with_the_networks_progress_in_both_regimes() {
    let dir = tempfile::tempdir().unwrap();
    let summary = train_cost_to_go(&tiny_plan(6), &dir.path().join("ctg"), false).unwrap();
    let net = CostToGo::load(&summary.checkpoint).unwrap();
    let spec = RunSpec { map: "t_map_1".into(), method: RewardKind::ErCostToGo, seed: 2, dir: dir.path().join("run") };
    let run = train_run(&spec, &settings(&summary.checkpoint), None, &mut |_| {}).unwrap();
    assert!(check(&run.iterations, "t_map_1", &net) > 50);
    let mut steps = settings(&summary.checkpoint);
    steps.rollout = Rollout::Steps { num_envs: 2, n_steps: 64 };
    steps.max_iterations = 10_000_000;
    steps.max_env_steps = Some(512);
    steps.checkpoint_every = 0;
    let spec = RunSpec { dir: dir.path().join("run_steps"), ..spec };
    let run = train_run(&spec, &steps, None, &mut |_| {}).unwrap();
    assert!(check(&run.iterations, "t_map_1", &net) > 50);
}

#[test]
fn a_network_for_another_laser_or_a_missing_one_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let (net, _) = CostToGoNet::seeded(&CostToGoConfig { n_beams: 45, hidden: vec![8], ..CostToGoConfig::default() }, 0).unwrap();
    let path = dir.path().join("narrow.safetensors");
    net.save(&path).unwrap();
    let spec = RunSpec { map: "t_map_1".into(), method: RewardKind::ErCostToGo, seed: 0, dir: dir.path().join("run") };
    let err = train_run(&spec, &settings(&path), None, &mut |_| {}).err().expect("a 45-beam network on a 90-beam laser").to_string();
    assert!(err.contains("n_beams") && err.contains("narrow.ron"), "{err}");
    let err = train_run(&spec, &settings(&dir.path().join("none.safetensors")), None, &mut |_| {}).err().unwrap().to_string();
    assert!(err.contains("none.ron"), "{err}");
}

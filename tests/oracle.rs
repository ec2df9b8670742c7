//! ER+Oracle in the trainer: φ is the geodesic progress 1 − d_geo(s)/d_geo(s₀) at every step, in
//! both rollout regimes, shaped as the MN is (100·(γφ′ − φ), φ = 0 at termination); it needs no
//! network, and on a map with a moving obstacle it uses the static geometry.

use mapless::config::{Rollout, RunSpec, TrainConfig};
use mapless::train::{train_run, IterationLog};
use navsim::Vec2;
use shaping::RewardKind;

/// An empty 6 m × 3 m room. Its free region (0.2 m from the walls) is a rectangle, so the grid's
/// geodesic from any cell is the octile distance to the goal's cell: a closed form.
const ROOM: &str = r#"(
    name: "oracle_room",
    description: "an empty room",
    boundary: [(0.0, 0.0), (6.0, 0.0), (6.0, 3.0), (0.0, 3.0)],
    obstacles: [],
    task: Fixed(start: (x: 1.0, y: 1.2, heading_deg: 20.0), goal: (x: 4.9, y: 2.05)),
)"#;
const RES: f32 = 0.05;
const GAMMA: f32 = 0.96;

fn room() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("oracle_room.ron");
    std::fs::write(&path, ROOM).unwrap();
    let name = path.display().to_string();
    (dir, name)
}

/// The grid distance in closed form: the octile distance between the cells of `p` and `g` (m).
fn octile(p: Vec2, g: Vec2) -> f32 {
    let cell = |v: f32| (v / RES).floor();
    let (dx, dy) = ((cell(p.x) - cell(g.x)).abs(), (cell(p.y) - cell(g.y)).abs());
    (dx.max(dy) + (std::f32::consts::SQRT_2 - 1.0) * dx.min(dy)) * RES
}

fn settings() -> TrainConfig {
    let mut s = TrainConfig { max_iterations: 12, stop_when_solved: false, record_steps: true, gamma: GAMMA, ..TrainConfig::default() };
    s.ppo = s.ppo.hidden(vec![16]).epochs(1);
    s
}

/// Checks φ and the shaping term of every step of `logs` against the closed form.
fn check_closed_form(logs: &[IterationLog]) -> usize {
    let goal = Vec2::new(4.9, 2.05);
    let mut checked = 0;
    for log in logs {
        let d0 = octile(log.poses[0].position(), goal);
        assert!(log.phi_first.abs() < 1e-6, "φ(s₀) = {}", log.phi_first);
        for (t, record) in log.step_records.iter().enumerate() {
            let p = log.poses[t + 1].position();
            let terminal = t + 1 == log.step_records.len() && log.outcome != navsim::Outcome::TimedOut;
            // Within 0.3 m of a wall the robot's cell may lie in the inflation band (the field then
            // snaps to the nearest free cell): the closed form is for the rest.
            let inside = p.x > 0.3 && p.x < 5.7 && p.y > 0.3 && p.y < 2.7;
            if inside {
                let want = 1.0 - octile(p, goal) / d0;
                assert!((record.phi_next - want).abs() < 1e-5, "iteration {}, step {t}: φ {} vs {want}", log.iteration, record.phi_next);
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
fn the_oracle_is_the_geodesic_progress_in_closed_form_in_both_regimes() {
    let (dir, map) = room();
    let spec = RunSpec { map: map.clone(), method: RewardKind::ErOracle, seed: 4, dir: dir.path().to_path_buf() };
    let run = train_run(&spec, &settings(), None, &mut |_| {}).unwrap();
    assert!(check_closed_form(&run.iterations) > 50);
    let mut steps = settings();
    steps.rollout = Rollout::Steps { num_envs: 2, n_steps: 64 };
    steps.max_iterations = 10_000_000;
    steps.max_env_steps = Some(512);
    steps.checkpoint_every = 0;
    let run = train_run(&spec, &steps, None, &mut |_| {}).unwrap();
    assert!(!run.iterations.is_empty());
    assert!(check_closed_form(&run.iterations) > 50);
}

#[test]
fn the_oracle_needs_no_network_and_refuses_one() {
    let (dir, map) = room();
    let spec = RunSpec { map, method: RewardKind::ErOracle, seed: 1, dir: dir.path().to_path_buf() };
    let model = mnreward::MatchingNetwork::seeded(&mnreward::MnConfig::default()).unwrap();
    let pre = mnreward::synthetic_dataset(2, 20, (10, 30), 90, 1);
    let scorer = mnreward::MnScorer::new(model, pre, 1, mnreward::ScorerConfig::default()).unwrap();
    let err = train_run(&spec, &settings(), Some(Box::new(scorer)), &mut |_| {}).err().expect("a network is refused");
    assert!(err.to_string().contains("takes no potential network"), "{err}");
    let mut bad = settings();
    bad.oracle.clearance = f32::NAN;
    assert!(bad.validate().unwrap_err().contains("train.oracle.clearance"));
}

#[test]
fn on_the_dynamic_map_the_oracle_uses_the_static_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let spec = RunSpec { map: "dynamic_map_v2".into(), method: RewardKind::ErOracle, seed: 2, dir: dir.path().to_path_buf() };
    let mut s = settings();
    s.max_iterations = 4;
    let run = train_run(&spec, &s, None, &mut |_| {}).unwrap();
    for log in &run.iterations {
        assert!(log.step_records.iter().all(|r| r.phi_next.is_finite() && r.phi_next <= 1.0 + 1e-6), "iteration {}", log.iteration);
        assert!(log.terms.potential != 0.0 || log.steps == 0);
    }
}

/// The shaping weight in metres (`potential_units: Metres`): every step's shaping term is
/// `potential_scale`·d₀·(γφ′ − φ), with d₀ the oracle's own geodesic start distance for ER+Oracle
/// and the straight-line start distance the robot observes for a learned potential (here a
/// random-weight MN), the same on every step of an episode, in both rollout regimes.
#[test]
fn a_potential_in_metres_is_scaled_by_its_episodes_start_distance() {
    let (dir, map) = room();
    let goal = Vec2::new(4.9, 2.05);
    let mut metres = settings();
    metres.reward.potential_units = shaping::PotentialUnits::Metres;
    metres.reward.potential_scale = 250.0; // w = 2.5
    let mut steps = metres.clone();
    steps.rollout = Rollout::Steps { num_envs: 2, n_steps: 64 };
    steps.max_iterations = 10_000_000;
    steps.max_env_steps = Some(512);
    steps.checkpoint_every = 0;
    for method in [RewardKind::ErOracle, RewardKind::ErMnr] {
        for settings in [&metres, &steps] {
            let spec = RunSpec { map: map.clone(), method, seed: 5, dir: dir.path().join(format!("{method:?}")) };
            let network = (method == RewardKind::ErMnr).then(|| {
                let model = mnreward::MatchingNetwork::seeded(&mnreward::MnConfig::default()).unwrap();
                let pre = mnreward::synthetic_dataset(2, 20, (10, 30), 90, 1);
                let scorer = mnreward::MnScorer::new(model, pre, settings.potential_envs(), mnreward::ScorerConfig::default()).unwrap();
                Box::new(scorer) as mapless::train::potential::BoxedPotential
            });
            let mut settings = settings.clone();
            if network.is_some() {
                settings.mn.update_every = 10_000_000; // frozen
            }
            let run = train_run(&spec, &settings, network, &mut |_| {}).unwrap();
            let mut checked = 0;
            for log in &run.iterations {
                let start = log.poses[0].position();
                let d0 = match method {
                    RewardKind::ErOracle => octile(start, goal).max(RES),
                    _ => start.distance(goal),
                };
                for (t, record) in log.step_records.iter().enumerate() {
                    let terminal = t + 1 == log.step_records.len() && log.outcome != navsim::Outcome::TimedOut;
                    let phi_next = if terminal { 0.0 } else { record.phi_next };
                    let want = 250.0 * d0 * (GAMMA * phi_next - record.phi_prev);
                    let tolerance = 1e-3 * (1.0 + want.abs());
                    assert!((record.terms.potential - want).abs() < tolerance, "{method}, step {t}: {} vs {want}", record.terms.potential);
                    checked += 1;
                }
            }
            assert!(checked > 50, "{method}: only {checked} steps checked");
        }
    }
}

//! Step-based rollouts (`rollout: Steps`): the trainer learns a small task, the env-step budget and
//! the update log add up, and every episode keeps the potential snapshot it began with while the
//! network is fine-tuned under it (Algorithm 2 with envs that run on).

use mapless::config::{Rollout, RunSpec, TrainConfig};
use mapless::train::{evaluate, train_run, BoxedPotential};
use mnreward::{synthetic_dataset, MatchingNetwork, MnConfig, MnScorer, ScorerConfig};
use shaping::RewardKind;

/// An empty 6 m × 3 m room; the robot starts facing the near wall with the goal 3 m behind it, so
/// that an untrained policy (which drives straight on) crashes and a trained one must turn round.
const ROOM: &str = r#"(
    name: "turn_round",
    description: "an empty room; the goal is behind the robot",
    boundary: [(0.0, 0.0), (6.0, 0.0), (6.0, 3.0), (0.0, 3.0)],
    obstacles: [],
    task: Fixed(start: (x: 1.5, y: 1.5, heading_deg: 180.0), goal: (x: 4.5, y: 1.5)),
)"#;

fn room() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("turn_round.ron");
    std::fs::write(&path, ROOM).unwrap();
    let name = path.display().to_string();
    (dir, name)
}

fn step_settings(num_envs: usize, n_steps: usize, budget: u64) -> TrainConfig {
    TrainConfig {
        rollout: Rollout::Steps { num_envs, n_steps },
        max_iterations: 10_000_000,
        max_env_steps: Some(budget),
        stop_when_solved: false,
        checkpoint_every: 0,
        ..TrainConfig::default()
    }
}

fn spec(map: &str, method: RewardKind, dir: &std::path::Path) -> RunSpec {
    RunSpec { map: map.into(), method, seed: 5, dir: dir.to_path_buf() }
}

/// The learning test: if the step-based trainer stops learning, the policy keeps crashing into
/// the wall in front of it and this fails.
#[test]
fn the_step_trainer_learns_to_turn_round() {
    let (dir, map) = room();
    let mut settings = step_settings(4, 128, 40_960);
    settings.ppo = settings.ppo.minibatch_size(128);
    let run = train_run(&spec(&map, RewardKind::Er, dir.path()), &settings, None, &mut |_| {}).unwrap();
    let untrained = ppo::PpoAgent::new(run.agent.dims().obs_dim, run.agent.action_space().clone(), settings.ppo_for(5)).unwrap();
    let before = evaluate(&untrained, &map, 20, false, 1_000_000).unwrap();
    let after = evaluate(&run.agent, &map, 20, false, 1_000_000).unwrap();
    assert!(before.success_rate < 0.2, "the task must need learning: untrained success {}", before.success_rate);
    assert!(after.success_rate >= 0.9, "the step trainer did not learn: success {} after {} env steps", after.success_rate, run.env_steps);
}

/// The budget counts env steps (whole rollouts), every update is logged with its counts, and
/// the policies at the marks are saved when the update that crosses them ends.
#[test]
fn the_env_step_budget_updates_and_marks_add_up() {
    let (dir, map) = room();
    let mut settings = step_settings(3, 40, 1000);
    settings.policy_marks = vec![200, 240, 999];
    settings.ppo = settings.ppo.hidden(vec![16]).epochs(1);
    let run = train_run(&spec(&map, RewardKind::Er, dir.path()), &settings, None, &mut |_| {}).unwrap();
    // 1000 steps are 9 rollouts of 3 × 40 (the last one is not cut short).
    assert_eq!(run.env_steps, 1080);
    assert_eq!(run.updates.len(), 9);
    for (k, u) in run.updates.iter().enumerate() {
        assert_eq!((u.update, u.env_steps, u.samples), (k + 1, 120 * (k as u64 + 1), 120));
    }
    assert_eq!(run.updates.last().unwrap().episodes, run.iterations.len());
    let steps_in_finished: usize = run.iterations.iter().map(|l| l.steps).sum();
    assert!(steps_in_finished <= 1080 && steps_in_finished > 1080 - 3 * 200, "{steps_in_finished}");
    let marks: Vec<(u64, u64)> = run.marks.iter().map(|m| (m.mark, m.env_steps)).collect();
    assert_eq!(marks, [(200, 240), (240, 240), (999, 1080)]);
    for m in &run.marks {
        assert_eq!(ppo::PpoAgent::load(&m.dir).unwrap().num_updates(), m.env_steps / 120, "{}", m.dir.display());
    }
    // Episodes still count as iterations, and with an episode budget the run stops on it.
    settings.max_env_steps = None;
    settings.max_iterations = 5;
    let run = train_run(&spec(&map, RewardKind::Er, dir.path()), &settings, None, &mut |_| {}).unwrap();
    assert!(run.iterations.len() >= 5);
    assert_eq!(run.env_steps, 120 * run.updates.len() as u64);
}

fn mn_potential() -> BoxedPotential {
    let model = MatchingNetwork::seeded(&MnConfig::default()).unwrap();
    let pre = synthetic_dataset(2, 20, (10, 30), 90, 1);
    let cfg = ScorerConfig { epochs: 1, queries_per_class: 2, episodes_per_batch: 1, ..ScorerConfig::default() };
    Box::new(MnScorer::new(model, pre, 1, cfg).unwrap())
}

/// Algorithm 2 with envs that run on: the MN is fine-tuned every second episode, in the middle of
/// rollouts; every episode's φ comes from one snapshot (one version, chained φ, the shaping term
/// of that φ), and episodes in flight during an update keep the older network while episodes
/// begun after it use the newer one.
#[test]
fn every_episode_keeps_the_snapshot_it_began_with() {
    let mut settings = step_settings(4, 16, 4 * 16 * 8);
    settings.record_steps = true;
    settings.mn.update_every = 2;
    settings.ppo = settings.ppo.hidden(vec![16]).epochs(1);
    settings.mn.scorer = ScorerConfig { epochs: 1, queries_per_class: 2, episodes_per_batch: 1, ..ScorerConfig::default() };
    let dir = tempfile::tempdir().unwrap();
    let run = train_run(&spec("t_map_1", RewardKind::ErMnr, dir.path()), &settings, Some(mn_potential()), &mut |_| {}).unwrap();
    assert!(run.iterations.len() >= 6, "{} episodes", run.iterations.len());
    let mut versions = vec![];
    for log in &run.iterations {
        assert_eq!(log.step_records.len(), log.steps);
        assert_eq!(log.potential_updated, log.iteration % 2 == 0);
        let version = log.step_records[0].potential_version;
        for (t, r) in log.step_records.iter().enumerate() {
            assert_eq!(r.potential_version, version, "episode {} mixes two networks", log.iteration);
            if t > 0 {
                assert_eq!(r.phi_prev, log.step_records[t - 1].phi_next, "φ is chained within an episode");
            }
            let terminal = t + 1 == log.steps && log.outcome.is_terminal();
            let phi_next = if terminal { 0.0 } else { r.phi_next };
            assert!((r.terms.potential - 100.0 * (settings.gamma * phi_next - r.phi_prev)).abs() < 1e-3);
        }
        versions.push(version);
    }
    // The first episodes began under the first network, later ones under fine-tuned ones.
    assert_eq!(versions[0], versions[1]);
    assert!(versions.iter().max() > versions.first());
    // An episode that ended after a newer one began is still scored by the older network: the
    // versions, in the order the episodes ended, are not sorted.
    assert!(versions.windows(2).any(|w| w[1] < w[0]), "no episode was in flight across an update: {versions:?}");
}

/// Step-based rollouts take no checkpoints, and their sizes are checked.
#[test]
fn step_settings_are_checked() {
    let mut s = step_settings(4, 16, 100);
    s.checkpoint_every = 50;
    assert!(s.validate().unwrap_err().contains("train.checkpoint_every"));
    let s = step_settings(0, 16, 100);
    assert!(s.validate().unwrap_err().contains("train.rollout.num_envs"));
    let s = step_settings(4, 0, 100);
    assert!(s.validate().unwrap_err().contains("train.rollout.n_steps"));
    let mut s = step_settings(4, 16, 100);
    s.max_env_steps = Some(0);
    assert!(s.validate().unwrap_err().contains("train.max_env_steps"));
    let s: TrainConfig =
        ron::from_str("(rollout: Steps(num_envs: 8, n_steps: 256), checkpoint_every: 0, max_env_steps: Some(5000))").unwrap();
    assert_eq!(s.rollout, Rollout::Steps { num_envs: 8, n_steps: 256 });
    assert!(s.validate().is_ok());
}

/// `policy_input: EnvUnits` gives the policy the env's own units through a gain saved with it, so
/// a reloaded policy (and so every evaluation) sees the same input as training.
#[test]
fn env_unit_inputs_travel_with_the_policy() {
    use mapless::rollout::{env_units_gain, policy_input, PolicyInput};
    let (dir, map) = room();
    let mut settings = step_settings(2, 32, 64);
    settings.policy_input = PolicyInput::EnvUnits;
    settings.ppo = settings.ppo.hidden(vec![8]).epochs(1);
    let run = train_run(&spec(&map, RewardKind::Er, dir.path()), &settings, None, &mut |_| {}).unwrap();
    let env_config = navsim::EnvConfig::for_map(&navsim::load_map(&map).unwrap());
    let gain = env_units_gain(&env_config);
    assert_eq!(run.agent.config().input_gain.as_deref(), Some(&gain[..]));
    let mut env = navsim::Env::for_map(navsim::load_map(&map).unwrap()).unwrap();
    env.reset(Some(3)).unwrap();
    let flat = env.observation().to_flat();
    let mut scaled = vec![0.0; flat.len()];
    policy_input(&flat, &env_config, &mut scaled);
    let seen = run.agent.normalize_obs(&scaled).unwrap();
    for (k, (s, f)) in seen.iter().zip(&flat).enumerate() {
        assert!((s - f).abs() <= 1e-5 * f.abs().max(1.0), "feature {k}: the policy sees {s}, the env's unit value is {f}");
    }
    let saved = dir.path().join("saved_policy");
    run.agent.save(&saved).unwrap();
    assert_eq!(ppo::PpoAgent::load(&saved).unwrap().normalize_obs(&scaled).unwrap(), seen);
    let mut both = settings.clone();
    both.ppo.input_gain = Some(gain);
    assert!(both.validate().unwrap_err().contains("train.policy_input"));
}

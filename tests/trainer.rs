//! The training loop of Algorithm 2 on a small budget: it runs, the logged reward terms add up to
//! the reward, φ is stored per step from one network snapshot, and the MN is fine-tuned every
//! third iteration.

use mapless::config::{RunSpec, TrainConfig};
use mapless::train::{train_run, BoxedPotential};
use mnreward::{synthetic_dataset, MatchingNetwork, MnConfig, MnScorer, ScorerConfig};
use shaping::RewardKind;

fn small_settings() -> TrainConfig {
    let mut s = TrainConfig::default();
    s.max_iterations = 36;
    s.record_steps = true;
    s.ppo = s.ppo.hidden(vec![32, 32]).epochs(2);
    s.mn.scorer = ScorerConfig { epochs: 1, queries_per_class: 2, episodes_per_batch: 1, ..ScorerConfig::default() };
    s
}

fn mn_potential(n_envs: usize) -> BoxedPotential {
    // An untrained (seeded) network and a synthetic Pre-data set: this test is about the loop.
    let model = MatchingNetwork::seeded(&MnConfig::default()).unwrap();
    let pre = synthetic_dataset(2, 20, (10, 30), 90, 1);
    Box::new(
        MnScorer::new(
            model,
            pre,
            n_envs,
            ScorerConfig { epochs: 1, queries_per_class: 2, episodes_per_batch: 1, ..ScorerConfig::default() },
        )
        .unwrap(),
    )
}

fn spec(method: RewardKind) -> RunSpec {
    RunSpec { map: "t_map_1".into(), method, seed: 3, dir: std::env::temp_dir().join("mapless-trainer-test") }
}

#[test]
fn er_mnr_loop_runs_stores_phi_and_decomposes_the_reward() {
    let settings = small_settings();
    let mut seen = 0;
    let run = train_run(&spec(RewardKind::ErMnr), &settings, Some(mn_potential(1)), &mut |_| seen += 1).unwrap();
    assert_eq!(run.iterations.len(), 36);
    assert_eq!(seen, 36);
    assert_eq!(run.tracker.curve().len(), 1, "one record, at iteration 30");
    let mut steps = 0;
    for log in &run.iterations {
        assert_eq!(log.step_records.len(), log.steps);
        assert_eq!(log.potential_updated, log.iteration % 3 == 0, "fine-tuned every third iteration");
        let mut prev_next = None;
        for (t, r) in log.step_records.iter().enumerate() {
            steps += 1;
            // The logged terms add up to the reward, and PPO got the scaled reward.
            let sum = r.terms.arrival + r.terms.collision + r.terms.euclidean + r.terms.potential;
            assert_eq!(sum, r.terms.total);
            assert_eq!(r.learner_reward, r.terms.total * settings.reward_scale);
            // φ stored per step, in (0, 1), chained: this step's φ(s_{t−1}) is the last step's φ(s_t).
            assert!(r.phi_prev > 0.0 && r.phi_prev < 1.0 && r.phi_next > 0.0 && r.phi_next < 1.0);
            if let Some(p) = prev_next {
                assert_eq!(r.phi_prev, p);
            }
            prev_next = Some(r.phi_next);
            // One snapshot per episode.
            assert_eq!(r.potential_version, log.step_records[0].potential_version);
            // ER+MNR: the shaping term is 100·(γ φ' − φ), with φ' = 0 on the terminal step.
            let terminal = t + 1 == log.steps && log.outcome.is_terminal();
            let phi_next = if terminal { 0.0 } else { r.phi_next };
            let expected = 100.0 * (settings.gamma * phi_next - r.phi_prev);
            assert!((r.terms.potential - expected).abs() < 1e-3, "{} vs {expected}", r.terms.potential);
            if !terminal {
                assert_eq!(r.terms.arrival + r.terms.collision, 0.0);
            }
        }
        let total: f32 = log.step_records.iter().map(|r| r.terms.total).sum();
        assert!((total - log.episode_return).abs() < 1e-2);
    }
    assert!(steps > 36);
    // Fine-tuning changed the network between episodes.
    let versions: std::collections::BTreeSet<u64> = run.iterations.iter().map(|l| l.step_records[0].potential_version).collect();
    assert!(versions.len() > 1, "the MN was never updated: {versions:?}");
}

#[test]
fn er_has_no_potential_and_parallel_episodes_count_as_iterations() {
    let mut settings = small_settings();
    settings.episodes_per_update = 4;
    settings.max_iterations = 12;
    let run = train_run(&spec(RewardKind::Er), &settings, None, &mut |_| {}).unwrap();
    assert_eq!(run.iterations.len(), 12, "4 envs × 3 updates = 12 iterations");
    for log in &run.iterations {
        for r in &log.step_records {
            assert_eq!(r.terms.potential, 0.0);
            assert!(r.phi_prev.is_nan());
        }
    }
    // The method/potential pairing is checked.
    assert!(train_run(&spec(RewardKind::ErMnr), &settings, None, &mut |_| {}).is_err());
}

#[test]
fn same_seed_same_run() {
    let mut settings = small_settings();
    settings.max_iterations = 8;
    let a = train_run(&spec(RewardKind::ErMnr), &settings, Some(mn_potential(1)), &mut |_| {}).unwrap();
    let b = train_run(&spec(RewardKind::ErMnr), &settings, Some(mn_potential(1)), &mut |_| {}).unwrap();
    let key = |r: &mapless::train::TrainedRun| {
        r.iterations.iter().map(|l| (l.steps, l.episode_return.to_bits(), l.phi_mean.to_bits())).collect::<Vec<_>>()
    };
    assert_eq!(key(&a), key(&b));
}

/// A map's `robot` overrides reach the learner: the PPO action box is the map robot's, so the
/// policy's actions reach 1.0 m/s on a robot whose `max_linear` is 1.0 (the default robot stops
/// at 0.8).
#[test]
fn the_policy_acts_in_the_map_robots_action_box() {
    use navsim::rollout::drive_one;
    use navsim::{Env, EnvConfig};
    let dir = std::env::temp_dir().join(format!("mapless-robot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map_path = dir.join("fast_robot.ron");
    std::fs::write(
        &map_path,
        r#"(name: "fast_robot", boundary: [(0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (0.0, 6.0)],
            robot: (max_linear: 1.0, radius: 0.25),
            task: Fixed(start: (x: 1.0, y: 3.0, heading_deg: 0.0), goal: (x: 9.0, y: 3.0)))"#,
    )
    .unwrap();
    let map = navsim::Map::load(&map_path).unwrap();
    let config = EnvConfig::for_map(&map);
    assert_eq!((config.robot.max_linear, config.robot.radius), (1.0, 0.25));
    let mut settings = small_settings();
    settings.max_iterations = 2;
    let run_spec = RunSpec { map: map_path.display().to_string(), method: RewardKind::Er, seed: 1, dir: dir.join("run") };
    let run = train_run(&run_spec, &settings, None, &mut |_| {}).unwrap();
    let space = run.agent.action_space();
    assert_eq!((space.low.clone(), space.high.clone()), (vec![0.0, -0.5], vec![1.0, 0.5]));
    // Sampled episodes: some commanded v lies in (0.8, 1.0], and navsim applies it unclipped.
    let mut env = Env::new(std::sync::Arc::new(map), config.clone()).unwrap();
    let mut fastest = 0.0f32;
    for seed in 0..5 {
        env.reset(Some(seed)).unwrap();
        let mut policy = mapless::rollout::PolicyController::sampled(&run.agent, &config, seed).unwrap();
        let episode = drive_one(&mut env, &mut policy).unwrap();
        fastest = episode.actions.iter().map(|a| a.v).fold(fastest, f32::max);
    }
    assert!(fastest > 0.8 && fastest <= 1.0, "fastest applied v = {fastest}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A pool of one map trains exactly as that map: `train_maps` changes nothing else.
#[test]
fn a_one_map_pool_is_the_map_itself() {
    let mut settings = small_settings();
    settings.max_iterations = 8;
    settings.episodes_per_update = 2;
    let key = |r: &mapless::train::TrainedRun| r.iterations.iter().map(|l| (l.steps, l.episode_return.to_bits())).collect::<Vec<_>>();
    let plain = train_run(&spec(RewardKind::Er), &settings, None, &mut |_| {}).unwrap();
    settings.train_maps = vec!["t_map_1".into()];
    let pooled = train_run(&spec(RewardKind::Er), &settings, None, &mut |_| {}).unwrap();
    assert_eq!(key(&plain), key(&pooled));
}

/// With a map pool each episode is on the map its seed draws: over 24 episodes all three maps
/// come up, and every episode starts at its map's fixed start.
#[test]
fn a_map_pool_draws_a_new_map_per_episode() {
    // Three generated maps: each has its own fixed start.
    let dir = tempfile::tempdir().unwrap();
    let generated: Vec<mapgen::Generated> =
        (0..3).map(|seed| mapgen::generate(seed, &mapgen::Difficulty::Easy.knobs(), &format!("pool_{seed}")).unwrap()).collect();
    let mut settings = small_settings();
    settings.max_iterations = 24;
    settings.episodes_per_update = 4;
    for (k, g) in generated.iter().enumerate() {
        let path = dir.path().join(format!("pool_{k}.ron"));
        std::fs::write(&path, &g.ron).unwrap();
        settings.train_maps.push(path.display().to_string());
    }
    let run = train_run(&spec(RewardKind::Er), &settings, None, &mut |_| {}).unwrap();
    let starts: Vec<(f32, f32)> = generated
        .iter()
        .map(|g| match g.map.task() {
            navsim::map::TaskSpec::Fixed { start, .. } => (start.x, start.y),
            _ => unreachable!("generated maps have fixed tasks"),
        })
        .collect();
    let mut seen = [false; 3];
    for log in &run.iterations {
        let p = log.poses[0];
        let k = starts.iter().position(|s| (s.0 - p.x).abs() < 1e-4 && (s.1 - p.y).abs() < 1e-4);
        let k = k.unwrap_or_else(|| panic!("episode {} starts at ({}, {}), no pool map's start", log.iteration, p.x, p.y));
        seen[k] = true;
    }
    assert_eq!(seen, [true; 3], "24 episodes should visit every map of a 3-map pool");
    // The draw is the documented one.
    let first_seed = 3u64.wrapping_mul(1_000_003);
    let k = mapless::train::pool_index(first_seed, 3);
    let p = run.iterations[0].poses[0];
    assert!((starts[k].0 - p.x).abs() < 1e-4 && (starts[k].1 - p.y).abs() < 1e-4);
}

/// One policy needs one observation and action space: a pool map with another robot is an error
/// naming it.
#[test]
fn a_pool_of_different_robots_is_an_error_naming_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let mut spec_text = navsim::builtin::map("t_map_1_v2").unwrap().to_ron_string();
    spec_text = spec_text.replacen("robot: None", "robot: Some((radius: Some(0.25)))", 1);
    let odd = dir.path().join("odd_robot.ron");
    std::fs::write(&odd, spec_text).unwrap();
    let mut settings = small_settings();
    settings.train_maps = vec!["t_map_1_v2".into(), odd.display().to_string()];
    let err = train_run(&spec(RewardKind::Er), &settings, None, &mut |_| {}).err().expect("a mixed pool must fail").to_string();
    assert!(err.contains("odd_robot.ron") && err.contains("robot"), "{err}");
}

/// The examples' protocol budget (docs/PROTOCOL.md, "The examples' budget in env steps"): a run
/// stops within one episode of its env-step budget whatever its episode count, and its time to
/// solve counts env steps; a finished run is reused only under the settings that made it.
#[test]
fn an_env_step_budget_binds_and_a_finished_run_keeps_its_settings() {
    use mapless::report::stats::{RunOutcome, TimeUnit};
    let dir = tempfile::tempdir().unwrap();
    let mut settings = small_settings();
    settings.record_steps = false;
    settings.eval.episodes = 2;
    settings.max_env_steps = Some(400);
    settings.max_iterations = 400;
    settings.stop_when_solved = false;
    let spec = RunSpec { map: "t_map_1".into(), method: RewardKind::Er, seed: 5, dir: dir.path().join("run") };
    let done = mapless::run::run_one(&spec, &settings, None, false, &mut |_| {}).unwrap();
    let max_steps = navsim::EnvConfig::default().max_steps as u64;
    assert!(done.env_steps >= 400 && done.env_steps < 400 + max_steps, "{} env steps", done.env_steps);
    assert!(done.iterations < 400, "the env-step budget bound first: {} iterations", done.iterations);
    let unit = TimeUnit::of(&settings);
    assert_eq!(unit, TimeUnit::EnvSteps);
    let outcome = RunOutcome::new(&done, unit);
    assert_eq!((outcome.time_to_solve, outcome.solved), (done.env_steps as f64, false), "censored at the env steps it ran");
    assert_eq!(RunOutcome::new(&done, TimeUnit::Iterations).time_to_solve, done.iterations as f64);

    // The same settings: the finished run is returned as it is.
    let again = mapless::run::run_one(&spec, &settings, None, false, &mut |_| {}).unwrap();
    assert_eq!((again.env_steps, again.iterations, again.wall_seconds), (done.env_steps, done.iterations, done.wall_seconds));
    // Another budget: a clear error naming the run's config.ron, not the other budget's run.
    let mut other = settings.clone();
    other.max_env_steps = None;
    let e = mapless::run::run_one(&spec, &other, None, false, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("config.ron") && e.contains("other settings"), "{e}");
}

/// The MN scorer with its whole-episode path hidden: the trainer then scores φ at every step.
struct Stepwise(MnScorer);

impl mnreward::OnlinePotential for Stepwise {
    fn num_envs(&self) -> usize {
        self.0.num_envs()
    }
    fn reset_env(&mut self, env: usize) -> mnreward::Result<()> {
        self.0.reset_env(env)
    }
    fn step(&mut self, scans: &[f32], extras: &[f32]) -> mnreward::Result<Vec<f32>> {
        self.0.step(scans, extras)
    }
    fn add_trajectory(&mut self, trajectory: mnreward::Trajectory) -> mnreward::Result<()> {
        self.0.add_trajectory(trajectory)
    }
    fn update(&mut self) -> mnreward::Result<()> {
        self.0.update()
    }
    fn version(&self) -> u64 {
        self.0.version()
    }
    fn begin_episode(&self) -> mnreward::Result<mnreward::EpisodePotential> {
        self.0.begin_episode()
    }
    fn step_episode(&self, episode: &mut mnreward::EpisodePotential, scan: &[f32], extra: &[f32]) -> mnreward::Result<f32> {
        self.0.step_episode(episode, scan, extra)
    }
}

impl mapless::train::SavablePotential for Stepwise {
    fn save(&self, path: &std::path::Path) -> mnreward::Result<()> {
        self.0.model().save(path)
    }
    fn save_state(&self, dir: &std::path::Path) -> mnreward::Result<()> {
        self.0.save_state(dir)
    }
    fn restore_state(&mut self, dir: &std::path::Path) -> mnreward::Result<()> {
        self.0.restore_state(dir)
    }
}

/// φ scored when an episode ends (the MN's whole-episode path, learner E's one env) gives the
/// same bits as φ scored at every step: every stored φ and reward, every update's losses, and the
/// policy, through episodes that fine-tune the network.
#[test]
fn phi_scored_at_the_episode_end_gives_the_bits_of_phi_scored_per_step() {
    let mut settings = small_settings();
    settings.max_iterations = 12;
    let mut probe = mn_potential(1);
    assert!(probe.score_fresh_episode(&[], &[]).unwrap().is_some(), "the MN on the kernels scores whole episodes");
    let stepwise: BoxedPotential = {
        let model = MatchingNetwork::seeded(&MnConfig::default()).unwrap();
        let pre = synthetic_dataset(2, 20, (10, 30), 90, 1);
        let cfg = ScorerConfig { epochs: 1, queries_per_class: 2, episodes_per_batch: 1, ..ScorerConfig::default() };
        Box::new(Stepwise(MnScorer::new(model, pre, 1, cfg).unwrap()))
    };
    let waited = train_run(&spec(RewardKind::ErMnr), &settings, Some(mn_potential(1)), &mut |_| {}).unwrap();
    let stepped = train_run(&spec(RewardKind::ErMnr), &settings, Some(stepwise), &mut |_| {}).unwrap();
    let records = |r: &mapless::train::TrainedRun| {
        r.iterations
            .iter()
            .flat_map(|l| {
                l.step_records.iter().map(|s| (s.phi_prev.to_bits(), s.phi_next.to_bits(), s.potential_version, s.learner_reward.to_bits()))
            })
            .collect::<Vec<_>>()
    };
    let (a, b) = (records(&waited), records(&stepped));
    assert!(a.len() > 12 && a.iter().all(|r| !f32::from_bits(r.0).is_nan()));
    assert_eq!(a, b, "stored φ and rewards");
    let episodes = |r: &mapless::train::TrainedRun| {
        r.iterations.iter().map(|l| (l.steps, l.episode_return.to_bits(), l.phi_mean.to_bits(), l.potential_updated)).collect::<Vec<_>>()
    };
    assert_eq!(episodes(&waited), episodes(&stepped));
    assert!(waited.iterations.iter().any(|l| l.potential_updated), "the network was fine-tuned in between");
    let losses =
        |r: &mapless::train::TrainedRun| r.updates.iter().map(|u| (u.policy_loss.to_bits(), u.value_loss.to_bits())).collect::<Vec<_>>();
    assert_eq!(losses(&waited), losses(&stepped));
    let params = |r: &mapless::train::TrainedRun| r.agent.params().iter().map(|p| p.to_bits()).collect::<Vec<_>>();
    assert_eq!(params(&waited), params(&stepped), "the policy");
}

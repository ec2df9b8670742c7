//! Observations that carry motion in the trainer (issue 40): `train.observation` widens the
//! policy's input, the policy's checkpoint records the layout, evaluation reads it back, and a
//! policy refuses an env whose observation means something else.

use std::sync::Arc;

use mapless::config::{Rollout, RunSpec, TrainConfig};
use mapless::rollout::{check_policy_fits, input_layout, observation_of};
use mapless::train::{evaluate, train_run};
use navsim::{builtin, EnvConfig, ObservationConfig};
use shaping::RewardKind;

const BEAMS: usize = 90;

fn tiny(observation: ObservationConfig) -> TrainConfig {
    let mut settings = TrainConfig {
        rollout: Rollout::Steps { num_envs: 2, n_steps: 64 },
        max_iterations: 10_000_000,
        max_env_steps: Some(256),
        stop_when_solved: false,
        checkpoint_every: 0,
        policy_marks: vec![256],
        observation,
        ..TrainConfig::default()
    };
    settings.ppo = settings.ppo.hidden(vec![16]).epochs(1).minibatch_size(64);
    settings
}

#[test]
fn a_motion_observation_widens_the_policy_and_its_checkpoint_records_it() {
    let dir = tempfile::tempdir().unwrap();
    let observation = ObservationConfig { past_scans: 2, scan_difference: true, movers: 1 };
    let spec = RunSpec { map: "dynamic_map_v2".into(), method: RewardKind::Er, seed: 3, dir: dir.path().to_path_buf() };
    let run = train_run(&spec, &tiny(observation), None, &mut |_| {}).unwrap();
    assert_eq!(run.agent.dims().obs_dim, BEAMS + 4 + 3 * BEAMS + 5);
    assert_eq!(observation_of(&run.agent, "run").unwrap(), observation);
    // evaluation builds its env from the policy's own layout
    let eval = evaluate(&run.agent, "dynamic_map_v2", 3, false, 10).unwrap();
    assert_eq!(eval.episodes, 3);
    assert!(eval.mover_collision_rate <= eval.collision_rate, "{eval:?}");
    // the saved policy keeps the layout
    let saved = ppo::PpoAgent::load(&run.marks[0].dir).unwrap();
    assert_eq!(saved.input_layout(), input_layout(&observation).as_deref());
    assert_eq!(observation_of(&saved, "saved").unwrap(), observation);
    // and refuses an env that observes otherwise, even at the same width
    let m = Arc::new(builtin::map("dynamic_map_v2").unwrap());
    let paper = EnvConfig::for_map(&m);
    let err = check_policy_fits(&saved, &paper, "the saved policy").unwrap_err().to_string();
    assert!(
        err.contains("the saved policy") && err.contains("trained on the observation `past_scans 2 + scan_difference + movers 1`"),
        "{err}"
    );
    let same_width = EnvConfig::for_map(&m).with_observation(ObservationConfig { past_scans: 3, scan_difference: false, movers: 1 });
    assert_eq!(same_width.observation_len(), saved.dims().obs_dim);
    let err = check_policy_fits(&saved, &same_width, "the saved policy").unwrap_err().to_string();
    assert!(err.contains("this env's is `past_scans 3 + movers 1`"), "{err}");
}

#[test]
fn a_paper_policy_records_no_layout_and_fits_only_the_paper_observation() {
    let dir = tempfile::tempdir().unwrap();
    let spec = RunSpec { map: "t_map_1_v2".into(), method: RewardKind::Er, seed: 4, dir: dir.path().to_path_buf() };
    let run = train_run(&spec, &tiny(ObservationConfig::default()), None, &mut |_| {}).unwrap();
    assert_eq!(run.agent.dims().obs_dim, BEAMS + 4);
    let eval = evaluate(&run.agent, "t_map_1_v2", 5, false, 10).unwrap();
    assert_eq!(eval.mover_collision_rate, 0.0, "no mover on T-MAP 1 v2");
    let saved = ppo::PpoAgent::load(&run.marks[0].dir).unwrap();
    assert_eq!(saved.input_layout(), None, "a paper policy's agent.ron is what it was before the options");
    let meta = std::fs::read_to_string(run.marks[0].dir.join(ppo::checkpoint::META_FILE)).unwrap();
    assert!(!meta.contains("input_layout"), "{meta}");
    let m = Arc::new(builtin::map("t_map_1_v2").unwrap());
    check_policy_fits(&saved, &EnvConfig::for_map(&m), "paper").unwrap();
    let stacked = EnvConfig::for_map(&m).with_observation(ObservationConfig { past_scans: 1, ..Default::default() });
    let err = check_policy_fits(&saved, &stacked, "paper").unwrap_err().to_string();
    assert!(err.contains("trained on the observation `paper`"), "{err}");
}

#[test]
fn a_corrupt_layout_is_an_error_that_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let observation = ObservationConfig { past_scans: 1, ..Default::default() };
    let spec = RunSpec { map: "t_map_1_v2".into(), method: RewardKind::Er, seed: 5, dir: dir.path().to_path_buf() };
    let run = train_run(&spec, &tiny(observation), None, &mut |_| {}).unwrap();
    let meta_path = run.marks[0].dir.join(ppo::checkpoint::META_FILE);
    let meta = std::fs::read_to_string(&meta_path).unwrap();
    for (from, to) in [("past_scans:1", "past_scans:\\\"x\\\""), ("past_scans:1", "past_scans:9999")] {
        assert!(meta.contains(from), "{meta}");
        std::fs::write(&meta_path, meta.replace(from, to)).unwrap();
        let agent = ppo::PpoAgent::load(&run.marks[0].dir).unwrap();
        let err = observation_of(&agent, "policy P").unwrap_err().to_string();
        assert!(err.contains("policy P") && err.contains("input_layout"), "{err}");
    }
}

#[test]
fn the_option_is_read_from_an_experiment_config() {
    let text = r#"(name: "x", maps: ["dynamic_map_v2"], methods: [Er], seeds: [1],
        train: (observation: (past_scans: 3, movers: 1)))"#;
    let config: mapless::config::ExperimentConfig = mapless::config::parse_ron(text, "x.ron").unwrap();
    assert_eq!(config.train.observation, ObservationConfig { past_scans: 3, scan_difference: false, movers: 1 });
    let bad = text.replace("movers: 1", "mover: 1");
    let err = mapless::config::parse_ron::<mapless::config::ExperimentConfig>(&bad, "x.ron").unwrap_err().to_string();
    assert!(err.contains("x.ron") && err.contains("mover"), "{err}");
}

//! Absurd sizes in a fresh config are a `Config` error naming the field, raised before anything is
//! allocated (`hidden: [100000000, 100000000]` used to abort with exit code 134).

use ppo::limits::{MAX_LAYERS, MAX_NUM_ENVS, MAX_PARAMETERS, MAX_WIDTH};
use ppo::{ActionSpace, Error, PpoAgent, PpoConfig, RolloutBuffer};

fn config_error<T: std::fmt::Debug>(r: ppo::Result<T>) -> String {
    match r {
        Err(Error::Config(msg)) => msg,
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn absurd_hidden_widths_are_refused_before_allocation() {
    let cfg = PpoConfig::default().hidden(vec![100_000_000, 100_000_000]);
    assert!(config_error(cfg.validate()).contains("hidden[0]"));
    let msg = config_error(PpoAgent::new(3, ActionSpace::diff_drive(), cfg));
    assert!(msg.contains("hidden[0]") && msg.contains("100000000"), "{msg}");
    // Each width within the limit, but the layers together far beyond it.
    let msg = config_error(PpoAgent::new(3, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![MAX_WIDTH, MAX_WIDTH])));
    assert!(msg.contains("hidden") && msg.contains(&MAX_PARAMETERS.to_string()), "{msg}");
    let msg = config_error(PpoAgent::new(3, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![8; MAX_LAYERS + 1])));
    assert!(msg.contains("hidden") && msg.contains("layers"), "{msg}");
}

#[test]
fn absurd_observation_and_action_widths_are_refused_before_allocation() {
    let msg = config_error(PpoAgent::new(1_000_000_000_000, ActionSpace::diff_drive(), PpoConfig::default()));
    assert!(msg.contains("obs_dim"), "{msg}");
    // Within the width limit, but the input layer alone exceeds the parameter limit.
    let msg = config_error(PpoAgent::new(MAX_WIDTH, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![256])));
    assert!(msg.contains("obs_dim") && msg.contains("parameters"), "{msg}");
    let wide = ActionSpace::new(vec![-1.0; MAX_WIDTH + 1], vec![1.0; MAX_WIDTH + 1]).unwrap();
    let msg = config_error(PpoAgent::new(3, wide, PpoConfig::default()));
    assert!(msg.contains("act_dim"), "{msg}");
    // The paper's sizes are far inside the limits.
    PpoAgent::new(94, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![256, 256])).unwrap();
}

#[test]
fn absurd_buffer_sizes_are_refused_before_allocation() {
    for (num_envs, obs_dim, act_dim, field) in [
        (1_000_000_000_000usize, 3, 1, "num_envs"),
        (MAX_NUM_ENVS + 1, 3, 1, "num_envs"),
        (1, 1_000_000_000_000, 1, "obs_dim"),
        (1, 3, MAX_WIDTH + 1, "act_dim"),
    ] {
        let msg = config_error(RolloutBuffer::new(num_envs, obs_dim, act_dim));
        assert!(msg.contains(field), "{msg}");
    }
    assert_eq!(RolloutBuffer::new(MAX_NUM_ENVS, 3, 1).unwrap().num_envs(), MAX_NUM_ENVS);
}

/// A checkpoint whose config asks for absurd widths is refused with the same limits, naming the file.
#[test]
fn checkpoints_are_held_to_the_same_limits() {
    let dir = std::env::temp_dir().join(format!("ppo-limits-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    PpoAgent::new(3, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![4]).seed(1)).unwrap().save(&dir).unwrap();
    let (meta_path, _) = ppo::checkpoint::checkpoint_files(&dir);
    let mut meta: ppo::checkpoint::CheckpointMeta = ron::from_str(&std::fs::read_to_string(&meta_path).unwrap()).unwrap();
    meta.config.hidden = vec![100_000_000, 100_000_000];
    meta.dims.hidden = meta.config.hidden.clone();
    std::fs::write(&meta_path, ron::to_string(&meta).unwrap()).unwrap();
    let e = PpoAgent::load(&dir).unwrap_err().to_string();
    assert!(e.contains("agent.ron") && e.contains("hidden[0]"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

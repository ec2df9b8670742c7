//! Checkpoints that crashed (or hung) `MatchingNetwork::load` under the `mn_checkpoint` fuzz
//! target before they were fixed; each must now be an error naming the file (see
//! `fuzz/README.md`).

use std::path::PathBuf;

use mnreward::checkpoint::config_path;
use mnreward::{ConvLayer, EncoderConfig, Error, MatchingNetwork, MnConfig, OnlineEncoder};

fn tiny() -> MnConfig {
    MnConfig {
        encoder: EncoderConfig {
            n_beams: 12,
            window: 3,
            conv: vec![ConvLayer { channels: 2, kernel: 4, stride: 2 }],
            scan_features: 4,
            goal_features: 3,
            lstm_hidden: 4,
            ..Default::default()
        },
        n_shot: 2,
        temperature: None,
        seed: 5,
    }
}

/// A real tiny checkpoint whose config is then replaced by `edit(config)`.
fn with_config(name: &str, edit: impl Fn(&mut MnConfig)) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mn-fuzz-regression-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mn.safetensors");
    MatchingNetwork::seeded(&tiny()).unwrap().save(&path).unwrap();
    let mut cfg = tiny();
    edit(&mut cfg);
    std::fs::write(config_path(&path), ron::to_string(&cfg).unwrap()).unwrap();
    path
}

fn expect_config_error(path: &PathBuf, needle: &str) {
    match MatchingNetwork::load(path) {
        Err(e @ Error::Checkpoint { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("mn.ron") && msg.contains(needle), "{msg}");
        }
        Err(other) => panic!("expected a checkpoint error naming mn.ron, got {other}"),
        Ok(_) => panic!("a config that does not match the weights loaded"),
    }
    let _ = std::fs::remove_dir_all(path.parent().unwrap());
}

/// `lstm_hidden: 1000000000`: `load` built (and randomly initialised) a 100 GB model from the
/// config before reading the 3 KB weights file (out of memory); `n_beams: 2000000000` spent
/// minutes building its convolution gather table. Now the config's parameter count must fit in
/// the weights file before anything is built.
#[test]
fn configs_larger_than_the_weights_are_refused_before_building() {
    expect_config_error(&with_config("hidden", |c| c.encoder.lstm_hidden = 1_000_000_000), "parameters");
    expect_config_error(&with_config("hidden-overflow", |c| c.encoder.lstm_hidden = 1 << 62), "overflow");
    expect_config_error(&with_config("beams", |c| c.encoder.n_beams = 2_000_000_000), "conv[0]");
    expect_config_error(&with_config("scan", |c| c.encoder.scan_features = 1 << 20), "parameters");
    // A config of the right size but another shape still loads nothing: the tensors are checked.
    let path = with_config("shape", |c| (c.encoder.scan_features, c.encoder.goal_features) = (3, 4));
    assert!(MatchingNetwork::load(&path).is_err());
}

/// `window: 100000000000` loaded, then the first online step aborted allocating the window's
/// 1.6 TB of projections. Now `EncoderConfig::validate` bounds the window.
#[test]
fn absurd_windows_are_refused() {
    expect_config_error(&with_config("window", |c| c.encoder.window = 100_000_000_000), "window");
    let path = with_config("window-ok", |c| c.encoder.window = mnreward::limits::MAX_WINDOW);
    let m = MatchingNetwork::load(&path).unwrap();
    let h = OnlineEncoder::new(1).step(m.encoder(), &[1.0; 12], &[1.0; 2]).unwrap();
    assert_eq!(h.len(), 4);
}

//! (Re)writes the checkpoint seeds of the fuzz corpora from real `save` output: run by hand after
//! a checkpoint format changes, then commit them.
//!
//! ```text
//! cargo test --release -p mapless-fuzz --test seeds -- --ignored
//! ```

use std::path::{Path, PathBuf};

use mnreward::{ConvLayer, EncoderConfig, HistoryMode, MatchingNetwork, MnConfig};
use ppo::checkpoint::{META_FILE, WEIGHTS_FILE};
use ppo::{ActionSpace, PpoAgent, PpoConfig};

const SEP: &[u8] = mapless_fuzz::WEIGHTS_SEPARATOR;

fn fuzz_dir(sub: &str, target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(sub).join(target)
}

#[test]
#[ignore = "writes fuzz/corpus/ppo_checkpoint seeds; run by hand"]
fn write_ppo_seeds() {
    let out = fuzz_dir("corpus", "ppo_checkpoint");
    std::fs::create_dir_all(&out).unwrap();
    let agents = [
        ("plain", PpoAgent::new(3, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![4]).seed(1)).unwrap()),
        (
            "normalized",
            PpoAgent::new(2, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![3, 2]).normalize_obs(true).seed(2)).unwrap(),
        ),
    ];
    for (name, agent) in agents {
        let dir = tempfile::tempdir().unwrap();
        let dir = dir.path();
        agent.save(dir).unwrap();
        PpoAgent::load(dir).expect("a seed must load");
        let ron = std::fs::read(dir.join(META_FILE)).unwrap();
        let weights = std::fs::read(dir.join(WEIGHTS_FILE)).unwrap();
        for flags in [0u8, 1] {
            let data = [&[flags][..], &ron, SEP, &weights].concat();
            mapless_fuzz::ppo_checkpoint(&data);
            std::fs::write(out.join(format!("seed-{name}-{flags}")), &data).unwrap();
        }
    }
}

#[test]
#[ignore = "writes fuzz/corpus/mn_checkpoint seeds; run by hand"]
fn write_mn_seeds() {
    let out = fuzz_dir("corpus", "mn_checkpoint");
    std::fs::create_dir_all(&out).unwrap();
    let tiny = |history, conv: Vec<ConvLayer>, temperature| MnConfig {
        encoder: EncoderConfig {
            n_beams: 12,
            n_extra: 2,
            window: 3,
            history,
            conv,
            scan_features: 4,
            goal_features: 3,
            lstm_hidden: 4,
            ..Default::default()
        },
        n_shot: 2,
        temperature,
        seed: 5,
    };
    let models = [
        ("window", tiny(HistoryMode::Window, vec![ConvLayer { channels: 2, kernel: 4, stride: 2 }], None)),
        (
            "episode",
            tiny(
                HistoryMode::Episode,
                vec![ConvLayer { channels: 2, kernel: 3, stride: 1 }, ConvLayer { channels: 2, kernel: 2, stride: 2 }],
                Some(4.0),
            ),
        ),
    ];
    for (name, cfg) in models {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mn.safetensors");
        MatchingNetwork::seeded(&cfg).unwrap().save(&path).unwrap();
        MatchingNetwork::load(&path).expect("a seed must load");
        let ron = std::fs::read(mnreward::checkpoint::config_path(&path)).unwrap();
        let weights = std::fs::read(&path).unwrap();
        let data = [&[0u8][..], &ron, SEP, &weights].concat();
        mapless_fuzz::mn_checkpoint(&data);
        std::fs::write(out.join(format!("seed-{name}")), &data).unwrap();
    }
}

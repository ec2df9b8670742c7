//! Property tests of `MatchingNetwork::load` on corrupted copies of a real checkpoint: truncated
//! weights are an `Err`; byte flips in either file are an `Err` or a model that embeds a state,
//! never a panic; an untouched checkpoint loads bit-identically.
//!
//! A short pass (a few hundred loads, about a second in release) that runs with the suite; the
//! long search is the `mn_checkpoint` fuzz target (`fuzz/README.md`).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use mnreward::checkpoint::config_path;
use mnreward::{ConvLayer, EncoderConfig, HistoryMode, MatchingNetwork, MnConfig, OnlineEncoder};
use proptest::prelude::*;

struct Reference {
    model: MatchingNetwork,
    config: Vec<u8>,
    weights: Vec<u8>,
}

fn tiny_config() -> MnConfig {
    MnConfig {
        encoder: EncoderConfig {
            n_beams: 16,
            n_extra: 2,
            window: 4,
            history: HistoryMode::Window,
            conv: vec![ConvLayer { channels: 3, kernel: 4, stride: 2 }],
            scan_features: 6,
            goal_features: 4,
            lstm_hidden: 8,
            ..Default::default()
        },
        n_shot: 3,
        temperature: Some(3.0),
        seed: 21,
    }
}

fn reference() -> &'static Reference {
    static R: OnceLock<Reference> = OnceLock::new();
    R.get_or_init(|| {
        let model = MatchingNetwork::seeded(&tiny_config()).unwrap();
        let dir = dir_for("reference");
        let path = dir.join("mn.safetensors");
        model.save(&path).unwrap();
        let r = Reference { model, config: std::fs::read(config_path(&path)).unwrap(), weights: std::fs::read(&path).unwrap() };
        let _ = std::fs::remove_dir_all(&dir);
        r
    })
}

fn dir_for(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mn-prop-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, config: &[u8], weights: &[u8]) -> PathBuf {
    let path = dir.join("mn.safetensors");
    std::fs::write(config_path(&path), config).unwrap();
    std::fs::write(&path, weights).unwrap();
    path
}

fn weights_of(m: &MatchingNetwork) -> Vec<(String, Vec<u32>)> {
    m.params()
        .iter()
        .map(|(n, t)| (n.clone(), t.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|x| x.to_bits()).collect()))
        .collect()
}

/// Loads; a loaded model must embed one state. Returns whether it loaded.
fn load_and_embed(path: &Path) -> bool {
    match MatchingNetwork::load(path) {
        Ok(m) => {
            let c = m.config().encoder.clone();
            let h = OnlineEncoder::new(1).step(m.encoder(), &vec![1.0; c.n_beams], &vec![1.0; c.n_extra]).expect("embeds");
            assert_eq!(h.len(), c.lstm_hidden);
            true
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("mn.safetensors") || msg.contains("mn.ron"), "error must name the file: {msg}");
            false
        }
    }
}

fn flip(bytes: &[u8], flips: &[(usize, u8)]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for &(at, x) in flips {
        let i = at % b.len();
        b[i] ^= x.max(1);
    }
    b
}

#[test]
fn untouched_checkpoint_loads_bit_identically() {
    let r = reference();
    let dir = dir_for("untouched");
    let path = write(&dir, &r.config, &r.weights);
    let m = MatchingNetwork::load(&path).unwrap();
    assert_eq!(m.config(), r.model.config());
    assert_eq!(weights_of(&m), weights_of(&r.model));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Small random encoder configs (valid or not: convolutions may not fit the beams).
fn encoder_config() -> impl Strategy<Value = EncoderConfig> {
    let conv = prop::collection::vec((1usize..4, 1usize..6, 1usize..4), 0..3)
        .prop_map(|v| v.into_iter().map(|(channels, kernel, stride)| ConvLayer { channels, kernel, stride }).collect());
    (1usize..24, 1usize..5, 1usize..6, conv, 1usize..6, 1usize..5, 1usize..6, any::<bool>()).prop_map(
        |(n_beams, n_extra, window, conv, scan_features, goal_features, lstm_hidden, episode)| EncoderConfig {
            n_beams,
            n_extra,
            window,
            history: if episode { HistoryMode::Episode } else { HistoryMode::Window },
            conv,
            scan_features,
            goal_features,
            lstm_hidden,
            ..Default::default()
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// The loader's size check counts exactly the parameters the model builds.
    #[test]
    fn parameter_count_matches_the_built_model(encoder in encoder_config()) {
        let cfg = MnConfig { encoder, n_shot: 2, temperature: None, seed: 1 };
        match cfg.validate() {
            Ok(()) => {
                let m = MatchingNetwork::seeded(&cfg).unwrap();
                prop_assert_eq!(cfg.encoder.parameter_count(), Some(m.num_parameters()));
            }
            Err(_) => prop_assert!(MatchingNetwork::seeded(&cfg).is_err()),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn truncated_weights_are_errors(cut in any::<prop::sample::Index>()) {
        let r = reference();
        let dir = dir_for("truncate");
        let path = write(&dir, &r.config, &r.weights[..cut.index(r.weights.len())]);
        prop_assert!(!load_and_embed(&path));
    }

    #[test]
    fn flipped_weight_bytes_never_panic(
        flips in prop::collection::vec((any::<usize>(), any::<u8>()), 1..8),
        header_only in any::<bool>(),
    ) {
        let r = reference();
        let dir = dir_for("flip-weights");
        let header_end = 8 + u64::from_le_bytes(r.weights[..8].try_into().unwrap()) as usize;
        let flips: Vec<(usize, u8)> =
            if header_only { flips.iter().map(|&(a, x)| (a % header_end, x)).collect() } else { flips };
        let path = write(&dir, &r.config, &flip(&r.weights, &flips));
        load_and_embed(&path);
    }

    #[test]
    fn mutated_config_never_panics(flips in prop::collection::vec((any::<usize>(), 0x20u8..0x7f), 1..6)) {
        let r = reference();
        let dir = dir_for("flip-config");
        let mut c = r.config.clone();
        for &(at, ch) in &flips {
            let i = at % c.len();
            c[i] = ch;
        }
        let path = write(&dir, &c, &r.weights);
        load_and_embed(&path);
    }
}

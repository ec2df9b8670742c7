//! Replays the committed `fuzz/corpus/mn_checkpoint` inputs (and `fuzz/regressions/mn_checkpoint`)
//! through `MatchingNetwork::load`, so CI keeps checking them without cargo-fuzz. The input format
//! is the fuzz target's (`fuzz/src/lib.rs`): `[flags][mn.ron][\n#WEIGHTS#\n][mn.safetensors]`.
//!
//! `cargo test --release -p mnreward --test fuzz_corpus -- --ignored write_fuzz_seeds` (re)writes
//! the seed checkpoints into `fuzz/corpus/mn_checkpoint/`.

use std::path::{Path, PathBuf};

use mnreward::{ConvLayer, EncoderConfig, HistoryMode, MatchingNetwork, MnConfig, OnlineEncoder};

const SEP: &[u8] = b"\n#WEIGHTS#\n";

fn split(data: &[u8]) -> Option<(u8, &[u8], &[u8])> {
    let (&flags, rest) = data.split_first()?;
    match rest.windows(SEP.len()).position(|w| w == SEP) {
        Some(i) => Some((flags, &rest[..i], &rest[i + SEP.len()..])),
        None => Some((flags, rest, &[])),
    }
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mn-fuzz-corpus-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// What the fuzz target does with one input; `true` when the checkpoint loaded.
fn run_one(dir: &Path, data: &[u8]) -> bool {
    let Some((_flags, ron, weights)) = split(data) else { return false };
    let path = dir.join("mn.safetensors");
    std::fs::write(mnreward::checkpoint::config_path(&path), ron).unwrap();
    std::fs::write(&path, weights).unwrap();
    let Ok(model) = MatchingNetwork::load(&path) else { return false };
    assert!(model.num_parameters() > 0);
    let c = model.config().encoder.clone();
    let mut online = OnlineEncoder::new(1);
    let h = online.step(model.encoder(), &vec![1.0; c.n_beams], &vec![1.0; c.n_extra]).expect("a loaded model embeds a state");
    assert_eq!(h.len(), c.lstm_hidden);
    true
}

fn fuzz_dir(sub: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz").join(sub).join("mn_checkpoint")
}

/// The files of `dir`, sorted; the directory must exist (a missing corpus must fail the replay, not pass
/// it with zero inputs).
fn files(dir: &Path) -> Vec<PathBuf> {
    let rd = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("fuzz directory {}: {e}", dir.display()));
    let mut v: Vec<PathBuf> = rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect();
    v.sort();
    v
}

#[test]
fn committed_fuzz_corpus_and_regressions_never_panic() {
    let dir = tmpdir("replay");
    let mut loaded = 0;
    let corpus = files(&fuzz_dir("corpus"));
    assert!(!corpus.is_empty(), "the corpus {} is empty", fuzz_dir("corpus").display());
    let inputs: Vec<PathBuf> = [corpus, files(&fuzz_dir("regressions"))].concat();
    for path in &inputs {
        // A file may vanish while a fuzzer is running on the corpus (it replaces reduced inputs).
        let Ok(data) = std::fs::read(path) else { continue };
        match std::panic::catch_unwind(|| run_one(&dir, &data)) {
            Ok(ok) => loaded += ok as usize,
            Err(_) => panic!("fuzz input {} panicked", path.display()),
        }
    }
    assert!(loaded > 0, "the corpus holds real checkpoints, at least one must load");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Seed checkpoints for the fuzzer: real `MatchingNetwork::save` output of two tiny models.
#[test]
#[ignore = "writes fuzz/corpus/mn_checkpoint seeds; run by hand"]
fn write_fuzz_seeds() {
    let out = fuzz_dir("corpus");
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
        let dir = tmpdir(name);
        let path = dir.join("mn.safetensors");
        MatchingNetwork::seeded(&cfg).unwrap().save(&path).unwrap();
        let ron = std::fs::read(mnreward::checkpoint::config_path(&path)).unwrap();
        let weights = std::fs::read(&path).unwrap();
        let data = [&[0u8][..], &ron, SEP, &weights].concat();
        assert!(run_one(&tmpdir("check"), &data), "seed {name} must load");
        std::fs::write(out.join(format!("seed-{name}")), &data).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! Replays the committed `fuzz/corpus/run_checkpoint` inputs (and `fuzz/regressions/run_checkpoint`)
//! through the run-checkpoint loaders, so CI keeps checking them without cargo-fuzz. The input
//! format and the body are the fuzz target's (`fuzz/src/lib.rs`, `run_checkpoint`):
//! `[flags][RON][\n#WEIGHTS#\n][safetensors]`; flags bit 1 set: the RON is a `trainer.ron`,
//! otherwise a scorer `state.ron` (bit 0 clear: the tensors' checksum is recomputed).
//!
//! The seeds are written by the `write_fuzz_seed_when_asked` tests of `crates/mnreward/tests/state.rs`
//! and `tests/resume.rs` with `MAPLESS_FUZZ_SEEDS=fuzz/corpus/run_checkpoint`.

use std::path::{Path, PathBuf};

use mnreward::*;

const SEP: &[u8] = b"\n#WEIGHTS#\n";

fn split(data: &[u8]) -> Option<(u8, &[u8], &[u8])> {
    let (&flags, rest) = data.split_first()?;
    match rest.windows(SEP.len()).position(|w| w == SEP) {
        Some(i) => Some((flags, &rest[..i], &rest[i + SEP.len()..])),
        None => Some((flags, rest, &[])),
    }
}

fn fix_checksum(ron: &[u8], tensors: &[u8]) -> Vec<u8> {
    const KEY: &[u8] = b"tensors_fnv1a:";
    let Some(k) = ron.windows(KEY.len()).position(|w| w == KEY) else { return ron.to_vec() };
    let mut start = k + KEY.len();
    while start < ron.len() && ron[start].is_ascii_whitespace() {
        start += 1;
    }
    let mut end = start;
    while end < ron.len() && ron[end].is_ascii_digit() {
        end += 1;
    }
    let mut out = ron[..start].to_vec();
    out.extend_from_slice(mnreward::checkpoint::fnv1a(tensors).to_string().as_bytes());
    out.extend_from_slice(&ron[end..]);
    out
}

fn tiny_scorer() -> MnScorer {
    let encoder = EncoderConfig {
        n_beams: 16,
        window: 4,
        lstm_hidden: 8,
        scan_features: 6,
        goal_features: 4,
        conv: vec![ConvLayer { channels: 2, kernel: 4, stride: 2 }],
        ..Default::default()
    };
    let cfg = MnConfig { encoder, n_shot: 3, temperature: None, seed: 2 };
    MnScorer::new(
        MatchingNetwork::seeded(&cfg).unwrap(),
        synthetic_dataset(2, 6, (4, 9), 16, 3),
        1,
        ScorerConfig { epochs: 1, queries_per_class: 1, ..ScorerConfig::default() },
    )
    .unwrap()
}

/// The fuzz target's body; `true` when the input restored.
fn run_one(dir: &Path, data: &[u8]) -> bool {
    let Some((flags, ron, tensors)) = split(data) else { return false };
    if flags & 2 != 0 {
        std::fs::write(dir.join(mapless::train::TRAINER_STATE), ron).unwrap();
        return mapless::train::TrainerState::load(dir).is_ok();
    }
    let ron = if flags & 1 == 0 { fix_checksum(ron, tensors) } else { ron.to_vec() };
    std::fs::write(dir.join(state::STATE_META), ron).unwrap();
    std::fs::write(dir.join(state::STATE_TENSORS), tensors).unwrap();
    let mut scorer = tiny_scorer();
    if scorer.restore_state(dir).is_err() {
        return false;
    }
    scorer.reset_env(0).unwrap();
    if let Ok(phi) = scorer.step(&[1.0; 16], &[2.0, 0.1]) {
        assert!(phi[0].is_finite() && (0.0..=1.0).contains(&phi[0]), "φ = {}", phi[0]);
    }
    let _ = scorer.update();
    true
}

fn files(sub: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz").join(sub).join("run_checkpoint");
    let mut v: Vec<PathBuf> =
        std::fs::read_dir(&dir).map(|rd| rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect()).unwrap_or_default();
    v.sort();
    v
}

#[test]
fn committed_run_checkpoint_corpus_and_regressions_never_panic() {
    let dir = std::env::temp_dir().join(format!("mapless-fuzz-corpus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (corpus, regressions) = (files("corpus"), files("regressions"));
    assert!(corpus.len() >= 3 && !regressions.is_empty(), "the committed corpus is missing");
    let mut restored = 0;
    for path in corpus.iter().chain(&regressions) {
        let data = std::fs::read(path).unwrap();
        match std::panic::catch_unwind(|| run_one(&dir, &data)) {
            Ok(true) => restored += 1,
            Ok(false) => {}
            Err(_) => panic!("{} panics", path.display()),
        }
    }
    // The seeds (real states) must restore: otherwise the replay checks nothing deep.
    for seed in ["scorer_state", "scorer_state_keep_checksum", "trainer_state"] {
        let data = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/run_checkpoint").join(seed)).unwrap();
        assert!(run_one(&dir, &data), "seed {seed} must restore");
    }
    assert!(restored >= 3);
    std::fs::remove_dir_all(&dir).ok();
}

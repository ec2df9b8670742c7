//! Replays the committed `fuzz/corpus/ppo_checkpoint` inputs (and the crashes the fuzzer found,
//! `fuzz/regressions/ppo_checkpoint`) through `PpoAgent::load`, so CI keeps checking them without
//! cargo-fuzz. The input format is the fuzz target's (`fuzz/src/lib.rs`):
//! `[flags][agent.ron][\n#WEIGHTS#\n][weights.safetensors]`; flags bit 0 clear = the checksum
//! in `agent.ron` is recomputed from the weights part.
//!
//! `cargo test --release -p ppo --test fuzz_corpus -- --ignored write_fuzz_seeds` (re)writes the
//! seed checkpoints into `fuzz/corpus/ppo_checkpoint/`.

use std::path::{Path, PathBuf};

use ppo::checkpoint::{fnv1a, META_FILE, WEIGHTS_FILE};
use ppo::{ActionSpace, PpoAgent, PpoConfig};

const SEP: &[u8] = b"\n#WEIGHTS#\n";

fn split(data: &[u8]) -> Option<(u8, &[u8], &[u8])> {
    let (&flags, rest) = data.split_first()?;
    match rest.windows(SEP.len()).position(|w| w == SEP) {
        Some(i) => Some((flags, &rest[..i], &rest[i + SEP.len()..])),
        None => Some((flags, rest, &[])),
    }
}

fn fix_checksum(ron: &[u8], weights: &[u8]) -> Vec<u8> {
    const KEY: &[u8] = b"weights_fnv1a:";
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
    out.extend_from_slice(fnv1a(weights).to_string().as_bytes());
    out.extend_from_slice(&ron[end..]);
    out
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ppo-fuzz-corpus-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// What the fuzz target does with one input; `Ok(true)` when the checkpoint loaded.
fn run_one(dir: &Path, data: &[u8]) -> bool {
    let Some((flags, ron, weights)) = split(data) else { return false };
    let ron = if flags & 1 == 0 { fix_checksum(ron, weights) } else { ron.to_vec() };
    std::fs::write(dir.join(META_FILE), ron).unwrap();
    std::fs::write(dir.join(WEIGHTS_FILE), weights).unwrap();
    let Ok(agent) = PpoAgent::load(dir) else { return false };
    let obs = vec![0.0f32; agent.dims().obs_dim];
    let action = agent.act_deterministic(&obs).expect("a loaded agent acts on a zero observation");
    assert_eq!(action.len(), agent.dims().act_dim);
    true
}

fn fuzz_dir(sub: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz").join(sub).join("ppo_checkpoint")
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

/// Seed checkpoints for the fuzzer: real `PpoAgent::save` output, small enough to mutate fast.
#[test]
#[ignore = "writes fuzz/corpus/ppo_checkpoint seeds; run by hand"]
fn write_fuzz_seeds() {
    let out = fuzz_dir("corpus");
    std::fs::create_dir_all(&out).unwrap();
    let agents = [
        ("plain", PpoAgent::new(3, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![4]).seed(1)).unwrap()),
        (
            "normalized",
            PpoAgent::new(2, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![3, 2]).normalize_obs(true).seed(2)).unwrap(),
        ),
    ];
    for (name, agent) in agents {
        let dir = tmpdir(name);
        agent.save(&dir).unwrap();
        let ron = std::fs::read(dir.join(META_FILE)).unwrap();
        let weights = std::fs::read(dir.join(WEIGHTS_FILE)).unwrap();
        for flags in [0u8, 1] {
            let data = [&[flags][..], &ron, SEP, &weights].concat();
            assert!(run_one(&tmpdir("check"), &data), "seed {name} must load");
            std::fs::write(out.join(format!("seed-{name}-{flags}")), &data).unwrap();
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

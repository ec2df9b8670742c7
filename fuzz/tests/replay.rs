//! Every committed fuzz input, corpus and crash regressions alike, through the very functions the
//! libFuzzer binaries call (`mapless_fuzz::*`), on stable: CI runs them on every submission, so
//! the targets cannot rot unseen and a fixed crash cannot come back. `cargo fuzz` (nightly, see
//! fuzz/README.md) is how new inputs are found.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

fn inputs(sub: &str, target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(sub).join(target);
    let Ok(entries) = std::fs::read_dir(&dir) else { return Vec::new() };
    let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect();
    files.sort();
    files
}

/// Runs `body` on each input of `target`; fails naming every input that panicked. The corpus
/// must exist and hold inputs (a missing corpus must fail the replay, not pass it empty).
fn replay(target: &str, body: fn(&[u8])) {
    let corpus = inputs("corpus", target);
    assert!(corpus.len() >= 10, "fuzz/corpus/{target} has {} inputs", corpus.len());
    let all: Vec<PathBuf> = corpus.into_iter().chain(inputs("regressions", target)).collect();
    let panicked: Vec<String> = all
        .iter()
        .filter(|path| {
            let data = std::fs::read(path).unwrap();
            catch_unwind(AssertUnwindSafe(|| body(&data))).is_err()
        })
        .map(|p| p.display().to_string())
        .collect();
    assert!(panicked.is_empty(), "{target}: {} of {} inputs panicked:\n{}", panicked.len(), all.len(), panicked.join("\n"));
}

#[test]
fn map_ron_inputs_never_panic() {
    replay("map_ron", mapless_fuzz::map_ron);
}

#[test]
fn map_server_inputs_never_panic() {
    replay("map_server", mapless_fuzz::map_server);
}

#[test]
fn ppo_checkpoint_inputs_never_panic() {
    replay("ppo_checkpoint", mapless_fuzz::ppo_checkpoint);
}

#[test]
fn mn_checkpoint_inputs_never_panic() {
    replay("mn_checkpoint", mapless_fuzz::mn_checkpoint);
}

#[test]
fn run_checkpoint_inputs_never_panic() {
    replay("run_checkpoint", mapless_fuzz::run_checkpoint);
}

/// The replay can fail: a target body that panics on an input is reported.
#[test]
fn a_panicking_body_fails_the_replay() {
    let result = catch_unwind(|| replay("map_ron", |data| assert!(data.len() > usize::MAX / 2, "every input panics")));
    assert!(result.is_err());
}

/// The real checkpoints among the seeds load, so the replay reaches the checks past parsing.
#[test]
fn the_checkpoint_seeds_load() {
    let seeds = |target: &str| {
        inputs("corpus", target).into_iter().filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("seed-")))
    };
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.path().join(name), bytes).unwrap();
    let mut loaded = 0;
    for path in seeds("ppo_checkpoint") {
        let data = std::fs::read(&path).unwrap();
        let (_, ron, weights) = mapless_fuzz::split_checkpoint_input(&data).unwrap();
        write(ppo::checkpoint::META_FILE, ron);
        write(ppo::checkpoint::WEIGHTS_FILE, weights);
        ppo::PpoAgent::load(dir.path()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        loaded += 1;
    }
    for path in seeds("mn_checkpoint") {
        let data = std::fs::read(&path).unwrap();
        let (_, ron, weights) = mapless_fuzz::split_checkpoint_input(&data).unwrap();
        let file = dir.path().join("mn.safetensors");
        write("mn.safetensors", weights);
        std::fs::write(mnreward::checkpoint::config_path(&file), ron).unwrap();
        mnreward::MatchingNetwork::load(&file).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        loaded += 1;
    }
    let trainer = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/run_checkpoint/trainer_state")).unwrap();
    let (_, ron, _) = mapless_fuzz::split_checkpoint_input(&trainer).unwrap();
    write(mapless::train::TRAINER_STATE, ron);
    mapless::train::TrainerState::load(dir.path()).unwrap();
    assert!(loaded >= 6, "{loaded} checkpoint seeds");
}

//! The bodies of the fuzz targets, shared by the `fuzz_targets/*` binaries.
//!
//! Each function takes the raw fuzzer input and must never panic (nor abort, nor hang) whatever
//! the bytes: bad input is an `Err` from the library. `tests/replay.rs` runs these same functions
//! over the committed corpora and crash regressions on stable, so CI checks every input on every
//! submission (see `fuzz/README.md`).

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use navsim::map_server::{self, MapTask, OccupancyImage};
use navsim::{Action, Env, EnvConfig, Map, Vec2};

/// Separates the RON part from the safetensors part in the checkpoint targets' inputs.
pub const WEIGHTS_SEPARATOR: &[u8] = b"\n#WEIGHTS#\n";

/// Splits a checkpoint input: `[flags byte][RON bytes][WEIGHTS_SEPARATOR][safetensors bytes]`.
/// No separator: everything after the flags is RON and the weights file is empty.
pub fn split_checkpoint_input(data: &[u8]) -> Option<(u8, &[u8], &[u8])> {
    let (&flags, rest) = data.split_first()?;
    match rest.windows(WEIGHTS_SEPARATOR.len()).position(|w| w == WEIGHTS_SEPARATOR) {
        Some(i) => Some((flags, &rest[..i], &rest[i + WEIGHTS_SEPARATOR.len()..])),
        None => Some((flags, rest, &[])),
    }
}

/// Replaces the number after `key` (e.g. `weights_fnv1a:`) in a checkpoint's RON with the
/// FNV-1a 64 checksum of `payload`, so that mutated tensors get past the checksum to the
/// safetensors and tensor checks. Returns `ron` unchanged when the field is absent.
pub fn fix_checksum(ron: &[u8], key: &[u8], payload: &[u8]) -> Vec<u8> {
    let Some(k) = ron.windows(key.len()).position(|w| w == key) else { return ron.to_vec() };
    let mut start = k + key.len();
    while start < ron.len() && ron[start].is_ascii_whitespace() {
        start += 1;
    }
    let mut end = start;
    while end < ron.len() && ron[end].is_ascii_digit() {
        end += 1;
    }
    let mut out = ron[..start].to_vec();
    out.extend_from_slice(ppo::checkpoint::fnv1a(payload).to_string().as_bytes());
    out.extend_from_slice(&ron[end..]);
    out
}

/// [`fix_checksum`] for a PPO `agent.ron`.
pub fn fix_ppo_checksum(ron: &[u8], weights: &[u8]) -> Vec<u8> {
    fix_checksum(ron, b"weights_fnv1a:", weights)
}

fn scratch_dir(target: &str) -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("mapless-fuzz-{target}-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("create the fuzz scratch dir");
        d
    })
}

/// `map_ron`: parse + validate; a map that validates must round-trip through `to_ron_string`
/// and must build an env that resets and steps without panicking.
pub fn map_ron(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(map) = Map::from_ron_str(text, "fuzz.ron") else { return };
    exercise_map(map);
}

/// What every validated map must survive: a `to_ron_string` round trip, an env, two resets and
/// a few steps each.
pub fn exercise_map(map: Map) {
    let again = map.to_ron_string();
    let back = Map::from_ron_str(&again, "fuzz-roundtrip.ron")
        .unwrap_or_else(|e| panic!("a validated map must re-parse after to_ron_string: {e}\n{again}"));
    assert_eq!(back.spec(), map.spec(), "round trip changed the spec");
    let config = EnvConfig::for_map(&map).with_max_steps(8);
    let Ok(mut env) = Env::new(Arc::new(map), config) else { return };
    for seed in 0..2u64 {
        if env.reset(Some(seed)).is_err() {
            return;
        }
        for k in 0..10 {
            let action = Action::new(0.8, if k % 2 == 0 { 0.5 } else { -0.5 });
            match env.step(action) {
                Ok(step) => {
                    assert!(step.observation.scan.iter().all(|r| r.is_finite()), "non-finite scan");
                    if step.outcome.is_done() {
                        break;
                    }
                }
                Err(_) => break,
            }
        }
    }
}

/// `ppo_checkpoint`: `agent.ron` + `weights.safetensors` → `PpoAgent::load`; flags bit 0 set
/// keeps the checksum as written (otherwise it is recomputed so mutations reach the tensors).
pub fn ppo_checkpoint(data: &[u8]) {
    let Some((flags, ron, weights)) = split_checkpoint_input(data) else { return };
    let dir = scratch_dir("ppo");
    let ron = if flags & 1 == 0 { fix_ppo_checksum(ron, weights) } else { ron.to_vec() };
    std::fs::write(dir.join(ppo::checkpoint::META_FILE), ron).expect("write agent.ron");
    std::fs::write(dir.join(ppo::checkpoint::WEIGHTS_FILE), weights).expect("write weights");
    let Ok(agent) = ppo::PpoAgent::load(dir) else { return };
    let obs = vec![0.0f32; agent.dims().obs_dim];
    let action = agent.act_deterministic(&obs).expect("a loaded agent acts on a zero observation");
    assert_eq!(action.len(), agent.dims().act_dim);
}

/// `mn_checkpoint`: `mn.ron` (config) + `mn.safetensors` → `MatchingNetwork::load`.
pub fn mn_checkpoint(data: &[u8]) {
    let Some((_flags, ron, weights)) = split_checkpoint_input(data) else { return };
    let dir = scratch_dir("mn");
    let path = dir.join("mn.safetensors");
    std::fs::write(mnreward::checkpoint::config_path(&path), ron).expect("write mn.ron");
    std::fs::write(&path, weights).expect("write mn.safetensors");
    let Ok(model) = mnreward::MatchingNetwork::load(&path) else { return };
    assert!(model.num_parameters() > 0);
    // A loaded model must embed a state: one online step on a zero scan.
    let c = model.config().encoder.clone();
    let scans = vec![1.0f32; c.n_beams];
    let extras = vec![1.0f32; c.n_extra];
    let mut online = mnreward::OnlineEncoder::new(1);
    let h = online.step(model.encoder(), &scans, &extras).expect("a loaded model embeds a valid state");
    assert_eq!(h.len(), c.lstm_hidden);
}

/// Separates the YAML part from the image part in the `map_server` target's inputs.
pub const IMAGE_SEPARATOR: &[u8] = b"\n#IMAGE#\n";
/// Separates the image part from the task part (the last occurrence counts).
pub const TASK_SEPARATOR: &[u8] = b"\n#TASK#\n";

/// Splits a `map_server` input: `[YAML][IMAGE_SEPARATOR][image bytes][TASK_SEPARATOR][task RON]`.
/// A missing separator leaves the parts after it empty.
pub fn split_map_server_input(data: &[u8]) -> (&[u8], &[u8], &[u8]) {
    let Some(i) = data.windows(IMAGE_SEPARATOR.len()).position(|w| w == IMAGE_SEPARATOR) else { return (data, &[], &[]) };
    let (yaml, rest) = (&data[..i], &data[i + IMAGE_SEPARATOR.len()..]);
    match rest.windows(TASK_SEPARATOR.len()).rposition(|w| w == TASK_SEPARATOR) {
        Some(j) => (yaml, &rest[..j], &rest[j + TASK_SEPARATOR.len()..]),
        None => (yaml, rest, &[]),
    }
}

/// `map_server`: the YAML parser, the PGM/PNG decoder and the task parser each on their part;
/// when all three succeed, the occupancy grid, `build_map`, and the validated map's env.
pub fn map_server(data: &[u8]) {
    let (yaml, image, task) = split_map_server_input(data);
    let yaml = std::str::from_utf8(yaml).ok().map(|t| map_server::parse_yaml(t, "fuzz.yaml"));
    let decoded = map_server::decode_image(image, "fuzz.pgm");
    if let Ok(img) = &decoded {
        assert!((1..=map_server::MAX_SIDE).contains(&img.width()) && (1..=map_server::MAX_SIDE).contains(&img.height()));
        let (x, r) = (img.width() - 1, img.height() - 1);
        for (x, r) in [(0, 0), (x, r)] {
            let s = img.shade(x, r);
            assert!((0.0..=1.0).contains(&s), "shade {s} out of [0, 1]");
            let _ = img.is_opaque(x, r);
        }
    }
    let task = std::str::from_utf8(task).ok().map(|t| MapTask::from_ron_str(t, "fuzz.task.ron"));
    let (Some(Ok(meta)), Ok(img)) = (yaml, decoded) else { return };
    let occupancy = OccupancyImage::from_image(&img, &meta);
    let (lo, hi) = occupancy.extent();
    for p in [lo, hi, Vec2::new(f32::NAN, 0.0), Vec2::new(f32::MAX, -f32::MAX), (lo + hi) * 0.5] {
        if let Some((x, y)) = occupancy.world_to_cell(p) {
            assert!(occupancy.get(x, y).is_some());
        }
    }
    let Some(Ok(task)) = task else { return };
    let Ok(map) = map_server::build_map(&occupancy, &task, "fuzz.yaml", "fuzz.task.ron") else { return };
    exercise_map(map);
}

/// The tiny matching-network scorer that `run_checkpoint` restores states onto (built once).
fn tiny_scorer() -> mnreward::MnScorer {
    use mnreward::*;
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
        MatchingNetwork::seeded(&cfg).expect("tiny MN"),
        synthetic_dataset(2, 6, (4, 9), 16, 3),
        1,
        ScorerConfig { epochs: 1, queries_per_class: 1, ..ScorerConfig::default() },
    )
    .expect("tiny scorer")
}

/// `run_checkpoint`: the loaders of a training run's checkpoint that the other targets do not
/// cover. Flags bit 1 clear: `state.ron` + `state.safetensors` → `MnScorer::restore_state` on a
/// tiny scorer (bit 0 set keeps the written checksum, otherwise it is recomputed); a restored
/// scorer must score a state and fine-tune once more. Bit 1 set: the RON part is a `trainer.ron`
/// → `TrainerState::load`.
pub fn run_checkpoint(data: &[u8]) {
    let Some((flags, ron, tensors)) = split_checkpoint_input(data) else { return };
    let dir = scratch_dir("run");
    if flags & 2 != 0 {
        std::fs::write(dir.join(mapless::train::TRAINER_STATE), ron).expect("write trainer.ron");
        let _ = mapless::train::TrainerState::load(dir);
        return;
    }
    let ron = if flags & 1 == 0 { fix_checksum(ron, b"tensors_fnv1a:", tensors) } else { ron.to_vec() };
    std::fs::write(dir.join(mnreward::state::STATE_META), ron).expect("write state.ron");
    std::fs::write(dir.join(mnreward::state::STATE_TENSORS), tensors).expect("write state.safetensors");
    let mut scorer = tiny_scorer();
    use mnreward::OnlinePotential;
    if scorer.restore_state(dir).is_err() {
        return;
    }
    scorer.reset_env(0).expect("reset");
    // Weights that pass every check can still overflow (they are finite but arbitrary once the
    // checksum is recomputed): that must be an error, not a NaN potential.
    let Ok(phi) = scorer.step(&[1.0; 16], &[2.0, 0.1]) else { return };
    assert!(phi[0].is_finite() && (0.0..=1.0).contains(&phi[0]), "φ = {}", phi[0]);
    let _ = scorer.update(); // may fail cleanly (e.g. an empty class), must not panic
}

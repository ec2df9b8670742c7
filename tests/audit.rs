//! Checks for issue 15: one per error its audit found (each would have caught it), and the
//! protocol's committed experiment configs.

use mapless::config::{RunSpec, TrainConfig};
use mapless::train::{action_rng, demonstrations_map};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shaping::RewardKind;

fn first_draws(mut rng: ChaCha8Rng) -> Vec<u64> {
    (0..16).map(|_| rng.next_u64()).collect()
}

/// PPO draws its initial weights from `ChaCha8Rng::seed_from_u64(seed)` (stream 0) and shuffles on
/// stream 1; the action noise of the same run must come from neither.
#[test]
fn action_noise_does_not_replay_the_weight_init_or_shuffle_stream() {
    for seed in [0u64, 1, 42] {
        let init = first_draws(ChaCha8Rng::seed_from_u64(seed));
        let mut shuffle = ChaCha8Rng::seed_from_u64(seed);
        shuffle.set_stream(1);
        let shuffle = first_draws(shuffle);
        let actions = first_draws(action_rng(seed));
        assert_ne!(actions, init, "seed {seed}: action noise replays the init stream");
        assert_ne!(actions, shuffle, "seed {seed}: action noise replays the shuffle stream");
        assert!(actions.iter().all(|a| !init.contains(a)), "seed {seed}: streams overlap");
    }
}

/// CAML's expert positives come from the configured map, and from the run's map by default.
#[test]
fn caml_demonstrations_come_from_the_configured_map() {
    let spec = RunSpec { map: "dynamic_map".into(), method: RewardKind::ErCaml, seed: 0, dir: "unused".into() };
    let mut settings = TrainConfig::default();
    assert_eq!(demonstrations_map(&spec, &settings), "dynamic_map");
    settings.caml.demonstrations_map = Some("t_map_1".into());
    assert_eq!(demonstrations_map(&spec, &settings), "t_map_1");
}

/// The experiments' networks are pre-trained on every Pre-MAP (the paper uses all 600 trajectories);
/// a cache made with another plan (say, holding a map out) is trained again, not reused.
#[test]
fn experiment_networks_see_every_pre_map_and_stale_caches_are_retrained() {
    use mapless::run::cache::{ensure_pretrained, PretrainPlan, PLAN_FILE};
    let data = mnreward::synthetic_dataset(3, 40, (10, 20), 90, 5);
    let dir = tempfile::tempdir().unwrap();
    let held_out = PretrainPlan { mn_iterations: 2, caml_iterations: 1, hold_out: Some("map2".into()), ..PretrainPlan::default() };
    let first = ensure_pretrained(dir.path(), &data, held_out).unwrap();
    assert!(first.mn_history.last().unwrap().val_accuracy.is_some(), "the held-out plan validates on map2");
    let all = PretrainPlan { mn_iterations: 2, caml_iterations: 1, ..PretrainPlan::default() };
    assert_eq!(all.hold_out, None, "the default plan holds nothing out");
    let second = ensure_pretrained(dir.path(), &data, all.clone()).unwrap();
    assert!(second.seconds > 0.0 && !second.mn_history.entries.is_empty(), "another plan's cache is trained again");
    assert!(second.mn_history.last().unwrap().val_accuracy.is_none(), "no map is held out");
    let saved = std::fs::read_to_string(dir.path().join(PLAN_FILE)).unwrap();
    assert!(saved.contains("hold_out: None"), "{saved}");
    let third = ensure_pretrained(dir.path(), &data, all).unwrap();
    assert_eq!(third.seconds, 0.0, "the same plan's cache is reused");
}

/// docs/RESULTS.md states the Pre-data set's seed; it must be the seed the collection uses.
#[test]
fn results_state_the_pre_data_seed_the_code_uses() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/RESULTS.md")).unwrap();
    let seed = planners::dataset::CollectConfig::default().seed;
    let stated = text.split("the Pre-data set uses seed ").nth(1).and_then(|t| t.split(|c: char| !c.is_ascii_digit()).next()).unwrap();
    assert_eq!(stated, seed.to_string(), "RESULTS.md says the Pre-data set uses seed {stated}, the code uses {seed}");
}

/// Every committed experiment config (the protocol's claims and ablations among them), and every
/// benchmark definition beside them, loads and validates, so a typo is found before a multi-hour
/// run, not after.
#[test]
fn every_committed_experiment_config_loads() {
    let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/experiments"));
    // Experiment configs in folders too (protocol_v4/); cost_to_go/ holds training plans of another schema.
    let mut dirs = vec![root.to_path_buf()];
    let mut n = 0;
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() && path.file_name().is_some_and(|f| f != "cost_to_go") {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "ron") {
                let text = std::fs::read_to_string(&path).unwrap();
                if text.contains("\n    generator_version:") {
                    // a study's benchmark definition (`mapless benchmark FILE`, e.g. mover/mover_v1_gen_*)
                    let origin = path.display().to_string();
                    let def = mapless::benchmark::BenchmarkDef::load(&origin).unwrap_or_else(|e| panic!("{origin}: {e}"));
                    def.validate(&origin).unwrap_or_else(|e| panic!("{origin}: {e}"));
                } else {
                    let config = mapless::config::ExperimentConfig::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                    assert!(!config.runs().is_empty(), "{}", path.display());
                }
                n += 1;
            }
        }
    }
    assert!(n >= 40, "found only {n} configs");
}

//! Scorer state save/restore: a restored scorer continues bit-identically to the one that saved,
//! and a damaged state is an error naming the file, never a panic.

use crate::common::*;
use mnreward::*;

fn phis(scorer: &mut dyn OnlinePotential, t: &Trajectory, nb: usize) -> Vec<u32> {
    scorer.reset_env(0).unwrap();
    (0..t.len).flat_map(|k| scorer.step(&t.scans[k * nb..(k + 1) * nb], &t.extras[2 * k..2 * k + 2]).unwrap()).map(f32::to_bits).collect()
}

fn mn_scorer(data: &Dataset) -> MnScorer {
    let model = MatchingNetwork::seeded(&small_pretrain(HistoryMode::Window).model).unwrap();
    MnScorer::new(model, data.clone(), 1, ScorerConfig { epochs: 2, queries_per_class: 2, seed: 9, ..ScorerConfig::default() }).unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mnreward-state-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn restored_mn_scorer_continues_bit_identically() {
    let data = small_data();
    let new_map = synthetic_dataset(1, 6, (8, 30), 24, 77).trajectories;
    let mut a = mn_scorer(&data);
    for t in &new_map[..4] {
        a.add_trajectory(t.clone()).unwrap();
    }
    a.update().unwrap();
    a.update().unwrap(); // Adam moments and step count are non-trivial now
    let dir = tmp("mn");
    a.save_state(&dir).unwrap();

    let mut b = mn_scorer(&data);
    assert_ne!(phis(&mut b, &new_map[5], 24), phis(&mut a, &new_map[5], 24), "the test must compare a changed network");
    b.restore_state(&dir).unwrap();
    assert_eq!(b.version(), a.version());
    assert_eq!(b.support(), a.support());
    assert_eq!(b.trajectories(), a.trajectories());
    // Same φ now, and after both learn the same new data (RNG, optimiser, L′ all restored).
    assert_eq!(phis(&mut b, &new_map[5], 24), phis(&mut a, &new_map[5], 24));
    for s in [&mut a, &mut b] {
        s.add_trajectory(new_map[4].clone()).unwrap();
        s.update().unwrap();
    }
    assert_eq!(b.support(), a.support());
    assert_eq!(phis(&mut b, &new_map[5], 24), phis(&mut a, &new_map[5], 24));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn restored_caml_scorer_continues_bit_identically() {
    let data = small_data();
    let new_map = synthetic_dataset(1, 6, (8, 30), 24, 78).trajectories;
    let cfg = CamlTrainConfig {
        model: CamlConfig { encoder: small_encoder(HistoryMode::Window), seed: 4 },
        adapt_steps: 3,
        seed: 5,
        ..CamlTrainConfig::default()
    };
    let build = || CamlScorer::new(Caml::seeded(&cfg.model).unwrap(), data.clone(), 1, cfg.clone()).unwrap();
    let mut a = build();
    for t in &new_map[..4] {
        a.add_trajectory(t.clone()).unwrap();
    }
    a.update().unwrap();
    let dir = tmp("caml");
    a.save_state(&dir).unwrap();
    let mut b = build();
    b.restore_state(&dir).unwrap();
    assert_eq!(b.version(), a.version());
    assert_eq!(phis(&mut b, &new_map[5], 24), phis(&mut a, &new_map[5], 24));
    for s in [&mut a, &mut b] {
        s.add_trajectory(new_map[4].clone()).unwrap();
        s.update().unwrap();
    }
    assert_eq!(phis(&mut b, &new_map[5], 24), phis(&mut a, &new_map[5], 24));
    // A CAML state is not an MN state.
    let err = mn_scorer(&data).restore_state(&dir).unwrap_err().to_string();
    assert!(err.contains("state.ron") && err.contains("kind"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn damaged_states_are_errors_naming_the_file() {
    let data = small_data();
    let mut a = mn_scorer(&data);
    a.add_trajectory(synthetic_dataset(1, 2, (8, 30), 24, 79).trajectories[0].clone()).unwrap();
    a.update().unwrap();
    let dir = tmp("damaged");
    a.save_state(&dir).unwrap();
    let tensors = std::fs::read(dir.join("state.safetensors")).unwrap();
    let meta = std::fs::read_to_string(dir.join("state.ron")).unwrap();

    // A flipped byte in the tensors: the checksum catches it.
    let mut flipped = tensors.clone();
    let i = flipped.len() - 10;
    flipped[i] ^= 0x40;
    std::fs::write(dir.join("state.safetensors"), &flipped).unwrap();
    let err = mn_scorer(&data).restore_state(&dir).unwrap_err().to_string();
    assert!(err.contains("state.safetensors") && err.contains("checksum"), "{err}");
    // Truncated tensors.
    std::fs::write(dir.join("state.safetensors"), &tensors[..tensors.len() / 2]).unwrap();
    assert!(mn_scorer(&data).restore_state(&dir).unwrap_err().to_string().contains("state.safetensors"));
    std::fs::write(dir.join("state.safetensors"), &tensors).unwrap();
    // Malformed RON, and a support window outside the trajectories.
    std::fs::write(dir.join("state.ron"), &meta[..meta.len() / 2]).unwrap();
    assert!(mn_scorer(&data).restore_state(&dir).unwrap_err().to_string().contains("state.ron"));
    let bad = meta.replacen("support: [\n        (", "support: [\n        (100000, 0), (", 1);
    assert_ne!(bad, meta);
    std::fs::write(dir.join("state.ron"), bad).unwrap();
    let err = mn_scorer(&data).restore_state(&dir).unwrap_err().to_string();
    assert!(err.contains("support"), "{err}");
    // Built with a different Pre-data set.
    std::fs::write(dir.join("state.ron"), &meta).unwrap();
    let other = MnScorer::new(
        MatchingNetwork::seeded(&small_pretrain(HistoryMode::Window).model).unwrap(),
        synthetic_dataset(3, 10, (8, 30), 24, 5),
        1,
        ScorerConfig::default(),
    )
    .unwrap();
    let mut other = other;
    assert!(other.restore_state(&dir).unwrap_err().to_string().contains("n_pre"));
    // Intact: restores.
    mn_scorer(&data).restore_state(&dir).unwrap();
    std::fs::remove_dir_all(&dir).ok();
}

mod corrupted {
    //! Property pass over corrupted copies of a real scorer state: restoring is an `Err` or a
    //! usable scorer, never a panic (the long search is the `scorer_state` fuzz target).
    use super::*;
    use proptest::prelude::*;
    use std::sync::OnceLock;

    fn tiny() -> (MnConfig, Dataset) {
        let encoder = EncoderConfig {
            n_beams: 16,
            window: 4,
            lstm_hidden: 8,
            scan_features: 6,
            goal_features: 4,
            conv: vec![ConvLayer { channels: 2, kernel: 4, stride: 2 }],
            ..Default::default()
        };
        (MnConfig { encoder, n_shot: 3, temperature: None, seed: 2 }, synthetic_dataset(2, 6, (4, 9), 16, 3))
    }

    fn scorer() -> MnScorer {
        let (cfg, data) = tiny();
        MnScorer::new(
            MatchingNetwork::seeded(&cfg).unwrap(),
            data,
            1,
            ScorerConfig { epochs: 1, queries_per_class: 1, ..ScorerConfig::default() },
        )
        .unwrap()
    }

    /// (state.ron, state.safetensors) of a scorer that has fine-tuned on two new trajectories.
    fn reference() -> &'static (Vec<u8>, Vec<u8>) {
        static R: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
        R.get_or_init(|| {
            let mut s = scorer();
            for t in synthetic_dataset(1, 2, (4, 9), 16, 9).trajectories {
                s.add_trajectory(t).unwrap();
            }
            s.update().unwrap();
            let dir = tmp("prop-reference");
            s.save_state(&dir).unwrap();
            let r = (std::fs::read(dir.join("state.ron")).unwrap(), std::fs::read(dir.join("state.safetensors")).unwrap());
            std::fs::remove_dir_all(&dir).ok();
            r
        })
    }

    fn restore(meta: &[u8], tensors: &[u8], case: &str) -> bool {
        let dir = tmp(case);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("state.ron"), meta).unwrap();
        std::fs::write(dir.join("state.safetensors"), tensors).unwrap();
        let mut s = scorer();
        let ok = match s.restore_state(&dir) {
            Ok(()) => {
                // Usable: φ of a state, and one more fine-tuning step.
                let t = &synthetic_dataset(1, 2, (4, 9), 16, 10).trajectories[0];
                s.reset_env(0).unwrap();
                let phi = s.step(&t.scans[..16], &t.extras[..2]).unwrap();
                assert!(phi[0] > 0.0 && phi[0] < 1.0);
                s.add_trajectory(t.clone()).unwrap();
                s.update().unwrap();
                true
            }
            Err(e) => {
                assert!(e.to_string().contains("state."), "error does not name the file: {e}");
                false
            }
        };
        std::fs::remove_dir_all(&dir).ok();
        ok
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn flipped_ron_bytes_never_panic(flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4)) {
            let (meta, tensors) = reference();
            let mut m = meta.clone();
            for (i, b) in flips {
                let k = i.index(m.len());
                m[k] = b;
            }
            restore(&m, tensors, "prop-ron");
        }

        #[test]
        fn corrupted_tensors_are_rejected(cut in any::<prop::sample::Index>(), flip in any::<prop::sample::Index>(), truncate in any::<bool>()) {
            let (meta, tensors) = reference();
            let t = if truncate { tensors[..cut.index(tensors.len())].to_vec() } else {
                let mut t = tensors.clone();
                let k = flip.index(t.len());
                t[k] ^= 0x5a;
                t
            };
            // The checksum in state.ron covers every byte of the tensors file.
            prop_assert!(!restore(meta, &t, "prop-tensors"));
        }
    }

    /// Writes the reference state as a seed of the `run_checkpoint` fuzz target
    /// (`[flags][state.ron]\n#WEIGHTS#\n[state.safetensors]`) into `fuzz/corpus/run_checkpoint`, or into
    /// `MAPLESS_FUZZ_SEEDS=DIR` when set: `cargo test --release -p mnreward --test state -- --ignored write_fuzz_seed`.
    #[test]
    #[ignore = "writes the scorer_state fuzz seed; run by hand"]
    fn write_fuzz_seed_when_asked() {
        let dir = std::env::var_os("MAPLESS_FUZZ_SEEDS")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/run_checkpoint"));
        let (meta, tensors) = reference();
        std::fs::create_dir_all(&dir).unwrap();
        // Flags 0: the replay recomputes the tensors' checksum; 1: it keeps the one in the RON.
        for (flags, name) in [(0u8, "scorer_state"), (1, "scorer_state_keep_checksum")] {
            let mut seed = vec![flags];
            seed.extend_from_slice(meta);
            seed.extend_from_slice(b"\n#WEIGHTS#\n");
            seed.extend_from_slice(tensors);
            std::fs::write(std::path::Path::new(&dir).join(name), seed).unwrap();
        }
    }

    #[test]
    fn the_untouched_state_restores() {
        let (meta, tensors) = reference();
        assert!(restore(meta, tensors, "prop-untouched"));
    }
}

/// The checksum is FNV-1a 64 (the `fnv` crate), pinned: changing it would orphan every saved state.
#[test]
fn the_checksum_is_fnv1a_64() {
    assert_eq!(mnreward::checkpoint::fnv1a(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(mnreward::checkpoint::fnv1a(b"hello"), 0xa430_d846_80aa_bd0b);
}

/// Found by the `run_checkpoint` fuzz target: a state whose weights are finite but huge (checksum
/// recomputed) restored, then φ was NaN. φ is now checked: an error, not a NaN potential.
#[test]
fn overflowing_weights_give_an_error_not_a_nan_potential() {
    let data = small_data();
    let a = mn_scorer(&data);
    let dir = tmp("overflow");
    a.save_state(&dir).unwrap();
    let tpath = dir.join("state.safetensors");
    let mut tensors = candle_core::safetensors::load(&tpath, &candle_core::Device::Cpu).unwrap();
    for (name, t) in tensors.iter_mut() {
        if name.starts_with("model.") {
            *t = (&*t * 1e30).unwrap();
        }
    }
    candle_core::safetensors::save(&tensors, &tpath).unwrap();
    let bytes = std::fs::read(&tpath).unwrap();
    let fnv = mnreward::checkpoint::fnv1a(&bytes);
    let meta = std::fs::read_to_string(dir.join("state.ron")).unwrap();
    let start = meta.find("tensors_fnv1a:").unwrap() + "tensors_fnv1a:".len();
    let end = start + meta[start..].find(|c: char| c != ' ' && !c.is_ascii_digit()).unwrap();
    std::fs::write(dir.join("state.ron"), format!("{} {fnv}{}", &meta[..start], &meta[end..])).unwrap();
    let mut b = mn_scorer(&data);
    b.restore_state(&dir).unwrap();
    let t = &data.trajectories[0];
    let err = b.step(&t.scans[..24], &t.extras[..2]).unwrap_err().to_string();
    assert!(err.contains("non-finite") && err.contains("φ"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

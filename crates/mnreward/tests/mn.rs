use crate::common::*;
use mnreward::*;

#[test]
fn mn_learns_separable_task_and_is_deterministic() {
    let data = small_data();
    let cfg = small_pretrain(HistoryMode::Window);
    let (model, hist) = pretrain(&data, &cfg, |_| {}).unwrap();
    let first = hist.entries.first().unwrap();
    let last = hist.last().unwrap();
    eprintln!("{}", hist.to_csv());
    assert_eq!(hist.entries.len(), 4);
    assert!(last.val_accuracy.unwrap() > 0.9, "held-out map accuracy {:?}", last.val_accuracy);
    assert!(last.loss < first.loss, "loss did not decrease: {} → {}", first.loss, last.loss);
    // same seed → same numbers
    let (model2, hist2) = pretrain(&data, &cfg, |_| {}).unwrap();
    assert_eq!(hist.entries.iter().map(|e| e.loss).collect::<Vec<_>>(), hist2.entries.iter().map(|e| e.loss).collect::<Vec<_>>());
    for ((n, a), (_, b)) in model.params().iter().zip(model2.params()) {
        assert_eq!(a.flatten_all().unwrap().to_vec1::<f32>().unwrap(), b.flatten_all().unwrap().to_vec1::<f32>().unwrap(), "{n}");
    }
}

#[test]
fn mn_learns_in_episode_mode() {
    let data = small_data();
    let mut cfg = small_pretrain(HistoryMode::Episode);
    cfg.iterations = 30;
    let (_m, hist) = pretrain(&data, &cfg, |_| {}).unwrap();
    assert!(hist.last().unwrap().val_accuracy.unwrap() > 0.9, "{}", hist.to_csv());
}

#[test]
fn phi_bounds_and_finite_gradients() {
    let data = small_data();
    let mcfg = small_pretrain(HistoryMode::Window).model;
    let model = MatchingNetwork::seeded(&mcfg).unwrap();
    let (pos, neg) = data.class_indices(|_| true);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let ep = sample_episode(&data.trajectories, &pos, &neg, 5, 3, &mut rng).unwrap();
    let phi = model.phi(&data.trajectories, &ep.queries, &ep.support, &ep.support_success).unwrap();
    let lo = 1.0 / (1.0 + std::f32::consts::E.powi(2));
    for p in &phi {
        assert!(*p > 0.0 && *p < 1.0);
        assert!(*p >= lo - 1e-4 && *p <= 1.0 - lo + 1e-4, "φ = {p} outside the no-temperature bound");
    }
    // temperature widens the range but stays in (0,1)
    let mut tcfg = mcfg.clone();
    tcfg.temperature = Some(20.0);
    let tm = MatchingNetwork::seeded(&tcfg).unwrap();
    for p in tm.phi(&data.trajectories, &ep.queries, &ep.support, &ep.support_success).unwrap() {
        assert!(p > 0.0 && p < 1.0);
    }
    // gradients finite and non-zero for every parameter
    let (loss, _) = episodes_loss(&model, &data.trajectories, &[ep]).unwrap();
    let grads = loss.backward().unwrap();
    for (name, t) in model.params() {
        let g = grads.get(t).unwrap_or_else(|| panic!("no gradient for {name}"));
        let v = g.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert!(v.iter().all(|x| x.is_finite()), "{name}");
        assert!(v.iter().any(|x| *x != 0.0), "zero gradient for {name}");
    }
}

fn check_online_equals_full(history: HistoryMode) {
    let mut mcfg = small_pretrain(history).model;
    mcfg.temperature = Some(3.0);
    check_online(mcfg, small_data(), 3);
}

fn check_online(mcfg: MnConfig, data: Dataset, num_envs: usize) {
    let model = MatchingNetwork::seeded(&mcfg).unwrap();
    let mut sc = MnScorer::new(model, data.clone(), num_envs, ScorerConfig { epochs: 1, ..Default::default() }).unwrap();
    let nb = mcfg.encoder.n_beams;
    // env i plays trajectory i, restarting at different times
    let trajs: Vec<&Trajectory> = (0..num_envs).map(|i| &data.trajectories[i * 7]).collect();
    let mut t_env = vec![0usize; num_envs];
    let mut max_err = 0f32;
    for step in 0..40 {
        if step == 25 {
            // weights change mid-episode: states must be rebuilt
            for k in 0..4 {
                sc.add_trajectory(data.trajectories[k + 30].clone()).unwrap();
            }
            let v = sc.version();
            sc.update().unwrap();
            assert!(sc.version() > v);
        }
        for i in 0..num_envs {
            if t_env[i] >= trajs[i].len || (step == 13 && i == 1) {
                sc.reset_env(i).unwrap();
                t_env[i] = 0;
            }
        }
        let scans: Vec<f32> = (0..num_envs).flat_map(|i| trajs[i].scans[t_env[i] * nb..(t_env[i] + 1) * nb].to_vec()).collect();
        let extras: Vec<f32> = (0..num_envs).flat_map(|i| trajs[i].extras[t_env[i] * 2..(t_env[i] + 1) * 2].to_vec()).collect();
        let phi = sc.step(&scans, &extras).unwrap();
        for i in 0..num_envs {
            let mut all = sc.trajectories().to_vec();
            all.push(trajs[i].clone());
            let q = Sample { traj: all.len() - 1, t: t_env[i] };
            let (s, l) = sc.support();
            let full = sc.model().phi(&all, &[q], s, l).unwrap()[0];
            max_err = max_err.max((full - phi[i]).abs());
            assert!(phi[i] > 0.0 && phi[i] < 1.0);
        }
        for t in t_env.iter_mut() {
            *t += 1;
        }
    }
    assert!(max_err < 1e-5, "online φ differs from full recomputation by {max_err}");
}

#[test]
fn online_scorer_equals_full_recomputation_window() {
    check_online_equals_full(HistoryMode::Window);
}

#[test]
fn online_scorer_equals_full_recomputation_default_architecture() {
    // the real model: 90 beams, 25-step window, LSTM 128, 2-way 20-shot support
    let data = synthetic_dataset(2, 12, (10, 40), 90, 21);
    check_online(MnConfig::default(), data, 2);
}

#[test]
fn online_scorer_equals_full_recomputation_episode() {
    check_online_equals_full(HistoryMode::Episode);
}

#[test]
fn support_policy_prefers_new_map_positives_and_fine_tune_learns() {
    let data = small_data();
    let pre = Dataset::new(data.trajectories.iter().filter(|t| t.map != "map2").cloned().collect());
    let new: Vec<Trajectory> = data.trajectories.iter().filter(|t| t.map == "map2").cloned().collect();
    let mcfg = small_pretrain(HistoryMode::Window).model;
    let mut sc =
        MnScorer::new(MatchingNetwork::seeded(&mcfg).unwrap(), pre.clone(), 1, ScorerConfig { lr: 3e-3, ..Default::default() }).unwrap();
    assert_eq!(sc.fine_tune(1).unwrap(), None, "no new-map data yet");
    for t in new.iter().take(12) {
        sc.add_trajectory(t.clone()).unwrap();
    }
    sc.refresh_support().unwrap();
    let n_pre = sc.n_pre();
    let (s, l) = sc.support();
    let new_pos = s.iter().zip(l).filter(|(s, &l)| l && s.traj >= n_pre).count();
    assert_eq!(new_pos, 5, "all 5 positive slots should come from the 6 new-map successes");
    assert_eq!(l.iter().filter(|&&b| !b).count(), 5);
    let l1 = sc.fine_tune(1).unwrap().unwrap();
    let mut last = l1;
    for _ in 0..6 {
        last = sc.fine_tune(1).unwrap().unwrap();
    }
    assert!(last < l1, "fine-tuning loss did not decrease: {l1} → {last}");
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let data = small_data();
    let mcfg = small_pretrain(HistoryMode::Window).model;
    let model = MatchingNetwork::seeded(&mcfg).unwrap();
    let mut sc = MnScorer::new(model, data.clone(), 2, ScorerConfig::default()).unwrap();
    // wrong scan width
    let e = sc.step(&[1.0; 2 * 23], &[1.0; 4]).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }), "{e}");
    // NaN input
    let mut scans = vec![1.0; 48];
    scans[30] = f32::NAN;
    assert!(matches!(sc.step(&scans, &[1.0; 4]).unwrap_err(), Error::NonFinite { index: 30, .. }));
    assert!(matches!(sc.reset_env(5).unwrap_err(), Error::Invalid(_)));
    // ragged trajectory
    let mut t = data.trajectories[0].clone();
    t.scans.pop();
    assert!(matches!(sc.add_trajectory(t).unwrap_err(), Error::Shape { .. }));
    // empty support class
    let only_pos = Dataset::new(data.trajectories.iter().filter(|t| t.success).cloned().collect());
    let m2 = MatchingNetwork::seeded(&mcfg).unwrap();
    assert!(matches!(MnScorer::new(m2, only_pos.clone(), 1, ScorerConfig::default()).err().unwrap(), Error::EmptyClass(_)));
    let m3 = MatchingNetwork::seeded(&mcfg).unwrap();
    let e = m3.phi(&data.trajectories, &[Sample { traj: 0, t: 0 }], &[Sample { traj: 0, t: 1 }], &[true]).unwrap_err();
    assert!(matches!(e, Error::EmptyClass(_)));
    // too few trajectories for an episode, bad config
    let mut pc = small_pretrain(HistoryMode::Window);
    pc.model.n_shot = 40;
    assert!(matches!(pretrain(&data, &pc, |_| {}).err().unwrap(), Error::EmptyClass(_)));
    let mut pc = small_pretrain(HistoryMode::Window);
    pc.model.encoder.conv[0].kernel = 100;
    assert!(matches!(pretrain(&data, &pc, |_| {}).err().unwrap(), Error::Config { .. }));
    let mut pc = small_pretrain(HistoryMode::Window);
    pc.val_map = Some("nowhere".into());
    assert!(pretrain(&data, &pc, |_| {}).is_err());
}

#[test]
fn batched_encoding_equals_one_at_a_time() {
    let data = small_data();
    for mode in [HistoryMode::Window, HistoryMode::Episode] {
        let m = MatchingNetwork::seeded(&small_pretrain(mode).model).unwrap();
        // several samples per trajectory, different lengths, unsorted
        let samples: Vec<Sample> = [(3, 5), (0, 0), (7, 20), (3, 1), (12, 7), (7, 2), (30, 9)]
            .iter()
            .map(|&(traj, t)| Sample { traj, t: t.min(data.trajectories[traj].len - 1) })
            .collect();
        let batch = m.embed(&data.trajectories, &samples).unwrap().to_vec2::<f32>().unwrap();
        for (i, s) in samples.iter().enumerate() {
            let one = m.embed(&data.trajectories, &[*s]).unwrap().to_vec2::<f32>().unwrap();
            for (a, b) in batch[i].iter().zip(&one[0]) {
                assert!((a - b).abs() < 1e-5, "{mode:?} sample {i}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn mn_uses_the_sequence_when_single_states_are_uninformative() {
    // windows that end at step 0 hold one state and are ambiguous by construction, so the ceiling is below 1
    let data = temporal_data(3, 16, 24, 8);
    let mut cfg = small_pretrain(HistoryMode::Window);
    cfg.iterations = 100;
    cfg.log_every = 50;
    cfg.val_episodes = 16;
    let (_m, hist) = pretrain(&data, &cfg, |_| {}).unwrap();
    let acc = hist.last().unwrap().val_accuracy.unwrap();
    eprintln!("{}", hist.to_csv());
    // chance is 0.5 and single states carry nothing; the small model reaches ≈ 0.8 in 100 steps
    assert!(acc > 0.75, "held-out accuracy on the temporal task {acc}\n{}", hist.to_csv());
}

/// `History::to_csv` is one header and one row per entry, an empty cell for a missing value.
#[test]
fn history_csv_has_a_header_and_empty_cells_for_missing_values() {
    let entry = |iteration, val| LogEntry {
        iteration,
        loss: 0.5,
        accuracy: 0.75,
        val_loss: val,
        val_accuracy: val,
        grad_norm: 1.0,
        elapsed_s: 0.25,
    };
    let csv = History { entries: vec![entry(1, None), entry(2, Some(0.5))] }.to_csv();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines,
        ["iteration,loss,accuracy,val_loss,val_accuracy,grad_norm,elapsed_s", "1,0.5,0.75,,,1.0,0.25", "2,0.5,0.75,0.5,0.5,1.0,0.25"]
    );
}

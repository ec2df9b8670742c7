use crate::common::*;
use mnreward::*;

fn caml_cfg() -> CamlTrainConfig {
    CamlTrainConfig {
        model: CamlConfig { encoder: small_encoder(HistoryMode::Window), seed: 2 },
        iterations: 30,
        meta_batch: 4,
        k_shot: 5,
        support_negatives: 5,
        inner_steps: 2,
        inner_lr: 0.05,
        meta_lr: 3e-3,
        adapt_steps: 10,
        log_every: 10,
        val_map: Some("map2".into()),
        val_tasks: 6,
        grad_clip: Some(5.0),
        seed: 4,
        candle_autograd: false,
    }
}

#[test]
fn caml_meta_trains_and_adapts_on_new_map() {
    let data = small_data();
    let cfg = caml_cfg();
    let (meta, hist) = meta_train(&data, &cfg, |_| {}).unwrap();
    eprintln!("{}", hist.to_csv());
    let last = hist.last().unwrap();
    assert!(last.val_accuracy.unwrap() > 0.85, "{}", hist.to_csv());

    // deployment: pre-data = maps 0–1, new map = map2, adapt with its positives
    let pre = Dataset::new(data.trajectories.iter().filter(|t| t.map != "map2").cloned().collect());
    let new: Vec<Trajectory> = data.trajectories.iter().filter(|t| t.map == "map2").cloned().collect();
    let mut sc = CamlScorer::new(meta, pre, 2, cfg.clone()).unwrap();
    for t in new.iter().take(10) {
        sc.add_trajectory(t.clone()).unwrap();
    }
    let test: Vec<Trajectory> = new[10..].to_vec();
    let samples: Vec<Sample> =
        test.iter().enumerate().flat_map(|(i, t)| (0..t.len).step_by(3).map(move |s| Sample { traj: i, t: s })).collect();
    let bce = |p: &[f32]| -> f32 {
        samples.iter().zip(p).map(|(s, &p)| if test[s.traj].success { -p.max(1e-7).ln() } else { -(1.0 - p).max(1e-7).ln() }).sum::<f32>()
            / p.len() as f32
    };
    let before = bce(&sc.adapted().predict(&test, &samples).unwrap());
    sc.update().unwrap();
    assert_eq!(sc.version(), 1);
    // accuracy of the adapted classifier on the rest of the new map (a window every 3 steps)
    let p = sc.adapted().predict(&test, &samples).unwrap();
    let after = bce(&p);
    assert!(after < before, "adaptation did not reduce the new-map loss: {before} → {after}");
    let acc = samples.iter().zip(&p).filter(|(s, p)| (**p > 0.5) == test[s.traj].success).count() as f32 / p.len() as f32;
    assert!(acc > 0.85, "adapted CAML accuracy on new map {acc}");
    // online φ through the shared trait
    let pot: &mut dyn OnlinePotential = &mut sc;
    let t = &test[0];
    let phi = pot.step(&[&t.scans[..24], &t.scans[..24]].concat(), &[&t.extras[..2], &t.extras[..2]].concat()).unwrap();
    assert!(phi.iter().all(|p| *p > 0.0 && *p < 1.0));
}

#[test]
fn checkpoints_round_trip_and_report_errors() {
    let dir = std::env::temp_dir().join(format!("mnreward_ckpt_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = small_data();
    let mut cfg = small_pretrain(HistoryMode::Episode).model;
    cfg.temperature = Some(2.0);
    let m = MatchingNetwork::seeded(&cfg).unwrap();
    let path = dir.join("mn.safetensors");
    m.save(&path).unwrap();
    assert!(path.with_extension("ron").exists());
    let m2 = MatchingNetwork::load(&path).unwrap();
    assert_eq!(m2.config(), m.config());
    let q = [Sample { traj: 0, t: 3 }, Sample { traj: 5, t: 7 }];
    let s = [Sample { traj: 1, t: 2 }, Sample { traj: 2, t: 4 }, Sample { traj: 3, t: 1 }, Sample { traj: 4, t: 0 }];
    let l = [true, false, true, false];
    assert_eq!(m.phi(&data.trajectories, &q, &s, &l).unwrap(), m2.phi(&data.trajectories, &q, &s, &l).unwrap());

    // config/shape mismatch: weights of another architecture under this config
    let mut other = cfg.clone();
    other.encoder.lstm_hidden = 16;
    let p2 = dir.join("other.safetensors");
    MatchingNetwork::seeded(&other).unwrap().save(&p2).unwrap();
    std::fs::copy(path.with_extension("ron"), p2.with_extension("ron")).unwrap();
    let e = MatchingNetwork::load(&p2).err().unwrap().to_string();
    assert!(e.contains("other.safetensors") && e.contains("encoder.") && e.contains("shape"), "{e}");
    // unknown config field
    let ron_s = std::fs::read_to_string(path.with_extension("ron")).unwrap().replacen("n_shot", "n_shots", 1);
    let p3 = dir.join("bad.safetensors");
    std::fs::copy(&path, &p3).unwrap();
    std::fs::write(p3.with_extension("ron"), ron_s).unwrap();
    let e = MatchingNetwork::load(&p3).err().unwrap().to_string();
    assert!(e.contains("bad.ron") && e.contains("n_shots"), "{e}");
    // corrupt weights
    let p4 = dir.join("corrupt.safetensors");
    std::fs::write(&p4, b"\x10\x00\x00\x00\x00\x00\x00\x00{not json").unwrap();
    std::fs::copy(path.with_extension("ron"), p4.with_extension("ron")).unwrap();
    let e = MatchingNetwork::load(&p4).err().unwrap();
    assert!(matches!(e, Error::Checkpoint { .. }) && e.to_string().contains("corrupt.safetensors"), "{e}");
    // missing file
    assert!(matches!(MatchingNetwork::load(dir.join("none.safetensors")).err().unwrap(), Error::Io { .. }));
    // no temp files left behind
    assert!(std::fs::read_dir(&dir).unwrap().all(|f| !f.unwrap().file_name().to_string_lossy().contains(".tmp")));

    // CAML round trip
    let c = Caml::seeded(&CamlConfig { encoder: small_encoder(HistoryMode::Window), seed: 9 }).unwrap();
    let cp = dir.join("caml.safetensors");
    c.save(&cp).unwrap();
    let c2 = Caml::load(&cp).unwrap();
    assert_eq!(c.predict(&data.trajectories, &q).unwrap(), c2.predict(&data.trajectories, &q).unwrap());
    // loading an MN checkpoint as CAML fails with a clear error
    assert!(Caml::load(&path).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn config_ron_roundtrip_with_defaults() {
    let c: PretrainConfig = ron::from_str("(iterations: 5, model: (n_shot: 3, encoder: (history: Episode)))").unwrap();
    assert_eq!(c.iterations, 5);
    assert_eq!(c.model.n_shot, 3);
    assert_eq!(c.model.encoder.history, HistoryMode::Episode);
    assert_eq!(c.model.encoder.lstm_hidden, 128);
    assert!(ron::from_str::<PretrainConfig>("(iteration: 5)").is_err());
    let s = ron::to_string(&CamlTrainConfig::default()).unwrap();
    assert_eq!(ron::from_str::<CamlTrainConfig>(&s).unwrap(), CamlTrainConfig::default());
}

#[test]
fn scorers_are_send_and_object_safe() {
    fn assert_send<T: Send>() {}
    assert_send::<MnScorer>();
    assert_send::<CamlScorer>();
    assert_send::<MatchingNetwork>();
    let data = small_data();
    let m = MatchingNetwork::seeded(&small_pretrain(HistoryMode::Window).model).unwrap();
    let pre = data.filter_maps(|m| m != "map2");
    assert_eq!(pre.maps(), vec!["map0".to_string(), "map1".to_string()]);
    let boxed: Box<dyn OnlinePotential + Send> = Box::new(MnScorer::new(m, pre, 1, ScorerConfig::default()).unwrap());
    assert_eq!(boxed.num_envs(), 1);
}

//! costtogo: fitting, scoring, checkpoints and bad input.

use costtogo::{config_path, fit, CostToGo, CostToGoConfig, CostToGoNet, Error, FitConfig, Sample};

fn config() -> CostToGoConfig {
    CostToGoConfig { n_beams: 8, hidden: vec![16, 16], ..CostToGoConfig::default() }
}

/// A wall in front (short middle beams) makes the way 1.5–2.5× the straight line.
fn toy_samples(n: usize) -> Vec<Sample> {
    (0..n)
        .map(|i| {
            let blocked = i % 3 == 0;
            let front = if blocked { 0.5 + (i % 5) as f32 * 0.2 } else { 10.0 };
            let scan = vec![10.0, 9.0, 8.0, front, front, 8.0, 9.0, 10.0];
            let d = 1.0 + (i % 11) as f32 * 0.4;
            let detour = if blocked { 1.5 + front } else { 1.0 };
            Sample { scan, goal_distance: d, goal_bearing: (i % 13) as f32 * 0.1 - 0.6, geodesic: detour * d }
        })
        .collect()
}

fn fit_config(epochs: usize) -> FitConfig {
    FitConfig { epochs, batch_size: 64, learning_rate: 3e-3, ..FitConfig::default() }
}

#[test]
fn training_lowers_the_validation_loss_and_learns_the_detour() {
    let samples = toy_samples(600);
    let (net, logs) = fit(&config(), &fit_config(40), &samples).unwrap();
    assert_eq!(logs.len(), 40);
    let (first, last) = (logs[0].validation_loss, logs.last().unwrap().validation_loss);
    assert!(last < 0.1 * first, "validation loss {first} → {last}");
    let scorer = CostToGo::from_net(&net).unwrap();
    // Front 0.9 m: the detour is 1.5 + 0.9.
    let blocked = scorer.distance(&[10.0, 9.0, 8.0, 0.9, 0.9, 8.0, 9.0, 10.0], 2.0, 0.0).unwrap();
    let clear = scorer.distance(&[10.0, 9.0, 8.0, 10.0, 10.0, 8.0, 9.0, 10.0], 2.0, 0.0).unwrap();
    assert!((blocked / 2.0 - 2.4).abs() < 0.3, "blocked detour {}", blocked / 2.0);
    assert!(clear / 2.0 < 1.2, "clear detour {}", clear / 2.0);
}

#[test]
fn the_same_seed_gives_the_same_network_and_another_seed_another() {
    let samples = toy_samples(200);
    let a = fit(&config(), &fit_config(3), &samples).unwrap();
    let b = fit(&config(), &fit_config(3), &samples).unwrap();
    let c = fit(&config(), &FitConfig { seed: 1, ..fit_config(3) }, &samples).unwrap();
    assert_eq!(a.1, b.1);
    assert_ne!(a.1, c.1);
}

#[test]
fn the_plain_scorer_agrees_with_the_candle_forward_pass() {
    let samples = toy_samples(50);
    let (net, _) = fit(&config(), &fit_config(2), &samples).unwrap();
    let scorer = CostToGo::from_net(&net).unwrap();
    let cfg = config();
    for s in &samples {
        let mut features = vec![0.0; cfg.input_len()];
        costtogo::write_features(&cfg, &s.scan, s.goal_distance, s.goal_bearing, &mut features).unwrap();
        let x = candle_core::Tensor::from_vec(features.clone(), (1, cfg.input_len()), &candle_core::Device::Cpu).unwrap();
        let candle: f32 = net.forward(&x).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap()[0];
        let plain = scorer.log_detour(&features).unwrap();
        assert!((candle - plain).abs() < 1e-5, "{candle} vs {plain}");
        assert!(plain >= 0.0);
    }
}

#[test]
fn the_distance_is_never_below_the_straight_line_and_zero_at_the_goal() {
    let (net, _) = fit(&config(), &fit_config(2), &toy_samples(100)).unwrap();
    let scorer = CostToGo::from_net(&net).unwrap();
    for d in [0.0f32, 1e-4, 0.3, 2.0, 7.5] {
        let got = scorer.distance(&[3.0; 8], d, 1.0).unwrap();
        assert!(got >= d, "{got} < {d}");
        if d < costtogo::MIN_DISTANCE {
            assert_eq!(got, d);
        }
    }
}

#[test]
fn a_checkpoint_loads_and_saves_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let (net, _) = fit(&config(), &fit_config(2), &toy_samples(100)).unwrap();
    let first = dir.path().join("ctg.safetensors");
    net.save(&first).unwrap();
    let again = dir.path().join("again.safetensors");
    CostToGoNet::load(&first).unwrap().save(&again).unwrap();
    assert_eq!(std::fs::read(&first).unwrap(), std::fs::read(&again).unwrap());
    assert_eq!(std::fs::read(config_path(&first)).unwrap(), std::fs::read(config_path(&again)).unwrap());
    let (a, b) = (CostToGo::from_net(&net).unwrap(), CostToGo::load(&first).unwrap());
    let scan = [4.0, 3.0, 2.0, 1.0, 1.0, 2.0, 3.0, 4.0];
    assert_eq!(a.distance(&scan, 2.5, 0.3).unwrap(), b.distance(&scan, 2.5, 0.3).unwrap());
}

/// The message of a failed load, which must name `what`.
fn load_error(weights: &std::path::Path, what: &str) -> String {
    let err = match CostToGoNet::load(weights) {
        Ok(_) => panic!("a bad checkpoint loaded ({what})"),
        Err(e) => e,
    };
    let msg = err.to_string();
    assert!(msg.contains(what), "`{msg}` does not name `{what}`");
    msg
}

#[test]
fn bad_checkpoints_are_clear_errors_naming_the_file_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let (net, _) = fit(&config(), &fit_config(1), &toy_samples(50)).unwrap();
    let good = dir.path().join("good.safetensors");
    net.save(&good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let ron = std::fs::read_to_string(config_path(&good)).unwrap();
    let copy = |name: &str, weights: &[u8], config: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, weights).unwrap();
        std::fs::write(config_path(&p), config).unwrap();
        p
    };
    // Missing files.
    assert!(matches!(CostToGoNet::load(&dir.path().join("none.safetensors")), Err(Error::Io { .. })));
    // A truncated weights file.
    let msg = load_error(&copy("truncated.safetensors", &bytes[..bytes.len() / 3], &ron), "truncated.safetensors");
    assert!(msg.contains("safetensors") || msg.contains("holds"), "{msg}");
    // A config that does not parse, and one out of range.
    load_error(&copy("garbled.safetensors", &bytes, "(n_beams: \"eight\")"), "garbled.ron");
    load_error(&copy("zero.safetensors", &bytes, &ron.replace("range_max: 10.0", "range_max: 0.0")), "range_max");
    // An absurd size: refused before allocating.
    load_error(&copy("huge.safetensors", &bytes, &ron.replace("n_beams: 8", "n_beams: 4000")), "parameters");
    // A config whose layers the tensors do not match.
    load_error(&copy("shape.safetensors", &bytes, &ron.replace("16,\n        16", "16,\n        15")), "shape");
    // A NaN weight.
    let mut tensors: Vec<(String, candle_core::Tensor)> = safetensors::SafeTensors::deserialize(&bytes)
        .unwrap()
        .tensors()
        .into_iter()
        .map(|(n, v)| {
            let values: Vec<f32> = v.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
            (n, candle_core::Tensor::from_vec(values, v.shape(), &candle_core::Device::Cpu).unwrap())
        })
        .collect();
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    let (name, t) = tensors[0].clone();
    let mut values = t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    values[3] = f32::NAN;
    tensors[0].1 = candle_core::Tensor::from_vec(values, t.shape(), &candle_core::Device::Cpu).unwrap();
    let nan = safetensors::serialize(tensors.iter().map(|(n, t)| (n.as_str(), t)), None).unwrap();
    load_error(&copy("nan.safetensors", &nan, &ron), &name);
    // A missing tensor.
    let fewer = safetensors::serialize(tensors[1..].iter().map(|(n, t)| (n.as_str(), t)), None).unwrap();
    load_error(&copy("missing.safetensors", &fewer, &ron), "missing");
}

#[test]
fn bad_samples_and_configs_are_errors_not_panics() {
    let mut samples = toy_samples(20);
    samples[7].scan[2] = f32::NAN;
    assert!(matches!(fit(&config(), &fit_config(1), &samples), Err(Error::NonFinite { index: 7, .. })));
    let mut samples = toy_samples(20);
    samples[4].scan.pop();
    assert!(matches!(fit(&config(), &fit_config(1), &samples), Err(Error::Shape { .. })));
    assert!(matches!(fit(&config(), &fit_config(1), &[]), Err(Error::Shape { .. })));
    let bad = CostToGoConfig { hidden: vec![], ..config() };
    assert!(matches!(fit(&bad, &fit_config(1), &toy_samples(20)), Err(Error::Config { field: "hidden", .. })));
    assert!(matches!(
        fit(&config(), &FitConfig { learning_rate: f64::NAN, ..fit_config(1) }, &toy_samples(20)),
        Err(Error::Config { field: "learning_rate", .. })
    ));
    let (net, _) = fit(&config(), &fit_config(1), &toy_samples(20)).unwrap();
    let scorer = CostToGo::from_net(&net).unwrap();
    assert!(matches!(scorer.distance(&[1.0; 7], 1.0, 0.0), Err(Error::Shape { .. })));
    assert!(matches!(scorer.distance(&[1.0; 8], f32::NAN, 0.0), Err(Error::NonFinite { .. })));
}

#[test]
fn the_goal_aligned_beams_follow_the_goal_and_mark_the_blind_sector() {
    // 9 beams over 270°: beam 4 looks straight ahead; directions are 40° apart about the goal.
    let config = CostToGoConfig { n_beams: 9, goal_aligned: true, ..CostToGoConfig::default() };
    let mut scan = vec![10.0; 9];
    scan[4] = 1.0;
    let mut out = vec![0.0; config.input_len()];
    assert_eq!(out.len(), 9 + 3 + 9);
    costtogo::write_features(&config, &scan, 3.0, 0.0, &mut out).unwrap();
    let aligned = &out[12..];
    assert_eq!(aligned[4], 0.1, "the direction of the goal reads the beam ahead: {aligned:?}");
    // Directions ±160° lie beyond the 135° (+ half a beam) the laser sees.
    assert_eq!(aligned.iter().filter(|&&v| v == -1.0).count(), 2, "only the directions behind are unseen: {aligned:?}");
    assert_eq!((aligned[0], aligned[8]), (-1.0, -1.0));
    // The goal 40° to the left: the beam ahead is now one direction to the goal's right.
    costtogo::write_features(&config, &scan, 3.0, 40f32.to_radians(), &mut out).unwrap();
    assert_eq!(out[12 + 3], 0.1, "{:?}", &out[12..]);
    let plain = CostToGoConfig { goal_aligned: false, ..config };
    assert_eq!(plain.input_len(), 12);
}

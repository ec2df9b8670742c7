#![allow(dead_code)]
use mnreward::*;

/// A small encoder for fast tests.
pub fn small_encoder(history: HistoryMode) -> EncoderConfig {
    EncoderConfig {
        n_beams: 24,
        n_extra: 2,
        window: 6,
        history,
        conv: vec![ConvLayer { channels: 4, kernel: 5, stride: 2 }],
        scan_features: 16,
        goal_features: 8,
        lstm_hidden: 32,
        ..Default::default()
    }
}

pub fn small_pretrain(history: HistoryMode) -> PretrainConfig {
    PretrainConfig {
        model: MnConfig { encoder: small_encoder(history), n_shot: 5, temperature: None, seed: 3 },
        iterations: 40,
        lr: 3e-3,
        episodes_per_batch: 4,
        queries_per_class: 4,
        pool_per_class: 10,
        log_every: 10,
        val_map: Some("map2".into()),
        val_episodes: 8,
        grad_clip: Some(5.0),
        seed: 11,
        candle_autograd: false,
    }
}

pub fn small_data() -> Dataset {
    synthetic_dataset(3, 16, (8, 30), 24, 5)
}

/// A task where single states carry no label information: both classes draw scans and goal distances from the
/// same distributions, but successes approach the goal (distance shrinks step by step) and failures recede.
/// Only the sequence (Δd over the window) separates them.
pub fn temporal_data(n_maps: usize, per_class: usize, nb: usize, seed: u64) -> Dataset {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = vec![];
    for m in 0..n_maps {
        for k in 0..2 * per_class {
            let success = k % 2 == 0;
            let len = rng.random_range(10..30);
            let mut d: f32 = rng.random_range(2.0..8.0);
            let (mut scans, mut extras) = (vec![], vec![]);
            let profile: Vec<f32> = (0..nb).map(|_| rng.random_range(1.0..10.0f32)).collect();
            for _ in 0..len {
                for p in &profile {
                    scans.push(p + rng.random_range(-0.05..0.05f32));
                }
                extras.push(d);
                extras.push(rng.random_range(-3.0..3.0f32));
                let step: f32 = rng.random_range(0.3..0.6);
                d = (d + if success { -step } else { step }).clamp(0.2, 10.0);
            }
            out.push(Trajectory { scans, extras, len, success, map: format!("map{m}") });
        }
    }
    Dataset::new(out)
}

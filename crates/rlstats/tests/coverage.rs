//! Does a nominal 95 % bootstrap CI of the mean cover the true mean about 95 % of the time?

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rlstats::{stratified_bootstrap_ci, Aggregate};

const TRUE_MEAN: f64 = 3.0;
const TRUE_SD: f64 = 2.0;
const EXPERIMENTS: usize = 400;
const RUNS: usize = 20;

/// One N(TRUE_MEAN, TRUE_SD²) draw by Box–Muller (one of the pair is enough here).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    // 1 − u is in (0, 1], so the logarithm is finite.
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random();
    TRUE_MEAN + TRUE_SD * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

#[test]
fn bootstrap_ci_of_the_mean_covers_the_true_mean_about_95_percent_of_the_time() {
    let mut rng = ChaCha8Rng::seed_from_u64(2021);
    let covered = (0..EXPERIMENTS)
        .filter(|&experiment| {
            let runs: Vec<f64> = (0..RUNS).map(|_| normal(&mut rng)).collect();
            let ci = stratified_bootstrap_ci(&[runs], Aggregate::Mean.statistic(), 1000, 0.95, experiment as u64).unwrap();
            ci.contains(TRUE_MEAN)
        })
        .count();
    let coverage = covered as f64 / EXPERIMENTS as f64;
    // The percentile bootstrap undercovers a little at n = 20 (z instead of t, and a 1/n variance): about 0.93.
    // The binomial sd of the estimate at 400 experiments is ~0.013.
    assert!((0.90..=0.98).contains(&coverage), "coverage {coverage}");
}

#[test]
fn sample_draws_have_the_intended_moments() {
    // Guards the generator itself, so a coverage failure means the bootstrap.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let draws: Vec<f64> = (0..100_000).map(|_| normal(&mut rng)).collect();
    let mean = rlstats::mean(&draws).unwrap();
    let variance = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (draws.len() - 1) as f64;
    // Standard errors: 0.0063 for the mean, ~0.018 for the variance.
    assert!((mean - TRUE_MEAN).abs() < 0.03, "mean {mean}");
    assert!((variance - TRUE_SD * TRUE_SD).abs() < 0.1, "variance {variance}");
}

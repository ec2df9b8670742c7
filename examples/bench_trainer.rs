//! Throughput of the whole training loop on `t_map_1` — simulation, policy, potential, PPO
//! updates and potential fine-tuning — for ER, ER+MNR and ER+CAML in the same run, and where the
//! time goes. The potentials run on mnreward's kernels, and again on candle autograd (the
//! reference path, `candle_autograd: true`) for the ratio.
//!
//! ```text
//! cargo run --release --example bench_trainer [-- --iterations 300 --repeats 3]
//! ```
//!
//! Each configuration runs `--iterations` iterations without stopping at 100 % (so the episode
//! mix is the same as in a long run), `--repeats` times; the median is printed. "2 cores" runs two
//! independent seeds at once, as an experiment sweep does. The MN and CAML are the pre-trained ones
//! from `results/pretrain/` when present, otherwise untrained networks of the same architecture
//! (the cost per step is the same); CAML is adapted once on Pre-data positives before the run.

use std::time::Instant;

use clap::Parser;
use mapless::config::{RunSpec, TrainConfig};
use mapless::train::{train_run, BoxedPotential, Timings};
use mnreward::{synthetic_dataset, Caml, CamlConfig, CamlScorer, Dataset, MatchingNetwork, MnConfig, MnScorer, OnlinePotential};
use shaping::RewardKind;

/// Throughput of the whole training loop on `t_map_1`, for ER and ER+MNR, and where the time goes.
#[derive(Parser)]
struct Args {
    /// Iterations per run (the run does not stop at 100 % success).
    #[arg(long, value_name = "N", default_value_t = 300)]
    iterations: usize,
    /// Runs per configuration; the median is printed.
    #[arg(long, value_name = "N", default_value_t = 3)]
    repeats: usize,
}

fn potential(method: RewardKind, settings: &TrainConfig, data: &Dataset, seed: u64, candle: bool) -> BoxedPotential {
    if method == RewardKind::ErCaml {
        let meta = Caml::load(&settings.caml.checkpoint).unwrap_or_else(|_| Caml::seeded(&CamlConfig::default()).unwrap());
        let cfg = mnreward::CamlTrainConfig { seed, candle_autograd: candle, ..settings.caml.adapt.clone() };
        let mut scorer = CamlScorer::new(meta, data.clone(), settings.episodes_per_update, cfg).unwrap();
        scorer.update().unwrap();
        return Box::new(scorer);
    }
    let model = MatchingNetwork::load(&settings.mn.checkpoint).unwrap_or_else(|_| MatchingNetwork::seeded(&MnConfig::default()).unwrap());
    let cfg = mnreward::ScorerConfig { seed, candle_autograd: candle, ..settings.mn.scorer.clone() };
    Box::new(MnScorer::new(model, data.clone(), settings.episodes_per_update, cfg).unwrap())
}

struct Measured {
    steps: u64,
    seconds: f64,
    timings: Timings,
}

fn one_run(method: RewardKind, candle: bool, settings: &TrainConfig, data: &Dataset, seed: u64) -> Measured {
    let spec = RunSpec { map: "t_map_1".into(), method, seed, dir: std::env::temp_dir().join("mapless-bench") };
    let p = method.needs_potential().then(|| potential(method, settings, data, seed, candle));
    let t0 = Instant::now();
    let run = train_run(&spec, settings, p, &mut |_| {}).unwrap();
    Measured { steps: run.env_steps, seconds: t0.elapsed().as_secs_f64(), timings: run.timings }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    mapless::init_runtime();
    let Args { iterations, repeats } = Args::parse();
    let data =
        mapless::run::cache::load_mn_data("data/pre_dataset".as_ref()).unwrap_or_else(|_| synthetic_dataset(5, 60, (20, 120), 90, 0));
    println!(
        "t_map_1, {iterations} iterations per run, median of {repeats}; RAYON_NUM_THREADS={:?}",
        std::env::var("RAYON_NUM_THREADS").ok()
    );
    println!(
        "{:<8} {:<7} {:>5} {:>6} {:>12} | {:>5} {:>6} {:>6} {:>6} {:>6} {:>6}",
        "method", "path", "envs", "cores", "steps/s", "sim", "policy", "phi", "books", "ppo", "ft"
    );
    let configs = [
        (RewardKind::Er, false),
        (RewardKind::ErMnr, false),
        (RewardKind::ErMnr, true),
        (RewardKind::ErCaml, false),
        (RewardKind::ErCaml, true),
    ];
    for (method, candle) in configs {
        // candle, the reference, only at the paper's set-up (1 env per update)
        let env_counts: &[usize] = if candle { &[1] } else { &[1, 8] };
        for &envs in env_counts {
            let settings =
                TrainConfig { max_iterations: iterations, stop_when_solved: false, episodes_per_update: envs, ..TrainConfig::default() };
            for cores in [1usize, 2] {
                let mut rates = Vec::new();
                let mut split = Timings::default();
                for r in 0..repeats {
                    let runs: Vec<Measured> = if cores == 1 {
                        vec![one_run(method, candle, &settings, &data, r as u64)]
                    } else {
                        let t0 = Instant::now();
                        let both: Vec<Measured> = std::thread::scope(|s| {
                            let hs: Vec<_> = (0..2)
                                .map(|k| {
                                    let (settings, data) = (&settings, &data);
                                    s.spawn(move || one_run(method, candle, settings, data, (10 * r + k) as u64))
                                })
                                .collect();
                            hs.into_iter().map(|h| h.join().unwrap()).collect()
                        });
                        let wall = t0.elapsed().as_secs_f64();
                        vec![Measured { steps: both.iter().map(|m| m.steps).sum(), seconds: wall, timings: both[0].timings }]
                    };
                    let m = &runs[0];
                    rates.push(m.steps as f64 / m.seconds);
                    split = m.timings;
                }
                let total = split.sim + split.policy + split.potential + split.bookkeeping + split.ppo_update + split.potential_update;
                let pct = |x: f64| 100.0 * x / total.max(1e-12);
                println!(
                    "{:<8} {:<7} {:>5} {:>6} {:>12.0} | {:>4.0}% {:>5.0}% {:>5.0}% {:>5.0}% {:>5.0}% {:>5.0}%",
                    method.label(),
                    if !method.needs_potential() {
                        "-"
                    } else if candle {
                        "candle"
                    } else {
                        "kernels"
                    },
                    envs,
                    cores,
                    median(rates),
                    pct(split.sim),
                    pct(split.policy),
                    pct(split.potential),
                    pct(split.bookkeeping),
                    pct(split.ppo_update),
                    pct(split.potential_update)
                );
            }
        }
    }
}

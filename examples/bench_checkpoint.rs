//! What checkpointing costs: an ER+MNR run on `t_map_1` with and without a checkpoint every
//! `--every` iterations (runs alternate, median of `--repeats`), the size of one checkpoint, and
//! how long resuming from it takes.
//!
//! ```text
//! cargo run --release --example bench_checkpoint [-- --iterations 300 --every 50 --repeats 3]
//! ```
//!
//! Uses the pre-trained MN in `results/pretrain/` and the Pre-data set in `data/` when present
//! (an untrained network of the same size and a synthetic pool otherwise: the cost is the same).

use std::time::Instant;

use clap::Parser;
use mapless::config::{RunSpec, TrainConfig};
use mapless::train::{train_run_checkpointed, BoxedPotential, Checkpoints};
use mnreward::{synthetic_dataset, Dataset, MatchingNetwork, MnConfig, MnScorer};
use shaping::RewardKind;

/// What checkpointing costs: an ER+MNR run on `t_map_1` with and without checkpoints, one
/// checkpoint's size, and how long resuming from it takes.
#[derive(Parser)]
struct Args {
    /// Iterations per run.
    #[arg(long, value_name = "N", default_value_t = 300)]
    iterations: usize,
    /// Checkpoint every N iterations.
    #[arg(long, value_name = "N", default_value_t = 50)]
    every: usize,
    /// Runs with and without checkpoints (alternating); the median is printed.
    #[arg(long, value_name = "N", default_value_t = 3)]
    repeats: usize,
}

fn potential(settings: &TrainConfig, data: &Dataset, seed: u64) -> BoxedPotential {
    let model = MatchingNetwork::load(&settings.mn.checkpoint).unwrap_or_else(|_| MatchingNetwork::seeded(&MnConfig::default()).unwrap());
    let mut cfg = settings.mn.scorer.clone();
    cfg.seed = seed;
    Box::new(MnScorer::new(model, data.clone(), settings.episodes_per_update, cfg).unwrap())
}

fn dir_size(path: &std::path::Path) -> u64 {
    std::fs::read_dir(path).map_or(0, |it| {
        it.flatten().map(|e| if e.path().is_dir() { dir_size(&e.path()) } else { e.metadata().map_or(0, |m| m.len()) }).sum()
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    mapless::init_runtime();
    let Args { iterations, every, repeats } = Args::parse();
    let data =
        mapless::run::cache::load_mn_data("data/pre_dataset".as_ref()).unwrap_or_else(|_| synthetic_dataset(5, 60, (20, 120), 90, 0));
    let settings = TrainConfig { max_iterations: iterations, stop_when_solved: false, ..TrainConfig::default() };
    let root = std::env::temp_dir().join(format!("mapless-bench-checkpoint-{}", std::process::id()));
    let spec = RunSpec { map: "t_map_1".into(), method: RewardKind::ErMnr, seed: 0, dir: root.clone() };
    println!("ER+MNR on t_map_1, {iterations} iterations, seed 0, checkpoint every {every}; median of {repeats}");

    let (mut plain, mut with) = (Vec::new(), Vec::new());
    let (mut saves, mut per_save) = (0usize, Vec::new());
    for _ in 0..repeats {
        for checkpointing in [false, true] {
            let _ = std::fs::remove_dir_all(&root);
            let c = Checkpoints { dir: root.join("checkpoint"), every: if checkpointing { every } else { 0 }, resume: false };
            let t0 = Instant::now();
            let run = train_run_checkpointed(&spec, &settings, Some(potential(&settings, &data, 0)), &mut |_| {}, Some(&c)).unwrap();
            let wall = t0.elapsed().as_secs_f64();
            if checkpointing {
                with.push(wall);
                saves = (iterations - 1) / every;
                per_save.push(run.timings.checkpoint / saves.max(1) as f64);
            } else {
                plain.push(wall);
            }
        }
    }
    let c = Checkpoints { dir: root.join("checkpoint"), every, resume: true };
    let latest = c.latest().unwrap().expect("a checkpoint");
    let size = dir_size(&latest);
    // Resume cost: everything before the first new iteration (build + restore), with a budget
    // that ends right at the checkpoint.
    let at = c.latest_iteration().unwrap().unwrap();
    let resume_settings = TrainConfig { max_iterations: at, ..settings.clone() };
    let t0 = Instant::now();
    train_run_checkpointed(&spec, &resume_settings, Some(potential(&settings, &data, 0)), &mut |_| {}, Some(&c)).unwrap();
    let resume = t0.elapsed().as_secs_f64();
    let (p, w) = (median(plain), median(with));
    println!("  without checkpoints: {p:.2} s");
    println!("  with {saves} checkpoints: {w:.2} s  (ratio {:.3})", w / p);
    println!(
        "  one checkpoint: {:.1} ms to write, {:.2} MB at iteration {at} ({})",
        1e3 * median(per_save),
        size as f64 / 1e6,
        latest.display()
    );
    println!("  resuming from it (build the MN scorer + restore): {:.2} s", resume);
    let _ = std::fs::remove_dir_all(&root);
}

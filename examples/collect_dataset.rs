//! Collects the Pre-data set (5 Pre-MAPs × 60 positive + 60 negative trajectories) into
//! `data/pre_dataset.{ron,safetensors}` and prints the expert's success rates and the
//! collection wall time.
//!
//! ```text
//! cargo run --release --example collect_dataset [-- [--out PREFIX] [--seed N] [--eval-tasks N]]
//! ```

use std::time::Instant;

use planners::dataset::{self, CollectConfig, PreDataset};
use rayon::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut out = "data/pre_dataset".to_string();
    let mut config = CollectConfig::default();
    let mut eval_tasks = 500usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--out" => out = value()?,
            "--seed" => config.seed = value()?.parse()?,
            "--eval-tasks" => eval_tasks = value()?.parse()?,
            other => return Err(format!("unknown argument `{other}` (try --out PREFIX, --seed N, --eval-tasks N)").into()),
        }
    }

    // Collection, timed on one thread (the target: ≤ 10 s on one core) and on all threads; the
    // two results must be identical.
    let single = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let t0 = Instant::now();
    let one = single.install(|| dataset::collect(&config, &|_| {}))?;
    let t_one = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let mut data = dataset::collect(&config, &|c| {
        println!("  {}: {} positives, {} negatives", c.map, c.positives, c.negatives);
    })?;
    let t_all = t0.elapsed().as_secs_f64();
    assert_eq!(one, data, "collection must not depend on the number of threads");
    let (manifest_path, tensors_path) = data.save(&out)?;
    let back = PreDataset::load(&out)?;
    assert_eq!(back, data, "the saved data set must load back unchanged");

    let n = data.trajectories.len();
    let steps: usize = data.trajectories.iter().map(|t| t.steps()).sum();
    println!(
        "\nPre-data set: {n} trajectories ({} positive, {} negative), {steps} steps, {} beams",
        data.positives(),
        data.negatives(),
        data.manifest.beams
    );
    println!(
        "  wrote {} and {} ({:.1} MB)",
        manifest_path.display(),
        tensors_path.display(),
        std::fs::metadata(&tensors_path)?.len() as f64 / 1e6
    );
    println!(
        "  collection wall time: {t_one:.2} s on 1 thread, {t_all:.2} s on the global pool ({} thread(s))",
        rayon::current_num_threads()
    );
    println!(
        "\n  {:<10} {:>4} {:>4} {:>7} {:>8} {:>7} {:>8} {:>6} {:>8}",
        "map", "pos", "neg", "expert", "exp.fail", "random", "rnd.succ", "kept", "skipped"
    );
    for c in &data.manifest.maps {
        println!(
            "  {:<10} {:>4} {:>4} {:>7} {:>8} {:>7} {:>8} {:>6} {:>8}",
            c.map,
            c.positives,
            c.negatives,
            c.expert_runs,
            c.expert_failures,
            c.random_runs,
            c.random_successes,
            c.random_successes_kept,
            c.infeasible_tasks_skipped
        );
    }
    let total = |f: fn(&dataset::MapCounts) -> usize| data.manifest.maps.iter().map(f).sum::<usize>();
    println!(
        "  expert failures (recorded as negatives while negatives were missing): {} of {} expert runs; random successes: {} ({} kept as positives); infeasible tasks skipped: {}",
        total(|c| c.expert_failures),
        total(|c| c.expert_runs),
        total(|c| c.random_successes),
        total(|c| c.random_successes_kept),
        total(|c| c.infeasible_tasks_skipped)
    );

    // Expert success rates: independent tasks (a different seed from the collection's).
    println!("\nExpert (A* + DWA) success rate:");
    let eval_seed = config.seed ^ 0xE7A1;
    let t0 = Instant::now();
    let evals = navsim::builtin::PRE_MAPS
        .par_iter()
        .map(|m| dataset::evaluate_expert(m, eval_tasks, eval_seed, &config))
        .collect::<Result<Vec<_>, _>>()?;
    for e in &evals {
        println!(
            "  {:<12} {:>6.2} %  ({} of {} run; {} collided, {} timed out, {} infeasible skipped; mean {:.1} steps)",
            e.map,
            100.0 * e.success_rate(),
            e.arrived,
            e.arrived + e.collided + e.timed_out,
            e.collided,
            e.timed_out,
            e.infeasible,
            e.mean_steps
        );
    }
    let as_written = dataset::evaluate_expert("dynamic_map", 1, eval_seed, &config)?;
    let phases = dataset::evaluate_expert("dynamic_map", 100, eval_seed, &config)?;
    let mut blind = config.clone();
    blind.expert.predict_movers = false;
    let phases_blind = dataset::evaluate_expert("dynamic_map", 100, eval_seed, &blind)?;
    println!(
        "  dynamic_map  fixed task, reset seed 0: {}",
        if as_written.arrived == 1 {
            "arrived"
        } else if as_written.collided == 1 {
            "collided"
        } else {
            "timed out"
        }
    );
    for (label, e) in [("predicting the mover", &phases), ("laser only, mover as static points", &phases_blind)] {
        println!(
            "  dynamic_map  {:>6.2} % over 100 random obstacle phases, {label} ({} collided, {} timed out; mean {:.1} steps)",
            100.0 * e.success_rate(),
            e.collided,
            e.timed_out,
            e.mean_steps
        );
    }
    println!("  (evaluation took {:.1} s)", t0.elapsed().as_secs_f64());
    Ok(())
}

//! The power analysis behind the seed counts of `docs/PROTOCOL.md`: the spread of ln(iterations to
//! solve) in an earlier sweep's per-run table, and the runs per method needed to detect a speed-up.
//! It also prints that sweep's one-sided Mann–Whitney tests of ER+MNR against ER and ER+CAML.
//!
//! ```text
//! cargo run --release --example protocol_power [-- docs/results/static_maps/tables/runs.csv --ratio 1.5]
//! ```

use std::path::PathBuf;

use clap::Parser;
use mapless::report::stats::{fewer_iterations, pooled_log_sigma, read_runs_csv, select, TimeUnit};
use shaping::RewardKind;

/// Power analysis from an earlier sweep's `runs.csv`.
#[derive(Parser)]
struct Args {
    /// Per-run table written by `static_maps` (columns map, method, seed, max_success_rate, iterations).
    #[arg(default_value = "docs/results/static_maps/tables/runs.csv")]
    runs: PathBuf,
    /// The speed-up (ratio of iterations) to detect.
    #[arg(long, default_value_t = 1.5)]
    ratio: f64,
    /// Power.
    #[arg(long, default_value_t = 0.8)]
    power: f64,
    /// Significance level (two-sided in the formula, so conservative for one-sided tests).
    #[arg(long, default_value_t = 0.05)]
    alpha: f64,
}

fn main() -> mapless::Result<()> {
    let args = Args::parse();
    let runs = read_runs_csv(&args.runs, TimeUnit::Iterations)?;
    let mut maps: Vec<String> = runs.iter().map(|r| r.map.clone()).collect();
    maps.dedup();
    println!("{}: {} runs", args.runs.display(), runs.len());
    println!("| map | method | runs | solved | mean ln(iterations) | sd ln(iterations) |");
    println!("|---|---|---|---|---|---|");
    for map in &maps {
        for method in [RewardKind::Er, RewardKind::Mnr, RewardKind::ErCaml, RewardKind::ErMnr] {
            let group = select(&runs, map, method);
            let logs: Vec<f64> = group.iter().filter(|r| r.solved).map(|r| r.time_to_solve.ln()).collect();
            if group.is_empty() {
                continue;
            }
            let mean = logs.iter().sum::<f64>() / logs.len().max(1) as f64;
            let sd = if logs.len() > 1 {
                format!("{:.3}", (logs.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (logs.len() - 1) as f64).sqrt())
            } else {
                "/".into()
            };
            let mean = if logs.is_empty() { "/".into() } else { format!("{mean:.3}") };
            println!("| {map} | {} | {} | {} | {mean} | {sd} |", method.label(), group.len(), logs.len());
        }
    }
    let Some((sigma, dof)) = pooled_log_sigma(&runs) else {
        println!("no group has two solved runs: no spread to plan with");
        return Ok(());
    };
    let err = |e: rlstats::Error| mapless::Error::Config { file: args.runs.display().to_string(), message: e.to_string() };
    let n = rlstats::runs_per_group(args.ratio, sigma, args.alpha, args.power).map_err(err)?;
    println!(
        "\npooled sd of ln(iterations to solve): {sigma:.3} ({dof} degrees of freedom); to detect a {}x difference at power {} and alpha {} (two-sided): {n} runs per method",
        args.ratio, args.power, args.alpha
    );
    println!("\none-sided Mann–Whitney on the time to solve (unsolved runs at the iterations they ran):");
    for map in &maps {
        for other in [RewardKind::Er, RewardKind::ErCaml] {
            let (a, b) = (select(&runs, map, RewardKind::ErMnr), select(&runs, map, other));
            if a.is_empty() || b.is_empty() {
                continue;
            }
            let (test, p_later) = fewer_iterations(&a, &b)?;
            println!(
                "  {map}: ER+MNR faster than {}: U = {}, p = {:.4} ({:?}); P(ER+MNR run solves later) = {:.2}",
                other.label(),
                test.statistic,
                test.p_value,
                test.method,
                p_later
            );
        }
    }
    Ok(())
}

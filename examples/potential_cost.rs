//! What one step of each potential costs (issue 27, item 4): φ of the same observations under the
//! frozen pre-trained MN, the learned cost-to-go and the privileged oracle, measured in one run,
//! as medians of repeated passes and as ratios to the MN.
//!
//! ```text
//! cargo run --release --example potential_cost -- --cost-to-go results/cost_to_go/cost_to_go.safetensors
//! ```
//!
//! The observations are those of `--episodes` A* + DWA expert episodes on `--map` (gazebo world,
//! reset seeds 50 000 + k). Each potential scores every episode from its first state, one state at
//! a time as a trainer's env does; a pass over all of them is timed `--repeats` times.
//! Single-threaded (`RAYON_NUM_THREADS=1`, the project's setting for small networks).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use mapless::config::{env_config, load_map};
use mapless::rollout::{expert_for, mn_trajectory, phi_along, to_mn_dataset};
use mapless::run::cache::{ensure_pre_data, ensure_pretrained, PretrainPlan};
use mapless::train::{CostToGoPotential, GeodesicOracle};
use mnreward::{MatchingNetwork, MnScorer, ScorerConfig};
use navsim::rollout::{drive_agent, EpisodeRecord};
use navsim::Env;

/// φ per step of the MN, the cost-to-go and the oracle, in one run.
#[derive(Parser)]
struct Args {
    /// The learned cost-to-go (`mapless cost-to-go`).
    #[arg(long, default_value = "results/cost_to_go/cost_to_go.safetensors")]
    cost_to_go: PathBuf,
    /// The map the expert drives on.
    #[arg(long, default_value = "t_map_2_v2")]
    map: String,
    /// Expert episodes whose states are scored.
    #[arg(long, default_value_t = 20)]
    episodes: u64,
    /// Timed passes over all the states.
    #[arg(long, default_value_t = 15)]
    repeats: usize,
    /// The Pre-data set (made on demand, seed 2020).
    #[arg(long, default_value = "data/pre_dataset")]
    data: PathBuf,
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

/// The median over `repeats` passes of `pass` (s), and the φ sum of the last pass (kept, so the
/// work cannot be optimised away).
fn time(repeats: usize, mut pass: impl FnMut() -> mapless::Result<f64>) -> mapless::Result<(f64, f64)> {
    let mut seconds = Vec::with_capacity(repeats);
    let mut checksum = 0.0;
    for _ in 0..repeats {
        let clock = Instant::now();
        checksum = pass()?;
        seconds.push(clock.elapsed().as_secs_f64());
    }
    Ok((median(seconds), checksum))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let map = Arc::new(load_map(&args.map)?);
    let config = env_config(&map, Some(&navsim::world::WorldSection { preset: navsim::WorldPreset::Gazebo, ..Default::default() }));
    let beams = config.laser.beams;
    let mut env = Env::new(map.clone(), config)?;
    let mut expert = expert_for(&map)?;
    let mut oracle = GeodesicOracle::new(mapless::config::OracleConfig::default());
    let mut episodes: Vec<EpisodeRecord> = Vec::new();
    for k in 0..args.episodes {
        env.reset(Some(50_000 + k))?;
        episodes.push(drive_agent(&mut env, &mut expert)?);
    }
    let states: usize = episodes.iter().map(|e| e.observations.len()).sum();

    let pre = ensure_pre_data(&args.data)?;
    let data = to_mn_dataset(&pre);
    let pretrained = ensure_pretrained(std::path::Path::new("results/pretrain"), &data, PretrainPlan::default())?;
    let mut mn = MnScorer::new(MatchingNetwork::load(&pretrained.mn)?, data, 1, ScorerConfig { seed: 0, ..ScorerConfig::default() })?;
    let trajectories: Vec<_> = episodes.iter().map(|e| mn_trajectory(&e.observations, beams, e.arrived(), map.name())).collect();
    let cost_to_go = CostToGoPotential::load(&args.cost_to_go, env.config())?;
    // The oracle's fields are built once per goal, outside the timing (the trainer caches them too).
    let fields = episodes
        .iter()
        .enumerate()
        .map(|(k, _)| {
            env.reset(Some(50_000 + k as u64))?;
            oracle.begin(&env)
        })
        .collect::<mapless::Result<Vec<_>>>()?;

    let (t_mn, _) = time(args.repeats, || {
        trajectories.iter().try_fold(0.0, |sum, t| Ok(sum + phi_along(&mut mn, t)?.iter().map(|&v| v as f64).sum::<f64>()))
    })?;
    let (t_ctg, _) = time(args.repeats, || {
        episodes.iter().try_fold(0.0, |sum, e| {
            let episode = cost_to_go.begin_flat(&e.observations[0])?;
            e.observations.iter().try_fold(sum, |s, flat| Ok(s + episode.phi_from_flat(flat)? as f64))
        })
    })?;
    let (t_oracle, _) = time(args.repeats, || {
        episodes
            .iter()
            .zip(&fields)
            .try_fold(0.0, |sum, (e, field)| e.poses.iter().try_fold(sum, |s, pose| Ok(s + field.phi(pose.position())? as f64)))
    })?;
    let per = |t: f64| 1e6 * t / states as f64;
    let c = cost_to_go_config(&args.cost_to_go)?;
    let widths = c.widths();
    let macs: usize = widths.windows(2).map(|w| w[0] * w[1]).sum();
    println!("{} expert episodes on {} (gazebo), {states} states, median of {} passes, one thread:", args.episodes, args.map, args.repeats);
    println!("| potential | µs per step | ratio to the MN |\n|---|---|---|");
    for (name, t) in [("pre-trained MN (frozen)", t_mn), ("learned cost-to-go", t_ctg), ("oracle (privileged)", t_oracle)] {
        println!("| {name} | {:.2} | {:.3} |", per(t), t / t_mn);
    }
    println!(
        "\nThe cost-to-go's floor: {macs} multiply-adds per step ({} FLOP) for layers {widths:?}, plus the {} goal-aligned beams.",
        2 * macs,
        if c.goal_aligned { c.n_beams } else { 0 }
    );
    Ok(())
}

fn cost_to_go_config(path: &std::path::Path) -> mapless::Result<costtogo::CostToGoConfig> {
    Ok(costtogo::CostToGo::load(path)?.config().clone())
}

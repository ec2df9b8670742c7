//! Expert success rate on `TASKS` episodes (navsim's `reset(seed)`, seeds 0…TASKS−1) of every
//! built-in map: random tasks on the Pre-MAPs, random obstacle phases on `dynamic_map`; maps
//! with a fixed static task run once.
//!
//! ```text
//! cargo run --release -p planners --example expert_eval [-- TASKS]
//! ```
//!
//! Tuning knobs (environment variables, for experiments): `DWA_H`, `DWA_C`, `DWA_S`, `DWA_P`
//! (heading, clearance, speed, progress weights), `DWA_CAP`, `HT` (heading time, in control periods), `HOR`
//! (horizon), `DWA_M` (safety margin, m), `LOOK` (look-ahead), `NOISE` (laser noise std, m); `VERBOSE=1` lists failures.

use std::collections::BTreeMap;
use std::time::Instant;

use clap::Parser;
use navsim::{builtin, Env, Outcome};
use planners::{run_episode, Expert, ExpertConfig};

/// Expert success rate on TASKS episodes of every built-in map (tuning knobs: see the example's doc).
#[derive(Parser)]
struct Args {
    /// Episodes per map with random tasks or obstacle phases (reset seeds 0…TASKS−1).
    #[arg(value_name = "TASKS", default_value_t = 500)]
    tasks: u64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let tasks = Args::parse().tasks;
    let verbose = std::env::var("VERBOSE").is_ok();
    for name in builtin::NAMES {
        let map = builtin::map(name)?;
        let mut config = ExpertConfig::default();
        let var = |k: &str| std::env::var(k).ok().and_then(|s| s.parse::<f32>().ok());
        if let Some(x) = var("DWA_H") {
            config.dwa.heading_weight = x;
        }
        if let Some(x) = var("DWA_C") {
            config.dwa.clearance_weight = x;
        }
        if let Some(x) = var("DWA_S") {
            config.dwa.speed_weight = x;
        }
        if let Some(x) = var("DWA_CAP") {
            config.dwa.clearance_cap = x;
        }
        if let Some(x) = var("LOOK") {
            config.lookahead = x;
        }
        if let Some(x) = var("HT") {
            config.dwa.heading_periods = x;
        }
        if let Some(x) = var("DWA_P") {
            config.dwa.progress_weight = x;
        }
        if let Some(x) = var("DWA_M") {
            config.dwa.safety_margin = x;
        }
        if let Some(x) = var("HOR") {
            config.dwa.horizon = x;
        }
        let mut expert = Expert::for_map(&map, config)?;
        // Fixed tasks run once, unless the map draws a random obstacle phase at every reset.
        let fixed = matches!(map.task(), navsim::map::TaskSpec::Fixed { .. }) && !map.spec().random_obstacle_phase;
        let mut env_config = navsim::EnvConfig::for_map(&map);
        if let Some(x) = var("NOISE") {
            env_config.laser.noise_std = x;
        }
        let mut env = Env::new(std::sync::Arc::new(map), env_config)?;
        let n = if fixed { 1 } else { tasks };
        let t0 = Instant::now();
        let mut counts: BTreeMap<String, usize> = BTreeMap::new();
        let mut steps = 0u64;
        for seed in 0..n {
            env.reset(Some(seed))?;
            match run_episode(&mut expert, &mut env) {
                Ok(r) => {
                    *counts.entry(format!("{:?}", r.outcome)).or_default() += 1;
                    steps += r.steps as u64;
                    if verbose && r.outcome != Outcome::Arrived {
                        println!(
                            "  seed {seed}: {:?} at step {} start {:?} goal {:?} pose {:?} stats {:?}",
                            r.outcome,
                            r.steps,
                            env.start(),
                            env.goal(),
                            env.pose(),
                            expert.stats()
                        );
                    }
                }
                Err(e) => *counts.entry(format!("infeasible ({e})").chars().take(30).collect()).or_default() += 1,
            }
        }
        let ok = counts.get("Arrived").copied().unwrap_or(0);
        println!(
            "{name}: {ok}/{n} arrived ({:.1} %), {counts:?}, mean steps {:.1}, {:.2} s",
            100.0 * ok as f64 / n as f64,
            steps as f64 / n as f64,
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

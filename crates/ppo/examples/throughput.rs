//! Throughput of rollout + update on Pendulum-v1 with rl-zoo's settings (n_steps 1024 per env,
//! 10 epochs, minibatch 64), for 1 and 4 envs, with the hand-written backward pass and with candle
//! autograd. Prints medians over several updates and how the time splits.
//!
//! `RAYON_NUM_THREADS=1 cargo run --release -p ppo --example throughput [-- --updates 8]`

use clap::Parser;
use ppo::pendulum::PendulumVec;
use ppo::{train, BatchEnv, PpoAgent, PpoConfig, TrainConfig};

/// Throughput of PPO rollout + update on Pendulum-v1, hand-written backward pass versus candle autograd.
#[derive(Parser)]
struct Args {
    /// Timed updates per configuration (after one warm-up update).
    #[arg(long, value_name = "N", default_value_t = 8)]
    updates: u64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    if std::env::var("RAYON_NUM_THREADS").is_err() {
        eprintln!("warning: RAYON_NUM_THREADS is unset; candle will be slow (set it to 1)");
    }
    let updates = Args::parse().updates;
    println!(
        "| envs | backward | env steps/s (median) | inference µs/step | env µs/step | update ms (per 1024·envs samples) | update share |"
    );
    println!("|---|---|---|---|---|---|---|");
    for num_envs in [1usize, 4] {
        for candle in [false, true] {
            let mut env = PendulumVec::new(num_envs);
            let cfg = PpoConfig::pendulum().candle_autograd(candle);
            let mut agent = PpoAgent::new(env.obs_dim(), env.action_space(), cfg)?;
            let n_steps = 1024;
            let per_update = (n_steps * num_envs) as f64;
            let tc = TrainConfig { n_steps, total_steps: (updates + 1) * per_update as u64, seed: 0 };
            let (mut rates, mut inf, mut envt, mut upd, mut shares) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
            let mut prev = (0.0, 0.0, 0.0);
            train(&mut agent, &mut env, &tc, |p| {
                let d = (p.act_secs - prev.0, p.env_secs - prev.1, p.update_secs - prev.2);
                prev = (p.act_secs, p.env_secs, p.update_secs);
                if p.update > 1 {
                    // first update is warm-up
                    rates.push(per_update / (d.0 + d.1 + d.2));
                    inf.push(d.0 / per_update * 1e6);
                    envt.push(d.1 / per_update * 1e6);
                    upd.push(d.2);
                    shares.push(d.2 / (d.0 + d.1 + d.2));
                }
            })?;
            let (r, i, e, u) = (median(rates), median(inf), median(envt), median(upd));
            let share = median(shares);
            println!(
                "| {num_envs} | {} | {r:.0} | {i:.2} | {e:.3} | {:.0} | {:.0} % |",
                if candle { "candle autograd" } else { "hand-written" },
                u * 1e3,
                100.0 * share
            );
        }
    }
    Ok(())
}

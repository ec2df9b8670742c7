//! Pendulum-v1 with rl-zoo's tuned PPO settings (4 envs, n_steps 1024, γ 0.9, λ 0.95, lr 1e-3,
//! 10 epochs, clip 0.2, minibatch 64). Prints the learning curve of each seed and the mean return
//! over the last 10 episodes; target ≥ −250 within 200k steps.
//!
//! `RAYON_NUM_THREADS=1 cargo run --release -p ppo --example pendulum [-- --seeds 0,1,2 --steps 200000 --anneal-lr]`

use clap::Parser;
use ppo::pendulum::PendulumVec;
use ppo::{train, BatchEnv, PpoAgent, PpoConfig, TrainConfig};

/// PPO on Pendulum-v1 with rl-zoo's tuned settings; target ≥ −250 within 200k steps.
#[derive(Parser)]
struct Args {
    /// Seeds to train, comma-separated.
    #[arg(long, value_name = "S,S,…", value_delimiter = ',', default_value = "0,1,2")]
    seeds: Vec<u64>,
    /// Environment steps per seed.
    #[arg(long, value_name = "N", default_value_t = 200_000)]
    steps: u64,
    /// Anneal the learning rate linearly to 0 over the run (CleanRL's option, not rl-zoo's settings).
    #[arg(long)]
    anneal_lr: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Args { seeds, steps, anneal_lr: anneal } = Args::parse();
    let mut finals = Vec::new();
    for &seed in &seeds {
        let mut env = PendulumVec::new(4);
        let mut cfg = PpoConfig::pendulum().seed(seed);
        if anneal {
            // Optional: CleanRL's linear learning-rate annealing to 0 over the run (not part of rl-zoo's settings).
            cfg = cfg.lr_schedule(ppo::LrSchedule::Linear { total_updates: steps.div_ceil(4096) as usize });
        }
        let mut agent = PpoAgent::new(env.obs_dim(), env.action_space(), cfg)?;
        let cfg = TrainConfig { n_steps: 1024, total_steps: steps, seed };
        let t0 = std::time::Instant::now();
        println!("seed {seed}: steps  mean_return(last 10)  policy_loss  value_loss  entropy  approx_kl  clip_frac  steps/s");
        let sum = train(&mut agent, &mut env, &cfg, |p| {
            let r = p.episode_returns;
            let last = &r[r.len().saturating_sub(10)..];
            let mean = last.iter().sum::<f32>() / last.len().max(1) as f32;
            println!(
                "seed {seed}: {:>6}  {:>9.1}  {:>9.4}  {:>9.3}  {:>6.3}  {:>8.5}  {:>6.3}  {:>8.0}",
                p.env_steps,
                mean,
                p.stats.policy_loss,
                p.stats.value_loss,
                p.stats.entropy,
                p.stats.approx_kl,
                p.stats.clip_fraction,
                p.env_steps as f64 / t0.elapsed().as_secs_f64()
            );
        })?;
        let r = &sum.episode_returns;
        let last = &r[r.len() - 10..];
        let mean = last.iter().sum::<f32>() / 10.0;
        let total = sum.act_secs + sum.env_secs + sum.update_secs;
        println!(
            "seed {seed}: final mean return over last 10 episodes {mean:.1} after {} steps; {:.0} steps/s \
             (inference {:.0}%, env {:.0}%, update {:.0}%)",
            sum.env_steps,
            sum.env_steps as f64 / total,
            100.0 * sum.act_secs / total,
            100.0 * sum.env_secs / total,
            100.0 * sum.update_secs / total
        );
        // Greedy (mean-action) evaluation on 50 fresh episodes: a less noisy figure than 10 training episodes.
        let mut eval_env = PendulumVec::new(50);
        let mut obs = eval_env.reset(1_000 + seed)?;
        let mut eval = [0.0f32; 50];
        for _ in 0..ppo::pendulum::MAX_STEPS {
            let s = eval_env.step(&agent.act_deterministic(&obs)?)?;
            eval.iter_mut().zip(&s.rewards).for_each(|(e, r)| *e += r);
            obs = s.obs;
        }
        let last100 = &r[r.len().saturating_sub(100)..];
        println!(
            "seed {seed}: last 100 training episodes {:.1}; greedy policy over 50 new episodes {:.1}",
            last100.iter().sum::<f32>() / last100.len() as f32,
            eval.iter().sum::<f32>() / 50.0
        );
        finals.push((seed, mean));
    }
    println!("summary (seed, mean return of last 10 episodes): {finals:?}");
    let pass = finals.iter().all(|&(_, m)| m >= -250.0);
    println!("target ≥ −250 on every seed: {}", if pass { "met" } else { "NOT met" });
    Ok(())
}

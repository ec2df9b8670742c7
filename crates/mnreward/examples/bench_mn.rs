//! Benchmarks of the matching-network reward (medians). Run with
//! `RAYON_NUM_THREADS=1 cargo run --release -p mnreward --example bench_mn -- [window|episode] [--full] [--online-only]`.
//!
//! * online scorer cost per env step, 1 env and batched over 16 envs;
//! * one 2-way 20-shot training episode (40 support + 10 query windows), forward + backward + Adam;
//! * one pre-training iteration (20 episodes) and, with `--full`, a full default pre-training run on a
//!   Pre-data-set-sized synthetic set (5 maps × 120 trajectories of 60–200 steps), with held-out map accuracy.

use std::time::Instant;

use clap::{Parser, ValueEnum};
use mnreward::*;
use rand::SeedableRng;

/// Benchmarks of the matching-network reward (medians).
#[derive(Parser)]
struct Args {
    /// The encoder's history mode.
    #[arg(value_enum, default_value_t = Mode::Window)]
    mode: Mode,
    /// Also time a full default pre-training run on a Pre-data-set-sized synthetic set.
    #[arg(long)]
    full: bool,
    /// Time the online scorer only (more steps), skipping training, fine-tuning and CAML.
    #[arg(long)]
    online_only: bool,
}

/// [`HistoryMode`] as a command-line value.
#[derive(Clone, Copy, ValueEnum)]
enum Mode {
    /// The last `window` states, run through the LSTM from a zero state.
    Window,
    /// The whole prefix since the episode start, the LSTM state carried along.
    Episode,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let Args { mode, full, online_only } = Args::parse();
    let mode = match mode {
        Mode::Window => HistoryMode::Window,
        Mode::Episode => HistoryMode::Episode,
    };
    if std::env::var("RAYON_NUM_THREADS").is_err() {
        eprintln!("warning: set RAYON_NUM_THREADS=1 (candle re-reads /proc/cpuinfo on every matmul otherwise)");
    }
    let data = synthetic_dataset(5, 60, (60, 200), 90, 1);
    let mut cfg = PretrainConfig::default();
    cfg.model.encoder.history = mode;
    cfg.val_map = Some("map4".into());
    let model = MatchingNetwork::seeded(&cfg.model)?;
    println!("mode {mode:?}: {} parameters", model.num_parameters());

    // one training episode / one iteration
    let (pos, neg) = data.class_indices(|m| m != "map4");
    if !online_only {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut tr = MnTrainer::new(&model, 1e-4, Some(5.0))?;
        let mut t_ep = vec![];
        for _ in 0..8 {
            let ep = sample_episode(&data.trajectories, &pos, &neg, 20, 5, &mut rng)?;
            let t0 = Instant::now();
            tr.step(&model, &data.trajectories, &[ep])?;
            t_ep.push(t0.elapsed().as_secs_f64());
        }
        println!("one 2-way 20-shot episode (40 support + 10 queries), fwd+bwd+Adam: {:.1} ms", 1e3 * median(t_ep));
        let mut t_it = vec![];
        for _ in 0..3 {
            let eps = sample_pooled_episodes(&data.trajectories, &pos, &neg, 20, 5, 32, 20, &mut rng)?;
            let t0 = Instant::now();
            tr.step(&model, &data.trajectories, &eps)?;
            t_it.push(t0.elapsed().as_secs_f64());
        }
        println!("one pre-training iteration (20 episodes, pool 32/class): {:.0} ms", 1e3 * median(t_it));
    }

    // online scorer
    for num_envs in [1usize, 16] {
        let mut sc = MnScorer::new(MatchingNetwork::seeded(&cfg.model)?, data.clone(), num_envs, ScorerConfig::default())?;
        let t = &data.trajectories[0];
        let mut times = vec![];
        for step in 0..if online_only { 2000 } else { 200 } {
            let s = step % t.len;
            let scans: Vec<f32> = (0..num_envs).flat_map(|_| t.scans[s * 90..(s + 1) * 90].iter().copied()).collect();
            let extras: Vec<f32> = (0..num_envs).flat_map(|_| t.extras[s * 2..(s + 1) * 2].iter().copied()).collect();
            let t0 = Instant::now();
            let phi = sc.step(&scans, &extras)?;
            times.push(t0.elapsed().as_secs_f64());
            assert_eq!(phi.len(), num_envs);
        }
        let m = median(times[20..].to_vec());
        println!("scorer step, {num_envs:2} env(s): {:.1} µs per batched step, {:.1} µs per env", 1e6 * m, 1e6 * m / num_envs as f64);
    }

    if !online_only {
        // fine-tuning on L' (Algorithm 2 line 13): 40 new-map trajectories, one epoch
        let pre = Dataset::new(data.trajectories.iter().filter(|t| t.map != "map4").cloned().collect());
        let mut sc = MnScorer::new(MatchingNetwork::seeded(&cfg.model)?, pre, 16, ScorerConfig::default())?;
        for t in data.trajectories.iter().filter(|t| t.map == "map4").take(40) {
            sc.add_trajectory(t.clone())?;
        }
        let t0 = Instant::now();
        sc.fine_tune(1)?;
        println!(
            "fine-tune: one epoch over 40 new-map trajectories (+ support refresh, env rebuild): {:.0} ms",
            1e3 * t0.elapsed().as_secs_f64()
        );

        // CAML: one meta step (meta-batch 8), one adaptation, one batched online step
        let mut cc = CamlTrainConfig { iterations: 3, log_every: 1, ..Default::default() };
        cc.model.encoder.history = mode;
        let mut times = vec![];
        let (caml, _) = meta_train(&data, &cc, |e| times.push(e.elapsed_s))?;
        let per_it: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        println!("CAML meta step (8 tasks × (10 support + 10 query), 1 inner step): {:.0} ms", 1e3 * median(per_it));
        let mut cs = CamlScorer::new(caml, data.clone(), 16, cc)?;
        let t0 = Instant::now();
        cs.update()?;
        println!("CAML adaptation (10 SGD steps on 5 + 5 windows): {:.0} ms", 1e3 * t0.elapsed().as_secs_f64());
        let t = &data.trajectories[0];
        let mut times = vec![];
        for step in 0..100 {
            let s = step % t.len;
            let scans: Vec<f32> = (0..16).flat_map(|_| t.scans[s * 90..(s + 1) * 90].iter().copied()).collect();
            let extras: Vec<f32> = (0..16).flat_map(|_| t.extras[s * 2..(s + 1) * 2].iter().copied()).collect();
            let t0 = Instant::now();
            cs.step(&scans, &extras)?;
            times.push(t0.elapsed().as_secs_f64());
        }
        println!("CAML scorer step, 16 envs: {:.1} µs per env", 1e6 * median(times) / 16.0);
    }

    if full {
        let t0 = Instant::now();
        let (_m, h) = pretrain(&data, &cfg, |e| {
            println!(
                "  it {:4}  loss {:.4}  acc {:.3}  val_loss {:.4}  val_acc {:.3}  {:.1}s",
                e.iteration,
                e.loss,
                e.accuracy,
                e.val_loss.unwrap_or(f32::NAN),
                e.val_accuracy.unwrap_or(f32::NAN),
                e.elapsed_s
            )
        })?;
        println!(
            "full pre-training ({} iterations × 20 episodes): {:.1} s, final val acc {:.3}",
            cfg.iterations,
            t0.elapsed().as_secs_f64(),
            h.last().and_then(|e| e.val_accuracy).unwrap_or(f32::NAN)
        );
    }
    Ok(())
}

//! Benchmarks of the matching-network reward's hot path: the hand-written kernels beside candle
//! autograd in the same run (medians, ratios), with FLOP counts and the GFLOPS achieved. Run with
//! `RAYON_NUM_THREADS=1 cargo run --release -p mnreward --example bench_mn -- [window|episode] [--full]`.
//!
//! * one fine-tuning episode: 2-way 20-shot, 40 support + 10 query windows, forward + backward + Adam;
//! * one pre-training iteration (20 pooled episodes);
//! * online φ per env step, 1 env and batched over 16 envs, and over 8 envs' episode snapshots one
//!   env at a time (as step-based rollouts score it);
//! * CAML: one adaptation (10 SGD steps on 5 + 5 windows) and one meta step;
//! * the rate `gemm` sustains on the encoder's largest product, and the FMA peak of one core: the
//!   yardsticks for "near the floor";
//! * with `--full`, a full default pre-training run on a Pre-data-set-sized synthetic set.

use std::time::Instant;

use clap::{Parser, ValueEnum};
use mnreward::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Benchmarks of the matching-network reward's hot path, kernels beside candle.
#[derive(Parser)]
struct Args {
    /// The encoder's history mode.
    #[arg(value_enum, default_value_t = Mode::Window)]
    mode: Mode,
    /// Also time a full default pre-training run on a Pre-data-set-sized synthetic set.
    #[arg(long)]
    full: bool,
    /// Time the online scorer only, skipping training, fine-tuning and CAML.
    #[arg(long)]
    online_only: bool,
    /// Env counts of the online-scorer timings.
    #[arg(long, value_delimiter = ',', default_values_t = [1usize, 16])]
    envs: Vec<usize>,
    /// Repetitions per timing (the median is reported).
    #[arg(long, default_value_t = 15)]
    repeats: usize,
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

/// Matrix-product FLOPs of the encoder: `(per state projected, per recurrent step, first conv)`.
fn encoder_flops(c: &EncoderConfig) -> (f64, f64, f64) {
    let (mut l, mut c_in, mut proj, mut first) = (c.n_beams, 1usize, 0usize, 0usize);
    for (i, layer) in c.conv.iter().enumerate() {
        l = (l - layer.kernel) / layer.stride + 1;
        let macs = l * layer.channels * layer.kernel * c_in;
        if i == 0 {
            first = macs;
        }
        proj += macs;
        c_in = layer.channels;
    }
    let x_in = c.scan_features + c.goal_features;
    proj += l * c_in * c.scan_features + c.goal_inputs() * c.goal_features + x_in * 4 * c.lstm_hidden;
    (2.0 * proj as f64, 2.0 * (c.lstm_hidden * 4 * c.lstm_hidden) as f64, 2.0 * first as f64)
}

/// FLOPs of forward + backward over `windows` windows of `w` states (window mode): the backward pass
/// costs two products per forward product, except the first convolution's input gradient.
fn train_flops(c: &EncoderConfig, windows: usize) -> f64 {
    let (proj, rec, first) = encoder_flops(c);
    let states = (windows * c.window) as f64;
    let fwd = states * proj + (windows * (c.window - 1)) as f64 * rec;
    3.0 * fwd - states * first
}

/// One row of the report: kernels beside candle.
fn row(what: &str, kernels: f64, candle: f64, flops: Option<f64>, unit: &str) {
    let scale = if unit == "ms" { 1e3 } else { 1e6 };
    let rate = flops.map(|f| format!("{:7.1} MFLOP  {:5.1} GFLOPS", f / 1e6, f / kernels / 1e9)).unwrap_or_default();
    println!("{what:<52} {:9.1} {unit}  candle {:9.1} {unit}  {:5.2}×  {rate}", kernels * scale, candle * scale, candle / kernels);
}

/// The rate `gemm` (single-threaded, as the kernels call it) sustains on `[m, k] × [k, n]`.
fn gemm_gflops(m: usize, k: usize, n: usize) -> f64 {
    let a: Vec<f32> = (0..m * k).map(|i| (i % 7) as f32 * 0.1).collect();
    let b: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.1).collect();
    let mut c = vec![0f32; m * n];
    let mut times = vec![];
    for _ in 0..15 {
        let t0 = Instant::now();
        // SAFETY: a, b and c are m×k, k×n and m×n row-major, as the strides say.
        unsafe {
            gemm::gemm(
                m,
                n,
                k,
                c.as_mut_ptr(),
                1,
                n as isize,
                false,
                a.as_ptr(),
                1,
                k as isize,
                b.as_ptr(),
                1,
                n as isize,
                0.0,
                1.0,
                false,
                false,
                false,
                gemm::Parallelism::None,
            )
        };
        times.push(t0.elapsed().as_secs_f64());
    }
    2.0 * (m * k * n) as f64 / median(times) / 1e9
}

/// The machine's FMA peak on one core: 12 independent chains of 8-wide fused multiply-adds in
/// registers, no memory traffic (the rate no kernel can beat; `None` without AVX2 and FMA).
fn fma_peak_gflops() -> Option<f64> {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        #[target_feature(enable = "avx2,fma")]
        fn chains(rounds: usize) -> f64 {
            let (b, w) = (_mm256_set1_ps(0.999), _mm256_set1_ps(1e-4));
            let mut acc = [_mm256_set1_ps(0.1); 12];
            let t0 = Instant::now();
            for _ in 0..rounds {
                for _ in 0..1000 {
                    for a in acc.iter_mut() {
                        *a = _mm256_fmadd_ps(*a, b, w);
                    }
                }
                // keeps the chains alive without a store per step
                acc = std::hint::black_box(acc);
            }
            (rounds * 1000 * 12 * 16) as f64 / t0.elapsed().as_secs_f64() / 1e9
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has the features `chains` is compiled for (checked just now).
            let rates: Vec<f64> = (0..5).map(|_| unsafe { chains(20_000) }).collect();
            return Some(median(rates));
        }
    }
    None
}

fn main() -> Result<()> {
    let Args { mode, full, online_only, envs, repeats } = Args::parse();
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
    let enc = cfg.model.encoder.clone();
    let model = MatchingNetwork::seeded(&cfg.model)?;
    let window_flops = |windows: usize| (mode == HistoryMode::Window).then(|| train_flops(&enc, windows));
    println!("mode {mode:?}: {} parameters; medians of {repeats}; kernels, then candle autograd in the same run", model.num_parameters());

    let (pos, neg) = data.class_indices(|m| m != "map4");
    if !online_only {
        // the same episodes for both paths; each path steps its own copy of the network
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let eps: Vec<Episode> =
            (0..repeats).map(|_| sample_episode(&data.trajectories, &pos, &neg, 20, 5, &mut rng)).collect::<Result<_>>()?;
        let mut times = [vec![], vec![]];
        for (path, candle) in [false, true].into_iter().enumerate() {
            let m = MatchingNetwork::seeded(&cfg.model)?;
            let mut tr = MnTrainer::new(&m, 1e-4, Some(5.0))?.candle_autograd(candle);
            for ep in &eps {
                let t0 = Instant::now();
                tr.step(&m, &data.trajectories, std::slice::from_ref(ep))?;
                times[path].push(t0.elapsed().as_secs_f64());
            }
        }
        let [k, c] = times.map(median);
        row("fine-tuning episode (40 + 10 windows, fwd+bwd+Adam)", k, c, window_flops(50), "ms");
        let pooled: Vec<Vec<Episode>> =
            (0..3).map(|_| sample_pooled_episodes(&data.trajectories, &pos, &neg, 20, 5, 32, 20, &mut rng)).collect::<Result<_>>()?;
        let mut times = [vec![], vec![]];
        for (path, candle) in [false, true].into_iter().enumerate() {
            let m = MatchingNetwork::seeded(&cfg.model)?;
            let mut tr = MnTrainer::new(&m, 1e-4, Some(5.0))?.candle_autograd(candle);
            for eps in &pooled {
                let t0 = Instant::now();
                tr.step(&m, &data.trajectories, eps)?;
                times[path].push(t0.elapsed().as_secs_f64());
            }
        }
        let [k, c] = times.map(median);
        row("pre-training iteration (20 episodes, pool 32/class)", k, c, window_flops(64), "ms");
    }

    // online φ
    let (proj, rec, _) = encoder_flops(&enc);
    let phi_flops = (mode == HistoryMode::Window).then(|| proj + (enc.window - 1) as f64 * rec);
    let steps = if online_only { 2000 } else { 400 };
    for num_envs in envs {
        let mut per_env = [0.0; 2];
        for (path, candle) in [false, true].into_iter().enumerate() {
            let scorer_cfg = ScorerConfig { candle_autograd: candle, ..ScorerConfig::default() };
            let mut sc = MnScorer::new(MatchingNetwork::seeded(&cfg.model)?, data.clone(), num_envs, scorer_cfg)?;
            let t = &data.trajectories[0];
            let mut times = vec![];
            for step in 0..steps {
                let s = step % t.len;
                let scans: Vec<f32> = (0..num_envs).flat_map(|_| t.scans[s * 90..(s + 1) * 90].iter().copied()).collect();
                let extras: Vec<f32> = (0..num_envs).flat_map(|_| t.extras[s * 2..(s + 1) * 2].iter().copied()).collect();
                let t0 = Instant::now();
                let phi = sc.step(&scans, &extras)?;
                times.push(t0.elapsed().as_secs_f64());
                assert_eq!(phi.len(), num_envs);
            }
            per_env[path] = median(times[steps / 10..].to_vec()) / num_envs as f64;
        }
        row(&format!("φ per env step, {num_envs} env(s) batched"), per_env[0], per_env[1], phi_flops, "µs");
    }
    // φ as step-based rollouts score it: each env's episode under its own snapshot, one env at a
    // time (`step_episode`), then all together as the step loop does (`step_episodes`)
    for num_envs in [8usize] {
        for together in [false, true] {
            let mut per_env = [0.0; 2];
            for (path, candle) in [false, true].into_iter().enumerate() {
                let scorer_cfg = ScorerConfig { candle_autograd: candle, ..ScorerConfig::default() };
                let sc = MnScorer::new(MatchingNetwork::seeded(&cfg.model)?, data.clone(), num_envs, scorer_cfg)?;
                let mut episodes = (0..num_envs).map(|_| sc.begin_episode()).collect::<Result<Vec<_>>>()?;
                let t = &data.trajectories[0];
                let mut times = vec![];
                for step in 0..steps {
                    let s = step % t.len;
                    let (scan, extra) = (&t.scans[s * 90..(s + 1) * 90], &t.extras[s * 2..(s + 1) * 2]);
                    let (scans, extras) = (scan.repeat(num_envs), extra.repeat(num_envs));
                    let t0 = Instant::now();
                    if together {
                        let mut batch: Vec<&mut _> = episodes.iter_mut().collect();
                        assert_eq!(sc.step_episodes(&mut batch, &scans, &extras)?.len(), num_envs);
                    } else {
                        for episode in episodes.iter_mut() {
                            sc.step_episode(episode, scan, extra)?;
                        }
                    }
                    times.push(t0.elapsed().as_secs_f64());
                }
                per_env[path] = median(times[steps / 10..].to_vec()) / num_envs as f64;
            }
            let how = if together { ", together" } else { "" };
            row(&format!("φ per env step, {num_envs} envs' episode snapshots{how}"), per_env[0], per_env[1], phi_flops, "µs");
        }
    }

    if !online_only {
        // fine-tuning on L′ (Algorithm 2 line 13): 40 new-map trajectories, one epoch
        let pre = Dataset::new(data.trajectories.iter().filter(|t| t.map != "map4").cloned().collect());
        let mut epoch = [0.0; 2];
        for (path, candle) in [false, true].into_iter().enumerate() {
            let scorer_cfg = ScorerConfig { candle_autograd: candle, ..ScorerConfig::default() };
            let mut sc = MnScorer::new(MatchingNetwork::seeded(&cfg.model)?, pre.clone(), 16, scorer_cfg)?;
            for t in data.trajectories.iter().filter(|t| t.map == "map4").take(40) {
                sc.add_trajectory(t.clone())?;
            }
            let t0 = Instant::now();
            sc.fine_tune(1)?;
            epoch[path] = t0.elapsed().as_secs_f64();
        }
        row("fine-tune epoch on 40 trajectories (+ refresh, rebuild)", epoch[0], epoch[1], None, "ms");

        // CAML: meta steps, then adaptations of the meta-trained classifier
        let mut meta = [0.0; 2];
        let mut adapt = [vec![], vec![]];
        for (path, candle) in [false, true].into_iter().enumerate() {
            let mut cc = CamlTrainConfig { iterations: 5, log_every: 1, candle_autograd: candle, ..Default::default() };
            cc.model.encoder.history = mode;
            let mut stamps = vec![];
            let (caml, _) = meta_train(&data, &cc, |e| stamps.push(e.elapsed_s))?;
            meta[path] = median(stamps.windows(2).map(|w| w[1] - w[0]).collect());
            let mut cs = CamlScorer::new(caml, data.clone(), 16, cc)?;
            for _ in 0..repeats {
                let t0 = Instant::now();
                cs.update()?;
                adapt[path].push(t0.elapsed().as_secs_f64());
            }
        }
        let adapt_windows = 10 * 10; // 10 SGD steps, each forward + backward over 5 + 5 windows
        row(
            "CAML adaptation (10 SGD steps on 5 + 5 windows)",
            median(adapt[0].clone()),
            median(adapt[1].clone()),
            window_flops(adapt_windows),
            "ms",
        );
        row("CAML meta step (8 tasks × (10 + 10), 1 inner step)", meta[0], meta[1], None, "ms");
    }

    // the yardstick: gemm's rate on the encoder's largest product (50 windows' input projection)
    let h4 = 4 * enc.lstm_hidden;
    let x_in = enc.scan_features + enc.goal_features;
    println!(
        "gemm, single-threaded: {:.1} GFLOPS on [{}×{x_in}]·[{x_in}×{h4}], {:.1} GFLOPS on [50×{}]·[{}×{h4}]",
        gemm_gflops(50 * enc.window, x_in, h4),
        50 * enc.window,
        gemm_gflops(50, enc.lstm_hidden, h4),
        enc.lstm_hidden,
        enc.lstm_hidden
    );
    if let Some(peak) = fma_peak_gflops() {
        println!("FMA peak, one core (12 register chains of 8-wide FMAs, no memory): {peak:.1} GFLOPS");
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

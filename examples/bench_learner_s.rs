//! Issue 38's benchmark: where one learner-S run's time goes, against the FLOP floor of its PPO
//! update, on one core, for any arm (ER, the oracle, the cost-to-go, the frozen or fine-tuned MN:
//! the config's first method, its potential built as `mapless train` builds it).
//!
//! ```text
//! RAYON_NUM_THREADS=1 cargo run --release --example bench_learner_s [-- --config assets/experiments/protocol_v4/v4_t2_er.ron --repeats 5]
//! ```
//!
//! Each repeat trains the config's first map and method for its budget (seed = the config's first
//! seed + repeat) and then evaluates the final policy eight times as the config's `eval` says (a
//! protocol run's eight: the final policy in both modes and the six marks' policies, all on the
//! same resets), once planning every SPL reference afresh and once keeping them
//! (`ReferencePaths`), as `run_one` does. The floor counts only the
//! products the update cannot avoid: per sample and epoch the forward of actor and critic
//! (2·in·out per layer), dW of every layer and dX of every layer but the first (each 2·in·out).
//! Its rate is the sustained single-core rate of `gemm` on 512 × 512 × 512 products, measured
//! before every repeat and after the last; the floor takes the fastest (the VM's speed drifts, and
//! the fastest is what the core can do). Medians are printed; compare only ratios within one
//! invocation.

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use mapless::config::{ExperimentConfig, RunSpec};
use mapless::train::{build_potential, evaluate_on_maps, evaluate_on_maps_with, train_run, ReferencePaths, Timings};

/// Where one learner-S run's time goes, against the FLOP floor of its PPO update.
#[derive(Parser)]
struct Args {
    /// The experiment config whose first map, method and seed are run.
    #[arg(long, default_value = "assets/experiments/protocol_v4/v4_t2_er.ron")]
    config: PathBuf,
    /// Runs (seeds first seed + 0, 1, …); the median of each figure is printed.
    #[arg(long, value_name = "N", default_value_t = 5)]
    repeats: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The sustained single-thread rate of gemm in GFLOPS: the median of 31 products of 512³.
fn gemm_gflops() -> f64 {
    let n = 512;
    let (a, b) = (vec![0.5f32; n * n], vec![0.25f32; n * n]);
    let mut c = vec![0.0f32; n * n];
    let mut rates = Vec::new();
    for _ in 0..31 {
        let t0 = Instant::now();
        ppo::matmul(n, n, n, &mut c, &a, n, 1, &b, n, 1);
        rates.push(2.0 * (n * n * n) as f64 / t0.elapsed().as_secs_f64() / 1e9);
    }
    std::hint::black_box(&c);
    median(rates)
}

/// FLOPs of one sample through one epoch of the update, and of one forward (the rollout's act).
fn flops_per_sample(obs_dim: usize, hidden: &[usize], act_dim: usize) -> (f64, f64) {
    let mut update = 0.0;
    let mut forward = 0.0;
    for out_last in [act_dim, 1] {
        let mut inp = obs_dim;
        for (l, &out) in hidden.iter().chain(std::iter::once(&out_last)).enumerate() {
            let product = 2.0 * (inp * out) as f64;
            forward += product;
            // forward, dW, and dX except into the observation
            update += product * if l == 0 { 2.0 } else { 3.0 };
            inp = out;
        }
    }
    (update, forward)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    mapless::init_runtime();
    let args = Args::parse();
    let config = ExperimentConfig::load(&args.config)?;
    let settings = config.train.clone();
    let (map, method) = (config.maps[0].clone(), config.methods[0]);
    // The Pre-data set, for the arms whose potential is a network (the MN, CAML), as `mapless train` loads it.
    let pre_data = if method.needs_network() { Some(mapless::run::cache::load_mn_data(&config.data.pre_dataset)?) } else { None };
    println!(
        "{} ({map}, {}): {} repeats, RAYON_NUM_THREADS={:?}",
        args.config.display(),
        method.label(),
        args.repeats,
        std::env::var("RAYON_NUM_THREADS").ok()
    );
    let mut rates = Vec::new();
    let (mut walls, mut evals, mut evals_kept, mut splits) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut sample_epochs = 0.0;
    let mut env_steps = 0;
    let mut dims = None;
    for r in 0..args.repeats {
        let seed = config.seeds.first().copied().unwrap_or(0) + r as u64;
        let dir = std::env::temp_dir().join(format!("mapless-bench-learner-s-{}", std::process::id()));
        let spec = RunSpec { map: map.clone(), method, seed, dir: dir.clone() };
        rates.push(gemm_gflops());
        let t0 = Instant::now();
        let potential = build_potential(&spec, &settings, pre_data.as_ref())?;
        let run = train_run(&spec, &settings, potential, &mut |_| {})?;
        walls.push(t0.elapsed().as_secs_f64());
        let (maps, world, eval) = (std::slice::from_ref(&map), settings.world.as_ref(), &settings.eval);
        let t1 = Instant::now();
        for _ in 0..8 {
            evaluate_on_maps(&run.agent, maps, world, eval.episodes, eval.stochastic, eval.seed)?;
        }
        let t2 = Instant::now();
        let mut references = ReferencePaths::default();
        let mut e = None;
        for _ in 0..8 {
            e = Some(evaluate_on_maps_with(&run.agent, maps, world, eval.episodes, eval.stochastic, eval.seed, &mut references)?);
        }
        let e = e.expect("eight evaluations");
        evals.push((t2 - t1).as_secs_f64());
        evals_kept.push(t2.elapsed().as_secs_f64());
        sample_epochs = run.updates.iter().map(|u| (u.samples * u.epochs) as f64).sum();
        env_steps = run.env_steps;
        dims = Some(run.agent.dims().clone());
        splits.push(run.timings);
        println!(
            "  seed {seed}: {:.2} s training, 8 evaluations of {} episodes in {:.2} s ({:.2} s keeping the references; {:.0} % success), {} env steps, {} updates",
            walls[r],
            e.episodes,
            evals[r],
            evals_kept[r],
            100.0 * e.success_rate,
            run.env_steps,
            run.updates.len()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    let dims = dims.ok_or("--repeats must be at least 1")?;
    rates.push(gemm_gflops());
    let gflops = rates.iter().copied().fold(0.0, f64::max);
    let slowest = rates.iter().copied().fold(f64::INFINITY, f64::min);
    println!("gemm sustained {slowest:.1}–{gflops:.1} GFLOPS on one core over the invocation ({} measurements)", rates.len());
    let part = |f: fn(&Timings) -> f64| median(splits.iter().map(f).collect());
    let (update_flops, forward_flops) = flops_per_sample(dims.obs_dim, &dims.hidden, dims.act_dim);
    let floor_flops = update_flops * sample_epochs;
    let floor_s = floor_flops / (gflops * 1e9);
    let ppo = part(|t| t.ppo_update);
    println!(
        "\nmedian of {} runs (s): training {:.2} | 8 evaluations {:.2}, keeping the references {:.2}",
        args.repeats,
        median(walls),
        median(evals),
        median(evals_kept)
    );
    println!(
        "  sim {:.2} | policy (act) {:.2} | potential {:.2} | bookkeeping {:.2} | PPO update {:.2} | potential update {:.2}",
        part(|t| t.sim),
        part(|t| t.policy),
        part(|t| t.potential),
        part(|t| t.bookkeeping),
        ppo,
        part(|t| t.potential_update)
    );
    println!(
        "floor of the update: {:.1} kFLOP per sample-epoch × {:.2} M sample-epochs = {:.0} GFLOP, {:.2} s at {gflops:.1} GFLOPS; \
         the update takes {ppo:.2} s: {:.0} % of the floor's rate",
        update_flops / 1e3,
        sample_epochs / 1e6,
        floor_flops / 1e9,
        floor_s,
        100.0 * floor_s / ppo
    );
    println!(
        "the rollout's forward: {:.1} kFLOP per env step × {env_steps} = {:.1} GFLOP ({:.2} s at that rate)",
        forward_flops / 1e3,
        forward_flops * env_steps as f64 / 1e9,
        forward_flops * env_steps as f64 / (gflops * 1e9)
    );
    Ok(())
}

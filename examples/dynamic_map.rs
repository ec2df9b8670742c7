//! The dynamic-map experiments of §6.2: Table 4 and Fig. 15.
//!
//! ```text
//! cargo run --release --example dynamic_map              # the protocol: dynamic_map_v2, gazebo world, 20 seeds, 35 000 env steps per run
//! cargo run --release --example dynamic_map -- --budget episodes   # protocol v2 as it was run: up to 1500 iterations per run
//! cargo run --release --example dynamic_map -- --maps v1 --world ideal --seeds 5 --budget episodes   # the original set-up
//! cargo run --release --example dynamic_map -- --quick   # ~3 min: 3 seeds, 1000 iterations
//! cargo run --release --example dynamic_map -- --smoke   # seconds: 1 seed, 40 iterations (the tests)
//! cargo run --release --example dynamic_map -- --publish docs/results/dynamic_map
//! ```
//!
//! ER, ER+CAML and ER+MNR are trained on `dynamic_map` (its 1.3 m/s obstacle starts every
//! episode at a random phase), and the ER+MNR and ER+CAML policies trained on `t_map_1` are
//! tested there without updates (100 episodes, policy mean; the random obstacle phase makes the
//! episodes differ). The pre-trained networks and the `t_map_1` runs are taken from
//! `results/static_maps/` when `static_maps` has been run with the same mode, and made here otherwise.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use mapless::config::{method_slug, DataConfig, ExperimentConfig, RunSpec, TrainConfig};
use mapless::report::claims;
use mapless::report::stats::{fmt_rate_ci, rate_ci};
use mapless::report::{fmt_iterations, fmt_rate, table_rows};
use mapless::run::cache::{ensure_mn_data, ensure_pretrained};
use mapless::run::{finished_run, run_experiment, run_one, ExampleArgs};
use mapless::train::evaluate_both;
use navsim::render::{episode_gif, Frame, MapFigure};
use shaping::RewardKind;

/// The dynamic-map experiments of §6.2: Table 4 and Fig. 15.
#[derive(Parser)]
struct Args {
    #[command(flatten)]
    run: ExampleArgs,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    mapless::init_runtime();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .init();
    let Args { run } = Args::parse();
    let out = run.out_dir("dynamic_map");
    let world = run.world_section();
    let (dynamic, t1) = (run.map("dynamic_map"), run.map("t_map_1"));
    // static_maps' output with the same choices, whose T-MAP 1 policies it reuses
    let static_out = run.default_out("static_maps");
    let seeds = run.seeds_for(RewardKind::Er);
    let started = Instant::now();
    let scale = format!("{:?}", run.scale()).to_lowercase();
    println!("dynamic_map ({scale}): {dynamic}, seeds 0..{}, output {}", seeds.len(), out.display());

    // Pre-data set and pre-trained networks: shared with static_maps when it has run.
    let data_prefix = PathBuf::from("data/pre_dataset");
    let data = ensure_mn_data(&data_prefix)?;
    // `results/pretrain` is shared with static_maps and pretrain_mn; --smoke reuses static_maps'
    // tiny networks when it has made them.
    let (plan, mut pretrain_dir) = run.pretraining(&out);
    if run.smoke && static_out.join("pretrain/mn.safetensors").exists() {
        pretrain_dir = static_out.join("pretrain");
    }
    let pre = ensure_pretrained(&pretrain_dir, &data, plan)?;
    println!("pre-trained networks: {}", pretrain_dir.display());

    let mut train = TrainConfig { world: world.clone(), ..TrainConfig::default() };
    train.mn.checkpoint = pre.mn.clone();
    train.caml.checkpoint = pre.caml.clone();
    // The paper gives CAML "positive samples of static maps" here, not expert runs past the obstacle.
    train.caml.demonstrations_map = Some(t1.clone());
    let episodes = run.apply_scale(&mut train);
    println!("budget per run: {}", mapless::run::budget_text(&train));
    let ExampleArgs { publish, jobs, .. } = run;
    let methods = vec![RewardKind::ErMnr, RewardKind::ErCaml, RewardKind::Er];
    let experiment = ExperimentConfig {
        name: "dynamic_map".into(),
        maps: vec![dynamic.clone()],
        methods: methods.clone(),
        seeds: seeds.clone(),
        output: Some(out.join("runs")),
        jobs,
        data: DataConfig { pre_dataset: data_prefix.clone() },
        train: train.clone(),
    };
    experiment.validate("dynamic_map")?;
    let t0 = Instant::now();
    let summaries = run_experiment(&experiment)?;
    let training_seconds = t0.elapsed().as_secs_f64();
    let rows = table_rows(&summaries, std::slice::from_ref(&dynamic), &methods);

    // The t_map_1 policies: reuse static_maps' runs, or train them here.
    let mut transfer_rows = Vec::new();
    for method in [RewardKind::ErMnr, RewardKind::ErCaml] {
        let mut rates = Vec::new();
        for &seed in &seeds {
            let shared = static_out.join("runs").join(&t1).join(method_slug(method)).join(format!("seed_{seed}"));
            let dir = if finished_run(&shared)?.is_some() {
                shared
            } else {
                let spec = RunSpec {
                    map: t1.clone(),
                    method,
                    seed,
                    dir: out.join("t_map_1_runs").join(method_slug(method)).join(format!("seed_{seed}")),
                };
                run_one(&spec, &train, Some(&data), true, &mut |_| {})?;
                spec.dir
            };
            let agent = ppo::PpoAgent::load(dir.join("policy"))?;
            let (sampled, mean) = evaluate_both(&agent, &dynamic, world.as_ref(), episodes, 20_000 + 1000 * seed)?;
            rates.push((sampled.success_rate, mean.success_rate));
        }
        transfer_rows.push((method, rates));
    }

    // Table 4. The paper's metric (the maximum over training windows of the stochastic training
    // policy) and the protocol's evaluation (the final policy, 100 episodes per seed, sampled
    // actions and the policy mean) are different statistics: separate, labelled columns.
    let tables = out.join("tables");
    let mut md = String::from(
        "| | training-window maximum (paper's metric), mean of runs | average training iterations | evaluation, stochastic policy [95 % CI] | evaluation, mean action [95 % CI] |\n|---|---|---|---|---|\n",
    );
    let mut csv_rows: Vec<Vec<String>> = Vec::new();
    // the bootstrap seed of every CI in the reports, so a claim and its table row agree
    let ci_seed = 0;
    for (_, method, s) in &rows {
        let runs: Vec<&mapless::run::RunSummary> = summaries.iter().filter(|r| r.spec.method == *method).collect();
        let sampled: Vec<f64> = runs.iter().filter_map(|r| r.eval_stochastic.as_ref().map(|e| e.success_rate)).collect();
        let mean: Vec<f64> = runs.iter().map(|r| r.eval.success_rate).collect();
        let (sampled_ci, mean_ci) = (rate_ci(&sampled, ci_seed)?, rate_ci(&mean, ci_seed)?);
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            method.label(),
            fmt_rate(s.mean_max_success_rate),
            fmt_iterations(s.mean_training_iterations),
            fmt_rate_ci(&sampled_ci),
            fmt_rate_ci(&mean_ci)
        ));
        csv_rows.push(vec![
            method.label().to_string(),
            dynamic.clone(),
            s.mean_max_success_rate.to_string(),
            s.mean_training_iterations.map(|v| v.to_string()).unwrap_or_default(),
            sampled_ci.point.to_string(),
            mean_ci.point.to_string(),
            s.runs.to_string(),
        ]);
    }
    for (method, per_seed) in &transfer_rows {
        let sampled: Vec<f64> = per_seed.iter().map(|r| r.0).collect();
        let mean: Vec<f64> = per_seed.iter().map(|r| r.1).collect();
        let (sampled_ci, mean_ci) = (rate_ci(&sampled, ci_seed)?, rate_ci(&mean, ci_seed)?);
        md.push_str(&format!(
            "| {} trained in {t1} (no updates) | / | untrained | {} | {} |\n",
            method.label(),
            fmt_rate_ci(&sampled_ci),
            fmt_rate_ci(&mean_ci)
        ));
        csv_rows.push(vec![
            format!("{} trained in {t1}", method.label()),
            t1.clone(),
            String::new(),
            String::new(),
            sampled_ci.point.to_string(),
            mean_ci.point.to_string(),
            per_seed.len().to_string(),
        ]);
    }
    md.push_str(&format!("\nEvaluations: {episodes} episodes per seed and mode, the same reset seeds for both modes.\n"));
    let header = [
        "row",
        "trained_on",
        "training_window_max_success_rate",
        "training_iterations",
        "eval_stochastic_success_rate",
        "eval_mean_action_success_rate",
        "runs",
    ];
    let csv = mapless::output::csv_text(&header, csv_rows);
    std::fs::create_dir_all(&tables)?;
    let inputs = mapless::provenance::dataset_and_networks(&data_prefix, &[("pre-trained MN", &pre.mn), ("meta-trained CAML", &pre.caml)]);
    mapless::output::write(tables.join("provenance.md"), mapless::provenance::provenance_markdown(&inputs)?.as_bytes())?;
    // C6's per-run table (the dynamic-map runs; C7's is table4_transfer_runs.csv).
    mapless::output::write(tables.join("runs.csv"), mapless::report::runs_csv(&summaries, &[], |_| Vec::new()).as_bytes())?;
    mapless::output::write(tables.join("table4.md"), md.as_bytes())?;
    mapless::output::write(tables.join("table4.csv"), csv.as_bytes())?;
    println!("\nTable 4:\n{md}");
    let (seeds_ref, t1_ref) = (&seeds, &t1);
    let per_seed = transfer_rows.iter().flat_map(|(method, rates)| {
        seeds_ref.iter().zip(rates).map(move |(seed, (sampled, mean))| {
            vec![method.label().to_string(), t1_ref.clone(), seed.to_string(), sampled.to_string(), mean.to_string(), episodes.to_string()]
        })
    });
    let header = ["method", "trained_on", "seed", "eval_stochastic_success_rate", "eval_mean_action_success_rate", "episodes"];
    mapless::output::write(tables.join("table4_transfer_runs.csv"), mapless::output::csv_text(&header, per_seed).as_bytes())?;

    // C6 and C7 of docs/PROTOCOL.md; with static_maps' C1–C5 (same set-up) they complete Holm's family.
    let eval_of = |method: RewardKind| -> Vec<f64> {
        summaries.iter().filter(|r| r.spec.method == method).filter_map(|r| r.eval_stochastic.as_ref().map(|e| e.success_rate)).collect()
    };
    let (mnr, caml, er) = (eval_of(RewardKind::ErMnr), eval_of(RewardKind::ErCaml), eval_of(RewardKind::Er));
    let transfer_of = |method: RewardKind| -> Vec<f64> {
        transfer_rows.iter().filter(|(m, _)| *m == method).flat_map(|(_, r)| r.iter().map(|x| x.0)).collect()
    };
    let mine = vec![
        claims::higher_success_claim(
            "C6a",
            format!("on {dynamic}, ER+MNR succeeds more than ER+CAML"),
            ("ER+MNR", &mnr),
            ("ER+CAML", &caml),
            0,
        )?,
        claims::higher_success_claim("C6b", format!("on {dynamic}, ER+CAML succeeds more than ER"), ("ER+CAML", &caml), ("ER", &er), 0)?,
        claims::higher_success_claim(
            "C7",
            format!("on {dynamic}, ER+MNR trained on {t1} beats ER+CAML trained on {t1} (no updates)"),
            ("ER+MNR", &transfer_of(RewardKind::ErMnr)),
            ("ER+CAML", &transfer_of(RewardKind::ErCaml)),
            0,
        )?,
    ];
    mapless::output::write(tables.join("claims.csv"), claims::claims_csv(&mine)?.as_bytes())?;
    let static_claims = static_out.join("tables/claims.csv");
    let all = if static_claims.exists() {
        println!("with static_maps' claims from {}", static_claims.display());
        claims::merge(&[claims::read_claims_csv(&static_claims)?, mine])
    } else {
        mine
    };
    let verdicts = claims::verdicts_markdown(&all)?;
    mapless::output::write(tables.join("verdicts.md"), verdicts.as_bytes())?;
    println!("\nClaims (docs/PROTOCOL.md):\n{verdicts}");

    // Fig. 15: a success and a failure of the dynamic-map ER+MNR policy (seed 0) against the obstacle.
    let figures = out.join("figures");
    let policy_dir = out.join("runs").join(&dynamic).join(method_slug(RewardKind::ErMnr)).join("seed_0/policy");
    let agent = ppo::PpoAgent::load(&policy_dir)?;
    let map = navsim::builtin::map(&dynamic)?;
    let config = navsim::EnvConfig::for_map(&map);
    let mut found: [Option<(u64, Vec<Frame>)>; 2] = [None, None];
    for seed in 0..200u64 {
        let episode = mapless::rollout::policy_episode(&agent, &dynamic, 30_000 + seed, false)?;
        let slot = if episode.arrived() { 0 } else { 1 };
        if found[slot].is_none() {
            found[slot] = Some((30_000 + seed, episode.frames()));
        }
        if found.iter().all(Option::is_some) {
            break;
        }
    }
    for (slot, name) in [(0, "success"), (1, "failure")] {
        match &found[slot] {
            Some((seed, frames)) => draw_episode(&map, &config, frames, *seed, name, &figures)?,
            None => println!("Fig. 15: no {name} in 200 episodes (reset seeds 30000..30199)"),
        }
    }

    let total = started.elapsed().as_secs_f64();
    let timing = format!("training sweep {training_seconds:.0} s, whole example {total:.0} s ({:.1} min), jobs {jobs}\n", total / 60.0);
    mapless::output::write(tables.join("wall_time.txt"), timing.as_bytes())?;
    println!("{timing}");
    if let Some(dir) = publish {
        mapless::report::publish(&out, &dir)?;
        println!("published figures and tables to {}", dir.display());
    }
    Ok(())
}

fn draw_episode(
    map: &navsim::Map,
    config: &navsim::EnvConfig,
    frames: &[Frame],
    seed: u64,
    name: &str,
    figures: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let poses: Vec<navsim::Pose> = frames.iter().map(|f| f.pose).collect();
    let last = frames.last().unwrap();
    MapFigure::new(map)
        .title(format!("Fig. 15 ({name}): ER+MNR, reset seed {seed}, {} steps", frames.len() - 1))
        .trajectory(&poses, "robot")
        .robot(last.pose)
        .movers_at(Some(last.obstacle_clock))
        .save(figures.join(format!("fig15_{name}.png")))?;
    episode_gif(figures.join(format!("fig15_{name}.gif")), map, &config.laser, frames, 150, &format!("{name}, seed {seed}"))?;
    println!("Fig. 15 ({name}): reset seed {seed}, {} steps -> {}", frames.len() - 1, figures.join(format!("fig15_{name}.png")).display());
    Ok(())
}

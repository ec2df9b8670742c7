//! Issue 40's registered comparison, "Mover v1" (docs/studies/mover.md): train ER arms that differ
//! only in what the policy observes, then tabulate S, the final evaluation's end states (with the
//! mover, with walls, time-outs, SPL) beside the A* + DWA expert on the same resets, the
//! registration's claims M1–M3 and N1–N3, and the issue's 85 % target.
//!
//! ```text
//! cargo run --release --example mover_observation -- --claims --ledger docs/results/mover_v1/runs.csv [--arms dyn_] [--shard i/n]
//! cargo run --release --example mover_observation -- --analyse --claims --ledger docs/results/mover_v1/runs.csv
//! cargo run --release --example mover_observation -- --smoke --out /tmp/m   # seconds: two arms, tiny networks (the tests)
//! ```
//!
//! The arms are the configs in `--configs` whose names start with `--prefix` (default
//! `assets/experiments/mover/mover_v1_*.ron`, without the gen-v1 benchmark definitions
//! `mover_v1_gen_*`, which `mapless benchmark` runs); each name says its map and observation and
//! is checked against the config ([`mapless::report::mover::MoverArm`]). As `shaping_weight`,
//! finished runs are skipped, `--shard i/n` splits each config's runs, and `--ledger runs.csv`
//! keeps one row per finished run (S and the marks), beside it `ends.csv` (the final evaluation's
//! end states); a run made again must reproduce both rows. It writes, in `OUT` (default
//! `results/mover_observation`): `arms.md`, `runs.csv`, `ends.csv` and `provenance.md`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use mapless::config::{map_label, RunSpec};
use mapless::report::ceiling::{self, MarkedRun, Settings};
use mapless::report::mover::{self, MoverArm, RunEnd};
use mapless::run::{parse_shard, run_experiment_specs, shard_runs};

/// Train the observation arms and decide the registered claims.
#[derive(Parser)]
struct Args {
    /// Where the arms' configs are.
    #[arg(long, default_value = "assets/experiments/mover")]
    configs: PathBuf,
    /// The study's configs are the files whose names start with this (the arms' labels are the rest).
    #[arg(long, default_value = "mover_v1_")]
    prefix: String,
    /// Only train and tabulate the arms whose labels start with this (`dyn_`, `t1_`, `explore_`);
    /// the ledgers keep every arm's rows.
    #[arg(long, default_value = "")]
    arms: String,
    /// Where the analysis goes (default `results/mover_observation`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Only analyse the finished runs; train nothing.
    #[arg(long)]
    analyse: bool,
    /// Two dynamic-map arms (the paper's observation and the mover slot), one seed, tiny networks,
    /// 4096 env steps, 10 evaluation episodes: for the tests.
    #[arg(long)]
    smoke: bool,
    /// Only shard i of n of each config's runs (run k belongs to shard k mod n).
    #[arg(long, value_name = "i/n")]
    shard: Option<String>,
    /// Runs in parallel (overrides the configs' `jobs`).
    #[arg(long)]
    jobs: Option<usize>,
    /// Decide the registration's claims M1–M3 and N1–N3.
    #[arg(long)]
    claims: bool,
    /// A ledger of finished runs (`runs.csv` as this example writes it; `ends.csv` beside it): its
    /// runs are not trained again, a local run of the same seed must reproduce its rows, and the
    /// merged tables are written back.
    #[arg(long)]
    ledger: Option<PathBuf>,
    /// gen-v1's hard level, one folder per observation as `mapless benchmark … --publish DIR/ARM`
    /// writes it (`docs/results/mover_v1/gen`): adds each arm's test success and its difference
    /// from the paper's observation over the same maps (the benchmark's crossed bootstrap), reported
    /// without a verdict.
    #[arg(long, value_name = "DIR")]
    gen: Option<PathBuf>,
}

/// The provenance's inputs: (what, path).
type Inputs = Vec<(String, PathBuf)>;

/// gen-v1's hard level per observation (`DIR/ARM/{benchmark.ron, scores.csv}`), beside the paper
/// observation's arm and the expert, with the inputs for the provenance.
fn gen_markdown(dir: &std::path::Path) -> Result<(String, Inputs), Box<dyn std::error::Error>> {
    use mapless::benchmark::summary::{self, SuccessMatrix};
    use mapless::benchmark::{score, BenchmarkDef};
    let mut arms = Vec::new();
    for name in ["paper", "past_scans_3", "scan_difference", "movers_1"] {
        let (def_path, scores_path) = (dir.join(name).join("benchmark.ron"), dir.join(name).join("scores.csv"));
        if scores_path.exists() {
            let def = BenchmarkDef::load(&def_path.display().to_string())?;
            arms.push((name, def, score::read_scores_csv(&scores_path)?, scores_path));
        }
    }
    let Some(base) = arms.iter().position(|a| a.0 == "paper") else {
        return Err(format!("{}: no `paper/scores.csv`, the arm the others are compared with", dir.display()).into());
    };
    let (_, def, base_scores, base_path) = &arms[base];
    let levels: Vec<&str> = def.levels.iter().map(|l| l.name.as_str()).collect();
    let resamples = def.score.resamples;
    let baseline = SuccessMatrix::read(&base_path.display().to_string(), base_scores, "er", &levels)?;
    let pct = |i: &rlstats::Interval| format!("{:.1} % [{:.1}, {:.1}]", 100.0 * i.point, 100.0 * i.lo, 100.0 * i.hi);
    let points = |i: &rlstats::Interval| format!("{:+.1} [{:+.1}, {:+.1}]", 100.0 * i.point, 100.0 * i.lo, 100.0 * i.hi);
    let mut md = format!(
        "\n**gen-v1's hard level** (levels {levels:?}, the generated test maps; reported, no verdict): ER's test success per \
         observation, each arm its own `mapless benchmark` run over the same maps; 95 % crossed-bootstrap CIs over training seeds \
         and test maps ({resamples} resamples, seed {}), the difference paired by map.\n\n\
         | observation | seeds × maps | test success [95 % CI] | minus the paper observation's, points [95 % CI] |\n|---|---|---|---|\n",
        summary::BOOTSTRAP_SEED
    );
    for (name, _, scores, path) in &arms {
        let m = if *name == "paper" { baseline.clone() } else { SuccessMatrix::read(&path.display().to_string(), scores, "er", &levels)? };
        let diff = if *name == "paper" { "–".to_string() } else { points(&m.minus(&baseline, resamples)?) };
        md.push_str(&format!("| {name} | {} × {} | {} | {diff} |\n", m.rows.len(), m.items.len(), pct(&m.ci(resamples)?)));
    }
    // the expert, if the benchmark scored it
    if base_scores.iter().any(|r| r.controller == score::EXPERT) {
        let expert = SuccessMatrix::read(&base_path.display().to_string(), base_scores, score::EXPERT, &levels)?;
        let ci = pct(&expert.ci(resamples)?);
        md.push_str(&format!("| the A* + DWA expert (same maps and resets) | 1 × {} | {ci} | |\n", expert.items.len()));
    }
    let inputs = arms.iter().map(|a| ("gen-v1 scores".to_string(), a.3.clone())).collect();
    Ok((md, inputs))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    mapless::init_runtime();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .init();
    let args = Args::parse();
    let started = Instant::now();
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("results/mover_observation"));
    // v4's marks and S; the exploratory 1M-step arms add two marks
    let settings = if args.smoke {
        Settings::reduced(4096)
    } else {
        let mut s = Settings::protocol();
        s.marks.extend([500_000, 1_000_000]);
        s
    };

    // 1. The arms, from their configs (names checked against what they do).
    let mut arms = mover::load_arms(&args.configs, &args.prefix)?;
    arms.retain(|a| a.label.starts_with(&args.arms));
    if arms.is_empty() {
        return Err(format!("{}: no arm of {}*.ron is labelled {}…", args.configs.display(), args.prefix, args.arms).into());
    }
    if args.smoke {
        arms.retain(|a| a.registered() && a.map == "dynamic_map_v2" && ["paper", "movers_1"].contains(&a.observation.as_str()));
    }
    for arm in arms.iter_mut() {
        let config = &mut arm.config;
        if args.smoke {
            config.output = Some(out.join(&config.name));
            config.seeds = vec![5000];
            config.train.max_env_steps = Some(settings.budget);
            config.train.policy_marks = settings.marks.clone();
            config.train.eval.episodes = 10;
            config.train.ppo.hidden = vec![16, 16];
        }
        if let Some(jobs) = args.jobs {
            config.jobs = jobs.max(1);
        }
    }

    // 2. The ledgers: the marks (`runs.csv`) and the end states (`ends.csv` beside it).
    let every_arm = mover::load_arms(&args.configs, &args.prefix)?;
    let labels: Vec<&str> = every_arm.iter().map(|a| a.label.as_str()).collect();
    let ends_path = args.ledger.as_ref().map(|p| p.with_file_name("ends.csv"));
    let ledger = match &args.ledger {
        Some(path) if path.exists() => ceiling::read_ledger_of(path, &settings, &labels, "an arm of these configs")?,
        _ => Vec::new(),
    };
    let ledger_ends = match &ends_path {
        Some(path) if path.exists() => mover::read_ends(path, &labels)?,
        _ => Vec::new(),
    };
    let in_ledger =
        |arm: &MoverArm, spec: &RunSpec| ledger.iter().any(|r| r.arm == arm.label && r.map == map_label(&spec.map) && r.seed == spec.seed);

    // 3. Train (finished runs, and the ledger's, are skipped).
    if !args.analyse {
        let shard = args.shard.as_deref().map(parse_shard).transpose()?;
        for arm in &arms {
            let specs: Vec<RunSpec> = shard_runs(&arm.config, shard).into_iter().filter(|s| !in_ledger(arm, s)).collect();
            let t0 = Instant::now();
            let done = run_experiment_specs(&arm.config, &specs, false)?;
            println!("{} ({}): {} runs in {:.0} s", arm.label, arm.config.name, done.len(), t0.elapsed().as_secs_f64());
        }
    }

    // 4. Every finished run, here or in the ledgers.
    let (mut runs, mut ends): (Vec<MarkedRun>, Vec<RunEnd>) = (Vec::new(), Vec::new());
    let mut missing = 0;
    for arm in &arms {
        let (local, _) = ceiling::labelled_runs(&arm.label, arm.config.methods[0], &arm.config)?;
        let ours: Vec<MarkedRun> = ledger.iter().filter(|r| r.arm == arm.label).cloned().collect();
        let mut these = ceiling::merge_ledger(local, &ours)?;
        // The config's run order, whichever runs are on disk: the bootstrap's resampling order.
        ceiling::in_run_order(&mut these, &ceiling::run_order(&arm.config));
        missing += arm.config.runs().len().saturating_sub(these.len());
        runs.extend(these);
        let our_ends: Vec<RunEnd> = ledger_ends.iter().filter(|r| r.arm == arm.label).cloned().collect();
        let mut these_ends = mover::merge_ends(mover::local_ends(arm)?, &our_ends, ends_path.as_deref().unwrap_or(&out))?;
        ceiling::in_run_order_by(&mut these_ends, &ceiling::run_order(&arm.config), |e| (e.map.as_str(), e.seed));
        ends.extend(these_ends);
    }
    let others: Vec<MarkedRun> = ledger.iter().filter(|r| !arms.iter().any(|a| a.label == r.arm)).cloned().collect();

    // 5. The expert on each map's resets (every arm of a map shares them: same world, episodes, seed).
    let mut experts = Vec::new();
    for arm in &arms {
        if experts.iter().any(|(m, _)| m == &arm.map) {
            continue;
        }
        let e = &arm.config.train.eval;
        let x = mapless::train::evaluate_expert_on_maps(&arm.config.maps, arm.config.train.world.as_ref(), e.episodes, e.seed)?;
        experts.push((arm.map.clone(), x));
    }

    let mut md = String::new();
    if args.smoke {
        md.push_str("**A smoke run: tiny networks and budgets, not Mover v1.**\n\n");
    }
    if missing > 0 {
        md.push_str(&format!("**{missing} runs are not finished;** the tables use the runs in.\n\n"));
    }
    md.push_str(&format!(
        "S: a run's mean deterministic success over the marks {:?} (the policy mean on the fixed resets); 95 % bootstrap CIs over \
         runs ({} resamples, seed {}).\n",
        settings.statistic_marks,
        mapless::report::stats::RESAMPLES,
        settings.bootstrap_seed
    ));
    md.push_str(&mover::arms_markdown(&arms, &runs, &ends, &experts, &settings)?);
    md.push_str(&mover::target_markdown(&arms, &runs, &settings)?);
    if args.claims {
        md.push_str(&mover::claims_markdown(&mover::decide_claims(&runs, &settings)?));
        md.push_str(&mover::reported_differences_markdown(&runs, &settings)?);
    }
    let mut inputs: Inputs = arms.iter().map(|a| ("config".to_string(), a.path.clone())).collect();
    if let Some(dir) = &args.gen {
        let (gen_md, gen_inputs) = gen_markdown(dir)?;
        md.push_str(&gen_md);
        inputs.extend(gen_inputs);
    }

    std::fs::create_dir_all(&out)?;
    let write = |path: PathBuf, text: &str| mapless::output::write(&path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()));
    write(out.join("arms.md"), &md)?;
    let mut all = runs.clone();
    all.extend(others);
    // The ledger's rows keep their order and new rows go at its end: a ledger commit adds lines.
    ceiling::in_ledger_order(&mut all, &ledger);
    let table = ceiling::runs_csv(&all, &settings)?;
    // Likewise the end states: the ledger's rows (every arm's) first, new ones after.
    let mut all_ends: Vec<RunEnd> = ledger_ends.clone();
    all_ends.extend(ends.iter().filter(|e| !ledger_ends.iter().any(|l| l.arm == e.arm && l.map == e.map && l.seed == e.seed)).cloned());
    let ends_table = mover::ends_csv(&all_ends)?;
    write(out.join("runs.csv"), &table)?;
    write(out.join("ends.csv"), &ends_table)?;
    if let (Some(path), Some(ends_path)) = (&args.ledger, &ends_path) {
        // Rewritten only when a row was added, so `--analyse` leaves unchanged ledgers alone.
        for (p, text) in [(path, &table), (ends_path, &ends_table)] {
            if std::fs::read_to_string(p).ok().as_deref() != Some(text.as_str()) {
                write(p.clone(), text)?;
            }
        }
    }
    write(out.join("provenance.md"), &mapless::provenance::provenance_markdown(&inputs)?)?;
    println!("\n{md}");
    println!("wrote {}/{{arms.md, runs.csv, ends.csv, provenance.md}} in {:.0} s", out.display(), started.elapsed().as_secs_f64());
    Ok(())
}

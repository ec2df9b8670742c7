//! Protocol v3 end to end (docs/PROTOCOL.md, "Protocol v3"; the ceiling issue): train its arms,
//! then decide its claims V1–V6, estimate the recovery ratio R, and tabulate every arm.
//!
//! ```text
//! cargo run --release --example shaping_ceiling               # the protocol: 7 arms × 2 maps × 20 seeds, 200k env steps each, and its extensions
//! cargo run --release --example shaping_ceiling -- --analyse  # only the analysis of the runs already in
//! cargo run --release --example shaping_ceiling -- --quick    # a demonstration: the primary arms, 3 seeds, 50k env steps
//! cargo run --release --example shaping_ceiling -- --smoke --out /tmp/c   # seconds: tiny networks (the tests)
//! cargo run --release --example shaping_ceiling -- --ledger docs/results/protocol_v3/runs.csv  # with the committed runs
//! ```
//!
//! A run directory holds megabytes (logs, checkpoints, the policy at every mark), so the protocol's
//! finished runs are committed as one row each in a ledger, `docs/results/protocol_v3/runs.csv`.
//! With `--ledger` its runs are not trained again and count in the analysis; a run finished here
//! that the ledger also holds must reproduce its row (the same policy sha256 and marks), and the
//! merged table is written back, so a later session or machine goes on where the last one stopped.
//!
//! The protocol's arms are its committed experiment configs, `assets/experiments/protocol_v3/protocol_v3_*.ron`,
//! trained as `mapless train --config` trains them: finished runs are skipped, so the example
//! resumes where it stopped, and `--shard i/n` splits the runs across machines or sessions (run
//! `--analyse` once every shard is in). The networks are made on demand as the configs expect:
//! the Pre-data set (`data/pre_dataset`, seed 2020), the pre-trained MN (`results/pretrain`) and
//! the random-weight MN (`results/pretrain_random`: the same with 0 iterations).
//!
//! The full run also trains and analyses the arms added after v3, each in its own Holm family:
//! issue 27's learned cost-to-go on the T-MAPs (claims W1, W2) and v3 on the dynamic map under
//! learner S (claims D1–D4; configs `protocol_v3_dyn_*`, the T-MAP arms' labels on
//! `dynamic_map_v2`), with the exploratory R of every potential on every map.
//!
//! `--quick` runs the six arms of the primary family with seeds 1000–1002 for 50k env steps
//! (marks 25k and 50k; S is their mean, the committed statistic the 50k mark) into
//! `results/shaping_ceiling_quick/`. Its verdicts are a demonstration, never the protocol's.
//!
//! It writes, in `OUT` (default `results/shaping_ceiling`):
//! - `verdicts.md`: each claim's test under S and under the committed statistic, Holm within each
//!   family, the verdicts, and R with its bootstrap CI;
//! - `arms.md`: each arm's success per mark (mean, CI, IQM), S, the runs stuck at 0 %, the end
//!   states, the Kaplan–Meier median of the first mark at ≥ 90 %, and the median wall time;
//! - `runs.csv`: one row per run (S, every mark, end state, wall time, the policy's sha256);
//! - `curves.png`: success against env steps with 95 % bootstrap bands, and the Kaplan–Meier curves;
//! - `provenance.md`: the commit, and the sha256 of the configs, the Pre-data set and the networks.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use mapless::config::{map_label, ExperimentConfig, RunSpec};
use mapless::report::ceiling::{self, Arm, MarkedRun, Settings, ARMS, ARMS_WITH_EXTENSIONS, DYNAMIC_ARMS, PRIMARY_ARMS};
use mapless::report::figures::save_panels;
use mapless::run::cache::ProtocolNetworks;
use mapless::run::{parse_shard, run_experiment_specs, shard_runs};

/// Protocol v3: train its arms, decide its claims, estimate R.
#[derive(Parser)]
struct Args {
    /// Where the committed configs are.
    #[arg(long, default_value = "assets/experiments/protocol_v3")]
    configs: PathBuf,
    /// Where the analysis goes (default `results/shaping_ceiling`, `_quick` with `--quick`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Only analyse the finished runs; train nothing.
    #[arg(long)]
    analyse: bool,
    /// The primary arms with 3 seeds for 50k env steps: a demonstration, not the protocol.
    #[arg(long, conflicts_with = "smoke")]
    quick: bool,
    /// Tiny networks, 2 seeds, one map, 4096 env steps, 10 evaluation episodes: for the tests.
    #[arg(long)]
    smoke: bool,
    /// Only shard i of n of each config's runs (run k belongs to shard k mod n).
    #[arg(long, value_name = "i/n")]
    shard: Option<String>,
    /// Runs in parallel (overrides the configs' `jobs`).
    #[arg(long)]
    jobs: Option<usize>,
    /// A ledger of finished runs (a `runs.csv` this example wrote, e.g. the committed
    /// `docs/results/protocol_v3/runs.csv`): its runs are not trained again and count in the
    /// analysis, a local run of the same seed must reproduce its row, and the merged table is
    /// written back to it.
    #[arg(long)]
    ledger: Option<PathBuf>,
    /// Table 3 under learner S (docs/PROTOCOL.md, "v3's Table 3 transfer"): evaluate the final
    /// T-MAP 1 v2 policies of the S arms found here on the GT-MAPs (each checked against its
    /// ledger row), decide X1–X3, write `OUT/transfer/`; trains nothing.
    #[arg(long, requires = "ledger", conflicts_with_all = ["quick", "smoke"])]
    transfer: bool,
}

/// The six configs behind the arms, each loaded once, in the order of [`ARMS`].
fn config_names(arms: &[Arm]) -> Vec<&'static str> {
    let mut names: Vec<&'static str> = Vec::new();
    for arm in arms {
        if !names.contains(&arm.config) {
            names.push(arm.config);
        }
    }
    names
}

/// `--transfer`: every S arm's T-MAP 1 v2 runs found here, their final policies on the GT-MAPs.
fn transfer(configs: &[(PathBuf, ExperimentConfig)], ledger: &[MarkedRun], out: &Path) -> Result<(), Box<dyn std::error::Error>> {
    use mapless::report::transfer::{self, TransferRow, EPISODES, GT_MAPS, RESET_SEED, TRANSFER_ARMS};
    let started = Instant::now();
    let mut rows = Vec::new();
    for label in TRANSFER_ARMS {
        let arm = ARMS_WITH_EXTENSIONS.iter().find(|a| a.label == label).expect("every transfer arm is an arm");
        let (_, config) = configs.iter().find(|(_, c)| c.name == arm.config).expect("every arm's config is loaded");
        let (done, _) = mapless::run::collect_finished(config)?;
        for run in done.iter().filter(|r| r.spec.method == arm.method && map_label(&r.spec.map) == "t_map_1_v2") {
            let weights = run.spec.dir.join("policy").join("weights.safetensors");
            let sha = mapless::provenance::sha256_file(&weights)?;
            let row = ledger.iter().find(|r| r.arm == label && r.map == "t_map_1_v2" && r.seed == run.spec.seed);
            match row {
                Some(r) if r.policy_sha256 == sha => {}
                _ => {
                    return Err(format!(
                        "{}: its policy {sha} is not the ledger's row for {label} seed {}",
                        weights.display(),
                        run.spec.seed
                    )
                    .into())
                }
            }
            let agent = ppo::PpoAgent::load(run.spec.dir.join("policy"))?;
            for map in GT_MAPS {
                let e = mapless::train::evaluate_in(&agent, map, config.train.world.as_ref(), EPISODES, false, RESET_SEED)?;
                rows.push(TransferRow {
                    arm: label.to_string(),
                    map: map.to_string(),
                    seed: run.spec.seed,
                    success: e.success_rate,
                    policy_sha256: sha.clone(),
                });
            }
        }
        println!("{label}: {} runs evaluated", rows.iter().filter(|r| r.arm == label).count() / GT_MAPS.len());
    }
    let outcomes = transfer::transfer_claims(&rows)?;
    let md = transfer::transfer_markdown(&rows, &outcomes)?;
    let dir = out.join("transfer");
    std::fs::create_dir_all(&dir)?;
    mapless::output::write(dir.join("transfer.csv"), transfer::transfer_csv(&rows).as_bytes())?;
    mapless::output::write(dir.join("transfer.md"), md.as_bytes())?;
    println!("\n{md}\nwrote {}/{{transfer.csv, transfer.md}} in {:.0} s", dir.display(), started.elapsed().as_secs_f64());
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    mapless::init_runtime();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .init();
    let args = Args::parse();
    let started = Instant::now();
    let reduced = args.quick || args.smoke;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(if args.quick { "results/shaping_ceiling_quick" } else { "results/shaping_ceiling" }));
    // The full run adds issue 27's arm and the dynamic map's (their own families; they never count
    // as v3's missing runs).
    let arms: Vec<Arm> = if reduced {
        ARMS.iter().copied().filter(|a| PRIMARY_ARMS.contains(&a.label)).collect()
    } else {
        ARMS_WITH_EXTENSIONS.iter().chain(&DYNAMIC_ARMS).copied().collect()
    };
    let settings = Settings::for_example(args.smoke, args.quick);

    // 1. The networks the configs name, made if missing (deterministic: the protocol's files).
    let networks = ProtocolNetworks::ensure(args.smoke, &out)?;
    let (data_prefix, pretrained, random) = (&networks.data_prefix, &networks.pretrained, &networks.random);
    println!("networks: pre-trained MN {}, random MN {}", pretrained.mn.display(), random.mn.display());
    // Issue 27's learned cost-to-go (the full run only; `mapless cost-to-go`'s defaults).
    let cost_to_go = if reduced {
        None
    } else {
        let summary =
            mapless::train::cost_to_go::train_cost_to_go(&mapless::train::CostToGoPlan::default(), Path::new("results/cost_to_go"), false)?;
        println!("cost-to-go: {}", summary.checkpoint.display());
        Some(summary.checkpoint)
    };

    // 2. The arms' configs: the committed ones, or the reduced budget of --quick / --smoke.
    let mut configs: Vec<(PathBuf, ExperimentConfig)> = Vec::new();
    for name in config_names(&arms) {
        let path = args.configs.join(format!("{name}.ron"));
        let mut config = ExperimentConfig::load(&path)?;
        if reduced {
            config.output = Some(out.join(&config.name));
            config.seeds = if args.smoke { vec![1000, 1001] } else { vec![1000, 1001, 1002] };
            config.train.max_env_steps = Some(settings.budget);
            config.train.policy_marks = settings.marks.clone();
        }
        if args.smoke {
            config.maps.truncate(1);
            config.train.eval.episodes = 10;
            // The smoke's tiny networks, in place of the protocol's.
            networks.substitute(&mut config);
        }
        if let Some(jobs) = args.jobs {
            config.jobs = jobs.max(1);
        }
        configs.push((path, config));
    }

    // 3. Train (finished runs, and the ledger's, are skipped).
    let ledger = match &args.ledger {
        Some(path) if path.exists() => ceiling::read_ledger(path, &settings)?,
        _ => Vec::new(),
    };
    if args.transfer {
        return transfer(&configs, &ledger, &out);
    }
    if !args.analyse {
        let shard = args.shard.as_deref().map(parse_shard).transpose()?;
        for (path, config) in &configs {
            let in_ledger = |spec: &RunSpec| {
                ledger.iter().any(|r| {
                    r.map == map_label(&spec.map)
                        && r.seed == spec.seed
                        && arms.iter().any(|a| a.label == r.arm && a.config == config.name && a.method == spec.method)
                })
            };
            let specs: Vec<RunSpec> = shard_runs(config, shard).into_iter().filter(|spec| !in_ledger(spec)).collect();
            let t0 = Instant::now();
            let done = run_experiment_specs(config, &specs, false)?;
            println!(
                "{}: {} runs in {:.0} s (into {})",
                path.display(),
                done.len(),
                t0.elapsed().as_secs_f64(),
                config.output_dir().display()
            );
        }
    }

    // 4. The analysis of every finished run, here or in the ledger.
    let mut runs: Vec<MarkedRun> = Vec::new();
    let (mut missing, mut missing_extensions, mut missing_dynamic) = (0, 0, 0);
    for arm in &arms {
        let (_, config) = configs.iter().find(|(_, c)| c.name == arm.config).expect("every arm's config is loaded");
        let (local, _) = ceiling::arm_runs(arm, config)?;
        let here = local.len();
        let ours: Vec<MarkedRun> = ledger.iter().filter(|r| r.arm == arm.label && arm.maps.contains(&r.map.as_str())).cloned().collect();
        let mut these = ceiling::merge_ledger(local, &ours)?;
        // The config's run order, whichever runs are on disk: the bootstrap's resampling order.
        ceiling::in_run_order(&mut these, &ceiling::run_order(config));
        let expected = config.runs().iter().filter(|r| r.method == arm.method).count();
        let left = expected.saturating_sub(these.len());
        println!(
            "{} ({}): {} runs finished ({here} here, {} from the ledger), {left} to go",
            arm.label,
            arm.config,
            these.len(),
            these.len() - here
        );
        runs.extend(these);
        if ARMS.contains(arm) {
            missing += left;
        } else if DYNAMIC_ARMS.contains(arm) {
            missing_dynamic += left;
        } else {
            missing_extensions += left;
        }
    }
    let outcomes = ceiling::decide_claims(&runs, &settings)?;
    let recovery = ceiling::recovery_ratios(&runs, &outcomes, &settings)?;
    let mut verdicts = ceiling::verdicts_markdown(&outcomes, &recovery, &settings, missing);
    if !reduced {
        if missing_extensions > 0 {
            verdicts.push_str(&format!(
                "\n**Issue 27's arm: {missing_extensions} runs are not finished;** its W claims and R are computed on the runs in.\n"
            ));
        }
        if missing_dynamic > 0 {
            verdicts.push_str(&format!(
                "\n**The dynamic map: {missing_dynamic} runs are not finished;** its D claims and R are computed on the runs in.\n"
            ));
        }
        verdicts.push_str(&ceiling::exploratory_recovery_markdown(&ceiling::exploratory_recovery_ratios(&runs, &settings)?));
    }
    if reduced {
        verdicts.insert_str(0, "**A reduced run (`--quick` or `--smoke`), not protocol v3: these verdicts decide nothing.**\n\n");
    }
    let write = |name: &str, text: &str| {
        mapless::output::write(out.join(name), text.as_bytes()).map_err(|e| format!("{}: {e}", out.join(name).display()))
    };
    write("verdicts.md", &verdicts)?;
    write("arms.md", &ceiling::arms_markdown(&runs, &arms, &settings)?)?;
    let table = ceiling::runs_csv(&runs, &settings)?;
    write("runs.csv", &table)?;
    if let Some(path) = &args.ledger {
        mapless::output::write(path, table.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    save_panels(out.join("curves.png"), &ceiling::panels(&runs, &arms, &settings)?, 620, 420)?;
    let mut inputs: Vec<(String, PathBuf)> = configs.iter().map(|(p, _)| ("config".to_string(), p.clone())).collect();
    let mut networks_used: Vec<(&str, &Path)> = vec![("pre-trained MN", &pretrained.mn), ("random MN", &random.mn)];
    if let Some(path) = &cost_to_go {
        networks_used.push(("cost-to-go", path));
    }
    inputs.extend(mapless::provenance::dataset_and_networks(data_prefix, &networks_used));
    write("provenance.md", &mapless::provenance::provenance_markdown(&inputs)?)?;
    println!("\n{verdicts}");
    println!(
        "wrote {}/{{verdicts.md, arms.md, runs.csv, curves.png, provenance.md}} in {:.0} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

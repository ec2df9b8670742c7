//! The shaping weight as a factor (issue 37; docs/PROTOCOL.md, "Protocol v4"): train a set of
//! arms, each one potential at one weight on one map set, and print success against env steps per
//! weight, with each potential's best weight by the pilots' registered rule.
//!
//! ```text
//! cargo run --release --example shaping_weight -- --quick     # ≈ 5 min: T-MAP 2 v2, ER, the oracle and the MNs at three weights, 3 seeds, 50k steps
//! cargo run --release --example shaping_weight -- --ledger docs/results/protocol_v4/pilots.csv   # protocol v4's pilots (32 configs)
//! cargo run --release --example shaping_weight -- --analyse --ledger docs/results/protocol_v4/pilots.csv
//! cargo run --release --example shaping_weight -- --smoke --out /tmp/w   # seconds: tiny networks (the tests)
//! ```
//!
//! The arms are the experiment configs in `--configs` whose names start with `--prefix` (default
//! `assets/experiments/protocol_v4/pilot_v4_*.ron`); each config's name says its potential and
//! weight (`…_oracle_w1`, `…_frozen_mn_paper`, `…_er`) and is checked against what it does
//! ([`mapless::report::weight::WeightArm`]). A weight is `w` per metre of potential
//! (`potential_units: Metres`: w = 1 pays a metre of potential as ER pays a metre of progress) or
//! the paper's form (100 on φ in [0, 1]).
//!
//! As `shaping_ceiling`, finished runs are skipped, `--shard i/n` splits each config's runs, and
//! `--ledger` keeps one row per finished run (a run made again must reproduce its row). It writes,
//! in `OUT` (default `results/shaping_weight`): `arms.md` (each arm's S with its CI, success per
//! mark, runs stuck at 0 %; each potential's best weight; the oracle's headroom over ER per map
//! set), `runs.csv`, `curves_<map set>.png` (a panel per potential, a curve per weight, ER beside
//! them) and `provenance.md`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use mapless::config::{map_label, RunSpec};
use mapless::report::ceiling::{self, MarkedRun, Settings};
use mapless::report::figures::save_panels;
use mapless::report::weight::{self, PotentialArm, Weight, WeightArm};
use mapless::run::cache::ProtocolNetworks;
use mapless::run::{parse_shard, run_experiment_specs, shard_runs};

/// Ties within this much mean S go to the smaller weight (docs/PROTOCOL.md, "Protocol v4, part 1").
const TIE: f64 = 0.02;
/// The headroom a map set needs: the best oracle's mean S over ER's.
const HEADROOM: f64 = 0.25;

/// Train weight arms and tabulate success against env steps per weight.
#[derive(Parser)]
struct Args {
    /// Where the arms' configs are.
    #[arg(long, default_value = "assets/experiments/protocol_v4")]
    configs: PathBuf,
    /// The arms are the configs whose file names start with this.
    #[arg(long, default_value = "pilot_v4_")]
    prefix: String,
    /// Where the analysis goes (default `results/shaping_weight`, `_quick` with `--quick`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Only analyse the finished runs; train nothing.
    #[arg(long)]
    analyse: bool,
    /// A demonstration: T-MAP 2 v2, ER, the oracle, the frozen MN and the random MN at the paper's
    /// form and w 0.25 / 1 / 4, seeds 5000–5002, 50k env steps (marks 25k, 50k).
    #[arg(long, conflicts_with = "smoke")]
    quick: bool,
    /// Tiny networks, one seed, 4096 env steps, 10 evaluation episodes, three arms: for the tests.
    #[arg(long)]
    smoke: bool,
    /// Only shard i of n of each config's runs (run k belongs to shard k mod n).
    #[arg(long, value_name = "i/n")]
    shard: Option<String>,
    /// Runs in parallel (overrides the configs' `jobs`).
    #[arg(long)]
    jobs: Option<usize>,
    /// Test protocol v4's seven claims on every map set (Holm per map set) and estimate R against
    /// the oracle: for a protocol's arms, one per potential and map set, never for the pilots.
    #[arg(long)]
    claims: bool,
    /// A ledger of finished runs (`runs.csv` as this example writes it): its runs are not trained
    /// again, a local run of the same seed must reproduce its row, and the merged table is written
    /// back to it.
    #[arg(long)]
    ledger: Option<PathBuf>,
    /// An earlier protocol's ledger (v3's `runs.csv`) to set each arm beside the same potential
    /// at the paper's weight: exploratory, no verdict.
    #[arg(long, value_name = "LEDGER")]
    against_paper: Option<PathBuf>,
}

/// `--quick`'s and `--smoke`'s arms: (potential, weight) of the T-MAP 2 v2 configs.
fn reduced_arm(arm: &WeightArm, smoke: bool) -> bool {
    if arm.map_set != "t_map_2_v2" {
        return false;
    }
    if smoke {
        return matches!(
            (arm.potential, arm.weight),
            (PotentialArm::None, _) | (PotentialArm::Oracle, Weight::PerMetre(_)) | (PotentialArm::FrozenMn, Weight::PerMetre(1.0))
        );
    }
    matches!(arm.potential, PotentialArm::None | PotentialArm::Oracle | PotentialArm::FrozenMn | PotentialArm::RandomMn)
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
        .unwrap_or_else(|| PathBuf::from(if args.quick { "results/shaping_weight_quick" } else { "results/shaping_weight" }));
    let settings = Settings::for_example(args.smoke, args.quick);

    // 1. The arms, from their configs (names checked against what they do).
    let mut arms = weight::load_arms(&args.configs, &args.prefix)?;
    if reduced {
        arms.retain(|a| reduced_arm(a, args.smoke));
    }
    // Cheapest potentials first, so that an interrupted session leaves whole potentials behind.
    arms.sort_by(|a, b| a.potential.cmp(&b.potential).then(a.map_set.cmp(&b.map_set)));

    // 2. The networks the configs name, made if missing (deterministic: v3's files).
    let networks = ProtocolNetworks::ensure(args.smoke, &out)?;
    let (data_prefix, pretrained, random) = (&networks.data_prefix, &networks.pretrained, &networks.random);
    let cost_to_go = if arms.iter().any(|a| a.potential == PotentialArm::CostToGo) {
        let plan = mapless::train::CostToGoPlan::default();
        Some(mapless::train::cost_to_go::train_cost_to_go(&plan, Path::new("results/cost_to_go"), false)?.checkpoint)
    } else {
        None
    };

    // 3. The reduced budgets of --quick and --smoke.
    for arm in arms.iter_mut() {
        let config = &mut arm.config;
        if reduced {
            config.output = Some(out.join(&config.name));
            config.seeds = if args.smoke { vec![5000] } else { vec![5000, 5001, 5002] };
            config.train.max_env_steps = Some(settings.budget);
            config.train.policy_marks = settings.marks.clone();
        }
        if args.smoke {
            config.train.eval.episodes = 10;
            networks.substitute(config);
        }
        if let Some(jobs) = args.jobs {
            config.jobs = jobs.max(1);
        }
    }

    // 4. Train (finished runs, and the ledger's, are skipped).
    // Every arm of the folder may have rows (not only this prefix's or this reduction's).
    let every_arm = weight::load_arms(&args.configs, "")?;
    let labels: Vec<&str> = every_arm.iter().map(|a| a.label.as_str()).collect();
    let ledger = match &args.ledger {
        Some(path) if path.exists() => ceiling::read_ledger_of(path, &settings, &labels, "an arm of these configs")?,
        _ => Vec::new(),
    };
    let in_ledger =
        |arm: &WeightArm, spec: &RunSpec| ledger.iter().any(|r| r.arm == arm.label && r.map == map_label(&spec.map) && r.seed == spec.seed);
    if !args.analyse {
        let shard = args.shard.as_deref().map(parse_shard).transpose()?;
        for arm in &arms {
            let specs: Vec<RunSpec> = shard_runs(&arm.config, shard).into_iter().filter(|s| !in_ledger(arm, s)).collect();
            let t0 = Instant::now();
            let done = run_experiment_specs(&arm.config, &specs, false)?;
            println!("{} ({}, {}): {} runs in {:.0} s", arm.label, arm.map_set, arm.config.name, done.len(), t0.elapsed().as_secs_f64());
        }
    }

    // 5. Every finished run, here or in the ledger.
    let mut runs: Vec<MarkedRun> = Vec::new();
    let mut missing = 0;
    for arm in &arms {
        let (local, _) = ceiling::labelled_runs(&arm.label, arm.config.methods[0], &arm.config)?;
        let ours: Vec<MarkedRun> = ledger.iter().filter(|r| r.arm == arm.label && arm.maps.contains(&r.map)).cloned().collect();
        let mut these = ceiling::merge_ledger(local, &ours)?;
        // The config's run order, whichever runs are on disk: the bootstrap's resampling order.
        ceiling::in_run_order(&mut these, &ceiling::run_order(&arm.config));
        missing += arm.config.runs().len().saturating_sub(these.len());
        runs.extend(these);
    }
    // Rows of the ledger that no arm here reads (another prefix's) are kept as they were.
    let others: Vec<MarkedRun> =
        ledger.iter().filter(|r| !arms.iter().any(|a| a.label == r.arm && a.maps.contains(&r.map))).cloned().collect();

    let mut md = String::new();
    if reduced {
        md.push_str("**A reduced run (`--quick` or `--smoke`): a demonstration, not protocol v4.**\n\n");
    }
    if missing > 0 {
        md.push_str(&format!("**{missing} runs are not finished;** the tables use the runs in.\n\n"));
    }
    let k = |m: &[u64]| m.iter().map(|x| format!("{}k", x / 1000)).collect::<Vec<_>>().join(", ");
    md.push_str(&format!(
        "S: a run's mean deterministic success over the marks {} (100 fixed resets, the policy mean); 95 % bootstrap CIs over runs \
         (10 000 resamples, seed {}). Weights: `w` per metre of potential (w 1 pays as ER pays per metre), or the paper's form.\n",
        k(&settings.statistic_marks),
        settings.bootstrap_seed
    ));
    md.push_str(&weight::arms_markdown(&runs, &arms, &settings)?);
    if !runs.is_empty() {
        md.push_str(&weight::ends_markdown(&runs, &arms, &settings)?);
    }
    let best = weight::best_weights(&runs, &arms, &settings, TIE)?;
    md.push_str(&weight::best_weights_markdown(&best, TIE));
    md.push_str(&format!("\n**Headroom** (the best-weight oracle's mean S minus ER's; a map set needs ≥ {HEADROOM} to stay in v4)\n\n"));
    for set in weight::map_sets(&arms) {
        match weight::headroom(&runs, &arms, &settings, &set, &best)? {
            Some(h) => md.push_str(&format!("- {set}: {:+.1} points ({})\n", 100.0 * h, if h >= HEADROOM { "kept" } else { "too little" })),
            None => md.push_str(&format!("- {set}: not yet measured\n")),
        }
    }
    if args.claims {
        let mut claims = Vec::new();
        for set in weight::map_sets(&arms) {
            claims.extend(weight::v4_claims(&set, "P"));
        }
        md.push_str(&weight::claims_markdown(&weight::decide_claims(&runs, &arms, &claims, &settings)?));
        md.push_str(&weight::recovery_markdown(&runs, &arms, &settings)?);
    }
    if let Some(path) = &args.against_paper {
        let earlier = ceiling::read_ledger(path, &settings)?;
        md.push_str(&weight::against_paper_markdown(&runs, &arms, &earlier, &settings)?);
    }
    std::fs::create_dir_all(&out)?;
    let write = |name: &str, text: &str| {
        mapless::output::write(out.join(name), text.as_bytes()).map_err(|e| format!("{}: {e}", out.join(name).display()))
    };
    write("arms.md", &md)?;
    let mut all = runs.clone();
    all.extend(others);
    // The ledger's rows keep their order and new rows go at its end: a ledger commit adds lines.
    ceiling::in_ledger_order(&mut all, &ledger);
    let table = ceiling::runs_csv(&all, &settings)?;
    write("runs.csv", &table)?;
    if let Some(path) = &args.ledger {
        // Rewritten only when a row was added, so `--analyse` leaves an unchanged ledger alone.
        if std::fs::read_to_string(path).ok().as_deref() != Some(table.as_str()) {
            mapless::output::write(path, table.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
        }
    }
    let km = weight::km_panels(&runs, &arms, &settings)?;
    if !km.is_empty() {
        save_panels(out.join("kaplan_meier.png"), &km, 520, 400)?;
    }
    for set in weight::map_sets(&arms) {
        let panels = weight::panels(&runs, &arms, &settings, &set);
        if !panels.is_empty() {
            save_panels(out.join(format!("curves_{set}.png")), &panels, 520, 400)?;
        }
    }
    let mut inputs: Vec<(String, PathBuf)> =
        arms.iter().map(|a| ("config".to_string(), args.configs.join(format!("{}.ron", a.config.name)))).collect();
    let mut networks_used: Vec<(&str, &Path)> = vec![("pre-trained MN", &pretrained.mn), ("random MN", &random.mn)];
    if let Some(path) = &cost_to_go {
        networks_used.push(("cost-to-go", path));
    }
    inputs.extend(mapless::provenance::dataset_and_networks(data_prefix, &networks_used));
    write("provenance.md", &mapless::provenance::provenance_markdown(&inputs)?)?;
    println!("\n{md}");
    println!(
        "wrote {}/{{arms.md, runs.csv, curves_*.png, kaplan_meier.png, provenance.md}} in {:.0} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

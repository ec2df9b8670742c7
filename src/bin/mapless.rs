//! The `mapless` command line: maps, training from experiment configs, evaluation.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use mapless::experiment::ExperimentConfig;

#[derive(Parser)]
#[command(name = "mapless", version, about = "Mapless navigation with PPO and a matching-network reward")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List, validate or render maps.
    ///
    /// Example: mapless maps validate assets/maps/t_map_1.ron my_map.ron
    Maps {
        #[command(subcommand)]
        action: MapsAction,
    },
    /// Train every run of an experiment config (finished runs are skipped).
    ///
    /// Example: mapless train --config assets/experiments/t_map_1.ron --jobs 2
    Train {
        /// Experiment config (RON).
        #[arg(long)]
        config: PathBuf,
        /// Parallel runs (overrides the config's `jobs`).
        #[arg(long)]
        jobs: Option<usize>,
        /// Only shard i of n (0-based): run k belongs to shard k mod n. For cluster arrays.
        #[arg(long, value_name = "i/n")]
        shard: Option<String>,
        /// Continue unfinished runs from their latest checkpoint (saved every
        /// `train.checkpoint_every` iterations) instead of starting them over.
        #[arg(long)]
        resume: bool,
    },
    /// Tables of an experiment's finished runs (merging all shards).
    ///
    /// Example: mapless report --config assets/experiments/t_map_1.ron
    Report {
        /// Experiment config (RON).
        #[arg(long)]
        config: PathBuf,
    },
    /// Evaluate a finished run's policy on a map.
    ///
    /// Example: mapless eval --run results/t_map_1/t_map_1/er_mnr/seed_0 --map gt_map_1 --episodes 100
    Eval {
        /// Run directory (holds `policy/`).
        #[arg(long)]
        run: PathBuf,
        /// Map name or RON file.
        #[arg(long)]
        map: String,
        /// Episodes.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Sample actions instead of taking the policy mean.
        #[arg(long)]
        stochastic: bool,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

#[derive(Subcommand)]
enum MapsAction {
    /// List the built-in maps.
    ///
    /// Example: mapless maps list
    List,
    /// Validate RON map files (or built-in names); exits non-zero on the first invalid one.
    ///
    /// Example: mapless maps validate assets/maps/t_map_1.ron
    Validate {
        /// Files or built-in names.
        maps: Vec<String>,
    },
    /// Render maps to PNG or SVG.
    ///
    /// Example: mapless maps render t_map_1 --out docs/maps
    Render {
        /// Files or built-in names.
        maps: Vec<String>,
        /// Output directory.
        #[arg(long, default_value = "docs/maps")]
        out: PathBuf,
        /// Image format: png or svg.
        #[arg(long, default_value = "png")]
        format: String,
    },
}

fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Maps { action } => match action {
            MapsAction::List => {
                for name in navsim::builtin::NAMES {
                    let map = navsim::builtin::map(name)?;
                    println!("{name:12} {}", map.spec().description);
                }
            }
            MapsAction::Validate { maps } => {
                for m in &maps {
                    let map = mapless::experiment::load_map(m)?;
                    println!("{m}: ok ({} obstacles, {} moving)", map.spec().obstacles.len(), map.spec().moving_obstacles.len());
                }
            }
            MapsAction::Render { maps, out, format } => {
                for m in &maps {
                    let map = mapless::experiment::load_map(m)?;
                    let path = out.join(format!("{}.{format}", map.name()));
                    navsim::render::MapFigure::new(&map).title(map.name().to_string()).save(&path)?;
                    println!("{}", path.display());
                }
            }
        },
        Command::Train { config, jobs, shard, resume } => {
            let mut experiment = ExperimentConfig::load(&config)?;
            if let Some(jobs) = jobs {
                experiment.jobs = jobs.max(1);
            }
            let shard = shard.map(|s| mapless::sweep::parse_shard(&s)).transpose()?;
            tracing::info!(config = %config.display(), runs = experiment.runs().len(), ?shard, "experiment");
            let summaries = mapless::sweep::run_experiment_shard(&experiment, shard, resume)?;
            for s in &summaries {
                println!(
                    "{} {} seed {}: max success {:.0} % at {}, {} iterations, eval {:.0} %, {:.1} s",
                    mapless::experiment::map_label(&s.spec.map),
                    s.spec.method,
                    s.spec.seed,
                    100.0 * s.max_success_rate,
                    s.training_iterations.map_or("/".to_string(), |i| i.to_string()),
                    s.iterations,
                    100.0 * s.eval.success_rate,
                    s.wall_seconds
                );
            }
        }
        Command::Report { config } => {
            let experiment = ExperimentConfig::load(&config)?;
            let (md, csv, missing) = mapless::sweep::report(&experiment)?;
            let out = experiment.output_dir();
            mapless::atomic::write(out.join("report.md"), md.as_bytes())?;
            mapless::atomic::write(out.join("report.csv"), csv.as_bytes())?;
            print!("{md}");
            if missing > 0 {
                println!("({missing} of {} runs not finished yet)", experiment.runs().len());
            }
            println!("wrote {} and {}", out.join("report.md").display(), out.join("report.csv").display());
        }
        Command::Eval { run, map, episodes, stochastic, seed } => {
            let agent = ppo::PpoAgent::load(run.join("policy"))?;
            let eval = mapless::trainer::evaluate(&agent, &map, episodes, stochastic, seed)?;
            println!(
                "{}: success {:.1} %, collision {:.1} %, timeout {:.1} % over {episodes} episodes (seed {seed}, {})",
                eval.map,
                100.0 * eval.success_rate,
                100.0 * eval.collision_rate,
                100.0 * eval.timeout_rate,
                if stochastic { "stochastic" } else { "deterministic" }
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    mapless::init_runtime();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .with_writer(std::io::stderr)
        .init();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            let mut source = e.source();
            while let Some(s) = source {
                eprintln!("  caused by: {s}");
                source = s.source();
            }
            ExitCode::FAILURE
        }
    }
}

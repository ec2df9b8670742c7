//! The `mapless` command line: maps, the Pre-data set, pre-training, training from experiment
//! configs (sharded, resumable), evaluation, replays and reports.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use mapless::config::ExperimentConfig;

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
    /// Collect the Pre-data set: A* + DWA expert positives and random-agent negatives on the Pre-MAPs.
    ///
    /// Example: mapless collect --out data/pre_dataset --seed 2020
    Collect {
        /// Output prefix (PREFIX.ron + PREFIX.safetensors).
        #[arg(long, default_value = "data/pre_dataset")]
        out: PathBuf,
        /// Base seed of every episode.
        #[arg(long, default_value_t = 2020)]
        seed: u64,
        /// Built-in maps to collect on (comma-separated; default: the five Pre-MAPs).
        #[arg(long, value_delimiter = ',')]
        maps: Option<Vec<String>>,
        /// Positive trajectories per map.
        #[arg(long, default_value_t = 60)]
        positives: usize,
        /// Negative trajectories per map.
        #[arg(long, default_value_t = 60)]
        negatives: usize,
    },
    /// Pre-train the matching network (Algorithm 1) and meta-train CAML on the Pre-data set.
    /// Networks already in --out are reused unless --force, or unless they were trained with
    /// another plan (iterations, seed, held-out map).
    ///
    /// Example: mapless pretrain --data data/pre_dataset --out results/pretrain --mn-iterations 600
    Pretrain {
        /// Pre-data set prefix (from `mapless collect`).
        #[arg(long, default_value = "data/pre_dataset")]
        data: PathBuf,
        /// Output directory (mn.safetensors, caml.safetensors, their configs and training curves).
        #[arg(long, default_value = "results/pretrain")]
        out: PathBuf,
        /// Seed of initialisation and episode sampling.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// MN Adam steps.
        #[arg(long, default_value_t = 600)]
        mn_iterations: usize,
        /// CAML meta steps.
        #[arg(long, default_value_t = 200)]
        caml_iterations: usize,
        /// What history the encoders see: the last 25 states, or the whole episode prefix.
        #[arg(long, value_parser = ["window", "episode"], default_value = "window")]
        history: String,
        /// Retrain even if --out already holds the networks.
        #[arg(long)]
        force: bool,
    },
    /// Train the learned cost-to-go of ER+CostToGo: labelled states on the Pre-MAPs (random free
    /// poses and goals, the geodesic distance from the oracle's grid as the label), then the
    /// network. A directory already trained with the same plan is reused unless --force.
    ///
    /// Example: mapless cost-to-go --out results/cost_to_go
    CostToGo {
        /// Output directory (cost_to_go.safetensors and its config, history.csv, plan.ron).
        #[arg(long, default_value = "results/cost_to_go")]
        out: PathBuf,
        /// A plan (RON, `mapless::train::CostToGoPlan`) instead of the defaults.
        #[arg(long)]
        plan: Option<PathBuf>,
        /// Retrain even if --out already holds a network trained with this plan.
        #[arg(long)]
        force: bool,
    },
    /// Train every run of an experiment config (finished runs are skipped).
    ///
    /// Example: mapless train --config assets/experiments/examples/t_map_1.ron --jobs 2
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
    /// The runs of an experiment config, one tab-separated line each after a header: index (run k
    /// is `--shard k/N` of N runs), map, method, seed, run directory, finished (0 or 1). For
    /// schedulers (`python -m mapless.cluster`).
    ///
    /// Example: mapless runs --config assets/experiments/examples/t_map_1.ron
    Runs {
        /// Experiment config (RON).
        #[arg(long)]
        config: PathBuf,
    },
    /// Tables of an experiment's finished runs (merging all shards).
    ///
    /// Example: mapless report --config assets/experiments/examples/t_map_1.ron
    Report {
        /// Experiment config (RON).
        #[arg(long)]
        config: PathBuf,
        /// Also compare with this experiment, on the seeds both ran (an ablation's baseline arm):
        /// writes report_ablation.md and report_ablation.png.
        #[arg(long, value_name = "CONFIG")]
        against: Option<PathBuf>,
    },
    /// The generalisation benchmark (docs/BENCHMARK.md): generate the split's maps, train every
    /// method on the training maps, score them with the expert and greedy baselines on the unseen
    /// test maps, and write the report with CIs per difficulty level and its figures.
    ///
    /// Example: mapless benchmark gen-v1 --publish docs/results/benchmark/gen_v1
    Benchmark(BenchmarkArgs),
    /// Replay one episode of a trained policy as an animated GIF.
    ///
    /// Example: mapless replay --run results/t_map_1/t_map_1/er_mnr/seed_0 --seed 30000 --out episode.gif
    Replay(ReplayArgs),
    /// Evaluate a finished run's policy on a map, in the world the run trained in (its
    /// `config.ron`) unless `--world` says otherwise; or, with `--expert`, the A* + DWA expert on
    /// the same resets. Prints success, collisions (and those with the mover), time-outs and SPL.
    ///
    /// Example: mapless eval --run results/t_map_1/t_map_1/er_mnr/seed_0 --map gt_map_1 --episodes 100
    Eval {
        /// Run directory (holds `policy/`).
        #[arg(long, required_unless_present = "expert", conflicts_with = "expert")]
        run: Option<PathBuf>,
        /// Evaluate the A* + DWA expert instead of a policy, on the same resets (the same map,
        /// episodes, seed and world give a policy's evaluation the same starts, goals and mover
        /// phases).
        #[arg(long)]
        expert: bool,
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
        /// World profile [default: the run's own, from its config.ron; the map's own for --expert].
        #[arg(long, value_parser = ["ideal", "gazebo"])]
        world: Option<String>,
        /// Also write the evaluation (rates, SPL, per-episode outcomes) to this RON file.
        #[arg(long, value_name = "FILE.ron")]
        out: Option<PathBuf>,
    },
}

#[derive(clap::Args)]
struct BenchmarkArgs {
    /// A built-in benchmark (gen-v1, or gen-v1-s: its split under learner S with the oracle and the cost-to-go) or a benchmark RON file.
    #[arg(default_value = "gen-v1")]
    benchmark: String,
    /// Output directory [default: results/benchmark/NAME, with _smoke after --smoke].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Training runs (and scoring jobs) at once [default: the definition's].
    #[arg(long)]
    jobs: Option<usize>,
    /// Seconds instead of minutes: 2 training and 3 test maps per level, one seed, 16 iterations,
    /// tiny pre-trained networks (what the tests run); nothing is learnt.
    #[arg(long)]
    smoke: bool,
    /// Also copy report.md, tables/ and figures/ to DIR.
    #[arg(long, value_name = "DIR")]
    publish: Option<PathBuf>,
}

#[derive(clap::Args)]
struct ReplayArgs {
    /// A run directory (its `policy/`, or with --latest-checkpoint its newest checkpoint), or a PPO
    /// checkpoint directory (holding agent.ron).
    #[arg(long)]
    run: PathBuf,
    /// Use the run's latest checkpoint (an unfinished run) instead of its final policy.
    #[arg(long)]
    latest_checkpoint: bool,
    /// Map name or file (default: the run's map, from its config.ron).
    #[arg(long)]
    map: Option<String>,
    /// Reset seed of the episode (and of the action noise with --stochastic).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Sample actions instead of taking the policy mean.
    #[arg(long)]
    stochastic: bool,
    /// Output GIF.
    #[arg(long, default_value = "episode.gif")]
    out: PathBuf,
    /// Milliseconds per frame (a step is 0.5 s of simulated time).
    #[arg(long, default_value_t = 150)]
    frame_ms: u32,
    /// World profile [default: the run's own, from its config.ron, as `eval`; the map's own for a
    /// bare checkpoint directory].
    #[arg(long, value_parser = ["ideal", "gazebo"])]
    world: Option<String>,
}

#[derive(Subcommand)]
enum MapsAction {
    /// List the built-in maps.
    ///
    /// Example: mapless maps list
    List,
    /// Validate maps (RON files, map_server YAML files or built-in names): the schema, the geometry,
    /// and that a fixed goal is reachable by the robot's disc; exits non-zero on the first invalid one.
    ///
    /// Example: mapless maps validate assets/maps/t_map_1.ron
    Validate {
        /// Files or built-in names.
        maps: Vec<String>,
    },
    /// A map's design figures, without any learning: how often the greedy goal-seeking controller
    /// fails and the A* + DWA expert succeeds from the initialised starts, the free area the robot
    /// can reach, and (with --against) how much the expert's path and the free area change.
    ///
    /// Example: mapless maps check gt_map_1 --against t_map_1 --episodes 100
    Check {
        /// File or built-in name.
        map: String,
        /// A reference map to compare the path and the free area with.
        #[arg(long)]
        against: Option<String>,
        /// Episodes per controller (episode k is reset with seed + k).
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Seed of the first episode.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// World profile [default: the map's own]; gazebo spreads the starts (docs/world.md).
        #[arg(long, value_parser = ["ideal", "gazebo"])]
        world: Option<String>,
    },
    /// Generate a map with the seeded procedural generator (mapgen): a room, clutter, traps that
    /// face the start and, at high difficulty, a moving obstacle; the A* + DWA expert succeeds on
    /// every generated task. The same seed and knobs write a byte-identical file.
    ///
    /// Example: mapless maps generate --seed 7 --difficulty hard --out hard_7.ron
    Generate {
        /// Generator seed.
        #[arg(long)]
        seed: u64,
        /// Difficulty preset (easy, medium, hard); the knob flags below override its values.
        #[arg(long, default_value = "medium")]
        difficulty: mapgen::Difficulty,
        /// Clutter obstacles per m² of floor.
        #[arg(long)]
        clutter_density: Option<f32>,
        /// Smallest free gap between obstacles (m).
        #[arg(long)]
        narrowest_gap: Option<f32>,
        /// Concave traps facing the start.
        #[arg(long)]
        traps: Option<usize>,
        /// Speed of the moving obstacle (m/s; 0: none).
        #[arg(long)]
        mover_speed: Option<f32>,
        /// The map's name [default: gen_<difficulty>_<seed>].
        #[arg(long)]
        name: Option<String>,
        /// Output RON file.
        #[arg(long)]
        out: PathBuf,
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
                    println!("{name:16} {}", map.spec().description);
                }
            }
            MapsAction::Validate { maps } => {
                for m in &maps {
                    let map = mapless::config::load_map(m)?;
                    // Loading checks the schema and geometry; a fixed goal the robot disc cannot
                    // reach is a map that cannot be solved.
                    map.check_reachable()?;
                    println!("{m}: ok ({} obstacles, {} moving)", map.spec().obstacles.len(), map.spec().moving_obstacles.len());
                }
            }
            MapsAction::Check { map, against, episodes, seed, world } => {
                check_map(&map, against.as_deref(), episodes, seed, world.as_deref())?
            }
            MapsAction::Generate { seed, difficulty, clutter_density, narrowest_gap, traps, mover_speed, name, out } => {
                let mut knobs = difficulty.knobs();
                knobs.clutter_density = clutter_density.unwrap_or(knobs.clutter_density);
                knobs.narrowest_gap = narrowest_gap.unwrap_or(knobs.narrowest_gap);
                knobs.traps = traps.unwrap_or(knobs.traps);
                knobs.mover_speed = mover_speed.unwrap_or(knobs.mover_speed);
                let name = name.unwrap_or_else(|| format!("gen_{}_{seed}", difficulty.name()));
                let generated = mapgen::generate(seed, &knobs, &name)?;
                mapless::output::write(&out, generated.ron.as_bytes()).map_err(|e| format!("{}: {e}", out.display()))?;
                let st = &generated.stats;
                println!(
                    "{} -> {} ({} attempts; straight {:.2} m, A* {:.2} m, greedy failed {}/{})",
                    name,
                    out.display(),
                    generated.attempts,
                    st.straight_distance,
                    st.shortest_path,
                    st.greedy_failures,
                    st.greedy_episodes
                );
            }
            MapsAction::Render { maps, out, format } => {
                for m in &maps {
                    let map = mapless::config::load_map(m)?;
                    let path = out.join(format!("{}.{format}", map.name()));
                    navsim::render::MapFigure::new(&map).title(map.name().to_string()).save(&path)?;
                    println!("{}", path.display());
                }
            }
        },
        Command::Collect { out, seed, maps, positives, negatives } => {
            let mut config =
                planners::dataset::CollectConfig { seed, positives_per_map: positives, negatives_per_map: negatives, ..Default::default() };
            if let Some(maps) = maps {
                config.maps = maps;
            }
            let t0 = std::time::Instant::now();
            let mut data =
                planners::dataset::collect(&config, &|c| eprintln!("  {}: {} positives, {} negatives", c.map, c.positives, c.negatives))?;
            let (manifest, tensors) = data.save(&out)?;
            println!(
                "{} trajectories ({} positive, {} negative), seed {seed}, {:.2} s -> {} + {}",
                data.trajectories.len(),
                data.positives(),
                data.negatives(),
                t0.elapsed().as_secs_f64(),
                manifest.display(),
                tensors.display()
            );
        }
        Command::CostToGo { out, plan, force } => {
            let plan: mapless::train::CostToGoPlan = match plan {
                Some(path) => {
                    let text = std::fs::read_to_string(&path).map_err(|e| mapless::Error::Io { file: path.clone(), source: e })?;
                    ron::from_str(&text).map_err(|e| mapless::Error::Config { file: path.display().to_string(), message: e.to_string() })?
                }
                None => mapless::train::CostToGoPlan::default(),
            };
            let t0 = std::time::Instant::now();
            let s = mapless::train::cost_to_go::train_cost_to_go(&plan, &out, force)?;
            if s.reused {
                println!("{} already trained with this plan (--force retrains)", s.checkpoint.display());
            } else {
                println!(
                    "{} labelled states (mean detour {:.3}, {:.1} % detoured ≥ 10 %), seed {}, fit seed {}: epoch {} train loss {:.5}, validation loss {:.5} (R² {:.3}), {:.1} s -> {}",
                    s.samples,
                    s.mean_detour,
                    100.0 * s.detoured_share,
                    plan.seed,
                    plan.fit.seed,
                    s.last_epoch.epoch,
                    s.last_epoch.train_loss,
                    s.last_epoch.validation_loss,
                    s.last_epoch.validation_r2,
                    t0.elapsed().as_secs_f64(),
                    s.checkpoint.display()
                );
            }
        }
        Command::Pretrain { data, out, seed, mn_iterations, caml_iterations, history, force } => {
            let pre = planners::dataset::PreDataset::load(&data)?;
            let dataset = mapless::rollout::to_mn_dataset(&pre);
            if force {
                for f in ["mn.safetensors", "mn.ron", "caml.safetensors", "caml.ron"] {
                    let _ = std::fs::remove_file(out.join(f));
                }
            }
            let history = if history == "episode" { mnreward::HistoryMode::Episode } else { mnreward::HistoryMode::Window };
            let plan = mapless::run::cache::PretrainPlan { mn_iterations, caml_iterations, seed, hold_out: None, history };
            let trained = mapless::run::cache::ensure_pretrained(&out, &dataset, plan)?;
            let last = |h: &mnreward::History| h.last().and_then(|e| e.val_accuracy).map_or("-".to_string(), |a| format!("{:.3}", a));
            println!(
                "MN -> {} (held-out accuracy {}), CAML -> {} (held-out accuracy {}), seed {seed}, {:.1} s{}",
                trained.mn.display(),
                last(&trained.mn_history),
                trained.caml.display(),
                last(&trained.caml_history),
                trained.seconds,
                if trained.seconds == 0.0 { " (both reused; --force retrains)" } else { "" }
            );
        }
        Command::Replay(args) => replay(args)?,
        Command::Benchmark(args) => benchmark(args)?,
        Command::Train { config, jobs, shard, resume } => {
            let mut experiment = ExperimentConfig::load(&config)?;
            if let Some(jobs) = jobs {
                experiment.jobs = jobs.max(1);
            }
            let shard = shard.map(|s| mapless::run::parse_shard(&s)).transpose()?;
            tracing::info!(config = %config.display(), runs = experiment.runs().len(), ?shard, "experiment");
            let summaries = mapless::run::run_experiment_shard(&experiment, shard, resume)?;
            for s in &summaries {
                println!(
                    "{} {} seed {}: max success {:.0} % at {}, {} iterations, eval {:.0} %, {:.1} s",
                    mapless::config::map_label(&s.spec.map),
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
        Command::Runs { config } => {
            use std::fmt::Write as _;
            use std::io::Write as _;
            let experiment = ExperimentConfig::load(&config)?;
            let mut table = String::from("index\tmap\tmethod\tseed\tdir\tfinished\n");
            for (index, spec) in experiment.runs().iter().enumerate() {
                let finished = mapless::run::finished_run(&spec.dir)?.is_some();
                let _ = writeln!(
                    table,
                    "{index}\t{}\t{}\t{}\t{}\t{}",
                    mapless::config::map_label(&spec.map),
                    mapless::config::method_slug(spec.method),
                    spec.seed,
                    spec.dir.display(),
                    u8::from(finished)
                );
            }
            // A reader that stops early (`| head`) is not an error.
            match std::io::stdout().lock().write_all(table.as_bytes()) {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => return Err(e.into()),
                _ => {}
            }
        }
        Command::Report { config, against } => {
            let experiment = ExperimentConfig::load(&config)?;
            let (md, csv, missing) = mapless::report::experiment_report(&experiment)?;
            let out = experiment.output_dir();
            mapless::output::write(out.join("report.md"), md.as_bytes())?;
            mapless::output::write(out.join("report.csv"), csv.as_bytes())?;
            mapless::report::experiment_curves(&experiment, &out.join("report_curves.png"))?;
            let (stats, km) = mapless::report::experiment_statistics(&experiment)?;
            mapless::output::write(out.join("report_statistics.md"), stats.as_bytes())?;
            mapless::report::figures::save_panels(out.join("report_time_to_solve.png"), &km, 620, 420)?;
            let end_states = mapless::report::end_states::experiment_end_states(&experiment)?;
            mapless::output::write(out.join("report_end_states.md"), end_states.as_bytes())?;
            print!("{md}\n{stats}\n{end_states}");
            if missing > 0 {
                println!("({missing} of {} runs not finished yet)", experiment.runs().len());
            }
            if let Some(baseline) = against {
                let baseline = ExperimentConfig::load(&baseline)?;
                let (md, panels) = mapless::report::ablation_statistics(&experiment, &baseline)?;
                mapless::output::write(out.join("report_ablation.md"), md.as_bytes())?;
                mapless::report::figures::save_panels(out.join("report_ablation.png"), &panels, 620, 420)?;
                println!("\n{} against {}:\n{md}wrote {}", experiment.name, baseline.name, out.join("report_ablation.md").display());
            }
            println!(
                "wrote {}, {}, {} (success-rate curves), {} and {} (Kaplan–Meier time to solve)",
                out.join("report.md").display(),
                out.join("report.csv").display(),
                out.join("report_curves.png").display(),
                out.join("report_statistics.md").display(),
                out.join("report_time_to_solve.png").display()
            );
        }
        Command::Eval { run, expert: _, map, episodes, stochastic, seed, world, out } => {
            let agent = run.as_ref().map(|run| ppo::PpoAgent::load(run.join("policy"))).transpose()?;
            let world = match (world, &run) {
                (Some(w), _) => world_section(Some(&w)),
                (None, Some(run)) => run_world(run)?,
                (None, None) => None,
            };
            let maps = [map];
            let (eval, who) = match &agent {
                Some(agent) => {
                    let eval = mapless::train::evaluate_on_maps(agent, &maps, world.as_ref(), episodes, stochastic, seed)?;
                    (eval, if stochastic { "stochastic" } else { "deterministic" })
                }
                None => (mapless::train::evaluate_expert_on_maps(&maps, world.as_ref(), episodes, seed)?, "the A* + DWA expert"),
            };
            let world_name = world.as_ref().map_or("the map's own world".to_string(), |w| format!("{:?} world", w.preset).to_lowercase());
            println!(
                "{}: success {:.1} %, collision {:.1} % (with the mover {:.1} %), timeout {:.1} %, SPL {:.3} over {episodes} episodes (seed {seed}, {who}, {world_name})",
                eval.map,
                100.0 * eval.success_rate,
                100.0 * eval.collision_rate,
                100.0 * eval.mover_collision_rate,
                100.0 * eval.timeout_rate,
                eval.spl.unwrap_or(f64::NAN)
            );
            if eval.infeasible_rate > 0.0 {
                println!("  the planner could not start in {:.1} % of the episodes (failures)", 100.0 * eval.infeasible_rate);
            }
            if let Some(path) = out {
                mapless::output::write(&path, mapless::output::to_ron(&eval).as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
            }
        }
    }
    Ok(())
}

/// The world a run trained in: `train.world` of its `config.ron` (`None`: the map's own).
fn run_world(run: &std::path::Path) -> Result<Option<navsim::world::WorldSection>, Box<dyn std::error::Error>> {
    let path = run.join("config.ron");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("{}: cannot read the run's settings ({e}); pass --world to choose the world", path.display()))?;
    let (_, settings): (mapless::config::RunSpec, mapless::config::TrainConfig) =
        mapless::config::parse_ron(&text, &path.display().to_string())?;
    Ok(settings.world)
}

fn world_section(world: Option<&str>) -> Option<navsim::world::WorldSection> {
    let preset = if world? == "gazebo" { navsim::WorldPreset::Gazebo } else { navsim::WorldPreset::Ideal };
    Some(navsim::world::WorldSection { preset, ..Default::default() })
}

fn check_map(map: &str, against: Option<&str>, episodes: usize, seed: u64, world: Option<&str>) -> Result<(), Box<dyn std::error::Error>> {
    let config = planners::MapCheckConfig { episodes, seed, ..Default::default() };
    let world = world_section(world);
    let check = |name: &str| -> Result<planners::MapCheck, Box<dyn std::error::Error>> {
        let map = mapless::config::load_map(name)?;
        Ok(planners::check_map(&map, &mapless::config::env_config(&map, world.as_ref()), &config)?)
    };
    let describe = |c: &planners::OutcomeCounts| {
        format!("{} arrived, {} collided, {} timed out, {} infeasible", c.arrived, c.collided, c.timed_out, c.infeasible)
    };
    let figures = check(map)?;
    let length: f32 = figures.reference_path.windows(2).map(|w| w[0].distance(w[1])).sum();
    let profile = world.as_ref().map_or("the map's own".to_string(), |w| format!("{:?}", w.preset));
    println!("{map} ({episodes} episodes from seed {seed}, world: {profile}):");
    println!("  greedy fails  {:5.1} %  ({})", 100.0 * figures.greedy_failure_rate(), describe(&figures.greedy));
    println!("  expert succeeds {:5.1} %  ({})", 100.0 * figures.expert.success_rate(), describe(&figures.expert));
    println!("  free area {:.2} m², A* path {length:.2} m", figures.free_area);
    if let Some(reference) = against {
        let base = check(reference)?;
        let change = planners::path_change(&base.reference_path, &figures.reference_path);
        println!(
            "  against {reference}: path deviation mean {:.2} m, max {:.2} m, length ratio {:.2}; free area ratio {:.2}",
            change.mean_deviation,
            change.max_deviation,
            change.length_ratio,
            figures.free_area / base.free_area.max(1e-9)
        );
    }
    Ok(())
}

fn benchmark(args: BenchmarkArgs) -> Result<(), Box<dyn std::error::Error>> {
    use mapless::benchmark::{run_benchmark, BenchmarkDef, BenchmarkOptions};
    let mut def = BenchmarkDef::load(&args.benchmark)?;
    if args.smoke {
        def = def.smoke();
    }
    if let Some(jobs) = args.jobs {
        def.jobs = jobs;
    }
    def.validate(&args.benchmark)?;
    let suffix = if args.smoke { "_smoke" } else { "" };
    let out = args.out.unwrap_or_else(|| PathBuf::from("results/benchmark").join(format!("{}{suffix}", def.name)));
    let (levels, train, test) = (def.levels.len() as u64, def.train_seeds, def.test_seeds);
    println!(
        "benchmark {}: {} training maps (seeds {}..{}), {} test maps (seeds {}..{}) + {} paper maps × {} episodes; {} × seeds {:?}; output {}",
        def.name,
        levels * (train.1 - train.0),
        train.0,
        train.1,
        levels * (test.1 - test.0),
        test.0,
        test.1,
        def.paper_maps.len(),
        def.score.paper_map_episodes,
        def.methods.iter().map(|m| m.label()).collect::<Vec<_>>().join(", "),
        def.seeds,
        out.display()
    );
    let t0 = std::time::Instant::now();
    let outcome = run_benchmark(&def, &BenchmarkOptions { out: out.clone(), smoke: args.smoke })?;
    print!("{}", outcome.report);
    let [maps, pretrain, train, score, report] = outcome.stage_seconds;
    println!(
        "\nwall time {:.1} min: maps {maps:.0} s, pre-training {pretrain:.0} s, training {train:.0} s, scoring {score:.0} s, report {report:.0} s",
        t0.elapsed().as_secs_f64() / 60.0
    );
    if let Some(dir) = args.publish {
        for name in ["report.md", "scores.csv", "benchmark.ron", "maps/index.csv"] {
            let bytes = std::fs::read(out.join(name)).map_err(|e| format!("{}: {e}", out.join(name).display()))?;
            mapless::output::write(dir.join(name), &bytes)?;
        }
        mapless::report::publish(&out, &dir)?;
        println!("published to {}", dir.display());
    }
    Ok(())
}

fn replay(args: ReplayArgs) -> Result<(), Box<dyn std::error::Error>> {
    let policy = if args.latest_checkpoint {
        let checkpoints = mapless::train::Checkpoints { dir: args.run.join("checkpoint"), every: 0, resume: true };
        checkpoints
            .latest()?
            .ok_or_else(|| format!("{}: no checkpoint (the run finished, or never reached one)", checkpoints.dir.display()))?
            .join("policy")
    } else if args.run.join(ppo::checkpoint::META_FILE).exists() {
        args.run.clone()
    } else {
        args.run.join("policy")
    };
    let map = match args.map {
        Some(m) => m,
        None => {
            let path = args.run.join("config.ron");
            let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e} (pass --map)", path.display()))?;
            let (spec, _): (mapless::config::RunSpec, ron::Value) = ron::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            spec.map
        }
    };
    let agent = ppo::PpoAgent::load(&policy)?;
    let world = match &args.world {
        Some(w) => world_section(Some(w)),
        None if args.run.join("config.ron").exists() => run_world(&args.run)?,
        None => None,
    };
    let episode = mapless::rollout::policy_episode_in(&agent, &map, world.as_ref(), args.seed, args.stochastic)?;
    let map = mapless::config::load_map(&map)?;
    let config = mapless::config::env_config(&map, world.as_ref());
    let frames = episode.frames();
    let title = format!("{}, seed {}: {:?} after {} steps", map.name(), args.seed, episode.outcome, episode.steps());
    navsim::render::episode_gif(&args.out, &map, &config.laser, &frames, args.frame_ms, &title)?;
    println!("{title} -> {}", args.out.display());
    if let Some(approach) = closest_approach(&map, &frames) {
        println!("{approach}");
    }
    Ok(())
}

/// How the episode met the moving obstacles, to find one where the policy waits or dodges: the
/// closest centre distance to a mover and its step, and the robot's lowest speed while a mover was
/// within 1.5 m. `None` on a map without movers.
fn closest_approach(map: &navsim::Map, frames: &[navsim::render::Frame]) -> Option<String> {
    let movers: Vec<navsim::geometry::Mover> = map.spec().moving_obstacles.iter().map(|m| m.mover()).collect();
    if movers.is_empty() || frames.len() < 2 {
        return None;
    }
    let distance = |f: &navsim::render::Frame| {
        movers.iter().map(|m| m.position_at(f.obstacle_clock).distance(f.pose.position())).fold(f32::INFINITY, f32::min)
    };
    let (step, closest) = frames.iter().map(distance).enumerate().min_by(|a, b| a.1.total_cmp(&b.1))?;
    let near_speeds = frames
        .windows(2)
        .filter(|w| distance(&w[0]) < 1.5)
        .map(|w| w[0].pose.position().distance(w[1].pose.position()) / (w[1].time - w[0].time).max(f32::MIN_POSITIVE));
    let slowest = near_speeds.fold(f32::INFINITY, f32::min);
    let slowest = if slowest.is_finite() { format!("{slowest:.2} m/s") } else { "– (never within 1.5 m)".into() };
    Some(format!("  closest to a mover: {closest:.2} m (centres) at step {step}; slowest while one was within 1.5 m: {slowest}"))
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
            let mut said = e.to_string();
            eprintln!("error: {said}");
            let mut source = e.source();
            while let Some(s) = source {
                // Many errors already quote their cause; print only what is new.
                let text = s.to_string();
                if !said.contains(&text) {
                    eprintln!("  caused by: {text}");
                    said.push_str(&text);
                }
                source = s.source();
            }
            ExitCode::FAILURE
        }
    }
}

//! The static-map experiments of §6.1: Table 2, Figs. 9, 10, 11, Table 3 and Fig. 13.
//!
//! ```text
//! cargo run --release --example static_maps              # the protocol: v2 maps, gazebo world, 20 seeds (MNR 10), 35 000 env steps per run
//! cargo run --release --example static_maps -- --budget episodes   # protocol v2 as it was run: up to 1500 iterations per run
//! cargo run --release --example static_maps -- --maps v1 --world ideal --seeds 5 --budget episodes   # the original set-up of docs/studies/earlier.md
//! cargo run --release --example static_maps -- --quick   # ~3 min: T-MAP 1, 3 seeds, 1000 iterations
//! cargo run --release --example static_maps -- --smoke   # seconds: 1 seed, 40 iterations (the tests)
//! cargo run --release --example static_maps -- --publish docs/results   # also copy figures/tables
//! ```
//!
//! Steps (each cached, so a rerun skips what is done): the Pre-data set (`data/pre_dataset`),
//! the pre-trained MN and CAML (`results/pretrain/`, shared with `pretrain_mn`; `OUT/pretrain/`
//! with `--smoke`), then ER, MNR, ER+CAML and ER+MNR trained on
//! `t_map_1` and `t_map_2` (`OUT/runs/`; `t_map_1` only with `--quick`), the generalisation tests on `gt_map_1` and `gt_map_2`
//! (Table 3) and the `gt_map_2` transfer runs (Fig. 13, `OUT/fig13/`). Tables and figures go to
//! `OUT/tables/` and `OUT/figures/`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use mapless::config::{method_slug, DataConfig, ExperimentConfig, RunSpec, TrainConfig};
use mapless::report::claims::{self, ClaimResult};
use mapless::report::figures::{mean_and_ci_band, save_panels, LineChart, Series};
use mapless::report::stats::{fmt_rate_ci, km_panels, km_series, rate_ci, select, statistics_markdown, RunOutcome, TimeUnit};
use mapless::report::{fmt_iterations, fmt_rate, table_rows};
use mapless::rollout::{agent_episode, expert_for, mn_trajectory, phi_along, policy_episode};
use mapless::run::cache::{ensure_mn_data, ensure_pretrained};
use mapless::run::{on_workers, run_experiment, run_one, ExampleArgs, RunSummary, Scale};
use mapless::train::evaluate_both;
use mnreward::{Caml, CamlScorer, MatchingNetwork, MnScorer};
use navsim::render::MapFigure;
use shaping::RewardKind;

const METHODS: [RewardKind; 4] = [RewardKind::Er, RewardKind::Mnr, RewardKind::ErCaml, RewardKind::ErMnr];

/// The static-map experiments of §6.1: Table 2, Figs. 9, 10, 11, Table 3 and Fig. 13.
#[derive(Parser)]
struct Args {
    #[command(flatten)]
    run: ExampleArgs,
}

/// The parsed arguments, with the output directory and the map set resolved.
struct Options {
    scale: Scale,
    world: Option<navsim::world::WorldSection>,
    out: PathBuf,
    publish: Option<PathBuf>,
    jobs: usize,
    /// The training maps (T-MAP 1, T-MAP 2; T-MAP 1 alone with `--quick`) and the test maps
    /// (GT-MAP 1, GT-MAP 2) of the map set.
    maps: Vec<String>,
    gt_maps: [String; 2],
    args: ExampleArgs,
}

impl From<Args> for Options {
    fn from(a: Args) -> Self {
        let r = a.run;
        Options {
            scale: r.scale(),
            world: r.world_section(),
            out: r.out_dir("static_maps"),
            publish: r.publish.clone(),
            jobs: r.jobs,
            maps: if r.scale() == Scale::Quick { vec![r.map("t_map_1")] } else { vec![r.map("t_map_1"), r.map("t_map_2")] },
            gt_maps: [r.map("gt_map_1"), r.map("gt_map_2")],
            args: r,
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    mapless::init_runtime();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .init();
    let o = Options::from(Args::parse());
    let started = Instant::now();
    let seeds = o.args.seeds_for(RewardKind::Er);
    let mnr_seeds = o.args.seeds_for(RewardKind::Mnr);
    let t1 = o.maps[0].as_str();
    println!(
        "static_maps ({}): maps {} in the {} world; seeds 0..{} (MNR 0..{}), output {}",
        format!("{:?}", o.scale).to_lowercase(),
        o.maps.join(", "),
        o.args.world,
        seeds.len(),
        mnr_seeds.len(),
        o.out.display()
    );

    // 1. Pre-data set and pre-trained networks (cached).
    let data_prefix = PathBuf::from("data/pre_dataset");
    let data = ensure_mn_data(&data_prefix)?;
    // `results/pretrain` is shared with pretrain_mn and dynamic_map (same seed and budget,
    // deterministic: the same networks); --smoke keeps its tiny ones to itself.
    let (plan, pretrain_dir) = o.args.pretraining(&o.out);
    let pre = ensure_pretrained(&pretrain_dir, &data, plan)?;
    println!("pre-trained MN and CAML in {} ({:.0} s)", pretrain_dir.display(), pre.seconds);

    // 2. Table 2 / Fig. 10: every method on both T-MAPs.
    let mut train = TrainConfig { world: o.world.clone(), ..TrainConfig::default() };
    train.mn.checkpoint = pre.mn.clone();
    train.caml.checkpoint = pre.caml.clone();
    let episodes = o.args.apply_scale(&mut train);
    // Times to solve count env steps under an env-step budget, iterations under an episode budget.
    let unit = TimeUnit::of(&train);
    println!("budget per run: {}", mapless::run::budget_text(&train));
    // MNR, the negative control, runs fewer seeds (docs/PROTOCOL.md): a second experiment.
    let experiment = |name: &str, methods: Vec<RewardKind>, seeds: &[u64], runs: &str| ExperimentConfig {
        name: name.into(),
        maps: o.maps.to_vec(),
        methods,
        seeds: seeds.to_vec(),
        output: Some(o.out.join(runs)),
        jobs: o.jobs,
        data: DataConfig { pre_dataset: data_prefix.clone() },
        train: train.clone(),
    };
    let main = experiment("static_maps", vec![RewardKind::Er, RewardKind::ErCaml, RewardKind::ErMnr], &seeds, "runs");
    let mnr = experiment("static_maps_mnr", vec![RewardKind::Mnr], &mnr_seeds, "runs_mnr");
    main.validate("static_maps")?;
    mnr.validate("static_maps_mnr")?;
    let t0 = Instant::now();
    let mut summaries = run_experiment(&main)?;
    summaries.extend(run_experiment(&mnr)?);
    let training_seconds = t0.elapsed().as_secs_f64();
    let tables = o.out.join("tables");
    let figures = o.out.join("figures");
    std::fs::create_dir_all(&tables)?;
    write_table2(&summaries, &o.maps, &tables)?;
    // What every figure below depends on: the commit, the Pre-data set and the networks, by sha256.
    let inputs = mapless::provenance::dataset_and_networks(&data_prefix, &[("pre-trained MN", &pre.mn), ("meta-trained CAML", &pre.caml)]);
    mapless::output::write(tables.join("provenance.md"), mapless::provenance::provenance_markdown(&inputs)?.as_bytes())?;
    // The statistics of docs/PROTOCOL.md beside the paper's metrics, and the time-to-solve curves.
    let outcomes: Vec<RunOutcome> = summaries.iter().map(|s| RunOutcome::new(s, unit)).collect();
    let maps = o.maps.to_vec();
    let statistics = statistics_markdown(&outcomes, &maps, &METHODS)?;
    mapless::output::write(tables.join("statistics.md"), statistics.as_bytes())?;
    save_panels(figures.join("km_time_to_solve.png"), &km_panels(&outcomes, &maps, &METHODS), 560, 400)?;
    println!("\nStatistics (docs/PROTOCOL.md):\n{statistics}");
    fig10(&summaries, &maps, &figures)?;

    // 3. Fig. 11: the path of a converged ER+MNR policy (seed 0) on each T-MAP.
    let run_dir =
        |map: &str, method: RewardKind, seed: u64| o.out.join("runs").join(map).join(method_slug(method)).join(format!("seed_{seed}"));
    for map in o.maps.iter().map(String::as_str) {
        let agent = ppo::PpoAgent::load(run_dir(map, RewardKind::ErMnr, 0).join("policy"))?;
        let m = navsim::builtin::map(map)?;
        let ep = policy_episode(&agent, map, 0, false)?;
        let expert = agent_episode(map, 0, &mut expert_for(&m)?)?;
        MapFigure::new(&m)
            .title(format!("Fig. 11: {map}, ER+MNR policy (seed 0): {:?} in {} steps", ep.outcome, ep.poses.len() - 1))
            .trajectory(&ep.poses, "ER+MNR policy (mean action)")
            .trajectory(&expert.poses, format!("A* + DWA expert ({} steps)", expert.poses.len() - 1))
            .save(figures.join(format!("fig11_path_{map}.png")))?;
    }

    // 4. Fig. 9: φ along that path on t_map_1, before and after training (MN and CAML, seed 0).
    fig9(t1, &train, &data, &pre.mn, &pre.caml, &run_dir(t1, RewardKind::ErMnr, 0), &run_dir(t1, RewardKind::ErCaml, 0), &figures)?;

    // 5. Table 3: t_map_1 policies on the GT-MAPs, no updates; the protocol's one evaluation.
    // Independent evaluations, each seeded by its own seed: both cores, the same numbers in the same order.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(o.jobs).build()?;
    let table3_methods = [RewardKind::ErMnr, RewardKind::ErCaml];
    let mut cases: Vec<(&str, RewardKind, u64)> = Vec::new();
    for gt in &o.gt_maps {
        for method in table3_methods {
            cases.extend(seeds.iter().map(|&seed| (gt.as_str(), method, seed)));
        }
    }
    let table3_clock = Instant::now();
    let evaluated: Vec<mapless::Result<_>> = pool.install(|| {
        use rayon::prelude::*;
        cases
            .par_iter()
            .map(|&(gt, method, seed)| {
                let agent = ppo::PpoAgent::load(run_dir(t1, method, seed).join("policy"))?;
                evaluate_both(&agent, gt, o.world.as_ref(), episodes, 10_000 + seed * 1000)
            })
            .collect()
    });
    let table3_seconds = table3_clock.elapsed().as_secs_f64();
    let mut evaluated = evaluated.into_iter();
    let mut t3 = Vec::new();
    let mut rows3 = Vec::new();
    // per (GT map, method): the per-seed stochastic-policy success rates, for C4
    let mut transfer_rates: Vec<(String, RewardKind, Vec<f64>)> = Vec::new();
    for gt in o.gt_maps.iter().map(String::as_str) {
        for method in table3_methods {
            let (mut det, mut sto) = (Vec::new(), Vec::new());
            for &seed in &seeds {
                let (s, d) = evaluated.next().expect("one evaluation per (map, method, seed)")?;
                let cells =
                    [gt.to_string(), method.label().into(), seed.to_string(), d.success_rate.to_string(), s.success_rate.to_string()];
                t3.push([&cells[..], &[episodes.to_string()]].concat());
                det.push(d.success_rate);
                sto.push(s.success_rate);
            }
            rows3.push((gt, method, rate_ci(&sto, 0)?, rate_ci(&det, 0)?));
            transfer_rates.push((gt.to_string(), method, sto));
        }
    }
    let header = ["map", "method", "seed", "deterministic_success", "stochastic_success", "episodes"];
    mapless::output::write(tables.join("table3.csv"), mapless::output::csv_text(&header, t3).as_bytes())?;
    let mut md3 = format!(
        "| map | method | success, stochastic policy: mean of {n} seeds [95 % CI] | success, mean action: mean of {n} seeds [95 % CI] |\n|---|---|---|---|\n",
        n = seeds.len()
    );
    for (gt, method, s, d) in &rows3 {
        md3.push_str(&format!("| {gt} | {} | {} | {} |\n", method.label(), fmt_rate_ci(s), fmt_rate_ci(d)));
    }
    md3.push_str(&format!("\n{episodes} episodes per seed and mode, the same reset seeds for both modes.\n"));
    mapless::output::write(tables.join("table3.md"), md3.as_bytes())?;
    println!("\nTable 3 (t_map_1 policies on the GT-MAPs; {} evaluations in {table3_seconds:.0} s, jobs {}):\n{md3}", cases.len(), o.jobs);

    // 6. Fig. 13: ER+MNR on gt_map_2 from the t_map_1 model versus from scratch.
    // Independent runs: both cores, like the main sweep.
    // C5 of docs/PROTOCOL.md: half the seeds, as for MNR.
    let jobs: Vec<(u64, bool)> = mnr_seeds.iter().flat_map(|&s| [(s, true), (s, false)]).collect();
    let in_order: Vec<usize> = (0..jobs.len()).collect();
    let done: Vec<Result<RunSummary, mapless::Error>> = pool.install(|| {
        on_workers(&jobs, &in_order, o.jobs, |&(seed, from_t_map_1)| {
            let source = run_dir(t1, RewardKind::ErMnr, seed);
            let mut settings = train.clone();
            let kind = if from_t_map_1 { "from_t_map_1" } else { "from_scratch" };
            if from_t_map_1 {
                settings.init_policy = Some(source.join("policy"));
                settings.mn.checkpoint = source.join("potential.safetensors");
            }
            let spec = RunSpec {
                map: o.gt_maps[1].clone(),
                method: RewardKind::ErMnr,
                seed,
                dir: o.out.join("fig13").join(kind).join(format!("seed_{seed}")),
            };
            run_one(&spec, &settings, Some(&data), true, &mut |_| {})
        })
    });
    let done: Vec<RunSummary> = done.into_iter().collect::<Result<_, _>>()?;
    let transfer: Vec<RunSummary> = done.iter().step_by(2).cloned().collect();
    let scratch: Vec<RunSummary> = done.iter().skip(1).step_by(2).cloned().collect();
    // C5's outcomes: from the T-MAP 1 model, and from scratch.
    let outcomes_of = |runs: &[RunSummary]| runs.iter().map(|s| RunOutcome::new(s, unit)).collect::<Vec<_>>();
    let adaptation = [outcomes_of(&transfer), outcomes_of(&scratch)];
    fig13(&o, &data, &pre.mn, &run_dir(t1, RewardKind::ErMnr, 0), (&transfer, &scratch), &adaptation, &figures, &tables)?;

    // 7. The claims C1–C5 of docs/PROTOCOL.md, and their verdicts (Holm over the family; C6 and
    // C7 come from dynamic_map, which completes the family).
    let mnr_rates = |gt: &str| transfer_rates.iter().find(|(m, k, _)| m == gt && *k == RewardKind::ErMnr).map(|(_, _, r)| r.clone());
    let gt_rates = [mnr_rates(&o.gt_maps[0]).unwrap_or_default(), mnr_rates(&o.gt_maps[1]).unwrap_or_default()];
    let claims = static_claims(&outcomes, &maps, &o.gt_maps, &gt_rates, &adaptation)?;
    mapless::output::write(tables.join("claims.csv"), claims::claims_csv(&claims)?.as_bytes())?;
    let verdicts = claims::verdicts_markdown(&claims)?;
    mapless::output::write(tables.join("verdicts.md"), verdicts.as_bytes())?;
    println!("\nClaims (docs/PROTOCOL.md):\n{verdicts}");

    let total = started.elapsed().as_secs_f64();
    let timing = format!("training sweep {training_seconds:.0} s, whole example {total:.0} s ({:.1} min), jobs {}\n", total / 60.0, o.jobs);
    mapless::output::write(tables.join("wall_time.txt"), timing.as_bytes())?;
    println!("{timing}");
    if let Some(dir) = &o.publish {
        mapless::report::publish(&o.out, dir)?;
        println!("published figures and tables to {}", dir.display());
    }
    Ok(())
}

fn write_table2(summaries: &[RunSummary], maps: &[String], tables: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let rows = table_rows(summaries, maps, &METHODS);
    let (md, csv) = mapless::report::format_table(&rows);
    let per_run = mapless::report::runs_csv(summaries, &[], |_| Vec::new());
    mapless::output::write(tables.join("table2.csv"), csv.as_bytes())?;
    mapless::output::write(tables.join("table2.md"), md.as_bytes())?;
    mapless::output::write(tables.join("runs.csv"), per_run.as_bytes())?;
    println!("\nTable 2:\n{md}");
    Ok(())
}

/// C1–C5 on this example's runs: `runs` on the T-MAPs, the per-seed GT-MAP success rates of the
/// T-MAP 1 ER+MNR policies, and the GT-MAP 2 runs from the T-MAP 1 model and from scratch.
fn static_claims(
    runs: &[RunOutcome],
    maps: &[String],
    gt_maps: &[String; 2],
    gt_rates: &[Vec<f64>; 2],
    adaptation: &[Vec<RunOutcome>; 2],
) -> Result<Vec<ClaimResult>, mapless::Error> {
    let mut out = Vec::new();
    for (map, suffix) in maps.iter().zip(["a", "b"]) {
        let (mnr, er, caml) =
            (select(runs, map, RewardKind::ErMnr), select(runs, map, RewardKind::Er), select(runs, map, RewardKind::ErCaml));
        if !mnr.is_empty() && !er.is_empty() {
            let statement = format!("ER+MNR needs fewer training {} than ER on {map}", TimeUnit::of_runs(runs.iter()).label());
            out.push(claims::fewer_iterations_claim(&format!("C1{suffix}"), statement, ("ER+MNR", &mnr), ("ER", &er))?);
        }
        if !mnr.is_empty() && !caml.is_empty() {
            out.push(claims::non_inferior_claim(&format!("C2{suffix}"), map, &mnr, &caml)?);
        }
    }
    let control: Vec<(String, Vec<f64>)> = maps
        .iter()
        .map(|m| (m.clone(), select(runs, m, RewardKind::Mnr).iter().map(|r| r.max_success_rate).collect::<Vec<f64>>()))
        .filter(|(_, r)| !r.is_empty())
        .collect();
    if !control.is_empty() {
        out.push(claims::negative_control_claim(&control, 0)?);
    }
    if !gt_rates[0].is_empty() {
        out.push(claims::transfer_success_claim(&gt_maps[0], &gt_rates[0], 0)?);
    }
    if !gt_rates[0].is_empty() && !gt_rates[1].is_empty() {
        let statement = format!("T-MAP 1 ER+MNR policies succeed less on {} than on {}", gt_maps[1], gt_maps[0]);
        out.push(claims::higher_success_claim("C4b", statement, (&gt_maps[0], &gt_rates[0]), (&gt_maps[1], &gt_rates[1]), 0)?);
    }
    let [from_t_map_1, scratch] = adaptation;
    if !from_t_map_1.is_empty() && !scratch.is_empty() {
        let statement = format!("on {}, ER+MNR from the T-MAP 1 model converges faster than from scratch", gt_maps[1]);
        let (a, b): (Vec<&RunOutcome>, Vec<&RunOutcome>) = (from_t_map_1.iter().collect(), scratch.iter().collect());
        out.push(claims::fewer_iterations_claim("C5", statement, ("from T-MAP 1", &a), ("from scratch", &b))?);
    }
    Ok(claims::merge(&[out]))
}

fn fig10(summaries: &[RunSummary], maps: &[String], figures: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let panels = mapless::report::success_rate_panels(summaries, maps, &METHODS, "Fig. 10: ");
    save_panels(figures.join("fig10_success_rate.png"), &panels, 620, 420)?;
    Ok(())
}

fn mn_scorer(path: &Path, data: &mnreward::Dataset) -> Result<MnScorer, mnreward::Error> {
    MnScorer::new(MatchingNetwork::load(path)?, data.clone(), 1, mnreward::ScorerConfig::default())
}

fn caml_scorer(path: &Path, data: &mnreward::Dataset) -> Result<CamlScorer, mnreward::Error> {
    CamlScorer::new(Caml::load(path)?, data.clone(), 1, mnreward::CamlTrainConfig::default())
}

fn curve(label: &str, phi: &[f32]) -> Series {
    Series::new(label, phi.iter().enumerate().map(|(t, &p)| (t as f64, p as f64)).collect())
}

#[allow(clippy::too_many_arguments)]
fn fig9(
    t1: &str,
    train: &TrainConfig,
    data: &mnreward::Dataset,
    mn: &Path,
    caml: &Path,
    mnr_run: &Path,
    caml_run: &Path,
    figures: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let agent = ppo::PpoAgent::load(mnr_run.join("policy"))?;
    let cfg = navsim::EnvConfig::for_map(&navsim::builtin::map(t1)?);
    let episode = policy_episode(&agent, t1, 0, false)?;
    let path = mn_trajectory(&episode.observations, cfg.laser.beams, episode.arrived(), t1);
    // "After": each run's potential rebuilt as the run built it, then restored to its final state
    // (weights, support set, L′): the φ the agent was shaped with at the end, not a re-scoring.
    let final_potential = |method: RewardKind, dir: &Path| -> Result<mapless::train::BoxedPotential, Box<dyn std::error::Error>> {
        let spec = RunSpec { map: t1.into(), method, seed: 0, dir: dir.to_path_buf() };
        let mut p = mapless::train::build_potential(&spec, train, Some(data))?.ok_or("the method has a potential")?;
        p.restore_state(&dir.join(mapless::run::POTENTIAL_STATE))?;
        Ok(p)
    };
    let before = phi_along(&mut mn_scorer(mn, data)?, &path)?;
    let after = phi_along(final_potential(RewardKind::ErMnr, mnr_run)?.as_mut(), &path)?;
    let caml_before = phi_along(&mut caml_scorer(caml, data)?, &path)?;
    let caml_after = phi_along(final_potential(RewardKind::ErCaml, caml_run)?.as_mut(), &path)?;
    let a = LineChart::new(format!("Fig. 9a: MN on the {t1} ER+MNR path"), "step", "φ")
        .y_range(0.0, 1.0)
        .series(curve("pre-trained MN (before PPO training)", &before))
        .series(curve("fine-tuned MN (after training)", &after));
    let b = LineChart::new("Fig. 9b: CAML on the same path", "step", "φ")
        .y_range(0.0, 1.0)
        .series(curve("meta-trained CAML", &caml_before))
        .series(curve("CAML adapted during ER+CAML training", &caml_after));
    save_panels(figures.join("fig9_phi_before_after.png"), &[a, b], 560, 400)?;
    println!(
        "Fig. 9: MN φ along the path {:.2} -> {:.2} before, {:.2} -> {:.2} after; CAML {:.2} -> {:.2} / {:.2} -> {:.2}",
        before[0],
        before.last().unwrap(),
        after[0],
        after.last().unwrap(),
        caml_before[0],
        caml_before.last().unwrap(),
        caml_after[0],
        caml_after.last().unwrap()
    );
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn fig13(
    o: &Options,
    data: &mnreward::Dataset,
    pretrained_mn: &Path,
    t_map_1_run: &Path,
    (transfer, scratch): (&[RunSummary], &[RunSummary]),
    [from_t1, fresh]: &[Vec<RunOutcome>; 2],
    figures: &Path,
    tables: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    // (a) φ on gt_map_2 along the expert's path: the pre-trained MN and the MN evolved on t_map_1.
    let gt_map_2 = navsim::builtin::map(&o.gt_maps[1])?;
    let episode = agent_episode(&o.gt_maps[1], 0, &mut expert_for(&gt_map_2)?)?;
    let expert = mn_trajectory(&episode.observations, navsim::EnvConfig::for_map(&gt_map_2).laser.beams, episode.arrived(), &o.gt_maps[1]);
    let pre = phi_along(&mut mn_scorer(pretrained_mn, data)?, &expert)?;
    let evolved = phi_along(&mut mn_scorer(&t_map_1_run.join("potential.safetensors"), data)?, &expert)?;
    let a = LineChart::new("Fig. 13a: φ along the expert path on gt_map_2", "step", "φ")
        .y_range(0.0, 1.0)
        .series(curve("pre-trained MN", &pre))
        .series(curve("MN evolved on t_map_1", &evolved));
    // (b) success-rate curves.
    let series = |label: &str, runs: &[RunSummary]| {
        let curves: Vec<Vec<(f64, f64)>> = runs.iter().map(|s| s.curve.iter().map(|&(i, r)| (i as f64, r)).collect()).collect();
        let (mean, band) = mean_and_ci_band(&curves, 0);
        Series { label: format!("{label} (mean of {}, band = 95 % CI)", runs.len()), points: mean, band: Some(band) }
    };
    let b = LineChart::new("Fig. 13b: ER+MNR training on gt_map_2", "iteration", "success rate (last 25)")
        .y_range(0.0, 1.05)
        .series(series("from the t_map_1 model", transfer))
        .series(series("from scratch", scratch));
    // (c) C5's statistic: the fraction of runs solved by time t.
    let axis = TimeUnit::of_runs(from_t1.iter()).axis();
    let mut c = LineChart::new("Fig. 13c: time to solve on gt_map_2", axis, "fraction of runs solved").y_range(0.0, 1.05);
    for (label, runs) in [("from the t_map_1 model", from_t1), ("from scratch", fresh)] {
        if let Some(series) = km_series(label, &runs.iter().collect::<Vec<_>>()) {
            c = c.series(series);
        }
    }
    save_panels(figures.join("fig13_transfer_gt_map_2.png"), &[a, b, c], 560, 400)?;
    let mean = |runs: &[RunSummary]| {
        let its: Vec<f64> = runs.iter().filter_map(|s| s.training_iterations.map(|i| i as f64)).collect();
        let rate = runs.iter().map(|s| s.max_success_rate).sum::<f64>() / runs.len() as f64;
        (rate, (!its.is_empty()).then(|| its.iter().sum::<f64>() / its.len() as f64))
    };
    let (tr, ti) = mean(transfer);
    let (sr, si) = mean(scratch);
    let md = format!(
        "| ER+MNR on gt_map_2 | average maximum success rate | average training iterations |\n|---|---|---|\n| from the t_map_1 model | {} | {} |\n| from scratch | {} | {} |\n",
        fmt_rate(tr),
        fmt_iterations(ti),
        fmt_rate(sr),
        fmt_iterations(si)
    );
    mapless::output::write(tables.join("fig13.md"), md.as_bytes())?;
    // C5's per-run table: which start each gt_map_2 run had, then the runs.csv columns.
    let both: Vec<RunSummary> = transfer.iter().chain(scratch).cloned().collect();
    let start =
        |s: &RunSummary| vec![if transfer.iter().any(|t| t.spec.dir == s.spec.dir) { "from_t_map_1" } else { "from_scratch" }.to_string()];
    mapless::output::write(tables.join("fig13_runs.csv"), mapless::report::runs_csv(&both, &["start"], start).as_bytes())?;
    println!("\nFig. 13 (gt_map_2):\n{md}");
    Ok(())
}

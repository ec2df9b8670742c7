//! Pre-trains the matching network (Algorithm 1) and meta-trains the CAML baseline on the
//! Pre-data set, saves both (or reuses them if `--out` already holds them), and draws Fig. 5 (training curves) and Fig. 6 (φ along an expert
//! path and a colliding path, on a held-out Pre-MAP and on the unseen T-MAP 2).
//!
//! ```text
//! cargo run --release --example pretrain_mn [-- --seed 0 --iterations 600 --out results/pretrain_heldout --figures docs/figures --data data/pre_dataset]
//! ```
//!
//! Validation is leave-one-map-out: `pre_map_5` is held out of training and its episodes are the
//! validation set. The Pre-data set is read from `data/pre_dataset.*` (collected first if absent).
//! These are diagnostic networks: the experiments' networks (`results/pretrain`, made by
//! `static_maps` with the same seed and iterations) are trained on all five Pre-MAPs, as the
//! paper's were, so they have no held-out map to validate on.

use std::path::PathBuf;

use clap::Parser;
use mapless::report::figures::{save_panels, LineChart, Series};
use mapless::rollout::{agent_episode, expert_for, mn_trajectory, phi_along, to_mn_dataset, StraightToGoal};
use mapless::run::cache::{ensure_pretrained, PretrainPlan};
use mnreward::{CamlScorer, CamlTrainConfig, MnScorer, ScorerConfig};
use planners::dataset::{self, CollectConfig, PreDataset};

use mapless::run::cache::HELD_OUT_MAP as HELD_OUT;

/// Pre-trains the matching network and meta-trains CAML on the Pre-data set; draws Figs. 5 and 6.
#[derive(Parser)]
struct Args {
    /// Seed of pre-training, meta-training and the scorers' support sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// MN pre-training iterations (Adam steps of Algorithm 1).
    #[arg(long, value_name = "N", default_value_t = PretrainPlan::default().mn_iterations)]
    iterations: usize,
    /// Directory of the networks (reused if it already holds them). These diagnostic networks hold
    /// one Pre-MAP out for validation; the experiments' networks (`results/pretrain`) see all five.
    #[arg(long, value_name = "DIR", default_value = "results/pretrain_heldout")]
    out: PathBuf,
    /// Directory of Figs. 5 and 6.
    #[arg(long, value_name = "DIR", default_value = "docs/figures")]
    figures: PathBuf,
    /// Prefix of the Pre-data set (PREFIX.ron, PREFIX.safetensors); collected there if absent.
    #[arg(long, value_name = "PREFIX", default_value = "data/pre_dataset")]
    data: PathBuf,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    mapless::init_runtime();
    let Args { seed, iterations, out, figures, data: data_prefix } = Args::parse();
    println!("pretrain_mn: seed {seed}, held-out map {HELD_OUT}");

    let pre = match PreDataset::load(&data_prefix) {
        Ok(d) => d,
        Err(e) => {
            println!("no Pre-data set at {} ({e}); collecting it", data_prefix.display());
            let mut d = dataset::collect(&CollectConfig::default(), &|_| {})?;
            d.save(&data_prefix)?;
            d
        }
    };
    let data = to_mn_dataset(&pre);
    println!(
        "Pre-data set: {} trajectories ({} successes) on {:?}",
        data.len(),
        data.trajectories.iter().filter(|t| t.success).count(),
        data.maps()
    );

    // --- MN (Algorithm 1) and CAML (first-order MAML over per-Pre-MAP tasks), cached in --out ---
    let plan = PretrainPlan { mn_iterations: iterations, seed, hold_out: Some(HELD_OUT.into()), ..PretrainPlan::default() };
    let pre_trained = ensure_pretrained(&out, &data, plan)?;
    let mn = mnreward::MatchingNetwork::load(&pre_trained.mn)?;
    let caml = mnreward::Caml::load(&pre_trained.caml)?;
    let history = pre_trained.mn_history.clone();
    let report_curve = |name: &str, h: &mnreward::History| {
        if let Some(e) = h.entries.last() {
            println!(
                "{name}: {} iterations, train accuracy {:.3}, held-out ({HELD_OUT}) accuracy {}, {:.1} s",
                e.iteration,
                e.accuracy,
                e.val_accuracy.map_or("-".into(), |v| format!("{v:.3}")),
                e.elapsed_s
            );
        }
    };
    report_curve("MN", &history);
    report_curve("CAML", &pre_trained.caml_history);
    println!("MN: {} parameters -> {}; CAML -> {}", mn.num_parameters(), pre_trained.mn.display(), pre_trained.caml.display());

    // --- Fig. 5: loss and accuracy curves ---
    let pts = |f: &dyn Fn(&mnreward::LogEntry) -> Option<f32>| -> Vec<(f64, f64)> {
        history.entries.iter().filter_map(|e| f(e).map(|v| (e.iteration as f64, v as f64))).collect()
    };
    let loss = LineChart::new(format!("Fig. 5a: MN loss (seed {seed})"), "iteration", "NLL")
        .series(Series::new("train (Pre-MAPs 1-4)", pts(&|e| Some(e.loss))))
        .series(Series::new(format!("held out ({HELD_OUT})"), pts(&|e| e.val_loss)));
    let acc = LineChart::new(format!("Fig. 5b: MN accuracy (seed {seed})"), "iteration", "query accuracy")
        .y_range(0.0, 1.0)
        .series(Series::new("train (Pre-MAPs 1-4)", pts(&|e| Some(e.accuracy))))
        .series(Series::new(format!("held out ({HELD_OUT})"), pts(&|e| e.val_accuracy)));
    save_panels(figures.join("fig5_mn_pretraining.png"), &[loss, acc], 520, 380)?;

    // --- Fig. 6: φ along a successful and a colliding path ---
    let beams = 90;
    // A fresh scorer over the saved network (support drawn from the Pre-data set).
    let scorer = |_: &mnreward::MatchingNetwork| -> Result<MnScorer, mnreward::Error> {
        MnScorer::new(mnreward::MatchingNetwork::load(&pre_trained.mn)?, data.clone(), 1, ScorerConfig { seed, ..ScorerConfig::default() })
    };
    let mut panels = Vec::new();
    // The held-out Pre-MAP: one expert success and one collision from its part of the data set.
    let success = pre.trajectories.iter().find(|t| t.meta.map == HELD_OUT && t.success()).ok_or("no held-out success")?;
    let failure = pre
        .trajectories
        .iter()
        .find(|t| t.meta.map == HELD_OUT && t.meta.outcome == navsim::Outcome::Collided)
        .ok_or("no held-out collision")?;
    let as_traj = |t: &planners::dataset::RecordedTrajectory| {
        let (scans, extras, len) = t.features(true);
        mnreward::Trajectory { scans, extras, len, success: t.success(), map: t.meta.map.clone() }
    };
    let mut phi_mn = scorer(&mn)?;
    let a = phi_along(&mut phi_mn, &as_traj(success))?;
    let b = phi_along(&mut phi_mn, &as_traj(failure))?;
    let mut caml_scorer = CamlScorer::new(caml.duplicate()?, data.clone(), 1, CamlTrainConfig { seed, ..CamlTrainConfig::default() })?;
    let c = phi_along(&mut caml_scorer, &as_traj(success))?;
    let d = phi_along(&mut caml_scorer, &as_traj(failure))?;
    panels.push(phi_chart(
        format!("Fig. 6a: {HELD_OUT} (held out)"),
        &[("MN, expert success", &a), ("MN, collision", &b), ("CAML, expert success", &c), ("CAML, collision", &d)],
    ));
    report("held-out", &a, &b);
    // T-MAP 2, never seen: the expert's path and a straight-at-the-goal run into the wall.
    let t_map_2 = navsim::builtin::map("t_map_2")?;
    let expert = agent_episode("t_map_2", seed, &mut expert_for(&t_map_2)?)?;
    let crash = agent_episode("t_map_2", seed, &mut StraightToGoal)?;
    let as_mn = |e: &navsim::rollout::EpisodeRecord| mn_trajectory(&e.observations, beams, e.arrived(), "t_map_2");
    println!(
        "t_map_2: expert {:?} in {} steps, straight-to-goal {:?} in {} steps",
        expert.outcome,
        expert.poses.len() - 1,
        crash.outcome,
        crash.poses.len() - 1
    );
    let a = phi_along(&mut phi_mn, &as_mn(&expert))?;
    let b = phi_along(&mut phi_mn, &as_mn(&crash))?;
    let c = phi_along(&mut caml_scorer, &as_mn(&expert))?;
    let d = phi_along(&mut caml_scorer, &as_mn(&crash))?;
    panels.push(phi_chart(
        "Fig. 6b: t_map_2 (unseen)".into(),
        &[("MN, expert", &a), ("MN, straight to goal (collides)", &b), ("CAML, expert", &c), ("CAML, straight to goal", &d)],
    ));
    report("t_map_2", &a, &b);
    save_panels(figures.join("fig6_phi_along_paths.png"), &panels, 560, 400)?;
    println!("wrote {} and {}", figures.join("fig5_mn_pretraining.png").display(), figures.join("fig6_phi_along_paths.png").display());
    Ok(())
}

fn phi_chart(title: String, curves: &[(&str, &Vec<f32>)]) -> LineChart {
    curves.iter().fold(LineChart::new(title, "step", "φ").y_range(0.0, 1.0), |chart, (label, phi)| {
        chart.series(Series::new(*label, phi.iter().enumerate().map(|(t, &p)| (t as f64, p as f64)).collect()))
    })
}

/// Prints the three observations the paper makes about φ.
fn report(label: &str, success: &[f32], failure: &[f32]) {
    let last = |v: &[f32]| *v.last().unwrap_or(&f32::NAN);
    println!(
        "{label}: success path φ start {:.3} -> end {:.3}; collision path φ start {:.3} -> end {:.3} (min {:.3})",
        success[0],
        last(success),
        failure[0],
        last(failure),
        failure.iter().copied().fold(f32::INFINITY, f32::min)
    );
}

//! Potential quality (the ceiling issue, item 4): how well each shaping potential tells states
//! apart, measured on a fixed probe set per map, without any training.
//!
//! ```text
//! cargo run --release --example potential_quality                      # T-MAP 1 v2 and T-MAP 2 v2, gazebo, 20 probes per kind
//! cargo run --release --example potential_quality -- --random-mn results/pretrain_random/mn.safetensors \
//!     --run results/pilot_controls_fine_tuned_mn/t_map_1_v2/er_mnr/seed_100
//! cargo run --release --example potential_quality -- --cost-to-go results/cost_to_go/cost_to_go.safetensors
//! cargo run --release --example potential_quality -- --smoke --out /tmp/q   # seconds: tiny networks, 2 probes per kind
//! ```
//!
//! **Probe set** (per map, in the chosen world): the A* + DWA expert from reset seeds
//! 50 000 + k, the random agent (the Pre-data set's) from 60 000 + k, and, for each `--run`, its
//! final policy's mean action from 70 000 + k; k = 0 … `--episodes` − 1.
//!
//! **Potentials:** the pre-trained MN and CAML (`results/pretrain`, made on demand as the
//! examples do), a random-weight MN (`--random-mn`), each `--run`'s fine-tuned MN
//! (`RUN/potential.safetensors`), a learned cost-to-go (`--cost-to-go`), and the privileged geodesic oracle φ = 1 − d_geo/d_geo(s₀). The
//! networks score each probe from a fresh episode (support-set seed 0).
//!
//! **Metrics** over every state s_t of every probe:
//! - ROC AUC of φ(s_t) for "this episode arrives" (0.5: φ does not tell arriving episodes apart);
//! - Spearman ρ between φ(s_t) and −d_geo(s_t) (1: φ rises exactly as the geodesic distance falls);
//! - φ's spread: mean, standard deviation, and the 10th–90th percentile range (the paper says MN
//!   outputs sit near 0.5).
//!
//! It writes `OUT/quality.md`, `OUT/quality.csv` and `OUT/phi_along.png` (φ along one arriving,
//! one colliding and one timed-out probe per map and potential, where the probe set has one).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use clap::Parser;
use mapless::config::{env_config, load_map};
use mapless::report::figures::{save_panels, LineChart, Series};
use mapless::rollout::{expert_for, mn_trajectory, phi_along, to_mn_dataset, PolicyController};
use mapless::run::cache::{ensure_pre_data, ensure_pretrained, PretrainPlan};
use mapless::train::GeodesicOracle;
use mnreward::{Caml, CamlScorer, MatchingNetwork, MnScorer, OnlinePotential, ScorerConfig};
use navsim::rollout::{drive_agent, drive_one, EpisodeRecord};
use navsim::{Env, Outcome};
use planners::{RandomAgent, RandomAgentConfig};

/// Potential quality on a fixed probe set.
#[derive(Parser)]
struct Args {
    /// Maps to probe.
    #[arg(long, num_args = 1.., default_values_t = ["t_map_1_v2".to_string(), "t_map_2_v2".to_string()])]
    maps: Vec<String>,
    /// World profile of the probes (docs/world.md).
    #[arg(long, value_parser = ["ideal", "gazebo"], default_value = "gazebo")]
    world: String,
    /// Probe episodes per kind (expert, random agent, each run's policy) and map.
    #[arg(long, default_value_t = 20)]
    episodes: u64,
    /// A random-weight MN (`mapless pretrain --mn-iterations 0 --caml-iterations 0`).
    #[arg(long, value_name = "WEIGHTS")]
    random_mn: Option<PathBuf>,
    /// A learned cost-to-go (`mapless cost-to-go`), scored as ER+CostToGo's φ = 1 − d̂(s)/d̂(s₀).
    #[arg(long, value_name = "WEIGHTS")]
    cost_to_go: Option<PathBuf>,
    /// A finished ER+MNR run: its fine-tuned MN is scored, and its policy adds probes.
    #[arg(long = "run", value_name = "DIR")]
    runs: Vec<PathBuf>,
    /// The Pre-data set (made on demand, seed 2020).
    #[arg(long, default_value = "data/pre_dataset")]
    data: PathBuf,
    /// Output directory.
    #[arg(long, default_value = "results/potential_quality")]
    out: PathBuf,
    /// Seconds: tiny pre-trained networks in OUT/pretrain, 2 probes per kind, T-MAP 1 v2 only.
    #[arg(long)]
    smoke: bool,
}

/// One probe episode: its MN inputs, its poses and how it ended.
struct Probe {
    kind: String,
    episode: EpisodeRecord,
    /// d_geo(s_t) of each state, from the oracle's field of this episode's goal.
    d_geo: Vec<f32>,
    /// The oracle's φ of each state.
    oracle_phi: Vec<f32>,
}

/// A named potential that scores a probe.
enum Scorer {
    Network(String, Box<dyn OnlinePotential>),
    CostToGo(mapless::train::CostToGoPotential),
    Oracle,
}

impl Scorer {
    fn name(&self) -> &str {
        match self {
            Scorer::Network(name, _) => name,
            Scorer::CostToGo(_) => "learned cost-to-go",
            Scorer::Oracle => "oracle (privileged)",
        }
    }

    fn phi(&mut self, probe: &Probe, beams: usize, map: &str) -> mapless::Result<Vec<f32>> {
        match self {
            Scorer::Network(_, potential) => {
                let trajectory = mn_trajectory(&probe.episode.observations, beams, probe.episode.arrived(), map);
                phi_along(potential.as_mut(), &trajectory)
            }
            Scorer::CostToGo(potential) => {
                let observations = &probe.episode.observations;
                let episode = potential.begin_flat(&observations[0])?;
                observations.iter().map(|flat| episode.phi_from_flat(flat)).collect()
            }
            Scorer::Oracle => Ok(probe.oracle_phi.clone()),
        }
    }
}

fn probes(
    map_name: &str,
    world: &str,
    episodes: u64,
    runs: &[PathBuf],
    oracle: &mut GeodesicOracle,
) -> mapless::Result<(Vec<Probe>, usize, usize)> {
    let map = Arc::new(load_map(map_name)?);
    let preset = if world == "gazebo" { navsim::WorldPreset::Gazebo } else { navsim::WorldPreset::Ideal };
    let config = env_config(&map, Some(&navsim::world::WorldSection { preset, ..Default::default() }));
    let beams = config.laser.beams;
    let mut env = Env::new(map.clone(), config.clone())?;
    let mut out = Vec::new();
    let mut record = |env: &mut Env,
                      kind: &str,
                      oracle: &mut GeodesicOracle,
                      drive: &mut dyn FnMut(&mut Env) -> mapless::Result<EpisodeRecord>|
     -> mapless::Result<()> {
        let field = oracle.begin(env)?;
        let episode = drive(env)?;
        let d_geo = episode.poses.iter().map(|p| field.distance(p.position())).collect::<mapless::Result<Vec<f32>>>()?;
        let oracle_phi = d_geo.iter().map(|d| 1.0 - d / field.start_distance()).collect();
        out.push(Probe { kind: kind.to_string(), episode, d_geo, oracle_phi });
        Ok(())
    };
    let mut expert = expert_for(&map)?;
    let mut unplanned = 0;
    for k in 0..episodes {
        env.reset(Some(50_000 + k))?;
        match record(&mut env, "expert", oracle, &mut |env| Ok(drive_agent(env, &mut expert)?)) {
            // A noisy start inside the expert's inflated grid has no plan (gen-v1's scoring counts
            // it as a timeout): no probe, and the report says how many.
            Err(mapless::Error::Planner(planners::Error::StartBlocked { .. })) => unplanned += 1,
            other => other?,
        }
    }
    for k in 0..episodes {
        env.reset(Some(60_000 + k))?;
        let mut agent = RandomAgent::new(RandomAgentConfig::default(), &config.robot, 60_000 + k)?;
        record(&mut env, "random agent", oracle, &mut |env| Ok(drive_agent(env, &mut agent)?))?;
    }
    for run in runs {
        let agent = ppo::PpoAgent::load(run.join("policy"))?;
        let label = format!("policy ({})", run_label(run));
        for k in 0..episodes {
            env.reset(Some(70_000 + k))?;
            let mut policy = PolicyController::mean(&agent, &config)?;
            record(&mut env, &label, oracle, &mut |env| drive_one(env, &mut policy))?;
        }
    }
    Ok((out, beams, unplanned))
}

/// A run's short name in titles and legends: its directory's last component (`seed_100`).
fn run_label(run: &Path) -> String {
    run.file_name().map_or_else(|| run.display().to_string(), |n| n.to_string_lossy().into_owned())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = Args::parse();
    if args.smoke {
        args.episodes = 2;
        args.maps = vec!["t_map_1_v2".to_string()];
    }
    std::fs::create_dir_all(&args.out)?;
    let pre = ensure_pre_data(&args.data)?;
    let data = to_mn_dataset(&pre);
    let (plan, dir) = if args.smoke {
        (PretrainPlan { mn_iterations: 20, caml_iterations: 10, ..Default::default() }, args.out.join("pretrain"))
    } else {
        (PretrainPlan::default(), PathBuf::from("results/pretrain"))
    };
    let pretrained = ensure_pretrained(&dir, &data, plan)?;
    let cfg = ScorerConfig { seed: 0, ..ScorerConfig::default() };
    let mn = |path: &Path| -> mapless::Result<Box<dyn OnlinePotential>> {
        Ok(Box::new(MnScorer::new(MatchingNetwork::load(path)?, data.clone(), 1, cfg.clone())?))
    };
    let mut scorers = vec![
        Scorer::Network("pre-trained MN".into(), mn(&pretrained.mn)?),
        Scorer::Network(
            "pre-trained CAML".into(),
            Box::new(CamlScorer::new(Caml::load(&pretrained.caml)?, data.clone(), 1, mnreward::CamlTrainConfig::default())?),
        ),
    ];
    // The weights behind each name, listed under the table.
    let mut sources =
        vec![format!("pre-trained MN: {}", pretrained.mn.display()), format!("pre-trained CAML: {}", pretrained.caml.display())];
    if let Some(path) = &args.random_mn {
        scorers.push(Scorer::Network("random MN".into(), mn(path)?));
        sources.push(format!("random MN: {}", path.display()));
    }
    for run in &args.runs {
        let weights = run.join("potential.safetensors");
        let name = format!("fine-tuned MN ({})", run_label(run));
        scorers.push(Scorer::Network(name.clone(), mn(&weights)?));
        sources.push(format!("{name}: {}; its policy's probes are \"policy ({})\"", weights.display(), run_label(run)));
    }
    if let Some(path) = &args.cost_to_go {
        let laser = mapless::config::env_config(&load_map(&args.maps[0])?, None).laser;
        let env = navsim::EnvConfig { laser, ..navsim::EnvConfig::default() };
        scorers.push(Scorer::CostToGo(mapless::train::CostToGoPotential::load(path, &env)?));
        sources.push(format!("learned cost-to-go: {}", path.display()));
    }
    scorers.push(Scorer::Oracle);

    let mut md = String::from(
        "| map | potential | states | ROC AUC (arrives) | Spearman ρ (φ, −d_geo) | φ mean | φ sd | φ p10–p90 |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut csv = String::from("map,potential,states,auc,spearman,phi_mean,phi_sd,phi_p10,phi_p90\n");
    let mut panels = Vec::new();
    let mut oracle = GeodesicOracle::new(mapless::config::OracleConfig::default());
    let mut left_out: Vec<String> = Vec::new();
    for map in &args.maps {
        let (probes, beams, unplanned) =
            probes(map, &args.world, args.episodes, &args.runs, &mut oracle).map_err(|e| format!("map {map}: {e}"))?;
        if unplanned > 0 {
            println!("{map}: {unplanned} expert probes have no plan from their noisy start and are left out");
            left_out.push(format!("{map}: {unplanned}"));
        }
        let count = |o: Outcome| probes.iter().filter(|p| p.episode.outcome == o).count();
        println!(
            "{map}: {} probes ({} arrive, {} collide, {} time out)",
            probes.len(),
            count(Outcome::Arrived),
            count(Outcome::Collided),
            count(Outcome::TimedOut)
        );
        for scorer in &mut scorers {
            // φ of every probe once; the figure shows the first probe of each outcome.
            let per_probe = probes.iter().map(|p| scorer.phi(p, beams, map)).collect::<mapless::Result<Vec<_>>>()?;
            let mut panel = LineChart::new(format!("{map}: {}", scorer.name()), "step", "φ");
            panel.y_range = Some((-0.05, 1.05));
            for outcome in [Outcome::Arrived, Outcome::Collided, Outcome::TimedOut] {
                if let Some((p, phi)) = probes.iter().zip(&per_probe).find(|(p, _)| p.episode.outcome == outcome) {
                    panel.series.push(Series::new(
                        format!("{} ({outcome:?})", p.kind),
                        phi.iter().enumerate().map(|(t, &v)| (t as f64, v as f64)).collect(),
                    ));
                }
            }
            panels.push(panel);
            let (mut phis, mut labels, mut neg_d) = (Vec::new(), Vec::new(), Vec::new());
            for (p, phi) in probes.iter().zip(&per_probe) {
                phis.extend(phi.iter().map(|&v| v as f64));
                labels.extend(std::iter::repeat_n(p.episode.arrived(), phi.len()));
                neg_d.extend(p.d_geo.iter().map(|&d| -(d as f64)));
            }
            let auc = rlstats::roc_auc(&phis, &labels).map_or(f64::NAN, |v| v);
            let rho = rlstats::spearman(&phis, &neg_d)?;
            let mean = rlstats::mean(&phis)?;
            let sd = (phis.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / phis.len() as f64).sqrt();
            let (p10, p90) = (rlstats::percentile(&phis, 10.0)?, rlstats::percentile(&phis, 90.0)?);
            md.push_str(&format!(
                "| {map} | {} | {} | {auc:.3} | {rho:.3} | {mean:.3} | {sd:.3} | {p10:.3}–{p90:.3} |\n",
                scorer.name(),
                phis.len()
            ));
            csv.push_str(&format!("{map},\"{}\",{},{auc},{rho},{mean},{sd},{p10},{p90}\n", scorer.name(), phis.len()));
        }
    }
    // Issue 27's registered quality figure: over the 100 evaluation resets' start states (reset
    // seeds 10 000 + k, the protocol's world), the rank correlation of d̂(s₀) with d_geo(s₀).
    if let Some(path) = &args.cost_to_go {
        md.push_str("\n| map | start states (reset seeds 10000+k) | Spearman ρ (d̂, d_geo) | mean d̂ / d_geo | mean d / d_geo |\n|---|---|---|---|---|\n");
        for map in &args.maps {
            let map_ = Arc::new(load_map(map)?);
            let world = (args.world == "gazebo")
                .then(|| navsim::world::WorldSection { preset: navsim::world::WorldPreset::Gazebo, ..Default::default() });
            let mut env = Env::new(map_.clone(), env_config(&map_, world.as_ref()))?;
            let potential = mapless::train::CostToGoPotential::load(path, env.config())?;
            let (mut learned, mut geodesic, mut euclid) = (Vec::new(), Vec::new(), Vec::new());
            for k in 0..100u64 {
                env.reset(Some(10_000 + k))?;
                let d_geo = oracle.begin(&env)?.start_distance() as f64;
                learned.push(potential.begin(&env)?.start_distance() as f64);
                geodesic.push(d_geo);
                euclid.push(env.observation().goal_distance as f64 / d_geo);
            }
            let rho = rlstats::spearman(&learned, &geodesic)?;
            let ratio = learned.iter().zip(&geodesic).map(|(a, b)| a / b).sum::<f64>() / learned.len() as f64;
            md.push_str(&format!("| {map} | {} | {rho:.3} | {ratio:.3} | {:.3} |\n", learned.len(), rlstats::mean(&euclid)?));
        }
    }
    md.push_str(&format!(
        "\nProbes per map and kind: {} (expert from reset seeds 50000+k, random agent from 60000+k, each run's policy mean from 70000+k), \
         world {}; networks scored from a fresh episode with support-set seed 0. An AUC of NaN: every probe arrived, or none did.\n\n",
        args.episodes, args.world
    ));
    if !left_out.is_empty() {
        md.push_str(&format!(
            "Expert probes left out because the expert has no plan from their noisy start (per map): {}.\n\n",
            left_out.join(", ")
        ));
    }
    for source in &sources {
        md.push_str(&format!("- {source}\n"));
    }
    mapless::output::write(args.out.join("quality.md"), md.as_bytes())?;
    mapless::output::write(args.out.join("quality.csv"), csv.as_bytes())?;
    save_panels(args.out.join("phi_along.png"), &panels, 480, 440)?;
    print!("{md}");
    Ok(())
}

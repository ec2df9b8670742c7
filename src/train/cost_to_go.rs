//! ER+CostToGo's potential: φ(s) = 1 − d̂(s)/d̂(s₀), the geodesic oracle's form with d̂ a network's
//! estimate of the geodesic distance from the robot's own observation (one scan, the goal's
//! distance and bearing; the `costtogo` crate), and its training set.
//!
//! **Where the labels come from.** On the training maps (by default the five Pre-MAPs, where the
//! MN's expert and random trajectories come from too) the map is known: states are drawn at random
//! free poses with random goals, their scans are rendered, and the label is the oracle's geodesic
//! distance ([`GeodesicOracle`], the same grid). On a run's map nothing but the observation is
//! used, so the potential needs no map and no demonstration there.

use std::sync::Arc;

use costtogo::{CostToGo, CostToGoConfig, FitConfig, Sample};
use navsim::{Env, EnvConfig, Map, Pose};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::oracle::GeodesicOracle;
use navsim::world::WorldSection;

use crate::config::OracleConfig;
use crate::error::{Error, Result};

/// How `mapless cost-to-go` builds its training set and trains the network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostToGoPlan {
    /// The maps the labelled states come from (built-in names or RON files).
    pub maps: Vec<String>,
    /// Random goals per map.
    pub goals_per_map: usize,
    /// Random robot poses per goal.
    pub states_per_goal: usize,
    /// Seed of the states (the fit has its own, `fit.seed`).
    pub seed: u64,
    /// The world the scans are rendered in; absent, each map's own (the Pre-data set's choice).
    pub world: Option<WorldSection>,
    /// The grid the labels are computed on (the oracle's).
    pub oracle: OracleConfig,
    /// Hidden layers (the laser's width, range and field of view are taken from the maps).
    pub hidden: Vec<usize>,
    /// Whether the network also sees the scan re-sampled about the goal's direction
    /// ([`CostToGoConfig::goal_aligned`]).
    pub goal_aligned: bool,
    /// The fit.
    pub fit: FitConfig,
    /// Hold this map's states out as the validation set instead of a random share (to measure
    /// how the network transfers to a map it has not seen; the network then never learns it).
    pub validation_map: Option<String>,
}

impl Default for CostToGoPlan {
    fn default() -> Self {
        CostToGoPlan {
            maps: navsim::builtin::PRE_MAPS.iter().map(|s| s.to_string()).collect(),
            goals_per_map: 400,
            states_per_goal: 50,
            seed: 2020,
            world: None,
            oracle: OracleConfig::default(),
            hidden: CostToGoConfig::default().hidden,
            goal_aligned: CostToGoConfig::default().goal_aligned,
            // 100 epochs: docs/PROTOCOL.md, "Issue 27" (30 left the fit far from converged).
            fit: FitConfig { epochs: 100, ..FitConfig::default() },
            validation_map: None,
        }
    }
}

/// The most labelled states one plan may ask for (each holds a scan).
pub const MAX_SAMPLES: usize = 10_000_000;

/// Draws the plan's labelled states, map by map: a goal uniform over the map's free space, then
/// robot poses uniform over the free space from which the oracle's grid reaches that goal, with a
/// uniform heading. Draws that the env refuses (too near a wall) or that cannot reach the goal
/// are redrawn, up to a bound that names the map when it is hit.
pub fn labelled_states(plan: &CostToGoPlan) -> Result<(Vec<Sample>, CostToGoConfig)> {
    let (per_map, config) = labelled_states_per_map(plan)?;
    Ok((per_map.into_iter().flatten().collect(), config))
}

/// [`labelled_states`], map by map (in `plan.maps` order).
pub fn labelled_states_per_map(plan: &CostToGoPlan) -> Result<(Vec<Vec<Sample>>, CostToGoConfig)> {
    let total = plan.maps.len().saturating_mul(plan.goals_per_map).saturating_mul(plan.states_per_goal);
    if total == 0 || total > MAX_SAMPLES {
        return Err(Error::Config {
            file: "cost-to-go plan".into(),
            message: format!("maps × goals_per_map × states_per_goal must be in 1..={MAX_SAMPLES}, got {total}"),
        });
    }
    let mut samples = Vec::with_capacity(plan.maps.len());
    let mut config: Option<CostToGoConfig> = None;
    for (m, name) in plan.maps.iter().enumerate() {
        let map = Arc::new(crate::config::load_map(name)?);
        let env_config = crate::config::env_config(&map, plan.world.as_ref());
        let this = CostToGoConfig {
            n_beams: env_config.laser.beams,
            range_max: env_config.laser.range_max,
            fov_deg: env_config.laser.fov_deg,
            goal_aligned: plan.goal_aligned,
            hidden: plan.hidden.clone(),
            ..CostToGoConfig::default()
        };
        match &config {
            Some(c) if *c != this => {
                return Err(Error::Config {
                    file: name.clone(),
                    message: format!("its laser ({} beams, {} m) differs from the first map's", this.n_beams, this.range_max),
                })
            }
            _ => config = Some(this),
        }
        let mut rng = ChaCha8Rng::seed_from_u64(plan.seed.wrapping_add(1_000_003 * m as u64));
        samples.push(map_states(&map, env_config, plan, &mut rng)?);
    }
    Ok((samples, config.expect("at least one map")))
}

fn map_states(map: &Arc<Map>, env_config: EnvConfig, plan: &CostToGoPlan, rng: &mut ChaCha8Rng) -> Result<Vec<Sample>> {
    let mut env = Env::new(map.clone(), env_config)?;
    let mut oracle = GeodesicOracle::new(plan.oracle);
    let (lo, hi) = map.bounds();
    let point = |rng: &mut ChaCha8Rng| navsim::Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
    let budget = 1000 * (plan.goals_per_map * plan.states_per_goal).max(1);
    let mut tries = 0usize;
    let mut out = Vec::with_capacity(plan.goals_per_map * plan.states_per_goal);
    for _ in 0..plan.goals_per_map {
        let goal = point(rng);
        let mut kept = 0;
        let mut misses = 0;
        while kept < plan.states_per_goal {
            tries += 1;
            if tries > budget {
                return Err(Error::Config {
                    file: map.origin().to_string(),
                    message: "too few free, connected poses to draw labelled states from".into(),
                });
            }
            let start = point(rng);
            let heading = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let labelled = env.reset_to(Pose::new(start.x, start.y, heading), goal).ok().and_then(|obs| {
                let episode = oracle.begin(&env).ok()?;
                Some(Sample {
                    scan: obs.scan,
                    goal_distance: obs.goal_distance,
                    goal_bearing: obs.goal_bearing,
                    geodesic: episode.start_distance(),
                })
            });
            match labelled {
                Some(sample) => {
                    out.push(sample);
                    kept += 1;
                }
                // A goal in a pocket the grid cannot leave: draw another goal.
                None if kept == 0 && misses > 200 => break,
                None => misses += 1,
            }
        }
    }
    Ok(out)
}

/// The learned cost-to-go of a run: the network, checked against the run's laser.
#[derive(Debug, Clone)]
pub struct CostToGoPotential {
    net: Arc<CostToGo>,
}

impl CostToGoPotential {
    /// Loads `checkpoint` and checks that it was trained for `env`'s laser.
    pub fn load(checkpoint: &std::path::Path, env: &EnvConfig) -> Result<Self> {
        let net = CostToGo::load(checkpoint)?;
        let c = net.config();
        if c.n_beams != env.laser.beams || c.range_max != env.laser.range_max || c.fov_deg != env.laser.fov_deg {
            return Err(Error::Config {
                file: costtogo::config_path(checkpoint).display().to_string(),
                message: format!(
                    "fields `n_beams`, `range_max`, `fov_deg` ({}, {} m, {}°) do not match the run's laser ({}, {} m, {}°)",
                    c.n_beams, c.range_max, c.fov_deg, env.laser.beams, env.laser.range_max, env.laser.fov_deg
                ),
            });
        }
        Ok(CostToGoPotential { net: Arc::new(net) })
    }

    /// The potential of the episode `env` has just been reset to (φ(s₀) = 0).
    pub fn begin(&self, env: &Env) -> Result<CostToGoEpisode> {
        self.begin_flat(&env.observation().to_flat())
    }

    /// The potential of an episode whose first flat navsim observation is `flat`.
    pub fn begin_flat(&self, flat: &[f32]) -> Result<CostToGoEpisode> {
        let mut episode = CostToGoEpisode { net: self.net.clone(), start_distance: f32::NAN };
        // As the oracle: a start within 5 cm of the goal would make φ explode; such tasks end at once.
        episode.start_distance = episode.distance_from_flat(flat)?.max(0.05);
        Ok(episode)
    }
}

/// One episode's learned potential: the network and d̂(s₀).
#[derive(Debug, Clone)]
pub struct CostToGoEpisode {
    net: Arc<CostToGo>,
    start_distance: f32,
}

impl CostToGoEpisode {
    /// d̂ of `env`'s current observation (m).
    pub fn distance(&self, env: &Env) -> Result<f32> {
        self.distance_from_flat(&env.observation().to_flat())
    }

    /// d̂ of a flat navsim observation `[scan…, goal distance, goal bearing, …]` (m).
    pub fn distance_from_flat(&self, flat: &[f32]) -> Result<f32> {
        let beams = self.net.config().n_beams;
        if flat.len() < beams + 2 {
            return Err(costtogo::Error::Shape { what: "flat observation", expected: beams + 2, got: flat.len() }.into());
        }
        Ok(self.net.distance(&flat[..beams], flat[beams], flat[beams + 1])?)
    }

    /// d̂(s₀) (m).
    pub fn start_distance(&self) -> f32 {
        self.start_distance
    }

    /// φ = 1 − d̂(s)/d̂(s₀).
    pub fn phi(&self, env: &Env) -> Result<f32> {
        Ok(1.0 - self.distance(env)? / self.start_distance)
    }

    /// φ of a flat navsim observation.
    pub fn phi_from_flat(&self, flat: &[f32]) -> Result<f32> {
        Ok(1.0 - self.distance_from_flat(flat)? / self.start_distance)
    }
}

/// What [`train_cost_to_go`] made.
#[derive(Debug, Clone, PartialEq)]
pub struct CostToGoSummary {
    /// The weights (the config beside them).
    pub checkpoint: std::path::PathBuf,
    /// Labelled states drawn.
    pub samples: usize,
    /// Their mean detour d_geo / d.
    pub mean_detour: f64,
    /// The share of states whose way is ≥ 10 % longer than the straight line.
    pub detoured_share: f64,
    /// The fit's last epoch.
    pub last_epoch: costtogo::EpochLog,
    /// Whether a matching checkpoint was already there (nothing was trained).
    pub reused: bool,
}

/// The checkpoint's name in a `mapless cost-to-go` output directory.
pub const CHECKPOINT: &str = "cost_to_go.safetensors";

/// Draws the plan's labelled states, fits the network and writes, each atomically, to `out`:
/// [`CHECKPOINT`] (its RON config beside it), `history.csv` (one row per epoch), and `plan.ron`.
/// A directory that already holds a checkpoint trained with the same plan is reused unless
/// `force`.
pub fn train_cost_to_go(plan: &CostToGoPlan, out: &std::path::Path, force: bool) -> Result<CostToGoSummary> {
    let io = |file: std::path::PathBuf| move |e| Error::Io { file, source: e };
    let checkpoint = out.join(CHECKPOINT);
    let plan_path = out.join("plan.ron");
    let plan_text = crate::output::to_ron(plan);
    let history_path = out.join("history.csv");
    if !force && checkpoint.exists() && std::fs::read_to_string(&plan_path).ok().as_deref() == Some(plan_text.as_str()) {
        // Loading checks the checkpoint is whole before it is reused.
        CostToGo::load(&checkpoint)?;
        let bad = |message: String| Error::Config { file: history_path.display().to_string(), message };
        let mut reader = csv::Reader::from_path(&history_path).map_err(|e| bad(e.to_string()))?;
        let last_epoch = reader
            .deserialize::<costtogo::EpochLog>()
            .last()
            .ok_or_else(|| bad("no epoch row to read".into()))?
            .map_err(|e| bad(e.to_string()))?;
        return Ok(CostToGoSummary { checkpoint, samples: 0, mean_detour: f64::NAN, detoured_share: f64::NAN, last_epoch, reused: true });
    }
    let (per_map, config) = labelled_states_per_map(plan)?;
    let (net, logs, samples) = match &plan.validation_map {
        None => {
            let samples: Vec<Sample> = per_map.into_iter().flatten().collect();
            let (net, logs) = costtogo::fit(&config, &plan.fit, &samples)?;
            (net, logs, samples)
        }
        Some(held_out) => {
            let k = plan.maps.iter().position(|m| m == held_out).ok_or_else(|| Error::Config {
                file: "cost-to-go plan".into(),
                message: format!("field `validation_map`: {held_out} is not one of `maps`"),
            })?;
            let (mut train, mut validation) = (Vec::new(), Vec::new());
            for (i, states) in per_map.into_iter().enumerate() {
                if i == k {
                    validation.extend(states)
                } else {
                    train.extend(states)
                }
            }
            let (net, logs) = costtogo::fit_split(&config, &plan.fit, &train, &validation)?;
            train.extend(validation);
            (net, logs, train)
        }
    };
    std::fs::create_dir_all(out).map_err(io(out.to_path_buf()))?;
    net.save(&checkpoint)?;
    let rows = logs
        .iter()
        .map(|l| vec![l.epoch.to_string(), l.train_loss.to_string(), l.validation_loss.to_string(), l.validation_r2.to_string()]);
    crate::output::write(
        &history_path,
        crate::output::csv_text(&["epoch", "train_loss", "validation_loss", "validation_r2"], rows).as_bytes(),
    )
    .map_err(io(history_path.clone()))?;
    crate::output::write(&plan_path, plan_text.as_bytes()).map_err(io(plan_path.clone()))?;
    let detours: Vec<f64> = samples.iter().map(|s| (s.geodesic / s.goal_distance.max(costtogo::MIN_DISTANCE)).max(1.0) as f64).collect();
    Ok(CostToGoSummary {
        checkpoint,
        samples: samples.len(),
        mean_detour: detours.iter().sum::<f64>() / detours.len() as f64,
        detoured_share: detours.iter().filter(|&&d| d >= 1.1).count() as f64 / detours.len() as f64,
        last_epoch: *logs.last().expect("at least one epoch"),
        reused: false,
    })
}

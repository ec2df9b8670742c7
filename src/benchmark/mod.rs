//! The generalisation benchmark (`mapless benchmark gen-v1`, docs/BENCHMARK.md): procedurally
//! generated maps (the `mapgen` crate) in a fixed train/test split at several difficulty levels,
//! ER, ER+MNR and ER+CAML trained on the training split with a new map every episode, and every
//! method scored with two scripted baselines (the A* + DWA expert, the greedy goal-seeking
//! controller) on test maps it has never seen.
//!
//! * [`BenchmarkDef`] — the RON definition (`assets/benchmarks/gen_v1.ron` is `gen-v1`);
//! * [`maps`] — the split's maps, generated once and cached with an index;
//! * [`score`] — one episode per controller and test item, with SPL;
//! * [`summary`] — rates and SPL with crossed-bootstrap CIs per level, the pre-registered
//!   comparisons, tables and figures.

pub mod maps;
pub mod score;
pub mod summary;

use std::path::{Path, PathBuf};
use std::time::Instant;

use navsim::world::WorldSection;
use serde::{Deserialize, Serialize};
use shaping::RewardKind;

use crate::config::{load_map, DataConfig, ExperimentConfig, TrainConfig};
use crate::error::{io_err, Error, Result};
use crate::run::cache::{ensure_mn_data, ensure_pretrained, PretrainPlan};
use crate::run::{run_experiment, RunSummary};
use crate::train::CostToGoPlan;

/// The built-in benchmarks: name and RON text.
pub const BUILTIN: [(&str, &str); 2] =
    [("gen-v1", include_str!("../../assets/benchmarks/gen_v1.ron")), ("gen-v1-s", include_str!("../../assets/benchmarks/gen_v1_s.ron"))];

/// Most maps a split may ask for (levels × seeds).
pub const MAX_SPLIT_MAPS: u64 = 100_000;

/// One difficulty level: a name and the generator's knobs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Level {
    /// Directory-safe name, e.g. `easy`.
    pub name: String,
    /// What the generator is given.
    pub knobs: mapgen::Knobs,
}

/// How the test items are scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreConfig {
    /// Reset seed of a generated test map's episode: `seed + map seed`; the paper maps' episodes
    /// use `seed + k`. Every controller gets the same reset of an item.
    pub seed: u64,
    /// Episodes on each of the paper's maps (their start-pose noise differs per episode).
    pub paper_map_episodes: usize,
    /// Envs stepped in lockstep when a policy is scored.
    pub batch: usize,
    /// Bootstrap resamples of each CI.
    pub resamples: usize,
}

impl Default for ScoreConfig {
    fn default() -> Self {
        ScoreConfig { seed: 7_000_000, paper_map_episodes: 20, batch: 64, resamples: 5_000 }
    }
}

/// A pre-registered comparison: `better` succeeds more often than `worse` on the generated test
/// maps (one-sided Mann–Whitney over the training seeds' success rates, Holm over the benchmark's
/// comparisons, and a crossed-bootstrap CI of the difference).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannedComparison {
    /// Its id in the benchmark's pre-registration (e.g. `G1`).
    pub id: String,
    /// The method claimed better.
    pub better: RewardKind,
    /// The method it is compared with.
    pub worse: RewardKind,
}

/// gen-v1's comparisons (docs/BENCHMARK.md): G1 ER+MNR > ER, G2 ER+MNR > ER+CAML.
fn default_comparisons() -> Vec<PlannedComparison> {
    vec![
        PlannedComparison { id: "G1".into(), better: RewardKind::ErMnr, worse: RewardKind::Er },
        PlannedComparison { id: "G2".into(), better: RewardKind::ErMnr, worse: RewardKind::ErCaml },
    ]
}

/// The recovery ratio R = (S_p − S_base) / (S_ceiling − S_base) of each potential p, where S is a
/// training seed's success rate on the generated test maps, with a percentile bootstrap CI over
/// the seeds of each method resampled on their own (as protocol v3's R).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecoveryPlan {
    /// The unshaped method (ER).
    pub base: RewardKind,
    /// The ceiling (the privileged oracle).
    pub ceiling: RewardKind,
    /// The potentials whose R is reported.
    pub potentials: Vec<RewardKind>,
}

/// A benchmark: the split, the methods and their training, the scoring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchmarkDef {
    /// Name, e.g. `gen-v1`.
    pub name: String,
    /// The `mapgen` version the maps are generated with ([`mapgen::GENERATOR_VERSION`]).
    pub generator_version: u32,
    /// Difficulty levels; each split has every level.
    pub levels: Vec<Level>,
    /// Training map seeds, `start..end`.
    pub train_seeds: (u64, u64),
    /// Test map seeds, `start..end` (disjoint from the training seeds).
    pub test_seeds: (u64, u64),
    /// Built-in or file maps scored as extra test maps (level `paper`).
    #[serde(default)]
    pub paper_maps: Vec<String>,
    /// The world of training and scoring (the maps' own when absent).
    #[serde(default)]
    pub world: Option<WorldSection>,
    /// Reward methods trained.
    pub methods: Vec<RewardKind>,
    /// Training seeds of each method.
    pub seeds: Vec<u64>,
    /// Runs at once.
    #[serde(default = "default_jobs")]
    pub jobs: usize,
    /// Training settings (`train_maps` and `world` are filled in from the split and `world`).
    #[serde(default)]
    pub train: TrainConfig,
    /// Scoring settings.
    #[serde(default)]
    pub score: ScoreConfig,
    /// The pre-registered comparisons (gen-v1's G1 and G2 when absent).
    #[serde(default = "default_comparisons")]
    pub comparisons: Vec<PlannedComparison>,
    /// The recovery ratios to report, if any.
    #[serde(default)]
    pub recovery: Option<RecoveryPlan>,
}

fn default_jobs() -> usize {
    2
}

impl BenchmarkDef {
    /// A built-in benchmark by name, or a RON file.
    pub fn load(name_or_path: &str) -> Result<BenchmarkDef> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return BenchmarkDef::from_ron_str(text, &format!("builtin benchmark {name}"));
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            return Err(Error::Config {
                file: name_or_path.into(),
                message: format!("no such benchmark file, and not a built-in benchmark ({})", names.join(", ")),
            });
        }
        let text = std::fs::read_to_string(path).map_err(io_err(path))?;
        BenchmarkDef::from_ron_str(&text, &path.display().to_string())
    }

    /// Parses and validates RON; `origin` names the source in errors.
    pub fn from_ron_str(text: &str, origin: &str) -> Result<BenchmarkDef> {
        let def: BenchmarkDef = crate::config::parse_ron(text, origin)?;
        def.validate(origin)?;
        Ok(def)
    }

    /// Checks what serde cannot; errors name the field.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let bad = |message: String| Err(Error::Config { file: origin.into(), message });
        if self.generator_version != mapgen::GENERATOR_VERSION {
            return bad(format!(
                "field `generator_version` is {}, this build generates version {}: its maps would differ",
                self.generator_version,
                mapgen::GENERATOR_VERSION
            ));
        }
        if self.levels.is_empty() {
            return bad("field `levels` must list at least one level".into());
        }
        for (i, level) in self.levels.iter().enumerate() {
            let safe = !level.name.is_empty() && level.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !safe || level.name == score::PAPER_LEVEL {
                return bad(format!(
                    "field `levels[{i}].name` must be a non-empty [A-Za-z0-9_-] name other than `paper`, got {:?}",
                    level.name
                ));
            }
            if self.levels[..i].iter().any(|l| l.name == level.name) {
                return bad(format!("field `levels[{i}].name`: {:?} appears twice", level.name));
            }
            if let Err(e) = level.knobs.validate() {
                return bad(format!("field `levels[{i}].knobs`: {e}"));
            }
        }
        for (field, (start, end)) in [("train_seeds", self.train_seeds), ("test_seeds", self.test_seeds)] {
            if end <= start || (end - start).saturating_mul(self.levels.len() as u64) > MAX_SPLIT_MAPS {
                return bad(format!(
                    "field `{field}` ({start}, {end}) must be a non-empty range of at most {MAX_SPLIT_MAPS} maps over all levels"
                ));
            }
        }
        let (train, test) = (self.train_seeds, self.test_seeds);
        if train.0 < test.1 && test.0 < train.1 {
            return bad(format!("fields `train_seeds` {train:?} and `test_seeds` {test:?} overlap: the test maps must be unseen"));
        }
        for (i, m) in self.paper_maps.iter().enumerate() {
            if let Err(e) = load_map(m) {
                return bad(format!("field `paper_maps[{i}]`: {e}"));
            }
        }
        if self.methods.is_empty() || self.seeds.is_empty() {
            return bad("fields `methods` and `seeds` must each list at least one entry".into());
        }
        if let Some(m) = self.methods.iter().find(|m| **m == RewardKind::Mnr) {
            return bad(format!("field `methods`: {m} has no arrival reward and is not a benchmark method"));
        }
        for (i, c) in self.comparisons.iter().enumerate() {
            let safe = !c.id.is_empty() && c.id.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-');
            if !safe || self.comparisons[..i].iter().any(|o| o.id == c.id) {
                return bad(format!("field `comparisons[{i}].id` must be a unique non-empty [A-Za-z0-9_-] name, got {:?}", c.id));
            }
            if c.better == c.worse {
                return bad(format!("field `comparisons[{i}]` compares {} with itself", c.better));
            }
            // gen-v1's default comparisons name methods a smaller benchmark may leave out: those are skipped.
        }
        if let Some(r) = &self.recovery {
            let named = [("base", &r.base), ("ceiling", &r.ceiling)].into_iter().chain(r.potentials.iter().map(|p| ("potentials", p)));
            for (field, m) in named {
                if !self.methods.contains(m) {
                    return bad(format!("field `recovery.{field}`: {m} is not one of `methods`"));
                }
            }
            if r.base == r.ceiling || r.potentials.is_empty() || r.potentials.iter().any(|p| *p == r.base || *p == r.ceiling) {
                return bad("field `recovery` needs distinct `base` and `ceiling` and at least one other method in `potentials`".into());
            }
        }
        if self.jobs == 0 || self.jobs > crate::config::MAX_JOBS {
            return bad(format!("field `jobs` must be in 1..={}, got {}", crate::config::MAX_JOBS, self.jobs));
        }
        if !self.train.train_maps.is_empty() {
            return bad("field `train.train_maps` is filled in from the training split; leave it out".into());
        }
        let s = &self.score;
        for (field, value, max) in [
            ("score.paper_map_episodes", s.paper_map_episodes, 10_000),
            ("score.batch", s.batch, 4096),
            ("score.resamples", s.resamples, 1_000_000),
        ] {
            if value == 0 || value > max {
                return bad(format!("field `{field}` must be in 1..={max}, got {value}"));
            }
        }
        self.train.validate().or_else(bad)
    }

    /// The seconds-long version the tests run: 2 training and 3 test maps per level, one seed,
    /// 16 iterations, one paper map with 2 episodes.
    pub fn smoke(mut self) -> BenchmarkDef {
        self.train_seeds = (self.train_seeds.0, self.train_seeds.0 + 2);
        self.test_seeds = (self.test_seeds.0, self.test_seeds.0 + 3);
        self.paper_maps.truncate(1);
        self.seeds.truncate(1);
        self.train.max_iterations = 16;
        self.train.episodes_per_update = 4;
        self.train.eval.episodes = 4;
        self.train.caml.expert_positives = 2;
        self.score.paper_map_episodes = 2;
        self.score.resamples = 200;
        // A step-budgeted learner gets one update's worth of steps.
        if let Some(steps) = &mut self.train.max_env_steps {
            *steps = (*steps).min(2048);
        }
        self.train.policy_marks.clear();
        self
    }

    /// The label of the training pool (the runs' `maps` entry).
    pub fn train_label(&self) -> String {
        format!("{}_train", self.name.replace(['-', '.'], "_"))
    }
}

/// Where and how a benchmark runs.
#[derive(Debug, Clone)]
pub struct BenchmarkOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Tiny pre-trained networks in `out/pretrain` (with [`BenchmarkDef::smoke`]).
    pub smoke: bool,
}

/// What a benchmark run produced.
pub struct BenchmarkOutcome {
    /// The training runs' summaries.
    pub runs: Vec<RunSummary>,
    /// Every scored episode.
    pub scores: Vec<score::ScoreRow>,
    /// The report (`report.md`).
    pub report: String,
    /// Wall time of each stage (s): maps, pre-training, training, scoring, report.
    pub stage_seconds: [f64; 5],
}

/// Runs the benchmark end to end into `options.out`: maps, pre-training (cached), training,
/// scoring, report. Finished training runs are skipped, so a killed benchmark continues.
pub fn run_benchmark(def: &BenchmarkDef, options: &BenchmarkOptions) -> Result<BenchmarkOutcome> {
    let out = &options.out;
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    crate::output::write(out.join("benchmark.ron"), crate::output::to_ron(def).as_bytes()).map_err(io_err(out.join("benchmark.ron")))?;
    let mut clock = Instant::now();
    let mut lap = || {
        let s = clock.elapsed().as_secs_f64();
        clock = Instant::now();
        s
    };

    // 1. The split's maps (cached in out/maps).
    let split = maps::materialise(def, &out.join("maps"), def.jobs)?;
    tracing::info!(train = split.train.len(), test = split.test.len(), "benchmark maps ready");
    let maps_s = lap();

    // 2. The Pre-data set and the pre-trained MN and CAML (shared with the paper's examples).
    let needs_potential = def.methods.iter().any(|m| m.needs_network());
    let data_prefix = PathBuf::from("data/pre_dataset");
    let mut train = def.train.clone();
    if needs_potential {
        let data = ensure_mn_data(&data_prefix)?;
        let (plan, dir) = if options.smoke {
            (PretrainPlan { mn_iterations: 20, caml_iterations: 10, ..Default::default() }, out.join("pretrain"))
        } else {
            (PretrainPlan::default(), PathBuf::from("results/pretrain"))
        };
        let pre = ensure_pretrained(&dir, &data, plan)?;
        train.mn.checkpoint = pre.mn;
        train.caml.checkpoint = pre.caml;
    }
    // Issue 27's learned cost-to-go, trained on the Pre-MAPs only (`mapless cost-to-go`'s defaults).
    if def.methods.contains(&RewardKind::ErCostToGo) {
        let (plan, dir) = if options.smoke {
            let fit = costtogo::FitConfig { epochs: 3, batch_size: 16, ..costtogo::FitConfig::default() };
            let plan = CostToGoPlan {
                maps: vec!["pre_map_1".into()],
                goals_per_map: 4,
                states_per_goal: 15,
                hidden: vec![16],
                fit,
                ..CostToGoPlan::default()
            };
            (plan, out.join("cost_to_go"))
        } else {
            (CostToGoPlan::default(), PathBuf::from("results/cost_to_go"))
        };
        train.cost_to_go.checkpoint = crate::train::cost_to_go::train_cost_to_go(&plan, &dir, false)?.checkpoint;
    }
    let pretrain_s = lap();

    // 3. Every method on the training split, a new map per episode.
    if def.world.is_some() {
        train.world = def.world.clone();
    }
    train.train_maps = split.train.iter().map(|m| m.path.display().to_string()).collect();
    let experiment = ExperimentConfig {
        name: def.train_label(),
        maps: vec![def.train_label()],
        methods: def.methods.clone(),
        seeds: def.seeds.clone(),
        output: Some(out.join("runs")),
        jobs: def.jobs,
        data: DataConfig { pre_dataset: data_prefix },
        train,
    };
    experiment.validate(&out.join("runs").display().to_string())?;
    let runs = run_experiment(&experiment)?;
    let train_s = lap();

    // 4. Every method and both baselines on the test items.
    let items = score::test_items(def, &split)?;
    let scores = score::score_all(def, &items, &runs)?;
    let scores_path = out.join("scores.csv");
    crate::output::write(&scores_path, score::scores_csv(&scores).as_bytes()).map_err(io_err(&scores_path))?;
    let score_s = lap();

    // 5. Tables, comparisons and figures.
    let report = summary::write_report(def, &split, &items, &scores, &runs, out)?;
    let report_s = lap();
    Ok(BenchmarkOutcome { runs, scores, report, stage_seconds: [maps_s, pretrain_s, train_s, score_s, report_s] })
}

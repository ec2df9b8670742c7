//! The generalisation benchmark: its definition is checked field by field, gen-v1's levels are
//! mapgen's presets, and the `--smoke` benchmark runs end to end, writes every table and figure,
//! and scores the same on a second run (cached maps and runs, same seeds).

use mapless::benchmark::score::{ItemOutcome, EXPERT, GREEDY, PAPER_LEVEL};
use mapless::benchmark::{run_benchmark, BenchmarkDef, BenchmarkOptions};

#[test]
fn gen_v1_levels_are_the_generator_presets() {
    let def = BenchmarkDef::load("gen-v1").unwrap();
    let names: Vec<&str> = def.levels.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["easy", "medium", "hard"]);
    for (level, difficulty) in def.levels.iter().zip(mapgen::Difficulty::ALL) {
        assert_eq!(level.name, difficulty.name());
        assert_eq!(level.knobs, difficulty.knobs(), "gen_v1.ron's {} knobs drifted from mapgen's preset", level.name);
    }
    assert_eq!((def.train_seeds, def.test_seeds), ((0, 100), (10_000, 10_200)), "the issue's split");
}

#[test]
fn bad_definitions_are_errors_naming_the_field() {
    let good = include_str!("../assets/benchmarks/gen_v1.ron");
    for (from, to, field) in [
        ("test_seeds: (10000, 10200)", "test_seeds: (50, 150)", "overlap"),
        ("generator_version: 1", "generator_version: 99", "generator_version"),
        ("methods: [Er, ErMnr, ErCaml]", "methods: [Er, Mnr]", "methods"),
        ("train_seeds: (0, 100)", "train_seeds: (0, 100000000)", "train_seeds"),
        ("narrowest_gap: 1.2", "narrowest_gap: -1.0", "levels[0].knobs"),
        ("(name: \"medium\"", "(name: \"easy\"", "levels[1].name"),
        ("\"gt_map_2_v2\"", "\"no_such_map\"", "paper_maps[3]"),
        ("resamples: 5000", "resamples: 0", "score.resamples"),
        ("max_iterations: 4000", "max_iterations: 0", "train.max_iterations"),
        ("jobs: 2", "jobs: 2, colour: 3", "colour"),
    ] {
        assert!(good.contains(from), "{from}");
        let text = good.replacen(from, to, 1);
        let err = BenchmarkDef::from_ron_str(&text, "bad.ron").unwrap_err().to_string();
        assert!(err.contains("bad.ron") && err.contains(field), "{to}: {err}");
    }
    let err = BenchmarkDef::load("no-such-benchmark").unwrap_err().to_string();
    assert!(err.contains("no-such-benchmark") && err.contains("gen-v1"), "{err}");
}

#[test]
fn smoke_benchmark_runs_end_to_end_and_reruns_identically() {
    let def = BenchmarkDef::load("gen-v1").unwrap().smoke();
    def.validate("smoke").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = BenchmarkOptions { out: dir.path().to_path_buf(), smoke: true };
    let first = run_benchmark(&def, &options).unwrap();

    // 3 methods × 1 seed, trained on 2 maps × 3 levels.
    assert_eq!(first.runs.len(), 3);
    for run in &first.runs {
        assert_eq!(run.iterations, 16);
        assert_eq!(run.eval.map, "6 maps", "a pool run is evaluated on its pool");
    }
    // Every controller scored every item: 3 test maps × 3 levels + 1 paper map × 2 episodes.
    let items = 3 * 3 + 2;
    assert_eq!(first.scores.len(), (3 + 2) * items);
    for controller in ["er", "er_mnr", "er_caml", EXPERT, GREEDY] {
        let rows: Vec<_> = first.scores.iter().filter(|r| r.controller == controller).collect();
        assert_eq!(rows.len(), items, "{controller}");
        assert_eq!(rows.iter().filter(|r| r.level == PAPER_LEVEL).count(), 2);
        for r in &rows {
            assert!(r.shortest_path > 0.0 && (0.0..=1.0).contains(&r.spl), "{r:?}");
            assert_eq!(r.spl > 0.0, r.outcome == ItemOutcome::Arrived, "SPL is positive exactly on success: {r:?}");
            assert!(r.steps <= 200);
        }
    }
    // The expert was accepted on every generated map; it should reach most of them again.
    let expert_generated: Vec<_> = first.scores.iter().filter(|r| r.controller == EXPERT && r.level != PAPER_LEVEL).collect();
    let arrived = expert_generated.iter().filter(|r| r.outcome == ItemOutcome::Arrived).count();
    assert!(
        arrived * 3 >= expert_generated.len() * 2,
        "the expert reached only {arrived} of {} generated test maps",
        expert_generated.len()
    );
    for f in ["report.md", "scores.csv", "maps/index.csv", "tables/cells.csv", "tables/comparisons.csv"] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    for f in ["by_level.png", "training.png", "test_map_easy.png", "test_map_medium.png", "test_map_hard.png"] {
        assert_eq!(&std::fs::read(dir.path().join("figures").join(f)).unwrap()[1..4], b"PNG", "{f}");
    }
    for level in ["easy", "medium", "hard", "paper"] {
        assert!(first.report.contains(&format!("| {level} | A* + DWA expert |")), "{level} row missing:\n{}", first.report);
    }
    assert!(first.report.contains("| G1 | ER+MNR > ER |") && first.report.contains("| G2 | ER+MNR > ER+CAML |"), "{}", first.report);

    // Second run: the maps and runs are reused, the scores are the same.
    let second = run_benchmark(&def, &options).unwrap();
    assert_eq!(first.scores, second.scores);
    assert_eq!(first.report, second.report);
}

#[test]
fn gen_v1_s_has_gen_v1_s_split_and_checks_its_comparisons_and_recovery() {
    let s = BenchmarkDef::load("gen-v1-s").unwrap();
    let v1 = BenchmarkDef::load("gen-v1").unwrap();
    assert_eq!((&s.levels, s.train_seeds, s.test_seeds, &s.paper_maps), (&v1.levels, v1.train_seeds, v1.test_seeds, &v1.paper_maps));
    assert_eq!(s.score, v1.score, "scored as gen-v1 is");
    let ids: Vec<&str> = s.comparisons.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids, ["GS1", "GS2", "GS3"]);
    assert_eq!(v1.comparisons.iter().map(|c| c.id.as_str()).collect::<Vec<_>>(), ["G1", "G2"], "gen-v1's default");
    let good = include_str!("../assets/benchmarks/gen_v1_s.ron");
    for (from, to, field) in [
        ("potentials: [ErCostToGo, ErMnr]", "potentials: [ErCostToGo, ErCaml]", "recovery.potentials"),
        ("potentials: [ErCostToGo, ErMnr]", "potentials: [Er]", "recovery"),
        ("(id: \"GS2\"", "(id: \"GS1\"", "comparisons[1].id"),
        ("(id: \"GS3\", better: ErCostToGo, worse: ErMnr)", "(id: \"GS3\", better: ErMnr, worse: ErMnr)", "comparisons[2]"),
    ] {
        assert!(good.contains(from), "{from}");
        let err = BenchmarkDef::from_ron_str(&good.replacen(from, to, 1), "bad.ron").unwrap_err().to_string();
        assert!(err.contains("bad.ron") && err.contains(field), "{to}: {err}");
    }
}

#[test]
fn a_step_budgeted_smoke_benchmark_decides_its_comparisons_and_reports_the_recovery_ratio() {
    let def = BenchmarkDef::load("gen-v1-s").unwrap().smoke();
    def.validate("smoke").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = run_benchmark(&def, &BenchmarkOptions { out: dir.path().to_path_buf(), smoke: true }).unwrap();
    // 4 methods × 1 seed, each one update of 8 × 256 env steps.
    assert_eq!(out.runs.len(), 4);
    for run in &out.runs {
        assert!((2048..2048 + 8 * 200).contains(&run.env_steps), "{} env steps", run.env_steps);
    }
    for id in ["| GS1 | ER+Oracle > ER |", "| GS2 | ER+CostToGo > ER |", "| GS3 | ER+CostToGo > ER+MNR |", "## Recovery ratio"] {
        assert!(out.report.contains(id), "{id} missing:\n{}", out.report);
    }
    let seeds = std::fs::read_to_string(dir.path().join("tables/seed_success.csv")).unwrap();
    assert_eq!(seeds.lines().count(), 1 + 4, "{seeds}");
    assert!(seeds.starts_with("method,train_seed,items,success\n") && seeds.contains("\ner_oracle,0,9,"), "{seeds}");
    let recovery = std::fs::read_to_string(dir.path().join("tables/recovery.csv")).unwrap();
    assert_eq!(recovery.lines().count(), 1 + 2, "{recovery}");
}

//! The `mapless` command line end to end on a small budget: collect → pretrain → train → report →
//! eval → replay, every `--help` carries an example, and bad input is one clear error line with a
//! non-zero exit code.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn mapless(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mapless"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = mapless(args);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "mapless {args:?} failed:\n{text}{}", String::from_utf8_lossy(&out.stderr));
    text
}

fn fails(args: &[&str]) -> String {
    let out = mapless(args);
    assert!(!out.status.success(), "mapless {args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(err.starts_with("error: "), "{err}");
    err
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mapless-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn every_subcommand_documents_an_example() {
    for sub in [
        vec!["maps", "list"],
        vec!["maps", "validate"],
        vec!["maps", "render"],
        vec!["maps", "generate"],
        vec!["maps", "check"],
        vec!["benchmark"],
        vec!["collect"],
        vec!["pretrain"],
        vec!["train"],
        vec!["runs"],
        vec!["eval"],
        vec!["replay"],
        vec!["report"],
    ] {
        let mut args = sub.clone();
        args.push("--help");
        let help = ok(&args);
        assert!(help.contains("Example: mapless "), "{sub:?} --help has no example:\n{help}");
    }
}

#[test]
fn collect_pretrain_train_report_eval_replay() {
    let d = tmp("pipeline");
    let (pre, pt, out) = (d.join("pre"), d.join("pretrain"), d.join("out"));
    let text = ok(&["collect", "--out", s(&pre), "--maps", "pre_map_1,pre_map_5", "--positives", "30", "--negatives", "30", "--seed", "5"]);
    assert!(text.contains("120 trajectories (60 positive, 60 negative), seed 5"), "{text}");
    let text = ok(&["pretrain", "--data", s(&pre), "--out", s(&pt), "--mn-iterations", "3", "--caml-iterations", "2"]);
    assert!(pt.join("mn.safetensors").exists() && pt.join("caml.safetensors").exists(), "{text}");
    let same = ["pretrain", "--data", s(&pre), "--out", s(&pt), "--mn-iterations", "3", "--caml-iterations", "2"];
    assert!(ok(&same).contains("reused"), "the same plan reuses the cache");
    // Another plan is trained again, never served from a cache made for a different one.
    let other = ok(&["pretrain", "--data", s(&pre), "--out", s(&pt), "--mn-iterations", "4", "--caml-iterations", "2"]);
    assert!(!other.contains("reused"), "{other}");

    let config = d.join("exp.ron");
    std::fs::write(
        &config,
        format!(
            r#"(name: "cli", maps: ["t_map_1"], methods: [Er, ErMnr], seeds: [0], jobs: 1, output: "{}", data: (pre_dataset: "{}"),
                train: (max_iterations: 6, stop_when_solved: false, ppo: (hidden: [16, 16], epochs: 1),
                        mn: (checkpoint: "{}", scorer: (queries_per_class: 2, max_queries_per_epoch: 4)), eval: (episodes: 2)))"#,
            s(&out),
            s(&pre),
            s(&pt.join("mn.safetensors"))
        ),
    )
    .unwrap();
    // Two shards on "two machines", then one report over both.
    ok(&["train", "--config", s(&config), "--shard", "0/2"]);
    let partial = ok(&["report", "--config", s(&config)]);
    assert!(partial.contains("1 of 2 runs not finished"), "{partial}");
    // A scheduler's listing: run k is shard k/N, and it says which are finished.
    let listing = ok(&["runs", "--config", s(&config)]);
    let rows: Vec<Vec<&str>> = listing.lines().map(|l| l.split('\t').collect()).collect();
    assert_eq!(rows[0], ["index", "map", "method", "seed", "dir", "finished"], "{listing}");
    let er_dir = out.join("t_map_1/er/seed_0");
    assert_eq!(rows[1], ["0", "t_map_1", "er", "0", s(&er_dir), "1"], "{listing}");
    assert_eq!(&rows[2][..4], ["1", "t_map_1", "er_mnr", "0"], "{listing}");
    assert_eq!((rows[2][5], rows.len()), ("0", 3), "{listing}");
    ok(&["train", "--config", s(&config), "--shard", "1/2"]);
    let report = ok(&["report", "--config", s(&config)]);
    assert!(report.contains("ER+MNR") && !report.contains("not finished"), "{report}");
    // The protocol's statistics come with the report: CIs and the Kaplan–Meier figure.
    assert!(report.contains("max success, IQM [95 % CI]"), "{report}");
    assert_eq!(&std::fs::read(out.join("report_time_to_solve.png")).unwrap()[1..4], b"PNG");
    // An ablation's comparison: the experiment against itself is no difference at all.
    let against = ok(&["report", "--config", s(&config), "--against", s(&config)]);
    assert!(against.contains("| 1.0000 | 0.50 |"), "{against}");
    assert_eq!(&std::fs::read(out.join("report_ablation.png")).unwrap()[1..4], b"PNG");

    let run = out.join("t_map_1/er_mnr/seed_0");
    let text = ok(&["eval", "--run", s(&run), "--map", "t_map_2", "--episodes", "3"]);
    assert!(text.contains("over 3 episodes") && text.contains("the map's own world"), "{text}");
    let text = ok(&["eval", "--run", s(&run), "--map", "t_map_2", "--episodes", "3", "--world", "gazebo"]);
    assert!(text.contains("gazebo world"), "{text}");
    // The expert on the same resets, written to a file as well.
    let expert = d.join("expert.ron");
    let text = ok(&["eval", "--expert", "--map", "t_map_2", "--episodes", "3", "--world", "gazebo", "--out", s(&expert)]);
    assert!(text.contains("the A* + DWA expert") && text.contains("SPL") && text.contains("gazebo world"), "{text}");
    assert!(std::fs::read_to_string(&expert).unwrap().contains("spl: Some("));
    assert!(fails(&["eval", "--map", "t_map_2"]).contains("--run"), "neither a run nor --expert");
    // A run trained in the gazebo world is evaluated in it by default.
    let gazebo_run = d.join("gazebo_run");
    std::fs::create_dir_all(gazebo_run.join("policy")).unwrap();
    for f in std::fs::read_dir(run.join("policy")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, gazebo_run.join("policy").join(f.file_name().unwrap())).unwrap();
    }
    let config_ron = std::fs::read_to_string(run.join("config.ron")).unwrap();
    assert!(config_ron.contains("world: None"), "{config_ron}");
    std::fs::write(gazebo_run.join("config.ron"), config_ron.replace("world: None", "world: Some((preset: Gazebo))")).unwrap();
    let text = ok(&["eval", "--run", s(&gazebo_run), "--map", "t_map_2", "--episodes", "3"]);
    assert!(text.contains("gazebo world"), "{text}");
    // What runs is what is written: PPO's discount is train.gamma, in both saved configs.
    for saved in [out.join("experiment.ron"), run.join("config.ron")] {
        let text = std::fs::read_to_string(&saved).unwrap();
        assert!(text.contains("gamma: 0.96") && !text.contains("gamma: 0.99"), "{}: {text}", saved.display());
    }
    let gif = d.join("ep.gif");
    let text = ok(&["replay", "--run", s(&run), "--seed", "3", "--out", s(&gif)]);
    assert!(text.contains("t_map_1, seed 3") && !text.contains("closest to a mover"), "{text}");
    assert_eq!(&std::fs::read(&gif).unwrap()[..6], b"GIF89a");
    // On a map with a mover, how the episode met it (to find one where the policy waits).
    let text = ok(&["replay", "--run", s(&run), "--map", "dynamic_map_v2", "--seed", "3", "--out", s(&gif)]);
    assert!(text.contains("closest to a mover: ") && text.contains("(centres) at step "), "{text}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn maps_check_prints_the_design_figures() {
    let text = ok(&["maps", "check", "t_map_2", "--against", "t_map_1", "--episodes", "2"]);
    for needle in ["greedy fails", "expert succeeds", "free area", "against t_map_1: path deviation"] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
    assert!(fails(&["maps", "check", "t_map_1", "--episodes", "0"]).contains("check.episodes"));
}

#[test]
fn bad_input_is_one_clear_error_line() {
    let d = tmp("bad");
    std::fs::create_dir_all(&d).unwrap();
    let bad_map = d.join("bad.ron");
    std::fs::write(&bad_map, "(name: \"x\", boundary: [(0, 0)], task: Fixed(start: (x: 1, y: 1), goal: (x: 2, y: 2)))").unwrap();
    assert!(fails(&["maps", "validate", s(&bad_map)]).contains("bad.ron"));
    // A goal behind a wall that leaves 0.15 m (less than the 0.3 m robot) loads, but does not validate.
    let sealed = d.join("sealed.ron");
    std::fs::write(
        &sealed,
        r#"(name: "sealed", boundary: [(0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0)],
            obstacles: [Wall(from: (3.0, 0.0), to: (3.0, 3.85), thickness: 0.1)],
            task: Fixed(start: (x: 1.0, y: 2.0), goal: (x: 5.0, y: 2.0)))"#,
    )
    .unwrap();
    let err = fails(&["maps", "validate", s(&sealed)]);
    assert!(err.contains("sealed.ron") && err.contains("task.goal"), "{err}");
    // Absurd sizes are one error line naming the field, not an allocation abort (exit 134).
    let huge = d.join("huge.ron");
    std::fs::write(
        &huge,
        r#"(name: "huge", maps: ["t_map_1"], methods: [Er], seeds: [0], train: (ppo: (hidden: [100000000, 100000000])))"#,
    )
    .unwrap();
    let err = fails(&["train", "--config", s(&huge)]);
    assert!(err.contains("huge.ron") && err.contains("hidden"), "{err}");
    assert!(fails(&["collect", "--maps", "nope", "--out", s(&d.join("p"))]).contains("nope"));
    assert!(fails(&["pretrain", "--data", s(&d.join("missing")), "--out", s(&d)]).contains("missing.ron"));
    let err = fails(&["train", "--config", s(&bad_map)]);
    assert!(err.contains("bad.ron") && err.lines().count() <= 2, "{err}");
    assert!(fails(&["runs", "--config", s(&bad_map)]).contains("bad.ron"));
    assert!(fails(&["train", "--config", "assets/experiments/examples/t_map_1.ron", "--shard", "3/2"]).contains("3/2"));
    assert!(fails(&["replay", "--run", s(&d), "--map", "t_map_1"]).contains("agent.ron"));
    assert!(fails(&["eval", "--run", s(&d), "--map", "t_map_1"]).contains("agent.ron"));
}

#[test]
fn map_server_maps_validate_render_and_train() {
    let d = tmp("map_server");
    let text = ok(&["maps", "validate", "assets/map_server/office.yaml", "assets/map_server/office_png.yaml"]);
    assert_eq!(text.lines().filter(|l| l.contains(": ok (")).count(), 2, "{text}");
    ok(&["maps", "render", "assets/map_server/office.yaml", "--out", s(&d)]);
    assert_eq!(&std::fs::read(d.join("office.png")).unwrap()[1..4], b"PNG");
    // A map_server map in an experiment: the expert-free ER method trains on it.
    let config = d.join("office.ron");
    std::fs::write(
        &config,
        format!(
            r#"(name: "office", maps: ["assets/map_server/office.yaml"], methods: [Er], seeds: [0], jobs: 1, output: "{}",
                train: (max_iterations: 4, stop_when_solved: false, ppo: (hidden: [16], epochs: 1), eval: (episodes: 1)))"#,
            s(&d.join("out"))
        ),
    )
    .unwrap();
    ok(&["train", "--config", s(&config)]);
    assert!(d.join("out/office/er/seed_0/summary.ron").exists());
    // No task file beside the YAML: named in the error.
    std::fs::copy("assets/map_server/office.yaml", d.join("lab.yaml")).unwrap();
    std::fs::copy("assets/map_server/office.pgm", d.join("lab.pgm")).unwrap();
    std::fs::write(d.join("lab.yaml"), std::fs::read_to_string(d.join("lab.yaml")).unwrap().replace("office.pgm", "lab.pgm")).unwrap();
    assert!(fails(&["maps", "validate", s(&d.join("lab.yaml"))]).contains("lab.task.ron"));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn maps_generate_writes_a_valid_map_byte_identically_and_rejects_bad_knobs() {
    let d = tmp("generate");
    let (a, b) = (d.join("a.ron"), d.join("b.ron"));
    let said = ok(&["maps", "generate", "--seed", "5", "--difficulty", "hard", "--out", s(&a)]);
    assert!(said.contains("gen_hard_5") && said.contains("attempts"), "{said}");
    ok(&["maps", "generate", "--seed", "5", "--difficulty", "hard", "--out", s(&b)]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "same seed and knobs, same bytes");
    ok(&["maps", "validate", s(&a)]);
    let err = fails(&["maps", "generate", "--seed", "5", "--narrowest-gap", "NaN", "--out", s(&a)]);
    assert!(err.contains("narrowest_gap"), "{err}");
    let err = fails(&["maps", "generate", "--seed", "5", "--difficulty", "extreme", "--out", s(&a)]);
    assert!(err.contains("extreme") && err.contains("easy"), "{err}");
    let err = fails(&["benchmark", "no-such-benchmark"]);
    assert!(err.contains("no-such-benchmark") && err.contains("gen-v1"), "{err}");
}

/// An experiment with an env-step budget: `report` counts time to solve in env steps, and a
/// second `train` with another budget is refused, naming the finished run's config.ron, instead
/// of reporting the old runs as if they were the new ones.
#[test]
fn an_env_step_budget_reaches_the_report_and_a_changed_budget_is_refused() {
    let d = tmp("env_step_budget");
    let config = d.join("budget.ron");
    let write = |budget: &str| {
        std::fs::write(
            &config,
            format!(
                r#"(name: "budget", maps: ["t_map_1"], methods: [Er], seeds: [0, 1], jobs: 1, output: "{}",
                    train: (max_iterations: 300, {budget} stop_when_solved: false, ppo: (hidden: [16], epochs: 1), eval: (episodes: 1)))"#,
                s(&d.join("out"))
            ),
        )
        .unwrap()
    };
    write("max_env_steps: Some(300),");
    ok(&["train", "--config", s(&config)]);
    let report = ok(&["report", "--config", s(&config)]);
    assert!(report.contains("env steps, solved runs only") && !report.contains("iterations, solved runs only"), "{report}");
    write("");
    let e = fails(&["train", "--config", s(&config)]);
    assert!(e.contains("config.ron") && e.contains("other settings"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

//! The experiment examples run end to end in `--smoke` mode (1 seed, 40 iterations): every table
//! and figure they promise is written.

use std::path::PathBuf;
use std::process::Command;

/// `cargo test` builds the examples next to the test binaries: target/<profile>/examples/.
fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    let path = profile_dir.join("examples").join(name);
    assert!(path.exists(), "{} not built (cargo test builds examples)", path.display());
    path
}

fn run(name: &str, out: &std::path::Path) -> String {
    run_with(name, out, &[])
}

fn run_with(name: &str, out: &std::path::Path, extra: &[&str]) -> String {
    let output = Command::new(example(name))
        .args(["--smoke", "--out"])
        .arg(out)
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&output.stdout).to_string() + &String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{name} --smoke failed:\n{text}");
    text
}

#[test]
fn static_maps_smoke_writes_every_table_and_figure() {
    let out = std::env::temp_dir().join(format!("mapless-static-smoke-{}", std::process::id()));
    let text = run("static_maps", &out);
    for f in [
        "tables/table2.md",
        "tables/table2.csv",
        "tables/runs.csv",
        "tables/table3.md",
        "tables/fig13.md",
        "tables/wall_time.txt",
        "tables/claims.csv",
        "tables/verdicts.md",
    ] {
        assert!(out.join(f).exists(), "{f} missing\n{text}");
    }
    for f in [
        "fig10_success_rate.png",
        "fig11_path_t_map_1_v2.png",
        "fig11_path_t_map_2_v2.png",
        "fig9_phi_before_after.png",
        "fig13_transfer_gt_map_2.png",
    ] {
        assert_eq!(&std::fs::read(out.join("figures").join(f)).unwrap()[1..4], b"PNG", "{f}");
    }
    let table2 = std::fs::read_to_string(out.join("tables/table2.csv")).unwrap();
    assert_eq!(table2.lines().count(), 1 + 8, "4 methods × 2 maps:\n{table2}");
    // Every run of the sweep is finished and resumable.
    let runs = std::fs::read_to_string(out.join("tables/runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 8);
    // A second run skips the finished runs and gives the same table.
    run("static_maps", &out);
    assert_eq!(std::fs::read_to_string(out.join("tables/table2.csv")).unwrap(), table2);
    // Fig. 9's "after" curves restore the runs' final potentials: their states are saved.
    for method in ["er_mnr", "er_caml"] {
        let state = out.join(format!("runs/t_map_1_v2/{method}/seed_0/potential_state/state.ron"));
        assert!(state.exists(), "{} missing", state.display());
    }
    // Every run is evaluated with sampled actions as well as with the policy mean.
    let verdicts = std::fs::read_to_string(out.join("tables/verdicts.md")).unwrap();
    for id in ["C1a", "C1b", "C2a", "C2b", "C3", "C4a", "C4b", "C5"] {
        assert!(verdicts.contains(&format!("| {id} |")), "{id} missing:\n{verdicts}");
    }
    assert!(verdicts.contains("C6a, C6b, C7 not run here"), "{verdicts}");
    let runs_header = std::fs::read_to_string(out.join("tables/runs.csv")).unwrap();
    assert!(runs_header.lines().next().unwrap().contains("eval_stochastic_success_rate"), "{runs_header}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn dynamic_map_smoke_writes_table4_and_fig15() {
    let out = std::env::temp_dir().join(format!("mapless-dynamic-smoke-{}", std::process::id()));
    let text = run("dynamic_map", &out);
    let table4 = std::fs::read_to_string(out.join("tables/table4.csv")).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(table4.lines().count(), 1 + 5, "3 trained rows + 2 transfer rows:\n{table4}");
    assert!(out.join("figures").read_dir().unwrap().any(|e| e.unwrap().file_name().to_string_lossy().starts_with("fig15_")));
    // C6 and C7 are measured, and the per-seed transfer evaluations behind C7 are kept.
    let claims = std::fs::read_to_string(out.join("tables/claims.csv")).unwrap();
    for id in ["C6a", "C6b", "C7"] {
        assert!(claims.lines().any(|l| l.starts_with(id)), "{id} missing:\n{claims}");
    }
    let transfer = std::fs::read_to_string(out.join("tables/table4_transfer_runs.csv")).unwrap();
    assert_eq!(transfer.lines().count(), 1 + 2, "ER+MNR and ER+CAML, 1 seed each:\n{transfer}");
    // ER+CAML's expert positives are recorded on a static map (the paper's), not on the dynamic map.
    // The defaults are the protocol's: the v2 maps in the gazebo world.
    let config = std::fs::read_to_string(out.join("runs/dynamic_map_v2/er_caml/seed_0/config.ron")).unwrap();
    assert!(config.contains("demonstrations_map: Some(\"t_map_1_v2\")"), "{config}");
    assert!(config.contains("preset: Gazebo"), "{config}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// `--maps v1 --world ideal` is the original set-up of docs/RESULTS.md: the runs record it.
#[test]
fn dynamic_map_smoke_runs_the_original_setup() {
    let out = std::env::temp_dir().join(format!("mapless-dynamic-v1-{}", std::process::id()));
    let text = run_with("dynamic_map", &out, &["--maps", "v1", "--world", "ideal"]);
    assert!(out.join("tables/table4.csv").exists(), "{text}");
    let config = std::fs::read_to_string(out.join("runs/dynamic_map/er/seed_0/config.ron")).unwrap();
    assert!(config.contains("preset: Ideal"), "{config}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn potential_quality_smoke_scores_every_potential() {
    let out = std::env::temp_dir().join(format!("mapless-quality-smoke-{}", std::process::id()));
    let text = run("potential_quality", &out);
    let csv = std::fs::read_to_string(out.join("quality.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "the MN, CAML and the oracle on T-MAP 1 v2:\n{csv}\n{text}");
    for row in &rows {
        let auc: f64 = row[3].parse().unwrap();
        assert!(auc.is_nan() || (0.0..=1.0).contains(&auc), "{row:?}");
        let (p10, p90): (f64, f64) = (row[7].parse().unwrap(), row[8].parse().unwrap());
        assert!(p10 <= p90, "{row:?}");
    }
    // The oracle's φ is 1 − d_geo/d_geo(s₀) per probe, so it follows −d_geo almost exactly:
    // a wrong pose, goal or field would break this.
    let oracle = rows.iter().find(|r| r[1].contains("oracle")).unwrap();
    let rho: f64 = oracle[4].parse().unwrap();
    assert!(rho > 0.95, "oracle ρ = {rho}\n{csv}");
    assert_eq!(&std::fs::read(out.join("phi_along.png")).unwrap()[1..4], b"PNG");
    assert!(std::fs::read_to_string(out.join("quality.md")).unwrap().contains("| t_map_1_v2 | oracle (privileged) |"));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn shaping_ceiling_smoke_trains_the_primary_arms_and_decides_every_claim() {
    let out = std::env::temp_dir().join(format!("mapless-ceiling-smoke-{}", std::process::id()));
    let text = run("shaping_ceiling", &out);
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let rows: Vec<Vec<&str>> = runs.lines().skip(1).map(|l| l.split(',').collect()).collect();
    // Six primary arms × 2 seeds on T-MAP 1 v2; S is the mean of the two marks.
    assert_eq!(rows.len(), 12, "{runs}\n{text}");
    for row in &rows {
        let (s, a, b): (f64, f64, f64) = (row[3].parse().unwrap(), row[5].parse().unwrap(), row[6].parse().unwrap());
        assert!((s - (a + b) / 2.0).abs() < 1e-4, "{row:?}");
        assert_eq!(row[row.len() - 1].len(), 64, "a policy sha256: {row:?}");
    }
    let verdicts = std::fs::read_to_string(out.join("verdicts.md")).unwrap();
    assert!(verdicts.starts_with("**A reduced run"), "{verdicts}");
    for id in ["V1a", "V2a", "V3a", "V6a", "V4a", "V5a", "V1b"] {
        assert!(verdicts.contains(&format!("| {id} |")), "{id} missing:\n{verdicts}");
    }
    // The random-MN arm is not in the smoke: V4a has one empty arm, so p = 1.
    let v4a = verdicts.lines().find(|l| l.starts_with("| V4a |")).unwrap();
    assert!(v4a.contains("| 2 + 0 |") && v4a.contains("| 1.000 | 1.000 | **not supported**"), "{v4a}");
    let arms = std::fs::read_to_string(out.join("arms.md")).unwrap();
    assert!(arms.contains("| t_map_1_v2 | E: fine-tuned MN | 2 |"), "{arms}");
    let provenance = std::fs::read_to_string(out.join("provenance.md")).unwrap();
    assert_eq!(provenance.matches("sha256 `").count(), 5 + 4, "five configs, the data set's two files, two MNs:\n{provenance}");
    assert_eq!(&std::fs::read(out.join("curves.png")).unwrap()[1..4], b"PNG");
    // A second call trains nothing: every run is finished, and the analysis is the same; with
    // `--ledger` it writes the ledger.
    let ledger = out.join("ledger.csv");
    let ledger_arg = ledger.to_str().unwrap();
    let again = run_with("shaping_ceiling", &out, &["--analyse", "--ledger", ledger_arg]);
    assert!(again.contains("S: ER (protocol_v3_s_er_oracle): 2 runs finished (2 here, 0 from the ledger), 0 to go"), "{again}");
    assert_eq!(std::fs::read_to_string(out.join("runs.csv")).unwrap(), runs);
    assert_eq!(std::fs::read_to_string(&ledger).unwrap(), runs);
    // A run whose directory is gone (another session's machine) still counts from the ledger, and
    // is not trained again.
    std::fs::remove_dir_all(out.join("protocol_v3_s_er_oracle/t_map_1_v2/er/seed_1001")).unwrap();
    let resumed = run_with("shaping_ceiling", &out, &["--ledger", ledger_arg]);
    assert!(resumed.contains("S: ER (protocol_v3_s_er_oracle): 2 runs finished (1 here, 1 from the ledger), 0 to go"), "{resumed}");
    assert!(resumed.contains("protocol_v3_s_er_oracle.ron: 0 runs in"), "{resumed}");
    assert!(!out.join("protocol_v3_s_er_oracle/t_map_1_v2/er/seed_1001").exists());
    assert_eq!(std::fs::read_to_string(out.join("runs.csv")).unwrap(), runs);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn mover_observation_smoke_tabulates_end_states_beside_the_expert_and_keeps_its_ledgers() {
    let out = std::env::temp_dir().join(format!("mapless-mover-smoke-{}", std::process::id()));
    let text = run_with("mover_observation", &out, &["--claims"]);
    let md = std::fs::read_to_string(out.join("arms.md")).unwrap();
    assert!(md.starts_with("**A smoke run"), "{md}");
    // The paper's observation first, then the mover slot; the expert on the same 10 resets.
    let paper = md.find("| dyn_paper | 1 |").unwrap_or_else(|| panic!("{md}\n{text}"));
    let movers = md.find("| dyn_movers_1 | 1 |").unwrap_or_else(|| panic!("{md}"));
    assert!(paper < movers && md.contains("| the A* + DWA expert (same 10 resets) |"), "{md}");
    assert!(md.contains("| M3 | dynamic_map_v2 | movers_1 > paper | 1 / 1 |") && md.contains("**not supported**"), "{md}");
    let ends = std::fs::read_to_string(out.join("ends.csv")).unwrap();
    assert!(ends.starts_with("arm,map,seed,success,mover_collision,wall_collision,timeout,spl,policy_sha256\n"), "{ends}");
    assert_eq!(ends.lines().count(), 3, "{ends}");
    // With the ledgers, a second call trains nothing and writes the same rows; a run whose
    // directory is gone counts from them.
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let ledger = out.join("ledger").join("runs.csv");
    std::fs::create_dir_all(ledger.parent().unwrap()).unwrap();
    let ledger_arg = ledger.to_str().unwrap();
    run_with("mover_observation", &out, &["--analyse", "--ledger", ledger_arg]);
    assert_eq!(std::fs::read_to_string(&ledger).unwrap(), runs);
    assert_eq!(std::fs::read_to_string(ledger.with_file_name("ends.csv")).unwrap(), ends);
    std::fs::remove_dir_all(out.join("mover_v1_dyn_movers_1/dynamic_map_v2/er/seed_5000")).unwrap();
    let resumed = run_with("mover_observation", &out, &["--ledger", ledger_arg]);
    assert!(resumed.contains("dyn_movers_1 (mover_v1_dyn_movers_1): 0 runs in"), "{resumed}");
    assert_eq!(std::fs::read_to_string(out.join("ends.csv")).unwrap(), ends);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn shaping_weight_smoke_tabulates_success_per_weight_and_keeps_its_ledger() {
    let out = std::env::temp_dir().join(format!("mapless-weight-smoke-{}", std::process::id()));
    let text = run("shaping_weight", &out);
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    // ER, the oracle at w 0.25 / 1 / 4 and the frozen MN at w 1, one seed each on T-MAP 2 v2.
    let arms: Vec<&str> = runs.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(arms, ["ER", "oracle w 0.25", "oracle w 1", "oracle w 4", "frozen MN w 1"], "{runs}\n{text}");
    let md = std::fs::read_to_string(out.join("arms.md")).unwrap();
    assert!(md.starts_with("**A reduced run"), "{md}");
    for row in
        ["| ER | – | 1 |", "| oracle | w 0.25 | 1 |", "| oracle | w 4 | 1 |", "| frozen MN | w 1 | 1 |", "best w |", "- t_map_2_v2: "]
    {
        assert!(md.contains(row), "{row} missing:\n{md}");
    }
    assert_eq!(&std::fs::read(out.join("curves_t_map_2_v2.png")).unwrap()[1..4], b"PNG");
    // With a ledger, a second call trains nothing and writes the same rows; a run whose directory
    // is gone counts from the ledger.
    let ledger = out.join("ledger.csv");
    let ledger_arg = ledger.to_str().unwrap();
    run_with("shaping_weight", &out, &["--analyse", "--ledger", ledger_arg]);
    assert_eq!(std::fs::read_to_string(&ledger).unwrap(), runs);
    std::fs::remove_dir_all(out.join("pilot_v4_t2_oracle_w1/t_map_2_v2/er_oracle/seed_5000")).unwrap();
    let resumed = run_with("shaping_weight", &out, &["--ledger", ledger_arg]);
    assert!(resumed.contains("oracle w 1 (t_map_2_v2, pilot_v4_t2_oracle_w1): 0 runs in"), "{resumed}");
    assert_eq!(std::fs::read_to_string(out.join("runs.csv")).unwrap(), runs);
    std::fs::remove_dir_all(&out).unwrap();
}

//! How runs end: each run's end state, read from its training episodes (`iterations.csv`) by
//! [`classify_end_state`], and each arm's fraction of runs per state with a Wilson 95 % CI (the
//! ceiling issue's stuck runs: solved, crashes early, survives without arriving, other).

use std::path::Path;

use serde::Deserialize;
use shaping::RewardKind;

use crate::config::{map_label, ExperimentConfig};
use crate::error::{Error, Result};
use crate::metrics::{classify_end_state, EndState, EndStateRule};
use crate::run::collect_finished;

/// The states in the order the table lists them.
pub const END_STATES: [EndState; 4] = [EndState::Solved, EndState::CrashesEarly, EndState::SurvivesWithoutArriving, EndState::Other];

/// A state's column heading.
pub fn end_state_label(state: EndState) -> &'static str {
    match state {
        EndState::Solved => "solved",
        EndState::CrashesEarly => "crashes early",
        EndState::SurvivesWithoutArriving => "survives without arriving",
        EndState::Other => "other",
    }
}

/// The two columns of `iterations.csv` that the classifier reads.
#[derive(Deserialize)]
struct EpisodeRow {
    outcome: navsim::Outcome,
    steps: usize,
}

/// The end state of the run in `dir`, from its `iterations.csv` (`None` for a run without episodes).
pub fn run_end_state(dir: &Path, rule: &EndStateRule) -> Result<Option<EndState>> {
    let path = dir.join("iterations.csv");
    let bad = |e: csv::Error| Error::Config { file: path.display().to_string(), message: e.to_string() };
    let mut reader = csv::Reader::from_path(&path).map_err(bad)?;
    let episodes = reader
        .deserialize::<EpisodeRow>()
        .map(|row| row.map(|r| (r.outcome, r.steps)))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(bad)?;
    Ok(classify_end_state(&episodes, rule))
}

/// Markdown: one row per (map, method) with runs, and for each state "k / n (p %, CI lo–hi)".
/// `runs` holds each classified run as (map label, method, state); a map or method without
/// runs is left out.
pub fn end_state_table(runs: &[(String, RewardKind, EndState)], maps: &[String], methods: &[RewardKind]) -> Result<String> {
    let mut md = String::from("| map | method | runs |");
    for s in END_STATES {
        md.push_str(&format!(" {} |", end_state_label(s)));
    }
    md.push_str(&format!("\n|---|---|---|{}\n", "---|".repeat(END_STATES.len())));
    for map in maps {
        for &method in methods {
            let arm: Vec<EndState> = runs.iter().filter(|(m, k, _)| m == map && *k == method).map(|r| r.2).collect();
            if arm.is_empty() {
                continue;
            }
            md.push_str(&format!("| {map} | {} | {} |", method.label(), arm.len()));
            for s in END_STATES {
                let k = arm.iter().filter(|&&x| x == s).count();
                let ci = rlstats::wilson_interval(k, arm.len(), 0.95)
                    .map_err(|e| Error::Config { file: "end states".into(), message: e.to_string() })?;
                md.push_str(&format!(" {k} / {} ({:.0} %, {:.0}–{:.0}) |", arm.len(), 100.0 * ci.point, 100.0 * ci.lo, 100.0 * ci.hi));
            }
            md.push('\n');
        }
    }
    Ok(md)
}

/// The end-state table of an experiment's finished runs, under [`EndStateRule::default`], with
/// the rule and the CI method stated below it.
pub fn experiment_end_states(config: &ExperimentConfig) -> Result<String> {
    let rule = EndStateRule::default();
    let (done, _) = collect_finished(config)?;
    let mut runs = Vec::new();
    for summary in &done {
        if let Some(state) = run_end_state(&summary.spec.dir, &rule)? {
            runs.push((map_label(&summary.spec.map).to_string(), summary.spec.method, state));
        }
    }
    let maps: Vec<String> = config.maps.iter().map(|m| map_label(m).to_string()).collect();
    let mut md = end_state_table(&runs, &maps, &config.methods)?;
    md.push_str(&format!(
        "\nEach run's last {} training episodes: solved if ≥ {:.0} % arrive; else survives without arriving if most time out; \
         else crashes early if most collide with a median collision before step {}; else other. \
         Fractions with Wilson 95 % CIs.\n",
        rule.window,
        100.0 * rule.solved,
        rule.early_steps
    ));
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_iterations(dir: &Path, rows: &[(&str, usize)]) {
        let mut text = String::from("iteration,outcome,steps,return\n");
        for (i, (outcome, steps)) in rows.iter().enumerate() {
            text.push_str(&format!("{},{outcome},{steps},0.0\n", i + 1));
        }
        std::fs::write(dir.join("iterations.csv"), text).unwrap();
    }

    #[test]
    fn a_run_is_classified_from_its_iterations_csv() {
        let dir = tempfile::tempdir().unwrap();
        let rule = EndStateRule::default();
        // 300 early crashes, then 100 hovering episodes: the last window times out.
        let rows: Vec<(&str, usize)> = [vec![("Collided", 12); 300], vec![("TimedOut", 200); 100]].concat();
        write_iterations(dir.path(), &rows);
        assert_eq!(run_end_state(dir.path(), &rule).unwrap(), Some(EndState::SurvivesWithoutArriving));
        write_iterations(dir.path(), &[("Arrived", 20); 50]);
        assert_eq!(run_end_state(dir.path(), &rule).unwrap(), Some(EndState::Solved));
        write_iterations(dir.path(), &[]);
        assert_eq!(run_end_state(dir.path(), &rule).unwrap(), None);
    }

    #[test]
    fn a_bad_iterations_csv_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("iterations.csv"), "iteration,outcome,steps\n1,Exploded,3\n").unwrap();
        let err = run_end_state(dir.path(), &EndStateRule::default()).unwrap_err().to_string();
        assert!(err.contains("iterations.csv") && err.contains("Exploded"), "{err}");
        let missing = run_end_state(&dir.path().join("nope"), &EndStateRule::default()).unwrap_err().to_string();
        assert!(missing.contains("nope"), "{missing}");
    }

    #[test]
    fn the_table_counts_each_arm_with_wilson_intervals() {
        let er = RewardKind::Er;
        let mut runs = vec![("t_map_1_v2".to_string(), er, EndState::Solved); 6];
        runs.push(("t_map_1_v2".to_string(), er, EndState::SurvivesWithoutArriving));
        runs.push(("t_map_1_v2".to_string(), er, EndState::CrashesEarly));
        let md = end_state_table(&runs, &["t_map_1_v2".into(), "t_map_2_v2".into()], &[er, RewardKind::ErMnr]).unwrap();
        let rows: Vec<&str> = md.lines().collect();
        assert_eq!(rows.len(), 3, "{md}"); // header, separator, one arm: arms without runs are left out
                                           // 6 of 8: Wilson [0.4093, 0.9285]; 0 of 8: [0, 0.3244].
        assert!(rows[2].contains("| 6 / 8 (75 %, 41–93) |"), "{md}");
        assert!(rows[2].contains("| 0 / 8 (0 %, 0–32) |"), "{md}");
        assert!(rows[2].contains("| 1 / 8 (") && rows[2].contains(", 2–47) |"), "{md}");
    }
}

//! The paper's training metrics (§6.1.2), computed from the sequence of episode outcomes.
//!
//! * **Success rate**: the fraction of successes over the last 25 iterations, recorded every 10
//!   iterations starting at iteration 30 (30, 40, 50, …).
//! * **Maximum success rate**: the largest recorded success rate of a run.
//! * **Training iterations**: the iteration at which a run first records its maximum success rate
//!   (within the budget, 1500 in the paper); a run stops once it records 100 %.
//!
//! An *iteration* is one episode, as in the paper's Algorithm 2. When several episodes feed one
//! PPO update (parallel envs), each episode still counts as one iteration here, so curves stay
//! comparable with the paper's.

use serde::{Deserialize, Serialize};

/// Width of the success-rate window (iterations).
pub const WINDOW: usize = 25;
/// First iteration at which the success rate is recorded.
pub const FIRST_RECORD: usize = 30;
/// Recording period (iterations).
pub const RECORD_EVERY: usize = 10;

/// One recorded point of the success-rate curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuccessPoint {
    /// Iteration (1-based episode count) at which it was recorded.
    pub iteration: usize,
    /// Success rate over iterations `iteration − 24 ..= iteration`, in [0, 1].
    pub success_rate: f64,
}

/// Tracks episode outcomes and the recorded success-rate curve of one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SuccessTracker {
    outcomes: Vec<bool>,
    curve: Vec<SuccessPoint>,
}

impl SuccessTracker {
    /// An empty tracker.
    pub fn new() -> SuccessTracker {
        SuccessTracker::default()
    }

    /// Records the outcome of the next iteration; returns the curve point if this iteration is a
    /// recording one (30, 40, …).
    pub fn push(&mut self, success: bool) -> Option<SuccessPoint> {
        self.outcomes.push(success);
        let n = self.outcomes.len();
        if n >= FIRST_RECORD && (n - FIRST_RECORD).is_multiple_of(RECORD_EVERY) {
            let wins = self.outcomes[n - WINDOW..].iter().filter(|&&s| s).count();
            let point = SuccessPoint { iteration: n, success_rate: wins as f64 / WINDOW as f64 };
            self.curve.push(point);
            Some(point)
        } else {
            None
        }
    }

    /// Replaces the recorded curve (e.g. with one read back from a run summary); outcomes are
    /// left as they are.
    pub fn set_curve(&mut self, points: Vec<(usize, f64)>) {
        self.curve = points.into_iter().map(|(iteration, success_rate)| SuccessPoint { iteration, success_rate }).collect();
    }

    /// Iterations so far.
    pub fn iterations(&self) -> usize {
        self.outcomes.len()
    }

    /// Per-iteration outcomes so far.
    pub fn outcomes(&self) -> &[bool] {
        &self.outcomes
    }

    /// The recorded curve.
    pub fn curve(&self) -> &[SuccessPoint] {
        &self.curve
    }

    /// The run's maximum recorded success rate (0 before the first record).
    pub fn max_success_rate(&self) -> f64 {
        self.curve.iter().map(|p| p.success_rate).fold(0.0, f64::max)
    }

    /// The iteration at which the maximum was first recorded (`None` before the first record,
    /// or when the maximum is 0: the paper prints "/" for runs that never succeed).
    pub fn training_iterations(&self) -> Option<usize> {
        let best = self.max_success_rate();
        if best <= 0.0 {
            return None;
        }
        self.curve.iter().find(|p| p.success_rate == best).map(|p| p.iteration)
    }

    /// Whether the run has recorded a 100 % success rate (the paper stops training then).
    pub fn solved(&self) -> bool {
        self.curve.last().is_some_and(|p| p.success_rate >= 1.0)
    }
}

/// Table-2 style summary of several runs (seeds) of one method on one map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunsSummary {
    /// Number of runs.
    pub runs: usize,
    /// Mean of the runs' maximum success rates.
    pub mean_max_success_rate: f64,
    /// Mean training iterations over the runs that succeeded at least once (`None` if none did).
    pub mean_training_iterations: Option<f64>,
    /// How many runs reached 100 %.
    pub solved_runs: usize,
}

impl RunsSummary {
    /// Summarises finished runs.
    pub fn of(runs: &[SuccessTracker]) -> RunsSummary {
        let n = runs.len().max(1) as f64;
        let iters: Vec<f64> = runs.iter().filter_map(|r| r.training_iterations()).map(|i| i as f64).collect();
        RunsSummary {
            runs: runs.len(),
            mean_max_success_rate: runs.iter().map(|r| r.max_success_rate()).sum::<f64>() / n,
            mean_training_iterations: (!iters.is_empty()).then(|| iters.iter().sum::<f64>() / iters.len() as f64),
            solved_runs: runs.iter().filter(|r| r.solved()).count(),
        }
    }
}

/// How a run ended, read from its last episodes (the stuck-run classes of the ceiling issue).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EndState {
    /// At least [`EndStateRule::solved`] of the window's episodes arrive.
    Solved,
    /// Most of the window's episodes collide, and the median collision comes within
    /// [`EndStateRule::early_steps`] steps: the policy dashes into an obstacle.
    CrashesEarly,
    /// Most of the window's episodes time out: the policy survives without arriving (hovers).
    SurvivesWithoutArriving,
    /// None of the above (mixed outcomes, or late collisions).
    Other,
}

/// The thresholds of [`classify_end_state`], fixed before any run was classified.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EndStateRule {
    /// Episodes at the end of the run that are read (the last 100 by default).
    pub window: usize,
    /// Arrival fraction that counts as solved (0.9).
    pub solved: f64,
    /// Median steps of the colliding episodes below which they are early (30, 15 s).
    pub early_steps: usize,
}

impl Default for EndStateRule {
    fn default() -> Self {
        EndStateRule { window: 100, solved: 0.9, early_steps: 30 }
    }
}

/// Classifies a run's end state from its episodes' outcomes and lengths, in iteration order
/// (`None` for a run without episodes). "Most" is more than half of the window.
pub fn classify_end_state(episodes: &[(navsim::Outcome, usize)], rule: &EndStateRule) -> Option<EndState> {
    use navsim::Outcome;
    let window = &episodes[episodes.len().saturating_sub(rule.window.max(1))..];
    if window.is_empty() {
        return None;
    }
    let n = window.len() as f64;
    let share = |o: Outcome| window.iter().filter(|(x, _)| *x == o).count() as f64 / n;
    if share(Outcome::Arrived) >= rule.solved {
        return Some(EndState::Solved);
    }
    if share(Outcome::TimedOut) > 0.5 {
        return Some(EndState::SurvivesWithoutArriving);
    }
    if share(Outcome::Collided) > 0.5 {
        let mut steps: Vec<usize> = window.iter().filter(|(o, _)| *o == Outcome::Collided).map(|(_, s)| *s).collect();
        steps.sort_unstable();
        if steps[(steps.len() - 1) / 2] < rule.early_steps {
            return Some(EndState::CrashesEarly);
        }
    }
    Some(EndState::Other)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_at_30_40_50_over_the_last_25() {
        let mut t = SuccessTracker::new();
        // Iterations 1..=20 fail, 21..=50 succeed.
        let mut points = Vec::new();
        for i in 1..=50 {
            if let Some(p) = t.push(i > 20) {
                points.push(p);
            }
        }
        assert_eq!(points.iter().map(|p| p.iteration).collect::<Vec<_>>(), vec![30, 40, 50]);
        // At 30 the window is 6..=30: 10 successes (21..=30) of 25.
        assert_eq!(points[0].success_rate, 10.0 / 25.0);
        assert_eq!(points[1].success_rate, 20.0 / 25.0);
        assert_eq!(points[2].success_rate, 1.0);
        assert!(t.solved());
        assert_eq!(t.max_success_rate(), 1.0);
        assert_eq!(t.training_iterations(), Some(50));
    }

    #[test]
    fn training_iterations_is_the_first_time_the_maximum_is_recorded() {
        let mut t = SuccessTracker::new();
        for i in 1..=80 {
            // Successes only in 31..=40: the window at 40 holds 10, later windows fewer.
            t.push((31..=40).contains(&i));
        }
        assert_eq!(t.max_success_rate(), 10.0 / 25.0);
        assert_eq!(t.training_iterations(), Some(40));
        assert!(!t.solved());
    }

    #[test]
    fn never_succeeding_has_no_training_iterations() {
        let mut t = SuccessTracker::new();
        (0..100).for_each(|_| {
            t.push(false);
        });
        assert_eq!(t.max_success_rate(), 0.0);
        assert_eq!(t.training_iterations(), None);
        let s = RunsSummary::of(&[t.clone(), t]);
        assert_eq!((s.mean_max_success_rate, s.mean_training_iterations, s.solved_runs), (0.0, None, 0));
    }

    #[test]
    fn summary_averages_runs() {
        let run = |successes_from: usize| {
            let mut t = SuccessTracker::new();
            (1..=60).for_each(|i| {
                t.push(i >= successes_from);
            });
            t
        };
        let s = RunsSummary::of(&[run(1), run(1000)]);
        assert_eq!(s.mean_max_success_rate, 0.5);
        assert_eq!(s.mean_training_iterations, Some(30.0));
        assert_eq!(s.solved_runs, 1);
    }

    #[test]
    fn end_states_of_synthetic_logs() {
        use navsim::Outcome::{Arrived, Collided, TimedOut};
        let rule = EndStateRule::default();
        let run = |head: Vec<(navsim::Outcome, usize)>, tail: Vec<(navsim::Outcome, usize)>| [head, tail].concat();
        // Only the last 100 episodes count: a run that solved early and then crashes crashes.
        let early_success = vec![(Arrived, 20); 500];
        assert_eq!(classify_end_state(&run(early_success.clone(), vec![(Collided, 12); 100]), &rule), Some(EndState::CrashesEarly));
        assert_eq!(
            classify_end_state(&run(vec![(Collided, 12); 300], [vec![(Arrived, 20); 90], vec![(Collided, 9); 10]].concat()), &rule),
            Some(EndState::Solved)
        );
        assert_eq!(
            classify_end_state(&run(vec![], [vec![(Arrived, 20); 89], vec![(Collided, 9); 11]].concat()), &rule),
            Some(EndState::Other)
        );
        // Hovering: 60 time-outs and 40 early crashes.
        let hover = [vec![(TimedOut, 200); 60], vec![(Collided, 14); 40]].concat();
        assert_eq!(classify_end_state(&hover, &rule), Some(EndState::SurvivesWithoutArriving));
        // Late crashes (median 120 steps) are not early.
        assert_eq!(classify_end_state(&[vec![(Collided, 120); 60], vec![(TimedOut, 200); 40]].concat(), &rule), Some(EndState::Other));
        // The median of the colliding episodes decides: 29 steps is early, 30 is not.
        assert_eq!(classify_end_state(&vec![(Collided, 29); 51], &rule), Some(EndState::CrashesEarly));
        assert_eq!(classify_end_state(&vec![(Collided, 30); 51], &rule), Some(EndState::Other));
        assert_eq!(classify_end_state(&[], &rule), None);
    }
}

//! Episode snapshots (Algorithm 2 with envs that run on): an episode begun before an update is
//! scored, to the last bit, by the network as it was when the episode began; one begun after, by the
//! updated network; for the MN and CAML, on the kernels and on candle, in both history modes.

use crate::common::*;
use mnreward::*;

const NB: usize = 24;

/// φ along `t` from the scorer's own (batched, one-env) online path, from a fresh reset.
fn live_phis(scorer: &mut dyn OnlinePotential, t: &Trajectory) -> Vec<u32> {
    scorer.reset_env(0).unwrap();
    (0..t.len).flat_map(|k| scorer.step(&t.scans[k * NB..(k + 1) * NB], &t.extras[2 * k..2 * k + 2]).unwrap()).map(f32::to_bits).collect()
}

/// φ along `t` from `episode`, fed through `scorer` (whose weights may have changed meanwhile).
fn episode_phis(scorer: &dyn OnlinePotential, episode: &mut EpisodePotential, t: &Trajectory, range: std::ops::Range<usize>) -> Vec<u32> {
    range.map(|k| scorer.step_episode(episode, &t.scans[k * NB..(k + 1) * NB], &t.extras[2 * k..2 * k + 2]).unwrap().to_bits()).collect()
}

/// Begins an episode, feeds half of `t`, updates the scorer on `learn`, feeds the rest; checks
/// that the whole episode matches the pre-update network, and that a new episode matches the
/// post-update one (and that the update changed φ, so that the test can fail).
fn check_snapshot(scorer: &mut dyn OnlinePotential, learn: &[Trajectory], t: &Trajectory) {
    let before = live_phis(scorer, t);
    let mut old = scorer.begin_episode().unwrap();
    assert_eq!(old.version(), scorer.version());
    let half = t.len / 2;
    let mut got = episode_phis(scorer, &mut old, t, 0..half);
    for l in learn {
        scorer.add_trajectory(l.clone()).unwrap();
    }
    scorer.update().unwrap();
    assert!(scorer.version() > old.version());
    got.extend(episode_phis(scorer, &mut old, t, half..t.len));
    assert_eq!(old.steps(), t.len);
    assert_eq!(got, before, "an episode begun before the update keeps its snapshot");
    let after = live_phis(scorer, t);
    assert_ne!(after, before, "the update must change φ for this test to mean anything");
    let mut new = scorer.begin_episode().unwrap();
    assert_eq!(new.version(), scorer.version());
    assert_eq!(episode_phis(scorer, &mut new, t, 0..t.len), after, "a new episode uses the updated network");
}

/// The MN scorer of these tests over one env (2 fine-tuning epochs, 2 queries per class).
fn mn_scorer(data: &Dataset, history: HistoryMode, candle_autograd: bool) -> MnScorer {
    let model = MatchingNetwork::seeded(&small_pretrain(history).model).unwrap();
    let cfg = ScorerConfig { epochs: 2, queries_per_class: 2, seed: 9, candle_autograd, ..ScorerConfig::default() };
    MnScorer::new(model, data.clone(), 1, cfg).unwrap()
}

/// The CAML scorer of these tests over one env (3 adaptation steps).
fn caml_scorer(data: &Dataset, history: HistoryMode, candle_autograd: bool) -> CamlScorer {
    let cfg = CamlTrainConfig {
        model: CamlConfig { encoder: small_encoder(history), seed: 4 },
        adapt_steps: 3,
        seed: 5,
        candle_autograd,
        ..CamlTrainConfig::default()
    };
    CamlScorer::new(Caml::seeded(&cfg.model).unwrap(), data.clone(), 1, cfg).unwrap()
}

#[test]
fn mn_episodes_keep_their_snapshot() {
    let data = small_data();
    let new_map = synthetic_dataset(1, 6, (8, 30), NB, 77).trajectories;
    let probe = new_map.iter().max_by_key(|t| t.len).unwrap();
    for history in [HistoryMode::Window, HistoryMode::Episode] {
        for candle_autograd in [false, true] {
            let mut scorer = mn_scorer(&data, history, candle_autograd);
            check_snapshot(&mut scorer, &new_map[..4], probe);
        }
    }
}

#[test]
fn caml_episodes_keep_their_snapshot() {
    let data = small_data();
    let new_map = synthetic_dataset(1, 6, (8, 30), NB, 78).trajectories;
    let probe = new_map.iter().max_by_key(|t| t.len).unwrap();
    for history in [HistoryMode::Window, HistoryMode::Episode] {
        for candle_autograd in [false, true] {
            let mut scorer = caml_scorer(&data, history, candle_autograd);
            check_snapshot(&mut scorer, &new_map[..4], probe);
        }
    }
}

#[test]
fn an_episode_state_of_the_wrong_width_is_an_error() {
    let data = small_data();
    let model = MatchingNetwork::seeded(&small_pretrain(HistoryMode::Window).model).unwrap();
    let scorer = MnScorer::new(model, data, 1, ScorerConfig::default()).unwrap();
    let mut episode = scorer.begin_episode().unwrap();
    let err = scorer.step_episode(&mut episode, &[1.0; NB - 1], &[1.0, 0.0]).unwrap_err().to_string();
    assert!(err.contains("episode state"), "{err}");
    let err = scorer.step_episode(&mut episode, &[f32::NAN; NB], &[1.0, 0.0]).unwrap_err().to_string();
    assert!(!err.is_empty());
}

/// Five episodes, three begun before an update and two after, each on its own trajectory (one
/// starting late), fed together through `step_episodes` and alone through `step_episode`: the
/// same bits, step for step.
fn check_batched(scorer: &mut dyn OnlinePotential, learn: &[Trajectory], probes: &[Trajectory]) {
    let mut together = vec![scorer.begin_episode().unwrap(), scorer.begin_episode().unwrap(), scorer.begin_episode().unwrap()];
    let mut alone = vec![scorer.begin_episode().unwrap(), scorer.begin_episode().unwrap(), scorer.begin_episode().unwrap()];
    for l in learn {
        scorer.add_trajectory(l.clone()).unwrap();
    }
    scorer.update().unwrap();
    for _ in 0..2 {
        together.push(scorer.begin_episode().unwrap());
        alone.push(scorer.begin_episode().unwrap());
    }
    let len = probes.iter().map(|t| t.len).min().unwrap();
    let mut fed = 0;
    for k in 0..len {
        // episode 4 begins at step 3: its window is left-padded while the others' are full
        let live: Vec<usize> = (0..together.len()).filter(|&j| j != 4 || k >= 3).collect();
        let state = |j: usize| {
            let t = &probes[j % probes.len()];
            (&t.scans[k * NB..(k + 1) * NB], &t.extras[2 * k..2 * k + 2])
        };
        let (scans, extras): (Vec<f32>, Vec<f32>) = live.iter().fold((vec![], vec![]), |(mut s, mut e), &j| {
            s.extend_from_slice(state(j).0);
            e.extend_from_slice(state(j).1);
            (s, e)
        });
        let mut batch: Vec<&mut EpisodePotential> =
            together.iter_mut().enumerate().filter(|(j, _)| live.contains(j)).map(|(_, e)| e).collect();
        let got: Vec<u32> = scorer.step_episodes(&mut batch, &scans, &extras).unwrap().into_iter().map(f32::to_bits).collect();
        let want: Vec<u32> = live.iter().map(|&j| scorer.step_episode(&mut alone[j], state(j).0, state(j).1).unwrap().to_bits()).collect();
        assert_eq!(got, want, "step {k}");
        fed += live.len();
    }
    assert!(fed > 10);
    assert_ne!(together[0].version(), together[3].version(), "two versions of the weights in one batch");
    let mut batch: Vec<&mut EpisodePotential> = together.iter_mut().collect();
    let err = scorer.step_episodes(&mut batch, &[0.0; NB], &[0.0; 2]).unwrap_err().to_string();
    assert!(err.contains("episode states"), "{err}");
}

#[test]
fn episodes_scored_together_match_episodes_scored_alone() {
    let data = small_data();
    let new_map = synthetic_dataset(1, 6, (12, 30), NB, 79).trajectories;
    for history in [HistoryMode::Window, HistoryMode::Episode] {
        for candle_autograd in [false, true] {
            let mut scorer = mn_scorer(&data, history, candle_autograd);
            check_batched(&mut scorer, &new_map[..4], &new_map[2..]);
            let mut scorer = caml_scorer(&data, history, candle_autograd);
            check_batched(&mut scorer, &new_map[..4], &new_map[2..]);
        }
    }
}

/// `score_fresh_episode` against the live path of the scorer's one env reset and stepped, bit for
/// bit, for every episode length up to past twice the window (so every register tile of the
/// batched recurrence is met); `None` where the scorer steps (candle, or episode mode); and a live
/// episode scored around it is not disturbed.
fn check_fresh_episodes(scorer: &mut dyn OnlinePotential, ts: &[Trajectory], batched: bool) {
    for t in ts {
        for len in 1..=t.len {
            let got = scorer.score_fresh_episode(&t.scans[..len * NB], &t.extras[..2 * len]).unwrap();
            if !batched {
                assert!(got.is_none(), "only the kernels in window mode score whole episodes");
                continue;
            }
            let got: Vec<u32> = got.unwrap().into_iter().map(f32::to_bits).collect();
            let prefix = Trajectory { len, ..t.clone() };
            assert_eq!(got, live_phis(scorer, &prefix), "an episode of {len} states");
        }
    }
    let (probe, other) = (&ts[0], &ts[ts.len() - 1]);
    let whole = live_phis(scorer, probe);
    scorer.reset_env(0).unwrap();
    let step = |s: &mut dyn OnlinePotential, k: usize| {
        s.step(&probe.scans[k * NB..(k + 1) * NB], &probe.extras[2 * k..2 * k + 2]).unwrap()[0].to_bits()
    };
    let half = probe.len / 2;
    let mut interrupted: Vec<u32> = (0..half).map(|k| step(scorer, k)).collect();
    scorer.score_fresh_episode(&other.scans, &other.extras).unwrap();
    interrupted.extend((half..probe.len).map(|k| step(scorer, k)));
    assert_eq!(interrupted, whole, "the live episode goes on as if nothing had been scored beside it");
    assert_eq!(scorer.score_fresh_episode(&[], &[]).unwrap().map(|v| v.len()), batched.then_some(0));
    if batched {
        let err = scorer.score_fresh_episode(&[0.5; NB + 1], &[1.0, 0.0]).unwrap_err().to_string();
        assert!(err.contains("episode states"), "{err}");
    }
}

#[test]
fn a_fresh_episode_is_scored_with_the_bits_of_stepping_it() {
    let data = small_data();
    let new_map = synthetic_dataset(1, 6, (8, 30), NB, 79).trajectories;
    let mut ts: Vec<Trajectory> = new_map.clone();
    ts.sort_by_key(|t| std::cmp::Reverse(t.len));
    assert!(ts[0].len > 2 * small_encoder(HistoryMode::Window).window + 4);
    for history in [HistoryMode::Window, HistoryMode::Episode] {
        for candle_autograd in [false, true] {
            let batched = history == HistoryMode::Window && !candle_autograd;
            let scorers: [Box<dyn OnlinePotential>; 2] =
                [Box::new(mn_scorer(&data, history, candle_autograd)), Box::new(caml_scorer(&data, history, candle_autograd))];
            for mut scorer in scorers {
                check_fresh_episodes(scorer.as_mut(), &ts[..2], batched);
                // and after fine-tuning (MN) or adaptation (CAML) has changed the weights
                for l in &new_map[..4] {
                    scorer.add_trajectory(l.clone()).unwrap();
                }
                scorer.update().unwrap();
                check_fresh_episodes(scorer.as_mut(), &ts[..2], batched);
            }
        }
    }
}

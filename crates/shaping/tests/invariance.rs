//! Policy invariance of potential-based shaping on random tabular MDPs (Ng, Harada & Russell 1999).
//!
//! Value iteration on each random MDP is run on the original rewards and on rewards shaped by the crate's
//! [`Shaper`] with a random potential (φ = 0 at terminal states, which the shaper enforces on terminal
//! transitions). The greedy policies must agree, and the shaped Q must equal Q − φ(s). The same harness must
//! find *changed* policies when the bonus is not potential-based, when the shaping γ differs from the learner's,
//! or when the shaping term is zeroed on terminal transitions — otherwise the test could not fail.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shaping::{PotentialUnits, RewardConfig, RewardFunction, RewardKind, Shaper, StepOutcome, Transition};

const MDP_COUNT: usize = 200;
/// An action counts as "clearly worse" than the best when its original Q is below the maximum by this much.
/// Large next to the f32 rounding of the shaping terms (≲ 1e-4 in Q), small next to typical action gaps.
const POLICY_MARGIN: f64 = 1e-3;

struct Mdp {
    states: usize,
    actions: usize,
    terminal: Vec<bool>,
    /// Sparse successors of each (state, action): (next state, probability, reward).
    successors: Vec<Vec<(usize, f64, f32)>>,
}

impl Mdp {
    fn random(rng: &mut ChaCha8Rng) -> Self {
        let live = rng.random_range(3..=7);
        let terminals = rng.random_range(1..=2);
        let states = live + terminals;
        let actions = rng.random_range(2..=4);
        let terminal = (0..states).map(|s| s >= live).collect();
        let successors = (0..states * actions)
            .map(|_| {
                let fan_out = rng.random_range(1..=3);
                let weights: Vec<f64> = (0..fan_out).map(|_| rng.random_range(0.05..1.0)).collect();
                let sum: f64 = weights.iter().sum();
                weights.into_iter().map(|w| (rng.random_range(0..states), w / sum, rng.random_range(-1.0..1.0))).collect()
            })
            .collect();
        Self { states, actions, terminal, successors }
    }

    fn successors(&self, state: usize, action: usize) -> &[(usize, f64, f32)] {
        &self.successors[state * self.actions + action]
    }

    /// Optimal Q by value iteration with discount `gamma`, rewards given by `reward(s, a, s′, r)`.
    /// Terminal states are absorbing with value 0, so they are never a source state.
    fn optimal_q(&self, gamma: f64, reward: impl Fn(usize, usize, usize, f32) -> f64) -> Vec<f64> {
        let mut value = vec![0.0; self.states];
        let mut q = vec![0.0; self.states * self.actions];
        for _ in 0..20_000 {
            let mut delta: f64 = 0.0;
            for s in (0..self.states).filter(|&s| !self.terminal[s]) {
                for a in 0..self.actions {
                    q[s * self.actions + a] = self
                        .successors(s, a)
                        .iter()
                        .map(|&(next, p, r)| {
                            let bootstrap = if self.terminal[next] { 0.0 } else { gamma * value[next] };
                            p * (reward(s, a, next, r) + bootstrap)
                        })
                        .sum();
                }
                let best = self.best_value(&q, s);
                delta = delta.max((best - value[s]).abs());
                value[s] = best;
            }
            if delta < 1e-11 {
                return q;
            }
        }
        panic!("value iteration did not converge");
    }

    fn best_value(&self, q: &[f64], state: usize) -> f64 {
        q[state * self.actions..(state + 1) * self.actions].iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    fn greedy(&self, q: &[f64], state: usize) -> usize {
        let row = &q[state * self.actions..(state + 1) * self.actions];
        (0..self.actions).fold(0, |best, a| if row[a] > row[best] { a } else { best })
    }

    /// Whether the greedy policy of `q_other` picks, in some live state, an action that is clearly suboptimal
    /// under the original `q_original`.
    fn policy_changed(&self, q_original: &[f64], q_other: &[f64]) -> bool {
        (0..self.states).filter(|&s| !self.terminal[s]).any(|s| {
            let chosen = self.greedy(q_other, s);
            q_original[s * self.actions + chosen] < self.best_value(q_original, s) - POLICY_MARGIN
        })
    }
}

/// A random potential of random scale, including on terminal states (where the shaper must ignore it).
fn random_potential(rng: &mut ChaCha8Rng, states: usize) -> Vec<f32> {
    let scale = [0.5_f32, 3.0, 10.0][rng.random_range(0..3)];
    (0..states).map(|_| scale * rng.random_range(-1.0..1.0)).collect()
}

fn shaped_q(mdp: &Mdp, learner_gamma: f64, shaper: &Shaper, phi: &[f32]) -> Vec<f64> {
    let potential = |s: &usize| phi[*s];
    mdp.optimal_q(learner_gamma, |s, _, next, r| {
        let f = shaper.term_between(&potential, &s, &next, mdp.terminal[next]).unwrap();
        r as f64 + f as f64
    })
}

#[test]
fn potential_shaping_with_the_learners_gamma_keeps_the_optimal_policy() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for index in 0..MDP_COUNT {
        let mdp = Mdp::random(&mut rng);
        let learner_gamma = rng.random_range(0.8_f32..0.99);
        let shaper = Shaper::from_learner_discount(learner_gamma).unwrap();
        let phi = random_potential(&mut rng, mdp.states);
        let gamma = learner_gamma as f64;

        let q = mdp.optimal_q(gamma, |_, _, _, r| r as f64);
        let q_shaped = shaped_q(&mdp, gamma, &shaper, &phi);

        assert!(!mdp.policy_changed(&q, &q_shaped), "MDP {index}: shaping changed the optimal policy");
        // Stronger than equal policies: Q_shaped(s, a) = Q(s, a) − φ(s) (Ng et al., Theorem 1).
        for s in (0..mdp.states).filter(|&s| !mdp.terminal[s]) {
            for a in 0..mdp.actions {
                let i = s * mdp.actions + a;
                let expected = q[i] - phi[s] as f64;
                assert!((q_shaped[i] - expected).abs() < 1e-3, "MDP {index}: Q'({s},{a}) = {} ≠ {expected}", q_shaped[i]);
            }
        }
    }
}

/// Runs `variant` on fresh random MDPs and counts those whose greedy policy it changes.
fn count_changed_policies(seed: u64, variant: impl Fn(&Mdp, &[f32]) -> (Vec<f64>, Vec<f64>)) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..MDP_COUNT)
        .filter(|_| {
            let mdp = Mdp::random(&mut rng);
            let phi = random_potential(&mut rng, mdp.states);
            let (q, q_other) = variant(&mdp, &phi);
            mdp.policy_changed(&q, &q_other)
        })
        .count()
}

/// Each broken variant must change the optimal policy of a good share of the MDPs; the exact counts are printed.
fn assert_changes_policies(name: &str, changed: usize) {
    println!("{name}: changed the optimal policy of {changed}/{MDP_COUNT} MDPs");
    assert!(changed >= MDP_COUNT / 20, "{name} changed only {changed}/{MDP_COUNT} policies: the harness is blind");
}

#[test]
fn a_state_bonus_that_is_not_a_potential_difference_changes_policies() {
    let gamma = 0.96;
    let changed = count_changed_policies(61, |mdp, bonus| {
        let q = mdp.optimal_q(gamma, |_, _, _, r| r as f64);
        let q_bonus = mdp.optimal_q(gamma, |s, _, _, r| r as f64 + bonus[s] as f64);
        (q, q_bonus)
    });
    assert_changes_policies("r + b(s)", changed);
}

#[test]
fn shaping_with_a_gamma_other_than_the_learners_changes_policies() {
    // The notes' example: shaping γ 0.96 against a PPO γ of 0.99, and the reverse.
    for (seed, learner_gamma, shaping_gamma) in [(62, 0.99, 0.96), (63, 0.96, 0.99)] {
        let shaper = Shaper::from_learner_discount(shaping_gamma).unwrap();
        let changed = count_changed_policies(seed, |mdp, phi| {
            let q = mdp.optimal_q(learner_gamma, |_, _, _, r| r as f64);
            (q, shaped_q(mdp, learner_gamma, &shaper, phi))
        });
        assert_changes_policies(&format!("learner γ {learner_gamma}, shaping γ {shaping_gamma}"), changed);
    }
}

#[test]
fn zeroing_the_shaping_term_on_terminal_transitions_changes_policies() {
    let gamma = 0.96;
    let shaper = Shaper::from_learner_discount(gamma as f32).unwrap();
    let changed = count_changed_policies(64, |mdp, phi| {
        let q = mdp.optimal_q(gamma, |_, _, _, r| r as f64);
        let q_bug = mdp.optimal_q(gamma, |s, _, next, r| {
            // The known bug: no shaping at all on `done`, instead of the crate's −φ(s_{T−1}).
            let f = if mdp.terminal[next] { 0.0 } else { shaper.term(phi[s], phi[next], false).unwrap() };
            r as f64 + f as f64
        });
        (q, q_bug)
    });
    assert_changes_policies("shaping zeroed on done", changed);
}

/// The potential term the crate's [`RewardFunction`] pays for `s → next` with φ paid in metres: weight `w` per
/// metre (ER's scale 1), the episode's start scale `d0`, φ = 0 at termination (the reward function enforces it).
fn metres_term(mdp: &Mdp, gamma: f32, w: f32, d0: f32, phi: &[f32], s: usize, next: usize) -> f64 {
    let config = RewardConfig {
        kind: RewardKind::ErMnr,
        euclidean_scale: 1.0,
        potential_scale: w,
        potential_units: PotentialUnits::Metres,
        ..RewardConfig::default()
    };
    let reward = RewardFunction::new(config, gamma).unwrap();
    assert_eq!(reward.config().weight_per_metre(), Some(w));
    let outcome = if mdp.terminal[next] { StepOutcome::Arrived } else { StepOutcome::Running };
    let step = Transition::new(outcome, 1.0, 1.0).with_potential(phi[s], phi[next]).with_episode_scale(d0);
    reward.reward(&step).unwrap().potential as f64
}

/// The shaping weight as a factor (`PotentialUnits::Metres`): φ ∈ [0, 1] as the MN gives it, times the
/// episode's start scale d₀, at weights from a tenth to eight times ER's pay per metre. d₀ is fixed for the
/// episode, so every weight must keep the optimal policy, and Q′ = Q − w·d₀·φ(s) exactly (Ng et al., Theorem 1,
/// on the state augmented with d₀).
#[test]
fn a_potential_paid_in_metres_keeps_the_optimal_policy_at_every_weight() {
    let mut rng = ChaCha8Rng::seed_from_u64(71);
    for index in 0..MDP_COUNT {
        let mdp = Mdp::random(&mut rng);
        let gamma = rng.random_range(0.8_f32..0.99);
        let phi: Vec<f32> = (0..mdp.states).map(|_| rng.random_range(0.0..1.0)).collect();
        let d0 = rng.random_range(0.5_f32..12.0);
        let q = mdp.optimal_q(gamma as f64, |_, _, _, r| r as f64);
        for w in [0.1_f32, 1.0, 8.0] {
            let q_shaped = mdp.optimal_q(gamma as f64, |s, _, next, r| r as f64 + metres_term(&mdp, gamma, w, d0, &phi, s, next));
            assert!(!mdp.policy_changed(&q, &q_shaped), "MDP {index}, w {w}: shaping in metres changed the optimal policy");
            for s in (0..mdp.states).filter(|&s| !mdp.terminal[s]) {
                for a in 0..mdp.actions {
                    let i = s * mdp.actions + a;
                    let expected = q[i] - (w * d0 * phi[s]) as f64;
                    assert!((q_shaped[i] - expected).abs() < 1e-3 * (1.0 + expected.abs()), "MDP {index}, w {w}: Q'({s},{a})");
                }
            }
        }
    }
}

/// The same harness must see the difference when the scale is read from the *current* state instead of the
/// episode's start: w·d(s)·(γφ(s′) − φ(s)) is not a potential difference, and it changes optimal policies.
#[test]
fn a_scale_read_from_the_current_state_changes_policies() {
    let mut rng = ChaCha8Rng::seed_from_u64(72);
    let gamma = 0.96_f32;
    let changed = (0..MDP_COUNT)
        .filter(|_| {
            let mdp = Mdp::random(&mut rng);
            let phi: Vec<f32> = (0..mdp.states).map(|_| rng.random_range(0.0..1.0)).collect();
            let scale: Vec<f32> = (0..mdp.states).map(|_| rng.random_range(0.5_f32..12.0)).collect();
            let q = mdp.optimal_q(gamma as f64, |_, _, _, r| r as f64);
            let q_bug = mdp.optimal_q(gamma as f64, |s, _, next, r| r as f64 + metres_term(&mdp, gamma, 1.0, scale[s], &phi, s, next));
            mdp.policy_changed(&q, &q_bug)
        })
        .count();
    assert_changes_policies("scale from the current state", changed);
}

//! Potential functions and the potential-based shaping term F(s, s′) = γ·φ(s′) − φ(s).

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// A potential function φ over states of type `S`.
///
/// Any `Fn(&S) -> f32` is a potential, which is what tabular tests use. The navigation trainer computes φ with a
/// network elsewhere and hands the values over as plain numbers ([`Shaper::term`], [`StoredPotential`]), so this
/// crate needs no network library.
pub trait Potential<S: ?Sized> {
    /// φ(state). Must be finite; the shaper reports NaN or infinity as an [`Error`].
    fn phi(&self, state: &S) -> f32;
}

impl<S: ?Sized, F: Fn(&S) -> f32> Potential<S> for F {
    fn phi(&self, state: &S) -> f32 {
        self(state)
    }
}

/// Computes potential-based shaping terms F = γ·φ(s′) − φ(s) (Ng, Harada & Russell 1999).
///
/// F preserves the optimal policy only when γ is the learner's own discount: with a shaping γ of 0.96 and a PPO
/// γ of 0.99 the shaped return gains Σ γ^{t−1}(0.96 − 0.99)·φ(s_t) and invariance breaks. A `Shaper` therefore
/// has no γ of its own in any config file; it is built with [`Shaper::from_learner_discount`] from the single
/// value that also configures the learner (the paper's 0.96).
///
/// ```
/// let ppo_gamma = 0.96; // the one configured discount
/// let shaper = shaping::Shaper::from_learner_discount(ppo_gamma)?;
/// let f = shaper.term(0.5, 0.6, false)?;
/// assert!((f - (0.96 * 0.6 - 0.5)).abs() < 1e-6);
/// // Into a terminal state φ(s′) = 0, leaving −φ(s_{T−1}):
/// assert_eq!(shaper.term(0.5, 0.6, true)?, -0.5);
/// # Ok::<(), shaping::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shaper {
    gamma: f32,
}

impl Shaper {
    /// Builds the shaper from the learner's discount γ, which must lie in (0, 1].
    ///
    /// Pass the very value the learner (PPO's GAE) uses, not a second configured copy.
    pub fn from_learner_discount(gamma: f32) -> Result<Self> {
        // Written so that NaN fails too.
        if gamma > 0.0 && gamma <= 1.0 {
            Ok(Self { gamma })
        } else {
            Err(Error::InvalidDiscount(gamma))
        }
    }

    /// The discount this shaper (and the learner) uses.
    pub fn gamma(&self) -> f32 {
        self.gamma
    }

    /// The shaping term of one transition from plain φ values: γ·φ(s′) − φ(s), with φ(s′) = 0 when the
    /// transition `terminated` (arrival or collision).
    ///
    /// On truncation (step limit) pass `terminated = false` and the real φ(s_T): the MDP did not end there.
    /// `phi_next` is ignored when `terminated`, but it must still be finite; pass 0.0 if it was never computed.
    pub fn term(&self, phi_prev: f32, phi_next: f32, terminated: bool) -> Result<f32> {
        check_potential("phi_prev", phi_prev)?;
        check_potential("phi_next", phi_next)?;
        // φ = 0 at terminal states. Zeroing the whole term on `done` instead would pay a bonus
        // γ^{T−1}·φ(s_{T−1}) for ending in a high-φ state.
        let phi_next = if terminated { 0.0 } else { phi_next };
        let term = self.gamma * phi_next - phi_prev;
        if term.is_finite() {
            Ok(term)
        } else {
            // Only reachable when γ·φ(s′) − φ(s) overflows f32.
            Err(Error::ShapingOverflow { phi_prev, phi_next })
        }
    }

    /// The shaping term between two states, evaluating `potential` on both now.
    ///
    /// Use this only when the potential cannot change between collecting and training (tabular work). A
    /// learned potential must be evaluated once at collection time and kept in a [`StoredPotential`].
    pub fn term_between<S: ?Sized, P: Potential<S> + ?Sized>(
        &self,
        potential: &P,
        state_prev: &S,
        state_next: &S,
        terminated: bool,
    ) -> Result<f32> {
        StoredPotential::evaluate(potential, state_prev, state_next)?.shaping_term(self, terminated)
    }
}

/// The two φ values of one transition, stored with it at collection time.
///
/// When the potential is a network that keeps training (the MN is fine-tuned during PPO), both values must come
/// from the snapshot that was current when the transition was collected; recomputing them later with newer
/// weights would mix potentials and break the telescoping that makes shaping policy-invariant. Hence the terms
/// are always computed from these stored numbers, never from a potential function at training time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StoredPotential {
    /// φ(s_{t−1}), the potential of the state the action was taken in.
    pub phi_prev: f32,
    /// φ(s_t), the potential of the state the action led to (ignored when the step is terminal).
    pub phi_next: f32,
}

impl StoredPotential {
    /// Stores two φ values, rejecting NaN or infinity.
    pub fn new(phi_prev: f32, phi_next: f32) -> Result<Self> {
        check_potential("phi_prev", phi_prev)?;
        check_potential("phi_next", phi_next)?;
        Ok(Self { phi_prev, phi_next })
    }

    /// Evaluates `potential` on both states now (with the current snapshot) and stores the values.
    pub fn evaluate<S: ?Sized, P: Potential<S> + ?Sized>(potential: &P, state_prev: &S, state_next: &S) -> Result<Self> {
        Self::new(potential.phi(state_prev), potential.phi(state_next))
    }

    /// The shaping term γ·φ(s′) − φ(s) from the stored values; see [`Shaper::term`].
    pub fn shaping_term(&self, shaper: &Shaper, terminated: bool) -> Result<f32> {
        shaper.term(self.phi_prev, self.phi_next, terminated)
    }
}

fn check_potential(which: &'static str, value: f32) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinitePotential { which, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discount_outside_unit_interval_is_rejected() {
        for gamma in [0.0, -0.1, 1.0001, 2.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert!(matches!(Shaper::from_learner_discount(gamma), Err(Error::InvalidDiscount(_))), "γ = {gamma} accepted");
        }
        for gamma in [1e-6, 0.5, 0.96, 0.99, 1.0] {
            assert_eq!(Shaper::from_learner_discount(gamma).unwrap().gamma(), gamma);
        }
    }

    #[test]
    fn terminal_term_is_minus_phi_prev_not_zero() {
        let shaper = Shaper::from_learner_discount(0.96).unwrap();
        assert_eq!(shaper.term(0.7, 0.9, true).unwrap(), -0.7);
        assert_ne!(shaper.term(0.7, 0.9, true).unwrap(), 0.0);
    }

    #[test]
    fn non_terminal_term_uses_real_next_potential() {
        let shaper = Shaper::from_learner_discount(0.96).unwrap();
        assert_eq!(shaper.term(0.7, 0.9, false).unwrap(), 0.96 * 0.9 - 0.7);
    }

    #[test]
    fn non_finite_potential_is_an_error() {
        let shaper = Shaper::from_learner_discount(0.96).unwrap();
        assert!(matches!(shaper.term(f32::NAN, 0.1, false), Err(Error::NonFinitePotential { which: "phi_prev", .. })));
        assert!(matches!(shaper.term(0.1, f32::INFINITY, false), Err(Error::NonFinitePotential { which: "phi_next", .. })));
        // Still checked on terminal steps: a NaN there means the network broke.
        assert!(shaper.term(0.1, f32::NAN, true).is_err());
        assert!(StoredPotential::new(f32::NAN, 0.0).is_err());
        assert!(shaper.term(-f32::MAX, f32::MAX, false).is_err(), "overflow must not yield inf");
    }

    #[test]
    fn closures_are_potentials() {
        let table = [0.0_f32, 0.25, 0.5];
        let phi = |s: &usize| table[*s];
        let shaper = Shaper::from_learner_discount(0.5).unwrap();
        assert_eq!(shaper.term_between(&phi, &1, &2, false).unwrap(), 0.5 * 0.5 - 0.25);
        assert_eq!(StoredPotential::evaluate(&phi, &2, &0).unwrap(), StoredPotential { phi_prev: 0.5, phi_next: 0.0 });
    }

    /// Along an episode that ends in a terminal state the discounted shaping terms telescope to −φ(s_0); that is
    /// what makes the shaping policy-invariant. After truncation at T they sum to γ^T·φ(s_T) − φ(s_0), and the
    /// γ^T·φ(s_T) part is what bootstrapping V(s_T) of the shaped task accounts for.
    #[test]
    fn discounted_terms_telescope() {
        let gamma = 0.9_f64;
        let shaper = Shaper::from_learner_discount(gamma as f32).unwrap();
        let phis = [0.3_f32, -1.2, 2.5, 0.8, 1.7];
        let discounted_sum = |terminated_last: bool| -> f64 {
            (0..phis.len() - 1)
                .map(|t| {
                    let last = t == phis.len() - 2;
                    let f = shaper.term(phis[t], phis[t + 1], last && terminated_last).unwrap();
                    gamma.powi(t as i32) * f as f64
                })
                .sum()
        };
        let horizon = (phis.len() - 1) as i32;
        assert!((discounted_sum(true) - -(phis[0] as f64)).abs() < 1e-5);
        let truncated = gamma.powi(horizon) * phis[phis.len() - 1] as f64 - phis[0] as f64;
        assert!((discounted_sum(false) - truncated).abs() < 1e-5);
    }
}

//! The crate's single error type.

/// Everything that can go wrong when building a shaper or computing a reward.
///
/// Bad numbers (NaN or infinite potentials and distances, a discount outside (0, 1]) are reported here instead of
/// panicking, so a trainer can log the offending step and stop cleanly.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The learner's discount γ is outside (0, 1] (or NaN).
    #[error("discount γ = {0} is outside (0, 1]")]
    InvalidDiscount(f32),

    /// A potential value φ is NaN or infinite.
    #[error("potential {which} = {value} is not finite")]
    NonFinitePotential {
        /// Which value was bad: `"phi_prev"` or `"phi_next"`.
        which: &'static str,
        /// The offending value.
        value: f32,
    },

    /// Both potentials were finite, but γ·φ(s′) − φ(s) overflowed `f32`.
    #[error("shaping term overflows: γ·{phi_next} − {phi_prev} is not finite")]
    ShapingOverflow {
        /// φ(s_{t−1}) of the failed step.
        phi_prev: f32,
        /// φ(s_t) of the failed step.
        phi_next: f32,
    },

    /// A Euclidean distance to the target is NaN, infinite or negative.
    #[error("distance {which} = {value} is not a finite non-negative number")]
    InvalidDistance {
        /// Which value was bad: `"distance_prev"`, `"distance_next"` or `"episode_scale"`.
        which: &'static str,
        /// The offending value.
        value: f32,
    },

    /// The reward configuration needs a potential (MN or CAML), but the transition carries none.
    #[error("reward kind {kind} needs a potential, but the transition carries no stored φ values")]
    MissingPotential {
        /// The configured reward kind's label (`ER+MNR`, `ER+CAML`, …): a label, not the enum, so
        /// that this module depends on no other.
        kind: &'static str,
    },

    /// The potential is paid in metres ([`crate::reward::PotentialUnits::Metres`]), but the transition carries no
    /// episode start scale d₀.
    #[error("the potential is paid in metres (potential_units: Metres), but the transition carries no episode start scale d₀")]
    MissingEpisodeScale,

    /// A configuration value is not usable.
    #[error("reward config field `{field}` = {value} is invalid: {reason}")]
    InvalidConfig {
        /// The field's name as written in the config file.
        field: &'static str,
        /// The offending value.
        value: f32,
        /// What the field must satisfy.
        reason: &'static str,
    },

    /// The terms were finite but their sum overflowed.
    #[error("reward total is not finite (terms: arrival {arrival}, collision {collision}, euclidean {euclidean}, potential {potential})")]
    NonFiniteReward {
        /// Arrival term of the failed step.
        arrival: f32,
        /// Collision term of the failed step.
        collision: f32,
        /// Euclidean term of the failed step.
        euclidean: f32,
        /// Potential term of the failed step.
        potential: f32,
    },

    /// A reward kind name that is neither a label (`ER`, `MNR`, `ER+CAML`, `ER+MNR`, `ER+Oracle`) nor a serde name.
    #[error("unknown reward kind `{0}`; expected one of ER, MNR, ER+CAML, ER+MNR, ER+Oracle")]
    UnknownRewardKind(String),
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

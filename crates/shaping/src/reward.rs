//! The paper's navigation reward (eq. 7) and its four configurations (§5.2).
//!
//! # Reading of eq. 7 on terminal steps
//!
//! Eq. 7 pays r_collision = −50 on a collision, r_arrival = +100 when d_t < 0.5 and c_r otherwise. This crate
//! splits c_r into the *base* part (the Euclidean reward r_ER = α·(d_{t−1} − d_t), α = 100) and the *shaping*
//! part (100·r_MN or 100·r_CAML, with r = γ·φ(s_t) − φ(s_{t−1})):
//!
//! * On an arrival or collision step the terminal reward **replaces the Euclidean term**, as eq. 7's cases say:
//!   the base task is "eq. 7 with c_r = r_ER" (or with c_r = 0 for MNR, the sparse task).
//! * The **shaping term is still paid** on that step, with φ(terminal) = 0, so it is −100·φ(s_{T−1}).
//!
//! Why: Ng et al.'s invariance guarantee is for R + F with F = γ·φ(s′) − φ(s) on *every* transition and φ = 0 at
//! terminal states; then the discounted shaping terms of any episode telescope to −φ(s_0), which no policy can
//! change. Dropping F on the terminal step (a literal reading of eq. 7's "c_r only if other") leaves
//! +γ^{T−1}·φ(s_{T−1}) in the return — a bonus for ending, by arrival *or collision*, from a state the MN rates
//! highly — which is the known "zero the shaping on done" bug (project notes, potential-based shaping section;
//! `tests/invariance.rs` shows it changes optimal policies). The paper's own claim that MNR "keeps the optimal
//! strategy unchanged" needs this reading.
//!
//! A timeout is not terminal: the Euclidean and shaping terms are paid as on any step, shaping with the real
//! φ(s_T), and the trainer bootstraps V(s_T).
//!
//! ER+CAML is read the same way as ER+MNR, with the CAML classifier's success probability as the potential: the
//! paper writes r_CAML^t exactly where it writes r_MN^t and compares the two as like for like, and a raw
//! classifier probability added every step would not be policy-invariant.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::{Error, Result, Shaper, StepOutcome, StoredPotential};

/// Which reward of §5.2 the trainer uses, or the privileged oracle beside them.
///
/// Serde (and so RON) names are the variant names: `Er`, `Mnr`, `ErCaml`, `ErMnr`, `ErOracle`, `ErCostToGo`. [`FromStr`]
/// also accepts the labels (`ER`, `MNR`, `ER+CAML`, `ER+MNR`, `ER+Oracle`, `ER+CostToGo`), which [`fmt::Display`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum RewardKind {
    /// c_r = r_ER = 100·(d_{t−1} − d_t): the Euclidean baseline.
    Er,
    /// c_r = 100·r_MN: matching-network shaping alone.
    Mnr,
    /// c_r = r_ER + 100·r_CAML: Euclidean reward plus CAML-classifier shaping.
    ErCaml,
    /// c_r = r_ER + 100·r_MN: Euclidean reward plus matching-network shaping (the paper's method).
    #[default]
    ErMnr,
    /// c_r = r_ER + 100·r_oracle: Euclidean reward plus shaping by a **privileged** potential, the geodesic
    /// progress φ = 1 − d_geo(s)/d_geo(s₀) computed from the map itself. Not the paper's: a ceiling that tells how
    /// much a learned potential could give.
    ErOracle,
    /// c_r = r_ER + 100·r_CTG: Euclidean reward plus shaping by a **learned cost-to-go**, φ = 1 − d̂(s)/d̂(s₀),
    /// where d̂ is a network's estimate of the geodesic distance from one laser scan and the goal's polar
    /// coordinates, trained on other maps (the `costtogo` crate). Beyond the paper: the oracle's form from what the
    /// robot sees.
    ErCostToGo,
}

/// Which network supplies the potential φ of a [`RewardKind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PotentialSource {
    /// The matching network's success probability (§4).
    MatchingNetwork,
    /// The CAML meta-classifier's success probability.
    Caml,
    /// The geodesic progress toward the goal on the map's static geometry (privileged: it reads the map and the
    /// robot's pose, which the policy and the networks never see).
    Oracle,
    /// A learned estimate of the geodesic distance from the robot's own observation, trained on other maps and
    /// never updated during a run.
    CostToGo,
}

impl RewardKind {
    /// The paper's four configurations, in its order.
    pub const ALL: [RewardKind; 4] = [RewardKind::Er, RewardKind::Mnr, RewardKind::ErCaml, RewardKind::ErMnr];
    /// The paper's four and the privileged oracle.
    pub const WITH_ORACLE: [RewardKind; 5] = [RewardKind::Er, RewardKind::Mnr, RewardKind::ErCaml, RewardKind::ErMnr, RewardKind::ErOracle];
    /// Every kind: the paper's four, the privileged oracle and the learned cost-to-go.
    pub const EVERY: [RewardKind; 6] =
        [RewardKind::Er, RewardKind::Mnr, RewardKind::ErCaml, RewardKind::ErMnr, RewardKind::ErOracle, RewardKind::ErCostToGo];

    /// The network whose φ this configuration shapes with, or `None` for ER.
    pub fn potential_source(self) -> Option<PotentialSource> {
        match self {
            Self::Er => None,
            Self::Mnr | Self::ErMnr => Some(PotentialSource::MatchingNetwork),
            Self::ErCaml => Some(PotentialSource::Caml),
            Self::ErOracle => Some(PotentialSource::Oracle),
            Self::ErCostToGo => Some(PotentialSource::CostToGo),
        }
    }

    /// Whether φ comes from privileged information (the map and the pose) rather than from what the robot sees.
    pub fn is_privileged(self) -> bool {
        self.potential_source() == Some(PotentialSource::Oracle)
    }

    /// Whether φ comes from an online scorer built on the Pre-data set (the MN or CAML), which the run may
    /// fine-tune. The oracle and the cost-to-go are computed from each state and never change.
    pub fn needs_network(self) -> bool {
        matches!(self.potential_source(), Some(PotentialSource::MatchingNetwork | PotentialSource::Caml))
    }

    /// Whether the trainer must supply stored φ values with every transition.
    pub fn needs_potential(self) -> bool {
        self.potential_source().is_some()
    }

    /// Whether the Euclidean term r_ER is part of c_r.
    pub fn uses_euclidean(self) -> bool {
        !matches!(self, Self::Mnr)
    }

    /// The paper's label: `ER`, `MNR`, `ER+CAML` or `ER+MNR`.
    pub fn label(self) -> &'static str {
        match self {
            Self::Er => "ER",
            Self::Mnr => "MNR",
            Self::ErCaml => "ER+CAML",
            Self::ErMnr => "ER+MNR",
            Self::ErOracle => "ER+Oracle",
            Self::ErCostToGo => "ER+CostToGo",
        }
    }
}

impl fmt::Display for RewardKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

impl FromStr for RewardKind {
    type Err = Error;

    /// Parses a paper label or a serde name, ignoring ASCII case (`ER+MNR`, `er+mnr`, `ErMnr`).
    fn from_str(name: &str) -> Result<Self> {
        RewardKind::EVERY
            .into_iter()
            .find(|kind| name.eq_ignore_ascii_case(kind.label()) || name.eq_ignore_ascii_case(&format!("{kind:?}")))
            .ok_or_else(|| Error::UnknownRewardKind(name.to_owned()))
    }
}

/// The unit the potential is paid in: what the shaping weight `potential_scale` multiplies.
///
/// Under [`PotentialUnits::Source`] (the paper's form) the weight multiplies φ as its source gives it. The MN's φ
/// is a success probability in [0, 1], so the paper's 100·(γφ′ − φ) pays about 100 over a whole episode, whatever
/// the map's size, while ER pays 100 per metre. The same weight therefore means a different strength on every map.
///
/// Under [`PotentialUnits::Metres`] the potential is φ_m = d₀·φ, with d₀ the episode's **start scale** in metres
/// ([`Transition::with_episode_scale`]). For the learned potentials (MN, CAML, cost-to-go) d₀ is the straight-line
/// distance to the goal at the episode's start, which the robot observes (the goal's polar distance in its first
/// observation); only the privileged oracle uses its own geodesic start distance, so that its φ_m is the geodesic
/// progress d_geo(s₀) − d_geo(s) itself. A potential that rises from 0 to 1 over the episode then rises by d₀
/// metres, and `potential_scale = euclidean_scale` pays for one metre of potential what ER pays for one metre of
/// Euclidean progress: the shaping weight w = potential_scale / euclidean_scale is 1.
///
/// **Why the optimal policy is kept.** d₀ is fixed when the episode starts and never changes within it, so
/// F = potential_scale·(γ·d₀·φ(s′) − d₀·φ(s)) is potential-based shaping with the potential d₀·φ on the state
/// augmented with d₀ (an augmentation no action can change). Ng, Harada & Russell's Theorem 1 applies to that MDP:
/// with φ = 0 at termination the discounted terms of every episode telescope to −potential_scale·d₀·φ(s₀), and the
/// optimal policy is the same for every weight (`tests/invariance.rs` checks it on random MDPs solved exactly, and
/// that a scale read from the *current* state instead breaks it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum PotentialUnits {
    /// φ as its source gives it: F = potential_scale·(γφ′ − φ), the paper's form (the default).
    #[default]
    Source,
    /// φ times the episode's start scale d₀ (m): F = potential_scale·d₀·(γφ′ − φ), so the weight is per metre.
    Metres,
}

/// Reward scales and values; the defaults are the paper's.
///
/// Deliberately holds no discount: the shaping γ is the learner's and is passed to [`RewardFunction::new`].
///
/// In RON every field may be left out (it takes its default) and unknown fields are rejected:
///
/// ```text
/// (kind: ErCaml, collision_reward: -50.0)
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Which of the four configurations to use (default: ER+MNR, the paper's method).
    pub kind: RewardKind,
    /// r_arrival, paid on the step that reaches the target (default +100).
    pub arrival_reward: f32,
    /// r_collision, paid on the step that hits an obstacle (default −50).
    pub collision_reward: f32,
    /// α of r_ER = α·(d_{t−1} − d_t) (default 100); must be > 0 as in §3.1.
    pub euclidean_scale: f32,
    /// Factor on r_MN / r_CAML / r_oracle in c_r (default 100); must be > 0. Per unit of φ, or per metre of
    /// potential under [`PotentialUnits::Metres`].
    pub potential_scale: f32,
    /// What unit of φ `potential_scale` pays for (default [`PotentialUnits::Source`], the paper's form).
    pub potential_units: PotentialUnits,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            kind: RewardKind::default(),
            arrival_reward: 100.0,
            collision_reward: -50.0,
            euclidean_scale: 100.0,
            potential_scale: 100.0,
            potential_units: PotentialUnits::Source,
        }
    }
}

impl RewardConfig {
    /// The shaping weight as a multiple of ER's pay per metre, w = potential_scale / euclidean_scale, when the
    /// potential is paid in metres (`None` under [`PotentialUnits::Source`], where the weight has no unit).
    pub fn weight_per_metre(&self) -> Option<f32> {
        (self.potential_units == PotentialUnits::Metres).then(|| self.potential_scale / self.euclidean_scale)
    }

    /// Checks that every value is finite and both scales are positive.
    pub fn validate(&self) -> Result<()> {
        let finite = [("arrival_reward", self.arrival_reward), ("collision_reward", self.collision_reward)];
        for (field, value) in finite {
            if !value.is_finite() {
                return Err(Error::InvalidConfig { field, value, reason: "must be finite" });
            }
        }
        let scales = [("euclidean_scale", self.euclidean_scale), ("potential_scale", self.potential_scale)];
        for (field, value) in scales {
            // A zero scale would silently turn the configured term off; choose another kind instead.
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::InvalidConfig { field, value, reason: "must be finite and > 0" });
            }
        }
        Ok(())
    }
}

/// One navigation step as the reward needs it: how it ended, the distances to the target before and after, and
/// the φ values stored when it was collected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// How the step ended.
    pub outcome: StepOutcome,
    /// d_{t−1}: Euclidean distance to the target before the action, in metres.
    pub distance_prev: f32,
    /// d_t: Euclidean distance to the target after the action, in metres.
    pub distance_next: f32,
    /// φ(s_{t−1}) and φ(s_t) from the network snapshot that collected this step; required when the reward kind
    /// [needs a potential](RewardKind::needs_potential), ignored otherwise.
    pub potential: Option<StoredPotential>,
    /// d₀, the episode's start scale in metres ([`PotentialUnits::Metres`]): required when the potential is paid in
    /// metres, ignored otherwise. The same value on every step of an episode.
    #[serde(default)]
    pub episode_scale: Option<f32>,
}

impl Transition {
    /// A step without potential values (enough for [`RewardKind::Er`]).
    pub fn new(outcome: StepOutcome, distance_prev: f32, distance_next: f32) -> Self {
        Self { outcome, distance_prev, distance_next, potential: None, episode_scale: None }
    }

    /// The same step carrying its episode's start scale d₀ (m), which [`PotentialUnits::Metres`] multiplies φ by.
    /// Checked when the reward is computed: it must be finite and > 0.
    pub fn with_episode_scale(self, metres: f32) -> Self {
        Self { episode_scale: Some(metres), ..self }
    }

    /// The same step carrying the φ values computed when it was collected. They are checked when the reward is
    /// computed.
    pub fn with_potential(self, phi_prev: f32, phi_next: f32) -> Self {
        Self { potential: Some(StoredPotential { phi_prev, phi_next }), ..self }
    }

    /// Arrival or collision: φ(s_t) = 0 and no bootstrap.
    pub fn terminated(&self) -> bool {
        self.outcome.is_terminal()
    }

    /// Step limit: real φ(s_t), and the trainer bootstraps V(s_t).
    pub fn truncated(&self) -> bool {
        self.outcome.is_truncated()
    }

    /// d_{t−1} − d_t, the progress toward the target, after checking both distances.
    pub fn progress(&self) -> Result<f32> {
        check_distance("distance_prev", self.distance_prev)?;
        check_distance("distance_next", self.distance_next)?;
        Ok(self.distance_prev - self.distance_next)
    }

    /// d₀ after checking it, or an error when the step carries none.
    fn checked_episode_scale(&self) -> Result<f32> {
        let metres = self.episode_scale.ok_or(Error::MissingEpisodeScale)?;
        if metres.is_finite() && metres > 0.0 {
            Ok(metres)
        } else {
            Err(Error::InvalidDistance { which: "episode_scale", value: metres })
        }
    }

    /// The unscaled shaping term γ·φ(s_t) − φ(s_{t−1}) from the stored φ values (φ(s_t) = 0 if terminated), or
    /// `None` when the step carries no potential.
    pub fn shaping_term(&self, shaper: &Shaper) -> Result<Option<f32>> {
        self.potential.map(|stored| stored.shaping_term(shaper, self.terminated())).transpose()
    }
}

fn check_distance(which: &'static str, value: f32) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidDistance { which, value })
    }
}

/// One step's reward, decomposed for logging.
///
/// At most one of `arrival`, `collision` and `euclidean` is non-zero (eq. 7's cases exclude each other) and
/// `total` is computed as `arrival + collision + euclidean + potential`, so summing the fields in that order
/// reproduces `total` exactly.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RewardTerms {
    /// r_arrival on the arrival step, else 0.
    pub arrival: f32,
    /// r_collision on the collision step, else 0.
    pub collision: f32,
    /// α·(d_{t−1} − d_t) on non-terminal steps of kinds that use it, else 0.
    pub euclidean: f32,
    /// potential_scale·(γ·φ(s_t) − φ(s_{t−1})) for kinds with a potential (φ(s_t) = 0 on terminal steps), else 0.
    pub potential: f32,
    /// The reward the learner gets: the sum of the four terms above.
    pub total: f32,
}

/// The configured reward of eq. 7, bound to the learner's discount.
///
/// ```
/// use shaping::{RewardConfig, RewardFunction, RewardKind, StepOutcome, Transition};
///
/// let config = RewardConfig { kind: RewardKind::Mnr, ..RewardConfig::default() };
/// let reward = RewardFunction::new(config, 0.96)?;
/// let step = Transition::new(StepOutcome::Collided, 1.0, 0.9).with_potential(0.25, 0.1);
/// let terms = reward.reward(&step)?;
/// assert_eq!(terms.collision, -50.0);
/// assert_eq!(terms.euclidean, 0.0); // MNR has no Euclidean term
/// assert_eq!(terms.potential, -25.0); // 100·(0 − φ(s_{T−1}))
/// # Ok::<(), shaping::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardFunction {
    config: RewardConfig,
    shaper: Shaper,
}

impl RewardFunction {
    /// Validates `config` and binds it to `learner_gamma`, the discount the learner (PPO/GAE) uses. Pass the
    /// learner's configured value itself, so shaping and learning cannot disagree.
    pub fn new(config: RewardConfig, learner_gamma: f32) -> Result<Self> {
        config.validate()?;
        Ok(Self { config, shaper: Shaper::from_learner_discount(learner_gamma)? })
    }

    /// The configuration in use.
    pub fn config(&self) -> &RewardConfig {
        &self.config
    }

    /// The shaper (and so the discount) in use.
    pub fn shaper(&self) -> &Shaper {
        &self.shaper
    }

    /// The reward of one step, decomposed. See the [module documentation](self) for terminal steps.
    pub fn reward(&self, step: &Transition) -> Result<RewardTerms> {
        let config = &self.config;
        // Checked on every step, even where unused, because a bad distance means a broken simulator.
        let progress = step.progress()?;
        let potential = if config.kind.needs_potential() {
            let term = step.shaping_term(&self.shaper)?.ok_or(Error::MissingPotential { kind: config.kind.label() })?;
            let weight = match config.potential_units {
                PotentialUnits::Source => config.potential_scale,
                // d₀ is constant over the episode, so d₀·φ is still a potential (see PotentialUnits).
                PotentialUnits::Metres => config.potential_scale * step.checked_episode_scale()?,
            };
            weight * term
        } else {
            0.0
        };
        let dense_euclidean = if config.kind.uses_euclidean() { config.euclidean_scale * progress } else { 0.0 };
        let (arrival, collision, euclidean) = match step.outcome {
            StepOutcome::Arrived => (config.arrival_reward, 0.0, 0.0),
            StepOutcome::Collided => (0.0, config.collision_reward, 0.0),
            StepOutcome::Running | StepOutcome::TimedOut => (0.0, 0.0, dense_euclidean),
        };
        let total = arrival + collision + euclidean + potential;
        if !total.is_finite() {
            return Err(Error::NonFiniteReward { arrival, collision, euclidean, potential });
        }
        Ok(RewardTerms { arrival, collision, euclidean, potential, total })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAMMA: f32 = 0.96;

    fn reward_fn(kind: RewardKind) -> RewardFunction {
        RewardFunction::new(RewardConfig { kind, ..RewardConfig::default() }, GAMMA).unwrap()
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-4 * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn a_potential_in_metres_pays_the_weight_per_metre_of_its_start_scale() {
        let config = RewardConfig { kind: RewardKind::ErOracle, potential_units: PotentialUnits::Metres, ..RewardConfig::default() };
        assert_eq!(config.weight_per_metre(), Some(1.0));
        assert_eq!(RewardConfig::default().weight_per_metre(), None);
        let reward = RewardFunction::new(config, GAMMA).unwrap();
        // d₀ = 7 m: a potential that rises by 0.1 (0.7 m of its 7) pays 100·7·(γ·0.5 − 0.4).
        let step = Transition::new(StepOutcome::Running, 2.0, 1.9).with_potential(0.4, 0.5).with_episode_scale(7.0);
        assert!(close(reward.reward(&step).unwrap().potential, 700.0 * (GAMMA * 0.5 - 0.4)));
        // Into a terminal state φ = 0 in metres too: −100·d₀·φ(s_{T−1}).
        let last = Transition::new(StepOutcome::Arrived, 0.6, 0.4).with_potential(0.9, 0.95).with_episode_scale(7.0);
        assert!(close(reward.reward(&last).unwrap().potential, -700.0 * 0.9));
        // Without d₀, or with a d₀ that is no length, the step is refused.
        let bare = Transition::new(StepOutcome::Running, 2.0, 1.9).with_potential(0.4, 0.5);
        assert!(matches!(reward.reward(&bare), Err(Error::MissingEpisodeScale)));
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let step = bare.with_episode_scale(bad);
            assert!(matches!(reward.reward(&step), Err(Error::InvalidDistance { which: "episode_scale", .. })), "{bad}");
        }
        // The paper's form ignores d₀, and ER ignores the potential altogether.
        assert!(close(reward_fn(RewardKind::ErMnr).reward(&step).unwrap().potential, 100.0 * (GAMMA * 0.5 - 0.4)));
        let er = RewardFunction::new(RewardConfig { kind: RewardKind::Er, ..config }, GAMMA).unwrap();
        assert_eq!(er.reward(&bare).unwrap().potential, 0.0);
    }

    #[test]
    fn defaults_are_the_papers() {
        let c = RewardConfig::default();
        assert_eq!(c.kind, RewardKind::ErMnr);
        assert_eq!((c.arrival_reward, c.collision_reward), (100.0, -50.0));
        assert_eq!((c.euclidean_scale, c.potential_scale), (100.0, 100.0));
        assert_eq!(c.potential_units, PotentialUnits::Source);
        c.validate().unwrap();
    }

    #[test]
    fn kinds_report_their_potential_and_terms() {
        use PotentialSource::*;
        assert_eq!(RewardKind::Er.potential_source(), None);
        assert_eq!(RewardKind::Mnr.potential_source(), Some(MatchingNetwork));
        assert_eq!(RewardKind::ErCaml.potential_source(), Some(Caml));
        assert_eq!(RewardKind::ErMnr.potential_source(), Some(MatchingNetwork));
        assert_eq!(RewardKind::ErOracle.potential_source(), Some(Oracle));
        assert!(RewardKind::ErOracle.uses_euclidean() && RewardKind::ErOracle.is_privileged());
        assert!(RewardKind::ALL.iter().all(|k| !k.is_privileged()));
        assert_eq!("er+oracle".parse::<RewardKind>().unwrap(), RewardKind::ErOracle);
        assert_eq!(RewardKind::ErOracle.to_string(), "ER+Oracle");
        let needs: Vec<bool> = RewardKind::ALL.iter().map(|k| k.needs_potential()).collect();
        assert_eq!(needs, [false, true, true, true]);
        let euclid: Vec<bool> = RewardKind::ALL.iter().map(|k| k.uses_euclidean()).collect();
        assert_eq!(euclid, [true, false, true, true]);
    }

    #[test]
    fn labels_parse_and_print() {
        for kind in RewardKind::ALL {
            assert_eq!(kind.to_string().parse::<RewardKind>().unwrap(), kind);
            assert_eq!(format!("{kind:?}").to_lowercase().parse::<RewardKind>().unwrap(), kind);
        }
        assert_eq!("er+mnr".parse::<RewardKind>().unwrap(), RewardKind::ErMnr);
        assert!(matches!("MN".parse::<RewardKind>(), Err(Error::UnknownRewardKind(_))));
    }

    /// A running step: each configuration pays exactly its own terms.
    #[test]
    fn each_configuration_uses_its_terms_on_running_steps() {
        let step = Transition::new(StepOutcome::Running, 2.0, 1.9).with_potential(0.4, 0.5);
        let euclidean = 100.0 * (2.0_f32 - 1.9);
        let potential = 100.0 * (GAMMA * 0.5 - 0.4);

        let er = reward_fn(RewardKind::Er).reward(&step).unwrap();
        assert!(close(er.euclidean, euclidean));
        assert_eq!(er.potential, 0.0, "ER must ignore φ even when the step carries it");

        let mnr = reward_fn(RewardKind::Mnr).reward(&step).unwrap();
        assert_eq!(mnr.euclidean, 0.0);
        assert!(close(mnr.potential, potential));

        for kind in [RewardKind::ErCaml, RewardKind::ErMnr] {
            let terms = reward_fn(kind).reward(&step).unwrap();
            assert!(close(terms.euclidean, euclidean), "{kind}");
            assert!(close(terms.potential, potential), "{kind}");
            assert!(close(terms.total, euclidean + potential), "{kind}");
        }
        for kind in RewardKind::ALL {
            let terms = reward_fn(kind).reward(&step).unwrap();
            assert_eq!((terms.arrival, terms.collision), (0.0, 0.0), "{kind}");
        }
    }

    #[test]
    fn terminal_steps_pay_terminal_reward_and_minus_phi_prev() {
        for (outcome, arrival, collision) in [(StepOutcome::Arrived, 100.0, 0.0), (StepOutcome::Collided, 0.0, -50.0)] {
            let step = Transition::new(outcome, 0.8, 0.45).with_potential(0.7, 0.9);
            for kind in RewardKind::ALL {
                let terms = reward_fn(kind).reward(&step).unwrap();
                assert_eq!((terms.arrival, terms.collision), (arrival, collision), "{kind} {outcome:?}");
                assert_eq!(terms.euclidean, 0.0, "{kind} {outcome:?}: the terminal reward replaces r_ER");
                let expected = if kind.needs_potential() { -70.0 } else { 0.0 };
                assert!(close(terms.potential, expected), "{kind} {outcome:?}: {}", terms.potential);
                if kind.needs_potential() {
                    assert_ne!(terms.potential, 0.0, "shaping must not be zeroed on done");
                }
            }
        }
    }

    #[test]
    fn truncation_uses_the_real_next_potential() {
        let step = Transition::new(StepOutcome::TimedOut, 3.0, 3.1).with_potential(0.2, 0.6);
        let terms = reward_fn(RewardKind::ErMnr).reward(&step).unwrap();
        assert!(close(terms.potential, 100.0 * (GAMMA * 0.6 - 0.2)));
        assert!(close(terms.euclidean, -10.0), "the dense term is paid on a timeout");
        assert_eq!((terms.arrival, terms.collision), (0.0, 0.0));
        assert!(step.truncated() && !step.terminated());
    }

    #[test]
    fn scales_come_from_the_config() {
        let config = RewardConfig {
            kind: RewardKind::ErMnr,
            arrival_reward: 7.0,
            collision_reward: -3.0,
            euclidean_scale: 2.0,
            potential_scale: 10.0,
            potential_units: PotentialUnits::Source,
        };
        let reward = RewardFunction::new(config, 0.5).unwrap();
        let running = reward.reward(&Transition::new(StepOutcome::Running, 1.0, 0.5).with_potential(1.0, 1.0)).unwrap();
        assert_eq!((running.euclidean, running.potential), (1.0, -5.0));
        let arrived = reward.reward(&Transition::new(StepOutcome::Arrived, 1.0, 0.4).with_potential(0.5, 1.0)).unwrap();
        assert_eq!((arrived.arrival, arrived.potential), (7.0, -5.0));
        let collided = reward.reward(&Transition::new(StepOutcome::Collided, 1.0, 1.0).with_potential(0.0, 1.0)).unwrap();
        assert_eq!((collided.collision, collided.potential), (-3.0, 0.0));
    }

    /// Deterministic sweep over outcomes, kinds and awkward magnitudes: the fields always sum to `total` exactly.
    #[test]
    fn decomposition_adds_up_exactly() {
        let values = [0.0_f32, 0.1, 0.333_333, 1.7, 12.5, 1e-3];
        let outcomes = [StepOutcome::Running, StepOutcome::Arrived, StepOutcome::Collided, StepOutcome::TimedOut];
        for kind in RewardKind::ALL {
            let reward = reward_fn(kind);
            for outcome in outcomes {
                for (i, &d_prev) in values.iter().enumerate() {
                    let d_next = values[(i + 2) % values.len()];
                    let phi_prev = values[(i + 1) % values.len()] - 0.5;
                    let phi_next = values[(i + 4) % values.len()];
                    let step = Transition::new(outcome, d_prev, d_next).with_potential(phi_prev, phi_next);
                    let t = reward.reward(&step).unwrap();
                    assert_eq!(t.arrival + t.collision + t.euclidean + t.potential, t.total, "{kind} {step:?}");
                    let nonzero_base = [t.arrival, t.collision, t.euclidean].iter().filter(|v| **v != 0.0).count();
                    assert!(nonzero_base <= 1, "eq. 7's cases exclude each other: {t:?}");
                }
            }
        }
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        let mnr = reward_fn(RewardKind::ErMnr);
        let missing = Transition::new(StepOutcome::Running, 1.0, 0.9);
        assert_eq!(mnr.reward(&missing), Err(Error::MissingPotential { kind: "ER+MNR" }));
        assert!(reward_fn(RewardKind::Er).reward(&missing).is_ok());

        let nan_phi = missing.with_potential(f32::NAN, 0.5);
        assert!(matches!(mnr.reward(&nan_phi), Err(Error::NonFinitePotential { .. })));
        for (d_prev, d_next) in [(f32::NAN, 1.0), (1.0, f32::INFINITY), (-0.1, 1.0)] {
            let step = Transition::new(StepOutcome::Running, d_prev, d_next).with_potential(0.1, 0.2);
            for kind in RewardKind::ALL {
                assert!(matches!(reward_fn(kind).reward(&step), Err(Error::InvalidDistance { .. })), "{kind}");
            }
        }
        let huge = RewardConfig { euclidean_scale: f32::MAX, ..RewardConfig::default() };
        let huge = RewardFunction::new(huge, GAMMA).unwrap();
        let far = Transition::new(StepOutcome::Running, 1e6, 0.0).with_potential(0.0, 0.0);
        assert!(matches!(huge.reward(&far), Err(Error::NonFiniteReward { .. })));
    }

    #[test]
    fn invalid_configs_and_discounts_are_rejected() {
        let bad = [
            RewardConfig { arrival_reward: f32::NAN, ..RewardConfig::default() },
            RewardConfig { collision_reward: f32::NEG_INFINITY, ..RewardConfig::default() },
            RewardConfig { euclidean_scale: 0.0, ..RewardConfig::default() },
            RewardConfig { potential_scale: -1.0, ..RewardConfig::default() },
        ];
        for config in bad {
            assert!(matches!(RewardFunction::new(config, GAMMA), Err(Error::InvalidConfig { .. })), "{config:?}");
        }
        assert_eq!(RewardFunction::new(RewardConfig::default(), 1.5), Err(Error::InvalidDiscount(1.5)));
        assert_eq!(reward_fn(RewardKind::Er).shaper().gamma(), GAMMA);
    }
}

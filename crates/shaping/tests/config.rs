//! The reward config as experiment files write it: RON, paper defaults, unknown fields rejected.

use shaping::{PotentialUnits, RewardConfig, RewardKind};

#[test]
fn config_round_trips_through_ron() {
    for kind in RewardKind::ALL {
        let config = RewardConfig { kind, arrival_reward: 80.0, collision_reward: -25.5, ..RewardConfig::default() };
        let text = ron::to_string(&config).unwrap();
        let back: RewardConfig = ron::from_str(&text).unwrap();
        assert_eq!(back, config, "{text}");
    }
}

#[test]
fn kinds_have_readable_ron_names() {
    let names: Vec<String> = RewardKind::ALL.iter().map(|k| ron::to_string(k).unwrap()).collect();
    assert_eq!(names, ["Er", "Mnr", "ErCaml", "ErMnr"]);
}

#[test]
fn missing_fields_take_the_papers_defaults() {
    let config: RewardConfig = ron::from_str("(kind: ErCaml)").unwrap();
    assert_eq!(config, RewardConfig { kind: RewardKind::ErCaml, ..RewardConfig::default() });
    let empty: RewardConfig = ron::from_str("()").unwrap();
    assert_eq!(empty, RewardConfig::default());
}

#[test]
fn unknown_fields_are_rejected() {
    // A discount here would be a second copy of the learner's γ; the config deliberately has none.
    let error = ron::from_str::<RewardConfig>("(kind: ErMnr, gamma: 0.96)").unwrap_err();
    assert!(error.to_string().contains("gamma"), "{error}");
    assert!(ron::from_str::<RewardConfig>("(kind: Mn)").is_err());
}

#[test]
fn the_potentials_unit_is_named_in_ron() {
    let config: RewardConfig = ron::from_str("(kind: ErOracle, potential_units: Metres, potential_scale: 200.0)").unwrap();
    assert_eq!(config.potential_units, PotentialUnits::Metres);
    assert_eq!(config.weight_per_metre(), Some(2.0));
    assert!(ron::from_str::<RewardConfig>("(potential_units: Feet)").is_err());
}

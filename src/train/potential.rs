//! The potential network of a run: the pre-trained MN (MNR, ER+MNR) or CAML (ER+CAML) as an
//! online scorer that can also save and restore everything the run changes in it.

use mnreward::{Caml, CamlScorer, Dataset, MatchingNetwork, MnScorer, OnlinePotential};
use shaping::PotentialSource;

use crate::config::{RunSpec, TrainConfig};
use crate::error::{Error, Result};

/// An online potential that can also save its weights (the MN and CAML scorers).
pub trait SavablePotential: OnlinePotential {
    /// Writes the network's weights (safetensors, its config RON beside them).
    fn save(&self, path: &std::path::Path) -> mnreward::Result<()>;
    /// Writes everything the run changed (weights, optimiser, L′, RNG) into directory `dir`.
    fn save_state(&self, dir: &std::path::Path) -> mnreward::Result<()>;
    /// Restores what [`SavablePotential::save_state`] wrote onto a potential built the same way.
    fn restore_state(&mut self, dir: &std::path::Path) -> mnreward::Result<()>;
}

impl SavablePotential for mnreward::MnScorer {
    fn save(&self, path: &std::path::Path) -> mnreward::Result<()> {
        self.model().save(path)
    }
    fn save_state(&self, dir: &std::path::Path) -> mnreward::Result<()> {
        mnreward::MnScorer::save_state(self, dir)
    }
    fn restore_state(&mut self, dir: &std::path::Path) -> mnreward::Result<()> {
        mnreward::MnScorer::restore_state(self, dir)
    }
}

impl SavablePotential for mnreward::CamlScorer {
    fn save(&self, path: &std::path::Path) -> mnreward::Result<()> {
        self.adapted().save(path)
    }
    fn save_state(&self, dir: &std::path::Path) -> mnreward::Result<()> {
        mnreward::CamlScorer::save_state(self, dir)
    }
    fn restore_state(&mut self, dir: &std::path::Path) -> mnreward::Result<()> {
        mnreward::CamlScorer::restore_state(self, dir)
    }
}

/// The potential network of a run, if its method uses one.
pub type BoxedPotential = Box<dyn SavablePotential + Send>;

/// The map CAML's expert successes come from: `caml.demonstrations_map`, else the run's own map
/// (the first of `train_maps` for a map pool).
pub fn demonstrations_map<'a>(spec: &'a RunSpec, settings: &'a TrainConfig) -> &'a str {
    settings.caml.demonstrations_map.as_deref().or(settings.train_maps.first().map(String::as_str)).unwrap_or(&spec.map)
}

/// Builds the potential network a run's method needs (or `None` for ER, ER+Oracle and ER+CostToGo, whose
/// potential the trainer builds from the map): the pre-trained MN or
/// CAML from the configured checkpoint, scoring [`TrainConfig::potential_envs`] envs, seeded by the run.
/// For ER+CAML the classifier is first adapted on `expert_positives` expert successes on the
/// run's map, the paper's "artificially provided positive samples".
pub fn build_potential(spec: &RunSpec, settings: &TrainConfig, pre_data: Option<&Dataset>) -> Result<Option<BoxedPotential>> {
    let Some(source) = spec.method.potential_source().filter(|_| spec.method.needs_network()) else { return Ok(None) };
    let pre = pre_data.ok_or_else(|| Error::Config {
        file: spec.dir.display().to_string(),
        message: format!("method {} needs the Pre-data set", spec.method),
    })?;
    let n = settings.potential_envs();
    match source {
        PotentialSource::MatchingNetwork => {
            let model = MatchingNetwork::load(&settings.mn.checkpoint)?;
            let mut cfg = settings.mn.scorer.clone();
            cfg.seed = settings.mn.support_seed.unwrap_or(spec.seed);
            Ok(Some(Box::new(MnScorer::new(model, pre.clone(), n, cfg)?)))
        }
        PotentialSource::Caml => {
            let meta = Caml::load(&settings.caml.checkpoint)?;
            let mut cfg = settings.caml.adapt.clone();
            cfg.seed = spec.seed;
            let mut scorer = CamlScorer::new(meta, pre.clone(), n, cfg)?;
            let demonstrations_map = demonstrations_map(spec, settings);
            for trajectory in crate::rollout::expert_demonstrations(demonstrations_map, settings.caml.expert_positives, spec.seed)? {
                scorer.add_trajectory(trajectory)?;
            }
            scorer.update()?;
            Ok(Some(Box::new(scorer)))
        }
        // The trainer builds the state potentials itself: they need no Pre-data set.
        PotentialSource::Oracle | PotentialSource::CostToGo => Ok(None),
    }
}

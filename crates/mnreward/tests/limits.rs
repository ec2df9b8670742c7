//! Absurd sizes in a fresh config are a `Config` error naming the field, raised before anything is
//! allocated (each of these used to abort on a failed allocation, or to overflow).

use crate::common::*;
use mnreward::limits::{MAX_EPISODES, MAX_NUM_ENVS, MAX_SAMPLES_PER_CLASS};
use mnreward::*;

const HUGE: usize = 100_000_000_000;

/// A field name and an edit that makes it absurd.
type Edit<C> = (&'static str, fn(&mut C));

fn assert_config_error<T>(r: Result<T>, field: &str) {
    match r {
        Err(Error::Config { field: f, msg }) => assert_eq!(f, field, "{msg}"),
        Err(e) => panic!("expected a config error naming `{field}`, got {e}"),
        Ok(_) => panic!("an absurd `{field}` was accepted"),
    }
}

fn mn(edit: impl Fn(&mut MnConfig)) -> MnConfig {
    let mut cfg = small_pretrain(HistoryMode::Window).model;
    edit(&mut cfg);
    cfg
}

#[test]
fn absurd_encoder_and_mn_sizes_are_refused_by_the_constructors() {
    let cases: [(&str, MnConfig); 8] = [
        ("encoder", mn(|c| c.encoder.lstm_hidden = 100_000_000)),
        ("encoder", mn(|c| c.encoder.scan_features = 100_000_000)),
        ("encoder", mn(|c| c.encoder.goal_features = 100_000_000)),
        ("encoder", mn(|c| c.encoder.conv[0].channels = 100_000_000)),
        ("encoder", mn(|c| (c.encoder.n_beams, c.encoder.conv) = (100_000_000, vec![]))),
        ("encoder", mn(|c| c.encoder.n_extra = 100_000_000)),
        ("window", mn(|c| c.encoder.window = HUGE)),
        ("n_shot", mn(|c| c.n_shot = HUGE)),
    ];
    for (field, cfg) in cases {
        assert_config_error(cfg.validate(), field);
        assert_config_error(MatchingNetwork::seeded(&cfg), field);
        let caml = CamlConfig { encoder: cfg.encoder.clone(), seed: 0 };
        if field != "n_shot" {
            assert_config_error(Caml::seeded(&caml), field);
        }
    }
    // The conv gather table is bounded too (a wide scan with a tiny stride).
    assert_config_error(mn(|c| (c.encoder.n_beams, c.encoder.conv[0].stride) = (100_000_000, 1)).validate(), "conv[0]");
}

#[test]
fn absurd_pretraining_sizes_are_refused_before_training() {
    let data = small_data();
    let edits: [Edit<PretrainConfig>; 5] = [
        ("episodes_per_batch", |c| c.episodes_per_batch = HUGE),
        ("queries_per_class", |c| c.queries_per_class = usize::MAX),
        ("pool_per_class", |c| c.pool_per_class = HUGE),
        ("val_episodes", |c| c.val_episodes = HUGE),
        ("n_shot", |c| c.model.n_shot = usize::MAX),
    ];
    for (field, edit) in edits {
        let mut cfg = small_pretrain(HistoryMode::Window);
        edit(&mut cfg);
        assert_config_error(pretrain(&data, &cfg, |_| {}), field);
    }
    let mut cfg = small_pretrain(HistoryMode::Window);
    cfg.episodes_per_batch = 0;
    assert_config_error(pretrain(&data, &cfg, |_| {}), "episodes_per_batch");
    // At the limits the config is valid.
    cfg.episodes_per_batch = MAX_EPISODES;
    (cfg.queries_per_class, cfg.pool_per_class, cfg.val_episodes) = (MAX_SAMPLES_PER_CLASS, MAX_SAMPLES_PER_CLASS, MAX_EPISODES);
    cfg.validate().unwrap();
}

#[test]
fn absurd_caml_sizes_are_refused_before_meta_training() {
    let data = small_data();
    let edits: [Edit<CamlTrainConfig>; 6] = [
        ("meta_batch", |c| c.meta_batch = HUGE),
        ("k_shot", |c| c.k_shot = usize::MAX),
        ("support_negatives", |c| c.support_negatives = usize::MAX),
        ("val_tasks", |c| c.val_tasks = HUGE),
        ("encoder", |c| c.model.encoder.lstm_hidden = 100_000_000),
        ("window", |c| c.model.encoder.window = HUGE),
    ];
    for (field, edit) in edits {
        let mut cfg = CamlTrainConfig { model: CamlConfig { encoder: small_encoder(HistoryMode::Window), seed: 1 }, ..Default::default() };
        edit(&mut cfg);
        assert_config_error(cfg.validate(), field);
        assert_config_error(meta_train(&data, &cfg, |_| {}), field);
    }
}

#[test]
fn absurd_scorer_sizes_are_refused_by_the_scorers() {
    let data = small_data();
    let model = || MatchingNetwork::seeded(&small_pretrain(HistoryMode::Window).model).unwrap();
    for num_envs in [0, MAX_NUM_ENVS + 1, HUGE] {
        assert_config_error(MnScorer::new(model(), data.clone(), num_envs, ScorerConfig::default()), "num_envs");
    }
    let cfgs: [(&str, ScorerConfig); 2] = [
        ("queries_per_class", ScorerConfig { queries_per_class: usize::MAX, ..Default::default() }),
        ("episodes_per_batch", ScorerConfig { episodes_per_batch: HUGE, ..Default::default() }),
    ];
    for (field, cfg) in cfgs {
        assert_config_error(MnScorer::new(model(), data.clone(), 1, cfg), field);
    }
    let caml_cfg = CamlTrainConfig { model: CamlConfig { encoder: small_encoder(HistoryMode::Window), seed: 1 }, ..Default::default() };
    let caml = || Caml::seeded(&caml_cfg.model).unwrap();
    assert_config_error(CamlScorer::new(caml(), data.clone(), HUGE, caml_cfg.clone()), "num_envs");
    let bad = CamlTrainConfig { k_shot: usize::MAX, ..caml_cfg.clone() };
    assert_config_error(CamlScorer::new(caml(), data.clone(), 1, bad), "k_shot");
    // At the env limit a scorer builds.
    MnScorer::new(model(), data, MAX_NUM_ENVS, ScorerConfig::default()).unwrap();
}

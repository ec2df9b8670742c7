//! Log-probabilities, action mapping, the fast forward vs candle, init and determinism.

use candle_core::{Device, Tensor};
use ppo::model::orthogonal;
use ppo::optim::clip_grad_norm;
use ppo::{ActionSpace, ActionUnits, Error, PpoAgent, PpoConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn agent(seed: u64) -> PpoAgent {
    let cfg = PpoConfig::default().hidden(vec![32, 16]).log_std_init(-0.5).seed(seed);
    PpoAgent::new(4, ActionSpace::diff_drive(), cfg).unwrap()
}

#[test]
fn log_prob_matches_gaussian_density() {
    let a = agent(1);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let obs: Vec<f32> = (0..4 * 50).map(|_| rng.random_range(-1.0..1.0)).collect();
    let out = a.act(&obs, &mut rng).unwrap();
    let mean = a.policy_mean(&obs).unwrap();
    let sigma = (-0.5f64).exp();
    for i in 0..50 {
        // Product of two 1-D normal densities, in f64.
        let mut p = 1.0f64;
        for j in 0..2 {
            let u = out.raw_actions[2 * i + j] as f64;
            let m = mean[2 * i + j] as f64;
            p *= (-(u - m).powi(2) / (2.0 * sigma * sigma)).exp() / (sigma * (2.0 * std::f64::consts::PI).sqrt());
        }
        assert!((out.log_probs[i] as f64 - p.ln()).abs() < 1e-4, "row {i}: {} vs {}", out.log_probs[i], p.ln());
    }
    assert_eq!(a.log_prob(&obs, &out.raw_actions).unwrap(), out.log_probs);
    // Entropy of N(μ, σ²I₂) = 2 (ln σ + ½ ln 2πe).
    let h = 2.0 * (-0.5 + 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln());
    assert!((a.entropy() as f64 - h).abs() < 1e-5);
}

#[test]
fn actions_are_clipped_then_mapped_to_the_box() {
    let s = ActionSpace::diff_drive();
    let env = s.to_env(&[-3.0, 3.0, 0.0, 0.0, 1.0, -1.0]);
    let want = [0.0, 0.5, 0.4, 0.0, 0.8, -0.5];
    for (g, w) in env.iter().zip(want) {
        assert!((g - w).abs() < 1e-6, "{env:?}");
    }
    assert_eq!(s.to_normalized(&[0.0, 0.5, 0.4, 0.0]), vec![-1.0, 1.0, 0.0, 0.0]);
    let a = agent(3);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let obs: Vec<f32> = (0..4 * 500).map(|_| rng.random_range(-1.0..1.0)).collect();
    let out = a.act(&obs, &mut rng).unwrap();
    for r in out.actions.chunks(2) {
        assert!((0.0..=0.8).contains(&r[0]) && (-0.5..=0.5).contains(&r[1]), "{r:?}");
    }
    // The stored raw sample is unclipped: with σ = e^-0.5 some fall outside [-1, 1].
    assert!(out.raw_actions.iter().any(|u| u.abs() > 1.0));
    assert_eq!(a.act_deterministic(&obs[..4]).unwrap(), s.to_env(&a.policy_mean(&obs[..4]).unwrap()));
    assert!(ActionSpace::new(vec![1.0], vec![0.0]).is_err());
}

#[test]
fn env_units_clip_the_gaussian_in_the_envs_own_units() {
    let s = ActionSpace::diff_drive();
    assert_eq!(s.raw_to_env(&[-3.0, 3.0, 0.3, -0.2], ActionUnits::Env), vec![0.0, 0.5, 0.3, -0.2]);
    assert_eq!(s.env_to_raw(&[0.3, -0.2], ActionUnits::Env), vec![0.3, -0.2]);
    assert_eq!(s.raw_to_env(&[0.0, 0.0], ActionUnits::Normalised), s.to_env(&[0.0, 0.0]));
    // SB3's start: a mean near zero in the env's units is a standstill, so about half of the first
    // samples of v clip to 0 (the normalised box's zero mean is v = 0.4 instead).
    let cfg = PpoConfig::default().hidden(vec![32, 16]).seed(7).action_units(ActionUnits::Env);
    let a = PpoAgent::new(4, s.clone(), cfg).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let obs: Vec<f32> = (0..4 * 1000).map(|_| rng.random_range(-1.0..1.0)).collect();
    let out = a.act(&obs, &mut rng).unwrap();
    let stopped = out.actions.chunks(2).filter(|r| r[0] == 0.0).count();
    assert!((400..600).contains(&stopped), "{stopped} of 1000 samples at v = 0");
    for (r, u) in out.actions.chunks(2).zip(out.raw_actions.chunks(2)) {
        assert_eq!(r[0], u[0].clamp(0.0, 0.8));
        assert_eq!(r[1], u[1].clamp(-0.5, 0.5));
    }
    let mean = a.policy_mean(&obs[..4]).unwrap();
    assert_eq!(a.act_deterministic(&obs[..4]).unwrap(), s.raw_to_env(&mean, ActionUnits::Env));
    assert!(mean[0].abs() < 0.1, "the mean head starts near 0: {mean:?}");
}

#[test]
fn fast_forward_equals_candle_forward() {
    let a = agent(5);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let obs: Vec<f32> = (0..4 * 33).map(|_| rng.random_range(-3.0..3.0)).collect();
    let t = Tensor::from_slice(&obs, (33, 4), &Device::Cpu).unwrap();
    let (mean, value) = a.model().forward(&t).unwrap();
    let mean = mean.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let value = value.to_vec1::<f32>().unwrap();
    let fm = a.policy_mean(&obs).unwrap();
    let fv = a.value(&obs).unwrap();
    for (x, y) in mean.iter().zip(&fm).chain(value.iter().zip(&fv)) {
        assert!((x - y).abs() <= 1e-5 * (1.0 + x.abs()), "{x} vs {y}");
    }
    assert!(value.iter().any(|v| v.abs() > 1e-2), "value head (gain 1) must not be trivial");
}

#[test]
fn orthogonal_init_is_orthogonal_and_seeded() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for (r, c, gain) in [(8usize, 3usize, 2f64.sqrt()), (3, 8, 0.01), (5, 5, 1.0)] {
        let w = orthogonal(r, c, gain, &mut rng);
        // The smaller Gram matrix is gain² I.
        let k = r.min(c);
        let gram = |i: usize, j: usize| -> f64 {
            if r <= c {
                (0..c).map(|t| w[i * c + t] as f64 * w[j * c + t] as f64).sum()
            } else {
                (0..r).map(|t| w[t * c + i] as f64 * w[t * c + j] as f64).sum()
            }
        };
        for i in 0..k {
            for j in 0..k {
                let want = if i == j { gain * gain } else { 0.0 };
                assert!((gram(i, j) - want).abs() < 1e-5 * (1.0 + gain * gain), "{r}x{c} ({i},{j})");
            }
        }
    }
    assert_eq!(agent(7).params(), agent(7).params());
    assert_ne!(agent(7).params(), agent(8).params());
}

#[test]
fn grad_norm_clipping_follows_torch() {
    let mut g = vec![3.0f32, 4.0];
    let n = clip_grad_norm(&mut g, 0.5);
    assert!((n - 5.0).abs() < 1e-6);
    let s = 0.5 / (5.0 + 1e-6);
    assert!((g[0] - 3.0 * s).abs() < 1e-7 && (g[1] - 4.0 * s).abs() < 1e-7);
    let norm: f32 = g.iter().map(|x| x * x).sum::<f32>().sqrt();
    assert!((norm - 0.5).abs() < 1e-5);
    let mut small = vec![0.1f32, -0.2];
    clip_grad_norm(&mut small, 0.5);
    assert_eq!(small, vec![0.1, -0.2]);
    // Through the agent: Adam's first moment after one step is (1 − β₁) times the *clipped* gradient.
    let mut a = agent(9);
    let n = a.params().len();
    let mut big: Vec<f32> = (0..n).map(|i| ((i % 7) as f32 - 3.0) * 100.0).collect();
    let raw_norm = big.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt() as f32;
    let reported = a.apply_gradients(&mut big, 1e-3).unwrap();
    assert!((reported - raw_norm).abs() < 1e-3 * raw_norm, "{reported} vs {raw_norm}");
    let m_norm = a.optimizer().m.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    assert!((m_norm - 0.1 * 0.5).abs() < 1e-5, "first moment norm {m_norm}");
    assert!(matches!(a.apply_gradients(&mut vec![f32::NAN; n], 1e-3), Err(Error::Diverged(_))));
    assert!(matches!(a.apply_gradients(&mut [0.0; 3], 1e-3), Err(Error::LengthMismatch { .. })));
}

#[test]
fn bad_observations_are_errors() {
    let a = agent(10);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    assert!(matches!(a.act(&[0.0; 5], &mut rng), Err(Error::BadWidth { expected: 4, got: 5, .. })));
    assert!(matches!(a.act(&[], &mut rng), Err(Error::BadWidth { .. })));
    assert!(matches!(a.value(&[0.0, f32::NAN, 0.0, 0.0]), Err(Error::NonFinite { index: 1, .. })));
    assert!(matches!(a.act_deterministic(&[f32::INFINITY; 4]), Err(Error::NonFinite { .. })));
    assert!(matches!(a.log_prob(&[0.0; 4], &[0.0; 3]), Err(Error::LengthMismatch { .. })));
    assert!(PpoAgent::new(4, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![])).is_err());
    assert!(PpoAgent::new(4, ActionSpace::diff_drive(), PpoConfig::default().minibatch_size(0)).is_err());
}

#[test]
fn sampling_is_seeded() {
    let a = agent(11);
    let obs = [0.1f32, 0.2, 0.3, 0.4];
    let x = a.act(&obs, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let y = a.act(&obs, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let z = a.act(&obs, &mut ChaCha8Rng::seed_from_u64(2)).unwrap();
    assert_eq!(x, y);
    assert_ne!(x.raw_actions, z.raw_actions);
}

#[test]
fn diverging_update_is_an_error_and_changes_nothing() {
    use ppo::{BufferStep, RolloutBuffer};
    let mut a = agent(12);
    let before = (a.params().to_vec(), a.optimizer().clone(), a.num_updates());
    let mut buf = RolloutBuffer::new(1, 4, 2).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for t in 0..8 {
        let obs = [t as f32, 0.0, 0.0, 0.0];
        let out = a.act(&obs, &mut rng).unwrap();
        // Finite but absurd rewards: the squared value error overflows f32.
        let tr = BufferStep {
            obs: &obs,
            raw_action: &out.raw_actions,
            log_prob: out.log_probs[0],
            value: out.values[0],
            reward: 3e38,
            terminated: t == 7,
            truncated: false,
            final_value: None,
        };
        buf.push(0, tr).unwrap();
    }
    assert!(matches!(a.update(&buf), Err(Error::Diverged(_))));
    assert_eq!((a.params().to_vec(), a.optimizer().clone(), a.num_updates()), before);
}

#[test]
fn tanh_networks_forward_as_candle_does() {
    let cfg = PpoConfig::default().hidden(vec![32, 16]).activation(ppo::Activation::Tanh).seed(5);
    let a = PpoAgent::new(4, ActionSpace::diff_drive(), cfg).unwrap();
    let relu = PpoAgent::new(4, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![32, 16]).seed(5)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let obs: Vec<f32> = (0..4 * 33).map(|_| rng.random_range(-3.0..3.0)).collect();
    let t = Tensor::from_slice(&obs, (33, 4), &Device::Cpu).unwrap();
    let (_, value) = a.model().forward(&t).unwrap();
    let value = value.to_vec1::<f32>().unwrap();
    let fv = a.value(&obs).unwrap();
    for (x, y) in value.iter().zip(&fv) {
        assert!((x - y).abs() <= 1e-5 * (1.0 + x.abs()), "{x} vs {y}");
    }
    // Same weights, another nonlinearity: other values.
    assert_eq!(a.params(), relu.params());
    assert!(fv.iter().zip(relu.value(&obs).unwrap()).any(|(x, y)| (x - y).abs() > 1e-3));
}

#[test]
fn the_initial_log_std_may_be_given_per_dimension() {
    let cfg = PpoConfig::default().hidden(vec![8]).log_std_init(vec![0.916, 0.693]);
    let a = PpoAgent::new(4, ActionSpace::diff_drive(), cfg).unwrap();
    let n = a.params().len();
    assert_eq!(&a.params()[n - 2..], &[0.916, 0.693]);
    let h = 0.916 + 0.693 + (0.5 + 0.5 * (2.0 * std::f64::consts::PI).ln()) as f32 * 2.0;
    assert!((a.entropy() - h).abs() < 1e-5, "{} vs {h}", a.entropy());
    let err = PpoAgent::new(4, ActionSpace::diff_drive(), PpoConfig::default().log_std_init(vec![0.0; 3])).err().unwrap();
    assert!(err.to_string().contains("log_std_init lists 3 values for 2 action dimensions"), "{err}");
    // RON: a number or a list.
    let per_dim: PpoConfig = ron::from_str("(log_std_init: [0.5, -0.5], activation: Tanh, kl_stop: Minibatch)").unwrap();
    assert_eq!(per_dim.log_std_init, ppo::LogStdInit::PerDimension(vec![0.5, -0.5]));
    let all: PpoConfig = ron::from_str("(log_std_init: -0.5)").unwrap();
    assert_eq!(all.log_std_init, ppo::LogStdInit::All(-0.5));
}

/// One update on a fixed rollout with `target_kl` checked per epoch (CleanRL) or per minibatch
/// (SB3: the first minibatch past 1.5 × target_kl is not applied and the update ends).
fn update_with_kl_stop(kl_stop: ppo::KlStop, target_kl: Option<f32>) -> ppo::UpdateStats {
    use ppo::{BufferStep, RolloutBuffer};
    let cfg = PpoConfig::default().hidden(vec![16]).minibatch_size(16).epochs(4).learning_rate(3e-3).target_kl(target_kl).kl_stop(kl_stop);
    let mut a = PpoAgent::new(4, ActionSpace::diff_drive(), cfg).unwrap();
    let mut buf = RolloutBuffer::new(1, 4, 2).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for t in 0..64 {
        let obs: Vec<f32> = (0..4).map(|_| rng.random_range(-1.0..1.0)).collect();
        let out = a.act(&obs, &mut rng).unwrap();
        let step = BufferStep {
            obs: &obs,
            raw_action: &out.raw_actions,
            log_prob: out.log_probs[0],
            value: out.values[0],
            reward: out.raw_actions[0] * 10.0,
            terminated: t % 16 == 15,
            truncated: false,
            final_value: None,
        };
        buf.push(0, step).unwrap();
    }
    a.update(&buf).unwrap()
}

#[test]
fn target_kl_stops_per_epoch_or_per_minibatch() {
    let free = update_with_kl_stop(ppo::KlStop::EpochMean, None);
    assert_eq!((free.epochs, free.minibatches, free.stopped_early), (4, 16, false));
    assert_eq!(free.log_std.len(), 2);
    // A tiny target: CleanRL's check ends the update after the first epoch.
    let epoch = update_with_kl_stop(ppo::KlStop::EpochMean, Some(1e-9));
    assert_eq!((epoch.epochs, epoch.minibatches, epoch.stopped_early), (1, 4, true));
    // SB3's: the first minibatch is the old policy (KL 0) and is applied; the second is past the
    // limit, is not applied, and ends the update.
    let minibatch = update_with_kl_stop(ppo::KlStop::Minibatch, Some(1e-9));
    assert_eq!((minibatch.minibatches, minibatch.stopped_early), (1, true));
}

#[test]
fn the_input_gain_scales_every_feature_and_is_saved_with_the_policy() {
    let gain = vec![2.0, -1.0, 0.5, 10.0];
    let cfg = PpoConfig::default().hidden(vec![8]).seed(3);
    let plain = PpoAgent::new(4, ActionSpace::diff_drive(), cfg.clone()).unwrap();
    let gained = PpoAgent::new(4, ActionSpace::diff_drive(), PpoConfig { input_gain: Some(gain.clone()), ..cfg.clone() }).unwrap();
    let obs = [0.3, 0.2, -0.4, 0.01, 1.0, 2.0, 3.0, 4.0];
    let want: Vec<f32> = obs.iter().zip(gain.iter().cycle()).map(|(x, g)| x * g).collect();
    assert_eq!(gained.normalize_obs(&obs).unwrap(), want);
    // Same weights: the gained agent on x is the plain agent on gain·x.
    assert_eq!(gained.value(&obs).unwrap(), plain.value(&want).unwrap());
    let dir = tempfile::tempdir().unwrap();
    gained.save(dir.path()).unwrap();
    let loaded = PpoAgent::load(dir.path()).unwrap();
    assert_eq!(loaded.config().input_gain.as_deref(), Some(&gain[..]));
    assert_eq!(loaded.normalize_obs(&obs).unwrap(), want);
    let short = PpoConfig { input_gain: Some(vec![1.0; 3]), ..cfg.clone() };
    let err = PpoAgent::new(4, ActionSpace::diff_drive(), short).unwrap_err().to_string();
    assert!(err.contains("input_gain lists 3 values for 4"), "{err}");
    let zero = PpoConfig { input_gain: Some(vec![1.0, 0.0, 1.0, 1.0]), ..cfg };
    assert!(PpoAgent::new(4, ActionSpace::diff_drive(), zero).unwrap_err().to_string().contains("input_gain"));
}

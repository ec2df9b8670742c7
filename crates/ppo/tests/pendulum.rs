//! Pendulum-v1 dynamics, the BatchEnv plumbing, whole-episode updates and the learning test.

use ppo::pendulum::{Pendulum, PendulumVec, MAX_STEPS};
use ppo::{train, ActionSpace, BatchEnv, BufferStep, LrSchedule, PpoAgent, PpoConfig, RolloutBuffer, TrainConfig, WithPrevAction};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn pendulum_matches_gymnasium_step() {
    let mut p = Pendulum::new(0);
    p.th = 3.0;
    p.thdot = 7.9;
    let (obs, r, trunc) = p.step(5.0); // torque clipped to 2
    let want_r = -((3.0f64).powi(2) + 0.1 * 7.9 * 7.9 + 0.001 * 4.0);
    assert!((r as f64 - want_r).abs() < 1e-5);
    let thdot: f64 = (7.9 + (15.0 * 3.0f64.sin() + 3.0 * 2.0) * 0.05).min(8.0);
    assert_eq!(thdot, 8.0, "speed is clipped to 8");
    let th = 3.0 + thdot * 0.05;
    assert!((obs[0] as f64 - th.cos()).abs() < 1e-6 && (obs[1] as f64 - th.sin()).abs() < 1e-6 && obs[2] == 8.0);
    assert!(!trunc);
    // The angle cost uses the normalised angle: θ = 2π − 0.1 costs like −0.1.
    p.th = 2.0 * std::f64::consts::PI - 0.1;
    p.thdot = 0.0;
    let (_, r, _) = p.step(0.0);
    assert!((r as f64 + 0.01).abs() < 1e-6);
}

#[test]
fn vec_env_truncates_at_200_with_final_obs_and_autoreset() {
    let mut env = PendulumVec::new(3);
    let o0 = env.reset(5).unwrap();
    assert_eq!(o0, PendulumVec::new(3).reset(5).unwrap(), "seeded resets");
    for t in 1..=MAX_STEPS {
        let s = env.step(&[0.0, 1.0, -1.0]).unwrap();
        assert!(s.terminated.iter().all(|&x| !x));
        assert_eq!(s.truncated, vec![t == MAX_STEPS; 3]);
        assert_eq!(s.final_obs.iter().all(|f| f.is_some()), t == MAX_STEPS);
        if t == MAX_STEPS {
            assert_ne!(s.final_obs[0].as_deref().unwrap(), &s.obs[..3], "obs is the reset observation");
        }
    }
    assert!(env.step(&[0.0]).is_err());
    assert!(env.step(&[0.0, f32::NAN, 0.0]).is_err());
}

#[test]
fn prev_action_wrapper_appends_last_action() {
    let mut env = WithPrevAction::new(PendulumVec::new(2));
    assert_eq!(env.obs_dim(), 4);
    let o = env.reset(0).unwrap();
    assert_eq!((o[3], o[7]), (0.0, 0.0), "a_-1 = zero torque");
    let s = env.step(&[2.0, -1.0]).unwrap();
    assert_eq!((s.obs[3], s.obs[7]), (1.0, -0.5), "normalised previous action");
    for _ in 2..MAX_STEPS {
        let s = env.step(&[1.0, 1.0]).unwrap();
        assert!(!s.truncated[0]);
        assert_eq!(s.obs[3], 0.5);
    }
    let s = env.step(&[1.0, 1.0]).unwrap();
    assert!(s.truncated[0]);
    assert_eq!(s.obs[3], 0.0, "a_-1 again at the new episode");
    assert_eq!(s.final_obs[0].as_ref().unwrap()[3], 0.5, "final obs keeps the last action");
    assert_eq!(s.final_obs[0].as_ref().unwrap().len(), 4);
}

#[test]
fn whole_episode_buffers_update_and_lr_anneals() {
    // The paper's scheme: one variable-length episode per update, on the robot's action box.
    let cfg = PpoConfig::default().hidden(vec![16]).minibatch_size(16).lr_schedule(LrSchedule::Linear { total_updates: 4 });
    let mut agent = PpoAgent::new(5, ActionSpace::diff_drive(), cfg).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut lrs = Vec::new();
    for (ep, len) in [37usize, 5, 60, 1].into_iter().enumerate() {
        let mut buf = RolloutBuffer::new(1, 5, 2).unwrap();
        for t in 0..len {
            let obs = [t as f32 / 10.0, 1.0, -1.0, 0.5, ep as f32];
            let out = agent.act(&obs, &mut rng).unwrap();
            let last = t + 1 == len;
            let t = BufferStep {
                obs: &obs,
                raw_action: &out.raw_actions,
                log_prob: out.log_probs[0],
                value: out.values[0],
                reward: out.actions[0],
                terminated: last && ep % 2 == 0,
                truncated: last && ep % 2 == 1,
                final_value: Some(0.0),
            };
            buf.push(0, t).unwrap();
        }
        let s = agent.update(&buf).unwrap();
        assert_eq!(s.samples, len);
        assert_eq!(s.minibatches, 10 * len.div_ceil(16));
        assert!(s.policy_loss.is_finite() && s.value_loss.is_finite());
        lrs.push(s.learning_rate);
    }
    let want = [3e-4, 2.25e-4, 1.5e-4, 0.75e-4];
    for (a, b) in lrs.iter().zip(want) {
        assert!((a - b).abs() < 1e-12, "{lrs:?}");
    }
    assert_eq!(agent.learning_rate(), 0.0);
}

#[test]
fn same_seed_same_training() {
    let run = |seed| {
        let mut env = PendulumVec::new(2);
        let cfg = PpoConfig::pendulum().hidden(vec![16, 16]).epochs(2).seed(seed);
        let mut agent = PpoAgent::new(3, env.action_space(), cfg).unwrap();
        let tc = TrainConfig { n_steps: 64, total_steps: 256, seed };
        let sum = train(&mut agent, &mut env, &tc, |_| {}).unwrap();
        (agent.params().to_vec(), sum.episode_returns)
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1).0, run(2).0);
}

/// rl-zoo's tuned settings on Pendulum-v1, 40k steps (10 updates): the mean return of the last
/// 10 episodes must rise from ≈ −1200 (random) to better than −700 (it reaches ≈ −250..−330).
#[test]
fn pendulum_learns() {
    for seed in [0u64, 1] {
        let mut env = PendulumVec::new(4);
        let mut agent = PpoAgent::new(3, env.action_space(), PpoConfig::pendulum().seed(seed)).unwrap();
        let tc = TrainConfig { n_steps: 1024, total_steps: 40_960, seed };
        let sum = train(&mut agent, &mut env, &tc, |_| {}).unwrap();
        let r = &sum.episode_returns;
        let mean = |x: &[f32]| x.iter().sum::<f32>() / x.len() as f32;
        let (first, last) = (mean(&r[..10]), mean(&r[r.len() - 10..]));
        eprintln!("seed {seed}: first 10 episodes {first:.0}, last 10 {last:.0}");
        assert!(first < -900.0, "an untrained policy should score ≈ −1200, got {first}");
        assert!(last > -700.0, "seed {seed}: no clear improvement: {first} → {last}");
        assert_eq!(sum.env_steps, 40_960);
    }
}

#[test]
fn train_with_prev_action_and_obs_normalisation() {
    // The navigation set-up: s_t plus a_{t-1} as input, running observation normalisation.
    let mut env = WithPrevAction::new(PendulumVec::new(2));
    let cfg = PpoConfig::pendulum().hidden(vec![16, 16]).epochs(2).normalize_obs(true);
    let mut agent = PpoAgent::new(env.obs_dim(), env.action_space(), cfg).unwrap();
    let mut seen = Vec::new();
    let tc = TrainConfig { n_steps: 250, total_steps: 1000, seed: 3 };
    let sum = train(&mut agent, &mut env, &tc, |p| seen.push((p.update, p.env_steps, p.stats.samples))).unwrap();
    assert_eq!(seen, vec![(1, 500, 500), (2, 1000, 500)]);
    assert_eq!(sum.episode_returns.len(), 4, "2 envs × 2 episodes of 200 steps in 500 steps each");
    let stats = agent.obs_stats().unwrap();
    assert_eq!(stats.mean.len(), 4);
    assert!(stats.var[2] > 1.0, "θ̇ spreads wider than unit variance: {:?}", stats.var);
    assert!((stats.count - 1000.0).abs() < 1e-3);
    // A mismatched env is refused.
    assert!(train(&mut agent, &mut PendulumVec::new(2), &tc, |_| {}).is_err());
}

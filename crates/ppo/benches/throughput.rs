//! Criterion micro-benchmarks: one PPO update over a 4096-sample Pendulum rollout (10 epochs ×
//! minibatch 64) with the hand-written backward and with candle autograd, and batched inference.
//! `RAYON_NUM_THREADS=1 cargo bench -p ppo`

use criterion::{criterion_group, criterion_main, Criterion};
use ppo::pendulum::PendulumVec;
use ppo::{BatchEnv, PpoAgent, PpoConfig, RolloutBuffer};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn rollout(agent: &PpoAgent, num_envs: usize, t: usize) -> RolloutBuffer {
    let mut env = PendulumVec::new(num_envs);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut obs = env.reset(0).unwrap();
    let mut buf = RolloutBuffer::new(num_envs, 3, 1).unwrap();
    for _ in 0..t {
        let out = agent.act(&obs, &mut rng).unwrap();
        let s = env.step(&out.actions).unwrap();
        let fv: Vec<Option<f32>> = s.final_obs.iter().map(|f| f.as_ref().map(|o| agent.value(o).unwrap()[0])).collect();
        buf.push_batch(&obs, &out.raw_actions, &out.log_probs, &out.values, &s.rewards, &s.terminated, &s.truncated, &fv).unwrap();
        obs = s.obs;
    }
    buf.finish(&agent.value(&obs).unwrap()).unwrap();
    buf
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("ppo");
    g.sample_size(10).measurement_time(std::time::Duration::from_secs(4));
    for candle in [false, true] {
        let mut agent = PpoAgent::new(3, PendulumVec::new(1).action_space(), PpoConfig::pendulum().candle_autograd(candle)).unwrap();
        let buf = rollout(&agent, 4, 1024);
        let name = if candle { "update_4096_candle_autograd" } else { "update_4096_hand_written" };
        g.bench_function(name, |b| b.iter(|| agent.update(&buf).unwrap()));
    }
    let agent = PpoAgent::new(3, PendulumVec::new(1).action_space(), PpoConfig::pendulum()).unwrap();
    let obs = PendulumVec::new(4).reset(0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    g.bench_function("act_batch_4", |b| b.iter(|| agent.act(&obs, &mut rng).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

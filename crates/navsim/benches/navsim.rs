//! Scan kernel vs rapier's `cast_ray`, env steps, reset and vector-env throughput.
//!
//! ```text
//! cargo bench -p navsim
//! ```

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use navsim::geometry::Vec2;
#[path = "../tests/support/reference.rs"]
mod reference;
use navsim::{builtin, Action, Env, EnvConfig, Laser, LaserConfig, Pose, VecEnv};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reference::ReferenceWorld;

fn free_poses(map: &navsim::Map, n: usize) -> Vec<Pose> {
    let geometry = map.static_geometry();
    let (lo, hi) = map.bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut poses = Vec::with_capacity(n);
    while poses.len() < n {
        let p = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
        if geometry.clearance(p) > 0.2 {
            poses.push(Pose::new(p.x, p.y, rng.random_range(-std::f32::consts::PI..std::f32::consts::PI)));
        }
    }
    poses
}

fn scans(c: &mut Criterion) {
    let map = builtin::map("t_map_1").unwrap();
    let geometry = map.static_geometry();
    let reference = ReferenceWorld::new(&map, 0.0);
    let poses = free_poses(&map, 256);
    let mut group = c.benchmark_group("scan_t_map_1");
    for beams in [36, 90, 180, 1080] {
        let config = LaserConfig { beams, ..LaserConfig::default() };
        let mut laser = Laser::new(config.clone()).unwrap();
        let mut out = vec![0.0; beams];
        let mut k = 0;
        group.bench_with_input(BenchmarkId::new("kernel", beams), &beams, |b, _| {
            b.iter(|| {
                k = (k + 1) % poses.len();
                laser.scan(poses[k], &[&geometry.primitives], &mut out);
                black_box(&out);
            })
        });
        group.bench_with_input(BenchmarkId::new("rapier_cast_ray", beams), &beams, |b, _| {
            b.iter(|| {
                k = (k + 1) % poses.len();
                reference.scan(&config, poses[k], &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("env");
    for name in ["t_map_1", "dynamic_map"] {
        let mut env = Env::for_map(builtin::map(name).unwrap()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let actions: Vec<Action> = (0..1024).map(|_| Action::new(rng.random_range(0.0..0.8), rng.random_range(-0.5..0.5))).collect();
        let mut k = 0;
        group.bench_function(BenchmarkId::new("step", name), |b| {
            b.iter(|| {
                k = (k + 1) % actions.len();
                let step = env.step(actions[k]).unwrap();
                if step.outcome.is_done() {
                    env.reset(None).unwrap();
                }
                black_box(step.info.pose)
            })
        });
        group.bench_function(BenchmarkId::new("reset", name), |b| b.iter(|| black_box(env.reset(None).unwrap().goal_distance)));
    }
    let mut pre = Env::for_map(builtin::map("pre_map_2").unwrap()).unwrap();
    group.bench_function("reset_random_task/pre_map_2", |b| b.iter(|| black_box(pre.reset(None).unwrap().goal_distance)));
    group.finish();
}

fn vec_env(c: &mut Criterion) {
    let map = Arc::new(builtin::map("dynamic_map").unwrap());
    let n = 64;
    let mut group = c.benchmark_group("vec_env_dynamic_map_64_envs");
    group.throughput(Throughput::Elements(n as u64));
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let actions: Vec<Vec<Action>> =
        (0..64).map(|_| (0..n).map(|_| Action::new(rng.random_range(0.0..0.8), rng.random_range(-0.5..0.5))).collect()).collect();
    for threads in [1, 2] {
        let mut venv = VecEnv::new(map.clone(), EnvConfig::for_map(&map), n).unwrap().with_threads(threads).unwrap();
        venv.reset(0).unwrap();
        let mut k = 0;
        group.bench_function(BenchmarkId::new("threads", threads), |b| {
            b.iter(|| {
                k = (k + 1) % actions.len();
                black_box(venv.step(&actions[k]).unwrap().observations[0])
            })
        });
    }
    group.finish();
}

criterion_group!(benches, scans, steps, vec_env);
criterion_main!(benches);

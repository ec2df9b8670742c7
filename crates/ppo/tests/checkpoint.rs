//! Checkpoint round trip, exact resume and corrupt/mismatched files.

use std::path::PathBuf;

use ppo::checkpoint::{checkpoint_files, fnv1a, CheckpointMeta};
use ppo::pendulum::PendulumVec;
use ppo::{BatchEnv, Error, PpoAgent, PpoConfig, RolloutBuffer};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ppo-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// One rollout of `t` steps on 2 pendulums.
fn rollout(agent: &PpoAgent, seed: u64, t: usize) -> RolloutBuffer {
    let mut env = PendulumVec::new(2);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut obs = env.reset(seed).unwrap();
    let mut buf = RolloutBuffer::new(2, 3, 1).unwrap();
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

fn trained_agent() -> PpoAgent {
    let cfg = PpoConfig::pendulum().hidden(vec![16, 16]).epochs(2).normalize_obs(true).seed(4);
    let mut agent = PpoAgent::new(3, PendulumVec::new(1).action_space(), cfg).unwrap();
    agent.update(&rollout(&agent, 0, 96)).unwrap();
    agent
}

#[test]
fn save_load_gives_identical_actions_and_resumes_exactly() {
    let dir = tmpdir("roundtrip");
    let mut a = trained_agent();
    a.save(&dir).unwrap();
    let files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(files.len(), 2, "no temp files may be left behind: {files:?}");
    let mut b = PpoAgent::load(&dir).unwrap();
    assert_eq!(a.params(), b.params());
    assert_eq!(a.obs_stats(), b.obs_stats());
    assert!(a.obs_stats().unwrap().count > 1.0, "normalisation statistics must be saved");
    let obs = [0.3f32, -0.9, 2.5, 1.0, 0.0, -7.0];
    for seed in 0..3 {
        let x = a.act(&obs, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        let y = b.act(&obs, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        assert_eq!(x, y);
    }
    assert_eq!(a.act_deterministic(&obs).unwrap(), b.act_deterministic(&obs).unwrap());

    // Resume: the next update (same data) gives bit-identical weights, optimiser state and counters.
    let buf = rollout(&a, 1, 96);
    let sa = a.update(&buf).unwrap();
    let sb = b.update(&buf).unwrap();
    assert_eq!(sa, sb);
    assert_eq!(a.params(), b.params());
    assert_eq!(a.optimizer(), b.optimizer());
    assert_eq!((a.num_updates(), a.env_steps()), (b.num_updates(), b.env_steps()));
    assert_eq!(b.num_updates(), 2);
    // Without the optimiser state the same update lands elsewhere: the checkpoint carries it.
    let mut c = PpoAgent::new(3, a.action_space().clone(), a.config().clone()).unwrap();
    c.update(&rollout(&c, 0, 96)).unwrap();
    assert_eq!(c.params(), PpoAgent::load(&dir).unwrap().params(), "same seed, same first update");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn corrupt_or_mismatched_checkpoints_are_errors() {
    let dir = tmpdir("corrupt");
    let a = trained_agent();
    a.save(&dir).unwrap();
    let (meta_path, weights_path) = checkpoint_files(&dir);
    let weights = std::fs::read(&weights_path).unwrap();
    let meta = std::fs::read_to_string(&meta_path).unwrap();

    // A flipped byte in the weights.
    let mut bad = weights.clone();
    let k = bad.len() - 10;
    bad[k] ^= 0x40;
    std::fs::write(&weights_path, &bad).unwrap();
    match PpoAgent::load(&dir) {
        Err(Error::Checkpoint { file, msg }) => {
            assert_eq!(file, weights_path);
            assert!(msg.contains("checksum"), "{msg}");
        }
        other => panic!("expected a checksum error, got {other:?}"),
    }
    // A truncated weights file whose checksum was "fixed": the safetensors parser must complain.
    let cut = &weights[..weights.len() / 2];
    let m: CheckpointMeta = ron::from_str(&meta).unwrap();
    let patch = |m: &CheckpointMeta, bytes: &[u8]| {
        let mut m = m.clone();
        m.weights_fnv1a = fnv1a(bytes);
        std::fs::write(&weights_path, bytes).unwrap();
        std::fs::write(&meta_path, ron::to_string(&m).unwrap()).unwrap();
    };
    patch(&m, cut);
    assert!(matches!(PpoAgent::load(&dir), Err(Error::Checkpoint { file, .. }) if file == weights_path));

    // A missing tensor and a wrong shape are named.
    let dev = candle_core::Device::Cpu;
    let mut tensors = candle_core::safetensors::load_buffer(&weights, &dev).unwrap();
    tensors.remove("critic.value.bias");
    let tmp = dir.join("x.safetensors");
    candle_core::safetensors::save(&tensors, &tmp).unwrap();
    patch(&m, &std::fs::read(&tmp).unwrap());
    match PpoAgent::load(&dir) {
        Err(Error::CheckpointTensor { file, tensor, msg }) => {
            assert_eq!((file, tensor.as_str(), msg.as_str()), (weights_path.clone(), "critic.value.bias", "missing"));
        }
        other => panic!("expected a missing-tensor error, got {other:?}"),
    }
    tensors.insert("critic.value.bias".into(), candle_core::Tensor::zeros(2, candle_core::DType::F32, &dev).unwrap());
    candle_core::safetensors::save(&tensors, &tmp).unwrap();
    patch(&m, &std::fs::read(&tmp).unwrap());
    let e = PpoAgent::load(&dir).unwrap_err().to_string();
    assert!(e.contains("critic.value.bias") && e.contains("[2]") && e.contains("weights.safetensors"), "{e}");

    // RON: garbage, an unknown field, and dimensions that disagree with the config.
    std::fs::write(&weights_path, &weights).unwrap();
    std::fs::write(&meta_path, "CheckpointMeta(format_version: 1, config: (").unwrap();
    assert!(matches!(PpoAgent::load(&dir), Err(Error::Checkpoint { file, .. }) if file == meta_path));
    std::fs::write(&meta_path, meta.replacen("updates:", "bogus: 1, updates:", 1)).unwrap();
    let e = PpoAgent::load(&dir).unwrap_err().to_string();
    assert!(e.contains("agent.ron") && e.contains("bogus"), "{e}");
    let mut m2 = m.clone();
    m2.dims.hidden = vec![8];
    std::fs::write(&meta_path, ron::to_string(&m2).unwrap()).unwrap();
    assert!(matches!(PpoAgent::load(&dir), Err(Error::Checkpoint { .. })));
    // Restored files load again.
    std::fs::write(&meta_path, &meta).unwrap();
    assert_eq!(PpoAgent::load(&dir).unwrap().params(), a.params());
    assert!(matches!(PpoAgent::load(dir.join("nope")), Err(Error::Checkpoint { .. })));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn config_is_ron_with_defaults_and_no_unknown_fields() {
    let cfg: PpoConfig = ron::from_str("(gamma: 0.9, clip_vloss: Some(0.2), lr_schedule: Linear(total_updates: 10))").unwrap();
    assert_eq!(cfg.gamma, 0.9);
    assert_eq!(cfg.clip_vloss, Some(0.2));
    assert_eq!(cfg.epochs, PpoConfig::default().epochs);
    assert!(ron::from_str::<PpoConfig>("(gama: 0.9)").is_err());
    let back: PpoConfig = ron::from_str(&ron::to_string(&PpoConfig::pendulum()).unwrap()).unwrap();
    assert_eq!(back, PpoConfig::pendulum());
}

/// The checksum is FNV-1a 64 (the `fnv` crate), pinned: changing it would orphan every saved checkpoint.
#[test]
fn the_checksum_is_fnv1a_64() {
    assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a(b"hello"), 0xa430_d846_80aa_bd0b);
}

/// A version-1 checkpoint (before the RNG was serialised whole) is refused by its version, naming the file.
#[test]
fn older_format_versions_are_refused_by_name() {
    let dir = tmpdir("v1");
    trained_agent().save(&dir).unwrap();
    let (meta_path, _) = checkpoint_files(&dir);
    let meta = std::fs::read_to_string(&meta_path).unwrap();
    let start = meta.find("shuffle_rng:").unwrap();
    let end = start + meta[start..].find("\n    obs_count").unwrap();
    let v1 = meta.replacen("format_version: 2", "format_version: 1", 1).replace(&meta[start..end], "shuffle_rng_pos: (0, 96),");
    std::fs::write(&meta_path, v1).unwrap();
    let e = PpoAgent::load(&dir).unwrap_err().to_string();
    assert!(e.contains("agent.ron") && e.contains("format_version 1 (expected 2)"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

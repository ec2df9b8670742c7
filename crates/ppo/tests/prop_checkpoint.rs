//! Property tests of `PpoAgent::load` on corrupted copies of a real checkpoint: truncations and
//! byte flips are an `Err`, never a panic; mutations that happen to keep the files loadable give
//! an agent that acts; an untouched checkpoint loads bit-identically.
//!
//! A short pass (a few hundred loads, about a second in release) that runs with the suite; the
//! long search is the `ppo_checkpoint` fuzz target (`fuzz/README.md`).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ppo::checkpoint::{checkpoint_files, fnv1a, CheckpointMeta};
use ppo::{ActionSpace, BufferStep, PpoAgent, PpoConfig, RolloutBuffer};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The reference checkpoint: a small agent after one update (so Adam moments and observation
/// statistics are non-trivial), and its two files.
struct Reference {
    agent: PpoAgent,
    meta: Vec<u8>,
    weights: Vec<u8>,
}

fn reference() -> &'static Reference {
    static R: OnceLock<Reference> = OnceLock::new();
    R.get_or_init(|| {
        let cfg = PpoConfig::default().hidden(vec![6, 5]).epochs(1).minibatch_size(8).normalize_obs(true).seed(9);
        let mut agent = PpoAgent::new(4, ActionSpace::diff_drive(), cfg).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut buf = RolloutBuffer::new(1, 4, 2).unwrap();
        for t in 0..16 {
            let obs = [0.1 * t as f32, -0.3, 1.0, 0.5 * t as f32];
            let out = agent.act(&obs, &mut rng).unwrap();
            buf.push(
                0,
                BufferStep {
                    obs: &obs,
                    raw_action: &out.raw_actions,
                    log_prob: out.log_probs[0],
                    value: out.values[0],
                    reward: t as f32 * 0.1,
                    terminated: t == 15,
                    truncated: false,
                    final_value: None,
                },
            )
            .unwrap();
        }
        agent.update(&buf).unwrap();
        let dir = dir_for("reference");
        agent.save(&dir).unwrap();
        let (m, w) = checkpoint_files(&dir);
        let r = Reference { agent, meta: std::fs::read(m).unwrap(), weights: std::fs::read(w).unwrap() };
        let _ = std::fs::remove_dir_all(&dir);
        r
    })
}

fn dir_for(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ppo-prop-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, meta: &[u8], weights: &[u8]) {
    let (m, w) = checkpoint_files(dir);
    std::fs::write(m, meta).unwrap();
    std::fs::write(w, weights).unwrap();
}

/// Loads, and if that worked checks the agent acts; returns whether it loaded.
fn load_and_act(dir: &Path) -> bool {
    match PpoAgent::load(dir) {
        Ok(agent) => {
            let obs = vec![0.0f32; agent.dims().obs_dim];
            let a = agent.act_deterministic(&obs).expect("a loaded agent acts");
            assert!(a.iter().all(|x| x.is_finite()));
            true
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("agent.ron") || msg.contains("weights.safetensors"), "error must name the file: {msg}");
            false
        }
    }
}

/// `meta` with its checksum replaced by that of `weights`.
fn with_checksum(meta: &[u8], weights: &[u8]) -> Vec<u8> {
    let mut m: CheckpointMeta = ron::from_str(std::str::from_utf8(meta).unwrap()).unwrap();
    m.weights_fnv1a = fnv1a(weights);
    ron::ser::to_string_pretty(&m, ron::ser::PrettyConfig::default()).unwrap().into_bytes()
}

fn flip(bytes: &[u8], flips: &[(usize, u8)]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for &(at, x) in flips {
        let i = at % b.len();
        b[i] ^= x.max(1);
    }
    b
}

#[test]
fn untouched_checkpoint_loads_bit_identically() {
    let r = reference();
    let dir = dir_for("untouched");
    write(&dir, &r.meta, &r.weights);
    let b = PpoAgent::load(&dir).unwrap();
    let a = &r.agent;
    assert_eq!(a.params().iter().map(|x| x.to_bits()).collect::<Vec<_>>(), b.params().iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    assert_eq!(a.optimizer(), b.optimizer());
    assert_eq!(a.obs_stats(), b.obs_stats());
    assert_eq!((a.num_updates(), a.env_steps(), a.config(), a.dims()), (b.num_updates(), b.env_steps(), b.config(), b.dims()));
    let obs = [0.3f32, -0.2, 1.5, 0.0];
    assert_eq!(a.act_deterministic(&obs).unwrap(), b.act_deterministic(&obs).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn truncated_files_are_errors(cut in any::<prop::sample::Index>(), which_file in any::<bool>()) {
        let r = reference();
        let dir = dir_for("truncate");
        if which_file {
            // Truncated weights, checksum fixed so the safetensors parser sees the cut.
            let w = &r.weights[..cut.index(r.weights.len())];
            write(&dir, &with_checksum(&r.meta, w), w);
        } else {
            // Cut before the closing parenthesis (a cut in trailing whitespace would still be valid).
            let end = r.meta.iter().rposition(|&b| b == b')').unwrap();
            write(&dir, &r.meta[..cut.index(end)], &r.weights);
        }
        prop_assert!(!load_and_act(&dir));
    }

    #[test]
    fn flipped_weight_bytes_fail_the_checksum(flips in prop::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
        let r = reference();
        let dir = dir_for("flip-checksum");
        let w = flip(&r.weights, &flips);
        prop_assume!(w != r.weights);
        write(&dir, &r.meta, &w);
        let e = PpoAgent::load(&dir).unwrap_err().to_string();
        prop_assert!(e.contains("checksum") && e.contains("weights.safetensors"), "{}", e);
    }

    #[test]
    fn flipped_bytes_past_the_checksum_never_panic(
        flips in prop::collection::vec((any::<usize>(), any::<u8>()), 1..8),
        header_only in any::<bool>(),
    ) {
        let r = reference();
        let dir = dir_for("flip-weights");
        // Aim at the JSON header (names, dtypes, shapes, offsets) half of the time.
        let header_end = 8 + u64::from_le_bytes(r.weights[..8].try_into().unwrap()) as usize;
        let flips: Vec<(usize, u8)> =
            if header_only { flips.iter().map(|&(a, x)| (a % header_end, x)).collect() } else { flips };
        let w = flip(&r.weights, &flips);
        write(&dir, &with_checksum(&r.meta, &w), &w);
        load_and_act(&dir);
    }

    #[test]
    fn mutated_agent_ron_never_panics(
        flips in prop::collection::vec((any::<usize>(), 0x20u8..0x7f), 1..6),
    ) {
        let r = reference();
        let dir = dir_for("flip-meta");
        let mut m = r.meta.clone();
        for &(at, c) in &flips {
            let i = at % m.len();
            m[i] = c;
        }
        write(&dir, &m, &r.weights);
        load_and_act(&dir);
    }
}

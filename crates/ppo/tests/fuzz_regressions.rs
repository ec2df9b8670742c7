//! Checkpoints that crashed `PpoAgent::load` under the `ppo_checkpoint` fuzz target before they
//! were fixed; each must now be an error naming the file and the field (see `fuzz/README.md`).

use std::path::PathBuf;

use ppo::checkpoint::{checkpoint_files, fnv1a, CheckpointMeta};
use ppo::{ActionSpace, Error, PpoAgent, PpoConfig};

fn saved(name: &str) -> (PathBuf, CheckpointMeta) {
    let dir = std::env::temp_dir().join(format!("ppo-fuzz-regression-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    PpoAgent::new(3, ActionSpace::diff_drive(), PpoConfig::default().hidden(vec![4]).seed(1)).unwrap().save(&dir).unwrap();
    let (m, w) = checkpoint_files(&dir);
    let mut meta: CheckpointMeta = ron::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    meta.weights_fnv1a = fnv1a(&std::fs::read(w).unwrap());
    (dir, meta)
}

/// `dims.obs_dim: 1000000000000000000` (checksum intact): `load` allocated `Vec::with_capacity` for
/// 8·10^18 parameters before looking at the tensors ("capacity overflow" panic), and a larger
/// value overflowed the parameter count. Now the count is checked against the weights file first.
#[test]
fn absurd_dims_are_an_error_before_any_allocation() {
    for obs_dim in [1_000_000_000_000_000_000usize, 5_000_000_000_000_000_000, usize::MAX, 100_000_000] {
        let (dir, mut meta) = saved(&format!("obs{obs_dim}"));
        meta.dims.obs_dim = obs_dim;
        let (m, _) = checkpoint_files(&dir);
        std::fs::write(&m, ron::to_string(&meta).unwrap()).unwrap();
        match PpoAgent::load(&dir) {
            Err(e @ Error::Checkpoint { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains("agent.ron") && msg.contains("dims"), "{msg}");
            }
            other => panic!("obs_dim {obs_dim}: expected a checkpoint error, got {:?}", other.map(|_| ())),
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

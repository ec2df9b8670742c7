//! Checkpoint and resume: a `mapless train` process killed with SIGKILL mid-run and started again
//! with `--resume` writes exactly the files of an uninterrupted run with the same seed.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use mapless::config::ExperimentConfig;
use mapless::run::run_checkpoints;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mapless-resume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An ER+MNR and an ER+CAML run on T-MAP 1, small networks' settings, a checkpoint every 4 iterations.
fn write_config(dir: &Path, resources: &Path, output: &Path) -> PathBuf {
    let text = format!(
        r#"(
    name: "resume",
    maps: ["t_map_1"],
    methods: [ErMnr, ErCaml],
    seeds: [7],
    jobs: 2,
    output: "{out}",
    data: (pre_dataset: "{res}/pre"),
    train: (
        max_iterations: 60,
        stop_when_solved: false,
        checkpoint_every: 4,
        ppo: (hidden: [32, 32], epochs: 2),
        mn: (checkpoint: "{res}/mn.safetensors", scorer: (epochs: 1, queries_per_class: 2, max_queries_per_epoch: 4)),
        caml: (checkpoint: "{res}/caml.safetensors", expert_positives: 2, adapt: (adapt_steps: 2)),
        eval: (episodes: 3),
    ),
)"#,
        out = output.display(),
        res = resources.display()
    );
    let path = dir.join(format!("{}.ron", output.file_name().unwrap().to_string_lossy()));
    std::fs::write(&path, text).unwrap();
    path
}

fn mapless() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mapless"));
    c.current_dir(env!("CARGO_MANIFEST_DIR")).env("RAYON_NUM_THREADS", "1");
    c
}

fn train(config: &Path, resume: bool) {
    let mut c = mapless();
    c.args(["train", "--config"]).arg(config);
    if resume {
        c.arg("--resume");
    }
    let out = c.output().unwrap();
    assert!(out.status.success(), "mapless train failed:\n{}", String::from_utf8_lossy(&out.stderr));
}

/// Every file of a finished run that must not depend on the interruption.
fn outputs(run: &Path) -> Vec<(String, Vec<u8>)> {
    ["metrics.csv", "iterations.csv", "policy/weights.safetensors", "potential.safetensors", "eval.ron"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(run.join(f)).unwrap_or_else(|e| panic!("{}: {e}", run.join(f).display()))))
        .collect()
}

#[test]
fn sigkill_then_resume_gives_the_uninterrupted_run() {
    let root = tmp("root");
    let res = root.join("resources");
    std::fs::create_dir_all(&res).unwrap();
    mapless::run::cache::ensure_pre_data(&res.join("pre")).unwrap();
    // Untrained (seeded) networks: this test is about the state, not about what they learnt.
    mnreward::MatchingNetwork::seeded(&mnreward::MnConfig::default()).unwrap().save(res.join("mn.safetensors")).unwrap();
    mnreward::Caml::seeded(&mnreward::CamlConfig::default()).unwrap().save(res.join("caml.safetensors")).unwrap();

    let reference = write_config(&root, &res, &root.join("reference"));
    let killed = write_config(&root, &res, &root.join("killed"));
    train(&reference, false);

    // Start the same experiment elsewhere and SIGKILL it once both runs have checkpointed twice.
    let experiment = ExperimentConfig::load(&killed).unwrap();
    let runs = experiment.runs();
    let checkpoints: Vec<_> = runs.iter().map(|r| run_checkpoints(r, &experiment.train, true)).collect();
    let mut child = mapless().args(["train", "--config"]).arg(&killed).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    loop {
        let at: Vec<usize> = checkpoints.iter().map(|c| c.latest_iteration().ok().flatten().unwrap_or(0)).collect();
        if at.iter().all(|&i| i >= 8) {
            break;
        }
        assert!(child.try_wait().unwrap().is_none(), "training ended before it could be killed (checkpoints at {at:?})");
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoints after 300 s: {at:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL: no destructor, no flush
    child.wait().unwrap();
    let unfinished: Vec<_> = runs.iter().filter(|r| !r.dir.join("summary.ron").exists()).collect();
    assert_eq!(unfinished.len(), runs.len(), "a run finished before the kill; the test would prove nothing");
    let resumed_from: Vec<usize> = checkpoints.iter().map(|c| c.latest_iteration().unwrap().unwrap()).collect();
    assert!(resumed_from.iter().all(|i| (8..60).contains(i)), "{resumed_from:?}");

    train(&killed, true);
    let reference_experiment = ExperimentConfig::load(&reference).unwrap();
    for (a, b) in reference_experiment.runs().iter().zip(&runs) {
        let (oa, ob) = (outputs(&a.dir), outputs(&b.dir));
        for ((name, x), (_, y)) in oa.iter().zip(&ob) {
            assert!(x == y, "{} differs after resuming {} from iteration {resumed_from:?}", name, b.dir.display());
        }
        assert_eq!(String::from_utf8_lossy(&oa[1].1).lines().count(), 61, "60 iterations logged");
        assert!(!b.dir.join("checkpoint").exists(), "a finished run keeps no checkpoint");
    }
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn resume_refuses_a_checkpoint_made_with_other_settings() {
    let root = tmp("mismatch");
    let config = root.join("er.ron");
    let write = |iterations: usize| {
        let text = format!(
            r#"(name: "mismatch", maps: ["t_map_1"], methods: [Er], seeds: [1], jobs: 1, output: "{}",
                train: (max_iterations: {iterations}, stop_when_solved: false, checkpoint_every: 2, ppo: (hidden: [16], epochs: 1), eval: (episodes: 1)))"#,
            root.join("out").display()
        );
        std::fs::write(&config, text).unwrap();
    };
    write(6);
    let experiment = ExperimentConfig::load(&config).unwrap();
    let spec = experiment.runs().remove(0);
    // Kill the run in-process at iteration 4 by failing the observer: the checkpoint of 4 stays.
    let stop = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        mapless::run::run_one(&spec, &experiment.train, None, false, &mut |log| assert!(log.iteration < 5, "stop"))
    }));
    assert!(stop.is_err());
    let checkpoints = run_checkpoints(&spec, &experiment.train, true);
    assert_eq!(checkpoints.latest_iteration().unwrap(), Some(4));
    write(8);
    let out = mapless().args(["train", "--resume", "--config"]).arg(&config).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("config.ron") && err.contains("other settings"), "{err}");
    // The same settings resume.
    write(6);
    let out = mapless().args(["train", "--resume", "--config"]).arg(&config).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&root).ok();
}

mod corrupted_trainer_state {
    //! Property pass: a resume from a checkpoint whose `trainer.ron` has flipped bytes is an error
    //! naming the file, or a run that continues; never a panic.
    use mapless::config::{RunSpec, TrainConfig};
    use mapless::train::{train_run_checkpointed, Checkpoints};
    use proptest::prelude::*;
    use shaping::RewardKind;
    use std::sync::OnceLock;

    fn settings(max_iterations: usize) -> TrainConfig {
        let mut s = TrainConfig { max_iterations, stop_when_solved: false, checkpoint_every: 2, ..TrainConfig::default() };
        s.ppo = s.ppo.hidden(vec![8]).epochs(1);
        s
    }

    fn spec(dir: &std::path::Path) -> RunSpec {
        RunSpec { map: "t_map_1".into(), method: RewardKind::Er, seed: 4, dir: dir.to_path_buf() }
    }

    /// A checkpoint directory at iteration 2 of an ER run (`trainer.ron` + `policy/`).
    fn reference() -> &'static std::path::PathBuf {
        static R: OnceLock<std::path::PathBuf> = OnceLock::new();
        R.get_or_init(|| {
            let dir = super::tmp("prop-reference");
            let c = Checkpoints { dir: dir.join("checkpoint"), every: 2, resume: false };
            train_run_checkpointed(&spec(&dir), &settings(3), None, &mut |_| {}, Some(&c)).unwrap();
            c.latest().unwrap().unwrap()
        })
    }

    fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap().flatten() {
            if e.path().is_dir() {
                copy_dir(&e.path(), &to.join(e.file_name()));
            } else {
                std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
            }
        }
    }

    /// With `MAPLESS_FUZZ_SEEDS=DIR`, writes the reference `trainer.ron` as a seed of the
    /// `run_checkpoint` fuzz target (flags bit 1 set: the input is a trainer state).
    /// On demand: `MAPLESS_FUZZ_SEEDS=fuzz/corpus/run_checkpoint cargo test --release --test resume -- --ignored`.
    #[test]
    #[ignore = "writes a fuzz seed; run on demand with MAPLESS_FUZZ_SEEDS=DIR and --ignored"]
    fn write_fuzz_seed_when_asked() {
        let dir = std::env::var_os("MAPLESS_FUZZ_SEEDS").expect("set MAPLESS_FUZZ_SEEDS to the corpus directory");
        let mut seed = vec![2u8];
        seed.extend(std::fs::read(reference().join(mapless::train::TRAINER_STATE)).unwrap());
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(std::path::Path::new(&dir).join("trainer_state"), seed).unwrap();
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 32, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn flipped_trainer_state_never_panics(flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4)) {
            let saved = reference();
            let dir = super::tmp("prop-case");
            copy_dir(saved, &dir.join("checkpoint/iter_000002"));
            std::fs::write(dir.join("checkpoint/latest"), "iter_000002").unwrap();
            let path = dir.join("checkpoint/iter_000002/trainer.ron");
            let mut bytes = std::fs::read(&path).unwrap();
            for (i, b) in flips {
                let k = i.index(bytes.len());
                bytes[k] = b;
            }
            std::fs::write(&path, &bytes).unwrap();
            let c = Checkpoints { dir: dir.join("checkpoint"), every: 2, resume: true };
            if let Err(e) = train_run_checkpointed(&spec(&dir), &settings(3), None, &mut |_| {}, Some(&c)) {
                prop_assert!(e.to_string().contains("trainer.ron"), "{}", e);
            }
            std::fs::remove_dir_all(&dir).ok();
        }
    }
}

#[test]
fn a_run_trained_again_keeps_nothing_a_killed_write_left() {
    let root = tmp("interrupted_write");
    let config = root.join("er.ron");
    let text = format!(
        r#"(name: "interrupted_write", maps: ["t_map_1"], methods: [Er], seeds: [1], jobs: 1, output: "{}",
            train: (max_iterations: 4, stop_when_solved: false, ppo: (hidden: [16], epochs: 1), eval: (episodes: 1)))"#,
        root.join("out").display()
    );
    std::fs::write(&config, text).unwrap();
    let experiment = ExperimentConfig::load(&config).unwrap();
    let spec = experiment.runs().remove(0);
    // What a trainer killed between an atomic write's temp file and its rename leaves (the cluster's
    // killed-driver test met one beside the run's summary.ron), and two files that only look alike.
    // The last of the strays is named as the writers named them before atomic_output.
    let stray =
        [spec.dir.join(".summary.tmp-W2P4Sw.ron"), spec.dir.join("policy/.weights.tmp-a1B2c3.safetensors"), spec.dir.join(".tmpW2P4Sw")];
    let kept = [spec.dir.join(".tmpnotes.txt"), spec.dir.join("tmpW2P4Sw"), spec.dir.join(".notes.tmp-.txt")];
    for f in stray.iter().chain(&kept) {
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
        std::fs::write(f, "(\n    spec: (").unwrap();
    }
    mapless::run::run_one(&spec, &experiment.train, None, false, &mut |_| {}).unwrap();
    assert!(spec.dir.join("summary.ron").exists());
    for f in &stray {
        assert!(!f.exists(), "{} is left beside the finished run", f.display());
    }
    for f in &kept {
        assert!(f.exists(), "{} is not a temp file of ours and must stay", f.display());
    }
    std::fs::remove_dir_all(&root).ok();
}

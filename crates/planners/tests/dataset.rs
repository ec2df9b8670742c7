//! The Pre-data set: collection invariants, save/load round trip, determinism, and clear errors
//! for bad files and impossible quotas. Small configs keep it fast.

use std::path::PathBuf;

use navsim::Outcome;
use planners::dataset::{self, CollectConfig, Driver, PreDataset, FORMAT_VERSION};
use planners::Error;

fn small() -> CollectConfig {
    CollectConfig {
        maps: vec!["pre_map_1".into(), "pre_map_3".into()],
        positives_per_map: 4,
        negatives_per_map: 4,
        ..CollectConfig::default()
    }
}

fn dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("dataset-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn collected_trajectories_have_the_documented_layout() {
    let config = small();
    let data = dataset::collect(&config, &|_| {}).unwrap();
    assert_eq!(data.trajectories.len(), 16);
    assert_eq!((data.positives(), data.negatives()), (8, 8));
    assert_eq!(data.manifest.beams, 90);
    for (c, name) in data.manifest.maps.iter().zip(&config.maps) {
        assert_eq!(&c.map, name);
        assert_eq!((c.positives, c.negatives), (4, 4));
    }
    for t in &data.trajectories {
        let steps = t.steps();
        assert!((1..=200).contains(&steps));
        assert_eq!(t.meta.steps, steps);
        assert_eq!(t.observations(), steps + 1, "s_0 … s_T");
        assert_eq!(t.scans.len(), (steps + 1) * 90);
        assert_eq!(t.poses.len(), (steps + 1) * 3);
        // Labels come from the outcome.
        assert_eq!(t.success(), t.meta.outcome == Outcome::Arrived);
        assert_ne!(t.meta.outcome, Outcome::Running);
        if t.meta.outcome == Outcome::TimedOut {
            assert_eq!(steps, 200);
        }
        // s_0 is the task: start pose and the goal distance from it, at least min_distance.
        let (gx, gy) = t.meta.goal;
        let d0 = ((gx - t.meta.start.x).powi(2) + (gy - t.meta.start.y).powi(2)).sqrt();
        assert!((t.goal_distance[0] - d0).abs() < 1e-4);
        assert!(d0 >= config.min_distance);
        assert_eq!(&t.poses[..3], &[t.meta.start.x, t.meta.start.y, t.meta.start.theta]);
        // The final observation shows the outcome.
        let last = *t.goal_distance.last().unwrap();
        match t.meta.outcome {
            Outcome::Arrived => assert!(last < 0.5),
            Outcome::Collided => assert!(t.scans[steps * 90..].iter().any(|&r| r < 0.2) || last >= 0.5),
            _ => {}
        }
        let (scans, extras, len) = t.features(false);
        assert_eq!((scans.len(), extras.len(), len), (steps * 90, steps * 2, steps));
        assert_eq!(t.features(true).2, steps + 1);
    }
    assert!(data.trajectories.iter().any(|t| t.meta.driver == Driver::Expert && t.success()));
    assert!(data.trajectories.iter().any(|t| t.meta.driver == Driver::Random && !t.success()));
}

#[test]
fn round_trip_and_same_seed_same_bytes() {
    let d = dir("roundtrip");
    let mut a = dataset::collect(&small(), &|_| {}).unwrap();
    let (ma, ta) = a.save(d.join("a")).unwrap();
    let back = PreDataset::load(d.join("a")).unwrap();
    assert_eq!(back, a);
    assert_eq!(back.manifest.format_version, FORMAT_VERSION);

    // Same config, single thread: byte-identical files (the file name inside the manifest aside).
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut b = pool.install(|| dataset::collect(&small(), &|_| {})).unwrap();
    let (mb, tb) = b.save(d.join("b")).unwrap();
    assert_eq!(std::fs::read(&ta).unwrap(), std::fs::read(&tb).unwrap());
    let text_a = std::fs::read_to_string(&ma).unwrap();
    let text_b = std::fs::read_to_string(&mb).unwrap().replace("b.safetensors", "a.safetensors");
    assert_eq!(text_a, text_b);
    // The atomic writes leave no temporary files behind.
    let mut names: Vec<String> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["a.ron", "a.safetensors", "b.ron", "b.safetensors"]);

    // Another seed gives other tasks.
    let c = dataset::collect(&CollectConfig { seed: 7, ..small() }, &|_| {}).unwrap();
    assert_ne!(c.trajectories[0].meta.seed, a.trajectories[0].meta.seed);
}

/// Rewrites the tensor file with `edit` applied to its tensors and fixes the manifest checksum,
/// so the loader's tensor checks (not the checksum) are what fails.
fn rewrite_tensors(prefix: &std::path::Path, edit: impl Fn(&mut Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)>)) {
    let (manifest_path, tensors_path) = dataset::paths(prefix);
    let bytes = std::fs::read(&tensors_path).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut tensors: Vec<_> = st.tensors().into_iter().map(|(n, v)| (n, v.dtype(), v.shape().to_vec(), v.data().to_vec())).collect();
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    edit(&mut tensors);
    let views: Vec<_> =
        tensors.iter().map(|(n, d, s, b)| (n.clone(), safetensors::tensor::TensorView::new(*d, s.clone(), b).unwrap())).collect();
    let new = safetensors::tensor::serialize(views, None).unwrap();
    let text = std::fs::read_to_string(&manifest_path).unwrap();
    let old_sum = text.lines().find(|l| l.contains("tensors_checksum")).unwrap().split('"').nth(1).unwrap().to_string();
    std::fs::write(&tensors_path, &new).unwrap();
    std::fs::write(&manifest_path, text.replace(&old_sum, &fnv1a_reference(&new))).unwrap();
}

/// FNV-1a 64 written out (offset basis 0xcbf29ce484222325, prime 0x100000001b3): the hand
/// implementation the data set's checksum had before it used the `fnv` crate.
fn fnv1a_reference(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[test]
fn the_checksum_is_fnv1a_64() {
    // Published FNV-1a 64 test vectors.
    for (input, expected) in [(&b""[..], "cbf29ce484222325"), (b"a", "af63dc4c8601ec8c"), (b"foobar", "85944171f73967e8")] {
        assert_eq!(dataset::tensors_checksum(input), expected, "{input:?}");
    }
    // And the hand-written fold on bytes of every value, at every length up to 600.
    let bytes: Vec<u8> = (0..600u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
    for n in 0..bytes.len() {
        assert_eq!(dataset::tensors_checksum(&bytes[..n]), fnv1a_reference(&bytes[..n]), "length {n}");
    }
}

#[test]
fn bad_files_give_clear_errors() {
    let d = dir("bad");
    let config = CollectConfig { maps: vec!["pre_map_2".into()], positives_per_map: 2, negatives_per_map: 2, ..CollectConfig::default() };
    let data = dataset::collect(&config, &|_| {}).unwrap();
    let fresh = |name: &str| {
        let p = d.join(name);
        data.clone().save(&p).unwrap();
        p
    };

    // Missing files.
    let err = PreDataset::load(d.join("nothing")).unwrap_err();
    assert!(matches!(err, Error::Io { .. }) && err.to_string().contains("nothing.ron"), "{err}");

    // Wrong version.
    let p = fresh("version");
    let (m, _) = dataset::paths(&p);
    let text = std::fs::read_to_string(&m).unwrap();
    std::fs::write(&m, text.replacen(&format!("format_version: {FORMAT_VERSION}"), "format_version: 99", 1)).unwrap();
    let err = PreDataset::load(&p).unwrap_err();
    assert!(matches!(err, Error::Version { found: 99, .. }), "{err}");
    assert!(err.to_string().contains("version.ron"), "{err}");

    // Malformed manifest.
    std::fs::write(&m, "(format_version: 1, beams: ").unwrap();
    let err = PreDataset::load(&p).unwrap_err();
    assert!(matches!(err, Error::Manifest { .. }), "{err}");

    // Corrupt tensor bytes: caught by the checksum, naming the tensor file.
    let p = fresh("corrupt");
    let (_, t2) = dataset::paths(&p);
    let mut bytes = std::fs::read(&t2).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0xff;
    std::fs::write(&t2, &bytes).unwrap();
    let err = PreDataset::load(&p).unwrap_err();
    assert!(matches!(err, Error::Checksum { .. }) && err.to_string().contains("corrupt.safetensors"), "{err}");
    // Truncated: checksum too.
    std::fs::write(&t2, &bytes[..10]).unwrap();
    assert!(matches!(PreDataset::load(&p).unwrap_err(), Error::Checksum { .. }));

    // A missing tensor (checksum fixed so the structural check is reached).
    let p = fresh("missing");
    rewrite_tensors(&p, |ts| ts.retain(|(n, ..)| n != "goal_bearing"));
    let err = PreDataset::load(&p).unwrap_err();
    assert!(matches!(&err, Error::MissingTensor { tensor, .. } if tensor == "goal_bearing"), "{err}");

    // A shape mismatch: scans with one beam fewer.
    let p = fresh("shape");
    rewrite_tensors(&p, |ts| {
        let s = ts.iter_mut().find(|(n, ..)| n == "scans").unwrap();
        let (rows, beams) = (s.2[0], s.2[1]);
        s.2 = vec![rows, beams - 1];
        s.3.truncate(rows * (beams - 1) * 4);
    });
    let err = PreDataset::load(&p).unwrap_err();
    assert!(matches!(&err, Error::Shape { tensor, .. } if tensor == "scans"), "{err}");
    assert!(err.to_string().contains("shape.safetensors"), "{err}");

    // Wrong dtype.
    let p = fresh("dtype");
    rewrite_tensors(&p, |ts| {
        let s = ts.iter_mut().find(|(n, ..)| n == "obs_offsets").unwrap();
        s.1 = safetensors::Dtype::F64;
    });
    let err = PreDataset::load(&p).unwrap_err();
    assert!(matches!(&err, Error::Dtype { tensor, .. } if tensor == "obs_offsets"), "{err}");

    // Offsets that disagree with the manifest.
    let p = fresh("offsets");
    rewrite_tensors(&p, |ts| {
        let s = ts.iter_mut().find(|(n, ..)| n == "action_offsets").unwrap();
        let mut v: Vec<i64> = s.3.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect();
        v[1] += 1;
        s.3 = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    });
    let err = PreDataset::load(&p).unwrap_err();
    assert!(matches!(err, Error::Inconsistent { .. }), "{err}");
}

#[test]
fn impossible_quotas_stop_with_an_error() {
    // Start and goal 3 m from every obstacle cannot exist on an 8 m × 5 m map: every task is
    // skipped as infeasible, and the collector stops after the attempt bound.
    let config = CollectConfig { maps: vec!["pre_map_1".into()], clearance: 3.0, max_attempts_per_map: 5, ..CollectConfig::default() };
    let err = dataset::collect(&config, &|_| {}).unwrap_err();
    assert!(matches!(err, Error::Quota { attempts: 5, positives: 0, .. }), "{err}");
    assert!(err.to_string().contains("pre_map_1"), "{err}");

    // Quotas larger than the attempt bound allows.
    let config = CollectConfig { maps: vec!["pre_map_2".into()], max_attempts_per_map: 10, ..CollectConfig::default() };
    assert!(matches!(dataset::collect(&config, &|_| {}), Err(Error::Quota { .. })));

    // Bad config and unknown maps are errors, not panics.
    let config = CollectConfig { maps: vec!["no_such_map".into()], ..small() };
    assert!(matches!(dataset::collect(&config, &|_| {}), Err(Error::Sim(_))));
    let config = CollectConfig { min_distance: f32::NAN, ..small() };
    assert!(matches!(dataset::collect(&config, &|_| {}), Err(Error::InvalidConfig { field: "collect.min_distance", .. })));
}

#[test]
fn expert_evaluation_counts_outcomes() {
    let e = dataset::evaluate_expert("pre_map_4", 20, 1, &CollectConfig::default()).unwrap();
    assert_eq!(e.tasks, 20);
    assert_eq!(e.arrived + e.collided + e.timed_out + e.infeasible, 20);
    assert!(e.success_rate() >= 0.9, "{e:?}");
    let d = dataset::evaluate_expert("dynamic_map", 4, 1, &CollectConfig::default()).unwrap();
    assert_eq!(d.tasks, 4);
    // The fixed task at four random obstacle phases: every run counted, the mover predicted.
    assert_eq!((d.arrived + d.collided + d.timed_out + d.infeasible, d.infeasible), (4, 0), "{d:?}");
    assert!(d.success_rate() >= 0.75, "{d:?}");
    assert!(d.mean_steps > 0.0, "{d:?}");
}

/// The default Pre-data set (5 Pre-MAPs × 60 + 60, seed 2020) is pinned by its tensor
/// checksum: any change to the simulator, the planners or the file format that alters one byte
/// of the data fails here.
#[test]
fn the_default_pre_data_set_is_unchanged() {
    let d = dir("default");
    let mut data = dataset::collect(&CollectConfig::default(), &|_| {}).unwrap();
    assert_eq!((data.positives(), data.negatives()), (300, 300));
    let (_, tensors) = data.save(d.join("pre_dataset")).unwrap();
    assert_eq!(data.manifest.tensors_checksum, "e8300b8df159ce59");
    assert_eq!(dataset::tensors_checksum(&std::fs::read(tensors).unwrap()), "e8300b8df159ce59");
}

//! The kernels against candle autograd on the same weights: loss, accuracy, every gradient, and
//! online embeddings.

use candle_core::Tensor;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::caml::Caml;
use crate::config::{CamlConfig, EncoderConfig, HistoryMode, MnConfig};
use crate::data::{synthetic_dataset, Sample};
use crate::encoder::OnlineEncoder;
use crate::mn::MatchingNetwork;
use crate::train::{episodes_loss, mn_loss_and_grads, sample_episode, sample_pooled_episodes};

/// `max |a − b| / max |b|`, the error of `a` relative to the reference `b`'s scale.
fn rel_err(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0f32, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(b).fold(0f32, |m, (x, y)| m.max((x - y).abs()));
    if scale == 0.0 {
        worst
    } else {
        worst / scale
    }
}

fn candle_grads(params: &crate::nn::Params, loss: &Tensor) -> Vec<Vec<f32>> {
    let store = loss.backward().unwrap();
    params
        .iter()
        .map(|(name, t)| {
            let g = store.get(t).unwrap_or_else(|| panic!("candle has no gradient for {name}"));
            g.flatten_all().unwrap().to_vec1::<f32>().unwrap()
        })
        .collect()
}

fn check_mn(history: HistoryMode, pooled: bool) {
    let mut cfg = MnConfig::default();
    cfg.encoder.history = history;
    let model = MatchingNetwork::seeded(&cfg).unwrap();
    let data = synthetic_dataset(2, 30, (20, 60), cfg.encoder.n_beams, 5);
    let (pos, neg) = data.class_indices(|_| true);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let eps = if pooled {
        sample_pooled_episodes(&data.trajectories, &pos, &neg, 20, 5, 26, 3, &mut rng).unwrap()
    } else {
        vec![sample_episode(&data.trajectories, &pos, &neg, 20, 5, &mut rng).unwrap()]
    };
    let (loss, acc) = episodes_loss(&model, &data.trajectories, &eps).unwrap();
    let want = candle_grads(model.params(), &loss);
    let mut ws = Workspace::default();
    let (l, a, got) = mn_loss_and_grads(&model, &data.trajectories, &eps, &mut ws).unwrap();
    let lc = loss.to_scalar::<f32>().unwrap();
    assert!(((l - lc) / lc).abs() < 1e-4, "{history:?}: loss {l} vs candle {lc}");
    assert_eq!(a, acc, "{history:?}: accuracy");
    for ((name, _), (g, w)) in model.params().iter().zip(got.iter().zip(&want)) {
        let e = rel_err(g, w);
        assert!(e < 1e-4, "{history:?} pooled={pooled}: gradient of {name} differs from candle by {e:e} (relative)");
        assert!(w.iter().any(|v| *v != 0.0), "{name}: the reference gradient is all zero, the check would be empty");
    }
    // A second call on the reused workspace gives the same bits (no stale buffer leaks in).
    let (l2, _, again) = mn_loss_and_grads(&model, &data.trajectories, &eps, &mut ws).unwrap();
    assert_eq!(l2.to_bits(), l.to_bits());
    assert!(again.iter().zip(&got).all(|(x, y)| x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits())));
}

#[test]
fn mn_gradients_match_candle_in_window_mode() {
    check_mn(HistoryMode::Window, false);
    check_mn(HistoryMode::Window, true);
}

#[test]
fn mn_gradients_match_candle_in_episode_mode() {
    check_mn(HistoryMode::Episode, false);
    check_mn(HistoryMode::Episode, true);
}

#[test]
fn caml_gradients_match_candle() {
    for history in [HistoryMode::Window, HistoryMode::Episode] {
        let mut cfg = CamlConfig::default();
        cfg.encoder.history = history;
        let caml = Caml::seeded(&cfg).unwrap();
        let data = synthetic_dataset(1, 8, (10, 40), cfg.encoder.n_beams, 2);
        let samples: Vec<Sample> = (0..data.len()).map(|i| Sample { traj: i, t: (i * 7) % data.trajectories[i].len }).collect();
        let y: Vec<f32> = data.trajectories.iter().map(|t| f32::from(u8::from(t.success))).collect();
        let (loss, acc) = crate::caml::bce(&caml.logits(&data.trajectories, &samples).unwrap(), &y).unwrap();
        let want = candle_grads(caml.params(), &loss);
        let flat = caml.flat().unwrap();
        let packed = caml.encoder().pack(&data.trajectories, &samples).unwrap();
        let (l, a, got) = flat.loss_and_grads(&packed, &y, &mut Workspace::default()).unwrap();
        let lc = loss.to_scalar::<f32>().unwrap();
        assert!(((l - lc) / lc).abs() < 1e-4, "{history:?}: loss {l} vs candle {lc}");
        assert_eq!(a, acc);
        for ((name, _), (g, w)) in caml.params().iter().zip(got.iter().zip(&want)) {
            let e = rel_err(g, w);
            assert!(e < 1e-4, "{history:?}: gradient of {name} differs from candle by {e:e} (relative)");
        }
    }
}

#[test]
fn kernel_embeddings_match_candle_offline_and_online() {
    for history in [HistoryMode::Window, HistoryMode::Episode] {
        let enc_cfg = EncoderConfig { history, ..EncoderConfig::default() };
        let model = MatchingNetwork::seeded(&MnConfig { encoder: enc_cfg.clone(), ..MnConfig::default() }).unwrap();
        let enc = model.encoder();
        let data = synthetic_dataset(1, 3, (30, 50), enc_cfg.n_beams, 8);
        let samples: Vec<Sample> = (0..data.len()).flat_map(|i| [0, 13, 29].map(|t| Sample { traj: i, t })).collect();
        let want = enc.encode_samples(&data.trajectories, &samples).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let got = enc.embed_kernels(&data.trajectories, &samples).unwrap();
        assert!(rel_err(&got, &want) < 1e-5, "{history:?}: offline embeddings differ by {}", rel_err(&got, &want));
        // two envs, fed the first two trajectories step by step
        let (mut fast, mut reference) = (OnlineEncoder::new(2), OnlineEncoder::with_candle(2));
        let (a, b) = (&data.trajectories[0], &data.trajectories[1]);
        let (nb, ne) = (enc_cfg.n_beams, enc_cfg.n_extra);
        for t in 0..30 {
            let scans = [&a.scans[t * nb..(t + 1) * nb], &b.scans[t * nb..(t + 1) * nb]].concat();
            let extras = [&a.extras[t * ne..(t + 1) * ne], &b.extras[t * ne..(t + 1) * ne]].concat();
            let (x, y) = (fast.step(enc, &scans, &extras).unwrap(), reference.step(enc, &scans, &extras).unwrap());
            assert!(rel_err(&x, &y) < 1e-5, "{history:?} step {t}: online embeddings differ by {}", rel_err(&x, &y));
            if t == 17 {
                fast.rebuild(enc).unwrap();
                reference.rebuild(enc).unwrap();
            }
        }
    }
}

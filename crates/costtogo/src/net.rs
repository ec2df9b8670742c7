//! The network: candle layers for training, plain `f32` slices for scoring every env step, and
//! the checkpoint (safetensors weights, the RON config beside them).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{Linear, Module, VarBuilder, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::CostToGoConfig;
use crate::data::{write_features, MIN_DISTANCE};
use crate::error::{Error, Result};

/// The config file beside a weights file: the same path with the extension `ron`.
pub fn config_path(weights: &Path) -> PathBuf {
    weights.with_extension("ron")
}

/// The tensor names of layer `i`, in the order they are saved.
fn layer_names(i: usize) -> [String; 2] {
    [format!("l{i}.weight"), format!("l{i}.bias")]
}

/// ln(1 + eˣ) without overflow.
fn softplus(x: f32) -> f32 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// The trainable network: tanh hidden layers, a linear output, softplus, so the predicted log
/// detour ln(d_geo / d) is never negative.
pub struct CostToGoNet {
    config: CostToGoConfig,
    layers: Vec<Linear>,
}

impl CostToGoNet {
    /// Builds the layers from `vb` (tensors `l{i}.weight` `[out, in]` and `l{i}.bias` `[out]`).
    pub fn new(config: &CostToGoConfig, vb: VarBuilder) -> Result<Self> {
        config.validate()?;
        let widths = config.widths();
        let layers = widths
            .windows(2)
            .enumerate()
            .map(|(i, w)| candle_nn::linear(w[0], w[1], vb.pp(format!("l{i}"))))
            .collect::<candle_core::Result<_>>()?;
        Ok(CostToGoNet { config: config.clone(), layers })
    }

    /// A fresh network and its variables, drawn from `ChaCha8Rng::seed_from_u64(seed)` as
    /// PyTorch's `U(−1/√fan_in, 1/√fan_in)` (candle's own initialisation cannot be seeded).
    pub fn seeded(config: &CostToGoConfig, seed: u64) -> Result<(Self, VarMap)> {
        config.validate()?;
        let varmap = VarMap::new();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        {
            let mut data = varmap.data().lock().expect("a fresh VarMap is not poisoned");
            for (i, w) in config.widths().windows(2).enumerate() {
                let bound = 1.0 / (w[0] as f32).sqrt();
                let [wn, bn] = layer_names(i);
                for (name, shape) in [(wn, vec![w[1], w[0]]), (bn, vec![w[1]])] {
                    let n: usize = shape.iter().product();
                    let values: Vec<f32> = (0..n).map(|_| rng.random_range(-bound..bound)).collect();
                    data.insert(name, Var::from_tensor(&Tensor::from_vec(values, shape, &Device::Cpu)?)?);
                }
            }
        }
        let net = CostToGoNet::new(config, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu))?;
        Ok((net, varmap))
    }

    /// The config the network was built for.
    pub fn config(&self) -> &CostToGoConfig {
        &self.config
    }

    /// The predicted log detour `[n, 1]` of features `[n, input_len]`.
    pub fn forward(&self, features: &Tensor) -> Result<Tensor> {
        let mut x = features.clone();
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(&x)?;
            x = if i < last { x.tanh()? } else { softplus_tensor(&x)? };
        }
        Ok(x)
    }

    /// The named tensors, in save order.
    fn tensors(&self) -> Vec<(String, Tensor)> {
        self.layers
            .iter()
            .enumerate()
            .flat_map(|(i, l)| {
                let [wn, bn] = layer_names(i);
                [(wn, l.weight().clone()), (bn, l.bias().expect("every layer has a bias").clone())]
            })
            .collect()
    }

    /// Writes the weights to `weights` (safetensors) and the config to [`config_path`], each
    /// atomically (a temp file in the same directory, fsync, rename): a crash leaves the old file
    /// or the new one, never a torn one.
    pub fn save(&self, weights: &Path) -> Result<()> {
        let tensors = self.tensors();
        let bytes = safetensors::serialize(tensors.iter().map(|(n, t)| (n.as_str(), t)), None)
            .map_err(|e| Error::Checkpoint { file: weights.to_path_buf(), msg: format!("serialise: {e}") })?;
        let ron = ron::ser::to_string_pretty(&self.config, ron::ser::PrettyConfig::default())
            .map_err(|e| Error::Checkpoint { file: config_path(weights), msg: format!("serialise config: {e}") })?;
        write_atomic(weights, &bytes)?;
        write_atomic(&config_path(weights), ron.as_bytes())
    }

    /// Loads a checkpoint written by [`CostToGoNet::save`]. A missing or unreadable file, a config
    /// out of range, a missing, extra, misshapen or non-f32 tensor, or a non-finite weight is an
    /// error naming the file and the field or tensor.
    pub fn load(weights: &Path) -> Result<Self> {
        let cp = config_path(weights);
        let text = std::fs::read_to_string(&cp).map_err(|e| Error::Io { file: cp.clone(), source: e })?;
        let config: CostToGoConfig =
            ron::from_str(&text).map_err(|e| Error::Checkpoint { file: cp.clone(), msg: format!("config: {e}") })?;
        config.validate().map_err(|e| Error::Checkpoint { file: cp.clone(), msg: e.to_string() })?;
        let bytes = std::fs::read(weights).map_err(|e| Error::Io { file: weights.to_path_buf(), source: e })?;
        let bad = |msg: String| Error::Checkpoint { file: weights.to_path_buf(), msg };
        // A config far larger than the file can hold is a mixed-up pair, not a model to allocate.
        if config.parameter_count().saturating_mul(4) > bytes.len() {
            return Err(bad(format!(
                "the config in {} asks for {} parameters, more than the file holds",
                cp.display(),
                config.parameter_count()
            )));
        }
        let file = safetensors::SafeTensors::deserialize(&bytes).map_err(|e| bad(format!("not a safetensors file: {e}")))?;
        let mut tensors = HashMap::new();
        for (i, w) in config.widths().windows(2).enumerate() {
            for (name, shape) in layer_names(i).into_iter().zip([vec![w[1], w[0]], vec![w[1]]]) {
                let view = file.tensor(&name).map_err(|_| bad(format!("tensor `{name}` is missing")))?;
                if view.dtype() != safetensors::Dtype::F32 {
                    return Err(bad(format!("tensor `{name}` is {:?}, not F32", view.dtype())));
                }
                if view.shape() != shape.as_slice() {
                    return Err(bad(format!("tensor `{name}` has shape {:?}, the config needs {shape:?}", view.shape())));
                }
                let values: Vec<f32> = view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
                if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                    return Err(bad(format!("tensor `{name}` holds a non-finite value at flat index {k}")));
                }
                tensors.insert(name, Tensor::from_vec(values, shape, &Device::Cpu)?);
            }
        }
        if let Some(extra) = file.names().into_iter().find(|n| !tensors.contains_key(*n)) {
            return Err(bad(format!("unexpected tensor `{extra}` (the config has {} layers)", config.hidden.len() + 1)));
        }
        CostToGoNet::new(&config, VarBuilder::from_tensors(tensors, DType::F32, &Device::Cpu))
    }
}

/// ln(1 + eˣ) on a tensor, stable for large |x|: max(x, 0) + ln(1 + e^−|x|).
fn softplus_tensor(x: &Tensor) -> candle_core::Result<Tensor> {
    x.relu()?.add(&x.abs()?.neg()?.exp()?.affine(1.0, 1.0)?.log()?)
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_output::write_bytes(path, bytes).map_err(|e| Error::Io { file: path.to_path_buf(), source: e })
}

/// The network for scoring: its weights as plain vectors, one observation at a time, no
/// allocation per call beyond two small buffers (a candle call costs microseconds of overhead
/// per operation, more than this network's 29k multiply-adds).
#[derive(Debug, Clone)]
pub struct CostToGo {
    config: CostToGoConfig,
    /// `(weight transposed [in × out] row-major, bias [out])` per layer: the layout [`accumulate`] reads.
    layers: Vec<(Vec<f32>, Vec<f32>)>,
}

impl CostToGo {
    /// Copies `net`'s weights.
    pub fn from_net(net: &CostToGoNet) -> Result<Self> {
        let layers = net
            .layers
            .iter()
            .map(|l| Ok((l.weight().t()?.flatten_all()?.to_vec1::<f32>()?, l.bias().expect("every layer has a bias").to_vec1::<f32>()?)))
            .collect::<Result<_>>()?;
        Ok(CostToGo { config: net.config.clone(), layers })
    }

    /// Loads a checkpoint (see [`CostToGoNet::load`]).
    pub fn load(weights: &Path) -> Result<Self> {
        CostToGo::from_net(&CostToGoNet::load(weights)?)
    }

    /// The config the network was trained for.
    pub fn config(&self) -> &CostToGoConfig {
        &self.config
    }

    /// The predicted log detour ln(d_geo / d) ≥ 0 of one feature vector.
    pub fn log_detour(&self, features: &[f32]) -> Result<f32> {
        if features.len() != self.config.input_len() {
            return Err(Error::Shape { what: "features", expected: self.config.input_len(), got: features.len() });
        }
        let mut x = features.to_vec();
        let last = self.layers.len() - 1;
        for (i, (wt, b)) in self.layers.iter().enumerate() {
            // Each output is bias + (((−0 + w₀x₀) + w₁x₁) + …), the order of `Iterator::sum`; the
            // outputs' sums run side by side instead of one after another (each a chain of dependent
            // additions), so the bits are the one-at-a-time sums'.
            let mut sums = vec![-0.0f32; b.len()];
            accumulate(wt, &x, &mut sums);
            x = b.iter().zip(sums).map(|(bias, sum)| bias + sum).collect();
            if i < last {
                exact_tanh::tanh_lanes(&mut x); // glibc's tanhf bit for bit, 16 or 8 lanes at a time
            }
        }
        Ok(softplus(x[0]))
    }

    /// The predicted geodesic distance to the goal (m) from one observation: d·e^ŷ, so it is
    /// never shorter than the straight line and is 0 at the goal.
    pub fn distance(&self, scan: &[f32], goal_distance: f32, goal_bearing: f32) -> Result<f32> {
        let mut features = vec![0.0; self.config.input_len()];
        write_features(&self.config, scan, goal_distance, goal_bearing, &mut features)?;
        let d = goal_distance.max(0.0);
        Ok(if d < MIN_DISTANCE { d } else { d * self.log_detour(&features)?.exp() })
    }
}

/// `sums[j] += Σ_i x[i]·wt[i][j]`, i in order, each product rounded before its sum (no FMA), in
/// eight lanes where the CPU has AVX2: the same operations per output as a sequential dot product.
fn accumulate(wt: &[f32], x: &[f32], sums: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above.
        unsafe { accumulate_avx2(wt, x, sums) };
        return;
    }
    accumulate_portable(wt, x, sums);
}

#[inline(always)]
fn accumulate_portable(wt: &[f32], x: &[f32], sums: &mut [f32]) {
    let n_out = sums.len();
    for (&xi, row) in x.iter().zip(wt.chunks_exact(n_out)) {
        for (s, &w) in sums.iter_mut().zip(row) {
            *s += w * xi;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
// SAFETY (for callers): only called after `is_x86_feature_detected!("avx2")`.
unsafe fn accumulate_avx2(wt: &[f32], x: &[f32], sums: &mut [f32]) {
    accumulate_portable(wt, x, sums);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scorer before its sums ran side by side: one output's dot product after another, on the
    /// network's own `[out × in]` weights.
    fn one_at_a_time(net: &CostToGoNet, features: &[f32]) -> f32 {
        let layers: Vec<(Vec<f32>, Vec<f32>)> = net
            .layers
            .iter()
            .map(|l| (l.weight().flatten_all().unwrap().to_vec1().unwrap(), l.bias().unwrap().to_vec1().unwrap()))
            .collect();
        let mut x = features.to_vec();
        let last = layers.len() - 1;
        for (i, (w, b)) in layers.iter().enumerate() {
            let n_in = x.len();
            let y: Vec<f32> =
                b.iter().zip(w.chunks_exact(n_in)).map(|(bias, row)| bias + row.iter().zip(&x).map(|(a, v)| a * v).sum::<f32>()).collect();
            x = if i < last { y.into_iter().map(f32::tanh).collect() } else { y };
        }
        softplus(x[0])
    }

    #[test]
    fn the_side_by_side_sums_give_the_one_at_a_time_bits() {
        let config = CostToGoConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for seed in 0..4 {
            let (net, _) = CostToGoNet::seeded(&config, seed).unwrap();
            let c = CostToGo::from_net(&net).unwrap();
            for k in 0..200 {
                // zeros (signed), and values across the features' range
                let features: Vec<f32> = (0..config.input_len())
                    .map(|i| match (k + i) % 7 {
                        0 => 0.0,
                        1 => -0.0,
                        _ => rng.random_range(-3.0f32..3.0),
                    })
                    .collect();
                assert_eq!(c.log_detour(&features).unwrap().to_bits(), one_at_a_time(&net, &features).to_bits(), "seed {seed}, draw {k}");
            }
        }
    }
}

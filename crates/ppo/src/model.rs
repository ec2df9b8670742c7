//! The actor-critic MLPs (candle-nn style) and their deterministic orthogonal initialisation.
//!
//! Fig. 7 of the paper: fully connected layers with ReLU; the input is s_t (plus a_{t−1}, see
//! [`crate::env::WithPrevAction`]), the output the Gaussian mean of (v, ω). As in CleanRL the
//! actor and the critic are separate MLPs and log σ is a state-independent parameter.

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{Linear, Module, VarBuilder, VarMap};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::limits::{MAX_LAYERS, MAX_PARAMETERS, MAX_WIDTH};
use crate::{Error, Result};

/// The hidden layers' nonlinearity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// max(0, x): the paper's Fig. 7 and CleanRL's default.
    #[default]
    Relu,
    /// tanh(x): Stable-Baselines3's default for PPO's `MlpPolicy`.
    Tanh,
}

impl Activation {
    /// The activation of a pre-activation value.
    #[inline]
    pub fn apply(self, x: f32) -> f32 {
        match self {
            Activation::Relu => x.max(0.0),
            Activation::Tanh => crate::tanh::tanh(x),
        }
    }

    /// The activation of every value of `xs`, in place (tanh eight lanes at a time).
    #[inline]
    pub fn apply_in_place(self, xs: &mut [f32]) {
        match self {
            Activation::Relu => xs.iter_mut().for_each(|v| *v = v.max(0.0)),
            Activation::Tanh => crate::tanh::tanh_lanes(xs),
        }
    }

    /// Its derivative, written in terms of the activation's output `y`.
    #[inline]
    pub fn derivative_from_output(self, y: f32) -> f32 {
        match self {
            Activation::Relu => f32::from(y > 0.0),
            Activation::Tanh => 1.0 - y * y,
        }
    }
}

/// Widths of the networks.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelDims {
    /// Input width (observation features).
    pub obs_dim: usize,
    /// Number of action dimensions.
    pub act_dim: usize,
    /// Hidden widths, shared by actor and critic.
    pub hidden: Vec<usize>,
    /// The hidden layers' nonlinearity (checkpoints written before it existed are ReLU).
    #[serde(default)]
    pub activation: Activation,
}

impl ModelDims {
    /// Every parameter tensor: (name, shape, init gain), in the canonical (flattening) order.
    /// Gain `None` marks log σ.
    pub fn param_specs(&self) -> Vec<(String, Vec<usize>, Option<f64>)> {
        let mut v = Vec::new();
        let sqrt2 = std::f64::consts::SQRT_2;
        for (net, head, out, head_gain) in [("actor", "mean", self.act_dim, 0.01), ("critic", "value", 1, 1.0)] {
            let mut inp = self.obs_dim;
            for (i, &h) in self.hidden.iter().enumerate() {
                v.push((format!("{net}.{i}.weight"), vec![h, inp], Some(sqrt2)));
                v.push((format!("{net}.{i}.bias"), vec![h], Some(0.0)));
                inp = h;
            }
            v.push((format!("{net}.{head}.weight"), vec![out, inp], Some(head_gain)));
            v.push((format!("{net}.{head}.bias"), vec![out], Some(0.0)));
        }
        v.push(("actor.log_std".to_string(), vec![1, self.act_dim], None));
        v
    }

    /// Total number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.param_specs().iter().map(|(_, s, _)| s.iter().product::<usize>()).sum()
    }

    /// Checks the widths against the [`crate::limits`] and returns [`ModelDims::num_params`], computed
    /// without building anything (so that no corrupt or mistyped size is ever allocated).
    pub fn validate(&self) -> Result<usize> {
        let bad = |msg: String| Err(Error::Config(msg));
        for (field, width) in [("obs_dim", self.obs_dim), ("act_dim", self.act_dim)] {
            if width == 0 || width > MAX_WIDTH {
                return bad(format!("{field}: {width} is not in 1..={MAX_WIDTH}"));
            }
        }
        if self.hidden.is_empty() || self.hidden.len() > MAX_LAYERS {
            return bad(format!("hidden: {} layers is not in 1..={MAX_LAYERS}", self.hidden.len()));
        }
        if let Some((i, h)) = self.hidden.iter().enumerate().find(|(_, &h)| h == 0 || h > MAX_WIDTH) {
            return bad(format!("hidden[{i}]: width {h} is not in 1..={MAX_WIDTH}"));
        }
        // Widths ≤ 2^20 and ≤ 256 layers: the count fits in u64 (< 2^50).
        let mut n = 0u64;
        let mut inp = self.obs_dim as u64;
        for &h in &self.hidden {
            n += 2 * (h as u64 * inp + h as u64);
            inp = h as u64;
        }
        n += (self.act_dim as u64 + 1) * (inp + 1) + self.act_dim as u64;
        if n > MAX_PARAMETERS as u64 {
            return bad(format!(
                "obs_dim {}, hidden {:?} and act_dim {} give {n} parameters, more than the limit of {MAX_PARAMETERS}",
                self.obs_dim, self.hidden, self.act_dim
            ));
        }
        debug_assert_eq!(n as usize, self.num_params());
        Ok(n as usize)
    }
}

/// A `rows × cols` (row-major) matrix with orthonormal rows or columns, times `gain`
/// (`torch.nn.init.orthogonal_`: QR of a Gaussian matrix with the sign of diag(R) folded in).
/// Drawn from `rng`, so the same seed gives the same weights.
pub fn orthogonal<R: Rng + ?Sized>(rows: usize, cols: usize, gain: f64, rng: &mut R) -> Vec<f32> {
    // Orthonormalise the k = min(rows, cols) vectors of length m = max(rows, cols) (modified Gram-Schmidt
    // gives R with a positive diagonal, i.e. torch's sign correction).
    let (m, k) = (rows.max(cols), rows.min(cols));
    let mut q: Vec<Vec<f64>> = (0..k).map(|_| (0..m).map(|_| rng.sample::<f64, _>(StandardNormal)).collect()).collect();
    for j in 0..k {
        for p in 0..j {
            let d: f64 = q[j].iter().zip(&q[p]).map(|(a, b)| a * b).sum();
            let (head, tail) = q.split_at_mut(j);
            tail[0].iter_mut().zip(&head[p]).for_each(|(a, b)| *a -= d * b);
        }
        let n = q[j].iter().map(|a| a * a).sum::<f64>().sqrt().max(1e-12);
        q[j].iter_mut().for_each(|a| *a /= n);
    }
    let mut w = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            // rows <= cols: row r is vector r; otherwise column c is vector c.
            let x = if rows <= cols { q[r][c] } else { q[c][r] };
            w[r * cols + c] = (gain * x) as f32;
        }
    }
    w
}

/// Initial parameter values in canonical order, flattened: orthogonal weights (√2 hidden, 0.01 policy
/// head, 1.0 value head), zero biases, log σ = `log_std_init` (one per action dimension).
pub fn init_params<R: Rng + ?Sized>(dims: &ModelDims, log_std_init: &[f32], rng: &mut R) -> Vec<f32> {
    let mut flat = Vec::with_capacity(dims.num_params());
    for (_, shape, gain) in dims.param_specs() {
        match (gain, shape.as_slice()) {
            (Some(g), [r, c]) => flat.extend(orthogonal(*r, *c, g, rng)),
            (Some(_), [n]) => flat.resize(flat.len() + n, 0.0),
            (None, _) => flat.extend_from_slice(log_std_init),
            _ => unreachable!("param_specs yields rank-1/2 tensors"),
        }
    }
    flat
}

/// Builds a [`VarMap`] holding `flat` (canonical order) and returns it with its variables in that order.
pub fn varmap_from_flat(dims: &ModelDims, flat: &[f32]) -> Result<(VarMap, Vec<Var>)> {
    let vm = VarMap::new();
    let mut vars = Vec::new();
    let mut off = 0;
    {
        let mut data = vm.data().lock().expect("fresh VarMap mutex");
        for (name, shape, _) in dims.param_specs() {
            let n: usize = shape.iter().product();
            let t = Tensor::from_slice(&flat[off..off + n], shape.as_slice(), &Device::Cpu)?;
            let var = Var::from_tensor(&t)?;
            data.insert(name, var.clone());
            vars.push(var);
            off += n;
        }
    }
    Ok((vm, vars))
}

/// Actor-critic in candle-nn style: build it with [`ActorCritic::new`] from a [`VarBuilder`].
#[derive(Clone, Debug)]
pub struct ActorCritic {
    activation: Activation,
    actor: Vec<Linear>,
    mean: Linear,
    log_std: Tensor,
    critic: Vec<Linear>,
    value: Linear,
}

fn linear(inp: usize, out: usize, vb: VarBuilder) -> candle_core::Result<Linear> {
    let w = vb.get((out, inp), "weight")?;
    let b = vb.get(out, "bias")?;
    Ok(Linear::new(w, Some(b)))
}

impl ActorCritic {
    /// Fetches (or, on an empty builder, creates with candle's default init) every tensor of
    /// [`ModelDims::param_specs`]. Use [`varmap_from_flat`] first for the seeded orthogonal init.
    pub fn new(vb: VarBuilder, dims: &ModelDims) -> candle_core::Result<Self> {
        let mlp = |vb: VarBuilder| -> candle_core::Result<Vec<Linear>> {
            let mut inp = dims.obs_dim;
            let mut layers = Vec::new();
            for (i, &h) in dims.hidden.iter().enumerate() {
                layers.push(linear(inp, h, vb.pp(i.to_string()))?);
                inp = h;
            }
            Ok(layers)
        };
        let last = *dims.hidden.last().unwrap_or(&dims.obs_dim);
        let va = vb.pp("actor");
        let vc = vb.pp("critic");
        Ok(Self {
            activation: dims.activation,
            actor: mlp(va.clone())?,
            mean: linear(last, dims.act_dim, va.pp("mean"))?,
            log_std: va.get((1, dims.act_dim), "log_std")?,
            critic: mlp(vc.clone())?,
            value: linear(last, 1, vc.pp("value"))?,
        })
    }

    /// Gaussian means `(b, act_dim)` and values `(b,)` for observations `(b, obs_dim)`.
    pub fn forward(&self, obs: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        let act = |x: Tensor| match self.activation {
            Activation::Relu => x.relu(),
            Activation::Tanh => x.tanh(),
        };
        let mut h = obs.clone();
        for l in &self.actor {
            h = act(l.forward(&h)?)?;
        }
        let mean = self.mean.forward(&h)?;
        let mut h = obs.clone();
        for l in &self.critic {
            h = act(l.forward(&h)?)?;
        }
        let value = self.value.forward(&h)?.squeeze(1)?;
        Ok((mean, value))
    }

    /// The state-independent log σ, shape `(1, act_dim)`.
    pub fn log_std(&self) -> &Tensor {
        &self.log_std
    }
}

/// Convenience: a [`VarBuilder`] over `vm` in f32 on the CPU.
pub fn var_builder(vm: &VarMap) -> VarBuilder<'static> {
    VarBuilder::from_varmap(vm, DType::F32, &Device::Cpu)
}

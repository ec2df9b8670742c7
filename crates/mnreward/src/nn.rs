//! Small neural-network utilities: seeded initialisation, parameter lists, optimiser helpers.

use std::sync::Mutex;

use candle_core::backprop::GradStore;
use candle_core::{DType, Device, Shape, Tensor, Var, D};
use candle_nn::{Init, VarBuilder, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::kernels::sigmoid_f32;

/// A named list of a model's parameters, in construction order.
pub type Params = Vec<(String, Tensor)>;

/// A `VarBuilder` backend that creates every requested tensor as a fresh [`Var`] drawn from a ChaCha8 RNG,
/// in request order, so that the same seed gives bit-identical weights (candle's own init is not seedable).
/// Created variables are also recorded in a [`VarMap`].
struct SeededBackend {
    rng: Mutex<ChaCha8Rng>,
    varmap: VarMap,
}

impl candle_nn::var_builder::SimpleBackend for SeededBackend {
    fn get(&self, s: Shape, name: &str, h: Init, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        if let Some(v) = self.varmap.data().lock().unwrap().get(name) {
            if v.shape() != &s {
                candle_core::bail!("shape mismatch on {name}: {s:?} vs {:?}", v.shape());
            }
            return Ok(v.as_tensor().clone());
        }
        let n = s.elem_count();
        let mut rng = self.rng.lock().unwrap();
        let data: Vec<f32> = match h {
            Init::Const(c) => vec![c as f32; n],
            Init::Uniform { lo, up } => (0..n).map(|_| rng.random_range(lo as f32..up as f32)).collect(),
            Init::Randn { mean, stdev } => (0..n)
                .map(|_| {
                    // Box–Muller
                    let u1: f32 = rng.random_range(1e-7f32..1.0);
                    let u2: f32 = rng.random::<f32>();
                    mean as f32 + stdev as f32 * (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
                })
                .collect(),
            _ => candle_core::bail!("unsupported init for {name}"),
        };
        let t = Tensor::from_vec(data, s, dev)?.to_dtype(dtype)?;
        let v = Var::from_tensor(&t)?;
        self.varmap.data().lock().unwrap().insert(name.to_string(), v.clone());
        Ok(v.as_tensor().clone())
    }

    fn get_unchecked(&self, name: &str, _dtype: DType, _dev: &Device) -> candle_core::Result<Tensor> {
        match self.varmap.data().lock().unwrap().get(name) {
            Some(v) => Ok(v.as_tensor().clone()),
            None => candle_core::bail!("no tensor {name}"),
        }
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.varmap.data().lock().unwrap().contains_key(name)
    }
}

/// A CPU/f32 [`VarBuilder`] whose tensors are trainable variables initialised from `ChaCha8Rng::seed_from_u64(seed)`.
pub fn seeded_var_builder(seed: u64) -> VarBuilder<'static> {
    let backend = SeededBackend { rng: Mutex::new(ChaCha8Rng::seed_from_u64(seed)), varmap: VarMap::new() };
    VarBuilder::from_backend(Box::new(backend), DType::F32, Device::Cpu)
}

/// Fetches a parameter `prefix.name` and records it in `params`.
pub(crate) fn param(vb: &VarBuilder, params: &mut Params, name: &str, shape: &[usize], init: Init) -> Result<Tensor> {
    let t = vb.get_with_hints(shape, name, init)?;
    let full = if vb.prefix().is_empty() { name.to_string() } else { format!("{}.{name}", vb.prefix()) };
    params.push((full, t.clone()));
    Ok(t)
}

/// PyTorch-style `U(-1/√fan_in, 1/√fan_in)`.
pub(crate) fn uniform_fan_in(fan_in: usize) -> Init {
    let b = 1.0 / (fan_in.max(1) as f64).sqrt();
    Init::Uniform { lo: -b, up: b }
}

/// The variables behind `params` (error if a tensor is not a variable, e.g. built from a plain `VarBuilder`).
pub(crate) fn vars_of(params: &Params) -> Result<Vec<Var>> {
    params
        .iter()
        .map(|(n, t)| {
            if t.is_variable() {
                Ok(Var::from_tensor(t)?)
            } else {
                Err(Error::Invalid(format!("parameter {n} is not trainable (model not built from a VarMap)")))
            }
        })
        .collect()
}

/// Global gradient norm over `vars`; if `clip` is set and the norm exceeds it, scales the stored gradients.
/// A non-finite norm is an error (the step is not taken).
pub(crate) fn clip_grads(grads: &mut candle_core::backprop::GradStore, vars: &[Var], clip: Option<f32>) -> Result<f32> {
    let mut sq = 0f32;
    for v in vars {
        if let Some(g) = grads.get(v.as_tensor()) {
            sq += g.sqr()?.sum_all()?.to_scalar::<f32>()?;
        }
    }
    let norm = sq.sqrt();
    if !norm.is_finite() {
        return Err(Error::NonFinite { what: "gradient norm".into(), index: 0 });
    }
    if let Some(c) = clip {
        if norm > c {
            let s = (c / norm) as f64;
            for v in vars {
                if let Some(g) = grads.get(v.as_tensor()) {
                    let g2 = g.affine(s, 0.0)?;
                    grads.insert(v.as_tensor(), g2);
                }
            }
        }
    }
    Ok(norm)
}

/// Plain Adam over candle [`Var`]s (β = (0.9, 0.999), ε = 1e-8, no weight decay): the same tensor
/// operations as candle's `AdamW` with `weight_decay = 0`, but with its state readable and restorable, so
/// that a fine-tuning run can be checkpointed and resumed bit-exactly. (ppo's `Adam` works on flat `f32`
/// vectors instead.)
#[derive(Debug)]
pub struct VarAdam {
    vars: Vec<Var>,
    first_moment: Vec<Var>,
    second_moment: Vec<Var>,
    step_t: usize,
    lr: f64,
}

impl VarAdam {
    const BETA1: f64 = 0.9;
    const BETA2: f64 = 0.999;
    const EPS: f64 = 1e-8;

    /// Zeroed moments for `vars` at learning rate `lr`.
    pub fn new(vars: Vec<Var>, lr: f64) -> Result<Self> {
        let zeros = |v: &Var| Var::zeros(v.shape(), v.dtype(), v.device());
        let first_moment = vars.iter().map(zeros).collect::<candle_core::Result<_>>()?;
        let second_moment = vars.iter().map(zeros).collect::<candle_core::Result<_>>()?;
        Ok(Self { vars, first_moment, second_moment, step_t: 0, lr })
    }

    /// One step on `grads` (variables without a gradient are left alone).
    pub fn step(&mut self, grads: &candle_core::backprop::GradStore) -> Result<()> {
        self.step_t += 1;
        let (lr, beta1, beta2) = (self.lr, Self::BETA1, Self::BETA2);
        let scale_m = 1f64 / (1f64 - beta1.powi(self.step_t as i32));
        let scale_v = 1f64 / (1f64 - beta2.powi(self.step_t as i32));
        for ((theta, m), v) in self.vars.iter().zip(&self.first_moment).zip(&self.second_moment) {
            if let Some(g) = grads.get(theta) {
                let next_m = ((m.as_tensor() * beta1)? + (g * (1.0 - beta1))?)?;
                let next_v = ((v.as_tensor() * beta2)? + (g.sqr()? * (1.0 - beta2))?)?;
                let m_hat = (&next_m * scale_m)?;
                let v_hat = (&next_v * scale_v)?;
                // Kept from AdamW (decay factor 1): the same operations give the same bits.
                let next_theta = (theta.as_tensor() * 1f64)?;
                let adjusted_grad = (m_hat / (v_hat.sqrt()? + Self::EPS)?)?;
                let next_theta = (next_theta - (adjusted_grad * lr)?)?;
                m.set(&next_m)?;
                v.set(&next_v)?;
                theta.set(&next_theta)?;
            }
        }
        Ok(())
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.step_t
    }

    /// The first and second moments, in variable order.
    pub fn moments(&self) -> (&[Var], &[Var]) {
        (&self.first_moment, &self.second_moment)
    }

    /// Restores a saved state: the moments (in variable order, shapes checked) and the step count.
    pub fn restore(&mut self, first: &[Tensor], second: &[Tensor], steps: usize) -> Result<()> {
        if first.len() != self.vars.len() || second.len() != self.vars.len() {
            return Err(crate::error::shape_err("Adam moments", self.vars.len(), first.len().min(second.len())));
        }
        for (i, v) in self.vars.iter().enumerate() {
            for (dst, src) in [(&self.first_moment[i], &first[i]), (&self.second_moment[i], &second[i])] {
                if src.dims() != v.dims() {
                    return Err(crate::error::shape_err(
                        format!("Adam moment {i}"),
                        format!("{:?}", v.dims()),
                        format!("{:?}", src.dims()),
                    ));
                }
                dst.set(src)?;
            }
        }
        self.step_t = steps;
        Ok(())
    }
}

/// Plain Adam over `vars` at `lr`.
pub(crate) fn adam(vars: Vec<Var>, lr: f64) -> Result<VarAdam> {
    VarAdam::new(vars, lr)
}

/// L2-normalises the last dimension.
pub(crate) fn l2_normalize(x: &Tensor) -> Result<Tensor> {
    let n = (x.sqr()?.sum_keepdim(candle_core::D::Minus1)? + 1e-12)?.sqrt()?;
    Ok(x.broadcast_div(&n)?)
}

/// The MN's cosine attention in candle operations: embeddings `[n, H]` over unit support
/// embeddings `[H, S]` with labels `[S, 1]`, φ per row (the reference for
/// [`crate::kernels::attend_phi`]).
pub(crate) fn attend_candle(emb: &Tensor, support_t: &Tensor, y: &Tensor, temperature: Option<f32>) -> Result<Vec<f32>> {
    let mut logits = l2_normalize(emb)?.matmul(support_t)?;
    if let Some(t) = temperature {
        logits = logits.affine(t as f64, 0.0)?;
    }
    let att = candle_nn::ops::softmax_last_dim(&logits)?;
    Ok(att.matmul(y)?.flatten_all()?.to_vec1()?)
}

/// CAML's head in candle operations: layer norm, then the linear head; logits `[n]` of embeddings
/// `[n, H]` (the reference for [`crate::kernels::caml_logits`]).
pub(crate) fn caml_head_logits(emb: &Tensor, ln_w: &Tensor, ln_b: &Tensor, head_w: &Tensor, head_b: &Tensor) -> Result<Tensor> {
    let mean = emb.mean_keepdim(D::Minus1)?;
    let xc = emb.broadcast_sub(&mean)?;
    let var = xc.sqr()?.mean_keepdim(D::Minus1)?;
    let xn = xc.broadcast_div(&(var + 1e-5)?.sqrt()?)?;
    let y = xn.broadcast_mul(ln_w)?.broadcast_add(ln_b)?;
    Ok(y.matmul(&head_w.t()?)?.broadcast_add(head_b)?.squeeze(1)?)
}

/// The values of `params`, one flat vector each: what the kernels take.
pub(crate) fn read_params(params: &[(String, Tensor)]) -> Result<Vec<Vec<f32>>> {
    params.iter().map(|(_, t)| Ok(t.flatten_all()?.to_vec1::<f32>()?)).collect()
}

/// The kernels' flat gradients as a candle [`GradStore`] keyed by `params` (for [`VarAdam`] and
/// clipping).
pub(crate) fn grad_store(params: &Params, grads: &[Vec<f32>]) -> Result<GradStore> {
    let mut store = GradStore::default();
    for ((_, t), g) in params.iter().zip(grads) {
        store.insert(t, Tensor::from_slice(g, t.shape(), &Device::Cpu)?);
    }
    Ok(store)
}

/// Writes the kernels' flat values into the variables behind `params`.
pub(crate) fn write_params(params: &Params, values: &[Vec<f32>]) -> Result<()> {
    for ((_, t), v) in params.iter().zip(values) {
        Var::from_tensor(t)?.set(&Tensor::from_slice(v, t.shape(), &Device::Cpu)?)?;
    }
    Ok(())
}

/// Fast `tanh(x) = 2σ(2x) − 1` (candle's CPU tanh is scalar).
pub(crate) fn fast_tanh(x: &Tensor) -> Result<Tensor> {
    Ok(sigmoid(&x.affine(2.0, 0.0)?)?.affine(2.0, -1.0)?)
}

struct Sigmoid;

impl candle_core::CustomOp1 for Sigmoid {
    fn name(&self) -> &'static str {
        "mnreward-sigmoid"
    }

    fn cpu_fwd(
        &self,
        storage: &candle_core::CpuStorage,
        layout: &candle_core::Layout,
    ) -> candle_core::Result<(candle_core::CpuStorage, Shape)> {
        let Some((a, b)) = layout.contiguous_offsets() else { candle_core::bail!("mnreward-sigmoid: non-contiguous input") };
        match storage {
            candle_core::CpuStorage::F32(v) => {
                let out: Vec<f32> = v[a..b].iter().map(|&x| sigmoid_f32(x)).collect();
                Ok((candle_core::CpuStorage::F32(out), layout.shape().clone()))
            }
            _ => candle_core::bail!("mnreward-sigmoid: f32 only"),
        }
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let d = (res.ones_like()? - res)?.mul(res)?;
        Ok(Some(grad_res.mul(&d)?))
    }
}

/// Differentiable logistic sigmoid with a vectorised exp (used by the LSTM gates and the CAML output).
pub fn sigmoid(x: &Tensor) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op1(Sigmoid)?)
}

/// Raises glibc's mmap/trim thresholds once per process (candle allocates a fresh buffer per op; above the
/// default 128 KiB threshold every large buffer is a fresh mmap with page faults and zeroing, ≈ 2× slower
/// training here). Called by [`crate::pretrain`], [`crate::meta_train`] and the scorers' constructors;
/// set `MNREWARD_NO_MALLOPT=1` to opt out. No-op on non-glibc targets.
pub fn tune_allocator() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("MNREWARD_NO_MALLOPT").is_some() {
            return;
        }
        #[cfg(all(target_os = "linux", target_env = "gnu"))]
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 30);
            libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
            libc::mallopt(libc::M_TOP_PAD, 64 << 20);
        }
    });
}

/// Inference-only fused LSTM gate update: inputs `proj [n,4H]`, `hw [n,4H]` (`W_hh h`, ignored when
/// `has_hw` is false, i.e. h = 0), `c [n,H]`; output `[2, n, H]` = (h', c'). Performs the same f32 operations
/// in the same order as the differentiable path ([`crate::Encoder::cell`]), so results are identical.
pub(crate) struct LstmGates {
    pub hidden: usize,
    pub has_hw: bool,
}

impl candle_core::CustomOp3 for LstmGates {
    fn name(&self) -> &'static str {
        "mnreward-lstm-gates"
    }

    fn cpu_fwd(
        &self,
        s1: &candle_core::CpuStorage,
        l1: &candle_core::Layout,
        s2: &candle_core::CpuStorage,
        l2: &candle_core::Layout,
        s3: &candle_core::CpuStorage,
        l3: &candle_core::Layout,
    ) -> candle_core::Result<(candle_core::CpuStorage, Shape)> {
        use candle_core::CpuStorage::F32;
        let (F32(p), F32(hw), F32(c)) = (s1, s2, s3) else { candle_core::bail!("lstm-gates: f32 only") };
        let (Some((p0, p1)), Some((w0, w1)), Some((c0, c1))) = (l1.contiguous_offsets(), l2.contiguous_offsets(), l3.contiguous_offsets())
        else {
            candle_core::bail!("lstm-gates: non-contiguous input")
        };
        let (p, hw, c) = (&p[p0..p1], &hw[w0..w1], &c[c0..c1]);
        let h = self.hidden;
        let n = c.len() / h;
        if p.len() != n * 4 * h || (self.has_hw && hw.len() != p.len()) {
            candle_core::bail!("lstm-gates: shape mismatch");
        }
        let mut out = vec![0f32; 2 * n * h];
        let (oh, oc) = out.split_at_mut(n * h);
        let mut z = vec![0f32; 4 * h];
        for r in 0..n {
            let pr = &p[r * 4 * h..(r + 1) * 4 * h];
            if self.has_hw {
                let wr = &hw[r * 4 * h..(r + 1) * 4 * h];
                for ((z, &a), &b) in z.iter_mut().zip(pr).zip(wr) {
                    *z = sigmoid_f32(a + b);
                }
            } else {
                for (z, &a) in z.iter_mut().zip(pr) {
                    *z = sigmoid_f32(a);
                }
            }
            for j in 0..h {
                let (i, f, g, o) = (z[j], z[h + j], z[2 * h + j] * 2.0 + -1.0, z[3 * h + j]);
                let c2 = f * c[r * h + j] + i * g;
                let t = sigmoid_f32(c2 * 2.0 + 0.0) * 2.0 + -1.0;
                oc[r * h + j] = c2;
                oh[r * h + j] = o * t;
            }
        }
        Ok((F32(out), Shape::from((2, n, h))))
    }
}

#[cfg(test)]
mod adam_tests {
    use super::*;
    use candle_nn::Optimizer;

    /// Our Adam must give candle's AdamW(weight_decay = 0) bit for bit: the published results were
    /// produced with the latter.
    #[test]
    fn adam_matches_candle_adamw_bitwise() {
        let dev = Device::Cpu;
        let init: Vec<f32> = (0..12).map(|i| (i as f32 * 0.37).sin()).collect();
        let a = Var::from_vec(init.clone(), (3, 4), &dev).unwrap();
        let b = Var::from_vec(init, (3, 4), &dev).unwrap();
        let mut ours = VarAdam::new(vec![a.clone()], 3e-3).unwrap();
        let mut theirs =
            candle_nn::AdamW::new(vec![b.clone()], candle_nn::ParamsAdamW { lr: 3e-3, weight_decay: 0.0, ..Default::default() }).unwrap();
        for step in 0..20 {
            let target = Tensor::full(step as f32 * 0.1, (3, 4), &dev).unwrap();
            let la = (a.as_tensor() - &target).unwrap().sqr().unwrap().sum_all().unwrap();
            let lb = (b.as_tensor() - &target).unwrap().sqr().unwrap().sum_all().unwrap();
            ours.step(&la.backward().unwrap()).unwrap();
            theirs.step(&lb.backward().unwrap()).unwrap();
            let (x, y) = (a.flatten_all().unwrap().to_vec1::<f32>().unwrap(), b.flatten_all().unwrap().to_vec1::<f32>().unwrap());
            assert_eq!(x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "step {step}");
        }
        assert_eq!(ours.steps(), 20);
    }
}

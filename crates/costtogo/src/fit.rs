//! Fitting the network to labelled states: Adam on the mean squared error of the log detour.

use candle_core::{Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::{CostToGoConfig, FitConfig};
use crate::data::{write_features, Sample};
use crate::error::{Error, Result};
use crate::net::CostToGoNet;

/// One epoch of [`fit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean squared error of the log detour over the epoch's minibatches.
    pub train_loss: f32,
    /// The same on the validation split after the epoch (NaN without one).
    pub validation_loss: f32,
    /// 1 − validation loss / the variance of the validation targets: the share of the log
    /// detour's variance the network explains (NaN without a validation split).
    pub validation_r2: f32,
}

/// The features `[n, input_len]` and the targets `[n, 1]` of `samples`.
fn tensors(config: &CostToGoConfig, samples: &[&Sample]) -> Result<(Tensor, Tensor)> {
    let width = config.input_len();
    let mut x = vec![0.0f32; samples.len() * width];
    for (s, row) in samples.iter().zip(x.chunks_exact_mut(width)) {
        write_features(config, &s.scan, s.goal_distance, s.goal_bearing, row)?;
    }
    let y: Vec<f32> = samples.iter().map(|s| s.log_detour()).collect();
    Ok((Tensor::from_vec(x, (samples.len(), width), &Device::Cpu)?, Tensor::from_vec(y, (samples.len(), 1), &Device::Cpu)?))
}

fn mse(net: &CostToGoNet, x: &Tensor, y: &Tensor) -> Result<Tensor> {
    Ok(net.forward(x)?.sub(y)?.sqr()?.mean_all()?)
}

/// Trains a fresh network (weights seeded by `fit.seed`) on `samples`. A shuffled
/// `validation_fraction` of them is held out and scored after every epoch. Returns the network
/// after the last epoch and one log line per epoch. Bad samples (wrong width, NaN) are an error
/// naming the sample; a non-finite loss stops with [`Error::Diverged`].
pub fn fit(config: &CostToGoConfig, fit: &FitConfig, samples: &[Sample]) -> Result<(CostToGoNet, Vec<EpochLog>)> {
    // Checked here too, so that an error names the sample's index in `samples`.
    config.validate()?;
    for (i, s) in samples.iter().enumerate() {
        s.validate(config, i)?;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(fit.seed ^ 0x5EED_C057_7060);
    let mut order: Vec<usize> = (0..samples.len()).collect();
    order.shuffle(&mut rng);
    let n_val = (samples.len() as f64 * fit.validation_fraction).round() as usize;
    let (val_idx, train_idx) = order.split_at(n_val);
    let pick = |idx: &[usize]| idx.iter().map(|&i| samples[i].clone()).collect::<Vec<_>>();
    fit_split(config, fit, &pick(train_idx), &pick(val_idx))
}

/// [`fit`] with an explicit validation set (e.g. a map held out, to measure transfer to unseen
/// maps); `fit.validation_fraction` is ignored. A bad sample's index counts through `train`, then
/// through `validation_set`.
pub fn fit_split(
    config: &CostToGoConfig,
    fit: &FitConfig,
    train: &[Sample],
    validation_set: &[Sample],
) -> Result<(CostToGoNet, Vec<EpochLog>)> {
    config.validate()?;
    fit.validate()?;
    for (i, s) in train.iter().chain(validation_set).enumerate() {
        s.validate(config, i)?;
    }
    if train.is_empty() {
        return Err(Error::Shape { what: "training split", expected: 1, got: 0 });
    }
    let (net, varmap) = CostToGoNet::seeded(config, fit.seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(fit.seed);
    let (x_train, y_train) = tensors(config, &train.iter().collect::<Vec<_>>())?;
    let validation = if validation_set.is_empty() { None } else { Some(tensors(config, &validation_set.iter().collect::<Vec<_>>())?) };
    let val_targets: Vec<f64> = validation_set.iter().map(|s| s.log_detour() as f64).collect();
    let val_mean = val_targets.iter().sum::<f64>() / val_targets.len().max(1) as f64;
    let val_variance = val_targets.iter().map(|t| (t - val_mean).powi(2)).sum::<f64>() / val_targets.len().max(1) as f64;
    // Adam (AdamW with no weight decay), SB3's and PyTorch's defaults otherwise.
    let params = ParamsAdamW { lr: fit.learning_rate, weight_decay: 0.0, ..ParamsAdamW::default() };
    let mut opt = AdamW::new(varmap.all_vars(), params)?;
    let mut batch_order: Vec<u32> = (0..train.len() as u32).collect();
    let mut logs = Vec::with_capacity(fit.epochs);
    for epoch in 1..=fit.epochs {
        batch_order.shuffle(&mut rng);
        let (mut sum, mut batches) = (0.0f64, 0usize);
        for chunk in batch_order.chunks(fit.batch_size) {
            let idx = Tensor::from_slice(chunk, chunk.len(), &Device::Cpu)?;
            let loss = mse(&net, &x_train.index_select(&idx, 0)?, &y_train.index_select(&idx, 0)?)?;
            let value = loss.to_scalar::<f32>()?;
            if !value.is_finite() {
                return Err(Error::Diverged { epoch });
            }
            opt.backward_step(&loss)?;
            sum += value as f64;
            batches += 1;
        }
        let validation_loss = match &validation {
            Some((x, y)) => mse(&net, x, y)?.to_scalar::<f32>()?,
            None => f32::NAN,
        };
        let validation_r2 = (1.0 - validation_loss as f64 / val_variance) as f32;
        logs.push(EpochLog { epoch, train_loss: (sum / batches as f64) as f32, validation_loss, validation_r2 });
    }
    Ok((net, logs))
}

//! Input checks shared by every module, so each public function rejects bad input the same way.

use crate::{Error, Result};

/// A non-empty sample of finite numbers.
pub(crate) fn sample(what: &str, values: &[f64]) -> Result<()> {
    if values.is_empty() {
        return Err(Error::Empty { what: what.to_owned() });
    }
    finite(what, values)
}

/// Every value finite (an empty slice passes).
pub(crate) fn finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NotFinite { what: what.to_owned(), index, value: values[index] }),
        None => Ok(()),
    }
}

/// A non-empty list of tasks, each a non-empty sample of finite numbers.
pub(crate) fn tasks(what: &str, tasks: &[Vec<f64>]) -> Result<()> {
    if tasks.is_empty() {
        return Err(Error::Empty { what: what.to_owned() });
    }
    tasks.iter().enumerate().try_for_each(|(i, runs)| sample(&format!("{what}[{i}]"), runs))
}

/// A probability strictly inside (0, 1): confidence, α, power.
pub(crate) fn open_unit(name: &'static str, value: f64) -> Result<()> {
    if value > 0.0 && value < 1.0 {
        Ok(())
    } else {
        Err(Error::OutOfRange { name, value, range: "the open interval (0, 1)" })
    }
}

/// At least one resample.
pub(crate) fn resamples(resamples: usize) -> Result<()> {
    if resamples == 0 {
        Err(Error::ZeroResamples)
    } else {
        Ok(())
    }
}

/// Ascending copy; callers have checked that every value is finite, so `total_cmp` is the numeric order.
pub(crate) fn sorted(values: &[f64]) -> Vec<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_unstable_by(f64::total_cmp);
    sorted
}

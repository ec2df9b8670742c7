//! Scalar functions shared by the kernels and by candle's custom ops in [`crate::nn`], so that both
//! paths round alike.

/// `eˣ` for f32: Cody–Waite range reduction `x = n·ln2 + r`, `|r| ≤ ln2/2`, a degree-7 Taylor polynomial for
/// `eʳ` (relative error < 3e-7) and `2ⁿ` built from the exponent bits. Branch-free so that loops over it
/// vectorise (libm's `expf`, which candle's sigmoid calls, is scalar).
#[inline(always)]
fn exp_f32(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    let x = x.clamp(-87.0, 88.0);
    let n = (x * std::f32::consts::LOG2_E + 12_582_912.0) - 12_582_912.0; // round to nearest
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // SAFETY: after the clamp n is an integer in [-126, 127] (never NaN/∞), so the conversion is exact and
    // the biased exponent is in 1..=254.
    let bits = ((unsafe { n.to_int_unchecked::<i32>() } + 127) as u32) << 23;
    f32::from_bits(bits) * p
}

/// Scalar logistic sigmoid used by every sigmoid in this crate (tensor op and fused inference cell).
#[inline(always)]
pub(crate) fn sigmoid_f32(x: f32) -> f32 {
    1.0 / (1.0 + exp_f32(-x))
}

#[cfg(test)]
mod tests {
    #[test]
    fn exp_f32_is_accurate() {
        let mut worst = 0f64;
        let mut x = -86.0f32;
        while x < 87.0 {
            let (a, b) = (super::exp_f32(x) as f64, (x as f64).exp());
            worst = worst.max(((a - b) / b).abs());
            x += 0.00731;
        }
        assert!(worst < 1e-6, "relative error {worst}");
    }
}

//! The standard normal distribution: `erfc`, the CDF, the survival function and the quantile function.
//!
//! Written here rather than pulled from a math crate because the tests and the power calculation need only these
//! four functions, and each is short and checked against published values.

use crate::{validate, Result};

/// 2/√π.
const TWO_OVER_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI;

/// Below this, erfc = 1 − erf with erf from its power series; above it, the continued fraction converges fast
/// (about 57 terms at 2) and keeps the full relative precision of a small erfc. At 2 the subtraction loses
/// ~2.3 digits, so the relative error stays below ~2e-13 everywhere.
const SERIES_LIMIT: f64 = 2.0;

/// The complementary error function erfc(x) = 1 − erf(x) = (2/√π) ∫ₓ^∞ e^(−t²) dt.
///
/// Relative error below 2e-13 for every finite x (tested against published values); erfc(NaN) is NaN, like the
/// functions of `std`. For x > 26.6 the result underflows to 0.
///
/// ```
/// assert!((rlstats::erfc(1.0) - 0.157299207050285).abs() < 1e-15);
/// ```
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        f64::NAN
    } else if x < 0.0 {
        2.0 - erfc(-x)
    } else if x < SERIES_LIMIT {
        1.0 - erf_series(x)
    } else {
        erfc_continued_fraction(x)
    }
}

/// erf(x) = (2/√π) e^(−x²) Σₖ 2ᵏ x^(2k+1) / (1·3·…·(2k+1)) for x ≥ 0: every term is positive, so the sum has no
/// cancellation (unlike the alternating Taylor series).
fn erf_series(x: f64) -> f64 {
    let x2 = x * x;
    let mut term = x;
    let mut sum = x;
    let mut k = 0.0;
    // A strict `>` so that x = 0 (term = sum = 0) stops at once; at most ~35 terms for x < 2.
    while term > f64::EPSILON * 0.01 * sum {
        k += 1.0;
        term *= 2.0 * x2 / (2.0 * k + 1.0);
        sum += term;
    }
    TWO_OVER_SQRT_PI * (-x2).exp() * sum
}

/// erfc(x) = e^(−x²)/√π · 1/(x + (1/2)/(x + (2/2)/(x + (3/2)/(x + …)))) for x > 0, evaluated with the modified
/// Lentz algorithm.
fn erfc_continued_fraction(x: f64) -> f64 {
    let mut fraction = x;
    let mut c = x;
    let mut d = 0.0;
    for k in 1..1000_u32 {
        let a = f64::from(k) / 2.0;
        d = 1.0 / (x + a * d);
        c = x + a / c;
        let delta = c * d;
        fraction *= delta;
        if (delta - 1.0).abs() < f64::EPSILON {
            break;
        }
    }
    (-x * x).exp() / (std::f64::consts::PI.sqrt() * fraction)
}

/// P(Z ≤ z) for a standard normal Z.
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// P(Z ≥ z) for a standard normal Z, accurate far into the upper tail (no 1 − cdf cancellation).
pub fn normal_sf(z: f64) -> f64 {
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// The quantile z with P(Z ≤ z) = p, for p in the open interval (0, 1).
///
/// Acklam's rational approximation (relative error 1.15e-9), refined by one Halley step on [`normal_cdf`], which
/// brings it to ~1e-14.
///
/// ```
/// let z = rlstats::normal_quantile(0.975)?;
/// assert!((z - 1.959963984540054).abs() < 1e-12);
/// # Ok::<(), rlstats::Error>(())
/// ```
pub fn normal_quantile(p: f64) -> Result<f64> {
    validate::open_unit("p", p)?;
    // 1 − p is exact for p ≥ 0.5, and the refinement is accurate in the lower tail only.
    Ok(if p > 0.5 { -lower_quantile(1.0 - p) } else { lower_quantile(p) })
}

/// The quantile for 0 < p ≤ 0.5.
fn lower_quantile(p: f64) -> f64 {
    const A: [f64; 6] =
        [-3.969683028665376e1, 2.209460984245205e2, -2.759285104469687e2, 1.38357751867269e2, -3.066479806614716e1, 2.506628277459239];
    const B: [f64; 5] = [-5.447609879822406e1, 1.615858368580409e2, -1.556989798598866e2, 6.680131188771972e1, -1.328068155288572e1];
    const C: [f64; 6] =
        [-7.784894002430293e-3, -3.223964580411365e-1, -2.400758277161838, -2.549732539343734, 4.374664141464968, 2.938163982698783];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    // Acklam's split between the tail and the central region.
    const TAIL: f64 = 0.02425;

    let approx = if p < TAIL {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5]) / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    };
    // One Halley step: u = (Φ(x) − p)/φ(x).
    let u = (normal_cdf(approx) - p) * (2.0 * std::f64::consts::PI).sqrt() * (approx * approx / 2.0).exp();
    approx - u / (1.0 + approx * u / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_relative(actual: f64, expected: f64, tolerance: f64) {
        let error = ((actual - expected) / expected).abs();
        assert!(error < tolerance, "{actual} vs {expected}: relative error {error:e}");
    }

    #[test]
    fn erfc_matches_published_values() {
        // Values from scipy.special.erfc / Python's math.erfc (correctly rounded libm).
        assert_eq!(erfc(0.0), 1.0);
        for (x, expected) in [
            (1.0, 0.157299207050285),
            (2.0, 0.004677734981047),
            (0.1, 0.8875370839817152),
            (0.5, 0.4795001221869535),
            (3.0, 2.2090496998585438e-05),
            (5.0, 1.5374597944280351e-12),
            (10.0, 2.088487583762545e-45),
            (26.0, 5.663192408856143e-296),
            (-0.3, 1.3286267594591274),
            (-1.0, 1.842700792949715),
        ] {
            // The 15-digit values (x = 1, 2) are rounded at 1e-15; the others are full doubles.
            assert_relative(erfc(x), expected, 1e-12);
        }
        assert_eq!(erfc(40.0), 0.0);
        assert_eq!(erfc(-40.0), 2.0);
        assert!(erfc(f64::NAN).is_nan());
    }

    #[test]
    fn erfc_is_accurate_on_both_sides_of_the_method_switch() {
        // math.erfc; the series serves the first, the continued fraction the second.
        assert_relative(erfc(1.9999999), 0.004677737047746216, 1e-12);
        assert_relative(erfc(2.0000001), 0.004677732914349147, 1e-12);
        assert_relative(erfc(1.5), 0.033894853524689274, 1e-12);
        assert_relative(erfc(2.5), 0.0004069520174449589, 1e-12);
    }

    #[test]
    fn normal_cdf_and_sf_are_complementary() {
        for z in [-3.0, -1.0, 0.0, 0.5, 2.0] {
            assert!((normal_cdf(z) + normal_sf(z) - 1.0).abs() < 1e-15);
        }
        assert!((normal_cdf(1.959963984540054) - 0.975).abs() < 1e-15);
        assert_relative(normal_sf(8.0), 6.220960574271819e-16, 1e-12);
    }

    #[test]
    fn normal_quantile_matches_published_values() {
        // scipy.stats.norm.ppf.
        for (p, expected) in [
            (0.975, 1.959963984540054),
            (0.8, 0.8416212335729143),
            (0.025, -1.9599639845400545),
            (0.999, 3.090232306167813),
            (0.02425, -1.972961051311885),
            (0.01, -2.3263478740408408),
            (0.3, -0.5244005127080409),
            (1e-10, -6.361340902404056),
            (1e-300, -37.0470962993612),
        ] {
            assert_relative(normal_quantile(p).unwrap(), expected, 1e-12);
        }
        assert_eq!(normal_quantile(0.5).unwrap(), 0.0);
        // The task's required 6-digit checks.
        assert!((normal_quantile(0.975).unwrap() - 1.959964).abs() < 1e-6);
        assert!((normal_quantile(0.8).unwrap() - 0.841621).abs() < 1e-6);
    }

    #[test]
    fn normal_quantile_inverts_the_cdf() {
        for i in 1..1000_u32 {
            let p = f64::from(i) / 1000.0;
            let z = normal_quantile(p).unwrap();
            assert!((normal_cdf(z) - p).abs() < 1e-15, "p = {p}");
        }
    }

    #[test]
    fn normal_quantile_rejects_probabilities_outside_the_open_unit_interval() {
        for p in [0.0, 1.0, -0.1, 1.5, f64::NAN] {
            assert!(matches!(normal_quantile(p), Err(crate::Error::OutOfRange { name: "p", .. })), "p = {p}");
        }
    }
}

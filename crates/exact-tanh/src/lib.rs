//! tanh for f32, bit for bit the value of glibc 2.36's `tanhf` (fdlibm's algorithm), in a form
//! that LLVM vectorises.
//!
//! A 200k-step PPO run of the protocols evaluates tanh about 560 million times (four 64-wide
//! hidden layers, ten epochs, and the rollouts). The platform's `tanhf` is a scalar call with
//! data-dependent branches, about 20 ns a value on the reference machine: half of an ER run's wall
//! time. Any other approximation would change every policy the protocols have published, so this
//! crate computes the same function the same way: fdlibm's `tanhf` on top of fdlibm's `expm1f`
//! (the float versions glibc 2.36 ships on x86_64, compiled without FMA).
//! - [`tanh`] is the reference: a line-for-line port, with the branches.
//! - [`tanh_lanes`] applies it to a slice with every branch turned into a select, in blocks of
//!   three passes so that eight lanes run at once and many lanes overlap (sixteen with AVX-512,
//!   eight with AVX2, when the CPU has them): 4.2–4.8× faster than `tanhf` here.
//!
//! ```
//! let mut xs = [0.5f32, -3.0, 0.0, 40.0];
//! exact_tanh::tanh_lanes(&mut xs);
//! assert_eq!(xs[0].to_bits(), exact_tanh::tanh(0.5).to_bits());
//! assert_eq!(xs[1], -exact_tanh::tanh(3.0)); // odd
//! assert_eq!((xs[2], xs[3]), (0.0, 1.0));
//! ```
//!
//! Its own crate because two networks use it: `ppo`'s (re-exported as `ppo::tanh`) and the
//! cost-to-go's scorer in `costtogo`, and neither depends on the other.
//!
//! The unit tests check the two against each other and against `f32::tanh` on a sweep of 13
//! million bit patterns; `cargo run --release -p ppo --example tanh_exhaustive` checks all 2³²
//! inputs (no difference either way, docs/results/issue38_profile/). The policies no longer
//! depend on the platform's libm.
//!
//! The algorithm and its constants are fdlibm's:
//!
//! > Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
//! > Developed at SunPro, a Sun Microsystems, Inc. business.
//! > Permission to use, copy, modify, and distribute this software is freely granted, provided
//! > that this notice is preserved.

#![warn(missing_docs)]

const LN2_HI: f32 = f32::from_bits(0x3f31_7180); // 6.9313812256e-1
const LN2_LO: f32 = f32::from_bits(0x3717_f7d1); // 9.0580006145e-6
const INVLN2: f32 = f32::from_bits(0x3fb8_aa3b); // 1.4426950216
const O_THRESHOLD: f32 = f32::from_bits(0x42b1_7180); // 8.8721679688e1
/// expm1's scaled rational coefficients, Q1 to Q5.
const Q1: f32 = f32::from_bits(0xbd08_8889); // -3.3333335072e-2
const Q2: f32 = f32::from_bits(0x3ad0_0d01); // 1.5873016091e-3
const Q3: f32 = f32::from_bits(0xb8a6_70cd); // -7.9365076090e-5
const Q4: f32 = f32::from_bits(0x3686_7e54); // 4.0082177293e-6
const Q5: f32 = f32::from_bits(0xb457_edbb); // -2.0109921195e-7
const HUGE: f32 = 1.0e30;
const TINY: f32 = 1.0e-30;

/// y with k added to its binary exponent (fdlibm's `SET_FLOAT_WORD(y, i + (k << 23))`).
#[inline(always)]
fn add_exponent(y: f32, k: i32) -> f32 {
    f32::from_bits((y.to_bits() as i32).wrapping_add(k.wrapping_shl(23)) as u32)
}

/// fdlibm's `expm1f`, with its branches.
fn expm1_reference(x_in: f32) -> f32 {
    let mut x = x_in;
    let negative = x.to_bits() >> 31 != 0;
    let hx = x.to_bits() & 0x7fff_ffff;
    if hx >= 0x4195_b844 {
        // |x| ≥ 27 ln 2.
        if hx >= 0x42b1_7218 {
            if hx > 0x7f80_0000 {
                return x + x; // NaN
            }
            if hx == 0x7f80_0000 {
                return if negative { -1.0 } else { x };
            }
            if x > O_THRESHOLD {
                return HUGE * HUGE; // overflow
            }
        }
        if negative {
            return TINY - 1.0;
        }
    }
    let (k, c);
    if hx > 0x3eb1_7218 {
        // |x| > ln 2 / 2: reduce by k ln 2.
        let (hi, lo);
        if hx < 0x3f85_1592 {
            (hi, lo, k) = if negative { (x + LN2_HI, -LN2_LO, -1) } else { (x - LN2_HI, LN2_LO, 1) };
        } else {
            k = (INVLN2 * x + if negative { -0.5 } else { 0.5 }) as i32;
            let t = k as f32;
            hi = x - t * LN2_HI;
            lo = t * LN2_LO;
        }
        x = hi - lo;
        c = (hi - x) - lo;
    } else if hx < 0x3300_0000 {
        // |x| < 2⁻²⁵: x itself.
        let t = HUGE + x;
        return x - (t - (HUGE + x));
    } else {
        (k, c) = (0, 0.0);
    }
    let hfx = 0.5 * x;
    let hxs = x * hfx;
    let r1 = 1.0 + hxs * (Q1 + hxs * (Q2 + hxs * (Q3 + hxs * (Q4 + hxs * Q5))));
    let t = 3.0 - r1 * hfx;
    let mut e = hxs * ((r1 - t) / (6.0 - x * t));
    if k == 0 {
        return x - (x * e - hxs);
    }
    e = x * (e - c) - c;
    e -= hxs;
    if k == -1 {
        return 0.5 * (x - e) - 0.5;
    }
    if k == 1 {
        return if x < -0.25 { -2.0 * (e - (x + 0.5)) } else { 1.0 + 2.0 * (x - e) };
    }
    if k <= -2 || k > 56 {
        return add_exponent(1.0 - (e - x), k) - 1.0;
    }
    if k < 23 {
        let t = f32::from_bits((0x3f80_0000 - (0x0100_0000 >> k)) as u32); // 1 − 2⁻ᵏ
        add_exponent(t - (e - x), k)
    } else {
        let t = f32::from_bits(((0x7f - k) << 23) as u32); // 2⁻ᵏ
        add_exponent(x - (e + t) + 1.0, k)
    }
}

/// tanh(x), bit for bit glibc 2.36's `tanhf`: the reference, with fdlibm's branches.
pub fn tanh(x: f32) -> f32 {
    let jx = x.to_bits();
    let ix = jx & 0x7fff_ffff;
    let negative = jx >> 31 != 0;
    if ix >= 0x7f80_0000 {
        return if negative { 1.0 / x - 1.0 } else { 1.0 / x + 1.0 }; // ±1, or NaN
    }
    let z = if ix < 0x41b0_0000 {
        // |x| < 22.
        if ix == 0 {
            return x;
        }
        if ix < 0x2400_0000 {
            return x * (1.0 + x); // |x| < 2⁻⁵⁵
        }
        if ix >= 0x3f80_0000 {
            1.0 - 2.0 / (expm1_reference(2.0 * x.abs()) + 2.0)
        } else {
            let t = expm1_reference(-2.0 * x.abs());
            -t / (t + 2.0)
        }
    } else {
        1.0 - TINY
    };
    if negative {
        -z
    } else {
        z
    }
}

/// Values per block of [`tanh_block`]: its three passes' arrays stay in L1.
const BLOCK: usize = 64;

/// [`tanh`] on up to [`BLOCK`] values, with every branch a select, in three passes over the block:
/// one lane's work is a long chain of dependent operations (two divisions among them), and
/// splitting it lets the CPU overlap many lanes (twice as fast as one pass here).
///
/// expm1 only sees the arguments tanh gives it and keeps: a ∈ (−2, 0) ∪ [2, 19), so its
/// reduction's k ∈ {−3, …, 0} ∪ {3, …, 27}; fdlibm's branches that cannot be taken there (k = 1,
/// k > 56, overflow, NaN) are left out. `tanh_exhaustive` checks every input.
#[inline(always)]
fn tanh_block(xs: &mut [f32]) {
    let n = xs.len().min(BLOCK);
    let (mut a_of, mut k_of, mut x_of, mut c_of) = ([0f32; BLOCK], [0i32; BLOCK], [0f32; BLOCK], [0f32; BLOCK]);
    let (mut hxs_of, mut e0_of, mut e_of) = ([0f32; BLOCK], [0f32; BLOCK], [0f32; BLOCK]);
    // Pass 1: expm1's argument and its reduction a = k ln 2 + r.
    for i in 0..n {
        let ax = xs[i].abs();
        let a = if ax.to_bits() >= 0x3f80_0000 { 2.0 * ax } else { -2.0 * ax };
        let negative = a < 0.0;
        let hx = a.to_bits() & 0x7fff_ffff;
        let v = INVLN2 * a + if negative { -0.5 } else { 0.5 };
        // C's (int) truncation. Clamped first (NaN to 0) so that the unchecked conversion is
        // defined: a saturating `as` is scalarised lane by lane.
        let v = if v.is_nan() { 0.0 } else { v.clamp(-64.0, 64.0) };
        // SAFETY: v is finite and within i32's range (clamped on the line above).
        let general: i32 = unsafe { v.to_int_unchecked() };
        // The middle range's k = −1 and the small range's k = 0 give the general formula's hi and
        // lo exactly (t·ln 2 is exact for t ∈ {−1, 0}).
        let k = if hx <= 0x3eb1_7218 {
            0
        } else if negative && hx < 0x3f85_1592 {
            -1
        } else {
            general
        };
        let t = k as f32;
        let hi = a - t * LN2_HI;
        let lo = t * LN2_LO;
        let x = hi - lo;
        (a_of[i], k_of[i], x_of[i], c_of[i]) = (a, k, x, (hi - x) - lo);
    }
    // Pass 2: the rational approximation on the reduced argument.
    for i in 0..n {
        let (x, c) = (x_of[i], c_of[i]);
        let hfx = 0.5 * x;
        let hxs = x * hfx;
        let r1 = 1.0 + hxs * (Q1 + hxs * (Q2 + hxs * (Q3 + hxs * (Q4 + hxs * Q5))));
        let t3 = 3.0 - r1 * hfx;
        let e0 = hxs * ((r1 - t3) / (6.0 - x * t3));
        (hxs_of[i], e0_of[i], e_of[i]) = (hxs, e0, (x * (e0 - c) - c) - hxs);
    }
    // Pass 3: expm1's reconstruction for its k, then tanh from it.
    for i in 0..n {
        let (a, k, x, hxs, e0, e) = (a_of[i], k_of[i], x_of[i], hxs_of[i], e0_of[i], e_of[i]);
        let reconstructed = if k == 0 {
            x - (x * e0 - hxs)
        } else if k == -1 {
            0.5 * (x - e) - 0.5
        } else if k < 0 {
            add_exponent(1.0 - (e - x), k) - 1.0
        } else if k < 23 {
            let one_minus = f32::from_bits((0x3f80_0000 - (0x0100_0000 >> k.clamp(0, 31))) as u32); // 1 − 2⁻ᵏ
            add_exponent(one_minus - (e - x), k)
        } else {
            let power = f32::from_bits(0x7f_i32.wrapping_sub(k).wrapping_shl(23) as u32); // 2⁻ᵏ
            add_exponent(x - (e + power) + 1.0, k)
        };
        let t = if a.to_bits() & 0x7fff_ffff < 0x3300_0000 { a } else { reconstructed }; // |a| < 2⁻²⁵
        let x0 = xs[i];
        let ix = x0.to_bits() & 0x7fff_ffff;
        let z = if ix >= 0x3f80_0000 { 1.0 - 2.0 / (t + 2.0) } else { -t / (t + 2.0) };
        // From |x| = 9.5 on, 1 − tanh|x| < 2⁻²⁶ and the reference rounds to exactly 1 (±∞ included).
        let z = if ix >= 0x4118_0000 { 1.0 } else { z };
        let signed = f32::from_bits(z.to_bits() | (x0.to_bits() & 0x8000_0000));
        xs[i] = if ix < 0x2400_0000 {
            x0 * (1.0 + x0) // |x| < 2⁻⁵⁵, ±0 included
        } else if ix > 0x7f80_0000 {
            x0 + x0 // NaN
        } else {
            signed
        };
    }
}

#[inline(always)]
fn tanh_lanes_portable(xs: &mut [f32]) {
    for block in xs.chunks_mut(BLOCK) {
        tanh_block(block);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
// SAFETY (for callers): only called after `is_x86_feature_detected!("avx2")`.
unsafe fn tanh_lanes_avx2(xs: &mut [f32]) {
    tanh_lanes_portable(xs);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2")]
// SAFETY (for callers): only called after `is_x86_feature_detected!` for these features. The same
// selects and IEEE operations in 16-wide registers: the lanes' bits are the portable code's.
unsafe fn tanh_lanes_avx512(xs: &mut [f32]) {
    tanh_lanes_portable(xs);
}

/// Replaces every value of `xs` by its tanh ([`tanh`], bit for bit), sixteen lanes at a time
/// where the CPU has AVX-512, eight where it has AVX2.
pub fn tanh_lanes(xs: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx512dq")
    {
        // SAFETY: the CPU has these features, checked on the lines above.
        unsafe { tanh_lanes_avx512(xs) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above.
        unsafe { tanh_lanes_avx2(xs) };
        return;
    }
    tanh_lanes_portable(xs);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every 997th bit pattern, and its two neighbours: all signs, exponents and branch edges.
    fn sweep() -> impl Iterator<Item = f32> {
        (0..=u32::MAX / 997).flat_map(|i| {
            let b = i.wrapping_mul(997);
            [b, b.wrapping_add(1), b.wrapping_sub(1)].map(f32::from_bits)
        })
    }

    fn same(a: f32, b: f32) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn lanes_equal_the_reference_bit_for_bit() {
        let xs: Vec<f32> = sweep().collect();
        let mut ys = xs.clone();
        tanh_lanes(&mut ys);
        let bad: Vec<(f32, f32, f32)> =
            xs.iter().zip(&ys).filter(|(&x, &y)| !same(tanh(x), y)).map(|(&x, &y)| (x, tanh(x), y)).take(5).collect();
        assert!(bad.is_empty(), "lanes differ from the reference at (x, reference, lanes) {bad:?}");
        let mut tail = vec![0.5f32, -3.0, 0.0, -0.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 21.99, 22.0, 1e-40];
        let expect: Vec<f32> = tail.iter().map(|&x| tanh(x)).collect();
        tanh_lanes(&mut tail[3..]); // a length that is not a multiple of 8, and the scalar tail
        tanh_lanes(&mut tail[..3]);
        assert!(tail.iter().zip(&expect).all(|(&a, &b)| same(a, b)), "{tail:?} vs {expect:?}");
    }

    #[test]
    fn the_reference_is_within_two_ulp_of_the_true_tanh() {
        for x in sweep().filter(|x| x.is_finite()) {
            let exact = (x as f64).tanh() as f32;
            let ulp = (tanh(x).to_bits() as i64 - exact.to_bits() as i64).abs();
            assert!(ulp <= 2, "tanh({x:e}) = {:e}, true value {exact:e}: {ulp} ulp apart", tanh(x));
        }
    }

    // The policies the protocols published were computed with the platform's tanhf; on glibc
    // (fdlibm's algorithm up to 2.40) this port must give the same bits.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[test]
    fn the_reference_equals_glibcs_tanhf() {
        let bad: Vec<f32> = sweep().filter(|&x| !same(tanh(x), x.tanh())).take(5).collect();
        assert!(bad.is_empty(), "tanh differs from glibc's tanhf at {bad:?}");
    }
}

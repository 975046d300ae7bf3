//! Branch-free `exp` and `ln` that the compiler vectorises over slices. The Hunt-Crossley fit
//! takes `ln` of every strain and stress once and evaluates `strain^n = exp(n ln strain)` for
//! every sample at every Levenberg-Marquardt step; the C library's scalar calls were a fifth
//! of an estimate.
//!
//! - [`exp`]: `e^x` within 2 ulp of [`f64::exp`]; 0 below -745, infinity above 709.8, NaN kept.
//! - [`exp_scaled_into`]: `out[i] = exp(n xs[i])`.
//! - [`ln`]: `ln x` within 2 ulp of [`f64::ln`] for positive normal finite `x` (only);
//!   [`ln_into`] uses [`f64::ln`] for the other inputs.
//! - The slice forms run under [`pulp::Arch::dispatch`]: compiled for each instruction set it
//!   knows (AVX-512, or AVX2 + FMA, where the CPU has them), chosen at run time. The polynomials are
//!   evaluated with fused multiply-adds ([`f64::mul_add`]): one instruction on the FMA path, a
//!   call to the correctly rounded software `fma` elsewhere, so every path gives the same bits.
//!
//! `exp`: `x = k ln 2 + r` with `k` the nearest integer to `x / ln 2` (the 1.5·2^52 shifter
//! rounds it and leaves it in the low bits), `ln 2` split in two (Cody-Waite) so that `r` is
//! exact to about 2^-60, `|r| <= ln(2)/2`; `e^r` by its Taylor series to `r^13` (the first
//! omitted term is below 5e-18 relatively); then `2^k` applied as two halves built from the
//! exponent bits, so that subnormal results and overflow to infinity come out right.

/// `e^x` (see the module doc).
#[inline]
pub fn exp(x: f64) -> f64 {
    const SHIFTER: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    const LN2_HI: f64 = 6.931_471_803_691_238e-1; // ln 2 to 32 bits
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10; // ln 2 - LN2_HI
                                                     // Taylor coefficients 1/k!, k = 13 down to 2.
    const C: [f64; 12] = [
        1.0 / 6_227_020_800.0,
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
    ];
    // NaN passes through `clamp`; the bounds keep `k` within [-1077, 1025].
    let x = x.clamp(-746.0, 710.0);
    let shifted = x * std::f64::consts::LOG2_E + SHIFTER;
    let k = shifted - SHIFTER;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p = C[0];
    for c in &C[1..] {
        p = p.mul_add(r, *c);
    }
    let e_r = p.mul_add(r, 1.0).mul_add(r, 1.0);
    // `shifted` has the exponent of 2^52, so its low bits hold `k` as an integer.
    let k_int = shifted.to_bits().wrapping_sub(SHIFTER.to_bits()) as i64;
    let half = k_int >> 1;
    let two_to = |e: i64| f64::from_bits(((e + 1023) as u64) << 52);
    e_r * two_to(half) * two_to(k_int - half)
}

/// `out[i] = exp(n * xs[i])` for equal-length slices (a shorter one bounds the loop).
pub fn exp_scaled_into(n: f64, xs: &[f64], out: &mut [f64]) {
    pulp::Arch::new().dispatch(|| {
        for (o, &x) in out.iter_mut().zip(xs) {
            *o = exp(n * x);
        }
    });
}

/// `ln x` for a positive, normal, finite `x` (anything else gives a meaningless number: see
/// [`ln_into`]). `x = 2^k m` with `m` in `[sqrt(1/2), sqrt(2))`; `ln m = 2 atanh(s)`,
/// `s = (m - 1) / (m + 1)`, `|s| <= 0.172`, by its series to `s^21` (the first omitted term is
/// below 1e-18 relatively); `k ln 2` added with `ln 2` split in two.
#[inline]
pub fn ln(x: f64) -> f64 {
    const MANTISSA: u64 = (1 << 52) - 1;
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // 1 / (2j + 1), j = 10 down to 1.
    const C: [f64; 10] = [
        1.0 / 21.0,
        1.0 / 19.0,
        1.0 / 17.0,
        1.0 / 15.0,
        1.0 / 13.0,
        1.0 / 11.0,
        1.0 / 9.0,
        1.0 / 7.0,
        1.0 / 5.0,
        1.0 / 3.0,
    ];
    let bits = x.to_bits();
    let m = f64::from_bits((bits & MANTISSA) | 1.0f64.to_bits());
    let big = m > std::f64::consts::SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let k = ((bits >> 52) as i64 - 1023 + i64::from(big)) as f64;
    let s = (m - 1.0) / (m + 1.0);
    let z = s * s;
    let mut p = C[0];
    for c in &C[1..] {
        p = p.mul_add(z, *c);
    }
    let ln_m = 2.0 * s + 2.0 * s * (z * p);
    k * LN2_HI + (ln_m + k * LN2_LO)
}

/// `out[i] = ln(xs[i])` for equal-length slices (a shorter one bounds the loop): by [`ln`],
/// then again by [`f64::ln`] where `xs[i]` is not a positive, normal, finite number.
pub fn ln_into(xs: &[f64], out: &mut [f64]) {
    let normal = |x: f64| (f64::MIN_POSITIVE..f64::INFINITY).contains(&x);
    // The same pass notes (without a branch) whether any input needs the fallback.
    let all_normal = pulp::Arch::new().dispatch(|| {
        let mut all_normal = true;
        for (o, &x) in out.iter_mut().zip(xs) {
            *o = ln(x);
            all_normal &= normal(x);
        }
        all_normal
    });
    if !all_normal {
        for (o, &x) in out.iter_mut().zip(xs) {
            if !normal(x) {
                *o = x.ln();
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place (both finite and of one sign).
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn special_values_and_range_ends() {
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(-746.0), 0.0);
        assert_eq!(exp(0.0), 1.0);
        assert!(ulps(exp(1.0), std::f64::consts::E) <= 1);
        // The largest finite result and a subnormal one.
        assert!(ulps(exp(709.78), 709.78f64.exp()) <= 2);
        let tiny = exp(-740.0);
        assert!(tiny > 0.0 && tiny < f64::MIN_POSITIVE);
        assert!((tiny - (-740.0f64).exp()).abs() <= 2.0 * 5e-324);
    }

    #[test]
    fn the_slice_forms_match_the_scalar_functions_bit_for_bit() {
        // The slice loops run compiled for the widest SIMD the CPU has; they must not round
        // differently from the scalar code.
        let xs: Vec<f64> = (1..1000).map(|i| (i as f64 / 1000.0).ln()).collect();
        let mut out = vec![0.0; xs.len()];
        exp_scaled_into(0.46, &xs, &mut out);
        for (o, x) in out.iter().zip(&xs) {
            assert_eq!(o.to_bits(), exp(0.46 * x).to_bits());
        }
        let ys: Vec<f64> = (1..1000).map(|i| i as f64 * 37.5).collect();
        ln_into(&ys, &mut out);
        for (o, y) in out.iter().zip(&ys) {
            assert_eq!(o.to_bits(), ln(*y).to_bits());
        }
    }

    #[test]
    fn ln_at_known_points_and_the_slice_fallback() {
        assert_eq!(ln(1.0), 0.0);
        assert!(ulps(ln(std::f64::consts::E), 1.0) <= 1);
        assert!(ulps(ln(2.0), std::f64::consts::LN_2) <= 1);
        assert!(ulps(ln(f64::MAX), f64::MAX.ln()) <= 2);
        assert!(ulps(ln(f64::MIN_POSITIVE), f64::MIN_POSITIVE.ln()) <= 2);
        let xs = [0.5, 1.0 + 1e-12, 3.0];
        let mut out = [0.0; 3];
        ln_into(&xs, &mut out);
        for (o, x) in out.iter().zip(&xs) {
            assert!(ulps(*o, x.ln()) <= 2);
        }
        // A zero, negative, subnormal or non-finite input gets the libm ln.
        for bad in [0.0, -1.0, 1e-310, f64::INFINITY, f64::NAN] {
            let xs = [2.0, bad];
            let mut out = [0.0; 2];
            ln_into(&xs, &mut out);
            assert_eq!(out[0], 2.0f64.ln());
            let libm = bad.ln();
            assert!(
                out[1] == libm || (out[1].is_nan() && libm.is_nan()),
                "{bad}"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn ln_within_two_ulp_of_the_standard_ln(x in f64::MIN_POSITIVE..f64::MAX) {
            prop_assert!(ulps(ln(x), x.ln()) <= 2, "x={x}: {} vs {}", ln(x), x.ln());
        }

        #[test]
        fn ln_within_two_ulp_near_one_and_where_the_fits_use_it(x in 1e-3f64..1e7) {
            // Strains (to 1) and stresses in Pa; ln changes sign at 1, where ulps are finest.
            prop_assert!(ulps(ln(x), x.ln()) <= 2, "x={x}: {} vs {}", ln(x), x.ln());
        }

        #[test]
        fn within_two_ulp_of_the_standard_exp(x in -708.0f64..709.0) {
            prop_assert!(ulps(exp(x), x.exp()) <= 2, "x={x}: {} vs {}", exp(x), x.exp());
        }

        #[test]
        fn within_two_ulp_where_the_fits_use_it(x in -60.0f64..0.0) {
            // n ln(strain) for n <= 20 and strain >= 0.05.
            prop_assert!(ulps(exp(x), x.exp()) <= 2, "x={x}: {} vs {}", exp(x), x.exp());
        }
    }
}

//! A branch-free `exp` that the compiler vectorises over slices (the Hunt-Crossley fit
//! evaluates `strain^n = exp(n ln strain)` for every sample at every Levenberg-Marquardt step;
//! the C library's scalar `exp` was a fifth of an estimate).
//!
//! - [`exp`]: `e^x` within 2 ulp of [`f64::exp`]; 0 below -745, infinity above 709.8, NaN kept.
//! - [`exp_scaled_into`]: `out[i] = exp(n xs[i])`.
//!
//! Method: `x = k ln 2 + r` with `k` the nearest integer to `x / ln 2` (the 1.5·2^52 shifter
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
        p = p * r + c;
    }
    let e_r = (p * r + 1.0) * r + 1.0;
    // `shifted` has the exponent of 2^52, so its low bits hold `k` as an integer.
    let k_int = shifted.to_bits().wrapping_sub(SHIFTER.to_bits()) as i64;
    let half = k_int >> 1;
    let two_to = |e: i64| f64::from_bits(((e + 1023) as u64) << 52);
    e_r * two_to(half) * two_to(k_int - half)
}

/// `out[i] = exp(n * xs[i])` for equal-length slices (a shorter one bounds the loop).
pub fn exp_scaled_into(n: f64, xs: &[f64], out: &mut [f64]) {
    for (o, &x) in out.iter_mut().zip(xs) {
        *o = exp(n * x);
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
    fn the_scaled_slice_form_matches_the_scalar() {
        let xs: Vec<f64> = (1..100).map(|i| (i as f64 / 100.0).ln()).collect();
        let mut out = vec![0.0; xs.len()];
        exp_scaled_into(0.46, &xs, &mut out);
        for (o, x) in out.iter().zip(&xs) {
            assert_eq!(o.to_bits(), exp(0.46 * x).to_bits());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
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

//! Kelvin-Voigt fit: `stress = K strain + eta strain_rate`, linear least squares, no intercept.
//!
//! - [`KelvinVoigt`]: `K` (Pa), `eta` (Pa s, `None` without a rate) and R² in stress space.
//! - [`fit_kelvin_voigt`]: the fit over the in-contact samples; without a rate (RG6) it fits
//!   `stress = K strain` and reports no `eta`.

use serde::Serialize;

use super::ols::{r_squared, NormalSums};
use super::{strain_span, MIN_FIT_SAMPLES, MIN_STRAIN_SPAN};

/// Kelvin-Voigt parameters in stress/strain space.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct KelvinVoigt {
    pub k_pa: f64,
    pub eta_pa_s: Option<f64>,
    pub r2: f64,
}

/// Least squares of `stress_pa = K strain + eta rate_per_s` (or `K strain` without a rate).
/// `None` below [`MIN_FIT_SAMPLES`] samples, [`MIN_STRAIN_SPAN`] of strain, or with collinear
/// strain and rate (a rate that is constant over the samples cannot be told from stiffness).
pub fn fit_kelvin_voigt(
    strain: &[f64],
    stress_pa: &[f64],
    rate_per_s: Option<&[f64]>,
) -> Option<KelvinVoigt> {
    if strain.len() < MIN_FIT_SAMPLES || strain_span(strain) < MIN_STRAIN_SPAN {
        return None;
    }
    let fit = match rate_per_s {
        Some(rate) => {
            let mut sums = NormalSums::<2>::default();
            for ((&e, &r), &s) in strain.iter().zip(rate).zip(stress_pa) {
                sums.push([e, r], s, 1.0);
            }
            let b = sums.solve()?;
            let r2 = r_squared(
                stress_pa,
                strain.iter().zip(rate).map(|(e, r)| b[0] * e + b[1] * r),
            )?;
            KelvinVoigt {
                k_pa: b[0],
                eta_pa_s: Some(b[1]),
                r2,
            }
        }
        None => {
            let mut sums = NormalSums::<1>::default();
            for (&e, &s) in strain.iter().zip(stress_pa) {
                sums.push([e], s, 1.0);
            }
            let b = sums.solve()?;
            let r2 = r_squared(stress_pa, strain.iter().map(|e| b[0] * e))?;
            KelvinVoigt {
                k_pa: b[0],
                eta_pa_s: None,
                r2,
            }
        }
    };
    Some(fit)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Compression then release at constant rate, triangle strain path.
    fn path(eps_max: f64, rate: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut strain = vec![];
        let mut rates = vec![];
        for i in 1..n {
            strain.push(eps_max * i as f64 / n as f64);
            rates.push(rate);
        }
        for i in (1..n).rev() {
            strain.push(eps_max * i as f64 / n as f64);
            rates.push(-rate);
        }
        (strain, rates)
    }

    #[test]
    fn exact_recovery_with_and_without_rate() {
        let (strain, rate) = path(0.5, 0.03, 100);
        let stress: Vec<f64> = strain
            .iter()
            .zip(&rate)
            .map(|(e, r)| 2e4 * e + 3e4 * r)
            .collect();
        let kv = fit_kelvin_voigt(&strain, &stress, Some(&rate)).unwrap();
        assert!((kv.k_pa - 2e4).abs() < 1e-6 && (kv.eta_pa_s.unwrap() - 3e4).abs() < 1e-6);
        assert!((kv.r2 - 1.0).abs() < 1e-12);
        let elastic: Vec<f64> = strain.iter().map(|e| 5e4 * e).collect();
        let kv = fit_kelvin_voigt(&strain, &elastic, None).unwrap();
        assert!((kv.k_pa - 5e4).abs() < 1e-6);
        assert_eq!(kv.eta_pa_s, None);
    }

    #[test]
    fn unsupported_data_gives_none() {
        // 0.5 % strain is below MIN_STRAIN_SPAN; five samples are below MIN_FIT_SAMPLES.
        let (strain, rate) = path(0.005, 0.03, 100);
        let stress: Vec<f64> = strain.iter().map(|e| 2e4 * e).collect();
        assert!(fit_kelvin_voigt(&strain, &stress, Some(&rate)).is_none());
        assert!(fit_kelvin_voigt(&strain[..5], &stress[..5], None).is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn noiseless_random_solids(k in 1e3f64..1e6, eta in 0.0f64..1e5, rate in 0.01f64..2.0, eps_max in 0.05f64..0.8) {
            let (strain, r) = path(eps_max, rate, 80);
            let stress: Vec<f64> = strain.iter().zip(&r).map(|(e, r)| k * e + eta * r).collect();
            let kv = fit_kelvin_voigt(&strain, &stress, Some(&r)).unwrap();
            prop_assert!((kv.k_pa - k).abs() < 1e-8 * (k + eta * rate / eps_max));
            prop_assert!((kv.eta_pa_s.unwrap() - eta).abs() < 1e-8 * (eta + k * eps_max / rate));
        }
    }
}

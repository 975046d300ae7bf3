//! Hysteresis: energy dissipated in one squeeze, and viscosity from how it grows with speed.
//!
//! - [`loop_energy_j`]: the loop integral `∮ F dx` over the compression/release path (J).
//! - [`HysteresisSqueeze`]: what one squeeze contributes (energy, speed, max strain, area).
//! - [`eta_from_hysteresis`]: `eta` from several squeezes of one object at different speeds.
//!
//! Formula. For a Kelvin-Voigt solid `sigma = K eps + eta eps_dot` squeezed at constant jaw
//! speed `v` to `eps_max` and released at the same speed, the elastic part returns what it
//! stored and the dissipated energy density is
//! `∮ sigma d eps = eta (v/L0) eps_max + eta (v/L0) eps_max = 2 eta eps_max v / L0`.
//! Times the squeezed volume `A L0` this is `E = 2 eta A eps_max v`: linear in speed, with
//! slope `2 eta A eps_max`. Rate-independent losses (friction, plastic yield) add a constant,
//! so [`eta_from_hysteresis`] regresses `E_i = E_0 + eta x_i` with `x_i = 2 A_i eps_max,i v_i`
//! and reports the slope. (For Hunt-Crossley the density is `2 eta (v/L0) eps_max^(n+1)/(n+1)`;
//! the Kelvin-Voigt form is the study's.)

use serde::Serialize;

use super::ols::fit_line;

/// Loop integral `∮ F dx` (J) along the samples in time order, with jaw closure
/// `x = -width` (m) and the trapezoid rule: compression work minus the work returned on release.
pub fn loop_energy_j(width_mm: &[f64], force_n: &[f64]) -> f64 {
    width_mm
        .windows(2)
        .zip(force_n.windows(2))
        .map(|(w, f)| 0.5 * (f[0] + f[1]) * (w[0] - w[1]) * 1e-3)
        .sum()
}

/// One squeeze's contribution to [`eta_from_hysteresis`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HysteresisSqueeze {
    pub energy_j: f64,
    pub speed_m_s: f64,
    pub max_strain: f64,
    pub contact_area_m2: f64,
}

/// Viscosity from the energy-versus-speed slope.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HysteresisViscosity {
    pub eta_pa_s: f64,
    /// The rate-independent part of the dissipated energy (intercept, J).
    pub static_energy_j: f64,
    pub r2: f64,
    pub squeezes: usize,
}

/// `eta` from squeezes of one object at different speeds (see the module doc for the formula).
/// `None` with fewer than two squeezes or when their `2 A eps_max v` do not differ.
pub fn eta_from_hysteresis(squeezes: &[HysteresisSqueeze]) -> Option<HysteresisViscosity> {
    let xs: Vec<f64> = squeezes
        .iter()
        .map(|s| 2.0 * s.contact_area_m2 * s.max_strain * s.speed_m_s)
        .collect();
    let ys: Vec<f64> = squeezes.iter().map(|s| s.energy_j).collect();
    let fit = fit_line(&xs, &ys)?;
    // Speeds that differ by less than 1e-9 relatively leave the slope undetermined.
    let spread = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - xs.iter().copied().fold(f64::INFINITY, f64::min);
    if spread <= 1e-9 * xs.iter().map(|x| x.abs()).fold(0.0, f64::max) {
        return None;
    }
    Some(HysteresisViscosity {
        eta_pa_s: fit.slope,
        static_energy_j: fit.intercept,
        r2: fit.r2,
        squeezes: squeezes.len(),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A Kelvin-Voigt squeeze on a triangular strain path: widths (mm) and forces (N).
    fn kv_loop(
        k_pa: f64,
        eta_pa_s: f64,
        l0_mm: f64,
        area_m2: f64,
        eps_max: f64,
        v_mm_s: f64,
        n: usize,
    ) -> (Vec<f64>, Vec<f64>) {
        let (mut w, mut f) = (vec![], vec![]);
        let rate = v_mm_s / l0_mm;
        for i in 0..=2 * n {
            let (eps, eps_dot) = if i <= n {
                (eps_max * i as f64 / n as f64, rate)
            } else {
                (eps_max * (2 * n - i) as f64 / n as f64, -rate)
            };
            w.push(l0_mm * (1.0 - eps));
            f.push(area_m2 * (k_pa * eps + eta_pa_s * eps_dot));
        }
        (w, f)
    }

    #[test]
    fn kelvin_voigt_loop_energy_is_exact() {
        let (area, eps_max, v) = (825e-6, 0.4, 1.6);
        let (w, f) = kv_loop(2e4, 3e4, 50.0, area, eps_max, v, 200);
        let e = loop_energy_j(&w, &f);
        // Compression samples carry +eta*rate, release -eta*rate; the turning sample belongs to
        // compression, so the first release segment averages to zero viscous force and the loop
        // misses exactly one segment's viscous work A eta rate dx.
        let expected = 2.0 * 3e4 * area * eps_max * v * 1e-3;
        let step_j = area * 3e4 * (v / 50.0) * (50.0 * eps_max / 200.0) * 1e-3;
        assert!(
            (e - (expected - step_j)).abs() < 1e-12 * expected.max(1.0),
            "{e} vs {expected}"
        );
    }

    #[test]
    fn elastic_loop_dissipates_nothing_and_open_paths_count_work() {
        let (w, f) = kv_loop(2e4, 0.0, 50.0, 825e-6, 0.4, 1.6, 100);
        assert!(loop_energy_j(&w, &f).abs() < 1e-12);
        // Compression only: the stored elastic work 0.5 K A L0 eps^2.
        let (w, f) = (w[..=100].to_vec(), f[..=100].to_vec());
        let stored = 0.5 * 2e4 * 825e-6 * 50e-3 * 0.4 * 0.4;
        assert!((loop_energy_j(&w, &f) - stored).abs() < 1e-12);
    }

    #[test]
    fn eta_needs_two_different_speeds() {
        let s = HysteresisSqueeze {
            energy_j: 0.01,
            speed_m_s: 0.0016,
            max_strain: 0.4,
            contact_area_m2: 825e-6,
        };
        assert!(eta_from_hysteresis(&[s]).is_none());
        assert!(eta_from_hysteresis(&[s, s]).is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn eta_is_recovered_from_kelvin_voigt_squeezes(
            k_pa in 1e3f64..1e5, eta_pa_s in 1e2f64..1e5, l0_mm in 20.0f64..90.0,
            eps_max in 0.1f64..0.7, static_j in 0.0f64..0.01,
        ) {
            let area = 825e-6;
            let squeezes: Vec<HysteresisSqueeze> = [1.6, 30.0, 80.0]
                .iter()
                .map(|&v| {
                    let n = 2000;
                    let (w, f) = kv_loop(k_pa, eta_pa_s, l0_mm, area, eps_max, v, n);
                    // Add back the segment the discrete turning point loses (see above).
                    let step = area * eta_pa_s * (v / l0_mm) * (l0_mm * eps_max / n as f64) * 1e-3;
                    HysteresisSqueeze {
                        energy_j: loop_energy_j(&w, &f) + step + static_j,
                        speed_m_s: v * 1e-3,
                        max_strain: eps_max,
                        contact_area_m2: area,
                    }
                })
                .collect();
            let fit = eta_from_hysteresis(&squeezes).unwrap();
            prop_assert!((fit.eta_pa_s - eta_pa_s).abs() < 1e-6 * eta_pa_s, "{fit:?}");
            prop_assert!((fit.static_energy_j - static_j).abs() < 1e-9);
            prop_assert_eq!(fit.squeezes, 3);
        }
    }
}

//! A small Levenberg-Marquardt solver for fits with a handful of parameters, on nalgebra.
//!
//! - [`NormalEquations`]: what the model returns at a parameter point: `J^T J`, `J^T r` and the
//!   cost `sum r^2` (accumulated in one pass over the data, so `J` is never stored).
//! - [`levenberg_marquardt`]: damped Gauss-Newton with Marquardt's diagonal damping, in
//!   parameters scaled by the caller's typical magnitudes; returns the best point found.

use nalgebra::{SMatrix, SVector};

/// Normal equations of a least-squares problem at one parameter point.
#[derive(Clone, Copy, Debug)]
pub struct NormalEquations<const N: usize> {
    /// `J^T J`, upper triangle only (row <= column; the matrix is symmetric).
    pub jtj: SMatrix<f64, N, N>,
    pub jtr: SVector<f64, N>,
    pub cost: f64,
}

impl<const N: usize> Default for NormalEquations<N> {
    fn default() -> Self {
        Self {
            jtj: SMatrix::zeros(),
            jtr: SVector::zeros(),
            cost: 0.0,
        }
    }
}

impl<const N: usize> NormalEquations<N> {
    /// Adds one residual `r` with gradient `j` (d r / d params).
    #[inline]
    pub fn push(&mut self, r: f64, j: [f64; N]) {
        for a in 0..N {
            self.jtr[a] += r * j[a];
            for b in a..N {
                self.jtj[(a, b)] += j[a] * j[b];
            }
        }
        self.cost += r * r;
    }

    /// The sums over rows `0..len` (`row(i)` = residual and gradient), in two interleaved
    /// partial sums so that the additions of consecutive rows do not wait on each other.
    pub fn sum_rows(len: usize, row: impl Fn(usize) -> (f64, [f64; N])) -> Self {
        let (mut even, mut odd) = (Self::default(), Self::default());
        for i in (0..len / 2).map(|i| 2 * i) {
            let (r, j) = row(i);
            even.push(r, j);
            let (r, j) = row(i + 1);
            odd.push(r, j);
        }
        if len % 2 == 1 {
            let (r, j) = row(len - 1);
            even.push(r, j);
        }
        Self {
            jtj: even.jtj + odd.jtj,
            jtr: even.jtr + odd.jtr,
            cost: even.cost + odd.cost,
        }
    }

    /// `J^T J` in full (mirrors the upper triangle).
    pub fn jtj_full(&self) -> SMatrix<f64, N, N> {
        SMatrix::from_fn(|i, j| self.jtj[(i.min(j), i.max(j))])
    }
}

/// Relative cost decrease below which the search ends: after an accepted step that gained
/// less, or before evaluating a lightly damped step predicted to gain less. Near the minimum
/// the cost falls quadratically, so the parameters are then within about the square root of
/// it of the minimum (relatively; measured: within 5e-7 of a search run to 1e-12 on the 2,000
/// recordings of BENCHMARKS.md): far inside one standard error of any fit to noisy data.
pub const MIN_RELATIVE_GAIN: f64 = 1e-9;

/// Result of a Levenberg-Marquardt run.
#[derive(Clone, Copy, Debug)]
pub struct LmSolution<const N: usize> {
    pub params: SVector<f64, N>,
    pub cost: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// Minimises `sum r^2` from `start`. `scale` holds a typical magnitude per parameter (all
/// positive); the solver steps in `params / scale`. `eval` returns the normal equations at a
/// point, or `None` where the model is undefined (such a step counts as a failed step).
///
/// Stops when an accepted step lowers the cost by less than [`MIN_RELATIVE_GAIN`] or the next
/// lightly damped (`lambda <= 1e-3`) step is predicted to, when the scaled step is below
/// `1e-10`, when the damping exceeds `1e12`, or after `max_iterations`.
pub fn levenberg_marquardt<const N: usize>(
    start: SVector<f64, N>,
    scale: SVector<f64, N>,
    max_iterations: usize,
    mut eval: impl FnMut(&SVector<f64, N>) -> Option<NormalEquations<N>>,
) -> Option<LmSolution<N>> {
    let mut params = start;
    let mut current = eval(&params)?;
    if !current.cost.is_finite() {
        return None;
    }
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        // Scaled problem: J_q = J diag(scale).
        let full = current.jtj_full();
        let jtj = SMatrix::<f64, N, N>::from_fn(|i, j| full[(i, j)] * scale[i] * scale[j]);
        let jtr = current.jtr.component_mul(&scale);
        let mut damped = jtj;
        for i in 0..N {
            damped[(i, i)] += lambda * jtj[(i, i)].max(1e-12 * jtj.diagonal().max());
        }
        let step = damped.cholesky().map(|c| c.solve(&(-jtr)));
        let Some(step) = step.filter(|s| s.iter().all(|v| v.is_finite())) else {
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
            continue;
        };
        // Lightly damped, the step is Gauss-Newton's: when even its predicted decrease (the
        // linearised model's) is negligible, the point is the minimum; save its evaluation.
        let predicted = -2.0 * step.dot(&jtr) - (jtj * step).dot(&step);
        if lambda <= 1e-3 && predicted < MIN_RELATIVE_GAIN * current.cost {
            converged = true;
            break;
        }
        let candidate = params + step.component_mul(&scale);
        match eval(&candidate).filter(|t| t.cost.is_finite() && t.cost <= current.cost) {
            Some(trial) => {
                let relative_gain =
                    (current.cost - trial.cost) / current.cost.max(f64::MIN_POSITIVE);
                let step_size = step.amax();
                params = candidate;
                current = trial;
                lambda = (lambda / 3.0).max(1e-12);
                if relative_gain < MIN_RELATIVE_GAIN || step_size < 1e-10 || current.cost == 0.0 {
                    converged = true;
                    break;
                }
            }
            None => {
                lambda *= 4.0;
                if lambda > 1e12 {
                    converged = step.amax() < 1e-6;
                    break;
                }
            }
        }
    }
    Some(LmSolution {
        params,
        cost: current.cost,
        iterations,
        converged,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};
    use proptest::prelude::*;

    /// y = a exp(-b x) + c sampled without noise.
    fn exp_problem(a: f64, b: f64, c: f64) -> Vec<(f64, f64)> {
        (0..50)
            .map(|i| {
                let x = i as f64 * 0.1;
                (x, a * (-b * x).exp() + c)
            })
            .collect()
    }

    fn eval_exp(data: &[(f64, f64)], p: &Vector3<f64>) -> Option<NormalEquations<3>> {
        let mut ne = NormalEquations::default();
        for &(x, y) in data {
            let e = (-p[1] * x).exp();
            ne.push(p[0] * e + p[2] - y, [e, -p[0] * x * e, 1.0]);
        }
        Some(ne)
    }

    #[test]
    fn recovers_an_exponential_with_badly_scaled_parameters() {
        let data = exp_problem(2.0e4, 0.7, -300.0);
        let sol = levenberg_marquardt(
            Vector3::new(1.0e4, 0.3, 0.0),
            Vector3::new(1.0e4, 1.0, 100.0),
            200,
            |p| eval_exp(&data, p),
        )
        .unwrap();
        assert!(sol.converged);
        assert!((sol.params[0] - 2.0e4).abs() < 1e-5, "{:?}", sol.params);
        assert!((sol.params[1] - 0.7).abs() < 1e-9);
        assert!((sol.params[2] + 300.0).abs() < 1e-5);
    }

    #[test]
    fn undefined_start_is_none() {
        let r = levenberg_marquardt(Vector2::new(1.0, 1.0), Vector2::new(1.0, 1.0), 10, |_| None);
        assert!(r.is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn recovers_random_exponentials(a in 1.0f64..1e5, b in 0.1f64..2.0, c in -1e3f64..1e3, f in 0.5f64..1.5) {
            let data = exp_problem(a, b, c);
            let sol = levenberg_marquardt(
                Vector3::new(a * f, b * f, c * f),
                Vector3::new(a * f, 1.0, (c * f).abs().max(1.0)),
                500,
                |p| eval_exp(&data, p),
            ).unwrap();
            prop_assert!((sol.params[0] - a).abs() < 1e-6 * a, "{:?}", sol.params);
            prop_assert!((sol.params[1] - b).abs() < 1e-6);
        }
    }
}

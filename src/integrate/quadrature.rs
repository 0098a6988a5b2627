//! Numerical quadrature: Gauss–Legendre rules and an adaptive composite rule.

use std::ops::{Add, Mul};
use std::sync::OnceLock;

/// Nodes and weights of the n-point Gauss–Legendre rule on [−1, 1], by Newton iteration on
/// the Legendre polynomial P_n (recurrence `(k+1)P_{k+1} = (2k+1)x P_k − k P_{k−1}`).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    for i in 0..n {
        // Initial guess: Chebyshev-like approximation of the i-th root.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut derivative = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 1..n {
                let p2 = ((2 * k + 1) as f64 * x * p1 - k as f64 * p0) / (k + 1) as f64;
                p0 = p1;
                p1 = p2;
            }
            derivative = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / derivative;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        nodes[i] = x;
        weights[i] = 2.0 / ((1.0 - x * x) * derivative * derivative);
    }
    (nodes, weights)
}

/// The 8-point Gauss–Legendre rule, computed once.
pub fn gauss_legendre_8() -> &'static (Vec<f64>, Vec<f64>) {
    static RULE: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    RULE.get_or_init(|| gauss_legendre(8))
}

/// Composite 8-point Gauss–Legendre rule with `panels` equal panels on [a, b].
pub fn composite_gauss<T>(f: &impl Fn(f64) -> T, a: f64, b: f64, panels: usize, zero: T) -> T
where
    T: Copy + Add<Output = T> + Mul<f64, Output = T>,
{
    let (nodes, weights) = gauss_legendre_8();
    let h = (b - a) / panels as f64;
    let mut sum = zero;
    for p in 0..panels {
        let mid = a + (p as f64 + 0.5) * h;
        for (x, w) in nodes.iter().zip(weights) {
            sum = sum + f(mid + 0.5 * h * x) * (w * 0.5 * h);
        }
    }
    sum
}

/// Convergence settings of [`adaptive_gauss`].
#[derive(Clone, Copy, Debug)]
pub struct Convergence {
    /// Panels of the first estimate.
    pub start_panels: usize,
    pub rel_tol: f64,
    pub abs_tol: f64,
}

/// Adaptive composite Gauss–Legendre: doubles the panel count from `start_panels` until two
/// successive estimates differ by at most `rel_tol·|I| + abs_tol` (`norm` returns the
/// difference and the magnitude), or 2¹⁴ panels. Returns the finer estimate.
pub fn adaptive_gauss<T>(
    f: &impl Fn(f64) -> T,
    a: f64,
    b: f64,
    convergence: Convergence,
    zero: T,
    norm: impl Fn(T, T) -> (f64, f64),
) -> T
where
    T: Copy + Add<Output = T> + Mul<f64, Output = T>,
{
    let Convergence {
        start_panels,
        rel_tol,
        abs_tol,
    } = convergence;
    if b <= a || !(b - a).is_finite() {
        return zero;
    }
    let mut panels = start_panels.max(1);
    let mut coarse = composite_gauss(f, a, b, panels, zero);
    while panels < (1 << 14) {
        panels *= 2;
        let fine = composite_gauss(f, a, b, panels, zero);
        let (difference, magnitude) = norm(fine, coarse);
        if difference <= rel_tol * magnitude + abs_tol {
            return fine;
        }
        coarse = fine;
    }
    coarse
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_8_matches_tabulated_values() {
        // Abramowitz & Stegun, table 25.4.
        let (x, w) = gauss_legendre_8();
        let mut pairs: Vec<(f64, f64)> = x.iter().cloned().zip(w.iter().cloned()).collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!((pairs[7].0 - 0.960_289_856_497_536_3).abs() < 1e-15);
        assert!((pairs[7].1 - 0.101_228_536_290_376_3).abs() < 1e-15);
        assert!((pairs[4].0 - 0.183_434_642_495_649_8).abs() < 1e-15);
        assert!((pairs[4].1 - 0.362_683_783_378_362).abs() < 1e-15);
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
    }

    #[test]
    fn adaptive_rule_integrates_a_sharp_exponential() {
        // ∫_0^60 exp(−t/1.2) dt = 1.2 (1 − e^{−50}).
        let exact = 1.2 * (1.0 - (-50.0f64).exp());
        let got = adaptive_gauss(
            &|t: f64| (-t / 1.2).exp(),
            0.0,
            60.0,
            Convergence {
                start_panels: 2,
                rel_tol: 1e-12,
                abs_tol: 0.0,
            },
            0.0,
            |a: f64, b: f64| ((a - b).abs(), a.abs()),
        );
        assert!((got - exact).abs() < 1e-12 * exact, "{got} vs {exact}");
    }
}

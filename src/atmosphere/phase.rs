//! Phase functions (sr⁻¹), normalised so that their integral over the sphere is 1.

use std::f64::consts::PI;

/// Rayleigh phase function: `P_R(ν) = 3 / (16π) · (1 + ν²)`, ν = cosine of the scattering angle.
#[inline]
pub fn rayleigh_phase(nu: f64) -> f64 {
    3.0 / (16.0 * PI) * (1.0 + nu * nu)
}

/// Cornette–Shanks phase function (Bruneton 2017's `MiePhaseFunction`):
/// `P_M(ν) = 3/(8π) · (1 − g²)/(2 + g²) · (1 + ν²) / (1 + g² − 2gν)^{3/2}`.
#[inline]
pub fn cornette_shanks_phase(g: f64, nu: f64) -> f64 {
    let k = 3.0 / (8.0 * PI) * (1.0 - g * g) / (2.0 + g * g);
    let denom = (1.0 + g * g - 2.0 * g * nu).max(1e-300);
    k * (1.0 + nu * nu) / (denom * denom.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ P dω = 2π ∫_{-1}^{1} P(ν) dν, midpoint rule with many steps.
    fn sphere_integral(p: impl Fn(f64) -> f64) -> f64 {
        let n = 200_000;
        let dnu = 2.0 / n as f64;
        (0..n)
            .map(|i| p(-1.0 + (i as f64 + 0.5) * dnu) * dnu)
            .sum::<f64>()
            * 2.0
            * PI
    }

    #[test]
    fn phase_functions_are_normalised() {
        assert!((sphere_integral(rayleigh_phase) - 1.0).abs() < 1e-9);
        // Cornette–Shanks is normalised for every g; the midpoint rule resolves the forward
        // peak of g = 0.8 to 1e-6 with 200 000 steps.
        for g in [0.0, 0.5, 0.8, -0.5] {
            let i = sphere_integral(|nu| cornette_shanks_phase(g, nu));
            assert!((i - 1.0).abs() < 1e-6, "g = {g}: {i}");
        }
    }
}

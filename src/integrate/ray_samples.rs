//! The quadrature along a view ray of the precomputation's integrators: samples at equal
//! steps and log-linear weights, exact for exponential densities and transmittances.

use super::geometry::radius_along_ray;
use super::transmittance::{densities, transmittance_along_ray, TransmittanceSource};
use crate::atmosphere::BandAtmosphere;
use crate::mapping::{self, distance_to_nearest_atmosphere_boundary, Shell};
use glam::DVec3;

/// `(A(κ), B(κ))` with `A = ∫_0^1 (1 − s) e^{−κs} ds = (1 − e^{−κ})/κ − B` and
/// `B = ∫_0^1 s e^{−κs} ds = (1 − (1 + κ) e^{−κ})/κ²` (Taylor series for |κ| < 1e-3).
#[inline]
fn exponential_segment_factors(kappa: f64) -> (f64, f64) {
    if kappa.abs() < 1e-3 {
        (
            0.5 - kappa / 6.0 + kappa * kappa / 24.0,
            0.5 - kappa / 3.0 + kappa * kappa / 8.0,
        )
    } else {
        let e = (-kappa).exp();
        let b = (1.0 - (1.0 + kappa) * e) / (kappa * kappa);
        ((1.0 - e) / kappa - b, b)
    }
}

/// Quadrature weights for `∫_0^D g(d) h(d) dd` from samples at `d_i = i·Δ`, i = 0..=n, where
/// g is positive and roughly exponential along the ray (view transmittance × density) and h
/// smooth (sun transmittance, or scattering density ÷ scattering coefficient). Returns `W_i`
/// with `∫ g h ≈ Σ W_i h_i`. On an interval with `g_i, g_{i+1} > 0`, g is taken exponential
/// (`κ = ln(g_i/g_{i+1})`) and h linear: `∫ = Δ·g_i·(h_i A(κ) + h_{i+1} B(κ))`; where one end
/// is 0 both are taken linear: `∫ = Δ·((g_i/3 + g_{i+1}/6) h_i + (g_i/6 + g_{i+1}/3) h_{i+1})`.
///
/// Exact for exponential densities and transmittance whatever the optical depth of an
/// interval, which Bruneton's trapezoid is not (docs/ARCHITECTURE.md, § Integrators).
pub fn log_linear_weights(delta: f64, g: &[DVec3]) -> Vec<DVec3> {
    let n = g.len();
    let mut weights = vec![DVec3::ZERO; n];
    for i in 0..n.saturating_sub(1) {
        for band in 0..3 {
            let (g0, g1) = (g[i][band], g[i + 1][band]);
            if g0 > 0.0 && g1 > 0.0 {
                let (a, b) = exponential_segment_factors((g0 / g1).ln());
                weights[i][band] += delta * g0 * a;
                weights[i + 1][band] += delta * g0 * b;
            } else if g0 > 0.0 || g1 > 0.0 {
                weights[i][band] += delta * (g0 / 3.0 + g1 / 6.0);
                weights[i + 1][band] += delta * (g0 / 6.0 + g1 / 3.0);
            }
        }
    }
    weights
}

/// The sample points of a view ray to the nearest boundary, `d_i = i·Δ` for i = 0..=n: the
/// spacing Δ, and per sample the view transmittance `T(x, y_i)` and the densities `ρ(y_i)`.
pub struct RaySamples {
    pub dx: f64,
    pub transmittance: Vec<DVec3>,
    pub densities: Vec<DVec3>,
}

impl RaySamples {
    #[allow(clippy::too_many_arguments)] // the ray and how to sample it
    pub fn new(
        source: &impl TransmittanceSource,
        atm: &BandAtmosphere,
        shell: &Shell,
        r: f64,
        mu: f64,
        ray_r_mu_intersects_ground: bool,
        samples: usize,
    ) -> RaySamples {
        let ground = ray_r_mu_intersects_ground;
        let dx = distance_to_nearest_atmosphere_boundary(shell, r, mu, ground) / samples as f64;
        let (transmittance, densities) = (0..=samples)
            .map(|i| {
                let d = i as f64 * dx;
                let r_d = mapping::clamp_radius(shell, radius_along_ray(r, mu, d));
                (
                    transmittance_along_ray(source, shell, r, mu, d, ground),
                    densities(atm, r_d - atm.bottom_radius_km),
                )
            })
            .unzip();
        RaySamples {
            dx,
            transmittance,
            densities,
        }
    }

    /// Weights `(W_R,i, W_M,i)` of single scattering: `(R, M) = E_sun (β_R Σ W_R,i T_sun,i,
    /// β_M Σ W_M,i T_sun,i)`, from [`log_linear_weights`] of `T_i ρ_R,i` and `T_i ρ_M,i`.
    pub fn single_scattering_weights(&self) -> Vec<(DVec3, DVec3)> {
        let g = |k: usize| -> Vec<DVec3> {
            self.transmittance
                .iter()
                .zip(&self.densities)
                .map(|(t, rho)| *t * rho[k])
                .collect()
        };
        let w_r = log_linear_weights(self.dx, &g(0));
        let w_m = log_linear_weights(self.dx, &g(1));
        w_r.into_iter().zip(w_m).collect()
    }

    /// Weights `W_i` of a scattering-density integral: `L = Σ W_i J_i`. J is proportional to
    /// the local scattering coefficient `σ = β_R ρ_R + β_M ρ_M`, so the weights come from
    /// [`log_linear_weights`] of `T_i σ_i` applied to the smooth `J_i/σ_i` (0 where σ = 0).
    pub fn density_weights(&self, atm: &BandAtmosphere) -> Vec<DVec3> {
        let sigma: Vec<DVec3> = self
            .densities
            .iter()
            .map(|rho| atm.rayleigh_scattering_per_km * rho.x + atm.mie_scattering_per_km * rho.y)
            .collect();
        let g: Vec<DVec3> = self
            .transmittance
            .iter()
            .zip(&sigma)
            .map(|(t, s)| *t * *s)
            .collect();
        log_linear_weights(self.dx, &g)
            .into_iter()
            .zip(&sigma)
            .map(|(w, s)| {
                let f = |w: f64, s: f64| if s > 0.0 { w / s } else { 0.0 };
                DVec3::new(f(w.x, s.x), f(w.y, s.y), f(w.z, s.z))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫_0^D e^{−t/H} (1 + t/L) dt in closed form against the weights with few samples.
    #[test]
    fn log_linear_weights_are_exact_for_exponential_times_linear() {
        let (big_d, h, l) = (60.0, 1.2, 30.0);
        let n = 10;
        let delta = big_d / n as f64;
        let g: Vec<DVec3> = (0..=n)
            .map(|i| DVec3::splat((-(i as f64 * delta) / h).exp()))
            .collect();
        let w = log_linear_weights(delta, &g);
        let got: f64 = (0..=n).map(|i| w[i].x * (1.0 + i as f64 * delta / l)).sum();
        // ∫ e^{-t/H} dt = H(1 − e^{−D/H}); ∫ t e^{−t/H} dt = H²(1 − (1 + D/H) e^{−D/H}).
        let e = (-big_d / h).exp();
        let want = h * (1.0 - e) + h * h * (1.0 - (1.0 + big_d / h) * e) / l;
        assert!(((got - want) / want).abs() < 1e-12, "{got} vs {want}");
        // The trapezoid on the same samples (H = 1.2 km sampled every 6 km) is more than
        // twice the integral: the test discriminates.
        let trapezoid: f64 = (0..=n)
            .map(|i| {
                let k = if i == 0 || i == n { 0.5 } else { 1.0 };
                k * delta * g[i].x * (1.0 + i as f64 * delta / l)
            })
            .sum();
        assert!((trapezoid - want) / want > 1.0);
    }

    #[test]
    fn log_linear_weights_fall_back_to_linear_at_zeros() {
        // g = max(0, 1 − t) sampled at 0, 0.5, 1: the linear rule is exact for g·1.
        let g = [DVec3::ONE, DVec3::splat(0.5), DVec3::ZERO];
        let w = log_linear_weights(0.5, &g);
        let total: f64 = w.iter().map(|w| w.x).sum();
        // First interval is log-linear: ∫_0^0.5 of e^{−2 ln2 t} = 0.5 (1 − 0.5)/ln 2.
        let want = 0.5 * 0.5 / 2f64.ln() + 0.5 * 0.5 / 2.0;
        assert!((total - want).abs() < 1e-12, "{total} vs {want}");
        assert_eq!(
            log_linear_weights(1.0, &[DVec3::ZERO; 4]),
            vec![DVec3::ZERO; 4]
        );
    }
}

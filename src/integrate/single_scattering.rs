//! Single scattering (Bruneton 2017 §"Single scattering"): the sunlight scattered once along a
//! view ray, phase functions not applied (`(R, M)` per band, W m⁻² sr⁻¹ nm⁻¹ per unit phase),
//! by the precomputation's quadrature ([`single_scattering`]) or with no tables
//! ([`single_scattering_direct`]); both share the sun's part of the integrand
//! ([`sunlight_along_ray`]).

use super::geometry::{radius_along_ray, sun_cosine_along_ray};
use super::quadrature::{adaptive_gauss, Convergence};
use super::ray_samples::RaySamples;
use super::transmittance::{
    densities, optical_depth_direct, transmittance_from_optical_depth, transmittance_to_sun,
    vec_norm, DirectTransmittance, TransmittanceSource,
};
use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase, BandAtmosphere};
use crate::mapping::{self, distance_to_nearest_atmosphere_boundary, ScatteringParams, Shell};
use glam::DVec3;

/// The sun's part of the single-scattering integrand at distance `d` along the view ray
/// `(r, mu, mu_s, nu)`: the radius there, `r_d = clamp(sqrt(d² + 2 r mu d + r²))` (km), and
/// the transmittance to the sun [`transmittance_to_sun`]`(r_d, mu_s_d)`, with `mu_s_d` by
/// [`sun_cosine_along_ray`].
#[inline]
pub fn sunlight_along_ray(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    shell: &Shell,
    (r, mu, mu_s, nu): (f64, f64, f64, f64),
    d: f64,
) -> (f64, DVec3) {
    let r_d = mapping::clamp_radius(shell, radius_along_ray(r, mu, d));
    let mu_s_d = sun_cosine_along_ray(r, mu_s, nu, d, r_d);
    (r_d, transmittance_to_sun(source, atm, r_d, mu_s_d))
}

/// Single-scattering integrand at distance `d` along the view ray `(r, mu, mu_s, nu)`
/// (Bruneton's `ComputeSingleScatteringIntegrand`): `T(x, y) · T_sun(y) · (ρ_R(y), ρ_M(y))`,
/// returned as (Rayleigh, Mie) per band, with `T_sun` from [`sunlight_along_ray`] and the view
/// transmittance `T(x, y) = view_transmittance(d)` (asked for only where the sun is seen):
/// [`super::transmittance_along_ray`] for table look-ups, `exp(−τ)` by quadrature for the
/// direct integral.
pub fn single_scattering_integrand(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    shell: &Shell,
    ray: (f64, f64, f64, f64),
    d: f64,
    view_transmittance: impl Fn(f64) -> DVec3,
) -> (DVec3, DVec3) {
    let (r_d, sun) = sunlight_along_ray(source, atm, shell, ray, d);
    if sun == DVec3::ZERO {
        return (DVec3::ZERO, DVec3::ZERO);
    }
    let t = view_transmittance(d) * sun;
    let rho = densities(atm, r_d - atm.bottom_radius_km);
    (t * rho.x, t * rho.y)
}

/// Single scattering along the view ray of `p` to the nearest boundary, phase not applied
/// (Bruneton's `ComputeSingleScattering`, with [`super::log_linear_weights`] in place of the
/// trapezoid, see [`RaySamples::single_scattering_weights`]), `samples` intervals:
/// `(R, M) = E_sun · (β_R, β_M) · ∫ T(x, y) T_sun(y) (ρ_R, ρ_M)(y) dy`. The weights hold
/// `T ρ`, so only the sun's part of the integrand ([`sunlight_along_ray`]) is evaluated per
/// sample.
pub fn single_scattering(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    p: ScatteringParams,
    samples: usize,
) -> (DVec3, DVec3) {
    let (r, mu, mu_s, nu, ground) = (p.r, p.mu, p.mu_s, p.nu, p.ray_r_mu_intersects_ground);
    let shell = Shell::of(atm);
    let ray = RaySamples::new(source, atm, &shell, r, mu, ground, samples);
    let mut rayleigh = DVec3::ZERO;
    let mut mie = DVec3::ZERO;
    for (i, (w_r, w_m)) in ray.single_scattering_weights().iter().enumerate() {
        let d = i as f64 * ray.dx;
        let (_, sun) = sunlight_along_ray(source, atm, &shell, (r, mu, mu_s, nu), d);
        rayleigh += *w_r * sun;
        mie += *w_m * sun;
    }
    (
        rayleigh * atm.solar_irradiance * atm.rayleigh_scattering_per_km,
        mie * atm.solar_irradiance * atm.mie_scattering_per_km,
    )
}

/// Single scattering along the view ray of `p` with no tables: the same integral as
/// [`single_scattering`], the integrand [`single_scattering_integrand`] with the
/// transmittances by adaptive quadrature ([`optical_depth_direct`]) and the outer integral by
/// adaptive Gauss–Legendre converged to 1e-7 relative, split at the closest approach to the
/// planet centre.
pub fn single_scattering_direct(atm: &BandAtmosphere, p: ScatteringParams) -> (DVec3, DVec3) {
    let (r, mu, mu_s, nu, ground) = (p.r, p.mu, p.mu_s, p.nu, p.ray_r_mu_intersects_ground);
    let shell = Shell::of(atm);
    let direct = DirectTransmittance::new(atm);
    let d_max = distance_to_nearest_atmosphere_boundary(&shell, r, mu, ground);
    // (Rayleigh, Mie) packed in one 6-vector as two DVec3 for the quadrature.
    #[derive(Clone, Copy)]
    struct Pair(DVec3, DVec3);
    impl std::ops::Add for Pair {
        type Output = Pair;
        fn add(self, o: Pair) -> Pair {
            Pair(self.0 + o.0, self.1 + o.1)
        }
    }
    impl std::ops::Mul<f64> for Pair {
        type Output = Pair;
        fn mul(self, k: f64) -> Pair {
            Pair(self.0 * k, self.1 * k)
        }
    }
    let view_transmittance =
        |d: f64| transmittance_from_optical_depth(optical_depth_direct(atm, r, mu, d));
    let integrand = |d: f64| {
        let ray = (r, mu, mu_s, nu);
        let (rayleigh, mie) =
            single_scattering_integrand(&direct, atm, &shell, ray, d, view_transmittance);
        Pair(rayleigh, mie)
    };
    let norm = |a: Pair, b: Pair| {
        let (d0, m0) = vec_norm(a.0, b.0);
        let (d1, m1) = vec_norm(a.1, b.1);
        (d0.max(d1), m0.max(m1))
    };
    let mut breaks = vec![0.0, d_max];
    let closest = -r * mu;
    if closest > 0.0 && closest < d_max {
        breaks.push(closest);
    }
    breaks.sort_by(f64::total_cmp);
    let mut total = Pair(DVec3::ZERO, DVec3::ZERO);
    for w in breaks.windows(2) {
        if w[1] > w[0] {
            total = total
                + adaptive_gauss(
                    &integrand,
                    w[0],
                    w[1],
                    Convergence {
                        start_panels: 4,
                        rel_tol: 1e-7,
                        abs_tol: 0.0,
                    },
                    Pair(DVec3::ZERO, DVec3::ZERO),
                    norm,
                );
        }
    }
    (
        total.0 * atm.solar_irradiance * atm.rayleigh_scattering_per_km,
        total.1 * atm.solar_irradiance * atm.mie_scattering_per_km,
    )
}

/// Radiance from single scattering (R, M) with the phase functions applied:
/// `R · P_R(ν) + M · P_M(g, ν)`.
#[inline]
pub fn single_scattering_radiance(
    atm: &BandAtmosphere,
    rayleigh: DVec3,
    mie: DVec3,
    nu: f64,
) -> DVec3 {
    rayleigh * rayleigh_phase(nu) + mie * cornette_shanks_phase(atm.mie_phase_g, nu)
}

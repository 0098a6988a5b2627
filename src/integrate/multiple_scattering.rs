//! Multiple scattering (Bruneton 2017 §"Multiple scattering"): the scattering density of an
//! order from the radiance of the order before and the light reflected by the ground, and its
//! integral along a view ray.

use super::geometry::{
    radius_along_ray, sun_cosine_along_ray, view_and_sun_directions, SphereGrid,
};
use super::ray_samples::RaySamples;
use super::transmittance::{densities, transmittance_along_ray, TransmittanceSource};
use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase, BandAtmosphere};
use crate::mapping::{
    self, clamp_cosine, distance_to_bottom_atmosphere_boundary, ray_intersects_ground,
    ScatteringParams, Shell,
};
use glam::DVec3;
use std::f64::consts::PI;

/// Radiance arriving at a point of radius r from direction zenith-cosine `mu`, with the sun at
/// zenith-cosine `mu_s` and view–sun cosine `nu`, after a given number of scattering events,
/// phase functions applied; `ground` says whether the ray hits the ground.
pub trait RadianceSource {
    fn radiance(&self, r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool) -> DVec3;
}

impl<F: Fn(f64, f64, f64, f64, bool) -> DVec3> RadianceSource for F {
    fn radiance(&self, r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool) -> DVec3 {
        self(r, mu, mu_s, nu, ground)
    }
}

/// The ground as seen from radius `r` along the directions of zenith cosine `cos θ` that hit
/// it: the distance `d` to it (km) and the transmittance `T(x, x_g)` of the way there.
#[derive(Clone, Copy, Debug)]
pub struct GroundHit {
    pub distance_km: f64,
    pub transmittance: DVec3,
}

impl GroundHit {
    /// The ground hit of the directions of zenith cosine `cos_theta` from radius `r`, `None`
    /// if they miss the ground.
    pub fn along(
        source: &impl TransmittanceSource,
        shell: &Shell,
        r: f64,
        cos_theta: f64,
    ) -> Option<GroundHit> {
        ray_intersects_ground(shell, r, cos_theta).then(|| {
            let d = distance_to_bottom_atmosphere_boundary(shell, r, cos_theta);
            GroundHit {
                distance_km: d,
                transmittance: transmittance_along_ray(source, shell, r, cos_theta, d, true),
            }
        })
    }

    /// The light the Lambertian ground reflects back along the direction `omega_i` (from the
    /// point at `(0, 0, r)`): `T(x, x_g) · (albedo/π) · E(n·ω_s)`, with `n` the ground's
    /// normal at `x_g = x + d ω_i` and `E(mu_s)` the ground irradiance (W m⁻² nm⁻¹) under the
    /// sun at zenith cosine `mu_s`.
    #[inline]
    pub fn reflected_radiance(
        &self,
        atm: &BandAtmosphere,
        r: f64,
        (omega_i, omega_s): (DVec3, DVec3),
        ground_irradiance: &impl Fn(f64) -> DVec3,
    ) -> DVec3 {
        let normal = (DVec3::Z * r + omega_i * self.distance_km).normalize();
        self.transmittance * atm.ground_albedo * (1.0 / PI) * ground_irradiance(normal.dot(omega_s))
    }
}

/// Scattering density of order n at `p` (r, mu, mu_s, nu; Bruneton's `ComputeScatteringDensity`):
/// `J = ∫_{4π} (β_R ρ_R P_R(ω·ω_i) + β_M ρ_M P_M(ω·ω_i)) L_i(ω_i) dω_i`, where
/// `L_i = L_{n−1}(r, ω_i) + T(x, x_g) · (albedo/π) · E_{n−2}(x_g)` adds the light reflected by
/// the ground point x_g that ω_i hits ([`GroundHit`]). Midpoint rule ([`SphereGrid`]) with
/// `polar_samples` × 2·`polar_samples` directions in (θ, φ).
pub fn scattering_density(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    p: ScatteringParams,
    incoming: &impl RadianceSource,
    ground_irradiance: &impl Fn(f64) -> DVec3,
    polar_samples: usize,
) -> DVec3 {
    let ScatteringParams {
        r, mu, mu_s, nu, ..
    } = p;
    let shell = Shell::of(atm);
    let (omega, omega_s) = view_and_sun_directions(mu, mu_s, nu);
    let grid = SphereGrid::new(polar_samples);
    let rho = densities(atm, r - atm.bottom_radius_km);
    let beta_r = atm.rayleigh_scattering_per_km * rho.x;
    let beta_m = atm.mie_scattering_per_km * rho.y;
    let mut sum = DVec3::ZERO;
    for l in 0..polar_samples {
        let row = grid.row(l);
        let ground = GroundHit::along(source, &shell, r, row.1);
        for m in 0..2 * polar_samples {
            let (omega_i, domega) = grid.direction(row, m);
            let nu1 = omega_s.dot(omega_i);
            let mut radiance = incoming.radiance(r, omega_i.z, mu_s, nu1, ground.is_some());
            if let Some(hit) = &ground {
                radiance += hit.reflected_radiance(atm, r, (omega_i, omega_s), ground_irradiance);
            }
            let nu2 = omega.dot(omega_i);
            sum += radiance
                * (beta_r * rayleigh_phase(nu2)
                    + beta_m * cornette_shanks_phase(atm.mie_phase_g, nu2))
                * domega;
        }
    }
    sum
}

/// Multiple scattering of order n along the view ray of `p` (Bruneton's
/// `ComputeMultipleScattering` with [`RaySamples::density_weights`]):
/// `L_n = ∫ T(x, y) J_n(y, ω, ω_s) dy` to the nearest boundary, `samples` intervals; at
/// distance d, `r_d`, `mu_d = (r mu + d)/r_d`, `mu_s_d = (r mu_s + d nu)/r_d`.
pub fn multiple_scattering(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    p: ScatteringParams,
    density: &impl RadianceSource,
    samples: usize,
) -> DVec3 {
    let (r, mu, mu_s, nu, ground) = (p.r, p.mu, p.mu_s, p.nu, p.ray_r_mu_intersects_ground);
    let shell = Shell::of(atm);
    let ray = RaySamples::new(source, atm, &shell, r, mu, ground, samples);
    let mut sum = DVec3::ZERO;
    for (i, w) in ray.density_weights(atm).iter().enumerate() {
        let d_i = i as f64 * ray.dx;
        let r_i = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d_i));
        let mu_i = clamp_cosine((r * mu + d_i) / r_i);
        let mu_s_i = sun_cosine_along_ray(r, mu_s, nu, d_i, r_i);
        sum += density.radiance(r_i, mu_i, mu_s_i, nu, ground) * *w;
    }
    sum
}

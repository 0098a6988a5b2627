//! Transmittance (Bruneton 2017 §"Transmittance"): the optical depth of a ray segment by
//! adaptive quadrature or Bruneton's trapezoid, the transmittance to the top boundary from a
//! source (quadrature or table), between two points of a ray, and to the sun.

use super::geometry::radius_along_ray;
use super::quadrature::{adaptive_gauss, Convergence};
use crate::atmosphere::BandAtmosphere;
use crate::mapping::{
    self, clamp_cosine, distance_to_top_atmosphere_boundary, safe_sqrt, Shell, TableSizes,
};
use crate::tables::TransmittanceTable;
use glam::DVec3;

/// Source of the transmittance to the top boundary T(r, mu) and of its optical depth τ(r, mu)
/// (ground ignored).
pub trait TransmittanceSource {
    /// T(r, mu): what a single transmittance (to the top, to the sun) is read as.
    fn to_top(&self, r: f64, mu: f64) -> DVec3;
    /// τ(r, mu): what the transmittance between two points of a ray is computed from.
    fn optical_depth_to_top(&self, r: f64, mu: f64) -> DVec3;
}

/// Transmittance by adaptive quadrature of the optical depth: no tables.
pub struct DirectTransmittance<'a> {
    pub atmosphere: &'a BandAtmosphere,
    pub shell: Shell,
}

impl<'a> DirectTransmittance<'a> {
    pub fn new(atmosphere: &'a BandAtmosphere) -> Self {
        DirectTransmittance {
            atmosphere,
            shell: Shell::of(atmosphere),
        }
    }
}

impl TransmittanceSource for DirectTransmittance<'_> {
    fn to_top(&self, r: f64, mu: f64) -> DVec3 {
        transmittance_from_optical_depth(self.optical_depth_to_top(r, mu))
    }
    fn optical_depth_to_top(&self, r: f64, mu: f64) -> DVec3 {
        let d = distance_to_top_atmosphere_boundary(&self.shell, r, mu);
        optical_depth_direct(self.atmosphere, r, mu, d)
    }
}

/// Transmittance from a table being read (bilinear look-ups, [`TransmittanceTable`]).
pub struct TransmittanceLookup<'a> {
    pub shell: Shell,
    pub sizes: TableSizes,
    pub table: &'a TransmittanceTable,
}

impl TransmittanceSource for TransmittanceLookup<'_> {
    #[inline]
    fn to_top(&self, r: f64, mu: f64) -> DVec3 {
        let (u, v) = mapping::transmittance_uv(&self.shell, &self.sizes, r, mu);
        self.table.transmittance_at(u, v)
    }
    #[inline]
    fn optical_depth_to_top(&self, r: f64, mu: f64) -> DVec3 {
        let (u, v) = mapping::transmittance_uv(&self.shell, &self.sizes, r, mu);
        self.table.optical_depth_at(u, v)
    }
}

impl TransmittanceSource for crate::tables::TableSet {
    fn to_top(&self, r: f64, mu: f64) -> DVec3 {
        self.transmittance_to_top(r, mu)
    }
    fn optical_depth_to_top(&self, r: f64, mu: f64) -> DVec3 {
        self.optical_depth_to_top(r, mu)
    }
}

/// `exp(−τ)` per band.
#[inline]
pub fn transmittance_from_optical_depth(tau: DVec3) -> DVec3 {
    DVec3::new((-tau.x).exp(), (-tau.y).exp(), (-tau.z).exp())
}

/// Optical depth per band from the density integrals (∫ρ_R, ∫ρ_M, ∫ρ_O) in km:
/// `τ = β_R ∫ρ_R + β_M,ext ∫ρ_M + β_O ∫ρ_O`.
#[inline]
pub fn optical_depth_from_density_integrals(atm: &BandAtmosphere, integrals: DVec3) -> DVec3 {
    atm.rayleigh_scattering_per_km * integrals.x
        + atm.mie_extinction_per_km * integrals.y
        + atm.absorption_extinction_per_km * integrals.z
}

/// The three constituent densities at altitude `h` (km), skipping absent constituents.
#[inline]
pub fn densities(atm: &BandAtmosphere, altitude_km: f64) -> DVec3 {
    DVec3::new(
        if atm.has_rayleigh() {
            atm.rayleigh_density.density(altitude_km)
        } else {
            0.0
        },
        if atm.has_mie() {
            atm.mie_density.density(altitude_km)
        } else {
            0.0
        },
        if atm.has_absorption() {
            atm.absorption_density.density(altitude_km)
        } else {
            0.0
        },
    )
}

/// Density integrals (∫ρ_R dt, ∫ρ_M dt, ∫ρ_O dt) in km over [0, d] along the ray (r, mu), by
/// adaptive Gauss–Legendre quadrature split where the integrand is not smooth: the closest
/// approach to the centre and the radii of every profile kink (layer boundaries, tent ends).
/// Converged to 1e-10 relative. Below the ground the densities clamp (as Bruneton's do).
pub fn density_integrals_direct(atm: &BandAtmosphere, r: f64, mu: f64, d: f64) -> DVec3 {
    density_integrals_converged(atm, r, mu, d, DENSITY_CONVERGENCE)
}

/// The convergence of [`density_integrals_direct`]: each smooth piece starts from one 8-node
/// panel, since between kinks the profiles are smooth enough that 1, 2, 4… panels converge
/// as tightly as 2, 4, 8… at half the evaluations.
pub(super) const DENSITY_CONVERGENCE: Convergence = Convergence {
    start_panels: 1,
    rel_tol: 1e-10,
    abs_tol: 1e-14,
};

/// [`density_integrals_direct`] with the given convergence of each smooth piece.
pub(super) fn density_integrals_converged(
    atm: &BandAtmosphere,
    r: f64,
    mu: f64,
    d: f64,
    convergence: Convergence,
) -> DVec3 {
    if d.is_nan() || d <= 0.0 || !d.is_finite() {
        return DVec3::ZERO;
    }
    let bottom = atm.bottom_radius_km;
    let mut breaks = vec![0.0, d];
    let closest = -r * mu;
    if closest > 0.0 && closest < d {
        breaks.push(closest);
    }
    // The ground itself: below it the exponential profiles clamp at 1.
    let mut kinks = vec![0.0];
    for profile in [
        &atm.rayleigh_density,
        &atm.mie_density,
        &atm.absorption_density,
    ] {
        kinks.extend(profile.kink_altitudes_km());
    }
    for h in kinks {
        let radius = bottom + h;
        let discriminant = r * r * (mu * mu - 1.0) + radius * radius;
        if discriminant >= 0.0 {
            for t in [closest - discriminant.sqrt(), closest + discriminant.sqrt()] {
                if t > 0.0 && t < d {
                    breaks.push(t);
                }
            }
        }
    }
    breaks.sort_by(f64::total_cmp);
    let integrand = |t: f64| densities(atm, radius_along_ray(r, mu, t) - bottom);
    let mut total = DVec3::ZERO;
    for w in breaks.windows(2) {
        if w[1] > w[0] {
            total += adaptive_gauss(&integrand, w[0], w[1], convergence, DVec3::ZERO, vec_norm);
        }
    }
    total
}

/// The error and the magnitude of a quadrature estimate of vectors: `(max|a − b|, max|a|)`.
pub(super) fn vec_norm(a: DVec3, b: DVec3) -> (f64, f64) {
    ((a - b).abs().max_element(), a.abs().max_element())
}

/// Optical depth per band over [0, d] along (r, mu), by [`density_integrals_direct`].
pub fn optical_depth_direct(atm: &BandAtmosphere, r: f64, mu: f64, d: f64) -> DVec3 {
    optical_depth_from_density_integrals(atm, density_integrals_direct(atm, r, mu, d))
}

/// Bruneton's `ComputeOpticalLengthToTopAtmosphereBoundary` for all three profiles at once:
/// trapezoid rule with `samples` intervals over the distance to the top.
pub fn density_integrals_to_top_trapezoid(
    atm: &BandAtmosphere,
    shell: &Shell,
    r: f64,
    mu: f64,
    samples: usize,
) -> DVec3 {
    let dx = distance_to_top_atmosphere_boundary(shell, r, mu) / samples as f64;
    let mut sum = DVec3::ZERO;
    for i in 0..=samples {
        let d_i = i as f64 * dx;
        let r_i = radius_along_ray(r, mu, d_i);
        let weight = if i == 0 || i == samples { 0.5 } else { 1.0 };
        sum += densities(atm, r_i - atm.bottom_radius_km) * (weight * dx);
    }
    sum
}

/// Transmittance between the point (r, mu) and the point at distance `d` along the ray, from
/// two optical depths to the top (Bruneton's `GetTransmittance`, whose ratio of two
/// transmittances is a difference of optical depths here): not hitting the ground,
/// `T = exp(τ(r_d, mu_d) − τ(r, mu))`; hitting it, `T = exp(τ(r, −mu) − τ(r_d, −mu_d))`;
/// both clamped to ≤ 1.
pub fn transmittance_along_ray(
    source: &impl TransmittanceSource,
    shell: &Shell,
    r: f64,
    mu: f64,
    d: f64,
    ray_r_mu_intersects_ground: bool,
) -> DVec3 {
    let r_d = mapping::clamp_radius(shell, radius_along_ray(r, mu, d));
    let mu_d = clamp_cosine((r * mu + d) / r_d);
    let (near, far) = if ray_r_mu_intersects_ground {
        (
            source.optical_depth_to_top(r_d, -mu_d),
            source.optical_depth_to_top(r, -mu),
        )
    } else {
        (
            source.optical_depth_to_top(r, mu),
            source.optical_depth_to_top(r_d, mu_d),
        )
    };
    transmittance_from_optical_depth(optical_depth_difference(near, far))
}

/// The optical depth between two points from their depths to the top along the same ray,
/// `max(τ_near − τ_far, 0)` per band (interpolation can make the difference slightly
/// negative; a NaN gives 0, a transmittance of 1).
#[inline]
fn optical_depth_difference(near: DVec3, far: DVec3) -> DVec3 {
    (near - far).max(DVec3::ZERO)
}

/// Visible fraction of the sun disc above the planet's horizon at radius r, as Bruneton's
/// `GetTransmittanceToSun` approximates it:
/// `smoothstep(−sin θ_h·α, sin θ_h·α, mu_s − cos θ_h)` with `sin θ_h = bottom/r`,
/// `cos θ_h = −sqrt(1 − sin² θ_h)` and α the sun's angular radius.
#[inline]
pub fn sun_visible_fraction(atm: &BandAtmosphere, r: f64, mu_s: f64) -> f64 {
    let sin_theta_h = (atm.bottom_radius_km / r).min(1.0);
    let cos_theta_h = -safe_sqrt(1.0 - sin_theta_h * sin_theta_h);
    let edge = sin_theta_h * atm.sun_angular_radius_rad;
    smoothstep(-edge, edge, mu_s - cos_theta_h)
}

/// GLSL `smoothstep`: 0 below `a`, 1 above `b`, `3t² − 2t³` between.
#[inline]
pub fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = mapping::clamp_nan_low((x - a) / (b - a), 0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Transmittance to the sun: `T(r, mu_s) ·` [`sun_visible_fraction`].
#[inline]
pub fn transmittance_to_sun(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    r: f64,
    mu_s: f64,
) -> DVec3 {
    let fraction = sun_visible_fraction(atm, r, mu_s);
    if fraction == 0.0 {
        DVec3::ZERO
    } else {
        source.to_top(r, mu_s) * fraction
    }
}

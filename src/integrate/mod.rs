//! The physics of Bruneton 2017 as plain functions of (r, mu, mu_s, nu), in f64. Lengths in
//! km, coefficients in km⁻¹, radiance in W m⁻² sr⁻¹ nm⁻¹ (per band), irradiance W m⁻² nm⁻¹.
//!
//! Every integrator takes its inputs — transmittance, lower-order radiance, ground irradiance —
//! as arguments, so the same function serves the "direct" method (no tables: transmittance by
//! adaptive quadrature) and the precomputation (table look-ups).
//!
//! Along Bruneton's sections: [`transmittance`], [`single_scattering`],
//! [`multiple_scattering`] (the scattering density and its integral along the view ray) and
//! [`irradiance`] (ground irradiance); what they share is in [`geometry`] (points along a ray,
//! directions, the sphere's midpoint grid), [`ray_samples`] (the view-ray quadrature of the
//! precomputation) and [`quadrature`] (Gauss–Legendre). Every public item is re-exported
//! here.

pub mod geometry;
pub mod irradiance;
pub mod multiple_scattering;
pub mod quadrature;
pub mod ray_samples;
pub mod single_scattering;
pub mod transmittance;

pub use geometry::{
    radius_along_ray, sun_cosine_along_ray, view_and_sun_directions, DensityQuadrature, PolarRow,
    SphereDirections, SphereGrid,
};
pub use irradiance::{direct_irradiance, indirect_irradiance};
pub use multiple_scattering::{multiple_scattering, scattering_density, GroundHit, RadianceSource};
pub use ray_samples::{log_linear_weights, RaySamples};
pub use single_scattering::{
    single_scattering, single_scattering_direct, single_scattering_integrand,
    single_scattering_radiance, sunlight_along_ray,
};
pub use transmittance::{
    densities, density_integrals_direct, density_integrals_to_top_trapezoid, optical_depth_direct,
    optical_depth_from_density_integrals, smoothstep, sun_visible_fraction,
    transmittance_along_ray, transmittance_from_optical_depth, transmittance_to_sun,
    DirectTransmittance, TransmittanceLookup, TransmittanceSource,
};

/// Sample counts of Bruneton 2017's reference implementation, used by the precomputation
/// (all but [`bruneton_samples::TRANSMITTANCE`]).
pub mod bruneton_samples {
    /// Trapezoid samples of Bruneton's optical length to the top boundary
    /// ([`super::density_integrals_to_top_trapezoid`]); the precomputation integrates the
    /// transmittance adaptively instead ([`super::density_integrals_direct`]).
    pub const TRANSMITTANCE: usize = 500;
    /// Trapezoid samples of the single-scattering integral along a view ray.
    pub const SINGLE_SCATTERING: usize = 50;
    /// Polar samples of Bruneton's scattering-density sphere (2× as many in azimuth); the
    /// precomputation uses [`super::DENSITY_QUADRATURE`] instead.
    pub const SCATTERING_DENSITY: usize = 16;
    /// Polar samples over the whole sphere for indirect irradiance (half are used).
    pub const INDIRECT_IRRADIANCE: usize = 32;
    /// Trapezoid samples of the multiple-scattering integral along a view ray.
    pub const MULTIPLE_SCATTERING: usize = 50;
}

/// The scattering-density rule of the precomputation: the sphere split at the local horizon,
/// 4 Gauss–Legendre rows below it, 12 above, 32 azimuths, at the cost of Bruneton's 16 × 32
/// midpoint grid ([`BRUNETON_DENSITY_QUADRATURE`]), which steps over the bright horizon band
/// that lights shadowed air at twilight (docs/ARCHITECTURE.md, § Integrators).
pub const DENSITY_QUADRATURE: DensityQuadrature = DensityQuadrature::HorizonSplit {
    ground: 4,
    sky: 12,
    azimuths: 32,
};

/// Bruneton 2017's scattering-density rule: the 16 × 32 midpoint grid.
pub const BRUNETON_DENSITY_QUADRATURE: DensityQuadrature = DensityQuadrature::Midpoint {
    polar: bruneton_samples::SCATTERING_DENSITY,
};

#[cfg(test)]
mod tests;

//! Ground irradiance (Bruneton 2017 §"Ground irradiance"): the direct irradiance of the sun
//! and the indirect irradiance of the sky of one order, on a horizontal surface.

use super::geometry::SphereGrid;
use super::multiple_scattering::RadianceSource;
use super::transmittance::TransmittanceSource;
use crate::atmosphere::BandAtmosphere;
use crate::mapping::safe_sqrt;
use glam::DVec3;

/// Direct irradiance on a horizontal surface at radius r (Bruneton's
/// `ComputeDirectIrradiance`): `E = E_sun · T(r, mu_s) · c̄`, with the average cosine over the
/// sun disc `c̄ = 0` for `mu_s < −α`, `mu_s` for `mu_s > α`, `(mu_s + α)²/(4α)` between.
pub fn direct_irradiance(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    r: f64,
    mu_s: f64,
) -> DVec3 {
    let alpha = atm.sun_angular_radius_rad;
    let average_cosine = if mu_s < -alpha {
        0.0
    } else if mu_s > alpha {
        mu_s
    } else {
        (mu_s + alpha) * (mu_s + alpha) / (4.0 * alpha)
    };
    if average_cosine == 0.0 {
        return DVec3::ZERO;
    }
    atm.solar_irradiance * source.to_top(r, mu_s) * average_cosine
}

/// Indirect irradiance on a horizontal surface at radius r from the sky of one scattering order
/// (Bruneton's `ComputeIndirectIrradiance`): `E = ∫_{2π} L(ω) ω_z dω`, midpoint rule
/// ([`SphereGrid`]) with `polar_samples/2` × 2·`polar_samples` directions over the upper
/// hemisphere.
pub fn indirect_irradiance(
    r: f64,
    mu_s: f64,
    sky: &impl RadianceSource,
    polar_samples: usize,
) -> DVec3 {
    let grid = SphereGrid::new(polar_samples);
    let omega_s = DVec3::new(safe_sqrt(1.0 - mu_s * mu_s), 0.0, mu_s);
    let mut sum = DVec3::ZERO;
    for j in 0..polar_samples / 2 {
        let row = grid.row(j);
        for i in 0..2 * polar_samples {
            let (omega, domega) = grid.direction(row, i);
            let nu = omega.dot(omega_s);
            sum += sky.radiance(r, omega.z, mu_s, nu, false) * (omega.z * domega);
        }
    }
    sum
}

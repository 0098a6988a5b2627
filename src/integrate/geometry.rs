//! The geometry shared by the integrators: points along a view ray, the directions of the
//! parameters (mu, mu_s, nu), and the midpoint grid of directions over the sphere.

use crate::mapping::{clamp_cosine, safe_sqrt};
use glam::DVec3;
use std::f64::consts::PI;

/// Radius at distance `d` along the ray (r, mu): `r_d = sqrt(d² + 2 r mu d + r²)`.
#[inline]
pub fn radius_along_ray(r: f64, mu: f64, d: f64) -> f64 {
    safe_sqrt(d * d + 2.0 * r * mu * d + r * r)
}

/// The sun zenith cosine at distance `d` along a view ray, where the radius is `r_d`:
/// `mu_s_d = clamp((r mu_s + d nu)/r_d, −1, 1)`.
#[inline]
pub fn sun_cosine_along_ray(r: f64, mu_s: f64, nu: f64, d: f64, r_d: f64) -> f64 {
    clamp_cosine((r * mu_s + d * nu) / r_d)
}

/// The view and sun directions of the parameters (mu, mu_s, nu) in the frame whose z axis is
/// the zenith and whose x axis is the view's azimuth: `ω = (sqrt(1 − mu²), 0, mu)`,
/// `ω_s = ((nu − mu mu_s)/ω_x, sqrt(1 − ω_s,x² − mu_s²), mu_s)`.
pub fn view_and_sun_directions(mu: f64, mu_s: f64, nu: f64) -> (DVec3, DVec3) {
    let omega = DVec3::new(safe_sqrt(1.0 - mu * mu), 0.0, mu);
    let sun_x = if omega.x == 0.0 {
        0.0
    } else {
        (nu - mu * mu_s) / omega.x
    };
    let sun_y = safe_sqrt(1.0 - sun_x * sun_x - mu_s * mu_s);
    (omega, DVec3::new(sun_x, sun_y, mu_s))
}

/// The midpoint rule over the sphere of directions: polar rows `θ_l = (l + ½)Δ` and azimuths
/// `φ_m = (m + ½)Δ` with `Δ = π/n` for `n` polar samples (2n azimuths cover the circle), each
/// direction `ω = (cos φ sin θ, sin φ sin θ, cos θ)` weighted by its solid angle
/// `dω = Δ² sin θ` (sr).
#[derive(Clone, Copy, Debug)]
pub struct SphereGrid {
    /// `Δ = π/n`, rad.
    step: f64,
}

impl SphereGrid {
    /// The grid of `polar_samples` rows over [0, π].
    pub fn new(polar_samples: usize) -> SphereGrid {
        SphereGrid {
            step: PI / polar_samples as f64,
        }
    }

    /// `(sin θ_l, cos θ_l)` of polar row `l`.
    #[inline]
    pub fn row(&self, l: usize) -> (f64, f64) {
        ((l as f64 + 0.5) * self.step).sin_cos()
    }

    /// The direction of azimuth `m` in the row `(sin θ, cos θ)`, and its solid angle (sr).
    #[inline]
    pub fn direction(&self, (sin_theta, cos_theta): (f64, f64), m: usize) -> (DVec3, f64) {
        let phi = (m as f64 + 0.5) * self.step;
        let omega = DVec3::new(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta);
        (omega, self.step * self.step * sin_theta)
    }
}

//! What the marches of [`super`] share: the radial profile of one ray (its steps' radii,
//! scattering coefficients and integration weights), which depends only on where the ray
//! starts and its zenith cosine, so one profile serves every azimuth of a direction-table row
//! and of a multiple-scattering texel's band of directions.

use crate::atmosphere::BandAtmosphere;
use crate::integrate::densities;
use crate::mapping::{self, Shell};
use glam::DVec3;

/// One step of a [`RayProfile`], at the middle of its interval.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProfileStep {
    /// Distance (km) from the camera (not from where the ray enters the atmosphere).
    pub distance: f64,
    /// Radius (km) at the step.
    pub r: f64,
    /// `T(0, t_i)·∫₀^Δ e^{−σ_t s} ds` per band (km): the view transmittance to the step's start
    /// times the integral of the transmittance over the step, the weight of a source constant
    /// over it.
    pub weight: DVec3,
    /// Rayleigh and Mie scattering coefficients at the step (km⁻¹).
    pub rayleigh: DVec3,
    pub mie: DVec3,
}

/// The steps of a ray through the atmosphere: `steps` equal intervals of its length, each
/// sampled at its middle; `transmittance` the view transmittance to its end,
/// `exp(−Σ σ_t,i Δ)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RayProfile {
    pub steps: Vec<ProfileStep>,
    pub transmittance: DVec3,
    /// Distance (km) from the camera to the ray's end.
    pub end: f64,
}

/// `∫₀^Δ e^{−σ s} ds = Δ·(1 − e^{−σΔ})/(σΔ)` per band, and `e^{−σΔ}`; below σΔ = 1e-3 the
/// quotient is its series `1 − x/2 + x²/6` (within 1e-12, where `1 − e^{−x}` cancels).
#[inline]
pub fn step_weights(extinction: DVec3, dt: f64) -> (DVec3, DVec3) {
    let one = |sigma: f64| {
        let x = (sigma * dt).max(0.0);
        let segment = (-x).exp();
        let quotient = if x > 1e-3 {
            (1.0 - segment) / x
        } else {
            1.0 - x * (0.5 - x / 6.0)
        };
        (quotient * dt, segment)
    };
    let (a, b, c) = (one(extinction.x), one(extinction.y), one(extinction.z));
    (DVec3::new(a.0, b.0, c.0), DVec3::new(a.1, b.1, c.1))
}

/// The scattering and extinction coefficients (km⁻¹) at altitude `altitude_km`:
/// `σ_R = β_R ρ_R`, `σ_M = β_M ρ_M`, `σ_t = β_R ρ_R + β_M,ext ρ_M + β_O ρ_O`.
#[inline]
pub fn coefficients(atm: &BandAtmosphere, altitude_km: f64) -> (DVec3, DVec3, DVec3) {
    let rho = densities(atm, altitude_km);
    let rayleigh = atm.rayleigh_scattering_per_km * rho.x;
    let mie = atm.mie_scattering_per_km * rho.y;
    let extinction =
        rayleigh + atm.mie_extinction_per_km * rho.y + atm.absorption_extinction_per_km * rho.z;
    (rayleigh, mie, extinction)
}

/// Radius at distance `t` along a ray from radius `r` with zenith cosine `mu`:
/// `sqrt(r² + t² + 2 r mu t)` (clamped at 0 under the root).
#[inline]
pub fn radius_at(r: f64, mu: f64, t: f64) -> f64 {
    (r * r + t * (t + 2.0 * r * mu)).max(0.0).sqrt()
}

impl RayProfile {
    /// Fills the profile of the ray from a camera at radius `r_camera` (km) with zenith cosine
    /// `mu_camera`, on the side `ground` (the ray ends on the ground, else at the top): from
    /// where it enters the atmosphere (the camera inside it) to that end, in `steps` steps.
    /// A ray that misses the atmosphere gets no steps and transmittance 1.
    pub fn fill(
        &mut self,
        atm: &BandAtmosphere,
        shell: &Shell,
        (r_camera, mu_camera): (f64, f64),
        ground: bool,
        steps: usize,
    ) {
        self.steps.clear();
        self.transmittance = DVec3::ONE;
        self.end = 0.0;
        // The sun does not move where a ray enters.
        let Some((r, mu, _, entry)) =
            mapping::enter_atmosphere(shell, r_camera, mu_camera, 1.0, 0.0)
        else {
            return;
        };
        let length = if ground {
            mapping::distance_to_bottom_atmosphere_boundary(shell, r, mu)
        } else {
            mapping::distance_to_top_atmosphere_boundary(shell, r, mu)
        };
        let length = if length.is_finite() {
            length.max(0.0)
        } else {
            0.0
        };
        self.end = entry + length;
        let steps = steps.max(1);
        let dt = length / steps as f64;
        let bottom = shell.bottom_radius_km;
        let mut transmittance = DVec3::ONE;
        for i in 0..steps {
            let t = (i as f64 + 0.5) * dt;
            let r_t = mapping::clamp_radius(shell, radius_at(r, mu, t));
            let (rayleigh, mie, extinction) = coefficients(atm, r_t - bottom);
            let (integral, segment) = step_weights(extinction, dt);
            self.steps.push(ProfileStep {
                distance: entry + t,
                r: r_t,
                weight: transmittance * integral,
                rayleigh,
                mie,
            });
            transmittance *= segment;
        }
        self.transmittance = transmittance;
    }
}

/// The clamped density of `profile` at 8 altitudes `h` (km): the lane twin of
/// [`crate::atmosphere::DensityProfile::density`] (the layer by `h < width` of the first,
/// `exp_term·exp(exp_scale·h) + linear·h + constant` clamped to [0, 1], NaN → 0).
#[inline]
pub fn density_x8(profile: &crate::atmosphere::DensityProfile, h: wide::f32x8) -> wide::f32x8 {
    use wide::{f32x8, CmpLt};
    let layer = |l: &crate::atmosphere::DensityProfileLayer| {
        let s = |x: f64| f32x8::splat(x as f32);
        let e = if l.exp_term == 0.0 {
            f32x8::ZERO
        } else {
            s(l.exp_term) * (s(l.exp_scale_per_km) * h).exp()
        };
        s(l.linear_term_per_km).mul_add(h, e + s(l.constant_term))
    };
    let d = match profile.layers.as_slice() {
        [only] => layer(only),
        [lower, upper, ..] => {
            let below = h.cmp_lt(f32x8::splat(lower.width_km as f32));
            below.blend(layer(lower), layer(upper))
        }
        [] => f32x8::ZERO,
    };
    crate::simd::clamp_unit(d)
}

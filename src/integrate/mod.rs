//! The physics of Bruneton 2017 as plain functions of (r, mu, mu_s, nu), in f64. Lengths in
//! km, coefficients in km⁻¹, radiance in W m⁻² sr⁻¹ nm⁻¹ (per band), irradiance W m⁻² nm⁻¹.
//!
//! Every integrator takes its inputs — transmittance, lower-order radiance, ground irradiance —
//! as arguments, so the same function serves the "direct" method (no tables: transmittance by
//! adaptive quadrature) and the precomputation (table look-ups).

pub mod quadrature;

use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase, BandAtmosphere};
use crate::mapping::{
    self, clamp_cosine, distance_to_bottom_atmosphere_boundary,
    distance_to_nearest_atmosphere_boundary, distance_to_top_atmosphere_boundary,
    ray_intersects_ground, safe_sqrt, Shell, TableSizes,
};
use crate::tables::Table2;
use glam::DVec3;
use quadrature::{adaptive_gauss, Convergence};
use std::f64::consts::PI;

/// Sample counts of Bruneton 2017's reference implementation, used by the precomputation.
pub mod bruneton_samples {
    /// Trapezoid samples of the optical length to the top boundary.
    pub const TRANSMITTANCE: usize = 500;
    /// Trapezoid samples of the single-scattering integral along a view ray.
    pub const SINGLE_SCATTERING: usize = 50;
    /// Polar samples of the scattering-density sphere (2× as many in azimuth).
    pub const SCATTERING_DENSITY: usize = 16;
    /// Polar samples over the whole sphere for indirect irradiance (half are used).
    pub const INDIRECT_IRRADIANCE: usize = 32;
    /// Trapezoid samples of the multiple-scattering integral along a view ray.
    pub const MULTIPLE_SCATTERING: usize = 50;
}

/// Source of the transmittance to the top boundary T(r, mu) (ground ignored).
pub trait TransmittanceSource {
    fn to_top(&self, r: f64, mu: f64) -> DVec3;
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
        let d = distance_to_top_atmosphere_boundary(&self.shell, r, mu);
        transmittance_from_optical_depth(optical_depth_direct(self.atmosphere, r, mu, d))
    }
}

/// Transmittance from a table being read (bilinear look-up).
pub struct TransmittanceLookup<'a> {
    pub shell: Shell,
    pub sizes: TableSizes,
    pub table: &'a Table2,
}

impl TransmittanceSource for TransmittanceLookup<'_> {
    #[inline]
    fn to_top(&self, r: f64, mu: f64) -> DVec3 {
        let (u, v) = mapping::transmittance_uv(&self.shell, &self.sizes, r, mu);
        self.table.bilinear(u, v)
    }
}

impl TransmittanceSource for crate::tables::TableSet {
    fn to_top(&self, r: f64, mu: f64) -> DVec3 {
        self.transmittance_to_top(r, mu)
    }
}

/// `exp(−τ)` per band.
#[inline]
pub fn transmittance_from_optical_depth(tau: DVec3) -> DVec3 {
    DVec3::new((-tau.x).exp(), (-tau.y).exp(), (-tau.z).exp())
}

/// Radius at distance `d` along the ray (r, mu): `r_d = sqrt(d² + 2 r mu d + r²)`.
#[inline]
pub fn radius_along_ray(r: f64, mu: f64, d: f64) -> f64 {
    safe_sqrt(d * d + 2.0 * r * mu * d + r * r)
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
            total += adaptive_gauss(
                &integrand,
                w[0],
                w[1],
                Convergence {
                    start_panels: 2,
                    rel_tol: 1e-10,
                    abs_tol: 1e-14,
                },
                DVec3::ZERO,
                vec_norm,
            );
        }
    }
    total
}

fn vec_norm(a: DVec3, b: DVec3) -> (f64, f64) {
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
/// two transmittance-to-top values (Bruneton's `GetTransmittance`):
/// not hitting the ground, `T = T(r, mu) / T(r_d, mu_d)`; hitting it,
/// `T = T(r_d, −mu_d) / T(r, −mu)`; both clamped to ≤ 1 (and 0 when the divisor is 0).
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
    let (num, den) = if ray_r_mu_intersects_ground {
        (source.to_top(r_d, -mu_d), source.to_top(r, -mu))
    } else {
        (source.to_top(r, mu), source.to_top(r_d, mu_d))
    };
    safe_ratio(num, den)
}

#[inline]
fn safe_ratio(num: DVec3, den: DVec3) -> DVec3 {
    let f = |n: f64, d: f64| if d > 0.0 { (n / d).min(1.0) } else { 0.0 };
    DVec3::new(f(num.x, den.x), f(num.y, den.y), f(num.z, den.z))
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
/// interval — Bruneton's trapezoid is not: it overestimates an interval of optical depth κ by
/// about κ/2 when κ is large (thick haze gains energy with every order) and a Mie layer of
/// scale height 1.2 km sampled every 1.2 km by 8 %.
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

/// Geometry of a point at distance `d` along a view ray: `r_d`, `mu_s_d = (r mu_s + d nu)/r_d`.
#[inline]
fn sun_cosine_along_ray(r: f64, mu_s: f64, nu: f64, d: f64, r_d: f64) -> f64 {
    clamp_cosine((r * mu_s + d * nu) / r_d)
}

/// Single-scattering integrand at distance d (Bruneton's `ComputeSingleScatteringIntegrand`):
/// `T(x, y) · T_sun(y) · (ρ_R(y), ρ_M(y))`, returned as (Rayleigh, Mie) per band.
#[allow(clippy::too_many_arguments)] // the physical parameters of a ray and a sample
pub fn single_scattering_integrand(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    shell: &Shell,
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
    d: f64,
    ray_r_mu_intersects_ground: bool,
) -> (DVec3, DVec3) {
    let r_d = mapping::clamp_radius(shell, radius_along_ray(r, mu, d));
    let mu_s_d = sun_cosine_along_ray(r, mu_s, nu, d, r_d);
    let sun = transmittance_to_sun(source, atm, r_d, mu_s_d);
    if sun == DVec3::ZERO {
        return (DVec3::ZERO, DVec3::ZERO);
    }
    let t = transmittance_along_ray(source, shell, r, mu, d, ray_r_mu_intersects_ground) * sun;
    let rho = densities(atm, r_d - atm.bottom_radius_km);
    (t * rho.x, t * rho.y)
}

/// Single scattering along the view ray (r, mu) to the nearest boundary, phase not applied
/// (Bruneton's `ComputeSingleScattering`, with [`log_linear_weights`] in place of the
/// trapezoid, see [`RaySamples::single_scattering_weights`]), `samples` intervals:
/// `(R, M) = E_sun · (β_R, β_M) · ∫ T(x, y) T_sun(y) (ρ_R, ρ_M)(y) dy`.
#[allow(clippy::too_many_arguments)]
pub fn single_scattering(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
    ray_r_mu_intersects_ground: bool,
    samples: usize,
) -> (DVec3, DVec3) {
    let shell = Shell::of(atm);
    let ray = RaySamples::new(
        source,
        atm,
        &shell,
        r,
        mu,
        ray_r_mu_intersects_ground,
        samples,
    );
    let mut rayleigh = DVec3::ZERO;
    let mut mie = DVec3::ZERO;
    for (i, (w_r, w_m)) in ray.single_scattering_weights().iter().enumerate() {
        let d = i as f64 * ray.dx;
        let r_d = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d));
        let mu_s_d = sun_cosine_along_ray(r, mu_s, nu, d, r_d);
        let sun = transmittance_to_sun(source, atm, r_d, mu_s_d);
        rayleigh += *w_r * sun;
        mie += *w_m * sun;
    }
    (
        rayleigh * atm.solar_irradiance * atm.rayleigh_scattering_per_km,
        mie * atm.solar_irradiance * atm.mie_scattering_per_km,
    )
}

/// Single scattering with no tables: the same integral as [`single_scattering`], with the
/// transmittances by adaptive quadrature ([`optical_depth_direct`]) and the outer integral by
/// adaptive Gauss–Legendre converged to 1e-7 relative, split at the closest approach to the
/// planet centre.
pub fn single_scattering_direct(
    atm: &BandAtmosphere,
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
    ray_r_mu_intersects_ground: bool,
) -> (DVec3, DVec3) {
    let shell = Shell::of(atm);
    let direct = DirectTransmittance::new(atm);
    let d_max = distance_to_nearest_atmosphere_boundary(&shell, r, mu, ray_r_mu_intersects_ground);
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
    let integrand = |d: f64| {
        let r_d = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d));
        let mu_s_d = sun_cosine_along_ray(r, mu_s, nu, d, r_d);
        let sun = transmittance_to_sun(&direct, atm, r_d, mu_s_d);
        if sun == DVec3::ZERO {
            return Pair(DVec3::ZERO, DVec3::ZERO);
        }
        let t = transmittance_from_optical_depth(optical_depth_direct(atm, r, mu, d)) * sun;
        let rho = densities(atm, r_d - atm.bottom_radius_km);
        Pair(t * rho.x, t * rho.y)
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

/// Radiance arriving at a point of radius r from direction zenith-cosine `mu`, with the sun at
/// zenith-cosine `mu_s` and view–sun cosine `nu`, after a given number of scattering events,
/// phase functions applied. The last argument says whether the ray hits the ground.
pub trait RadianceSource {
    fn radiance(
        &self,
        r: f64,
        mu: f64,
        mu_s: f64,
        nu: f64,
        ray_r_mu_intersects_ground: bool,
    ) -> DVec3;
}

impl<F: Fn(f64, f64, f64, f64, bool) -> DVec3> RadianceSource for F {
    fn radiance(&self, r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool) -> DVec3 {
        self(r, mu, mu_s, nu, ground)
    }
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

/// Scattering density of order n at (r, mu, mu_s, nu) (Bruneton's `ComputeScatteringDensity`):
/// `J = ∫_{4π} (β_R ρ_R P_R(ω·ω_i) + β_M ρ_M P_M(ω·ω_i)) L_i(ω_i) dω_i`, where
/// `L_i = L_{n−1}(r, ω_i) + T(x, x_g) · (albedo/π) · E_{n−2}(x_g)` adds the light reflected by
/// the ground point x_g that ω_i hits. Midpoint rule with `polar_samples` × 2·`polar_samples`
/// directions in (θ, φ).
#[allow(clippy::too_many_arguments)]
pub fn scattering_density(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
    incoming: &impl RadianceSource,
    ground_irradiance: &impl Fn(f64) -> DVec3,
    polar_samples: usize,
) -> DVec3 {
    let shell = Shell::of(atm);
    let (omega, omega_s) = view_and_sun_directions(mu, mu_s, nu);
    let dphi = PI / polar_samples as f64;
    let dtheta = PI / polar_samples as f64;
    let rho = densities(atm, r - atm.bottom_radius_km);
    let beta_r = atm.rayleigh_scattering_per_km * rho.x;
    let beta_m = atm.mie_scattering_per_km * rho.y;
    let mut sum = DVec3::ZERO;
    for l in 0..polar_samples {
        let theta = (l as f64 + 0.5) * dtheta;
        let (sin_theta, cos_theta) = theta.sin_cos();
        let ground = ray_intersects_ground(&shell, r, cos_theta);
        let (distance_to_ground, transmittance_to_ground) = if ground {
            let d = distance_to_bottom_atmosphere_boundary(&shell, r, cos_theta);
            (
                d,
                transmittance_along_ray(source, &shell, r, cos_theta, d, true),
            )
        } else {
            (0.0, DVec3::ZERO)
        };
        for m in 0..2 * polar_samples {
            let phi = (m as f64 + 0.5) * dphi;
            let omega_i = DVec3::new(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta);
            let domega = dtheta * dphi * sin_theta;
            let nu1 = omega_s.dot(omega_i);
            let mut radiance = incoming.radiance(r, omega_i.z, mu_s, nu1, ground);
            if ground {
                let normal = (DVec3::Z * r + omega_i * distance_to_ground).normalize();
                radiance += transmittance_to_ground
                    * atm.ground_albedo
                    * (1.0 / PI)
                    * ground_irradiance(normal.dot(omega_s));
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

/// Indirect irradiance on a horizontal surface at radius r from the sky of one scattering order
/// (Bruneton's `ComputeIndirectIrradiance`): `E = ∫_{2π} L(ω) ω_z dω`, midpoint rule with
/// `polar_samples/2` × 2·`polar_samples` directions over the upper hemisphere.
pub fn indirect_irradiance(
    r: f64,
    mu_s: f64,
    sky: &impl RadianceSource,
    polar_samples: usize,
) -> DVec3 {
    let dphi = PI / polar_samples as f64;
    let dtheta = PI / polar_samples as f64;
    let omega_s = DVec3::new(safe_sqrt(1.0 - mu_s * mu_s), 0.0, mu_s);
    let mut sum = DVec3::ZERO;
    for j in 0..polar_samples / 2 {
        let theta = (j as f64 + 0.5) * dtheta;
        let (sin_theta, cos_theta) = theta.sin_cos();
        for i in 0..2 * polar_samples {
            let phi = (i as f64 + 0.5) * dphi;
            let omega = DVec3::new(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta);
            let domega = dtheta * dphi * sin_theta;
            let nu = omega.dot(omega_s);
            sum += sky.radiance(r, omega.z, mu_s, nu, false) * (omega.z * domega);
        }
    }
    sum
}

/// Multiple scattering of order n along the view ray (Bruneton's `ComputeMultipleScattering`
/// with [`RaySamples::density_weights`]): `L_n = ∫ T(x, y) J_n(y, ω, ω_s) dy` to the nearest
/// boundary, `samples` intervals; at distance d, `r_d`, `mu_d = (r mu + d)/r_d`,
/// `mu_s_d = (r mu_s + d nu)/r_d`.
#[allow(clippy::too_many_arguments)]
pub fn multiple_scattering(
    source: &impl TransmittanceSource,
    atm: &BandAtmosphere,
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
    ray_r_mu_intersects_ground: bool,
    density: &impl RadianceSource,
    samples: usize,
) -> DVec3 {
    let shell = Shell::of(atm);
    let ray = RaySamples::new(
        source,
        atm,
        &shell,
        r,
        mu,
        ray_r_mu_intersects_ground,
        samples,
    );
    let mut sum = DVec3::ZERO;
    for (i, w) in ray.density_weights(atm).iter().enumerate() {
        let d_i = i as f64 * ray.dx;
        let r_i = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d_i));
        let mu_i = clamp_cosine((r * mu + d_i) / r_i);
        let mu_s_i = sun_cosine_along_ray(r, mu_s, nu, d_i, r_i);
        sum += density.radiance(r_i, mu_i, mu_s_i, nu, ray_r_mu_intersects_ground) * *w;
    }
    sum
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod weight_tests {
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

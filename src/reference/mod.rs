//! Reference radiance with no tables: a spectral Monte-Carlo path tracer of the same
//! atmosphere as [`Atmosphere`] (Rayleigh, Mie and absorbing ozone with the preset's density
//! profiles, a spherical planet with a Lambertian ground of the preset's albedo, the sun as a
//! uniform disc of the preset's angular radius and spectral irradiance). Slow, unbiased, and
//! the judge of everything the tables do.
//!
//! # The estimator
//! The radiance reaching the camera along the unit direction ω is
//! `L(x, ω) = T(x, x_b) L_b + ∫_0^{d_b} T(x, y) σ_s(y) ∫_{4π} p(y; ω·ω') L_i(y, ω') dω' dt`
//! (km, km⁻¹, W m⁻² sr⁻¹ nm⁻¹), with `y = x + tω`, `x_b` where the ray leaves the atmosphere
//! (ground or top), `T = exp(−∫σ_t)` and `p = (β_R ρ_R P_R + β_M ρ_M P_M)/σ_s`.
//! - Camera segment: the boundary transmittance `T(x, x_b)` is exact (adaptive quadrature of
//!   the optical depth); the in-scattering integral is importance-sampled: `t` is drawn from a
//!   piecewise-constant pdf `q(t)` built once per ray on 512 intervals, half from `σ_s·T`
//!   (with the planet's shadow weighted down) and half from the single-scattering integrand
//!   `σ_s p(ν) T T_sun` (`T_sun` from a small table of sunlight, `sunlight::SunDepths`: at
//!   sunset it grows by orders of magnitude up the ray while `σ_s T` falls), and the sample is
//!   weighted by the exact `T(x, y)·σ_s(y)/q(t)` (unbiased whatever `q` is, since `q > 0`
//!   wherever the integrand is).
//! - Every later segment: free flight by delta tracking with the majorant
//!   `σ̄ = β_R + β_M,ext + β_O` (densities are clamped to [0, 1]); a real collision multiplies
//!   the path throughput by the single-scattering albedo `σ_s/σ_t`. From a path's first
//!   vertices, with the sun, the next distance is drawn half the time from a proposal instead,
//!   the two combined by multiple importance sampling (see `Reference::next_vertex`): from a
//!   vertex in the planet's shadow (first four vertices) an exponential in the sunlit part of
//!   the ray (the light of a twilight sky arrives where paths leave the shadow, high up, where
//!   free flight rarely stops), from a sunlit vertex (first two) the single scattering of
//!   sunlight along the ray. From a vertex in the shadow the direction is drawn half the time
//!   from a forward lobe about the sun (`Reference::continuation_in_medium`).
//! - Next-event estimation at every vertex (medium or ground): with [`Lighting::Sun`] a
//!   direction ω_l uniform in the sun's cone (pdf 1/Ω), contribution
//!   `f(ω_l) · L_sun · Ω · T_shadow(y, ω_l)` with `L_sun = E_sun/(π sin²α)` (so that the disc
//!   delivers `E_sun` at normal incidence); with [`Lighting::UniformEnvironment`] ω_l is drawn
//!   from `f` itself (contribution `albedo · L_env · T_shadow`). `f` is the phase mixture
//!   (sr⁻¹) in the medium and `albedo·cosθ/π` on the ground. `T_shadow` is exact (adaptive
//!   quadrature, [`crate::integrate::density_integrals_direct`]) and 0 if the shadow ray meets
//!   the ground. Light reaching a vertex by an escaping continuation is not counted (it was
//!   counted by NEE): each path of order n contributes exactly once.
//! - Continuation directions are drawn exactly from the phase mixture (Rayleigh by inverting
//!   its CDF, Cornette–Shanks by rejection from Henyey–Greenstein) and from the cosine
//!   hemisphere on the ground (throughput × albedo).
//!
//! # Truncation of the orders
//! From order [`RUSSIAN_ROULETTE_START`] on, a path survives with probability
//! `q = min(1, throughput)` and its throughput is divided by q: unbiased. A path that reaches
//! `max_orders` vertices is stopped; the mean throughput of the stopped paths is returned as
//! [`Estimate::truncated_throughput`]. Since the scattering operator does not create light,
//! the radiance lost to the cap is at most `truncated_throughput × L_max`, with `L_max` the
//! largest in-scattered radiance anywhere (`L_env` exactly with the uniform environment,
//! below `E_sun`·max p for the sun). Dense haze (many orders) shows up as a non-zero
//! `truncated_throughput`: raise `max_orders` until it is negligible.
//!
//! # Determinism
//! Each sample has its own generator, seeded by a hash of the options' seed, the ray, the
//! wavelength and the sample index; samples are summed in index order. The result does not
//! depend on the number of threads.

mod medium;
pub mod rng;
pub mod sampling;
mod sunlight;
pub mod wavelength;

#[cfg(test)]
mod tests;

use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase, spectra, Atmosphere};
use glam::DVec3;
pub use medium::{Monochromatic, Profiles};
use rayon::prelude::*;
use rng::{hash_words, Rng};
use sampling::{
    sample_cone, sample_cornette_shanks_cosine, sample_cosine_hemisphere, sample_rayleigh_cosine,
};
use std::f64::consts::PI;
use std::sync::OnceLock;
use sunlight::SunDepths;

/// Order (vertex count) from which Russian roulette may stop a path.
pub const RUSSIAN_ROULETTE_START: usize = 4;

/// Intervals of the camera-segment proposal pdf.
const PROPOSAL_INTERVALS: usize = 512;

/// Probability of the sunlit proposal of a path's next vertex from a vertex in the planet's
/// shadow (see [`Reference::next_vertex`]).
const LIT_PROPOSAL_PROBABILITY: f64 = 0.5;

/// Scale height (km) of the sunlit proposal's exponential fall-off along the ray (a proposal:
/// any value keeps the estimate unbiased; that of Earth's Rayleigh profile).
const LIT_PROPOSAL_SCALE_HEIGHT_KM: f64 = 8.0;

/// The proposals from a vertex in the planet's shadow (the lit distance proposal of
/// [`Reference::next_vertex`], the sunward lobe of [`Reference::continuation_in_medium`]) are
/// used from the first this many vertices of a path only. Each multiplies the throughput of a
/// path that stays in the shadow by up to 2 (`1/(1 − α)`, `1/(1 − β)`), so their second
/// moments can grow with every shadowed bounce (a grazing night-side ray bounces many times in
/// the shadow). With 2, the brightest paths of a twilight ray were ones that bounced low in
/// the shadow and reached sunlit air by free flight at order 5 (one path of 800 000 held 6 %
/// of the estimate). In the quick report's twilight reference 4 raised the noise-floor
/// PSNR from 44.2 to 45.6 dB in the same time (182 s); 8 gave 45.7 dB in 231 s.
const SHADOW_PROPOSAL_ORDERS: usize = 4;

/// The sunlit distance proposal of [`Reference::next_vertex`] is used from the first this many
/// vertices of a path only: the sunlight it follows is mostly found at orders 1 and 2, and it
/// costs a quadrature per vertex.
const SUNLIT_PROPOSAL_ORDERS: usize = 2;

/// Probability of the sunward lobe for a path's direction from a vertex in the planet's
/// shadow (see [`Reference::continuation_in_medium`]).
const SUNWARD_LOBE_PROBABILITY: f64 = 0.5;

/// Asymmetry of the sunward lobe (a proposal: any value in (−1, 1) keeps the estimate
/// unbiased; about that of Earth's aerosols).
const SUNWARD_LOBE_G: f64 = 0.7;

/// Samples handed to one rayon task.
const SAMPLES_PER_TASK: usize = 32;

/// Range of wavelengths sampled by [`Reference::radiance_xyz`], nm (that of the CIE tables).
pub const XYZ_WAVELENGTH_RANGE_NM: (f64, f64) = (360.0, 830.0);

/// What lights the atmosphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lighting {
    /// The sun: a uniform disc of the atmosphere's angular radius whose irradiance at normal
    /// incidence is the atmosphere's solar spectrum, in the direction passed to each call.
    Sun,
    /// A uniform environment of the given radiance (W m⁻² sr⁻¹ nm⁻¹) in every direction
    /// outside the atmosphere, at every wavelength (the white-furnace test).
    UniformEnvironment { radiance: f64 },
}

/// Options of the reference path tracer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceOptions {
    /// Paths per estimate (per wavelength for [`Reference::radiance`]).
    pub samples: usize,
    /// Hard cap on the vertices (scattering events and ground reflections) of a path.
    pub max_orders: usize,
    pub seed: u64,
    pub lighting: Lighting,
    /// Count the light reflected by a ground point the view ray hits (the surface seen
    /// through the air). Off, the estimate is the in-scattered sky radiance along the ray,
    /// the quantity the scattering tables hold.
    pub include_ground_surface: bool,
    /// Add the sun disc, attenuated, when the view ray points at it.
    pub include_sun_disc: bool,
}

impl Default for ReferenceOptions {
    fn default() -> Self {
        ReferenceOptions {
            samples: 1024,
            max_orders: 256,
            seed: 0,
            lighting: Lighting::Sun,
            include_ground_surface: true,
            include_sun_disc: false,
        }
    }
}

impl ReferenceOptions {
    /// The in-scattered sky radiance only (no ground surface, no sun disc): comparable with
    /// the tables' `sky_radiance`.
    pub fn sky_only(samples: usize, seed: u64) -> ReferenceOptions {
        ReferenceOptions {
            samples,
            seed,
            include_ground_surface: false,
            include_sun_disc: false,
            ..Default::default()
        }
    }
}

/// Monte-Carlo estimates, one entry per wavelength: the sample mean, its standard error
/// `sqrt(Σ(x − x̄)² / (n(n − 1)))`, and the mean throughput of the paths stopped by
/// `max_orders` (see the module documentation). Radiance in W m⁻² sr⁻¹ nm⁻¹.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    pub mean: Vec<f64>,
    pub stderr: Vec<f64>,
    pub truncated_throughput: Vec<f64>,
}

/// CIE 1931 XYZ of the radiance spectrum, `X = ∫_{360}^{830} L(λ) x̄(λ) dλ` (W m⁻² sr⁻¹;
/// luminance in cd m⁻² is `683·Y`), with standard errors.
#[derive(Clone, Debug, PartialEq)]
pub struct XyzEstimate {
    pub mean: [f64; 3],
    pub stderr: [f64; 3],
    pub truncated_throughput: f64,
}

/// The reference renderer of one atmosphere.
pub struct Reference {
    atmosphere: Atmosphere,
    profiles: Profiles,
    pub options: ReferenceOptions,
    /// Probability with which a path leaving a vertex in the planet's shadow draws its next
    /// vertex in the sunlit part of the ray instead of by free flight
    /// ([`LIT_PROPOSAL_PROBABILITY`]; 0 gives plain free flight, for the tests).
    lit_proposal_probability: f64,
    /// Probability with which a path from a vertex in the shadow goes on in a direction drawn
    /// about the sun ([`SUNWARD_LOBE_PROBABILITY`]; 0 for the tests).
    sunward_lobe_probability: f64,
    /// Probability with which a path leaving a sunlit vertex draws its next vertex from the
    /// sunlight along the ray instead of by free flight ([`SUNLIT_VERTEX_PROPOSAL_PROBABILITY`];
    /// 0 gives plain free flight, for the tests).
    sunlit_vertex_proposal_probability: f64,
    /// Share of the camera segment's proposal that follows the single-scattering integrand
    /// ([`SUNLIGHT_PROPOSAL_SHARE`]; 0 for the tests).
    sunlight_proposal_share: f64,
    /// The sunlight table of the proposals, built on first use.
    sun_depths: OnceLock<SunDepths>,
}

/// A scattering vertex of a path.
#[derive(Clone, Copy)]
enum Vertex {
    /// In the air, with the constituent densities there.
    Medium { densities: DVec3 },
    /// On the ground, with the outward normal.
    Ground { normal: DVec3 },
}

/// How a free flight ends.
enum Flight {
    Escape,
    Ground(DVec3),
    Collision(DVec3, DVec3),
}

/// The camera segment, wavelength-independent part: the entry point, the direction, where
/// it leaves, the exact density integrals over the whole segment, and the densities on the
/// proposal grid `t_i = i·d/PROPOSAL_INTERVALS`.
struct CameraSegment {
    origin: DVec3,
    direction: DVec3,
    length: f64,
    hits_ground: bool,
    total_density_integrals: DVec3,
    grid_densities: Vec<DVec3>,
    /// At each grid point, the approximate density integrals towards the sun's centre
    /// ([`SunDepths::at`]), `None` where the planet hides it; empty when the lighting is not
    /// the sun (every point counts as lit).
    grid_sunlight: Vec<Option<DVec3>>,
    /// `ν = view · sun`, the scattering angle's cosine of single scattering (the same at every
    /// point of the segment).
    nu: f64,
}

/// Weight of a grid point in the planet's shadow in the camera segment's proposal, relative
/// to a sunlit one: in the shadow only multiple scattering arrives. At twilight the lit part
/// of a view ray is high up where the air is thin, so a proposal of `σ_s·T` alone puts
/// nearly every sample in the shadow, where next-event estimation finds the sun hidden.
const SHADOW_PROPOSAL_WEIGHT: f64 = 0.02;

/// Share of the camera segment's proposal that follows the single-scattering integrand
/// `σ_s p(ν) T(x, y) T_sun(y)` (the rest follows `σ_s T(x, y)`, see [`Proposal::camera`]).
const SUNLIGHT_PROPOSAL_SHARE: f64 = 0.5;

/// Probability of the sunlit proposal of a path's next vertex from a sunlit vertex (see
/// [`Reference::next_vertex`]).
const SUNLIT_VERTEX_PROPOSAL_PROBABILITY: f64 = 0.5;

/// Bins of the sunlit proposal along a path's ray ([`Proposal::along_sunlit_ray`]). Coarse
/// is enough: in the quick report's ground-sunset reference 8 bins gave the same median
/// relative stderr as 16 (1.82 against 1.81 %) in 0.81× the time; 64 no less noise either.
const SUNLIT_RAY_INTERVALS: usize = 8;

impl CameraSegment {
    /// The point of grid index `i`.
    fn grid_point(&self, i: usize) -> DVec3 {
        let n = self.grid_densities.len() - 1;
        self.origin + self.direction * (self.length * i as f64 / n as f64)
    }

    /// Fills [`Self::grid_sunlight`] from `sun_depths` for the sun in direction `sun`.
    fn mark_sunlight(&mut self, sun: DVec3, sun_depths: &SunDepths) {
        self.nu = self.direction.dot(sun);
        self.grid_sunlight = (0..self.grid_densities.len())
            .map(|i| sun_depths.at(self.grid_point(i), sun))
            .collect();
    }

    /// Whether grid point `i` sees the sun's centre (always with no sun).
    fn sunlit(&self, i: usize) -> bool {
        self.grid_sunlight.get(i).is_none_or(Option::is_some)
    }
}

/// Whether the point `y` sees the sun's centre in direction `sun` over a planet of radius
/// `bottom_km`: the ray `y + t·sun` misses the sphere iff `b ≥ 0` or `b² < c` with
/// `b = y·sun`, `c = |y|² − R²`.
fn sees_sun_centre(y: DVec3, sun: DVec3, bottom_km: f64) -> bool {
    let b = y.dot(sun);
    let c = y.length_squared() - bottom_km * bottom_km;
    b >= 0.0 || b * b < c
}

/// For `x` in the planet's shadow, the part `[t_a, length]` of the ray `x + t·w` (t km) that
/// has left it, or `None` if the ray stays in the shadow up to `length`. The shadow of the
/// sphere of radius R, `{y : y·s < 0 and |y − (y·s)s| < R}`, is convex, so a ray from inside
/// leaves it once, at the first of the half-space's exit `t = −(x·s)/(w·s)` (if `w·s > 0`)
/// and the cylinder's `|x⊥ + t w⊥|² = R²`: with `a = |w⊥|²`, `b = x⊥·w⊥`,
/// `c = |x⊥|² − R² ≤ 0`, the root `t = (−b + √(b² − ac))/a` (written `−c/(b + √·)` if b > 0).
fn lit_interval(x: DVec3, w: DVec3, sun: DVec3, bottom_km: f64, length: f64) -> Option<(f64, f64)> {
    let (x_s, w_s) = (x.dot(sun), w.dot(sun));
    let half_space_exit = if w_s > 0.0 {
        (-x_s / w_s).max(0.0)
    } else {
        f64::INFINITY
    };
    let (x_perp, w_perp) = (x - sun * x_s, w - sun * w_s);
    let a = w_perp.length_squared();
    let b = x_perp.dot(w_perp);
    let c = (x_perp.length_squared() - bottom_km * bottom_km).min(0.0);
    let cylinder_exit = if a > 1e-18 {
        let root = (b * b - a * c).max(0.0).sqrt();
        if b > 0.0 {
            -c / (b + root)
        } else {
            (root - b) / a
        }
    } else {
        f64::INFINITY
    };
    let t_a = half_space_exit.min(cylinder_exit);
    (t_a < length).then_some((t_a, length))
}

/// A collision whose throughput factor is 0 (no scatterers there: pure absorption, or a
/// sunlit sample above the scatterers) ends the path: its vertex would divide by σ_s in the
/// phase mixture.
fn ends_without_scatterers(flight: Flight, weight: f64) -> (Flight, f64) {
    match flight {
        Flight::Collision(..) if weight <= 0.0 => (Flight::Escape, 0.0),
        _ => (flight, weight),
    }
}

/// The exponential pdf `p(t) = k e^{−k(t − t_a)} / (1 − e^{−k(t_b − t_a)})` on `[t_a, t_b]`
/// (km⁻¹), k > 0 in km⁻¹.
#[derive(Clone, Copy, Debug)]
struct ExponentialInterval {
    t_a: f64,
    t_b: f64,
    rate: f64,
    /// `1 − e^{−k(t_b − t_a)}`.
    mass: f64,
}

impl ExponentialInterval {
    fn new(t_a: f64, t_b: f64, rate: f64) -> ExponentialInterval {
        let mass = -(-rate * (t_b - t_a)).exp_m1();
        ExponentialInterval {
            t_a,
            t_b,
            rate,
            mass,
        }
    }

    /// The distance at the CDF value `u ∈ [0, 1)`: `t_a − ln(1 − u·mass)/k`.
    fn sample(&self, u: f64) -> f64 {
        (self.t_a - (-u * self.mass).ln_1p() / self.rate).clamp(self.t_a, self.t_b)
    }

    /// The pdf at `t` (0 outside the interval).
    fn pdf(&self, t: f64) -> f64 {
        if t < self.t_a || t > self.t_b || self.mass <= 0.0 {
            0.0
        } else {
            self.rate * (-self.rate * (t - self.t_a)).exp() / self.mass
        }
    }
}

/// A piecewise-constant pdf of distances on `[0, n·Δ]`: cumulative bin masses.
struct Proposal {
    cumulative: Vec<f64>,
    bin_width: f64,
}

/// Trapezoid optical depths `τ_i` from the first of the points `densities[i]` of a ray, `Δ`
/// apart (km).
fn trapezoid_optical_depths(mono: &Monochromatic, dt: f64, densities: &[DVec3]) -> Vec<f64> {
    let mut tau = 0.0;
    let mut previous = 0.0;
    let mut optical_depths = Vec::with_capacity(densities.len());
    for (i, rho) in densities.iter().enumerate() {
        let extinction = mono.extinction(*rho);
        if i > 0 {
            tau += 0.5 * dt * (previous + extinction);
        }
        previous = extinction;
        optical_depths.push(tau);
    }
    optical_depths
}

/// The shape `g_i = (β_R ρ_R P_R(ν) + β_M ρ_M P_M(ν)) · exp(−τ_i) · T_sun` of single
/// scattering towards `ν` at the points `densities[i]` of a ray, with the optical depths `τ_i`
/// from the ray's start and the density integrals towards the sun of each point (`None`: in
/// the shadow, 0).
fn single_scattering_shape(
    mono: &Monochromatic,
    nu: f64,
    densities: &[DVec3],
    optical_depths: &[f64],
    sunlight: impl Fn(usize) -> Option<DVec3>,
) -> Vec<f64> {
    let phase_rayleigh = rayleigh_phase(nu);
    let phase_mie = cornette_shanks_phase(mono.mie_phase_g, nu);
    densities
        .iter()
        .zip(optical_depths)
        .enumerate()
        .map(|(i, (rho, tau))| {
            let (s_r, s_m) = mono.scattering(*rho);
            let sun = sunlight(i).map_or(0.0, |integrals| (-mono.optical_depth(integrals)).exp());
            (s_r * phase_rayleigh + s_m * phase_mie) * (-tau).exp() * sun
        })
        .collect()
}

/// Bin masses `m_i = Δ · max(g_i, g_{i+1})` of a shape sampled at the bin edges (the larger
/// end, so that a bin where the shape rises from 0 keeps some mass).
fn bin_masses(g: &[f64], dt: f64) -> Vec<f64> {
    g.windows(2).map(|w| dt * w[0].max(w[1])).collect()
}

impl Proposal {
    /// The pdf of bin masses `masses` (each bin `bin_width` km), or `None` if they sum to 0
    /// (or are not finite).
    fn from_masses(masses: &[f64], bin_width: f64) -> Option<Proposal> {
        let mut cumulative = Vec::with_capacity(masses.len() + 1);
        let mut sum = 0.0;
        cumulative.push(0.0);
        for m in masses {
            sum += m;
            cumulative.push(sum);
        }
        (sum > 0.0 && sum.is_finite() && bin_width > 0.0).then_some(Proposal {
            cumulative,
            bin_width,
        })
    }

    /// The camera segment's proposal at one wavelength: bin masses of a mixture of two shapes
    /// on the grid, each normalised, in shares `1 − a` and `a` (`share`,
    /// [`SUNLIGHT_PROPOSAL_SHARE`] by default): `g = σ_s · exp(−τ_trapezoid) · w`, with
    /// `w` = 1 where the point sees the sun and [`SHADOW_PROPOSAL_WEIGHT`] where it does not,
    /// and the single-scattering integrand [`single_scattering_shape`]. At sunset `T_sun`
    /// falls by orders of magnitude towards the ground, where `σ_s T` is largest: `g` alone
    /// puts most samples where little sunlight arrives. The `g` share keeps the
    /// multiple-scattering light of the shadowed and dim parts sampled (its weights are at
    /// most `1/(1 − a)` times those of `g` alone). Floored at 1e-3 of the mean mass so that
    /// q > 0 everywhere (uniform if all are 0); [`Proposal::empty`] for a segment of zero length.
    fn camera(segment: &CameraSegment, mono: &Monochromatic, share: f64) -> Proposal {
        let n = PROPOSAL_INTERVALS;
        let dt = segment.length / n as f64;
        let optical_depths = trapezoid_optical_depths(mono, dt, &segment.grid_densities);
        let g: Vec<f64> = segment
            .grid_densities
            .iter()
            .zip(&optical_depths)
            .enumerate()
            .map(|(i, (rho, tau))| {
                let (s_r, s_m) = mono.scattering(*rho);
                let w = if segment.sunlit(i) {
                    1.0
                } else {
                    SHADOW_PROPOSAL_WEIGHT
                };
                (s_r + s_m) * (-tau).exp() * w
            })
            .collect();
        let masses_view = bin_masses(&g, dt);
        let masses_single = if share > 0.0 && !segment.grid_sunlight.is_empty() {
            let g_single = single_scattering_shape(
                mono,
                segment.nu,
                &segment.grid_densities,
                &optical_depths,
                |i| segment.grid_sunlight[i],
            );
            bin_masses(&g_single, dt)
        } else {
            Vec::new()
        };
        let normalised = |m: &[f64]| {
            let total: f64 = m.iter().sum();
            (total > 0.0 && total.is_finite())
                .then(|| m.iter().map(|x| x / total).collect::<Vec<f64>>())
        };
        let masses: Vec<f64> = match (normalised(&masses_view), normalised(&masses_single)) {
            (Some(view), Some(single)) => view
                .iter()
                .zip(&single)
                .map(|(v, s)| (1.0 - share) * v + share * s)
                .collect(),
            (Some(view), None) => view,
            (None, Some(single)) => single,
            (None, None) => vec![0.0; n],
        };
        let total: f64 = masses.iter().sum();
        let floor = if total > 0.0 {
            1e-3 * total / n as f64
        } else {
            1.0
        };
        let floored: Vec<f64> = masses.iter().map(|m| m + floor).collect();
        Proposal::from_masses(&floored, dt).unwrap_or_else(Proposal::empty)
    }

    /// The sunlit distance proposal of a path leaving a sunlit vertex at `x` along the unit
    /// `direction` for `length` km: the single-scattering shape towards the sun
    /// ([`single_scattering_shape`], `ν = direction · sun`, trapezoid optical depths) on
    /// [`SUNLIT_RAY_INTERVALS`] bins, with the bounds of
    /// [`SunlitRayProposal::transmittance_bound`]; `None` if no sunlight reaches the ray.
    fn along_sunlit_ray(
        mono: &Monochromatic,
        profiles: &Profiles,
        sun_depths: &SunDepths,
        (x, direction, sun): (DVec3, DVec3, DVec3),
        length: f64,
    ) -> Option<SunlitRayProposal> {
        let n = SUNLIT_RAY_INTERVALS;
        let dt = length / n as f64;
        let points: Vec<DVec3> = (0..=n).map(|i| x + direction * (dt * i as f64)).collect();
        let densities: Vec<DVec3> = points.iter().map(|y| profiles.densities_at(*y)).collect();
        let optical_depths = trapezoid_optical_depths(mono, dt, &densities);
        let g =
            single_scattering_shape(mono, direction.dot(sun), &densities, &optical_depths, |i| {
                sun_depths.at(points[i], sun)
            });
        let proposal = Proposal::from_masses(&bin_masses(&g, dt), dt)?;
        // Lower bounds of the extinction in each bin, and of the optical depth at its start.
        let bin_lower_extinction: Vec<f64> = densities
            .windows(2)
            .map(|w| mono.extinction(profiles.lower_bound_densities(w[0], w[1])))
            .collect();
        let mut lower_optical_depths = Vec::with_capacity(n);
        let mut tau = 0.0;
        for sigma in &bin_lower_extinction {
            lower_optical_depths.push(tau);
            tau += sigma * dt;
        }
        Some(SunlitRayProposal {
            proposal,
            lower_optical_depths,
            bin_lower_extinction,
        })
    }

    /// The proposal of a segment of zero length: its samples have pdf 0 (nothing scatters on
    /// the segment).
    fn empty() -> Proposal {
        Proposal {
            cumulative: vec![0.0, 1.0],
            bin_width: 0.0,
        }
    }

    /// A distance `t` and its pdf `q(t)` (km⁻¹; `(0, 0)` for [`Proposal::empty`]).
    fn sample(&self, rng: &mut Rng) -> (f64, f64) {
        if self.bin_width <= 0.0 {
            return (0.0, 0.0);
        }
        let total = self.cumulative[self.cumulative.len() - 1];
        let target = rng.uniform() * total;
        // First bin whose upper cumulative mass exceeds the target.
        let upper = self.cumulative.partition_point(|c| *c <= target);
        let bin = upper.saturating_sub(1).min(self.cumulative.len() - 2);
        let mass = self.cumulative[bin + 1] - self.cumulative[bin];
        let t = (bin as f64 + rng.uniform()) * self.bin_width;
        (t, mass / (total * self.bin_width))
    }

    /// The pdf at `t` (km⁻¹; 0 outside `[0, n·Δ]`).
    fn pdf(&self, t: f64) -> f64 {
        let bins = self.cumulative.len() - 1;
        if !(t >= 0.0 && t <= self.bin_width * bins as f64 && self.bin_width > 0.0) {
            return 0.0;
        }
        let bin = ((t / self.bin_width) as usize).min(bins - 1);
        let total = self.cumulative[bins];
        (self.cumulative[bin + 1] - self.cumulative[bin]) / (total * self.bin_width)
    }
}

/// The sunlit distance proposal along a ray ([`Proposal::along_sunlit_ray`]) with the bounds
/// of transmittance with which [`Reference::next_vertex`] weighs it against free flight.
struct SunlitRayProposal {
    proposal: Proposal,
    /// Lower bounds of the optical depth from the ray's start to each bin's start.
    lower_optical_depths: Vec<f64>,
    /// Lower bounds of the extinction (km⁻¹) over each bin
    /// ([`Profiles::lower_bound_densities`] of its ends).
    bin_lower_extinction: Vec<f64>,
}

impl SunlitRayProposal {
    /// An upper bound `T̂(t) ≥ T(t)` of the transmittance from the ray's start to distance
    /// `t`: `exp(−(τ_lo,i + (t − t_i) σ_lo,i))` in bin `i`, from the lower bounds of the
    /// extinction of the bins. It keeps the weights of [`Reference::next_vertex`] below
    /// `σ_s/((1 − α) σ_t)` whatever the bins.
    fn transmittance_bound(&self, t: f64) -> f64 {
        let bins = self.lower_optical_depths.len();
        let i = ((t / self.proposal.bin_width).max(0.0) as usize).min(bins - 1);
        let into_bin = (t - i as f64 * self.proposal.bin_width).max(0.0);
        (-(self.lower_optical_depths[i] + into_bin * self.bin_lower_extinction[i])).exp()
    }
}

/// A proposal of the next vertex's distance from a vertex, mixed with free flight by
/// [`Reference::next_vertex`].
enum DistanceProposal {
    /// From a vertex in the planet's shadow: an exponential in the ray's sunlit part.
    LeavingShadow(ExponentialInterval),
    /// From a sunlit vertex: where single scattering of sunlight along the ray is.
    Sunlit(SunlitRayProposal),
}

impl DistanceProposal {
    fn sample(&self, rng: &mut Rng) -> f64 {
        match self {
            DistanceProposal::LeavingShadow(e) => e.sample(rng.uniform()),
            DistanceProposal::Sunlit(p) => p.proposal.sample(rng).0,
        }
    }

    fn pdf(&self, t: f64) -> f64 {
        match self {
            DistanceProposal::LeavingShadow(e) => e.pdf(t),
            DistanceProposal::Sunlit(p) => p.proposal.pdf(t),
        }
    }
}

impl Reference {
    /// A reference renderer of `atmosphere` (validated by the caller, see
    /// [`Atmosphere::validate`]).
    pub fn new(atmosphere: &Atmosphere, options: ReferenceOptions) -> Reference {
        Reference {
            atmosphere: atmosphere.clone(),
            profiles: Profiles::of(atmosphere),
            options,
            lit_proposal_probability: LIT_PROPOSAL_PROBABILITY,
            sunward_lobe_probability: SUNWARD_LOBE_PROBABILITY,
            sunlit_vertex_proposal_probability: SUNLIT_VERTEX_PROPOSAL_PROBABILITY,
            sunlight_proposal_share: SUNLIGHT_PROPOSAL_SHARE,
            sun_depths: OnceLock::new(),
        }
    }

    /// The sunlight table of the proposals ([`SunDepths`]).
    fn sun_depths(&self) -> &SunDepths {
        self.sun_depths
            .get_or_init(|| SunDepths::new(&self.profiles))
    }

    /// The camera segment's proposal at one wavelength ([`Proposal::camera`] with this
    /// reference's sunlight share).
    fn camera_proposal(&self, segment: &CameraSegment, mono: &Monochromatic) -> Proposal {
        Proposal::camera(segment, mono, self.sunlight_proposal_share)
    }

    /// The atmosphere at one wavelength.
    pub fn monochromatic(&self, wavelength_nm: f64) -> Monochromatic {
        Monochromatic::at(&self.atmosphere, &self.profiles, wavelength_nm)
    }

    /// Radiance (W m⁻² sr⁻¹ nm⁻¹) reaching `camera_km` (planet centre at the origin) along the
    /// unit direction `view`, at each of `wavelengths_nm`, with the sun in the unit direction
    /// `sun` (ignored by [`Lighting::UniformEnvironment`]). A camera above the atmosphere is
    /// moved to where the ray enters it; a ray that misses it gives 0 (plus the sun disc if
    /// asked for). Each wavelength gets `options.samples` independent paths.
    pub fn radiance(
        &self,
        camera_km: DVec3,
        view: DVec3,
        sun: DVec3,
        wavelengths_nm: &[f64],
    ) -> Estimate {
        let view = view.normalize();
        let sun = sun.normalize();
        let segment = self.camera_segment(camera_km, view, sun);
        let mut estimate = Estimate {
            mean: Vec::new(),
            stderr: Vec::new(),
            truncated_throughput: Vec::new(),
        };
        for &lambda in wavelengths_nm {
            let mono = self.monochromatic(lambda);
            let proposal = segment.as_ref().map(|s| self.camera_proposal(s, &mono));
            let key = self.ray_key(camera_km, view, sun, lambda);
            let (mean, stderr, truncated) = self.accumulate(|index| {
                let mut rng = Rng::new(hash_words(&[key, index as u64]));
                let (value, truncated) = match (&segment, &proposal) {
                    (Some(s), Some(p)) => self.sample_camera_ray(s, p, &mono, sun, &mut rng),
                    _ => (0.0, 0.0),
                };
                ([value, 0.0, 0.0], truncated)
            });
            let fixed = self.deterministic_terms(segment.as_ref(), view, sun, &mono);
            estimate.mean.push(mean[0] + fixed);
            estimate.stderr.push(stderr[0]);
            estimate.truncated_throughput.push(truncated);
        }
        estimate
    }

    /// CIE 1931 XYZ of the radiance spectrum along the ray (see [`XyzEstimate`]): each of
    /// `options.samples` paths draws its wavelength uniformly in 360–830 nm (pdf 1/470 nm⁻¹)
    /// and contributes `470 · L(λ) · (x̄, ȳ, z̄)(λ)`.
    pub fn radiance_xyz(&self, camera_km: DVec3, view: DVec3, sun: DVec3) -> XyzEstimate {
        let view = view.normalize();
        let sun = sun.normalize();
        let segment = self.camera_segment(camera_km, view, sun);
        let (lo, hi) = XYZ_WAVELENGTH_RANGE_NM;
        let cmf = spectra::cie_1931();
        let key = self.ray_key(camera_km, view, sun, -1.0);
        let (mean, stderr, truncated) = self.accumulate(|index| {
            let mut rng = Rng::new(hash_words(&[key, index as u64]));
            let lambda = lo + (hi - lo) * rng.uniform();
            let mono = self.monochromatic(lambda);
            let (mut value, truncated) = match &segment {
                Some(s) => {
                    let proposal = self.camera_proposal(s, &mono);
                    self.sample_camera_ray(s, &proposal, &mono, sun, &mut rng)
                }
                None => (0.0, 0.0),
            };
            value += self.deterministic_terms(segment.as_ref(), view, sun, &mono);
            let bar = cmf.at(lambda);
            let weight = (hi - lo) * value;
            (bar.map(|b| b * weight), truncated)
        });
        XyzEstimate {
            mean,
            stderr,
            truncated_throughput: truncated,
        }
    }

    /// CIE 1931 XYZ of the radiance spectrum along the ray, like [`Reference::radiance_xyz`]
    /// but with stratified importance sampling of the wavelength: each of `options.samples`
    /// groups traces `strata` paths, path j at `λ_j = P⁻¹((j + ξ_j)/strata)` with `P` the CDF
    /// of [`wavelength::WavelengthSampler::cie`] (pdf `p ∝ x̄ + ȳ + z̄`), contributing
    /// `L(λ_j) (x̄, ȳ, z̄)(λ_j) / p(λ_j)`; a group's estimate is the mean of its paths, which is
    /// unbiased (each stratum holds 1/strata of the probability), and the standard error is
    /// that of the group means (so it counts the variance stratification removes). The camera
    /// segment's proposal of stratum j is built once per call at the stratum's centre
    /// wavelength (any proposal is unbiased, see the module doc). Removes most of the spectral
    /// variance: on a noon sky ray about 16 times fewer paths for the same standard error of Y.
    pub fn radiance_xyz_stratified(
        &self,
        camera_km: DVec3,
        view: DVec3,
        sun: DVec3,
        strata: usize,
    ) -> XyzEstimate {
        let strata = strata.max(1);
        let view = view.normalize();
        let sun = sun.normalize();
        let segment = self.camera_segment(camera_km, view, sun);
        let sampler = wavelength::WavelengthSampler::cie();
        let proposals: Vec<Proposal> = match &segment {
            Some(s) => (0..strata)
                .map(|j| {
                    let (centre, _) = sampler.sample((j as f64 + 0.5) / strata as f64);
                    self.camera_proposal(s, &self.monochromatic(centre))
                })
                .collect(),
            None => Vec::new(),
        };
        let cmf = spectra::cie_1931();
        let key = self.ray_key(camera_km, view, sun, -2.0);
        let (mean, stderr, truncated) = self.accumulate(|group| {
            let mut sum = [0.0; 3];
            let mut truncated = 0.0;
            for (j, proposal) in
                (0..strata).zip(proposals.iter().map(Some).chain(std::iter::repeat(None)))
            {
                let mut rng = Rng::new(hash_words(&[key, group as u64, j as u64]));
                let (lambda, pdf) = sampler.sample((j as f64 + rng.uniform()) / strata as f64);
                let mono = self.monochromatic(lambda);
                let (mut value, t) = match (&segment, proposal) {
                    (Some(s), Some(p)) => self.sample_camera_ray(s, p, &mono, sun, &mut rng),
                    _ => (0.0, 0.0),
                };
                value += self.deterministic_terms(segment.as_ref(), view, sun, &mono);
                let bar = cmf.at(lambda);
                for k in 0..3 {
                    sum[k] += bar[k] * value / pdf;
                }
                truncated += t;
            }
            let n = strata as f64;
            (sum.map(|s| s / n), truncated / n)
        });
        XyzEstimate {
            mean,
            stderr,
            truncated_throughput: truncated,
        }
    }

    /// A key identifying the ray and the wavelength, for the per-sample seeds.
    fn ray_key(&self, camera: DVec3, view: DVec3, sun: DVec3, lambda: f64) -> u64 {
        let mut words = vec![self.options.seed];
        for v in [camera, view, sun] {
            words.extend(v.to_array().map(f64::to_bits));
        }
        words.push(lambda.to_bits());
        hash_words(&words)
    }

    /// Runs `options.samples` samples (in parallel, summed in index order) and returns the
    /// mean, the standard error of the mean and the mean truncated throughput.
    fn accumulate(
        &self,
        sample: impl Fn(usize) -> ([f64; 3], f64) + Sync,
    ) -> ([f64; 3], [f64; 3], f64) {
        let n = self.options.samples.max(1);
        let tasks = n.div_ceil(SAMPLES_PER_TASK);
        let partial: Vec<([f64; 3], [f64; 3], f64)> = (0..tasks)
            .into_par_iter()
            .map(|task| {
                let mut sum = [0.0; 3];
                let mut sum_sq = [0.0; 3];
                let mut truncated = 0.0;
                for index in task * SAMPLES_PER_TASK..((task + 1) * SAMPLES_PER_TASK).min(n) {
                    let (v, t) = sample(index);
                    for k in 0..3 {
                        sum[k] += v[k];
                        sum_sq[k] += v[k] * v[k];
                    }
                    truncated += t;
                }
                (sum, sum_sq, truncated)
            })
            .collect();
        let mut sum = [0.0; 3];
        let mut sum_sq = [0.0; 3];
        let mut truncated = 0.0;
        for (s, q, t) in partial {
            for k in 0..3 {
                sum[k] += s[k];
                sum_sq[k] += q[k];
            }
            truncated += t;
        }
        let nf = n as f64;
        let mean = sum.map(|s| s / nf);
        let mut stderr = [0.0; 3];
        for k in 0..3 {
            let variance = if n > 1 {
                ((sum_sq[k] - nf * mean[k] * mean[k]) / (nf - 1.0)).max(0.0)
            } else {
                0.0
            };
            stderr[k] = (variance / nf).sqrt();
        }
        (mean, stderr, truncated / nf)
    }

    /// The camera ray inside the atmosphere, or `None` if it misses it; with the sun as
    /// lighting, its grid points marked sunlit or not (for the proposal).
    fn camera_segment(&self, camera: DVec3, view: DVec3, sun: DVec3) -> Option<CameraSegment> {
        let mut segment = self.camera_segment_geometry(camera, view)?;
        if self.options.lighting == Lighting::Sun {
            segment.mark_sunlight(sun, self.sun_depths());
        }
        Some(segment)
    }

    /// The camera ray inside the atmosphere (geometry and densities), or `None`.
    fn camera_segment_geometry(&self, camera: DVec3, view: DVec3) -> Option<CameraSegment> {
        let p = &self.profiles;
        // A camera inside the planet is moved up to the ground.
        let bottom = p.bottom_radius_km();
        let camera = if camera.length() < bottom {
            camera.normalize_or(DVec3::Z) * bottom
        } else {
            camera
        };
        let origin = p.enter(camera, view)?;
        let (length, hits_ground) = p.segment(origin, view);
        let n = PROPOSAL_INTERVALS;
        let grid_densities = (0..=n)
            .map(|i| p.densities_at(origin + view * (length * i as f64 / n as f64)))
            .collect();
        Some(CameraSegment {
            origin,
            direction: view,
            length,
            hits_ground,
            total_density_integrals: p.density_integrals(origin, view, length),
            grid_densities,
            grid_sunlight: Vec::new(),
            nu: 0.0,
        })
    }

    /// The noise-free terms: `T(x, x_b) · L_env` for a ray that escapes into the uniform
    /// environment, and `T(x, x_b) · L_sun` if the sun disc is asked for and the ray points at
    /// it (a ray that misses the atmosphere has T = 1).
    fn deterministic_terms(
        &self,
        segment: Option<&CameraSegment>,
        view: DVec3,
        sun: DVec3,
        mono: &Monochromatic,
    ) -> f64 {
        let transmittance = match segment {
            None => 1.0,
            Some(s) if s.hits_ground => 0.0,
            Some(s) => (-mono.optical_depth(s.total_density_integrals)).exp(),
        };
        match self.options.lighting {
            Lighting::UniformEnvironment { radiance } => transmittance * radiance,
            Lighting::Sun => {
                let alpha = self.atmosphere.sun_angular_radius_rad;
                if self.options.include_sun_disc && view.dot(sun) >= alpha.cos() {
                    transmittance * self.sun_radiance(mono)
                } else {
                    0.0
                }
            }
        }
    }

    /// Radiance of the uniform sun disc, `L_sun = E_sun / (π sin²α)` (W m⁻² sr⁻¹ nm⁻¹): the
    /// irradiance `∫_disc L cosθ dω = L π sin²α` at normal incidence is `E_sun`.
    pub fn sun_radiance(&self, mono: &Monochromatic) -> f64 {
        let sin_alpha = self.atmosphere.sun_angular_radius_rad.sin();
        mono.solar_irradiance / (PI * sin_alpha * sin_alpha)
    }

    /// `1 − cos α = 2 sin²(α/2)` of the sun's angular radius α.
    fn sun_one_minus_cos(&self) -> f64 {
        2.0 * (0.5 * self.atmosphere.sun_angular_radius_rad).sin().powi(2)
    }

    /// One sample of the camera ray's random part: the in-scattering along the segment (a
    /// distance from the proposal, weight `T σ_s / q`), plus, if the ground surface is asked
    /// for and the ray hits it, the ground vertex with throughput `T(x, x_b)`. Returns the
    /// value and the throughput stopped by the order cap.
    fn sample_camera_ray(
        &self,
        segment: &CameraSegment,
        proposal: &Proposal,
        mono: &Monochromatic,
        sun: DVec3,
        rng: &mut Rng,
    ) -> (f64, f64) {
        let mut value = 0.0;
        let mut truncated = 0.0;
        let (t, pdf) = proposal.sample(rng);
        let y = segment.origin + segment.direction * t;
        let rho = self.profiles.densities_at(y);
        let (s_r, s_m) = mono.scattering(rho);
        if s_r + s_m > 0.0 && pdf > 0.0 {
            let tau = mono.optical_depth(self.profiles.density_integrals(
                segment.origin,
                segment.direction,
                t,
            ));
            let throughput = (-tau).exp() * (s_r + s_m) / pdf;
            let (v, tr) = self.trace(
                mono,
                sun,
                y,
                segment.direction,
                Vertex::Medium { densities: rho },
                throughput,
                rng,
            );
            value += v;
            truncated += tr;
        }
        if self.options.include_ground_surface && segment.hits_ground {
            let transmittance = (-mono.optical_depth(segment.total_density_integrals)).exp();
            if transmittance > 0.0 {
                let end = segment.origin + segment.direction * segment.length;
                let normal = end.normalize();
                let (v, tr) = self.trace(
                    mono,
                    sun,
                    normal * self.profiles.bottom_radius_km(),
                    segment.direction,
                    Vertex::Ground { normal },
                    transmittance,
                    rng,
                );
                value += v;
                truncated += tr;
            }
        }
        (value, truncated)
    }

    /// The rest of a path from its first vertex at `x`, reached travelling along `direction`
    /// with `throughput`: NEE at every vertex, continuation by phase / cosine sampling, free
    /// flight by delta tracking, Russian roulette, order cap. Returns the radiance and the
    /// throughput of a path stopped by the cap (0 if it ended naturally).
    #[allow(clippy::too_many_arguments)] // one path's state
    fn trace(
        &self,
        mono: &Monochromatic,
        sun: DVec3,
        mut x: DVec3,
        mut direction: DVec3,
        mut vertex: Vertex,
        mut throughput: f64,
        rng: &mut Rng,
    ) -> (f64, f64) {
        let mut value = 0.0;
        let mut order = 1;
        loop {
            let (continuation, direction_weight) = match vertex {
                Vertex::Medium { densities } => {
                    let shadow_proposals = order <= SHADOW_PROPOSAL_ORDERS;
                    let dirs = (direction, sun);
                    self.continuation_in_medium(mono, dirs, x, densities, shadow_proposals, rng)
                }
                Vertex::Ground { normal } => (sample_cosine_hemisphere(normal, rng), 1.0),
            };
            value +=
                throughput * self.next_event(mono, sun, x, direction, continuation, vertex, rng);
            if order >= self.options.max_orders {
                return (value, throughput);
            }
            direction = continuation;
            throughput *= direction_weight;
            if let Vertex::Ground { .. } = vertex {
                throughput *= mono.ground_albedo;
            }
            if order >= RUSSIAN_ROULETTE_START {
                let survival = throughput.min(1.0);
                if survival <= 0.0 || rng.uniform() >= survival {
                    return (value, 0.0);
                }
                throughput /= survival;
            }
            if throughput == 0.0 {
                return (value, 0.0);
            }
            let (flight, weight) = self.next_vertex(mono, (direction, sun), x, order, rng);
            throughput *= weight;
            match flight {
                Flight::Escape => return (value, 0.0),
                Flight::Ground(point) => {
                    let normal = point.normalize();
                    x = normal * self.profiles.bottom_radius_km();
                    vertex = Vertex::Ground { normal };
                }
                Flight::Collision(point, densities) => {
                    x = point;
                    vertex = Vertex::Medium { densities };
                }
            }
            order += 1;
        }
    }

    /// The next vertex of a path leaving `x` along `direction`, and the factor of the path
    /// throughput it brings.
    ///
    /// Plain free flight ([`Self::free_flight`]): a collision at `y` has density
    /// `σ_t(y) T(x, y)` and factor `σ_s/σ_t`, the ground has probability `T(x, x_b)` and
    /// factor 1. That is all with no sun, and from a path's later vertices.
    ///
    /// From a path's first vertices (`order` counts them from 1), with the sun, free flight
    /// follows the air where the light mostly is not:
    /// - from `x` in the planet's shadow, light reaches the path only where it leaves the
    ///   shadow, often high up where free flight rarely stops (at twilight nearly all the
    ///   sky's light is of this kind): the proposal `p` is an exponential in the ray's sunlit
    ///   part `[t_a, t_b]` ([`lit_interval`]), taken with probability `α`
    ///   ([`LIT_PROPOSAL_PROBABILITY`]), from the first [`SHADOW_PROPOSAL_ORDERS`] vertices;
    /// - from a sunlit `x`, the next vertex's light is mostly the sun's, seen through
    ///   `T_sun`, which at sunset grows by orders of magnitude up the ray while `σ_t T` falls:
    ///   `p` follows the single scattering of sunlight along the ray
    ///   ([`Proposal::along_sunlit_ray`]), taken with probability `α`
    ///   ([`SUNLIT_VERTEX_PROPOSAL_PROBABILITY`]), from the first [`SUNLIT_PROPOSAL_ORDERS`].
    ///
    /// The two strategies (free flight with probability `1 − α`, `p` with `α`) are combined by
    /// one-sample multiple importance sampling with the balance heuristic, its weights taken
    /// with a transmittance `T̂ ≥ T`: with `D(t) = (1 − α) σ_t T̂ + α p`, a collision at `y`
    /// brings `σ_s T̂ / D` from free flight (whose own `T` cancels) and `σ_s T / D` from the
    /// proposal (`T` exact by quadrature). The two MIS weights sum to 1 whatever `T̂` is, so
    /// the estimate is unbiased for any `α < 1`, and with `T̂ ≥ T` both factors stay below
    /// `σ_s/((1 − α) σ_t)`. `T̂` is exact for the shadow proposal; for the sunlit one it is
    /// a bound from the extinction at the proposal's bin edges
    /// ([`SunlitRayProposal::transmittance_bound`]), which spares free flight a quadrature.
    /// Where `p = 0` free flight brings `σ_s/((1 − α) σ_t)`, and the ground, reached only by
    /// free flight, `1/(1 − α)`.
    fn next_vertex(
        &self,
        mono: &Monochromatic,
        (direction, sun): (DVec3, DVec3),
        x: DVec3,
        order: usize,
        rng: &mut Rng,
    ) -> (Flight, f64) {
        let bottom = self.profiles.bottom_radius_km();
        let shadowed = !sees_sun_centre(x, sun, bottom);
        let orders = if shadowed {
            SHADOW_PROPOSAL_ORDERS
        } else {
            SUNLIT_PROPOSAL_ORDERS
        };
        let proposal = if self.options.lighting == Lighting::Sun && order <= orders {
            let (length, _) = self.profiles.segment(x, direction);
            if shadowed {
                let alpha = self.lit_proposal_probability;
                (alpha > 0.0)
                    .then(|| lit_interval(x, direction, sun, bottom, length))
                    .flatten()
                    .map(|(t_a, t_b)| {
                        // The altitude's rate of change where the ray leaves the shadow sets
                        // the exponential's rate (floored: a grazing or descending ray gets a
                        // long tail).
                        let y_a = x + direction * t_a;
                        let climb = (y_a.dot(direction) / y_a.length()).max(0.05);
                        let rate = climb / LIT_PROPOSAL_SCALE_HEIGHT_KM;
                        let e = ExponentialInterval::new(t_a, t_b, rate);
                        (alpha, DistanceProposal::LeavingShadow(e))
                    })
            } else {
                let alpha = self.sunlit_vertex_proposal_probability;
                (alpha > 0.0)
                    .then(|| {
                        Proposal::along_sunlit_ray(
                            mono,
                            &self.profiles,
                            self.sun_depths(),
                            (x, direction, sun),
                            length,
                        )
                    })
                    .flatten()
                    .map(|p| (alpha, DistanceProposal::Sunlit(p)))
            }
        } else {
            None
        };
        let Some((alpha, proposal)) = proposal else {
            let flight = self.free_flight(mono, x, direction, rng);
            let weight = match &flight {
                Flight::Collision(_, densities) => {
                    let (s_r, s_m) = mono.scattering(*densities);
                    (s_r + s_m) / mono.extinction(*densities)
                }
                _ => 1.0,
            };
            return ends_without_scatterers(flight, weight);
        };
        // One-sample MIS of free flight and the proposal (see above): T̂ is exact for the
        // shadow proposal, an upper bound for the sunlit one.
        let exact_transmittance =
            |t: f64| (-mono.optical_depth(self.profiles.density_integrals(x, direction, t))).exp();
        let transmittance_for_weights = |t: f64| match &proposal {
            DistanceProposal::Sunlit(p) => p.transmittance_bound(t),
            DistanceProposal::LeavingShadow(_) => exact_transmittance(t),
        };
        let denominator = |t: f64, densities: DVec3, transmittance: f64| {
            (1.0 - alpha) * mono.extinction(densities) * transmittance + alpha * proposal.pdf(t)
        };
        if rng.uniform() < alpha {
            let t = proposal.sample(rng);
            let y = x + direction * t;
            let densities = self.profiles.densities_at(y);
            let (s_r, s_m) = mono.scattering(densities);
            let transmittance = exact_transmittance(t);
            let estimate = match &proposal {
                DistanceProposal::Sunlit(p) => p.transmittance_bound(t),
                DistanceProposal::LeavingShadow(_) => transmittance,
            };
            let d = denominator(t, densities, estimate);
            let weight = if d > 0.0 {
                (s_r + s_m) * transmittance / d
            } else {
                0.0
            };
            return ends_without_scatterers(Flight::Collision(y, densities), weight);
        }
        let flight = self.free_flight(mono, x, direction, rng);
        let weight = match &flight {
            Flight::Collision(y, densities) => {
                let t = (*y - x).dot(direction);
                let (s_r, s_m) = mono.scattering(*densities);
                if proposal.pdf(t) > 0.0 {
                    let estimate = transmittance_for_weights(t);
                    (s_r + s_m) * estimate / denominator(t, *densities, estimate)
                } else {
                    // Where p = 0 free flight's weight is 1 and T cancels.
                    (s_r + s_m) / ((1.0 - alpha) * mono.extinction(*densities))
                }
            }
            Flight::Ground(_) => 1.0 / (1.0 - alpha),
            Flight::Escape => 0.0,
        };
        ends_without_scatterers(flight, weight)
    }

    /// Delta tracking from `x` along `direction`: tentative collisions at exponential steps of
    /// rate σ̄ ([`Monochromatic::majorant`]), each real with probability `σ_t(y)/σ̄`.
    fn free_flight(
        &self,
        mono: &Monochromatic,
        x: DVec3,
        direction: DVec3,
        rng: &mut Rng,
    ) -> Flight {
        let (length, hits_ground) = self.profiles.segment(x, direction);
        let majorant = mono.majorant();
        let mut t = 0.0;
        if majorant > 0.0 {
            loop {
                t -= rng.uniform_open_low().ln() / majorant;
                if t >= length {
                    break;
                }
                let y = x + direction * t;
                let rho = self.profiles.densities_at(y);
                let extinction = mono.extinction(rho);
                if rng.uniform() * majorant < extinction {
                    return Flight::Collision(y, rho);
                }
            }
        }
        if hits_ground {
            Flight::Ground(x + direction * length)
        } else {
            Flight::Escape
        }
    }

    /// The direction a path goes on in from a medium vertex at `x`, and the factor of the
    /// throughput it brings. From a sunlit `x` (or with no sun), exactly the phase mixture
    /// (factor 1). From `x` in the planet's shadow, the light that reaches it was scattered
    /// once more where the path leaves the shadow, mostly forwards by the aerosols: a path
    /// going on towards the sun, at angle θ with it, sees that light through the Mie peak at
    /// cos θ. With probability `β` ([`SUNWARD_LOBE_PROBABILITY`]) the direction is drawn from
    /// a Cornette–Shanks lobe `p_lobe(s·ω)` of asymmetry [`SUNWARD_LOBE_G`] about the sun
    /// instead; the factor is `p(ω)/((1 − β) p(ω) + β p_lobe(ω))` (at most `1/(1 − β)`).
    fn continuation_in_medium(
        &self,
        mono: &Monochromatic,
        (direction, sun): (DVec3, DVec3),
        x: DVec3,
        densities: DVec3,
        shadow_proposals: bool,
        rng: &mut Rng,
    ) -> (DVec3, f64) {
        let beta = self.sunward_lobe_probability;
        if self.options.lighting != Lighting::Sun
            || !shadow_proposals
            || beta <= 0.0
            || sees_sun_centre(x, sun, self.profiles.bottom_radius_km())
        {
            return (
                self.sample_phase_mixture(mono, densities, direction, rng),
                1.0,
            );
        }
        let continuation = if rng.uniform() < beta {
            let cos_theta = sample_cornette_shanks_cosine(SUNWARD_LOBE_G, rng);
            sampling::direction_about(sun, cos_theta, 2.0 * PI * rng.uniform())
        } else {
            self.sample_phase_mixture(mono, densities, direction, rng)
        };
        let phase = self.phase_mixture(mono, densities, direction.dot(continuation));
        let lobe = cornette_shanks_phase(SUNWARD_LOBE_G, sun.dot(continuation).clamp(-1.0, 1.0));
        let q = (1.0 - beta) * phase + beta * lobe;
        (continuation, if q > 0.0 { phase / q } else { 0.0 })
    }

    /// A continuation direction drawn from the phase mixture at densities ρ:
    /// Rayleigh with probability `β_R ρ_R / σ_s`, else Cornette–Shanks, about `direction`.
    fn sample_phase_mixture(
        &self,
        mono: &Monochromatic,
        densities: DVec3,
        direction: DVec3,
        rng: &mut Rng,
    ) -> DVec3 {
        let (s_r, s_m) = mono.scattering(densities);
        let nu = if rng.uniform() * (s_r + s_m) < s_r {
            sample_rayleigh_cosine(rng.uniform())
        } else {
            sample_cornette_shanks_cosine(mono.mie_phase_g, rng)
        };
        sampling::direction_about(direction, nu, 2.0 * PI * rng.uniform())
    }

    /// The phase mixture `p(ν) = (β_R ρ_R P_R(ν) + β_M ρ_M P_M(g, ν)) / σ_s` (sr⁻¹).
    fn phase_mixture(&self, mono: &Monochromatic, densities: DVec3, nu: f64) -> f64 {
        let (s_r, s_m) = mono.scattering(densities);
        (s_r * rayleigh_phase(nu) + s_m * cornette_shanks_phase(mono.mie_phase_g, nu)) / (s_r + s_m)
    }

    /// Transmittance from `x` along `w` out of the atmosphere: `exp(−τ)` by adaptive
    /// quadrature, 0 if the ray meets the ground.
    pub fn shadow_transmittance(&self, mono: &Monochromatic, x: DVec3, w: DVec3) -> f64 {
        if self.profiles.distance_to_ground(x, w).is_some() {
            return 0.0;
        }
        let d = self.profiles.distance_to_top(x, w);
        (-mono.optical_depth(self.profiles.density_integrals(x, w, d))).exp()
    }

    /// Next-event estimate of the light scattered at a vertex towards the camera (the
    /// direction of travel is `direction`), see the module documentation. `continuation` is
    /// the direction the path goes on in, drawn from the vertex's phase function or cosine
    /// lobe: the uniform environment's NEE uses it as its light direction (each term stays
    /// unbiased, and the two are negatively correlated: a ray that sees the sky escapes).
    #[allow(clippy::too_many_arguments)] // the vertex and its two directions
    fn next_event(
        &self,
        mono: &Monochromatic,
        sun: DVec3,
        x: DVec3,
        direction: DVec3,
        continuation: DVec3,
        vertex: Vertex,
        rng: &mut Rng,
    ) -> f64 {
        match self.options.lighting {
            Lighting::Sun => {
                let one_minus_cos = self.sun_one_minus_cos();
                let light = sample_cone(sun, one_minus_cos, rng);
                let solid_angle = 2.0 * PI * one_minus_cos;
                let f = match vertex {
                    Vertex::Medium { densities } => {
                        self.phase_mixture(mono, densities, direction.dot(light))
                    }
                    Vertex::Ground { normal } => {
                        mono.ground_albedo / PI * normal.dot(light).max(0.0)
                    }
                };
                if f == 0.0 {
                    return 0.0;
                }
                f * self.sun_radiance(mono)
                    * solid_angle
                    * self.shadow_transmittance(mono, x, light)
            }
            Lighting::UniformEnvironment { radiance } => {
                let weight = match vertex {
                    Vertex::Medium { .. } => 1.0,
                    Vertex::Ground { .. } => mono.ground_albedo,
                };
                weight * radiance * self.shadow_transmittance(mono, x, continuation)
            }
        }
    }
}

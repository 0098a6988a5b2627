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
//!   the two combined by multiple importance sampling (`proposals.rs`): from a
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
//! - Splitting: a path whose throughput exceeds 1 at a vertex goes on as `⌈throughput⌉`
//!   independent copies (at most 16) of `throughput/m` each, and from a first vertex in the
//!   planet's shadow as at least 4; each copy draws its own continuation, the vertex's
//!   next-event estimate is counted once (unbiased: the copies' sum has the expectation of
//!   one path). Paths whose throughput the shadow proposals have grown, and that then find
//!   sunlit air, were the rare large samples that made twilight and night-side estimates
//!   heavy-tailed (docs/ARCHITECTURE.md, § Reference path tracer).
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
//!
//! # Files
//! - `estimator.rs`: [`Reference`], its options and estimates, seeding and accumulation.
//! - `paths.rs`: the paths (free flight, vertices, continuation, Russian roulette, next-event
//!   estimation; [`Lighting`]).
//! - `proposals.rs`: the camera segment and its proposal, the shadow, lit and sunlit
//!   proposals, and their multiple-importance-sampling weights.
//!
//! Each depends only on the ones below it: estimator → paths → proposals.
//! - `medium.rs` (the atmosphere at one wavelength, [`Monochromatic`]), `sunlight.rs` (the
//!   proposals' sunlight table), [`sampling`], [`wavelength`], [`rng`].

mod estimator;
mod medium;
mod paths;
mod proposals;
pub mod rng;
pub mod sampling;
mod sunlight;
pub mod wavelength;

#[cfg(test)]
mod tests;

pub use estimator::{Estimate, Reference, ReferenceOptions, XyzEstimate, XYZ_WAVELENGTH_RANGE_NM};
pub use medium::{Monochromatic, Profiles};
pub use paths::{Lighting, RUSSIAN_ROULETTE_START};

//! The proposals of the estimator: where a path's distances and directions are drawn from
//! something closer to where the light is than free flight and phase sampling, and the
//! weights that keep the estimate unbiased (see the module documentation of [`super`]).
//!
//! - The camera segment's distance: a piecewise-constant pdf on a grid, a mixture of `σ_s·T`
//!   (the planet's shadow weighted down) and the single-scattering integrand
//!   ([`Proposal::camera`]).
//! - From a vertex in the planet's shadow: an exponential in the ray's sunlit part (the lit
//!   distance proposal, [`lit_interval`]) and a forward lobe about the sun for the direction
//!   ([`sample_sunward_lobe`], [`sunward_lobe_factor`]).
//! - From a sunlit vertex: the single scattering of sunlight along the ray (the sunlit
//!   distance proposal, [`Proposal::along_sunlit_ray`]).
//!
//! The distance proposals are mixed with free flight by one-sample multiple importance
//! sampling, whose weights are [`DistanceProposal::proposed_collision_factor`] and
//! [`DistanceProposal::free_flight_collision_factor`]. [`Proposals`] holds the probabilities
//! and the sunlight table; the paths ([`super::paths`]) draw from them. This file depends on
//! neither the paths nor the estimator.

use super::medium::{Monochromatic, Profiles};
use super::rng::Rng;
use super::sampling::{self, sample_cornette_shanks_cosine};
use super::sunlight::SunDepths;
use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase};
use glam::DVec3;
use std::f64::consts::PI;
use std::sync::OnceLock;

/// Intervals of the camera-segment proposal pdf.
const PROPOSAL_INTERVALS: usize = 512;

/// Share of the camera segment's proposal that follows the single-scattering integrand
/// `σ_s p(ν) T(x, y) T_sun(y)` (the rest follows `σ_s T(x, y)`, see [`Proposal::camera`]).
const SUNLIGHT_PROPOSAL_SHARE: f64 = 0.5;

/// Weight of a grid point in the planet's shadow in the camera segment's proposal, relative
/// to a sunlit one: in the shadow only multiple scattering arrives. At twilight the lit part
/// of a view ray is high up where the air is thin, so a proposal of `σ_s·T` alone puts
/// nearly every sample in the shadow, where next-event estimation finds the sun hidden.
const SHADOW_PROPOSAL_WEIGHT: f64 = 0.02;

/// Probability of the lit distance proposal of a path's next vertex from a vertex in the
/// planet's shadow (see [`Proposals::distance`]).
const LIT_PROPOSAL_PROBABILITY: f64 = 0.5;

/// Scale height (km) of the lit proposal's exponential fall-off along the ray (a proposal:
/// any value keeps the estimate unbiased; that of Earth's Rayleigh profile).
const LIT_PROPOSAL_SCALE_HEIGHT_KM: f64 = 8.0;

/// Probability of the sunward lobe for a path's direction from a vertex in the planet's
/// shadow (see [`sample_sunward_lobe`]).
const SUNWARD_LOBE_PROBABILITY: f64 = 0.5;

/// Asymmetry of the sunward lobe (a proposal: any value in (−1, 1) keeps the estimate
/// unbiased; about that of Earth's aerosols).
const SUNWARD_LOBE_G: f64 = 0.7;

/// The proposals from a vertex in the planet's shadow (the lit distance proposal of
/// [`Proposals::distance`], the sunward lobe of [`sample_sunward_lobe`]) are used from the
/// first this many vertices of a path only: each multiplies the throughput of a path that
/// stays in the shadow by up to 2 (`1/(1 − α)`, `1/(1 − β)`), so their second moments grow
/// with every shadowed bounce, and four still reach the paths that bounce low in the shadow
/// before they find sunlit air (docs/ARCHITECTURE.md, § Reference path tracer).
pub(super) const SHADOW_PROPOSAL_ORDERS: usize = 4;

/// Probability of the sunlit distance proposal of a path's next vertex from a sunlit vertex
/// (see [`Proposals::distance`]).
const SUNLIT_VERTEX_PROPOSAL_PROBABILITY: f64 = 0.5;

/// The sunlit distance proposal of [`Proposals::distance`] is used from the first this many
/// vertices of a path only: the sunlight it follows is mostly found at orders 1 and 2, and it
/// costs a quadrature per vertex.
const SUNLIT_PROPOSAL_ORDERS: usize = 2;

/// Bins of the sunlit proposal along a path's ray ([`Proposal::along_sunlit_ray`]): coarse
/// is enough, since finer bins lowered the noise no further (docs/ARCHITECTURE.md,
/// § Reference path tracer).
const SUNLIT_RAY_INTERVALS: usize = 8;

/// Whether the point `y` sees the sun's centre in direction `sun` over a planet of radius
/// `bottom_km`: the ray `y + t·sun` misses the sphere iff `b ≥ 0` or `b² < c` with
/// `b = y·sun`, `c = |y|² − R²`.
pub(super) fn sees_sun_centre(y: DVec3, sun: DVec3, bottom_km: f64) -> bool {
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
pub(super) fn lit_interval(
    x: DVec3,
    w: DVec3,
    sun: DVec3,
    bottom_km: f64,
    length: f64,
) -> Option<(f64, f64)> {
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

/// The camera segment, wavelength-independent part, with the grid its proposal is built on: the entry point, the direction, where
/// it leaves, the exact density integrals over the whole segment, and the densities on the
/// proposal grid `t_i = i·d/PROPOSAL_INTERVALS`.
pub(super) struct CameraSegment {
    pub(super) origin: DVec3,
    pub(super) direction: DVec3,
    pub(super) length: f64,
    pub(super) hits_ground: bool,
    pub(super) total_density_integrals: DVec3,
    pub(super) grid_densities: Vec<DVec3>,
    /// At each grid point, the approximate density integrals towards the sun's centre
    /// ([`SunDepths::at`]), `None` where the planet hides it; empty when the lighting is not
    /// the sun (every point counts as lit).
    pub(super) grid_sunlight: Vec<Option<DVec3>>,
    /// `ν = view · sun`, the scattering angle's cosine of single scattering (the same at every
    /// point of the segment).
    pub(super) nu: f64,
}

impl CameraSegment {
    /// The camera ray inside the atmosphere (geometry and densities on the grid; no sunlight
    /// yet, see [`Self::mark_sunlight`]), or `None` if it misses the atmosphere. A camera
    /// inside the planet is moved up to the ground.
    pub(super) fn new(p: &Profiles, camera: DVec3, view: DVec3) -> Option<CameraSegment> {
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

    /// The point of grid index `i`.
    fn grid_point(&self, i: usize) -> DVec3 {
        let n = self.grid_densities.len() - 1;
        self.origin + self.direction * (self.length * i as f64 / n as f64)
    }

    /// Fills [`Self::grid_sunlight`] from `sun_depths` for the sun in direction `sun`.
    pub(super) fn mark_sunlight(&mut self, sun: DVec3, sun_depths: &SunDepths) {
        self.nu = self.direction.dot(sun);
        self.grid_sunlight = (0..self.grid_densities.len())
            .map(|i| sun_depths.at(self.grid_point(i), sun))
            .collect();
    }

    /// Whether grid point `i` sees the sun's centre (always with no sun).
    pub(super) fn sunlit(&self, i: usize) -> bool {
        self.grid_sunlight.get(i).is_none_or(Option::is_some)
    }
}

/// The exponential pdf `p(t) = k e^{−k(t − t_a)} / (1 − e^{−k(t_b − t_a)})` on `[t_a, t_b]`
/// (km⁻¹), k > 0 in km⁻¹.
#[derive(Clone, Copy, Debug)]
pub(super) struct ExponentialInterval {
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
pub(super) struct Proposal {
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
    pub(super) fn camera(segment: &CameraSegment, mono: &Monochromatic, share: f64) -> Proposal {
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
    pub(super) fn along_sunlit_ray(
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
    pub(super) fn sample(&self, rng: &mut Rng) -> (f64, f64) {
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
    pub(super) fn pdf(&self, t: f64) -> f64 {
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
/// of transmittance with which the MIS weights weigh it against free flight
/// ([`DistanceProposal::free_flight_collision_factor`]).
pub(super) struct SunlitRayProposal {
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
    /// extinction of the bins. It keeps the MIS weights of [`DistanceProposal`] below
    /// `σ_s/((1 − α) σ_t)` whatever the bins.
    pub(super) fn transmittance_bound(&self, t: f64) -> f64 {
        let bins = self.lower_optical_depths.len();
        let i = ((t / self.proposal.bin_width).max(0.0) as usize).min(bins - 1);
        let into_bin = (t - i as f64 * self.proposal.bin_width).max(0.0);
        (-(self.lower_optical_depths[i] + into_bin * self.bin_lower_extinction[i])).exp()
    }
}

/// A proposal of the next vertex's distance from a vertex, mixed with free flight by
/// one-sample multiple importance sampling ([`DistanceProposal::proposed_collision_factor`]).
pub(super) enum DistanceProposal {
    /// From a vertex in the planet's shadow: an exponential in the ray's sunlit part.
    LeavingShadow(ExponentialInterval),
    /// From a sunlit vertex: where single scattering of sunlight along the ray is.
    Sunlit(SunlitRayProposal),
}

impl DistanceProposal {
    /// A distance drawn from the proposal (km).
    pub(super) fn sample(&self, rng: &mut Rng) -> f64 {
        match self {
            DistanceProposal::LeavingShadow(e) => e.sample(rng.uniform()),
            DistanceProposal::Sunlit(p) => p.proposal.sample(rng).0,
        }
    }

    /// The proposal's pdf at `t` (km⁻¹).
    fn pdf(&self, t: f64) -> f64 {
        match self {
            DistanceProposal::LeavingShadow(e) => e.pdf(t),
            DistanceProposal::Sunlit(p) => p.proposal.pdf(t),
        }
    }

    /// The transmittance `T̂(t) ≥ T(t)` of the MIS weights: the exact one (from `exact`) for
    /// the shadow proposal, [`SunlitRayProposal::transmittance_bound`] for the sunlit one
    /// (which spares free flight a quadrature).
    fn transmittance_for_weights(&self, t: f64, exact: impl FnOnce(f64) -> f64) -> f64 {
        match self {
            DistanceProposal::Sunlit(p) => p.transmittance_bound(t),
            DistanceProposal::LeavingShadow(_) => exact(t),
        }
    }

    /// The balance heuristic's denominator `D(t) = (1 − α) σ_t T̂ + α p(t)` at a point of
    /// densities `densities`.
    fn mis_denominator(
        &self,
        alpha: f64,
        mono: &Monochromatic,
        (t, densities): (f64, DVec3),
        transmittance: f64,
    ) -> f64 {
        (1.0 - alpha) * mono.extinction(densities) * transmittance + alpha * self.pdf(t)
    }

    /// The throughput factor of a collision at distance `t` (densities `densities`) drawn from
    /// this proposal, taken with probability `α` against free flight: `σ_s T / D(t)`, with
    /// the exact transmittance `T = transmittance` (0 where `D = 0`).
    ///
    /// One-sample multiple importance sampling of the two strategies with the balance
    /// heuristic, its weights taken with a transmittance `T̂ ≥ T`: a collision at `y` brings
    /// `σ_s T̂ / D` from free flight (whose own `T` cancels) and `σ_s T / D` from the proposal.
    /// The two MIS weights sum to 1 whatever `T̂` is, so the estimate is unbiased for any
    /// `α < 1`, and with `T̂ ≥ T` both factors stay below `σ_s/((1 − α) σ_t)`.
    pub(super) fn proposed_collision_factor(
        &self,
        alpha: f64,
        mono: &Monochromatic,
        (t, densities): (f64, DVec3),
        transmittance: f64,
    ) -> f64 {
        let (s_r, s_m) = mono.scattering(densities);
        let estimate = self.transmittance_for_weights(t, |_| transmittance);
        let d = self.mis_denominator(alpha, mono, (t, densities), estimate);
        if d > 0.0 {
            (s_r + s_m) * transmittance / d
        } else {
            0.0
        }
    }

    /// The throughput factor of a collision at distance `t` (densities `densities`) reached by
    /// free flight, taken with probability `1 − α` against this proposal: `σ_s T̂ / D(t)`
    /// ([`Self::proposed_collision_factor`]), `exact` giving `T` where `T̂` needs it; where
    /// `p = 0`, `σ_s/((1 − α) σ_t)`. The ground, reached only by free flight, brings
    /// `1/(1 − α)`.
    pub(super) fn free_flight_collision_factor(
        &self,
        alpha: f64,
        mono: &Monochromatic,
        (t, densities): (f64, DVec3),
        exact: impl FnOnce(f64) -> f64,
    ) -> f64 {
        let (s_r, s_m) = mono.scattering(densities);
        if self.pdf(t) > 0.0 {
            let estimate = self.transmittance_for_weights(t, exact);
            (s_r + s_m) * estimate / self.mis_denominator(alpha, mono, (t, densities), estimate)
        } else {
            // Where p = 0 free flight's weight is 1 and T cancels.
            (s_r + s_m) / ((1.0 - alpha) * mono.extinction(densities))
        }
    }
}

/// The proposals of a reference renderer: the probability (or share) with which each is
/// taken, 0 turning it off (plain free flight and phase sampling, for the tests), whether
/// paths are split, and the sunlight table that shapes the proposals, built on first use.
pub(super) struct Proposals {
    /// The lit distance proposal from a vertex in the planet's shadow
    /// ([`LIT_PROPOSAL_PROBABILITY`]).
    pub(super) lit_probability: f64,
    /// The sunward lobe for the direction from a vertex in the shadow
    /// ([`SUNWARD_LOBE_PROBABILITY`]).
    pub(super) sunward_lobe_probability: f64,
    /// The sunlit distance proposal from a sunlit vertex
    /// ([`SUNLIT_VERTEX_PROPOSAL_PROBABILITY`]).
    pub(super) sunlit_probability: f64,
    /// The share of the camera segment's proposal that follows the single-scattering
    /// integrand ([`SUNLIGHT_PROPOSAL_SHARE`]).
    pub(super) sunlight_share: f64,
    /// Whether paths are split into copies where their throughput is large and from a first
    /// vertex in the planet's shadow (`Paths::split_copies`).
    pub(super) splitting: bool,
    /// The sunlight table, built on first use ([`Self::sun_depths`]).
    pub(super) sun_depths: OnceLock<SunDepths>,
}

impl Default for Proposals {
    fn default() -> Self {
        Proposals {
            lit_probability: LIT_PROPOSAL_PROBABILITY,
            sunward_lobe_probability: SUNWARD_LOBE_PROBABILITY,
            sunlit_probability: SUNLIT_VERTEX_PROPOSAL_PROBABILITY,
            sunlight_share: SUNLIGHT_PROPOSAL_SHARE,
            splitting: true,
            sun_depths: OnceLock::new(),
        }
    }
}

impl Proposals {
    /// The sunlight table of the proposals ([`SunDepths`] of `profiles`, always the same
    /// atmosphere's).
    pub(super) fn sun_depths(&self, profiles: &Profiles) -> &SunDepths {
        self.sun_depths.get_or_init(|| SunDepths::new(profiles))
    }

    /// The camera segment's proposal at one wavelength ([`Proposal::camera`] with this
    /// sunlight share).
    pub(super) fn camera(&self, segment: &CameraSegment, mono: &Monochromatic) -> Proposal {
        Proposal::camera(segment, mono, self.sunlight_share)
    }

    /// With the sun, the distance proposal of a path's next vertex from `x` along
    /// `direction`, and the probability `α` with which it is taken against free flight;
    /// `None` for plain free flight (a later vertex, or no light to propose). From a path's
    /// first vertices (`order` counts them from 1) free flight follows the air where the
    /// light mostly is not:
    /// - from `x` in the planet's shadow, light reaches the path only where it leaves the
    ///   shadow, often high up where free flight rarely stops (at twilight nearly all the
    ///   sky's light is of this kind): the proposal `p` is an exponential in the ray's sunlit
    ///   part `[t_a, t_b]` ([`lit_interval`]), taken with probability `α`
    ///   ([`Self::lit_probability`]), from the first [`SHADOW_PROPOSAL_ORDERS`] vertices;
    /// - from a sunlit `x`, the next vertex's light is mostly the sun's, seen through
    ///   `T_sun`, which at sunset grows by orders of magnitude up the ray while `σ_t T` falls:
    ///   `p` follows the single scattering of sunlight along the ray
    ///   ([`Proposal::along_sunlit_ray`]), taken with probability `α`
    ///   ([`Self::sunlit_probability`]), from the first [`SUNLIT_PROPOSAL_ORDERS`].
    pub(super) fn distance(
        &self,
        profiles: &Profiles,
        mono: &Monochromatic,
        (direction, sun): (DVec3, DVec3),
        x: DVec3,
        order: usize,
    ) -> Option<(f64, DistanceProposal)> {
        let bottom = profiles.bottom_radius_km();
        let shadowed = !sees_sun_centre(x, sun, bottom);
        let orders = if shadowed {
            SHADOW_PROPOSAL_ORDERS
        } else {
            SUNLIT_PROPOSAL_ORDERS
        };
        if order > orders {
            return None;
        }
        let (length, _) = profiles.segment(x, direction);
        if shadowed {
            let alpha = self.lit_probability;
            (alpha > 0.0)
                .then(|| lit_interval(x, direction, sun, bottom, length))
                .flatten()
                .map(|(t_a, t_b)| {
                    // The altitude's rate of change where the ray leaves the shadow sets the
                    // exponential's rate (floored: a grazing or descending ray gets a long
                    // tail).
                    let y_a = x + direction * t_a;
                    let climb = (y_a.dot(direction) / y_a.length()).max(0.05);
                    let rate = climb / LIT_PROPOSAL_SCALE_HEIGHT_KM;
                    let e = ExponentialInterval::new(t_a, t_b, rate);
                    (alpha, DistanceProposal::LeavingShadow(e))
                })
        } else {
            let alpha = self.sunlit_probability;
            (alpha > 0.0)
                .then(|| {
                    let sun_depths = self.sun_depths(profiles);
                    Proposal::along_sunlit_ray(
                        mono,
                        profiles,
                        sun_depths,
                        (x, direction, sun),
                        length,
                    )
                })
                .flatten()
                .map(|p| (alpha, DistanceProposal::Sunlit(p)))
        }
    }
}

/// A direction drawn from the sunward lobe: a Cornette–Shanks lobe `p_lobe(s·ω)` of asymmetry
/// [`SUNWARD_LOBE_G`] about the sun direction `sun`.
///
/// From a vertex in the planet's shadow, the light that reaches it was scattered once more
/// where the path leaves the shadow, mostly forwards by the aerosols: a path going on towards
/// the sun, at angle θ with it, sees that light through the Mie peak at cos θ.
pub(super) fn sample_sunward_lobe(sun: DVec3, rng: &mut Rng) -> DVec3 {
    let cos_theta = sample_cornette_shanks_cosine(SUNWARD_LOBE_G, rng);
    sampling::direction_about(sun, cos_theta, 2.0 * PI * rng.uniform())
}

/// The throughput factor of a `continuation` drawn from the phase mixture with probability
/// `1 − β` and from the sunward lobe with probability `β`: `p(ω)/((1 − β) p(ω) + β p_lobe(ω))`
/// with `phase = p(ω)` (at most `1/(1 − β)`; 0 where both vanish).
pub(super) fn sunward_lobe_factor(beta: f64, phase: f64, sun: DVec3, continuation: DVec3) -> f64 {
    let lobe = cornette_shanks_phase(SUNWARD_LOBE_G, sun.dot(continuation).clamp(-1.0, 1.0));
    let q = (1.0 - beta) * phase + beta * lobe;
    if q > 0.0 {
        phase / q
    } else {
        0.0
    }
}

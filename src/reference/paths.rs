//! The paths of the estimator: the camera segment, the vertices of a path, free flight by
//! delta tracking, continuation by phase or cosine sampling, Russian roulette and the order
//! cap, and next-event estimation at every vertex (see the module documentation of
//! [`super`]). Where a path's next distance or direction is drawn from a proposal instead,
//! [`super::proposals`] gives the proposal and its weights. This file does not depend on the
//! estimator, which builds a [`Paths`] for each call.

use super::medium::{Monochromatic, Profiles};
use super::proposals::{
    sample_sunward_lobe, sees_sun_centre, sunward_lobe_factor, CameraSegment, Proposal, Proposals,
    SHADOW_PROPOSAL_ORDERS,
};
use super::rng::Rng;
use super::sampling::{
    self, sample_cone, sample_cornette_shanks_cosine, sample_cosine_hemisphere,
    sample_rayleigh_cosine,
};
use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase};
use glam::DVec3;
use std::f64::consts::PI;

/// Order (vertex count) from which Russian roulette may stop a path.
pub const RUSSIAN_ROULETTE_START: usize = 4;

/// Throughput above which a path is split into copies ([`Paths::split_copies`]).
const SPLIT_THROUGHPUT: f64 = 1.0;

/// Most copies a path is split into at one vertex.
const MAX_SPLIT_COPIES: usize = 16;

/// Copies a path goes on as from its first vertex when that vertex is in the planet's shadow
/// (at least; [`Paths::split_copies`]).
const SHADOW_FIRST_VERTEX_COPIES: usize = 4;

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

/// What the paths of a reference renderer need: the medium, the proposals, the lighting, the
/// order cap, whether a ground point the view ray hits counts, and the sun's angular radius.
pub(super) struct Paths<'a> {
    pub(super) profiles: &'a Profiles,
    pub(super) proposals: &'a Proposals,
    pub(super) lighting: Lighting,
    /// Hard cap on the vertices of a path.
    pub(super) max_orders: usize,
    pub(super) include_ground_surface: bool,
    /// The sun disc's angular radius α, rad.
    pub(super) sun_angular_radius_rad: f64,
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

/// A collision whose throughput factor is 0 (no scatterers there: pure absorption, or a
/// sunlit sample above the scatterers) ends the path: its vertex would divide by σ_s in the
/// phase mixture.
fn ends_without_scatterers(flight: Flight, weight: f64) -> (Flight, f64) {
    match flight {
        Flight::Collision(..) if weight <= 0.0 => (Flight::Escape, 0.0),
        _ => (flight, weight),
    }
}

impl Paths<'_> {
    /// The camera ray inside the atmosphere ([`CameraSegment::new`]), or `None` if it misses
    /// it; with the sun as lighting, its grid points marked sunlit or not (for the proposal).
    pub(super) fn camera_segment(
        &self,
        camera: DVec3,
        view: DVec3,
        sun: DVec3,
    ) -> Option<CameraSegment> {
        let mut segment = CameraSegment::new(self.profiles, camera, view)?;
        if self.lighting == Lighting::Sun {
            segment.mark_sunlight(sun, self.proposals.sun_depths(self.profiles));
        }
        Some(segment)
    }

    /// One sample of the camera ray's random part: the in-scattering along the segment (a
    /// distance from the proposal, weight `T σ_s / q`), plus, if the ground surface is asked
    /// for and the ray hits it, the ground vertex with throughput `T(x, x_b)`. Returns the
    /// value and the throughput stopped by the order cap.
    pub(super) fn sample_camera_ray(
        &self,
        segment: &CameraSegment,
        proposal: &Proposal,
        mono: &Monochromatic,
        sun: DVec3,
        rng: &mut Rng,
    ) -> (f64, f64) {
        let mut value = 0.0;
        let mut truncated = 0.0;
        if let Some((y, rho, throughput)) = self.camera_vertex(segment, proposal, mono, rng) {
            let vertex = (y, segment.direction, Vertex::Medium { densities: rho });
            let (v, tr) = self.trace(mono, sun, vertex, throughput, rng);
            value += v;
            truncated += tr;
        }
        if self.include_ground_surface && segment.hits_ground {
            let transmittance = (-mono.optical_depth(segment.total_density_integrals)).exp();
            if transmittance > 0.0 {
                let end = segment.origin + segment.direction * segment.length;
                let normal = end.normalize();
                let ground = normal * self.profiles.bottom_radius_km();
                let vertex = (ground, segment.direction, Vertex::Ground { normal });
                let (v, tr) = self.trace(mono, sun, vertex, transmittance, rng);
                value += v;
                truncated += tr;
            }
        }
        (value, truncated)
    }

    /// A scattering vertex on the camera segment drawn from `proposal`: its point, densities
    /// and throughput `T(x, y) σ_s(y) / q(t)`, or `None` where nothing scatters (or `q = 0`).
    fn camera_vertex(
        &self,
        segment: &CameraSegment,
        proposal: &Proposal,
        mono: &Monochromatic,
        rng: &mut Rng,
    ) -> Option<(DVec3, DVec3, f64)> {
        let (t, pdf) = proposal.sample(rng);
        let y = segment.origin + segment.direction * t;
        let rho = self.profiles.densities_at(y);
        let (s_r, s_m) = mono.scattering(rho);
        if s_r + s_m <= 0.0 || pdf <= 0.0 {
            return None;
        }
        let integrals = self
            .profiles
            .density_integrals(segment.origin, segment.direction, t);
        let throughput = (-mono.optical_depth(integrals)).exp() * (s_r + s_m) / pdf;
        Some((y, rho, throughput))
    }

    /// The rest of a path from its first vertex at `x`, reached travelling along `direction`
    /// with `throughput`: NEE at every vertex, continuation by phase / cosine sampling, free
    /// flight by delta tracking, Russian roulette, order cap. Returns the radiance and the
    /// throughput of a path stopped by the cap (0 if it ended naturally).
    fn trace(
        &self,
        mono: &Monochromatic,
        sun: DVec3,
        state: (DVec3, DVec3, Vertex),
        throughput: f64,
        rng: &mut Rng,
    ) -> (f64, f64) {
        self.trace_from(mono, sun, state, throughput, 1, rng)
    }

    /// [`Self::trace`] from a vertex of order `order` (vertices counted from 1). At a vertex
    /// where [`Self::split_copies`] gives `m > 1`, the path goes on as `m` independent copies
    /// of throughput `throughput/m`, each drawing its own continuation (splitting: unbiased,
    /// since the copies' sum has the expectation of one path); the vertex's next-event
    /// estimate is counted once, with the whole throughput.
    fn trace_from(
        &self,
        mono: &Monochromatic,
        sun: DVec3,
        (mut x, mut direction, mut vertex): (DVec3, DVec3, Vertex),
        mut throughput: f64,
        mut order: usize,
        rng: &mut Rng,
    ) -> (f64, f64) {
        let mut value = 0.0;
        let mut truncated = 0.0;
        loop {
            let copies = self.split_copies(sun, x, throughput, order);
            let share = throughput / copies as f64;
            let mut goes_on = false;
            for copy in 0..copies {
                let (continuation, direction_weight) = match vertex {
                    Vertex::Medium { densities } => {
                        let shadow_proposals = order <= SHADOW_PROPOSAL_ORDERS;
                        let dirs = (direction, sun);
                        self.continuation_in_medium(mono, dirs, x, densities, shadow_proposals, rng)
                    }
                    Vertex::Ground { normal } => (sample_cosine_hemisphere(normal, rng), 1.0),
                };
                if copy == 0 {
                    let nee = self.next_event(mono, sun, x, direction, continuation, vertex, rng);
                    value += throughput * nee;
                }
                if order >= self.max_orders {
                    return (value, truncated + throughput);
                }
                let next = self.step(
                    mono,
                    sun,
                    (x, vertex, continuation),
                    share * direction_weight,
                    order,
                    rng,
                );
                let Some((next_vertex, next_throughput)) = next else {
                    continue;
                };
                if copy + 1 < copies {
                    let (v, t) =
                        self.trace_from(mono, sun, next_vertex, next_throughput, order + 1, rng);
                    value += v;
                    truncated += t;
                } else {
                    (x, direction, vertex) = next_vertex;
                    throughput = next_throughput;
                    order += 1;
                    goes_on = true;
                }
            }
            if !goes_on {
                return (value, truncated);
            }
        }
    }

    /// The copies a path of throughput `throughput` at vertex `x` of order `order` goes on
    /// as ([`Self::trace_from`]): `⌈throughput⌉` above [`SPLIT_THROUGHPUT`] (at most
    /// [`MAX_SPLIT_COPIES`]), and at least [`SHADOW_FIRST_VERTEX_COPIES`] from a first vertex
    /// in the planet's shadow with the sun as lighting; else 1 (always 1 with
    /// [`Proposals::splitting`] off).
    ///
    /// A path of large throughput that finds sunlit air is a rare, large sample, and from the
    /// shadow only paths that find sunlit air bring light: split, they become several smaller
    /// tries (docs/ARCHITECTURE.md, § Reference path tracer).
    fn split_copies(&self, sun: DVec3, x: DVec3, throughput: f64, order: usize) -> usize {
        if !self.proposals.splitting {
            return 1;
        }
        let by_throughput = if throughput > SPLIT_THROUGHPUT {
            (throughput.ceil() as usize).min(MAX_SPLIT_COPIES)
        } else {
            1
        };
        let shadowed_first = order == 1
            && self.lighting == Lighting::Sun
            && !sees_sun_centre(x, sun, self.profiles.bottom_radius_km());
        if shadowed_first {
            by_throughput.max(SHADOW_FIRST_VERTEX_COPIES)
        } else {
            by_throughput
        }
    }

    /// From a vertex `x` of order `order`, a path going on along `continuation` with
    /// `throughput` (the continuation's weight included): the ground's albedo, Russian
    /// roulette, and the flight to the next vertex. Returns the next vertex (position,
    /// direction of travel, kind) and its throughput, or `None` where the path ends.
    fn step(
        &self,
        mono: &Monochromatic,
        sun: DVec3,
        (x, vertex, continuation): (DVec3, Vertex, DVec3),
        mut throughput: f64,
        order: usize,
        rng: &mut Rng,
    ) -> Option<((DVec3, DVec3, Vertex), f64)> {
        if let Vertex::Ground { .. } = vertex {
            throughput *= mono.ground_albedo;
        }
        if order >= RUSSIAN_ROULETTE_START {
            let survival = throughput.min(1.0);
            if survival <= 0.0 || rng.uniform() >= survival {
                return None;
            }
            throughput /= survival;
        }
        if throughput == 0.0 {
            return None;
        }
        let (flight, weight) = self.next_vertex(mono, (continuation, sun), x, order, rng);
        throughput *= weight;
        match flight {
            Flight::Escape => None,
            Flight::Ground(point) => {
                let normal = point.normalize();
                let ground = normal * self.profiles.bottom_radius_km();
                Some((
                    (ground, continuation, Vertex::Ground { normal }),
                    throughput,
                ))
            }
            Flight::Collision(point, densities) => Some((
                (point, continuation, Vertex::Medium { densities }),
                throughput,
            )),
        }
    }

    /// The next vertex of a path leaving `x` along `direction`, and the factor of the path
    /// throughput it brings. Plain free flight ([`Self::free_flight`]): a collision at `y` has
    /// density `σ_t(y) T(x, y)` and factor `σ_s/σ_t`, the ground has probability `T(x, x_b)`
    /// and factor 1. From a path's first vertices, with the sun, free flight (probability
    /// `1 − α`) is mixed with a distance proposal (probability `α`, [`Proposals::distance`])
    /// by one-sample multiple importance sampling, whose factors the proposal gives
    /// ([`super::proposals::DistanceProposal::proposed_collision_factor`],
    /// [`super::proposals::DistanceProposal::free_flight_collision_factor`]; the ground,
    /// reached only by free flight, brings `1/(1 − α)`).
    fn next_vertex(
        &self,
        mono: &Monochromatic,
        (direction, sun): (DVec3, DVec3),
        x: DVec3,
        order: usize,
        rng: &mut Rng,
    ) -> (Flight, f64) {
        let proposal = if self.lighting == Lighting::Sun {
            let dirs = (direction, sun);
            self.proposals.distance(self.profiles, mono, dirs, x, order)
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
        let profiles = self.profiles;
        let exact_transmittance =
            |t: f64| (-mono.optical_depth(profiles.density_integrals(x, direction, t))).exp();
        if rng.uniform() < alpha {
            let t = proposal.sample(rng);
            let y = x + direction * t;
            let densities = profiles.densities_at(y);
            let transmittance = exact_transmittance(t);
            let weight =
                proposal.proposed_collision_factor(alpha, mono, (t, densities), transmittance);
            return ends_without_scatterers(Flight::Collision(y, densities), weight);
        }
        let flight = self.free_flight(mono, x, direction, rng);
        let weight = match &flight {
            Flight::Collision(y, densities) => {
                let t = (*y - x).dot(direction);
                let collision = (t, *densities);
                proposal.free_flight_collision_factor(alpha, mono, collision, exact_transmittance)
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
    /// throughput it brings. From a sunlit `x` (or with no sun, or after the first
    /// [`SHADOW_PROPOSAL_ORDERS`] vertices: `shadow_proposals` false), exactly the phase mixture
    /// (factor 1). From `x` in the planet's shadow, with probability `β`
    /// ([`Proposals::sunward_lobe_probability`]) the direction is drawn from the sunward lobe
    /// instead ([`sample_sunward_lobe`]), with the factor [`sunward_lobe_factor`].
    fn continuation_in_medium(
        &self,
        mono: &Monochromatic,
        (direction, sun): (DVec3, DVec3),
        x: DVec3,
        densities: DVec3,
        shadow_proposals: bool,
        rng: &mut Rng,
    ) -> (DVec3, f64) {
        let beta = self.proposals.sunward_lobe_probability;
        if self.lighting != Lighting::Sun
            || !shadow_proposals
            || beta <= 0.0
            || sees_sun_centre(x, sun, self.profiles.bottom_radius_km())
        {
            return (sample_phase_mixture(mono, densities, direction, rng), 1.0);
        }
        let continuation = if rng.uniform() < beta {
            sample_sunward_lobe(sun, rng)
        } else {
            sample_phase_mixture(mono, densities, direction, rng)
        };
        let phase = phase_mixture(mono, densities, direction.dot(continuation));
        (
            continuation,
            sunward_lobe_factor(beta, phase, sun, continuation),
        )
    }

    /// Transmittance from `x` along `w` out of the atmosphere: `exp(−τ)` by adaptive
    /// quadrature, 0 if the ray meets the ground.
    pub(super) fn shadow_transmittance(&self, mono: &Monochromatic, x: DVec3, w: DVec3) -> f64 {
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
        match self.lighting {
            Lighting::Sun => self.sun_next_event(mono, sun, x, direction, vertex, rng),
            Lighting::UniformEnvironment { radiance } => {
                let weight = match vertex {
                    Vertex::Medium { .. } => 1.0,
                    Vertex::Ground { .. } => mono.ground_albedo,
                };
                weight * radiance * self.shadow_transmittance(mono, x, continuation)
            }
        }
    }

    /// Next-event estimate of the sun's light scattered at a vertex towards the camera (the
    /// direction of travel is `direction`): a direction ω_l uniform in the sun's cone (pdf
    /// 1/Ω), `f(ω_l) L_sun Ω T_shadow(x, ω_l)` with `f` the phase mixture (sr⁻¹) in the
    /// medium and `albedo cosθ/π` on the ground.
    fn sun_next_event(
        &self,
        mono: &Monochromatic,
        sun: DVec3,
        x: DVec3,
        direction: DVec3,
        vertex: Vertex,
        rng: &mut Rng,
    ) -> f64 {
        let one_minus_cos = self.sun_one_minus_cos();
        let light = sample_cone(sun, one_minus_cos, rng);
        let solid_angle = 2.0 * PI * one_minus_cos;
        let f = match vertex {
            Vertex::Medium { densities } => phase_mixture(mono, densities, direction.dot(light)),
            Vertex::Ground { normal } => mono.ground_albedo / PI * normal.dot(light).max(0.0),
        };
        if f == 0.0 {
            return 0.0;
        }
        f * self.sun_radiance(mono) * solid_angle * self.shadow_transmittance(mono, x, light)
    }

    /// Radiance of the uniform sun disc, `L_sun = E_sun / (π sin²α)` (W m⁻² sr⁻¹ nm⁻¹): the
    /// irradiance `∫_disc L cosθ dω = L π sin²α` at normal incidence is `E_sun`.
    pub(super) fn sun_radiance(&self, mono: &Monochromatic) -> f64 {
        let sin_alpha = self.sun_angular_radius_rad.sin();
        mono.solar_irradiance / (PI * sin_alpha * sin_alpha)
    }

    /// `1 − cos α = 2 sin²(α/2)` of the sun's angular radius α.
    fn sun_one_minus_cos(&self) -> f64 {
        2.0 * (0.5 * self.sun_angular_radius_rad).sin().powi(2)
    }
}

/// A continuation direction drawn from the phase mixture at densities ρ:
/// Rayleigh with probability `β_R ρ_R / σ_s`, else Cornette–Shanks, about `direction`.
fn sample_phase_mixture(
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
fn phase_mixture(mono: &Monochromatic, densities: DVec3, nu: f64) -> f64 {
    let (s_r, s_m) = mono.scattering(densities);
    (s_r * rayleigh_phase(nu) + s_m * cornette_shanks_phase(mono.mie_phase_g, nu)) / (s_r + s_m)
}

//! The paths of the estimator: the camera segment, the vertices of a path, free flight by
//! delta tracking, continuation by phase or cosine sampling, Russian roulette and the order
//! cap, and next-event estimation at every vertex (see the module documentation of
//! [`super`]). Where a path's next distance or direction is drawn from a proposal instead,
//! [`super::proposals`] decides and weighs.

use super::estimator::{Lighting, Reference, RUSSIAN_ROULETTE_START};
use super::medium::Monochromatic;
use super::proposals::{Proposal, PROPOSAL_INTERVALS, SHADOW_PROPOSAL_ORDERS};
use super::rng::Rng;
use super::sampling::{
    self, sample_cone, sample_cornette_shanks_cosine, sample_cosine_hemisphere,
    sample_rayleigh_cosine,
};
use super::sunlight::SunDepths;
use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase};
use glam::DVec3;
use std::f64::consts::PI;

/// A scattering vertex of a path.
#[derive(Clone, Copy)]
pub(super) enum Vertex {
    /// In the air, with the constituent densities there.
    Medium { densities: DVec3 },
    /// On the ground, with the outward normal.
    Ground { normal: DVec3 },
}

/// How a free flight ends.
pub(super) enum Flight {
    Escape,
    Ground(DVec3),
    Collision(DVec3, DVec3),
}

/// The camera segment, wavelength-independent part: the entry point, the direction, where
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
    pub(super) fn sunlit(&self, i: usize) -> bool {
        self.grid_sunlight.get(i).is_none_or(Option::is_some)
    }
}

/// A collision whose throughput factor is 0 (no scatterers there: pure absorption, or a
/// sunlit sample above the scatterers) ends the path: its vertex would divide by σ_s in the
/// phase mixture.
pub(super) fn ends_without_scatterers(flight: Flight, weight: f64) -> (Flight, f64) {
    match flight {
        Flight::Collision(..) if weight <= 0.0 => (Flight::Escape, 0.0),
        _ => (flight, weight),
    }
}

impl Reference {
    /// The camera ray inside the atmosphere, or `None` if it misses it; with the sun as
    /// lighting, its grid points marked sunlit or not (for the proposal).
    pub(super) fn camera_segment(
        &self,
        camera: DVec3,
        view: DVec3,
        sun: DVec3,
    ) -> Option<CameraSegment> {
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
    /// throughput it brings. Plain free flight ([`Self::free_flight`]): a collision at `y` has
    /// density `σ_t(y) T(x, y)` and factor `σ_s/σ_t`, the ground has probability `T(x, x_b)`
    /// and factor 1. From a path's first vertices, with the sun, free flight is mixed with a
    /// distance proposal ([`Self::distance_proposal`], [`Self::next_vertex_by_proposal`]).
    fn next_vertex(
        &self,
        mono: &Monochromatic,
        (direction, sun): (DVec3, DVec3),
        x: DVec3,
        order: usize,
        rng: &mut Rng,
    ) -> (Flight, f64) {
        if let Some((alpha, proposal)) = self.distance_proposal(mono, (direction, sun), x, order) {
            return self.next_vertex_by_proposal(mono, x, direction, (alpha, &proposal), rng);
        }
        let flight = self.free_flight(mono, x, direction, rng);
        let weight = match &flight {
            Flight::Collision(_, densities) => {
                let (s_r, s_m) = mono.scattering(*densities);
                (s_r + s_m) / mono.extinction(*densities)
            }
            _ => 1.0,
        };
        ends_without_scatterers(flight, weight)
    }

    /// Delta tracking from `x` along `direction`: tentative collisions at exponential steps of
    /// rate σ̄ ([`Monochromatic::majorant`]), each real with probability `σ_t(y)/σ̄`.
    pub(super) fn free_flight(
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

    /// A continuation direction drawn from the phase mixture at densities ρ:
    /// Rayleigh with probability `β_R ρ_R / σ_s`, else Cornette–Shanks, about `direction`.
    pub(super) fn sample_phase_mixture(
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
    pub(super) fn phase_mixture(&self, mono: &Monochromatic, densities: DVec3, nu: f64) -> f64 {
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

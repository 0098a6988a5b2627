//! The estimator: the [`Reference`] type and its options, the estimates it returns, and how
//! samples are drawn, seeded and accumulated (see the module documentation of
//! [`super`]). The paths themselves are in [`super::paths`], the proposals in
//! [`super::proposals`].

use super::medium::{Monochromatic, Profiles};
use super::paths::{Lighting, Paths};
use super::proposals::{CameraSegment, Proposal, Proposals};
use super::rng::{hash_words, Rng};
use super::wavelength;
use crate::atmosphere::{spectra, Atmosphere};
use glam::DVec3;
use rayon::prelude::*;

/// Samples handed to one rayon task.
const SAMPLES_PER_TASK: usize = 32;

/// Range of wavelengths sampled by [`Reference::radiance_xyz`], nm (that of the CIE tables).
pub const XYZ_WAVELENGTH_RANGE_NM: (f64, f64) = (360.0, 830.0);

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
    pub(super) atmosphere: Atmosphere,
    pub(super) profiles: Profiles,
    pub options: ReferenceOptions,
    /// The proposals' probabilities and sunlight table (their defaults; the tests turn some
    /// off).
    pub(super) proposals: Proposals,
}

impl Reference {
    /// A reference renderer of `atmosphere` (validated by the caller, see
    /// [`Atmosphere::validate`]).
    pub fn new(atmosphere: &Atmosphere, options: ReferenceOptions) -> Reference {
        Reference {
            atmosphere: atmosphere.clone(),
            profiles: Profiles::of(atmosphere),
            options,
            proposals: Proposals::default(),
        }
    }

    /// What this renderer's paths need, with the current options.
    fn paths(&self) -> Paths<'_> {
        Paths {
            profiles: &self.profiles,
            proposals: &self.proposals,
            lighting: self.options.lighting,
            max_orders: self.options.max_orders,
            include_ground_surface: self.options.include_ground_surface,
            sun_angular_radius_rad: self.atmosphere.sun_angular_radius_rad,
        }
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
        let paths = self.paths();
        let segment = paths.camera_segment(camera_km, view, sun);
        let mut estimate = Estimate {
            mean: Vec::new(),
            stderr: Vec::new(),
            truncated_throughput: Vec::new(),
        };
        for &lambda in wavelengths_nm {
            let mono = self.monochromatic(lambda);
            let proposal = segment.as_ref().map(|s| self.proposals.camera(s, &mono));
            let key = self.ray_key(camera_km, view, sun, lambda);
            let (mean, stderr, truncated) = self.accumulate(|index| {
                let mut rng = Rng::new(hash_words(&[key, index as u64]));
                let (value, truncated) = match (&segment, &proposal) {
                    (Some(s), Some(p)) => paths.sample_camera_ray(s, p, &mono, sun, &mut rng),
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
        let paths = self.paths();
        let segment = paths.camera_segment(camera_km, view, sun);
        let (lo, hi) = XYZ_WAVELENGTH_RANGE_NM;
        let cmf = spectra::cie_1931();
        let key = self.ray_key(camera_km, view, sun, -1.0);
        let (mean, stderr, truncated) = self.accumulate(|index| {
            let mut rng = Rng::new(hash_words(&[key, index as u64]));
            let lambda = lo + (hi - lo) * rng.uniform();
            let mono = self.monochromatic(lambda);
            let (mut value, truncated) = match &segment {
                Some(s) => {
                    let proposal = self.proposals.camera(s, &mono);
                    paths.sample_camera_ray(s, &proposal, &mono, sun, &mut rng)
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
    /// variance (docs/ARCHITECTURE.md, § Reference path tracer).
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
        let paths = self.paths();
        let segment = paths.camera_segment(camera_km, view, sun);
        let sampler = wavelength::WavelengthSampler::cie();
        let proposals: Vec<Proposal> = match &segment {
            Some(s) => (0..strata)
                .map(|j| {
                    let (centre, _) = sampler.sample((j as f64 + 0.5) / strata as f64);
                    self.proposals.camera(s, &self.monochromatic(centre))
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
                    (Some(s), Some(p)) => paths.sample_camera_ray(s, p, &mono, sun, &mut rng),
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
        self.paths().sun_radiance(mono)
    }

    /// Transmittance from `x` along `w` out of the atmosphere: `exp(−τ)` by adaptive
    /// quadrature, 0 if the ray meets the ground.
    pub fn shadow_transmittance(&self, mono: &Monochromatic, x: DVec3, w: DVec3) -> f64 {
        self.paths().shadow_transmittance(mono, x, w)
    }
}

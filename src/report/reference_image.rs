//! Reference images: the path tracer ([`crate::reference`]) run at the sample pixels of a
//! view's frame ([`PixelSample`]: every pixel, or a stratified sample of a full-size frame),
//! sampled until the luminance of each pixel reaches a relative standard error.
//!
//! Each pixel's XYZ comes from [`Reference::radiance_xyz_stratified`] (wavelengths
//! importance-sampled and stratified, [`WAVELENGTH_STRATA`] paths per group). Sampling goes in
//! rounds: round k adds `batch_samples` paths (seed `seed + k`) to every pixel
//! that is not yet converged, and a pixel is converged once it has at least two rounds and
//! `stderr(Y) ≤ target · Y` (or its estimate is exactly 0 with no spread: a ray that misses
//! the atmosphere), or once it reaches `max_samples` with `stderr(Y) ≤ peak_rel_stderr · Y_peak`
//! (`Y_peak` the brightest compared pixel after the previous round), or at
//! [`BRIGHT_SAMPLES_FACTOR`]` × max_samples` whatever its error. The second rule spends paths
//! where the PSNR's noise floor `10 log₁₀(Y_peak² / mean stderr²)` is made: the bright, noisy
//! pixels (at twilight, the glow over the sun), not the dim ones.
//!
//! With a noise-floor target `F` dB, a pixel must also have the paths its share of that floor
//! asks for (up to [`FLOOR_SAMPLES_FACTOR`]` × max_samples`). The fewest paths `Σ n_i` that
//! give a weighted mean squared error `Σ w_i σ_i²/n_i / Σ w_i = t = Y_peak² 10^(−F/10)`, with
//! `σ_i` pixel i's standard deviation per path, are `n_i = k σ_i √w_i`,
//! `k = Σ √w_i σ_i / (t Σ w_i)` (Lagrange): paths in proportion to each pixel's noise, not
//! to its square as a uniform error target would give. Pixels that would exceed the cap get
//! the cap, and the others share what is left of the error budget ([`floor_allocation`]).
//! `σ_i` and `Y_peak` are re-estimated after every round. Rounds are merged exactly: sample
//! counts, means and sums of squared deviations pool as
//! `M₂ = M₂,a + M₂,b + δ² n_a n_b / (n_a + n_b)` (Chan et al.). The result is deterministic
//! for a given seed and thread count-independent (each round is).

use super::metrics::PixelClass;
use super::sample::PixelSample;
use crate::atmosphere::{spectra::MAX_LUMINOUS_EFFICACY, Atmosphere};
use crate::reference::{Reference, ReferenceOptions};
use crate::render::camera::Camera;
use glam::DVec3;
use rayon::prelude::*;

/// Wavelength strata of each group of paths ([`Reference::radiance_xyz_stratified`]); a
/// round's batch is a whole number (at least 2) of groups.
pub const WAVELENGTH_STRATA: usize = 16;

/// Most paths of a pixel that has reached `max_samples` but not `peak_rel_stderr`, as a
/// multiple of `max_samples`.
pub const BRIGHT_SAMPLES_FACTOR: usize = 8;

/// Most paths the noise-floor rule gives a pixel, as a multiple of `max_samples`: at 8× the
/// twilight glow's pixels could not reach a 51 dB floor.
pub const FLOOR_SAMPLES_FACTOR: usize = 32;

/// How a reference image is converged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceImageOptions {
    /// Relative standard error of the luminance at which a pixel stops.
    pub target_rel_stderr: f64,
    /// Paths added to an unconverged pixel per round.
    pub batch_samples: usize,
    /// Most paths per pixel whose standard error of Y is within `peak_rel_stderr` of the
    /// image's peak Y (else up to [`BRIGHT_SAMPLES_FACTOR`] times more).
    pub max_samples: usize,
    /// Standard error of Y, relative to the image's peak Y, that a pixel at `max_samples`
    /// must reach to stop (0: stop at `max_samples`).
    pub peak_rel_stderr: f64,
    /// Noise-floor PSNR (dB) the image is sampled for: each pixel also needs its share of the
    /// paths that floor asks for (see the module documentation; 0: no such rule).
    pub noise_floor_db: f64,
    /// Cap on the path vertices (see [`ReferenceOptions::max_orders`]).
    pub max_orders: usize,
    pub seed: u64,
}

/// A converged reference image at the pixels of a [`PixelSample`]: absolute CIE XYZ per
/// sample pixel (Y in cd m⁻², the unit of [`crate::spectral::colour`]), the standard error of
/// Y, paths used, the class of each pixel's ray and the frame pixels it stands for, in the
/// sample's order.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceImage {
    /// Mean XYZ, standard error of Y and paths of each sample pixel, in [`Self::sample`]'s
    /// order.
    pub xyz: Vec<DVec3>,
    pub stderr_y: Vec<f64>,
    pub samples: Vec<usize>,
    /// Wall time of the render, s.
    pub seconds: f64,
    /// Largest mean throughput of paths stopped by `max_orders` over the pixels (the bound
    /// on the light they miss, relative to the largest in-scattered radiance).
    pub truncated_throughput: f64,
    /// The sample pixels: the frame's size, each pixel, its class and the frame pixels it
    /// stands for.
    pub sample: PixelSample,
}

/// Running estimate of one pixel: paths, mean XYZ, sum of squared deviations of Y.
#[derive(Clone, Copy, Debug, Default)]
struct Pixel {
    n: usize,
    mean: DVec3,
    m2_y: f64,
    truncated: f64,
    done: bool,
}

impl Pixel {
    /// Pools a batch of `n` paths with mean `mean` and standard error of Y `stderr_y`
    /// (`M₂ = stderr² · n (n − 1)`).
    fn merge(&mut self, n: usize, mean: DVec3, stderr_y: f64, truncated: f64) {
        let nb = n as f64;
        let m2_b = stderr_y * stderr_y * nb * (nb - 1.0);
        let na = self.n as f64;
        let total = na + nb;
        let delta = mean - self.mean;
        self.m2_y += m2_b + delta.y * delta.y * na * nb / total;
        self.mean += delta * (nb / total);
        self.truncated = self.truncated.max(truncated);
        self.n += n;
    }

    /// Standard deviation of Y per path, `stderr · √n`.
    fn deviation_y(&self) -> f64 {
        self.stderr_y() * (self.n as f64).sqrt()
    }

    /// Standard error of the mean of Y.
    fn stderr_y(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        let n = self.n as f64;
        (self.m2_y / (n - 1.0) / n).max(0.0).sqrt()
    }
}

/// Renders the reference image of `camera` (pixel centres, [`Camera::ray`]) with the sun in
/// direction `sun` at every pixel whose ray is compared ([`PixelSample::every_pixel`]).
pub fn render_reference_image(
    atm: &Atmosphere,
    camera: &Camera,
    sun: DVec3,
    options: &ReferenceImageOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> ReferenceImage {
    let sample = PixelSample::every_pixel(atm, camera, sun);
    render_reference_sample(atm, camera, &sample, sun, options, progress)
}

/// Renders the reference of the frame of `camera` at the pixels of `sample` (pixel centres,
/// [`Camera::ray`]) with the sun in direction `sun`: sky and ground through the air, no sun
/// disc. `progress(done, total)` is called after each pixel batch with path counts so far
/// against the most there can be.
pub fn render_reference_sample(
    atm: &Atmosphere,
    camera: &Camera,
    sample: &PixelSample,
    sun: DVec3,
    options: &ReferenceImageOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> ReferenceImage {
    let start = std::time::Instant::now();
    let rays: Vec<DVec3> = sample
        .pixels
        .iter()
        .map(|&(x, y)| camera.ray(x, y))
        .collect();
    let classes = sample.classes.clone();
    let mut pixels: Vec<Pixel> = classes
        .iter()
        .map(|c| Pixel {
            done: !c.compared(),
            ..Pixel::default()
        })
        .collect();
    let batch = options.batch_samples.div_ceil(WAVELENGTH_STRATA).max(2) * WAVELENGTH_STRATA;
    let most_samples = options
        .max_samples
        .saturating_mul(if options.noise_floor_db > 0.0 {
            FLOOR_SAMPLES_FACTOR
        } else if options.peak_rel_stderr > 0.0 {
            BRIGHT_SAMPLES_FACTOR
        } else {
            1
        });
    let rounds = most_samples.div_ceil(batch).max(2);
    let total = (pixels.iter().filter(|p| !p.done).count() * rounds * batch) as u64;
    let done_paths = std::sync::atomic::AtomicU64::new(0);
    // The brightest compared pixel after the previous round (none before the first).
    let mut peak_y = f64::INFINITY;
    // Each pixel's paths for the noise floor, after the previous round (0: no floor rule).
    let mut floor_paths: Vec<usize> = vec![0; pixels.len()];
    for round in 0..rounds {
        let reference = Reference::new(
            atm,
            ReferenceOptions {
                samples: batch / WAVELENGTH_STRATA,
                max_orders: options.max_orders,
                seed: options.seed.wrapping_add(round as u64),
                include_ground_surface: true,
                include_sun_disc: false,
                ..ReferenceOptions::default()
            },
        );
        pixels
            .par_iter_mut()
            .zip(rays.par_iter())
            .zip(floor_paths.par_iter())
            .filter(|((p, _), _)| !p.done)
            .for_each(|((pixel, ray), &floor_n)| {
                let e = reference.radiance_xyz_stratified(
                    camera.position,
                    *ray,
                    sun,
                    WAVELENGTH_STRATA,
                );
                let mean = DVec3::from_array(e.mean) * MAX_LUMINOUS_EFFICACY;
                let stderr_y = e.stderr[1] * MAX_LUMINOUS_EFFICACY;
                pixel.merge(batch, mean, stderr_y, e.truncated_throughput);
                let stderr = pixel.stderr_y();
                let zero = pixel.mean == DVec3::ZERO && stderr == 0.0;
                let converged = round >= 1
                    && (zero || stderr <= options.target_rel_stderr * pixel.mean.y.abs());
                let capped = pixel.n >= options.max_samples
                    && (options.peak_rel_stderr <= 0.0
                        || stderr <= options.peak_rel_stderr * peak_y);
                let floor_met = pixel.n >= floor_n;
                if ((converged || capped) && floor_met) || pixel.n >= most_samples {
                    pixel.done = true;
                    let skipped = (rounds - 1 - round) * batch;
                    done_paths.fetch_add(skipped as u64, std::sync::atomic::Ordering::Relaxed);
                }
                let so_far =
                    done_paths.fetch_add(batch as u64, std::sync::atomic::Ordering::Relaxed);
                progress(so_far + batch as u64, total);
            });
        if pixels.iter().all(|p| p.done) {
            break;
        }
        peak_y = pixels
            .iter()
            .zip(&classes)
            .filter(|(_, c)| c.compared())
            .map(|(p, _)| p.mean.y)
            .fold(0.0, f64::max);
        if options.noise_floor_db > 0.0 {
            floor_paths = paths_for_noise_floor(
                &pixels,
                sample,
                peak_y,
                options.noise_floor_db,
                most_samples,
            );
        }
    }
    progress(total, total);
    ReferenceImage {
        sample: sample.clone(),
        xyz: pixels.iter().map(|p| p.mean).collect(),
        stderr_y: pixels.iter().map(Pixel::stderr_y).collect(),
        samples: pixels.iter().map(|p| p.n).collect(),
        truncated_throughput: pixels.iter().map(|p| p.truncated).fold(0.0, f64::max),
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// The paths each pixel needs for a weighted noise floor of `floor_db` against the peak
/// `peak_y`, over the compared pixels (0 for the others): [`floor_allocation`] with
/// `t = Y_peak² 10^(−F/10)`, each at most `most`.
fn paths_for_noise_floor(
    pixels: &[Pixel],
    sample: &PixelSample,
    peak_y: f64,
    floor_db: f64,
    most: usize,
) -> Vec<usize> {
    let compared: Vec<bool> = sample.classes.iter().map(|c| c.compared()).collect();
    let weights: Vec<f64> = (0..pixels.len())
        .map(|i| if compared[i] { sample.weights[i] } else { 0.0 })
        .collect();
    let deviations: Vec<f64> = pixels.iter().map(Pixel::deviation_y).collect();
    let target_mse = peak_y * peak_y * 10f64.powf(-floor_db / 10.0);
    floor_allocation(&weights, &deviations, target_mse, most as f64)
        .iter()
        .zip(&compared)
        .map(|(&n, &c)| if c { (n.ceil() as usize).min(most) } else { 0 })
        .collect()
}

/// The fewest paths `n_i ≤ most` with `Σ w_i σ_i²/n_i ≤ t Σ w_i` (weights `w_i`, deviations
/// per path `σ_i`): `n_i = min(most, k σ_i √w_i)`, where the pixels at `most` (set C) keep
/// their share `E_C = Σ_C w_i σ_i²/most` and the others split the rest,
/// `k = Σ_{∉C} √w_i σ_i / (t Σ w_i − E_C)`; C grows until it is stable. When the capped
/// pixels alone exceed the budget (the floor cannot be met), the others get the split of the
/// whole budget as if nothing were capped, rather than the cap.
fn floor_allocation(weights: &[f64], deviations: &[f64], target_mse: f64, most: f64) -> Vec<f64> {
    let budget = target_mse * weights.iter().sum::<f64>();
    let shares: Vec<f64> = weights
        .iter()
        .zip(deviations)
        .map(|(w, sigma)| w.sqrt() * sigma)
        .collect();
    let total_noise: f64 = shares.iter().sum();
    if budget.is_nan() || budget <= 0.0 || !total_noise.is_finite() {
        return vec![0.0; weights.len()];
    }
    let mut capped = vec![false; weights.len()];
    let k = loop {
        let capped_error: f64 = (0..weights.len())
            .filter(|&i| capped[i])
            .map(|i| weights[i] * deviations[i] * deviations[i] / most)
            .sum();
        let left = budget - capped_error;
        if left <= 0.0 {
            break total_noise / budget;
        }
        let free_noise: f64 = (0..weights.len())
            .filter(|&i| !capped[i])
            .map(|i| shares[i])
            .sum();
        let k = free_noise / left;
        let mut grew = false;
        for (is_capped, share) in capped.iter_mut().zip(&shares) {
            if !*is_capped && k * share >= most {
                *is_capped = true;
                grew = true;
            }
        }
        if !grew {
            break k;
        }
    };
    shares
        .iter()
        .zip(&capped)
        .map(|(share, &c)| if c { most } else { (k * share).min(most) })
        .collect()
}

impl ReferenceImage {
    /// Relative standard errors `stderr(Y)/Y` of the sky pixels with
    /// `Y > max(0, SKY_MIN_OF_PEAK · Y_peak)` (those the relative errors are taken over, see
    /// [`super::metrics`]).
    pub fn sky_relative_stderr(&self) -> Vec<f64> {
        let floor = super::metrics::SKY_MIN_OF_PEAK
            * super::metrics::compared_peak_y(&self.xyz, &self.sample.classes);
        self.xyz
            .iter()
            .zip(&self.stderr_y)
            .zip(&self.sample.classes)
            .filter(|((xyz, _), c)| **c == PixelClass::Sky && xyz.y > 0.0 && xyz.y > floor)
            .map(|((xyz, s), _)| s / xyz.y)
            .collect()
    }

    /// The best PSNR any image can reach against this reference, from its own noise alone:
    /// `10 log₁₀(Y_peak² / mean stderr(Y)²)` over the compared pixels, the mean weighted as
    /// the PSNR's is.
    pub fn noise_floor_psnr_db(&self) -> f64 {
        let compared: Vec<usize> = (0..self.sample.classes.len())
            .filter(|&i| self.sample.classes[i].compared())
            .collect();
        if compared.is_empty() {
            return f64::INFINITY;
        }
        let peak = super::metrics::compared_peak_y(&self.xyz, &self.sample.classes);
        let weight: f64 = compared.iter().map(|&i| self.sample.weights[i]).sum();
        let mse = compared
            .iter()
            .map(|&i| self.sample.weights[i] * self.stderr_y[i] * self.stderr_y[i])
            .sum::<f64>()
            / weight;
        if mse == 0.0 {
            f64::INFINITY
        } else {
            10.0 * (peak * peak / mse).log10()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pooled_rounds_equal_one_pass() {
        // Y samples 1, 2, 3, 4 as two batches of two: mean 2.5, sample variance 5/3.
        let mut p = Pixel::default();
        let batch_stderr = |a: f64, b: f64| {
            let m = 0.5 * (a + b);
            (((a - m).powi(2) + (b - m).powi(2)) / 1.0 / 2.0).sqrt()
        };
        p.merge(2, DVec3::splat(1.5), batch_stderr(1.0, 2.0), 0.0);
        p.merge(2, DVec3::splat(3.5), batch_stderr(3.0, 4.0), 0.0);
        assert_eq!(p.n, 4);
        assert!((p.mean.y - 2.5).abs() < 1e-12);
        let want = (5.0f64 / 3.0 / 4.0).sqrt();
        assert!((p.stderr_y() - want).abs() < 1e-12, "{}", p.stderr_y());
    }

    /// Earth and the named view `name` at 8×4 pixels, with its sun direction.
    fn small_earth_view(name: &str) -> (Atmosphere, Camera, DVec3) {
        use crate::render::camera::{named_view, sun_direction};
        let atm = Atmosphere::preset("earth").unwrap();
        let view = named_view(name).unwrap();
        let camera = Camera::new(&view, atm.bottom_radius_km, 8, 4);
        (atm, camera, sun_direction(&view))
    }

    /// The noise-floor rule: asked for 6 dB over what 64 paths per pixel give, the image gets
    /// within 1 dB of it, and its paths follow each pixel's noise (not the same everywhere).
    #[test]
    fn the_noise_floor_rule_reaches_its_floor() {
        let (atm, camera, sun) = small_earth_view("ground-sunset");
        let options = |noise_floor_db| ReferenceImageOptions {
            target_rel_stderr: 0.5,
            batch_samples: 32,
            max_samples: 64,
            peak_rel_stderr: 0.0,
            noise_floor_db,
            max_orders: 64,
            seed: 5,
        };
        let plain = render_reference_image(&atm, &camera, sun, &options(0.0), &|_, _| {});
        assert!(
            plain.samples.iter().all(|&n| n == 64),
            "{:?}",
            plain.samples
        );
        let target = plain.noise_floor_psnr_db() + 6.0;
        let floored = render_reference_image(&atm, &camera, sun, &options(target), &|_, _| {});
        let reached = floored.noise_floor_psnr_db();
        assert!(
            reached >= target - 1.0,
            "asked for {target:.1} dB, reached {reached:.1} (64 paths: {:.1})",
            plain.noise_floor_psnr_db()
        );
        let most = floored.samples.iter().max().unwrap();
        let least = floored.samples.iter().min().unwrap();
        assert!(
            *most <= 64 * FLOOR_SAMPLES_FACTOR && most > least,
            "{:?}",
            floored.samples
        );
    }

    /// The floor's allocation meets its error budget with the fewest paths when some pixels
    /// reach the cap: the capped ones sit at the cap, the others share the rest in proportion
    /// to `σ √w`, and the budget is met exactly; unreachable budgets fall back to the uncapped
    /// split.
    #[test]
    fn floor_allocation_shares_the_budget_left_by_capped_pixels() {
        let weights = [1.0, 1.0, 2.0, 4.0];
        let deviations = [3.0, 1.0, 0.5, 0.0];
        let mse = |n: &[f64]| -> f64 {
            (0..4)
                .filter(|&i| deviations[i] > 0.0)
                .map(|i| weights[i] * deviations[i] * deviations[i] / n[i])
                .sum::<f64>()
                / weights.iter().sum::<f64>()
        };
        // Uncapped: n_i = k σ_i √w_i meets the target exactly.
        let free = floor_allocation(&weights, &deviations, 0.01, 1e9);
        assert!((mse(&free) - 0.01).abs() < 1e-12, "{free:?}");
        assert!((free[0] / free[1] - 3.0).abs() < 1e-9 && free[3] == 0.0);
        // The noisy pixel's share (k σ₀ ≈ 177) is capped at 150: the others take more.
        let capped = floor_allocation(&weights, &deviations, 0.01, 150.0);
        assert_eq!(capped[0], 150.0);
        assert!(
            capped[1] > free[1] && capped[2] > free[2],
            "{capped:?} vs {free:?}"
        );
        assert!((mse(&capped) - 0.01).abs() < 1e-12, "{capped:?}");
        assert!((capped[1] / capped[2] - 1.0 / (0.5 * 2f64.sqrt())).abs() < 1e-9);
        // The capped pixel alone exceeds 0.001 (9/150/8 = 0.0075): no more than uncapped.
        let hopeless = floor_allocation(&weights, &deviations, 0.001, 150.0);
        let uncapped = floor_allocation(&weights, &deviations, 0.001, 1e12);
        assert_eq!(hopeless[0], 150.0);
        assert!(
            (hopeless[1] - uncapped[1].min(150.0)).abs() < 1e-9,
            "{hopeless:?}"
        );
        // No budget, or a NaN deviation: nothing asked for.
        assert!(floor_allocation(&weights, &deviations, 0.0, 1000.0)
            .iter()
            .all(|&n| n == 0.0));
        assert!(
            floor_allocation(&weights, &[f64::NAN, 1.0, 1.0, 1.0], 0.01, 1e3)
                .iter()
                .all(|&n| n == 0.0)
        );
    }

    /// The bright-pixel rule: with `peak_rel_stderr` a pixel at `max_samples` whose error is
    /// large against the peak goes on (up to `BRIGHT_SAMPLES_FACTOR` × `max_samples`) and its
    /// error drops; without it every pixel stops at `max_samples`.
    #[test]
    fn bright_noisy_pixels_get_more_paths() {
        let (atm, camera, sun) = small_earth_view("twilight");
        let options = |peak_rel_stderr| ReferenceImageOptions {
            target_rel_stderr: 1e-4,
            batch_samples: 32,
            max_samples: 64,
            peak_rel_stderr,
            noise_floor_db: 0.0,
            max_orders: 64,
            seed: 3,
        };
        let capped = render_reference_image(&atm, &camera, sun, &options(0.0), &|_, _| {});
        let longer = render_reference_image(&atm, &camera, sun, &options(1e-3), &|_, _| {});
        assert!(
            capped.samples.iter().all(|&n| n <= 64),
            "{:?}",
            capped.samples
        );
        assert!(longer
            .samples
            .iter()
            .all(|&n| n <= 64 * BRIGHT_SAMPLES_FACTOR));
        assert!(
            longer.samples.iter().any(|&n| n > 64),
            "{:?}",
            longer.samples
        );
        assert!(
            longer.noise_floor_psnr_db() > capped.noise_floor_psnr_db() + 3.0,
            "noise floor {} dB with the rule, {} without",
            longer.noise_floor_psnr_db(),
            capped.noise_floor_psnr_db()
        );
    }
}

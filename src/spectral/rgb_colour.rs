//! The RGB mode's colour matrix: a 3×3 matrix `K`, fitted per atmosphere, that turns the
//! three radiance samples of the RGB mode `L = (L_680, L_550, L_440)` into the band radiances
//! the viewer's per-channel reading would need to show the spectral colour.
//!
//! The viewer shows an RGB-mode pixel as `sRGB_c = D_c · L_c` with `D_c = sun_c / E_c` (the
//! white balance to the sun: the fraction of sunlight the sky sends at each sample times the
//! sun's true linear sRGB; `crate::report::rgb_mode_display_factors`). Three point samples
//! of a spectrum that falls as λ⁻⁴ are a poor estimate of its sRGB colour (sRGB red's
//! spectral support peaks near 600 nm, not 680; docs/ARCHITECTURE.md, § Spectral modes and
//! colour). The colour matrix corrects it linearly:
//!
//! ```text
//! sRGB = D ⊙ (K · L)
//! ```
//!
//! `K` is the weighted least-squares fit, over the single-scattering spectra of
//! [`FIT_RAYS`] rays of the atmosphere (altitudes from the ground to the top, every view
//! direction, the sun from 90° to −10° elevation) and [`FIT_SUN_PATHS`] spectra of sunlight
//! through the air (the colour of the lit ground and of the sun disc), of
//!
//! ```text
//! min_K Σ_i w_i |K · L_i − D⁻¹ · sRGB_i|²,   w_i = 1 / Y_i²,   subject to K · E = E
//! ```
//!
//! where `L_i` is the spectrum's radiance at 680, 550, 440 nm, `sRGB_i` its colour from the
//! 15 bands of the precomputed-luminance mode (`Σ_k A_k L_k`, [`triplet_to_srgb_matrices`]),
//! `Y_i` its luminance (so every sample counts by its relative error) and `E` the solar
//! irradiance at the three samples: the constraint keeps sunlight itself (and any grey
//! reflector it lights) exactly white. With Lagrange multipliers, row by row:
//! `K = K₀ + (E − K₀E)(A⁻¹E)ᵀ / (Eᵀ A⁻¹ E)`, `K₀ = B A⁻¹`, `A = Σ w L Lᵀ`, `B = Σ w (D⁻¹sRGB) Lᵀ`.
//!
//! The fit takes single scattering only (multiple scattering and the ground have spectra of
//! the same family). It is cheap and deterministic, so it is redone on every load rather
//! than stored with the tables.
//!
//! Frames use [`ColourMatrices`]: besides that global fit, one fit per node of sun elevation
//! (−10° to 90°, [`SUN_NODES_DEG`]) over the rays lit from between its neighbours, so that a
//! frame seen from near the ground under one sun takes the matrix of that sun (interpolated
//! between nodes), moving to the global one as the camera rises to the top
//! ([`ColourMatrices::for_camera`]).

use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase, Atmosphere, BandAtmosphere};
use crate::integrate::{densities, optical_depth_from_density_integrals, radius_along_ray};
use crate::mapping::{
    distance_to_nearest_atmosphere_boundary, nu_range, ray_intersects_ground, Shell,
};
use glam::{DMat3, DVec3};

use super::bands::{SpectralBands, SpectralMode, DEFAULT_LUMINANCE_BANDS};
use super::tables::{triplet_atmospheres, triplet_to_srgb_matrices};

/// View rays whose single-scattering spectra the fit uses.
pub const FIT_RAYS: usize = 768;

/// Sun paths (sunlight through the air to a point) whose spectra the fit uses.
pub const FIT_SUN_PATHS: usize = 96;

/// Intervals of the trapezoid rule along a view ray and along the path to the sun.
const RAY_INTERVALS: usize = 48;
const SUN_INTERVALS: usize = 32;

/// Lowest sun elevation of the fitted rays: sin(−10°) (below it the sky is night).
const LOWEST_SUN_MU_S: f64 = -0.173_648_177_666_930_35;

/// Samples dimmer than this fraction of the brightest are left out of the fit (their
/// relative weight would only fit rounding).
const DIMMEST_RELATIVE_LUMINANCE: f64 = 1e-7;

/// Rec. 709 luminance of linear sRGB.
fn luminance(v: DVec3) -> f64 {
    0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z
}

/// `a bᵀ`.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// The fitted matrix and what the fit saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RgbColourFit {
    /// `K`, applied to the RGB mode's radiance `(L_680, L_550, L_440)` (module doc).
    pub matrix: DMat3,
    /// Spectra that entered the fit.
    pub samples: usize,
    /// Mean relative luminance error of the fitted spectra read with the diagonal alone
    /// (K = I) and with K.
    pub mean_rel_err_uncorrected: f64,
    pub mean_rel_err_corrected: f64,
}

/// A spectrum sampled at the RGB mode's three wavelengths and at the bands' triplets.
struct SpectralSample {
    rgb: DVec3,
    bands: Vec<DVec3>,
}

/// The atmospheres a fit integrates: RGB (680, 550, 440 nm) and the triplets of the 15
/// bands, with the matrices `A_k` and the diagonal `D`.
struct FitSpectra {
    rgb: BandAtmosphere,
    triplets: Vec<BandAtmosphere>,
    to_srgb: Vec<DMat3>,
    /// `D_c = sun_c / E_c`.
    display: DVec3,
}

impl FitSpectra {
    fn new(atmosphere: &Atmosphere) -> FitSpectra {
        let bands: SpectralBands = SpectralMode::Luminance(DEFAULT_LUMINANCE_BANDS).bands();
        let rgb = atmosphere.rgb();
        let triplets = triplet_atmospheres(atmosphere, &bands);
        let to_srgb = triplet_to_srgb_matrices(&bands);
        let sun: DVec3 = triplets
            .iter()
            .zip(&to_srgb)
            .map(|(t, a)| *a * t.solar_irradiance)
            .sum();
        let display = sun / rgb.solar_irradiance;
        FitSpectra {
            rgb,
            triplets,
            to_srgb,
            display,
        }
    }

    /// `D⁻¹ · Σ_k A_k L_k`: the sample's colour in the units of the RGB mode's radiance.
    fn target(&self, s: &SpectralSample) -> DVec3 {
        let srgb: DVec3 = self
            .to_srgb
            .iter()
            .zip(&s.bands)
            .map(|(a, l)| *a * *l)
            .sum();
        srgb / self.display
    }

    /// `f(atm)` for the RGB atmosphere and every triplet.
    fn sample(&self, f: impl Fn(&BandAtmosphere) -> DVec3) -> SpectralSample {
        SpectralSample {
            rgb: f(&self.rgb),
            bands: self.triplets.iter().map(f).collect(),
        }
    }
}

/// Density integrals `(∫ρ_R, ∫ρ_M, ∫ρ_O)` (km) from radius `r` towards the sun (`mu_s`) to
/// the top, by the trapezoid rule over [`SUN_INTERVALS`]; `None` if the sun is below the
/// planet's horizon there.
fn sun_path_integrals(atm: &BandAtmosphere, shell: &Shell, r: f64, mu_s: f64) -> Option<DVec3> {
    if ray_intersects_ground(shell, r, mu_s) {
        return None;
    }
    Some(crate::integrate::density_integrals_to_top_trapezoid(
        atm,
        shell,
        r,
        mu_s,
        SUN_INTERVALS,
    ))
}

/// The wavelength-independent part of single scattering along a view ray: at each of the
/// [`RAY_INTERVALS`] + 1 trapezoid nodes `y_j`, its weight `w_j·dx`, the densities `ρ(y_j)`
/// and the density integrals from the camera to `y_j` plus from `y_j` to the sun (nodes
/// where the sun is hidden are left out).
struct RayNodes {
    nodes: Vec<(f64, DVec3, DVec3)>,
}

impl RayNodes {
    fn new(atm: &BandAtmosphere, shell: &Shell, r: f64, mu: f64, mu_s: f64, nu: f64) -> RayNodes {
        let ground = ray_intersects_ground(shell, r, mu);
        let d = distance_to_nearest_atmosphere_boundary(shell, r, mu, ground);
        let dx = d / RAY_INTERVALS as f64;
        let density_at = |j: usize| {
            let r_j = radius_along_ray(r, mu, j as f64 * dx).max(shell.bottom_radius_km);
            (r_j, densities(atm, r_j - shell.bottom_radius_km))
        };
        let mut to_camera = DVec3::ZERO;
        let mut previous = density_at(0).1;
        let mut nodes = Vec::with_capacity(RAY_INTERVALS + 1);
        for j in 0..=RAY_INTERVALS {
            let (r_j, rho) = density_at(j);
            if j > 0 {
                to_camera += (previous + rho) * (0.5 * dx);
                previous = rho;
            }
            let t = j as f64 * dx;
            let mu_s_j = ((r * mu_s + t * nu) / r_j).clamp(-1.0, 1.0);
            if let Some(to_sun) = sun_path_integrals(atm, shell, r_j, mu_s_j) {
                let weight = if j == 0 || j == RAY_INTERVALS {
                    0.5
                } else {
                    1.0
                } * dx;
                nodes.push((weight, rho, to_camera + to_sun));
            }
        }
        RayNodes { nodes }
    }

    /// Single-scattering radiance at the bands of `atm`:
    /// `L = E · Σ_j w_j (β_R ρ_R P_R(ν) + β_M ρ_M P_M(ν)) · exp(−τ_j)`.
    fn radiance(&self, atm: &BandAtmosphere, nu: f64) -> DVec3 {
        let (p_r, p_m) = (
            rayleigh_phase(nu),
            cornette_shanks_phase(atm.mie_phase_g, nu),
        );
        let mut sum = DVec3::ZERO;
        for (weight, rho, integrals) in &self.nodes {
            let tau = optical_depth_from_density_integrals(atm, *integrals);
            let t = DVec3::new((-tau.x).exp(), (-tau.y).exp(), (-tau.z).exp());
            let scattering = atm.rayleigh_scattering_per_km * (rho.x * p_r)
                + atm.mie_scattering_per_km * (rho.y * p_m);
            sum += scattering * t * *weight;
        }
        sum * atm.solar_irradiance
    }
}

/// A deterministic xorshift64 stream of uniform numbers in [0, 1).
struct Uniform(u64);

impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The spectra of a fit (module doc), from the stream seeded with `seed`: `rays` view rays
/// with the sun's zenith cosine uniform in `sun_mu_s` (and the [`FIT_SUN_PATHS`] sun paths).
fn fit_samples(
    spectra: &FitSpectra,
    seed: u64,
    sun_mu_s: (f64, f64),
    rays: usize,
) -> Vec<SpectralSample> {
    let shell = Shell::of(&spectra.rgb);
    let thickness = shell.top_radius_km - shell.bottom_radius_km;
    let mut u = Uniform(seed | 1);
    let mut samples = Vec::with_capacity(rays + FIT_SUN_PATHS);
    for _ in 0..rays {
        // Altitudes ∝ u² (denser near the ground, where the views are).
        let h = thickness * u.next() * u.next();
        let r = shell.bottom_radius_km + h;
        let mu = 2.0 * u.next() - 1.0;
        let mu_s = sun_mu_s.0 + (sun_mu_s.1 - sun_mu_s.0) * u.next();
        let (lo, hi) = nu_range(mu, mu_s);
        let nu = lo + (hi - lo) * u.next();
        let nodes = RayNodes::new(&spectra.rgb, &shell, r, mu, mu_s, nu);
        samples.push(spectra.sample(|atm| nodes.radiance(atm, nu)));
    }
    for _ in 0..FIT_SUN_PATHS {
        let r = shell.bottom_radius_km + thickness * u.next() * u.next();
        let mu_s = u.next();
        if let Some(integrals) = sun_path_integrals(&spectra.rgb, &shell, r, mu_s) {
            samples.push(spectra.sample(|atm| {
                let tau = optical_depth_from_density_integrals(atm, integrals);
                atm.solar_irradiance * DVec3::new((-tau.x).exp(), (-tau.y).exp(), (-tau.z).exp())
            }));
        }
    }
    samples
}

/// Mean relative luminance error `|Y(D ⊙ K L) − Y(sRGB)| / Y(sRGB)` of `samples` read with `k`.
fn mean_rel_err(spectra: &FitSpectra, samples: &[(DVec3, DVec3)], k: DMat3) -> f64 {
    let sum: f64 = samples
        .iter()
        .map(|(l, target)| {
            let y = luminance(*target * spectra.display);
            (luminance((k * *l) * spectra.display) - y).abs() / y
        })
        .sum();
    sum / samples.len().max(1) as f64
}

/// Fits the RGB mode's colour matrix of `atmosphere` (module doc) over every sun elevation
/// from −10° to 90°. An atmosphere whose sky holds too little light to fit (no scattering
/// constituent, or a singular system) gets the identity: the diagonal reading alone.
pub fn fit_rgb_colour(atmosphere: &Atmosphere) -> RgbColourFit {
    fit_spectra(
        &FitSpectra::new(atmosphere),
        FIT_SEED,
        (LOWEST_SUN_MU_S, 1.0),
        FIT_RAYS,
    )
}

const FIT_SEED: u64 = 0x5eed_c0105;

/// Sun elevations (degrees) of the nodes of [`ColourMatrices`]: dense where the sky's
/// spectrum changes fast (the sun near and below the horizon).
pub const SUN_NODES_DEG: [f64; 14] = [
    -10.0, -8.0, -6.0, -4.0, -2.0, 0.0, 2.0, 4.0, 7.0, 10.0, 15.0, 25.0, 45.0, 90.0,
];

/// View rays of each node's fit in [`fit_rgb_colours`].
pub const NODE_FIT_RAYS: usize = 256;

/// The RGB mode's colour matrices of one atmosphere: the fit over every sun elevation
/// ([`fit_rgb_colour`]) and, at each of [`SUN_NODES_DEG`], a fit over the rays whose sun
/// elevation lies between the neighbouring nodes. The spectrum of skylight changes with the
/// sun's elevation (the long, ozone-filtered paths of twilight), so one matrix for all of
/// them is a compromise, worst at twilight
/// (`the_matrix_of_the_sun_elevation_fits_twilight_better`).
#[derive(Clone, Debug, PartialEq)]
pub struct ColourMatrices {
    /// The fit over every sun elevation.
    pub global: DMat3,
    /// `(sun elevation in degrees, K)` per node, in increasing elevation.
    pub nodes: Vec<(f64, DMat3)>,
}

impl ColourMatrices {
    /// One matrix for every sun elevation.
    pub fn constant(k: DMat3) -> ColourMatrices {
        ColourMatrices {
            global: k,
            nodes: Vec::new(),
        }
    }

    /// K for a sun at zenith cosine `mu_s` (above the ground where the light is seen): the
    /// nodes' matrices interpolated linearly in elevation, clamped to the end nodes; the
    /// global one without nodes or for a NaN `mu_s`.
    pub fn at_sun(&self, mu_s: f64) -> DMat3 {
        if self.nodes.is_empty() || mu_s.is_nan() {
            return self.global;
        }
        let elevation = mu_s.clamp(-1.0, 1.0).asin().to_degrees();
        let (first, last) = (self.nodes[0], self.nodes[self.nodes.len() - 1]);
        if elevation <= first.0 {
            return first.1;
        }
        if elevation >= last.0 {
            return last.1;
        }
        let i = self
            .nodes
            .windows(2)
            .position(|w| elevation <= w[1].0)
            .unwrap_or(self.nodes.len() - 2);
        let ((e0, k0), (e1, k1)) = (self.nodes[i], self.nodes[i + 1]);
        let f = (elevation - e0) / (e1 - e0);
        k0 * (1.0 - f) + k1 * f
    }

    /// K for a frame seen from `altitude_km` above the ground with the sun at zenith cosine
    /// `mu_s` there, in an atmosphere `thickness_km` deep: near the ground the sky a camera
    /// sees is lit under one sun elevation, so [`Self::at_sun`]; higher up its view takes in
    /// air under more sun elevations, so the matrix moves linearly in altitude to the global
    /// one, which it reaches at the top and keeps above it (no jump in colour when the
    /// camera crosses the top).
    pub fn for_camera(&self, altitude_km: f64, thickness_km: f64, mu_s: f64) -> DMat3 {
        let t = if thickness_km > 0.0 {
            (altitude_km / thickness_km).clamp(0.0, 1.0)
        } else {
            1.0
        };
        if t.is_nan() || t >= 1.0 {
            return self.global;
        }
        self.at_sun(mu_s) * (1.0 - t) + self.global * t
    }
}

/// The colour matrices of `atmosphere` ([`ColourMatrices`]): [`fit_rgb_colour`] and one fit
/// of [`NODE_FIT_RAYS`] rays per node of [`SUN_NODES_DEG`], in parallel; a node whose fit
/// fails (the identity) takes the global matrix.
pub fn fit_rgb_colours(atmosphere: &Atmosphere) -> ColourMatrices {
    use rayon::prelude::*;
    let spectra = FitSpectra::new(atmosphere);
    let global = fit_spectra(&spectra, FIT_SEED, (LOWEST_SUN_MU_S, 1.0), FIT_RAYS).matrix;
    let nodes = (0..SUN_NODES_DEG.len())
        .into_par_iter()
        .map(|i| {
            let lo = SUN_NODES_DEG[i.saturating_sub(1)];
            let hi = SUN_NODES_DEG[(i + 1).min(SUN_NODES_DEG.len() - 1)];
            let mu_s = |deg: f64| deg.to_radians().sin();
            let fit = fit_spectra(
                &spectra,
                FIT_SEED ^ (i as u64 + 1),
                (mu_s(lo), mu_s(hi)),
                NODE_FIT_RAYS,
            );
            let k = if fit.matrix == DMat3::IDENTITY {
                global
            } else {
                fit.matrix
            };
            (SUN_NODES_DEG[i], k)
        })
        .collect();
    ColourMatrices { global, nodes }
}

/// The fit of `rays` view rays with the sun's zenith cosine in `sun_mu_s` (and the sun
/// paths), drawn from the stream seeded with `seed`, to the spectra of `spectra`.
fn fit_spectra(spectra: &FitSpectra, seed: u64, sun_mu_s: (f64, f64), rays: usize) -> RgbColourFit {
    let pairs: Vec<(DVec3, DVec3)> = fit_samples(spectra, seed, sun_mu_s, rays)
        .iter()
        .map(|s| (s.rgb, spectra.target(s)))
        .filter(|(l, t)| l.is_finite() && t.is_finite())
        .collect();
    let brightest = pairs
        .iter()
        .map(|(_, t)| luminance(*t * spectra.display))
        .fold(0.0, f64::max);
    let pairs: Vec<(DVec3, DVec3)> = pairs
        .into_iter()
        .filter(|(l, t)| {
            let y = luminance(*t * spectra.display);
            brightest > 0.0 && y > DIMMEST_RELATIVE_LUMINANCE * brightest && l.min_element() > 0.0
        })
        .collect();
    let identity = RgbColourFit {
        matrix: DMat3::IDENTITY,
        samples: pairs.len(),
        mean_rel_err_uncorrected: mean_rel_err(spectra, &pairs, DMat3::IDENTITY),
        mean_rel_err_corrected: mean_rel_err(spectra, &pairs, DMat3::IDENTITY),
    };
    let e = spectra.rgb.solar_irradiance;
    // Normal equations, scaled by the sun so that A is of order 1 whatever the units.
    let (mut a, mut b) = (DMat3::ZERO, DMat3::ZERO);
    for (l, target) in &pairs {
        let y = luminance(*target * spectra.display);
        let w = 1.0 / (y * y);
        let (l, target) = (*l / e, *target / e);
        a += outer(l, l) * w;
        b += outer(target, l) * w;
    }
    if pairs.len() < 3 * rays / 8
        || a.determinant().abs()
            < 1e-12
                * a.to_cols_array()
                    .iter()
                    .map(|x| x.abs())
                    .fold(0.0, f64::max)
                    .powi(3)
    {
        return identity;
    }
    // In the scaled units the constraint is K' · 1 = 1 (K = diag(E) K' diag(E)⁻¹).
    let a_inv = a.inverse();
    let k0 = b * a_inv;
    let ones = DVec3::ONE;
    let a_inv_ones = a_inv * ones;
    let k_scaled = k0 + outer(ones - k0 * ones, a_inv_ones) / ones.dot(a_inv_ones);
    let matrix = DMat3::from_diagonal(e) * k_scaled * DMat3::from_diagonal(DVec3::ONE / e);
    if !matrix.is_finite() {
        return identity;
    }
    RgbColourFit {
        matrix,
        samples: pairs.len(),
        mean_rel_err_uncorrected: identity.mean_rel_err_uncorrected,
        mean_rel_err_corrected: mean_rel_err(spectra, &pairs, matrix),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn earth() -> Atmosphere {
        Atmosphere::preset("earth").unwrap()
    }

    /// The constraint: sunlight (and so any grey surface it lights) stays exactly as it was.
    #[test]
    fn the_sun_is_unchanged() {
        for name in ["earth", "mars", "dense-haze"] {
            let atm = Atmosphere::preset(name).unwrap();
            let fit = fit_rgb_colour(&atm);
            let e = atm.rgb().solar_irradiance;
            let ke = fit.matrix * e;
            assert!(
                ((ke - e) / e).abs().max_element() < 1e-12,
                "{name}: K·E = {ke:?}, E = {e:?}"
            );
            assert!(fit.matrix.is_finite(), "{name}: {:?}", fit.matrix);
        }
    }

    /// On spectra the fit did not see (another seed), the corrected reading's luminance is
    /// far closer to the 15-band colour than the diagonal's.
    #[test]
    fn the_fit_holds_on_unseen_spectra() {
        let atm = earth();
        let fit = fit_rgb_colour(&atm);
        let spectra = FitSpectra::new(&atm);
        let held_out: Vec<(DVec3, DVec3)> =
            fit_samples(&spectra, 987_654_321, (LOWEST_SUN_MU_S, 1.0), FIT_RAYS)
                .iter()
                .map(|s| (s.rgb, spectra.target(s)))
                .filter(|(l, _)| l.min_element() > 0.0)
                .collect();
        let before = mean_rel_err(&spectra, &held_out, DMat3::IDENTITY);
        let after = mean_rel_err(&spectra, &held_out, fit.matrix);
        eprintln!(
            "earth: K = {:?}; {} samples, fit {:.4} → {:.4}; held out {before:.4} → {after:.4}",
            fit.matrix, fit.samples, fit.mean_rel_err_uncorrected, fit.mean_rel_err_corrected
        );
        assert!(before > 0.02, "uncorrected error {before}");
        assert!(after < 0.01 && after < before / 4.0, "{before} → {after}");
    }

    /// The cheap trapezoid single scattering of the fit agrees with the direct integrator
    /// (adaptive quadrature) to 1 % on rays of the fitted range.
    #[test]
    fn fit_spectra_match_the_direct_integrator() {
        let atm = earth().rgb();
        let shell = Shell::of(&atm);
        for (h, mu, mu_s, nu) in [
            (0.001, 0.2, 0.8, 0.5),
            (0.001, 0.05, 0.02, 0.9),
            (10.0, -0.3, 0.5, 0.1),
            (2.0, 0.6, -0.05, 0.3),
        ] {
            let r = shell.bottom_radius_km + h;
            let (lo, hi) = nu_range(mu, mu_s);
            let nu = f64::clamp(nu, lo, hi);
            let ground = ray_intersects_ground(&shell, r, mu);
            let (rr, mm) = crate::integrate::single_scattering_direct(
                &atm,
                crate::mapping::ScatteringParams::new(r, mu, mu_s, nu, ground),
            );
            let direct = crate::integrate::single_scattering_radiance(&atm, rr, mm, nu);
            let ours = RayNodes::new(&atm, &shell, r, mu, mu_s, nu).radiance(&atm, nu);
            let rel = ((ours - direct) / direct).abs().max_element();
            assert!(
                rel < 0.01,
                "h {h} mu {mu} mu_s {mu_s}: {ours:?} vs {direct:?}"
            );
        }
    }

    /// Every node's matrix, and every matrix between nodes, keeps sunlight exactly white, and
    /// all are finite.
    #[test]
    fn colour_matrices_keep_the_sun_white() {
        for name in ["earth", "mars", "dense-haze"] {
            let atm = Atmosphere::preset(name).unwrap();
            let matrices = fit_rgb_colours(&atm);
            assert_eq!(matrices.nodes.len(), SUN_NODES_DEG.len());
            let e = atm.rgb().solar_irradiance;
            for deg in (-15..=90).map(|d| d as f64 + 0.3) {
                let k = matrices.at_sun(deg.to_radians().sin());
                let ke = k * e;
                assert!(k.is_finite(), "{name} at {deg}°: {k:?}");
                assert!(
                    ((ke - e) / e).abs().max_element() < 1e-9,
                    "{name} at {deg}°: K·E = {ke:?}, E = {e:?}"
                );
            }
        }
    }

    /// On twilight spectra the fits did not see (another seed, the sun 5°–7° down; the view
    /// rays only, not the sun paths that follow them), the matrix of that sun elevation reads
    /// the luminance closer than the global one.
    #[test]
    fn the_matrix_of_the_sun_elevation_fits_twilight_better() {
        let atm = earth();
        let matrices = fit_rgb_colours(&atm);
        let spectra = FitSpectra::new(&atm);
        let mu_s = |deg: f64| deg.to_radians().sin();
        let held_out: Vec<(DVec3, DVec3)> =
            fit_samples(&spectra, 123_456_789, (mu_s(-7.0), mu_s(-5.0)), 384)
                .iter()
                .take(384)
                .map(|s| (s.rgb, spectra.target(s)))
                .filter(|(l, t)| l.min_element() > 0.0 && t.is_finite())
                .collect();
        assert!(held_out.len() > 100, "{} twilight spectra", held_out.len());
        let global = mean_rel_err(&spectra, &held_out, matrices.global);
        let local = mean_rel_err(&spectra, &held_out, matrices.at_sun(mu_s(-6.0)));
        eprintln!(
            "twilight: {} spectra, global {global:.4}, sun-elevation {local:.4}",
            held_out.len()
        );
        assert!(local < 0.7 * global, "global {global} vs local {local}");
    }

    /// A frame's matrix moves from the sun elevation's at the ground to the global one at
    /// the top, continuously, and stays global above.
    #[test]
    fn the_frame_matrix_reaches_the_global_one_at_the_top() {
        let matrices = fit_rgb_colours(&earth());
        let mu_s = (-6.0f64).to_radians().sin();
        let thickness = 60.0;
        assert_eq!(
            matrices.for_camera(0.0, thickness, mu_s),
            matrices.at_sun(mu_s)
        );
        assert_eq!(
            matrices.for_camera(-1.0, thickness, mu_s),
            matrices.at_sun(mu_s)
        );
        assert_eq!(
            matrices.for_camera(thickness, thickness, mu_s),
            matrices.global
        );
        assert_eq!(matrices.for_camera(1e6, thickness, mu_s), matrices.global);
        let below = matrices.for_camera(thickness - 1e-6, thickness, mu_s);
        let gap = (below - matrices.global)
            .to_cols_array()
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(gap < 1e-6, "gap {gap} just below the top");
        assert_eq!(
            matrices.for_camera(f64::NAN, thickness, mu_s),
            matrices.global
        );
        assert!(matrices.for_camera(1.0, thickness, f64::NAN).is_finite());
    }

    /// An atmosphere with nothing that scatters has no sky to fit: the identity, no NaN.
    #[test]
    fn no_scattering_gives_the_identity() {
        let mut atm = earth();
        for v in atm
            .spectrum
            .rayleigh_scattering_per_m
            .iter_mut()
            .chain(atm.spectrum.mie_scattering_per_m.iter_mut())
        {
            *v = 0.0;
        }
        let fit = fit_rgb_colour(&atm);
        assert_eq!(fit.matrix, DMat3::IDENTITY);
    }
}

//! Bruneton 2017's "precomputed luminance" mode: N bands folded into ONE ordinary
//! three-channel [`TableSet`] whose scattering, single-Mie and irradiance tables hold linear
//! sRGB, so the real-time renderer reads three channels and shows spectral colours.
//!
//! With `A_k` the 3×3 matrix that maps triplet k's band radiances to linear sRGB
//! ([`SpectralTables::triplet_to_srgb`]), every folded texel is
//!
//! ```text
//! S_sRGB = Σ_k A_k · S_k        (scattering, single Mie, indirect irradiance)
//! ```
//!
//! This is exact wherever the renderer uses these tables linearly with wavelength-independent
//! factors: the phase functions (same Rayleigh phase, same Mie g for every band), the
//! quadrilinear interpolation (so folded tables are read with [`MuSBlend::Linear`], not the
//! power-mean mu_s blend of the RGB tables), the ground's `(1 + n·z)/2`. So sky radiance along rays that
//! leave the atmosphere (no sun disc) is the N-band result up to f32 rounding.
//!
//! The transmittance table cannot be folded (it multiplies other spectra): it is computed at
//! the RGB wavelengths 680, 550, 440 nm and applied per sRGB channel, Bruneton's approximation
//! `Σ_λ T(λ) L(λ) ≈ T_c · L_c`. It affects:
//! * the sun disc: `sRGB(E_sun)/(πα²) · T_rgb` instead of `Σ_i A_i E_i T_i/(πα²)`;
//! * aerial perspective: the ground radiance `T_rgb · L_ground` and the in-scattering
//!   difference `S(x) − T_rgb(x, p) · S(p)`;
//! * direct sun light on the ground, `albedo_rgb · sRGB(E_sun) · T_rgb(r, mu_s)` (and the
//!   albedo is taken at the RGB wavelengths, exact for a grey ground such as Earth's 0.1).
//!
//! The error grows with the optical depth and with how much T varies across each sRGB
//! channel's spectral support, most of all for the sun disc near the horizon
//! (docs/ARCHITECTURE.md, § Spectral modes and colour).
//!
//! The sun's colour is consistent with the tables: [`luminance_atmosphere`] holds
//! `E_sun,sRGB = Σ_k A_k E_k` (the same band quadrature as the sky) as its
//! `solar_irradiance`, so white-balancing to the sun gives the same white in the N-band and
//! folded modes.

use crate::atmosphere::{Atmosphere, BandAtmosphere};
use crate::hash::Fnv64;
use crate::mapping::Shell;
use crate::precompute::{
    self, PrecomputeError, PrecomputeOptions, PrecomputeReport, ProgressEvent,
};
use crate::render::shade::Scene;
use crate::tables::{MuSBlend, Precision, ScatteringTable, Table2, Table4, TableSet, CHANNELS};
use glam::{DMat3, DVec3};
use rayon::prelude::*;
use std::borrow::Cow;

use super::bands::{SpectralBands, SpectralMode};
use super::tables::{
    precompute_spectral, triplet_atmospheres, triplet_to_srgb_matrices, SpectralTables,
};

/// Bumped whenever the folding changes the numbers it produces (part of the parameter hash).
pub const LUMINANCE_FOLD_VERSION: u64 = 1;

/// Folded tables and the atmosphere to shade them with.
#[derive(Clone, Debug, PartialEq)]
pub struct LuminanceTables {
    /// Linear-sRGB scattering, single Mie and irradiance; transmittance at 680, 550, 440 nm.
    pub tables: TableSet,
    /// [`luminance_atmosphere`] of the bands.
    pub atmosphere: BandAtmosphere,
}

impl LuminanceTables {
    /// The ordinary scalar shading scene of the folded tables (linear sRGB out), mu_s blended
    /// linearly ([`MuSBlend::Linear`]: the fold commutes only with linear interpolation, and
    /// folded texels may be negative).
    pub fn scene(&self) -> Scene<'_> {
        Scene::with_mu_s_blend(&self.tables, &self.atmosphere, MuSBlend::Linear)
    }
}

/// The atmosphere that shades folded tables: the RGB mode's atmosphere (680, 550, 440 nm, so
/// the transmittance and ground albedo at those wavelengths) whose `solar_irradiance` is the
/// sun's linear sRGB in the bands' quadrature, `Σ_k A_k E_k` (Y in lx).
pub fn luminance_atmosphere(atmosphere: &Atmosphere, bands: &SpectralBands) -> BandAtmosphere {
    let sun: DVec3 = triplet_atmospheres(atmosphere, bands)
        .iter()
        .zip(triplet_to_srgb_matrices(bands))
        .map(|(atm, a)| a * atm.solar_irradiance)
        .sum();
    BandAtmosphere {
        solar_irradiance: sun,
        ..atmosphere.rgb()
    }
}

/// The parameter hash of folded tables: the hash of every triplet's tables (computed in f32),
/// the bands, the RGB transmittance's atmosphere and the requested precision, under their own
/// tag, so folded tables never collide with plain RGB ones in the cache.
pub fn luminance_parameter_hash(
    atmosphere: &Atmosphere,
    bands: &SpectralBands,
    options: &PrecomputeOptions,
) -> u64 {
    let mut h = Fnv64::default();
    h.bytes(b"skyscatter luminance tables");
    h.u64(LUMINANCE_FOLD_VERSION);
    h.u64(bands.len() as u64);
    for (w, d) in bands.wavelengths_nm.iter().zip(&bands.band_widths_nm) {
        h.f64(*w);
        h.f64(*d);
    }
    let f32_options = PrecomputeOptions {
        precision: Precision::F32,
        ..*options
    };
    for atm in triplet_atmospheres(atmosphere, bands) {
        h.u64(precompute::parameter_hash(&atm, &f32_options));
    }
    h.u64(precompute::parameter_hash(&atmosphere.rgb(), options));
    h.finish()
}

fn as_f32(t: &ScatteringTable) -> Cow<'_, Table4<f32>> {
    match t {
        ScatteringTable::F32(t) => Cow::Borrowed(t),
        ScatteringTable::F16(t) => Cow::Owned(t.convert(0)),
    }
}

/// `Σ_k A_k · texel_k` for every texel of interleaved 3-channel arrays, in f64, rounded to f32.
fn fold_channels(matrices: &[DMat3], tables: &[&[f32]]) -> Vec<f32> {
    let len = tables[0].len();
    let mut out = vec![0.0f32; len];
    out.par_chunks_mut(CHANNELS)
        .enumerate()
        .for_each(|(t, texel)| {
            let i = t * CHANNELS;
            let mut sum = DVec3::ZERO;
            for (a, table) in matrices.iter().zip(tables) {
                let v = DVec3::new(table[i] as f64, table[i + 1] as f64, table[i + 2] as f64);
                sum += *a * v;
            }
            texel.copy_from_slice(&sum.as_vec3().to_array());
        });
    out
}

/// Folds N-band tables into one linear-sRGB table set (module doc): scattering, single Mie
/// and irradiance are `Σ_k A_k · table_k`; the transmittance is recomputed at 680, 550,
/// 440 nm. The 4D tables are stored at `precision`; the result's `parameter_hash` is
/// `parameter_hash` and its `orders` the most orders any triplet summed.
///
/// # Panics
/// If `spectral` has no table set, or its sets differ in sizes.
pub fn fold_to_luminance(
    atmosphere: &Atmosphere,
    spectral: &SpectralTables,
    precision: Precision,
    parameter_hash: u64,
) -> LuminanceTables {
    let bands = spectral.bands();
    let matrices = triplet_to_srgb_matrices(&bands);
    let first = &spectral.sets[0];
    let sizes = first.sizes;
    assert!(
        spectral.sets.iter().all(|s| s.sizes == sizes),
        "fold_to_luminance: the triplets' tables differ in sizes"
    );
    let scattering: Vec<Cow<Table4<f32>>> = spectral
        .sets
        .iter()
        .map(|s| as_f32(&s.scattering))
        .collect();
    let mie: Vec<Cow<Table4<f32>>> = spectral
        .sets
        .iter()
        .map(|s| as_f32(&s.single_mie_scattering))
        .collect();
    let fold4 = |tables: &[Cow<Table4<f32>>]| {
        let data: Vec<&[f32]> = tables.iter().map(|t| t.data.as_slice()).collect();
        Table4 {
            data: fold_channels(&matrices, &data),
            scale_log2: 0,
            ..Table4::zeros(&sizes)
        }
    };
    let irradiance_data: Vec<&[f32]> = spectral
        .sets
        .iter()
        .map(|s| s.irradiance.data.as_slice())
        .collect();
    let irradiance = Table2 {
        width: first.irradiance.width,
        height: first.irradiance.height,
        data: fold_channels(&matrices, &irradiance_data),
    };
    let rgb = luminance_atmosphere(atmosphere, &bands);
    let shell = Shell::of(&rgb);
    let transmittance = precompute::compute_transmittance(&rgb, &shell, &sizes);
    let tables = TableSet {
        shell: first.shell,
        sizes,
        parameter_hash,
        orders: spectral.sets.iter().map(|s| s.orders).max().unwrap_or(0),
        transmittance,
        scattering: ScatteringTable::from_f32(fold4(&scattering), precision),
        single_mie_scattering: ScatteringTable::from_f32(fold4(&mie), precision),
        irradiance,
    };
    LuminanceTables {
        tables,
        atmosphere: rgb,
    }
}

/// Precomputes the N triplets of `Luminance(n)` in f32 and folds them
/// ([`fold_to_luminance`], 4D tables stored at `options.precision`). Returns the triplets'
/// reports and the seconds spent folding.
pub fn precompute_luminance(
    atmosphere: &Atmosphere,
    bands: usize,
    options: &PrecomputeOptions,
    progress: &(dyn Fn(ProgressEvent) + Sync),
) -> Result<(LuminanceTables, Vec<PrecomputeReport>, f64), PrecomputeError> {
    let mode = SpectralMode::Luminance(bands);
    let f32_options = PrecomputeOptions {
        precision: Precision::F32,
        ..*options
    };
    let (spectral, reports) = precompute_spectral(atmosphere, mode, &f32_options, progress)?;
    let start = std::time::Instant::now();
    let hash = luminance_parameter_hash(atmosphere, &mode.bands(), options);
    let folded = fold_to_luminance(atmosphere, &spectral, options.precision, hash);
    Ok((folded, reports, start.elapsed().as_secs_f64()))
}

//! [`SpectralTables`]: the tables of N wavelength bands, one ordinary three-band
//! [`TableSet`] per triplet of bands (see [`super::bands`]), and the conversion of the N band
//! radiances they give to CIE XYZ and linear sRGB.

use crate::atmosphere::{Atmosphere, BandAtmosphere};
use crate::precompute::{
    self, PrecomputeError, PrecomputeOptions, PrecomputeReport, ProgressEvent,
};
use crate::tables::TableSet;
use glam::{DMat3, DVec3};

use super::bands::{SpectralBands, SpectralMode};
use super::colour;

/// The tables of N bands: `sets[k]` was computed by [`precompute::precompute`] on
/// `atmosphere.bands(triplets[k])`.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectralTables {
    /// Centre wavelength of each of the N bands, nm.
    pub wavelengths_nm: Vec<f64>,
    /// Width of each band, nm (NaN for the RGB mode's three samples).
    pub band_widths_nm: Vec<f64>,
    /// One table set per triplet of bands, ⌈N/3⌉ of them.
    pub sets: Vec<TableSet>,
}

impl SpectralTables {
    /// The band layout.
    pub fn bands(&self) -> SpectralBands {
        SpectralBands {
            wavelengths_nm: self.wavelengths_nm.clone(),
            band_widths_nm: self.band_widths_nm.clone(),
        }
    }

    /// Number of bands N.
    pub fn band_count(&self) -> usize {
        self.wavelengths_nm.len()
    }

    /// XYZ weight of every band (lm W⁻¹ nm): [`colour::band_xyz_weights`] for equal-width
    /// bands, [`colour::piecewise_linear_xyz_weights`] for the RGB mode's samples.
    pub fn xyz_weights(&self) -> Vec<DVec3> {
        xyz_weights(&self.bands())
    }

    /// CIE XYZ of per-band radiances `L_i` (W m⁻² sr⁻¹ nm⁻¹ → Y in cd m⁻²):
    /// `XYZ = Σ_i w_i L_i`. Panics if `band_radiance.len() != N`.
    pub fn to_xyz(&self, band_radiance: &[f64]) -> DVec3 {
        assert_eq!(band_radiance.len(), self.band_count());
        self.xyz_weights()
            .iter()
            .zip(band_radiance)
            .map(|(w, l)| *w * *l)
            .sum()
    }

    /// Absolute linear sRGB of per-band radiances: `M_sRGB · XYZ` of [`Self::to_xyz`].
    pub fn to_linear_srgb(&self, band_radiance: &[f64]) -> DVec3 {
        colour::xyz_to_linear_srgb(self.to_xyz(band_radiance))
    }

    /// The 3×3 matrix of triplet k that maps its three channels to linear sRGB:
    /// `A_k = M_sRGB · [w_{3k} w_{3k+1} w_{3k+2}]` (columns; zero for padding channels), so
    /// that linear sRGB `= Σ_k A_k L_k`.
    pub fn triplet_to_srgb(&self, k: usize) -> DMat3 {
        triplet_to_srgb_matrices(&self.bands())[k]
    }
}

/// XYZ weight of every band of `bands` (see [`SpectralTables::xyz_weights`]).
pub fn xyz_weights(bands: &SpectralBands) -> Vec<DVec3> {
    if bands.band_widths_nm.iter().all(|w| w.is_finite()) {
        colour::band_xyz_weights(bands)
    } else {
        colour::piecewise_linear_xyz_weights(&bands.wavelengths_nm)
    }
}

/// `A_k` of every triplet (see [`SpectralTables::triplet_to_srgb`]).
pub fn triplet_to_srgb_matrices(bands: &SpectralBands) -> Vec<DMat3> {
    let w = xyz_weights(bands);
    let m = colour::xyz_to_linear_srgb_matrix();
    (0..bands.triplets().len())
        .map(|k| {
            let col = |j: usize| w.get(3 * k + j).copied().unwrap_or(DVec3::ZERO);
            m * DMat3::from_cols(col(0), col(1), col(2))
        })
        .collect()
}

/// The atmosphere at each triplet of `bands`: `atmosphere.bands(triplets[k])`.
pub fn triplet_atmospheres(atmosphere: &Atmosphere, bands: &SpectralBands) -> Vec<BandAtmosphere> {
    bands
        .triplets()
        .into_iter()
        .map(|t| atmosphere.bands(t))
        .collect()
}

/// Precomputes the tables of `mode`'s bands (one [`precompute::precompute`] per triplet, in
/// order; `progress` sees each triplet's events with `fraction_done` rescaled to the whole
/// run). The RGB mode gives one set identical to `precompute(&atmosphere.rgb(), …)`.
pub fn precompute_spectral(
    atmosphere: &Atmosphere,
    mode: SpectralMode,
    options: &PrecomputeOptions,
    progress: &(dyn Fn(ProgressEvent) + Sync),
) -> Result<(SpectralTables, Vec<PrecomputeReport>), PrecomputeError> {
    let bands = mode.bands();
    let atmospheres = triplet_atmospheres(atmosphere, &bands);
    let count = atmospheres.len() as f64;
    let mut sets = Vec::with_capacity(atmospheres.len());
    let mut reports = Vec::with_capacity(atmospheres.len());
    for (k, atm) in atmospheres.iter().enumerate() {
        let triplet_progress = |e: ProgressEvent| {
            progress(ProgressEvent {
                fraction_done: ((k as f64 + e.fraction_done) / count).min(
                    if k + 1 == atmospheres.len() {
                        1.0
                    } else {
                        0.99
                    },
                ),
                ..e
            })
        };
        let (set, report) = precompute::precompute(atm, options, &triplet_progress)?;
        sets.push(set);
        reports.push(report);
    }
    Ok((
        SpectralTables {
            wavelengths_nm: bands.wavelengths_nm,
            band_widths_nm: bands.band_widths_nm,
            sets,
        },
        reports,
    ))
}

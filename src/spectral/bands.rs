//! The wavelength sampling of the spectral modes.
//!
//! N > 3 bands (and the folded luminance mode with any N ≥ 3) split Bruneton 2017's range
//! `[360, 830]` nm (`kLambdaMin`, `kLambdaMax`, the whole range of the CIE 1931 tables) into N
//! equal-width bands, `Δλ = 470/N` nm, and sample each at its centre,
//! `λ_i = 360 + (i + ½) Δλ`. The spectrum is taken as constant over each band, so the band
//! radiances convert to XYZ with the CIE functions integrated over each band
//! ([`super::colour::band_xyz_weights`]).
//!
//! The bands are precomputed three at a time (the tables hold three channels): triplet k holds
//! bands 3k, 3k + 1, 3k + 2. If N is not a multiple of 3, the last triplet is padded by
//! repeating its last real wavelength; padding channels get zero weight in every conversion
//! (they cost a third of a triplet each, so N a multiple of 3 wastes nothing).
//!
//! `--bands 3` without `--luminance` is the RGB mode: one triplet at 680, 550, 440 nm
//! ([`RGB_WAVELENGTHS_NM`]), the tables of [`Atmosphere::rgb`](crate::atmosphere::Atmosphere::rgb),
//! bit for bit.

use crate::atmosphere::RGB_WAVELENGTHS_NM;

/// Shortest wavelength of the spectral bands, nm (Bruneton 2017's `kLambdaMin`).
pub const LAMBDA_MIN_NM: f64 = 360.0;
/// Longest wavelength of the spectral bands, nm (Bruneton 2017's `kLambdaMax`).
pub const LAMBDA_MAX_NM: f64 = 830.0;
/// Most bands accepted (one per CIE table sample at 5 nm).
pub const MAX_BANDS: usize = 96;
/// Bands of `--luminance` without `--bands` (Bruneton 2017's demo).
pub const DEFAULT_LUMINANCE_BANDS: usize = 15;

/// How the tables sample the spectrum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SpectralMode {
    /// Three bands at 680, 550, 440 nm; the renderer's "RGB" is radiance at those wavelengths.
    Rgb,
    /// N equal-width bands (N ≥ 4), one table set per triplet, combined at shading time.
    Bands(usize),
    /// N equal-width bands (N ≥ 3) folded into one table set holding linear sRGB.
    Luminance(usize),
}

impl SpectralMode {
    /// The mode of the command-line flags `--bands` (None: not given) and `--luminance`.
    pub fn from_flags(bands: Option<usize>, luminance: bool) -> Result<SpectralMode, String> {
        let check = |n: usize| {
            if (3..=MAX_BANDS).contains(&n) {
                Ok(n)
            } else {
                Err(format!("--bands must be 3 to {MAX_BANDS}, got {n}"))
            }
        };
        match (bands, luminance) {
            (None, false) => Ok(SpectralMode::Rgb),
            (Some(n), false) => Ok(if check(n)? == 3 {
                SpectralMode::Rgb
            } else {
                SpectralMode::Bands(n)
            }),
            (None, true) => Ok(SpectralMode::Luminance(DEFAULT_LUMINANCE_BANDS)),
            (Some(n), true) => Ok(SpectralMode::Luminance(check(n)?)),
        }
    }

    /// The wavelengths and band widths of the mode.
    pub fn bands(self) -> SpectralBands {
        match self {
            SpectralMode::Rgb => SpectralBands::rgb(),
            SpectralMode::Bands(n) | SpectralMode::Luminance(n) => SpectralBands::equal_width(n),
        }
    }

    /// Whether the shaded radiance is absolute linear sRGB (Y in cd m⁻²) rather than radiance
    /// at the three RGB wavelengths (W m⁻² sr⁻¹ nm⁻¹).
    pub fn outputs_srgb(self) -> bool {
        !matches!(self, SpectralMode::Rgb)
    }
}

/// N wavelength bands: centre wavelengths and widths, nm.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectralBands {
    /// Centre wavelength of each band, nm (the wavelength the tables are computed at).
    pub wavelengths_nm: Vec<f64>,
    /// Width of each band, nm. The RGB mode's three samples have no widths (NaN): they are
    /// converted as a piecewise-linear spectrum instead ([`super::colour::rgb_mode_xyz_weights`]).
    pub band_widths_nm: Vec<f64>,
}

impl SpectralBands {
    /// N equal-width bands over [[`LAMBDA_MIN_NM`], [`LAMBDA_MAX_NM`]]:
    /// `Δλ = (830 − 360)/N`, `λ_i = 360 + (i + ½)Δλ`.
    pub fn equal_width(n: usize) -> SpectralBands {
        let width = (LAMBDA_MAX_NM - LAMBDA_MIN_NM) / n as f64;
        SpectralBands {
            wavelengths_nm: (0..n)
                .map(|i| LAMBDA_MIN_NM + (i as f64 + 0.5) * width)
                .collect(),
            band_widths_nm: vec![width; n],
        }
    }

    /// The RGB mode: 680, 550, 440 nm.
    pub fn rgb() -> SpectralBands {
        SpectralBands {
            wavelengths_nm: RGB_WAVELENGTHS_NM.to_vec(),
            band_widths_nm: vec![f64::NAN; 3],
        }
    }

    /// Number of bands.
    pub fn len(&self) -> usize {
        self.wavelengths_nm.len()
    }

    /// Whether there are no bands.
    pub fn is_empty(&self) -> bool {
        self.wavelengths_nm.is_empty()
    }

    /// `[a, b]` of band `i`: `λ_i ∓ Δλ_i/2`, nm.
    pub fn band_edges_nm(&self, i: usize) -> (f64, f64) {
        let half = 0.5 * self.band_widths_nm[i];
        (self.wavelengths_nm[i] - half, self.wavelengths_nm[i] + half)
    }

    /// The wavelengths of each triplet, ⌈N/3⌉ of them; the last one padded by repeating its
    /// last real wavelength.
    pub fn triplets(&self) -> Vec<[f64; 3]> {
        self.wavelengths_nm
            .chunks(3)
            .map(|c| [c[0], c[1.min(c.len() - 1)], c[2.min(c.len() - 1)]])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_width_bands_tile_the_range() {
        let b = SpectralBands::equal_width(15);
        assert_eq!(b.len(), 15);
        assert!((b.band_widths_nm[0] - 470.0 / 15.0).abs() < 1e-12);
        assert!((b.band_edges_nm(0).0 - 360.0).abs() < 1e-12);
        assert!((b.band_edges_nm(14).1 - 830.0).abs() < 1e-9);
        for i in 0..14 {
            assert!((b.band_edges_nm(i).1 - b.band_edges_nm(i + 1).0).abs() < 1e-9);
        }
        assert_eq!(b.triplets().len(), 5);
        let t = SpectralBands::equal_width(7).triplets();
        assert_eq!(t.len(), 3);
        assert_eq!(t[2], [t[2][0]; 3]);
    }

    #[test]
    fn flags_select_the_mode() {
        assert_eq!(SpectralMode::from_flags(None, false), Ok(SpectralMode::Rgb));
        assert_eq!(
            SpectralMode::from_flags(Some(3), false),
            Ok(SpectralMode::Rgb)
        );
        assert_eq!(
            SpectralMode::from_flags(Some(15), false),
            Ok(SpectralMode::Bands(15))
        );
        assert_eq!(
            SpectralMode::from_flags(None, true),
            Ok(SpectralMode::Luminance(15))
        );
        assert_eq!(
            SpectralMode::from_flags(Some(6), true),
            Ok(SpectralMode::Luminance(6))
        );
        assert!(SpectralMode::from_flags(Some(2), false).is_err());
        assert!(SpectralMode::from_flags(Some(MAX_BANDS + 1), true).is_err());
    }
}

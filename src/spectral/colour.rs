//! Spectrum → CIE 1931 XYZ → linear sRGB, with the colour matching functions embedded in
//! [`crate::atmosphere::spectra`] (x̄, ȳ, z̄ every 5 nm over 360–830 nm, linearly interpolated,
//! zero outside).
//!
//! Every conversion here is linear in the spectrum, `XYZ = Σ_i w_i L_i` with one weight
//! vector `w_i` per sample, and is written so that `Y = 683 lm/W · ∫ L(λ) ȳ(λ) dλ`:
//!
//! * N bands ([`band_xyz_weights`]): L is constant over each band,
//!   `w_i = 683 ∫_{band i} (x̄, ȳ, z̄) dλ`.
//! * The RGB mode's three samples ([`rgb_mode_xyz_weights`]): as Bruneton 2017's
//!   `ConvertSpectrumToLinearSrgb` does for a sampled spectrum, L is the piecewise-linear
//!   interpolant of the samples at 440, 550 and 680 nm, held constant below 440 and above
//!   680 nm, so `w_c = 683 ∫ (x̄, ȳ, z̄)(λ) h_c(λ) dλ` with `h_c` the interpolation's basis
//!   ("hat") functions.
//! * Any sampled spectrum ([`spectrum_xyz`]): the same piecewise-linear interpolation; this is
//!   the reference the band conversions are compared with.
//!
//! The integrals are exact for these piecewise-linear integrands: between consecutive knots
//! (CIE table nodes, sample wavelengths, band edges) the product of two linear functions is a
//! quadratic, which Simpson's rule integrates exactly.

use crate::atmosphere::spectra::{self, cie_1931, XYZ_TO_LINEAR_SRGB};
use glam::{DMat3, DVec3};

use super::bands::{SpectralBands, SpectralMode, LAMBDA_MAX_NM, LAMBDA_MIN_NM};

/// The matrix of [`XYZ_TO_LINEAR_SRGB`] (D65 sRGB primaries): `rgb = M · xyz`.
pub fn xyz_to_linear_srgb_matrix() -> DMat3 {
    DMat3::from_cols_array_2d(&XYZ_TO_LINEAR_SRGB).transpose()
}

/// Linear sRGB of a CIE XYZ colour: `rgb = M_sRGB · xyz` (same units as `xyz`).
pub fn xyz_to_linear_srgb(xyz: DVec3) -> DVec3 {
    xyz_to_linear_srgb_matrix() * xyz
}

/// `∫_a^b f(λ) (x̄, ȳ, z̄)(λ) dλ` (nm) for an `f` that is linear between consecutive
/// `knots_nm` (and between CIE table nodes): Simpson's rule on every interval between the
/// merged knots, exact for such integrands. The CIE functions are zero outside 360–830 nm, so
/// the range is clipped to it.
pub fn integrate_against_cmf(f: &dyn Fn(f64) -> f64, knots_nm: &[f64], a: f64, b: f64) -> DVec3 {
    let cmf = cie_1931();
    let lo = a.max(cmf.wavelengths_nm[0]);
    let hi = b.min(cmf.wavelengths_nm[cmf.wavelengths_nm.len() - 1]);
    if lo.is_nan() || hi.is_nan() || hi <= lo {
        return DVec3::ZERO;
    }
    let mut nodes: Vec<f64> = cmf
        .wavelengths_nm
        .iter()
        .chain(knots_nm)
        .copied()
        .filter(|x| *x > lo && *x < hi)
        .chain([lo, hi])
        .collect();
    nodes.sort_by(f64::total_cmp);
    nodes.dedup();
    let g = |x: f64| DVec3::from_array(cmf.at(x)) * f(x);
    nodes
        .windows(2)
        .map(|w| (w[1] - w[0]) / 6.0 * (g(w[0]) + 4.0 * g(0.5 * (w[0] + w[1])) + g(w[1])))
        .sum()
}

/// `∫_a^b (x̄, ȳ, z̄) dλ` (nm), exact for the linearly interpolated CIE tables.
pub fn cmf_integral(a: f64, b: f64) -> DVec3 {
    integrate_against_cmf(&|_| 1.0, &[], a, b)
}

impl SpectralMode {
    /// Factor on the display exposure so that `--exposure` means the same in every mode for a
    /// spectrally flat radiance: 1 W m⁻² sr⁻¹ nm⁻¹ is (1, 1, 1) in the RGB mode (Rec. 709
    /// luminance 1) and has `Y = 683 ∫ ȳ dλ ≈ 7.3·10⁴ cd m⁻²` in the sRGB modes, so the factor
    /// is 1 for [`SpectralMode::Rgb`] and `1/(683 ∫_{360}^{830} ȳ dλ)` otherwise. (Defined
    /// here, with the colour integrals, so that `bands` does not depend on `colour`.)
    pub fn exposure_scale(self) -> f64 {
        if self.outputs_srgb() {
            let y = cmf_integral(LAMBDA_MIN_NM, LAMBDA_MAX_NM).y;
            1.0 / (spectra::MAX_LUMINOUS_EFFICACY * y)
        } else {
            1.0
        }
    }
}

/// Per-band XYZ weights `w_i = 683 ∫_{λ_i − Δλ_i/2}^{λ_i + Δλ_i/2} (x̄, ȳ, z̄) dλ` (lm W⁻¹ nm):
/// `XYZ = Σ_i w_i L_i` for a spectrum constant over each band. Panics on the RGB mode's
/// bands, which have no widths (use [`rgb_mode_xyz_weights`]).
pub fn band_xyz_weights(bands: &SpectralBands) -> Vec<DVec3> {
    assert!(
        bands.band_widths_nm.iter().all(|w| w.is_finite()),
        "band_xyz_weights needs band widths"
    );
    (0..bands.len())
        .map(|i| {
            let (a, b) = bands.band_edges_nm(i);
            spectra::MAX_LUMINOUS_EFFICACY * cmf_integral(a, b)
        })
        .collect()
}

/// XYZ weights of samples at `wavelengths_nm` (any order, distinct) read as the piecewise-linear
/// spectrum through them, constant beyond the first and last: `w_j = 683 ∫ (x̄, ȳ, z̄) h_j dλ`
/// over 360–830 nm, `h_j` the interpolant of the unit vector e_j (lm W⁻¹ nm).
pub fn piecewise_linear_xyz_weights(wavelengths_nm: &[f64]) -> Vec<DVec3> {
    let mut order: Vec<usize> = (0..wavelengths_nm.len()).collect();
    order.sort_by(|&i, &j| wavelengths_nm[i].total_cmp(&wavelengths_nm[j]));
    let xs: Vec<f64> = order.iter().map(|&i| wavelengths_nm[i]).collect();
    (0..wavelengths_nm.len())
        .map(|j| {
            let ys: Vec<f64> = order
                .iter()
                .map(|&i| if i == j { 1.0 } else { 0.0 })
                .collect();
            let h = |x: f64| spectra::interpolate(&xs, &ys, x);
            spectra::MAX_LUMINOUS_EFFICACY * integrate_against_cmf(&h, &xs, f64::MIN, f64::MAX)
        })
        .collect()
}

/// XYZ weights of the RGB mode's three channels (radiance at 680, 550, 440 nm), see the module
/// doc: `XYZ = Σ_c w_c L_c`.
pub fn rgb_mode_xyz_weights() -> [DVec3; 3] {
    let w = piecewise_linear_xyz_weights(&crate::atmosphere::RGB_WAVELENGTHS_NM);
    [w[0], w[1], w[2]]
}

/// CIE XYZ of the RGB mode's radiance `(L_680, L_550, L_440)` (W m⁻² sr⁻¹ nm⁻¹) read as a
/// piecewise-linear spectrum: `XYZ = Σ_c w_c L_c`, Y in cd m⁻².
pub fn rgb_mode_to_xyz(radiance: DVec3) -> DVec3 {
    let w = rgb_mode_xyz_weights();
    w[0] * radiance.x + w[1] * radiance.y + w[2] * radiance.z
}

/// Absolute linear sRGB of the RGB mode's radiance: `M_sRGB · XYZ` of [`rgb_mode_to_xyz`].
pub fn rgb_mode_to_linear_srgb(radiance: DVec3) -> DVec3 {
    xyz_to_linear_srgb(rgb_mode_to_xyz(radiance))
}

/// CIE XYZ of the spectrum sampled as `values` at `wavelengths_nm` (increasing), linearly
/// interpolated and held constant beyond the ends: `683 ∫_{360}^{830} L(λ)(x̄, ȳ, z̄) dλ`.
pub fn spectrum_xyz(wavelengths_nm: &[f64], values: &[f64]) -> DVec3 {
    let l = |x: f64| spectra::interpolate(wavelengths_nm, values, x);
    spectra::MAX_LUMINOUS_EFFICACY * integrate_against_cmf(&l, wavelengths_nm, f64::MIN, f64::MAX)
}

/// CIE 1976 UCS chromaticity `(u', v') = (4X, 9Y)/(X + 15Y + 3Z)`; (0, 0) for black.
pub fn uv_chromaticity(xyz: DVec3) -> (f64, f64) {
    let d = xyz.x + 15.0 * xyz.y + 3.0 * xyz.z;
    if d.abs() < 1e-300 {
        (0.0, 0.0)
    } else {
        (4.0 * xyz.x / d, 9.0 * xyz.y / d)
    }
}

/// Chromaticity difference `Δu'v' = |(u', v')_a − (u', v')_b|` (about 0.004 is just noticeable
/// side by side), independent of luminance.
pub fn delta_uv(a: DVec3, b: DVec3) -> f64 {
    let (ua, va) = uv_chromaticity(a);
    let (ub, vb) = uv_chromaticity(b);
    (ua - ub).hypot(va - vb)
}

/// CIE XYZ of a linear sRGB colour: `M_sRGB⁻¹ · rgb`.
pub fn linear_srgb_to_xyz(rgb: DVec3) -> DVec3 {
    xyz_to_linear_srgb_matrix().inverse() * rgb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_weights_sum_to_the_whole_integral() {
        let whole = cmf_integral(360.0, 830.0) * spectra::MAX_LUMINOUS_EFFICACY;
        for n in [3, 4, 15, 47] {
            let sum: DVec3 = band_xyz_weights(&SpectralBands::equal_width(n))
                .iter()
                .sum();
            assert!((sum - whole).abs().max_element() < 1e-9 * whole.max_element());
        }
        // A flat spectrum read through any piecewise-linear sampling is the same flat spectrum.
        let sum: DVec3 = rgb_mode_xyz_weights().iter().sum();
        assert!((sum - whole).abs().max_element() < 1e-9 * whole.max_element());
    }

    #[test]
    fn rgb_mode_channels_have_their_colours() {
        // Channel order (680, 550, 440 nm): the 680 nm sample is red, 440 nm blue, 550 nm
        // the greenest (sRGB of each channel's weight alone).
        let [red, green, blue] = rgb_mode_xyz_weights().map(xyz_to_linear_srgb);
        assert!(red.x > red.y && red.x > red.z, "{red}");
        assert!(green.y > green.x && green.y > green.z, "{green}");
        assert!(blue.z > blue.x && blue.z > blue.y, "{blue}");
    }

    #[test]
    fn srgb_matrix_round_trips() {
        let xyz = DVec3::new(0.3, 0.5, 0.9);
        assert!((linear_srgb_to_xyz(xyz_to_linear_srgb(xyz)) - xyz).length() < 1e-12);
        // D65 white (x = 0.3127, y = 0.3290) maps to equal sRGB channels within the matrix's
        // four-digit rounding.
        let d65 = DVec3::new(0.3127 / 0.3290, 1.0, (1.0 - 0.3127 - 0.3290) / 0.3290);
        let rgb = xyz_to_linear_srgb(d65);
        assert!((rgb - DVec3::ONE).abs().max_element() < 2e-3, "{rgb}");
    }
}

//! Image error metrics of the report: luminance PSNR, relative luminance errors and the
//! CIEDE2000 colour difference of two images of the same view.
//!
//! Every image is first brought to absolute CIE XYZ (Y in cd m⁻², see
//! [`crate::spectral::colour`]). Pixels are compared only where [`PixelClass`] says so:
//! - PSNR over every *compared* pixel (the ray meets the atmosphere or the planet, and is not
//!   inside the sun disc, which the reference leaves out): `PSNR = 10 log₁₀(Y_peak² / MSE)`
//!   with `Y_peak` the largest reference luminance among them and `MSE = mean (Y − Y_ref)²`;
//! - relative luminance error `|Y − Y_ref| / Y_ref` over the *sky* pixels (compared, the ray
//!   does not meet the ground, `Y_ref > SKY_MIN_OF_PEAK · Y_peak`: the night side of the limb
//!   from space is lit ~1e-8 of the day side, far below any display, and its relative error
//!   would swamp the mean): mean, 95th percentile (nearest rank), max;
//! - mean CIEDE2000 over the compared pixels, both images shown the same way
//!   ([`DisplayTransform`]): the difference a viewer of the two pictures would see.
//!
//! Over a sample of a frame's pixels ([`super::sample::PixelSample`]) each pixel weighs the
//! frame pixels it stands for: the MSE, the means and the 95th percentile are weighted, so
//! that they estimate those of the whole frame; the maximum is over the sample.

use glam::DVec3;

/// The largest Y among the compared pixels of an image (0 if none): `Y_peak` of the PSNR and
/// of the sky floor [`SKY_MIN_OF_PEAK`].
pub fn compared_peak_y(xyz: &[DVec3], classes: &[PixelClass]) -> f64 {
    xyz.iter()
        .zip(classes)
        .filter(|(_, c)| c.compared())
        .map(|(v, _)| v.y)
        .fold(0.0, f64::max)
}

/// Sky pixels dimmer than this fraction of the view's peak reference luminance are left out
/// of the relative errors (20 stops below the peak).
pub const SKY_MIN_OF_PEAK: f64 = 1e-6;

/// What a pixel's ray sees, for the metrics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelClass {
    /// Misses the atmosphere and the planet: black in both images, not compared.
    Space,
    /// Inside the sun's disc (the reference renders the sky without it): not compared.
    SunDisc,
    /// Meets the atmosphere and not the ground: compared, and a sky pixel.
    Sky,
    /// Meets the ground (through the air): compared, not a sky pixel.
    Ground,
}

impl PixelClass {
    /// Whether the pixel enters PSNR and CIEDE2000.
    pub fn compared(self) -> bool {
        matches!(self, PixelClass::Sky | PixelClass::Ground)
    }
}

/// Errors of one image against the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageErrors {
    /// Luminance PSNR in dB (`f64::INFINITY` for identical images).
    pub psnr_db: f64,
    /// Mean, 95th-percentile and largest relative luminance error over the sky pixels
    /// (fractions; 0 if there is no sky pixel).
    pub mean_rel_err: f64,
    pub p95_rel_err: f64,
    pub max_rel_err: f64,
    /// Mean CIEDE2000 over the compared pixels, as displayed.
    pub mean_de2000: f64,
    /// Root-mean-square relative luminance error over the sky pixels with the reference's
    /// noise taken out: `sqrt(max(0, mean(e² − s²)))`, `e` the relative error and `s` the
    /// reference's relative standard error of the pixel (`E[e²] = e_true² + s²` for
    /// independent noise); equals the plain RMS when no standard errors are given.
    pub rms_rel_err_denoised: f64,
    /// Pixels compared, and sky pixels among them.
    pub compared_pixels: usize,
    pub sky_pixels: usize,
}

/// The weighted `p`-quantile (0..=1) of `values`: the smallest value whose cumulative
/// weight (in increasing order) reaches `p` of the total; 0 if empty.
pub fn weighted_quantile(values: &[(f64, f64)], p: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = sorted.iter().map(|(_, w)| w).sum();
    let target = p.clamp(0.0, 1.0) * total;
    let mut sum = 0.0;
    for (v, w) in &sorted {
        sum += w;
        if sum >= target {
            return *v;
        }
    }
    sorted.last().map_or(0.0, |(v, _)| *v)
}

/// `p`-quantile (0..=1) of `values` by nearest rank on the sorted values; 0 if empty.
pub fn quantile(values: &[f64], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let i = ((sorted.len() - 1) as f64 * p.clamp(0.0, 1.0)).round() as usize;
    sorted[i]
}

/// PSNR `10 log₁₀(peak² / MSE)` of `test` against `reference` (same length), in dB, with
/// `peak = max(reference)`; infinite if the MSE is 0, and 0 dB if the peak is 0 but the
/// images differ.
pub fn psnr_db(test: &[f64], reference: &[f64]) -> f64 {
    debug_assert_eq!(test.len(), reference.len());
    if test.is_empty() {
        return f64::INFINITY;
    }
    let peak = reference.iter().copied().fold(0.0f64, f64::max);
    let mse = test
        .iter()
        .zip(reference)
        .map(|(t, r)| (t - r) * (t - r))
        .sum::<f64>()
        / test.len() as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else if peak == 0.0 {
        0.0
    } else {
        10.0 * (peak * peak / mse).log10()
    }
}

/// How both images of a comparison are shown before their colours are compared: absolute
/// linear sRGB `c` → `v = c · exposure · white_balance` → the tone curve
/// `t = 1 − e^{−v}` per channel → display-linear sRGB in [0, 1] → XYZ relative to the display
/// white (D65, Y = 1) → CIELAB.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplayTransform {
    /// Per-channel scale `exposure · white_balance_c` on absolute linear sRGB.
    pub scale: DVec3,
}

impl DisplayTransform {
    /// The display of absolute linear sRGB with white point `white` (linear sRGB, e.g. the
    /// sun's) at `exposure` per unit of luminance: `scale_c = exposure · Y_white / white_c`.
    pub fn new(white: DVec3, exposure: f64) -> DisplayTransform {
        let y = luminance_of_linear_srgb(white);
        let scale = if white.min_element() > 0.0 && y.is_finite() {
            DVec3::splat(y) / white * exposure
        } else {
            DVec3::splat(exposure)
        };
        DisplayTransform { scale }
    }

    /// Display-linear sRGB in [0, 1] of absolute CIE XYZ `xyz`.
    pub fn display_linear_srgb(&self, xyz: DVec3) -> DVec3 {
        let rgb = crate::spectral::colour::xyz_to_linear_srgb(xyz) * self.scale;
        rgb.map(|v| if v > 0.0 { -(-v).exp_m1() } else { 0.0 })
    }

    /// CIELAB of absolute CIE XYZ `xyz` as displayed.
    pub fn lab(&self, xyz: DVec3) -> DVec3 {
        xyz_to_lab(crate::spectral::colour::linear_srgb_to_xyz(
            self.display_linear_srgb(xyz),
        ))
    }
}

/// Rec. 709 luminance `0.2126 R + 0.7152 G + 0.0722 B` of linear sRGB.
pub fn luminance_of_linear_srgb(rgb: DVec3) -> f64 {
    rgb.dot(DVec3::new(0.2126, 0.7152, 0.0722))
}

/// D65 white of the sRGB display, XYZ with Y = 1 (the XYZ of linear sRGB (1, 1, 1)).
pub fn d65_white() -> DVec3 {
    crate::spectral::colour::linear_srgb_to_xyz(DVec3::ONE)
}

/// CIELAB (CIE 1976) of XYZ relative to the D65 display white:
/// `L* = 116 f(Y/Yn) − 16`, `a* = 500 (f(X/Xn) − f(Y/Yn))`, `b* = 200 (f(Y/Yn) − f(Z/Zn))`,
/// `f(t) = t^{1/3}` above `(6/29)³`, else `t/(3 (6/29)²) + 4/29`.
pub fn xyz_to_lab(xyz: DVec3) -> DVec3 {
    let white = d65_white();
    let f = |t: f64| {
        const DELTA: f64 = 6.0 / 29.0;
        if t > DELTA * DELTA * DELTA {
            t.cbrt()
        } else {
            t / (3.0 * DELTA * DELTA) + 4.0 / 29.0
        }
    };
    let (fx, fy, fz) = (f(xyz.x / white.x), f(xyz.y / white.y), f(xyz.z / white.z));
    DVec3::new(116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz))
}

/// CIEDE2000 colour difference ΔE₀₀ of two CIELAB colours (k_L = k_C = k_H = 1), after
/// Sharma, Wu & Dalal (2005), "The CIEDE2000 color-difference formula: implementation notes,
/// supplementary test data, and mathematical observations":
/// `ΔE₀₀ = √((ΔL'/S_L)² + (ΔC'/S_C)² + (ΔH'/S_H)² + R_T (ΔC'/S_C)(ΔH'/S_H))`.
pub fn ciede2000(lab1: DVec3, lab2: DVec3) -> f64 {
    use std::f64::consts::PI;
    let (l1, a1, b1) = (lab1.x, lab1.y, lab1.z);
    let (l2, a2, b2) = (lab2.x, lab2.y, lab2.z);
    let c_mean = 0.5 * (a1.hypot(b1) + a2.hypot(b2));
    let c7 = c_mean.powi(7);
    let g = 0.5 * (1.0 - (c7 / (c7 + 25f64.powi(7))).sqrt());
    let (a1p, a2p) = ((1.0 + g) * a1, (1.0 + g) * a2);
    let (c1p, c2p) = (a1p.hypot(b1), a2p.hypot(b2));
    let hue = |b: f64, a: f64| {
        if a == 0.0 && b == 0.0 {
            0.0
        } else {
            let h = b.atan2(a);
            if h < 0.0 {
                h + 2.0 * PI
            } else {
                h
            }
        }
    };
    let (h1p, h2p) = (hue(b1, a1p), hue(b2, a2p));
    let dl = l2 - l1;
    let dc = c2p - c1p;
    let dh = if c1p * c2p == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d > PI {
            d - 2.0 * PI
        } else if d < -PI {
            d + 2.0 * PI
        } else {
            d
        }
    };
    let dh_big = 2.0 * (c1p * c2p).sqrt() * (0.5 * dh).sin();
    let l_mean = 0.5 * (l1 + l2);
    let cp_mean = 0.5 * (c1p + c2p);
    let hp_mean = if c1p * c2p == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= PI {
        0.5 * (h1p + h2p)
    } else if h1p + h2p < 2.0 * PI {
        0.5 * (h1p + h2p + 2.0 * PI)
    } else {
        0.5 * (h1p + h2p - 2.0 * PI)
    };
    let deg = PI / 180.0;
    let t = 1.0 - 0.17 * (hp_mean - 30.0 * deg).cos()
        + 0.24 * (2.0 * hp_mean).cos()
        + 0.32 * (3.0 * hp_mean + 6.0 * deg).cos()
        - 0.20 * (4.0 * hp_mean - 63.0 * deg).cos();
    let d_theta = 30.0 * deg * (-((hp_mean / deg - 275.0) / 25.0).powi(2)).exp();
    let cp7 = cp_mean.powi(7);
    let r_c = 2.0 * (cp7 / (cp7 + 25f64.powi(7))).sqrt();
    let l50 = (l_mean - 50.0) * (l_mean - 50.0);
    let s_l = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
    let s_c = 1.0 + 0.045 * cp_mean;
    let s_h = 1.0 + 0.015 * cp_mean * t;
    let r_t = -(2.0 * d_theta).sin() * r_c;
    let (ql, qc, qh) = (dl / s_l, dc / s_c, dh_big / s_h);
    (ql * ql + qc * qc + qh * qh + r_t * qc * qh)
        .max(0.0)
        .sqrt()
}

/// The errors of `test` against `reference` (absolute XYZ per pixel, in the same order,
/// same length as `classes`), shown with `display` for CIEDE2000; `reference_stderr_y` (the
/// standard error of each reference pixel's Y, if known) for the denoised RMS; `weights` (the
/// frame pixels each pixel stands for, if a sample; else 1 each).
pub fn image_errors(
    test: &[DVec3],
    reference: &[DVec3],
    classes: &[PixelClass],
    display: &DisplayTransform,
    reference_stderr_y: Option<&[f64]>,
    weights: Option<&[f64]>,
) -> ImageErrors {
    debug_assert!(test.len() == reference.len() && test.len() == classes.len());
    let weight = |i: usize| weights.map_or(1.0, |w| w[i]);
    let mut relative = Vec::new();
    let (mut excess_square_sum, mut sky_weight) = (0.0, 0.0);
    let (mut squares, mut de_sum, mut compared_weight) = (0.0, 0.0, 0.0);
    let mut compared = 0;
    let peak = compared_peak_y(reference, classes);
    for (i, ((t, r), class)) in test.iter().zip(reference).zip(classes).enumerate() {
        if !class.compared() {
            continue;
        }
        let w = weight(i);
        compared += 1;
        compared_weight += w;
        squares += w * (t.y - r.y) * (t.y - r.y);
        if *class == PixelClass::Sky && r.y > 0.0 && r.y > SKY_MIN_OF_PEAK * peak {
            let e = (t.y - r.y) / r.y;
            let s = reference_stderr_y.map_or(0.0, |s| s[i] / r.y);
            relative.push((e.abs(), w));
            excess_square_sum += w * (e * e - s * s);
            sky_weight += w;
        }
        de_sum += w * ciede2000(display.lab(*r), display.lab(*t));
    }
    let psnr_db = if compared == 0 || squares == 0.0 {
        f64::INFINITY
    } else if peak == 0.0 {
        0.0
    } else {
        10.0 * (peak * peak / (squares / compared_weight)).log10()
    };
    let sky_mean = |sum: f64| {
        if relative.is_empty() {
            0.0
        } else {
            sum / sky_weight
        }
    };
    ImageErrors {
        psnr_db,
        mean_rel_err: sky_mean(relative.iter().map(|(e, w)| e * w).sum()),
        p95_rel_err: weighted_quantile(&relative, 0.95),
        max_rel_err: relative.iter().map(|(e, _)| *e).fold(0.0, f64::max),
        mean_de2000: if compared == 0 {
            0.0
        } else {
            de_sum / compared_weight
        },
        rms_rel_err_denoised: sky_mean(excess_square_sum).max(0.0).sqrt(),
        compared_pixels: compared,
        sky_pixels: relative.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pairs and ΔE₀₀ from Sharma, Wu & Dalal (2005), Table 1 (pairs 1, 2, 3, 7, 8, 17, 25).
    #[test]
    fn ciede2000_matches_sharma_test_data() {
        let pairs = [
            ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
            ((50.0, 3.1571, -77.2803), (50.0, 0.0, -82.7485), 2.8615),
            ((50.0, 2.8361, -74.0200), (50.0, 0.0, -82.7485), 3.4412),
            ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
            ((50.0, -1.0, 2.0), (50.0, 0.0, 0.0), 2.3669),
            ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
            (
                (60.2574, -34.0099, 36.2677),
                (60.4626, -34.1751, 39.4387),
                1.2644,
            ),
        ];
        for ((l1, a1, b1), (l2, a2, b2), want) in pairs {
            let got = ciede2000(DVec3::new(l1, a1, b1), DVec3::new(l2, a2, b2));
            assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        }
        let lab = DVec3::new(40.0, 10.0, -20.0);
        assert_eq!(ciede2000(lab, lab), 0.0);
    }

    #[test]
    fn lab_of_the_white_is_100_0_0() {
        let lab = xyz_to_lab(d65_white());
        assert!((lab - DVec3::new(100.0, 0.0, 0.0)).abs().max_element() < 1e-9);
        assert_eq!(xyz_to_lab(DVec3::ZERO), DVec3::ZERO);
    }

    #[test]
    fn psnr_of_a_known_error() {
        // peak 2, MSE (0.02² + 0)/2 = 2e-4: 10 log10(4 / 2e-4) = 43.0103 dB.
        let got = psnr_db(&[2.02, 1.0], &[2.0, 1.0]);
        assert!((got - 10.0 * (2e4f64).log10()).abs() < 1e-9, "{got}");
        assert_eq!(psnr_db(&[1.0], &[1.0]), f64::INFINITY);
    }

    #[test]
    fn image_errors_over_the_classes() {
        let white = d65_white() * 0.5;
        let reference = vec![white, white, white * 2.0, DVec3::ZERO];
        let test = vec![white * 1.1, white * 0.9, white * 2.0, DVec3::X];
        let classes = [
            PixelClass::Sky,
            PixelClass::Sky,
            PixelClass::Ground,
            PixelClass::Space,
        ];
        let display = DisplayTransform::new(DVec3::ONE, 1.0);
        let e = image_errors(&test, &reference, &classes, &display, None, None);
        assert!((e.rms_rel_err_denoised - 0.1).abs() < 1e-12);
        let noisy = [0.05, 0.05, 0.0, 0.0].map(|s| s * white.y);
        let d = image_errors(&test, &reference, &classes, &display, Some(&noisy), None);
        assert!((d.rms_rel_err_denoised - (0.01f64 - 0.0025).sqrt()).abs() < 1e-12);
        assert_eq!((e.compared_pixels, e.sky_pixels), (3, 2));
        assert!((e.mean_rel_err - 0.1).abs() < 1e-12);
        assert!((e.max_rel_err - 0.1).abs() < 1e-12);
        // peak 1, MSE 2·0.05²/3.
        let psnr = 10.0 * (1.0f64 / (2.0 * 0.0025 / 3.0)).log10();
        assert!((e.psnr_db - psnr).abs() < 1e-9);
        assert!(e.mean_de2000 > 0.0);
        // A sky pixel a million times dimmer than the peak is left out of the relative errors.
        let mut dim = reference.clone();
        dim[1] = white * 1e-7;
        let d = image_errors(&test, &dim, &classes, &display, None, None);
        assert_eq!(d.sky_pixels, 1);
        assert!((d.mean_rel_err - 0.1).abs() < 1e-12);
        let same = image_errors(&reference, &reference, &classes, &display, None, None);
        assert_eq!(same.mean_de2000, 0.0);
        assert_eq!(same.psnr_db, f64::INFINITY);
        // Weights as repeated pixels: the first sky pixel standing for three.
        let weights = [3.0, 1.0, 1.0, 1.0];
        let w = image_errors(&test, &reference, &classes, &display, None, Some(&weights));
        let repeated = image_errors(
            &[test[0], test[0], test[0], test[1], test[2], test[3]],
            &[
                reference[0],
                reference[0],
                reference[0],
                reference[1],
                reference[2],
                reference[3],
            ],
            &[
                classes[0], classes[0], classes[0], classes[1], classes[2], classes[3],
            ],
            &display,
            None,
            None,
        );
        assert!((w.psnr_db - repeated.psnr_db).abs() < 1e-9);
        assert!((w.mean_rel_err - repeated.mean_rel_err).abs() < 1e-12);
        assert!((w.mean_de2000 - repeated.mean_de2000).abs() < 1e-12);
        assert_eq!(weighted_quantile(&[(1.0, 1.0), (2.0, 3.0)], 0.5), 2.0);
        assert_eq!(weighted_quantile(&[(1.0, 3.0), (2.0, 1.0)], 0.5), 1.0);
    }
}

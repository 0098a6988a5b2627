//! Measured spectra embedded in the crate: the ASTM G-173 extraterrestrial solar spectrum and
//! the ozone absorption cross-section (360–830 nm every 10 nm, as in Bruneton's 2017 demo), and
//! the CIE 1931 2° colour matching functions (360–830 nm every 5 nm).

use std::sync::OnceLock;

const EARTH_SPECTRA_CSV: &str = include_str!("../../data/earth_spectra.csv");
const CIE_1931_CSV: &str = include_str!("../../data/cie1931_2deg_5nm.csv");

/// XYZ → linear sRGB (D65) matrix, row-major.
pub const XYZ_TO_LINEAR_SRGB: [[f64; 3]; 3] = [
    [3.2406, -1.5372, -0.4986],
    [-0.9689, 1.8758, 0.0415],
    [0.0557, -0.2040, 1.0570],
];

/// Maximum luminous efficacy in lm W⁻¹ (luminance = 683 · ∫ ȳ(λ) L(λ) dλ).
pub const MAX_LUMINOUS_EFFICACY: f64 = 683.0;

/// A sampled function of wavelength (nm), linearly interpolated, clamped at the ends.
#[derive(Clone, Debug)]
pub struct Spectrum {
    pub wavelengths_nm: Vec<f64>,
    pub values: Vec<f64>,
}

impl Spectrum {
    /// Linear interpolation at `lambda_nm`; the end values hold outside the sampled range.
    pub fn at(&self, lambda_nm: f64) -> f64 {
        interpolate(&self.wavelengths_nm, &self.values, lambda_nm)
    }
}

/// Linear interpolation of `(xs, ys)` at `x`, clamped to the end values (Bruneton's
/// `Interpolate`). `xs` must be increasing. NaN `x` gives the first value.
pub fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    debug_assert_eq!(xs.len(), ys.len());
    if xs.is_empty() {
        return 0.0;
    }
    if x.is_nan() || x <= xs[0] {
        return ys[0];
    }
    for i in 0..xs.len() - 1 {
        if x < xs[i + 1] {
            let t = (x - xs[i]) / (xs[i + 1] - xs[i]);
            return ys[i] + t * (ys[i + 1] - ys[i]);
        }
    }
    ys[ys.len() - 1]
}

fn parse_columns(csv: &str) -> Vec<Vec<f64>> {
    let mut columns: Vec<Vec<f64>> = Vec::new();
    for line in csv.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        for (i, field) in line.split(',').enumerate() {
            if columns.len() <= i {
                columns.push(Vec::new());
            }
            // The data files are part of the crate and tested; a parse failure is a build bug.
            columns[i].push(
                field
                    .trim()
                    .parse()
                    .expect("embedded spectrum data is numeric"),
            );
        }
    }
    columns
}

struct EarthSpectra {
    solar: Spectrum,
    ozone: Spectrum,
}

fn earth_spectra() -> &'static EarthSpectra {
    static DATA: OnceLock<EarthSpectra> = OnceLock::new();
    DATA.get_or_init(|| {
        let c = parse_columns(EARTH_SPECTRA_CSV);
        EarthSpectra {
            solar: Spectrum {
                wavelengths_nm: c[0].clone(),
                values: c[1].clone(),
            },
            ozone: Spectrum {
                wavelengths_nm: c[0].clone(),
                values: c[2].clone(),
            },
        }
    })
}

/// The 48 wavelengths (nm) of the spectral Earth model: 360, 370, …, 830.
pub fn earth_wavelengths_nm() -> &'static [f64] {
    &earth_spectra().solar.wavelengths_nm
}

/// ASTM G-173 extraterrestrial solar spectral irradiance in W m⁻² nm⁻¹.
pub fn solar_irradiance() -> &'static Spectrum {
    &earth_spectra().solar
}

/// Ozone absorption cross-section in m² (233 K).
pub fn ozone_cross_section_m2() -> &'static Spectrum {
    &earth_spectra().ozone
}

/// CIE 1931 2° colour matching functions x̄, ȳ, z̄ (dimensionless), 360–830 nm every 5 nm.
pub struct ColourMatchingFunctions {
    pub wavelengths_nm: Vec<f64>,
    pub x_bar: Vec<f64>,
    pub y_bar: Vec<f64>,
    pub z_bar: Vec<f64>,
}

impl ColourMatchingFunctions {
    /// (x̄, ȳ, z̄) at `lambda_nm`, linearly interpolated; 0 outside 360–830 nm.
    pub fn at(&self, lambda_nm: f64) -> [f64; 3] {
        let first = self.wavelengths_nm[0];
        let last = self.wavelengths_nm[self.wavelengths_nm.len() - 1];
        if !(first..=last).contains(&lambda_nm) {
            return [0.0; 3];
        }
        [
            interpolate(&self.wavelengths_nm, &self.x_bar, lambda_nm),
            interpolate(&self.wavelengths_nm, &self.y_bar, lambda_nm),
            interpolate(&self.wavelengths_nm, &self.z_bar, lambda_nm),
        ]
    }
}

/// The CIE 1931 2° standard observer.
pub fn cie_1931() -> &'static ColourMatchingFunctions {
    static DATA: OnceLock<ColourMatchingFunctions> = OnceLock::new();
    DATA.get_or_init(|| {
        let mut c = parse_columns(CIE_1931_CSV).into_iter();
        ColourMatchingFunctions {
            wavelengths_nm: c.next().unwrap_or_default(),
            x_bar: c.next().unwrap_or_default(),
            y_bar: c.next().unwrap_or_default(),
            z_bar: c.next().unwrap_or_default(),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_tables_have_the_published_shape() {
        let w = earth_wavelengths_nm();
        assert_eq!(w.len(), 48);
        assert_eq!(w[0], 360.0);
        assert_eq!(w[47], 830.0);
        // Values quoted by issue 2 (Bruneton 2017 demo) at the RGB wavelengths.
        assert_eq!(solar_irradiance().at(680.0), 1.474);
        assert_eq!(solar_irradiance().at(550.0), 1.8504);
        assert_eq!(solar_irradiance().at(440.0), 1.91198);
        let cmf = cie_1931();
        assert_eq!(cmf.wavelengths_nm.len(), 95);
        // ȳ peaks at 555 nm with value 1 (CIE definition).
        let peak = cmf.y_bar.iter().cloned().fold(0.0, f64::max);
        assert!((peak - 1.0).abs() < 1e-3, "{peak}");
        assert_eq!(cmf.at(900.0), [0.0; 3]);
    }

    #[test]
    fn interpolation_clamps_and_is_linear() {
        let xs = [1.0, 2.0, 4.0];
        let ys = [10.0, 20.0, 0.0];
        assert_eq!(interpolate(&xs, &ys, 0.0), 10.0);
        assert_eq!(interpolate(&xs, &ys, 1.5), 15.0);
        assert_eq!(interpolate(&xs, &ys, 3.0), 10.0);
        assert_eq!(interpolate(&xs, &ys, 9.0), 0.0);
        assert_eq!(interpolate(&xs, &ys, f64::NAN), 10.0);
    }
}

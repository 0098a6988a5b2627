//! The physical description of a planet's atmosphere: radii, constituents (Rayleigh, Mie,
//! absorbing ozone-like gas) with their density profiles and spectral coefficients, the sun,
//! and the ground albedo. [`Atmosphere`] is spectral and user-facing (TOML, presets);
//! [`BandAtmosphere`] is the same atmosphere sampled at three wavelength bands, in the units
//! the integrators use (km, km⁻¹).

pub mod phase;
pub mod presets;
pub mod profile;
pub mod scene;
pub mod spectra;
pub mod stress;

use glam::DVec3;
use serde::{Deserialize, Serialize};

pub use phase::{cornette_shanks_phase, rayleigh_phase};
pub use profile::{DensityProfile, DensityProfileLayer};
pub use scene::Scene;

/// The wavelengths (nm) of the RGB mode: red, green, blue.
pub const RGB_WAVELENGTHS_NM: [f64; 3] = [680.0, 550.0, 440.0];

/// Errors from building, validating or reading an atmosphere.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum AtmosphereError {
    #[error("top_radius_km ({top}) must be greater than bottom_radius_km ({bottom})")]
    RadiiOrder { bottom: f64, top: f64 },
    #[error("{field} must be a finite positive number, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    #[error("{field} must lie in {range}, got {value}")]
    OutOfRange {
        field: &'static str,
        range: &'static str,
        value: f64,
    },
    #[error("{field}[{index}] = {value} must be finite and non-negative")]
    BadCoefficient {
        field: &'static str,
        index: usize,
        value: f64,
    },
    #[error(
        "mie_extinction_per_m[{index}] = {extinction} is smaller than mie_scattering_per_m[{index}] = \
         {scattering}: aerosols cannot scatter more light than they remove"
    )]
    MieAlbedoAboveOne {
        index: usize,
        scattering: f64,
        extinction: f64,
    },
    #[error("spectral array {field} has {got} entries, but there are {expected} wavelengths")]
    SpectrumLength {
        field: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("wavelengths_nm must be non-empty, positive, finite and strictly increasing")]
    Wavelengths,
    #[error("{field}: {reason}")]
    Profile { field: &'static str, reason: String },
    #[error("unknown atmosphere preset '{0}' (known: {known})", known = presets::PRESET_NAMES.join(", "))]
    UnknownPreset(String),
    #[error("cannot read scene file {path}: {reason}")]
    Io { path: String, reason: String },
    #[error("invalid scene TOML: {0}")]
    Toml(String),
}

/// Per-wavelength coefficients of an atmosphere. All arrays have one entry per wavelength.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectralCoefficients {
    pub wavelengths_nm: Vec<f64>,
    /// Solar spectral irradiance at the top of the atmosphere, W m⁻² nm⁻¹.
    pub solar_irradiance_w_m2_nm: Vec<f64>,
    /// Rayleigh scattering (= extinction) coefficient at density 1, m⁻¹.
    pub rayleigh_scattering_per_m: Vec<f64>,
    /// Mie scattering coefficient at density 1, m⁻¹.
    pub mie_scattering_per_m: Vec<f64>,
    /// Mie extinction (scattering + absorption) coefficient at density 1, m⁻¹.
    pub mie_extinction_per_m: Vec<f64>,
    /// Absorption (e.g. ozone) extinction coefficient at density 1, m⁻¹.
    pub absorption_extinction_per_m: Vec<f64>,
    /// Lambertian ground albedo, in [0, 1].
    pub ground_albedo: Vec<f64>,
}

/// A spherical planet's atmosphere, spectral. Lengths in km, angles in radians or cosines.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Atmosphere {
    pub name: String,
    /// Planet radius (the ground), km.
    pub bottom_radius_km: f64,
    /// Radius of the top of the atmosphere, km.
    pub top_radius_km: f64,
    /// Angular radius of the sun disc, rad.
    pub sun_angular_radius_rad: f64,
    /// Cosine of the largest sun zenith angle the scattering tables cover.
    pub mu_s_min: f64,
    /// Cornette–Shanks asymmetry parameter g of the aerosols, in (−1, 1).
    pub mie_phase_g: f64,
    pub rayleigh_density: DensityProfile,
    pub mie_density: DensityProfile,
    pub absorption_density: DensityProfile,
    pub spectrum: SpectralCoefficients,
}

impl Atmosphere {
    /// A preset by name (`earth`, `mars`, `dense-haze`, …), see [`presets`].
    pub fn preset(name: &str) -> Result<Atmosphere, AtmosphereError> {
        presets::by_name(name)
    }

    /// Checks every parameter; the integrators assume a validated atmosphere.
    pub fn validate(&self) -> Result<(), AtmosphereError> {
        positive("bottom_radius_km", self.bottom_radius_km)?;
        positive("top_radius_km", self.top_radius_km)?;
        if self.top_radius_km <= self.bottom_radius_km {
            return Err(AtmosphereError::RadiiOrder {
                bottom: self.bottom_radius_km,
                top: self.top_radius_km,
            });
        }
        // Below ~1 m the f32 mappings lose all resolution across the atmosphere.
        if self.top_radius_km - self.bottom_radius_km < 1e-3 {
            return Err(AtmosphereError::OutOfRange {
                field: "top_radius_km - bottom_radius_km",
                range: "[0.001, inf) km",
                value: self.top_radius_km - self.bottom_radius_km,
            });
        }
        if self.bottom_radius_km > 1e7 || self.top_radius_km > 1e7 {
            return Err(AtmosphereError::OutOfRange {
                field: "top_radius_km",
                range: "(0, 1e7] km",
                value: self.top_radius_km,
            });
        }
        in_range(
            "sun_angular_radius_rad",
            "(0, 0.5]",
            self.sun_angular_radius_rad,
            |x| x > 0.0 && x <= 0.5,
        )?;
        in_range("mu_s_min", "[-1, 0.5]", self.mu_s_min, |x| {
            (-1.0..=0.5).contains(&x)
        })?;
        in_range("mie_phase_g", "(-1, 1)", self.mie_phase_g, |g| {
            g > -1.0 && g < 1.0
        })?;
        for (field, profile) in [
            ("rayleigh_density", &self.rayleigh_density),
            ("mie_density", &self.mie_density),
            ("absorption_density", &self.absorption_density),
        ] {
            profile
                .validate()
                .map_err(|reason| AtmosphereError::Profile { field, reason })?;
        }
        let s = &self.spectrum;
        let n = s.wavelengths_nm.len();
        if n == 0
            || s.wavelengths_nm.iter().any(|w| !w.is_finite() || *w <= 0.0)
            || s.wavelengths_nm.windows(2).any(|w| w[1] <= w[0])
        {
            return Err(AtmosphereError::Wavelengths);
        }
        for (field, values) in [
            ("solar_irradiance_w_m2_nm", &s.solar_irradiance_w_m2_nm),
            ("rayleigh_scattering_per_m", &s.rayleigh_scattering_per_m),
            ("mie_scattering_per_m", &s.mie_scattering_per_m),
            ("mie_extinction_per_m", &s.mie_extinction_per_m),
            (
                "absorption_extinction_per_m",
                &s.absorption_extinction_per_m,
            ),
            ("ground_albedo", &s.ground_albedo),
        ] {
            if values.len() != n {
                return Err(AtmosphereError::SpectrumLength {
                    field,
                    expected: n,
                    got: values.len(),
                });
            }
            if let Some(index) = values.iter().position(|v| !v.is_finite() || *v < 0.0) {
                return Err(AtmosphereError::BadCoefficient {
                    field,
                    index,
                    value: values[index],
                });
            }
        }
        // The tables are f32 (radiance up to ~1e38): 1e9 W m⁻² nm⁻¹, ~5e8 times the Sun seen
        // from the Earth, keeps every table value finite even for a tiny sun disc (its
        // radiance is E/(π α²)).
        const MAX_SOLAR_IRRADIANCE: f64 = 1e9;
        if let Some(index) = s
            .solar_irradiance_w_m2_nm
            .iter()
            .position(|e| *e > MAX_SOLAR_IRRADIANCE)
        {
            return Err(AtmosphereError::OutOfRange {
                field: "solar_irradiance_w_m2_nm",
                range: "[0, 1e9] W m⁻² nm⁻¹",
                value: s.solar_irradiance_w_m2_nm[index],
            });
        }
        // Coefficients above 1 m⁻¹ (visibility of a few metres) are outside what the
        // tables can resolve; they are almost always a unit mistake (km⁻¹ given as m⁻¹).
        for (field, values) in [
            ("rayleigh_scattering_per_m", &s.rayleigh_scattering_per_m),
            ("mie_extinction_per_m", &s.mie_extinction_per_m),
            (
                "absorption_extinction_per_m",
                &s.absorption_extinction_per_m,
            ),
        ] {
            if let Some(index) = values.iter().position(|v| *v > 1.0) {
                return Err(AtmosphereError::OutOfRange {
                    field,
                    range: "[0, 1] m⁻¹",
                    value: values[index],
                });
            }
        }
        for i in 0..n {
            // Allow rounding noise in the albedo = scattering / extinction ratio.
            if s.mie_scattering_per_m[i] > s.mie_extinction_per_m[i] * (1.0 + 1e-9) {
                return Err(AtmosphereError::MieAlbedoAboveOne {
                    index: i,
                    scattering: s.mie_scattering_per_m[i],
                    extinction: s.mie_extinction_per_m[i],
                });
            }
            if s.ground_albedo[i] > 1.0 {
                return Err(AtmosphereError::OutOfRange {
                    field: "ground_albedo",
                    range: "[0, 1]",
                    value: s.ground_albedo[i],
                });
            }
        }
        Ok(())
    }

    /// This atmosphere sampled at three wavelengths (linear interpolation of every spectral
    /// coefficient, clamped at the ends of the sampled range), in km units.
    pub fn bands(&self, wavelengths_nm: [f64; 3]) -> BandAtmosphere {
        let s = &self.spectrum;
        let at = |values: &[f64]| {
            DVec3::from_array(
                wavelengths_nm.map(|w| spectra::interpolate(&s.wavelengths_nm, values, w)),
            )
        };
        const PER_M_TO_PER_KM: f64 = 1000.0;
        let rayleigh = if self.rayleigh_density.is_zero_below(self.thickness_km()) {
            DVec3::ZERO
        } else {
            at(&s.rayleigh_scattering_per_m) * PER_M_TO_PER_KM
        };
        let (mie_sca, mie_ext) = if self.mie_density.is_zero_below(self.thickness_km()) {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            (
                at(&s.mie_scattering_per_m) * PER_M_TO_PER_KM,
                at(&s.mie_extinction_per_m) * PER_M_TO_PER_KM,
            )
        };
        let absorption = if self.absorption_density.is_zero_below(self.thickness_km()) {
            DVec3::ZERO
        } else {
            at(&s.absorption_extinction_per_m) * PER_M_TO_PER_KM
        };
        BandAtmosphere {
            wavelengths_nm,
            bottom_radius_km: self.bottom_radius_km,
            top_radius_km: self.top_radius_km,
            sun_angular_radius_rad: self.sun_angular_radius_rad,
            mu_s_min: self.mu_s_min,
            mie_phase_g: self.mie_phase_g,
            rayleigh_density: self.rayleigh_density.clone(),
            mie_density: self.mie_density.clone(),
            absorption_density: self.absorption_density.clone(),
            solar_irradiance: at(&s.solar_irradiance_w_m2_nm),
            rayleigh_scattering_per_km: rayleigh,
            mie_scattering_per_km: mie_sca,
            mie_extinction_per_km: mie_ext,
            absorption_extinction_per_km: absorption,
            ground_albedo: at(&s.ground_albedo),
        }
    }

    /// The RGB mode: [`Atmosphere::bands`] at 680, 550 and 440 nm.
    pub fn rgb(&self) -> BandAtmosphere {
        self.bands(RGB_WAVELENGTHS_NM)
    }

    /// `top_radius_km - bottom_radius_km`.
    pub fn thickness_km(&self) -> f64 {
        self.top_radius_km - self.bottom_radius_km
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), AtmosphereError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(AtmosphereError::NotPositive { field, value })
    }
}

fn in_range(
    field: &'static str,
    range: &'static str,
    value: f64,
    ok: impl Fn(f64) -> bool,
) -> Result<(), AtmosphereError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(AtmosphereError::OutOfRange {
            field,
            range,
            value,
        })
    }
}

/// An atmosphere at three wavelength bands, ready for integration. Lengths in km,
/// coefficients in km⁻¹. A constituent whose profile is zero has zero coefficients, so the
/// integrators skip it.
#[derive(Clone, Debug, PartialEq)]
pub struct BandAtmosphere {
    pub wavelengths_nm: [f64; 3],
    pub bottom_radius_km: f64,
    pub top_radius_km: f64,
    pub sun_angular_radius_rad: f64,
    pub mu_s_min: f64,
    pub mie_phase_g: f64,
    pub rayleigh_density: DensityProfile,
    pub mie_density: DensityProfile,
    pub absorption_density: DensityProfile,
    /// W m⁻² nm⁻¹ per band.
    pub solar_irradiance: DVec3,
    pub rayleigh_scattering_per_km: DVec3,
    pub mie_scattering_per_km: DVec3,
    pub mie_extinction_per_km: DVec3,
    pub absorption_extinction_per_km: DVec3,
    pub ground_albedo: DVec3,
}

impl BandAtmosphere {
    pub fn has_rayleigh(&self) -> bool {
        self.rayleigh_scattering_per_km != DVec3::ZERO
    }
    pub fn has_mie(&self) -> bool {
        self.mie_extinction_per_km != DVec3::ZERO || self.mie_scattering_per_km != DVec3::ZERO
    }
    pub fn has_mie_scattering(&self) -> bool {
        self.mie_scattering_per_km != DVec3::ZERO
    }
    pub fn has_absorption(&self) -> bool {
        self.absorption_extinction_per_km != DVec3::ZERO
    }

    /// `H = sqrt(top² − bottom²)`: distance to the top boundary along the horizon ray
    /// from the ground, km.
    #[inline]
    pub fn horizon_distance_km(&self) -> f64 {
        (self.top_radius_km * self.top_radius_km - self.bottom_radius_km * self.bottom_radius_km)
            .sqrt()
    }

    /// Feeds every parameter, bit for bit, into `hash` (used to key table files).
    pub fn hash_into(&self, hash: &mut crate::hash::Fnv64) {
        for w in self.wavelengths_nm {
            hash.f64(w);
        }
        for x in [
            self.bottom_radius_km,
            self.top_radius_km,
            self.sun_angular_radius_rad,
            self.mu_s_min,
            self.mie_phase_g,
        ] {
            hash.f64(x);
        }
        for p in [
            &self.rayleigh_density,
            &self.mie_density,
            &self.absorption_density,
        ] {
            hash.u64(p.layers.len() as u64);
            for l in &p.layers {
                for x in [
                    l.width_km,
                    l.exp_term,
                    l.exp_scale_per_km,
                    l.linear_term_per_km,
                    l.constant_term,
                ] {
                    hash.f64(x);
                }
            }
        }
        for v in [
            self.solar_irradiance,
            self.rayleigh_scattering_per_km,
            self.mie_scattering_per_km,
            self.mie_extinction_per_km,
            self.absorption_extinction_per_km,
            self.ground_albedo,
        ] {
            for x in v.to_array() {
                hash.f64(x);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn earth_rgb_matches_the_published_coefficients() {
        // Expected values: issue 2, quoting Bruneton 2017's demo (per metre).
        let e = Atmosphere::preset("earth").unwrap().rgb();
        let per_m = |v: DVec3| v / 1000.0;
        let ray = per_m(e.rayleigh_scattering_per_km);
        for (got, want) in ray
            .to_array()
            .iter()
            .zip([5.8023e-6, 1.35578e-5, 3.3100e-5])
        {
            assert!(rel(*got, want) < 1e-4, "rayleigh {got} vs {want}");
        }
        for got in per_m(e.mie_scattering_per_km).to_array() {
            assert!(rel(got, 3.996e-6) < 1e-9);
        }
        for got in per_m(e.mie_extinction_per_km).to_array() {
            assert!(rel(got, 4.44e-6) < 1e-9);
        }
        let oz = per_m(e.absorption_extinction_per_km);
        for (got, want) in oz.to_array().iter().zip([6.4972e-7, 1.8809e-6, 8.5017e-8]) {
            assert!(rel(*got, want) < 1e-4, "ozone {got} vs {want}");
        }
        for (got, want) in e
            .solar_irradiance
            .to_array()
            .iter()
            .zip([1.474, 1.8504, 1.91198])
        {
            assert!(rel(*got, want) < 1e-9);
        }
        assert_eq!(e.ground_albedo, DVec3::splat(0.1));
        assert_eq!(e.bottom_radius_km, 6360.0);
        assert_eq!(e.top_radius_km, 6420.0);
        assert_eq!(e.mie_phase_g, 0.8);
        assert!(rel(e.sun_angular_radius_rad, 0.004675) < 1e-12);
        // Bruneton's demo has cos 102°; the preset covers the sun down to −18° (see
        // `presets::EARTH_MU_S_MIN_DEGREES`).
        assert!(rel(e.mu_s_min, (108.0f64).to_radians().cos()) < 1e-12);
        assert!((e.rayleigh_density.density(8.0) - (-1.0f64).exp()).abs() < 1e-12);
        assert!((e.mie_density.density(1.2) - (-1.0f64).exp()).abs() < 1e-12);
        assert!((e.absorption_density.density(25.0) - 1.0).abs() < 1e-12);
        assert_eq!(e.absorption_density.density(10.0), 0.0);
        assert_eq!(e.absorption_density.density(40.0), 0.0);
    }

    #[test]
    fn validation_rejects_nonsense() {
        let good = Atmosphere::preset("earth").unwrap();
        good.validate().unwrap();
        let check = |f: &dyn Fn(&mut Atmosphere)| {
            let mut a = good.clone();
            f(&mut a);
            a.validate().unwrap_err()
        };
        assert!(matches!(
            check(&|a| a.top_radius_km = 6000.0),
            AtmosphereError::RadiiOrder { .. }
        ));
        assert!(matches!(
            check(&|a| a.bottom_radius_km = f64::NAN),
            AtmosphereError::NotPositive { .. }
        ));
        assert!(matches!(
            check(&|a| a.mie_phase_g = 1.0),
            AtmosphereError::OutOfRange { .. }
        ));
        assert!(matches!(
            check(&|a| a.mie_phase_g = -1.5),
            AtmosphereError::OutOfRange { .. }
        ));
        assert!(matches!(
            check(&|a| a.spectrum.rayleigh_scattering_per_m[3] = -1e-6),
            AtmosphereError::BadCoefficient { index: 3, .. }
        ));
        assert!(matches!(
            check(&|a| a.spectrum.mie_scattering_per_m[0] = 1e-5),
            AtmosphereError::MieAlbedoAboveOne { index: 0, .. }
        ));
        assert!(matches!(
            check(&|a| a.spectrum.ground_albedo.pop().map(drop).unwrap_or(())),
            AtmosphereError::SpectrumLength { .. }
        ));
        assert!(matches!(
            check(&|a| a.spectrum.ground_albedo[0] = 1.5),
            AtmosphereError::OutOfRange { .. }
        ));
        assert!(matches!(
            check(&|a| a.mie_density.layers.clear()),
            AtmosphereError::Profile { .. }
        ));
        assert!(matches!(
            check(&|a| a.spectrum.wavelengths_nm[1] = 100.0),
            AtmosphereError::Wavelengths
        ));
        assert!(matches!(
            check(&|a| a.spectrum.mie_extinction_per_m[0] = 5.0),
            AtmosphereError::OutOfRange { .. }
        ));
    }

    #[test]
    fn absent_constituents_have_zero_coefficients() {
        let mut a = Atmosphere::preset("earth").unwrap();
        a.absorption_density = DensityProfile::zero();
        a.mie_density = DensityProfile::zero();
        let b = a.rgb();
        assert!(!b.has_absorption());
        assert!(!b.has_mie());
        assert!(b.has_rayleigh());
    }
}

//! Named atmospheres. `earth` reproduces the parameters of Bruneton's 2017 demo exactly.

use super::profile::DensityProfile;
use super::spectra::{earth_wavelengths_nm, interpolate, ozone_cross_section_m2, solar_irradiance};
use super::{Atmosphere, AtmosphereError, SpectralCoefficients};

/// Names accepted by [`by_name`].
pub const PRESET_NAMES: &[&str] = &["earth", "mars", "dense-haze"];

/// A preset by name.
pub fn by_name(name: &str) -> Result<Atmosphere, AtmosphereError> {
    match name {
        "earth" => Ok(earth()),
        "mars" => Ok(mars()),
        "dense-haze" => Ok(dense_haze()),
        other => Err(AtmosphereError::UnknownPreset(other.to_string())),
    }
}

/// Rayleigh scattering of air: `β_R(λ) = 1.24062e-6 m⁻¹ · (λ / 1 µm)⁻⁴`.
const EARTH_RAYLEIGH_AT_1_UM_PER_M: f64 = 1.24062e-6;
/// Mie extinction at the ground (Ångström exponent 0, so at every λ), m⁻¹.
const EARTH_MIE_EXTINCTION_PER_M: f64 = 4.44e-6;
const EARTH_MIE_SINGLE_SCATTERING_ALBEDO: f64 = 0.9;
/// 300 Dobson units spread over a 15 km-wide tent: 300 · 2.687e20 m⁻² / 15 000 m.
const EARTH_MAX_OZONE_NUMBER_DENSITY_PER_M3: f64 = 300.0 * 2.687e20 / 15000.0;

/// The lowest sun the Earth tables cover, as a sun zenith angle in degrees: 108°, the sun 18°
/// below the horizon, where astronomical twilight ends: Bruneton's demo stops at 102° (−12°),
/// where the sky is still bright enough that its clamp shows (docs/ARCHITECTURE.md,
/// § Atmosphere). Below 108° the sky keeps its value at 108°.
pub const EARTH_MU_S_MIN_DEGREES: f64 = 108.0;

/// The Earth of Bruneton's 2017 demo, spectral (360–830 nm every 10 nm), with `mu_s_min` =
/// cos 108° instead of his cos 102° ([`EARTH_MU_S_MIN_DEGREES`]).
pub fn earth() -> Atmosphere {
    let wavelengths: Vec<f64> = earth_wavelengths_nm().to_vec();
    let n = wavelengths.len();
    let rayleigh = wavelengths
        .iter()
        .map(|w| EARTH_RAYLEIGH_AT_1_UM_PER_M / (w / 1000.0).powi(4))
        .collect();
    let ozone = ozone_cross_section_m2()
        .values
        .iter()
        .map(|sigma| sigma * EARTH_MAX_OZONE_NUMBER_DENSITY_PER_M3)
        .collect();
    Atmosphere {
        name: "earth".into(),
        bottom_radius_km: 6360.0,
        top_radius_km: 6420.0,
        sun_angular_radius_rad: 0.00935 / 2.0,
        mu_s_min: EARTH_MU_S_MIN_DEGREES.to_radians().cos(),
        mie_phase_g: 0.8,
        rayleigh_density: DensityProfile::exponential(8.0),
        mie_density: DensityProfile::exponential(1.2),
        absorption_density: DensityProfile::tent(10.0, 25.0, 40.0),
        spectrum: SpectralCoefficients {
            solar_irradiance_w_m2_nm: solar_irradiance().values.clone(),
            rayleigh_scattering_per_m: rayleigh,
            mie_scattering_per_m: vec![
                EARTH_MIE_EXTINCTION_PER_M
                    * EARTH_MIE_SINGLE_SCATTERING_ALBEDO;
                n
            ],
            mie_extinction_per_m: vec![EARTH_MIE_EXTINCTION_PER_M; n],
            absorption_extinction_per_m: ozone,
            ground_albedo: vec![0.1; n],
            wavelengths_nm: wavelengths,
        },
    }
}

/// Visibility at the ground of the `dense-haze` preset, km (Koschmieder: V = 3.912 / β_ext).
pub const DENSE_HAZE_VISIBILITY_KM: f64 = 3.0;

/// The Earth with its aerosols scaled so that the ground visibility at 550 nm is
/// [`DENSE_HAZE_VISIBILITY_KM`] (Koschmieder's law, 2 % contrast): a factor of about 290 on
/// Mie scattering and extinction. Needs many scattering orders.
pub fn dense_haze() -> Atmosphere {
    let mut a = earth();
    a.name = "dense-haze".into();
    let w = &a.spectrum.wavelengths_nm;
    let rayleigh_550 = interpolate(w, &a.spectrum.rayleigh_scattering_per_m, 550.0);
    let mie_550 = interpolate(w, &a.spectrum.mie_extinction_per_m, 550.0);
    let wanted_extinction_per_m = 3.912 / (DENSE_HAZE_VISIBILITY_KM * 1000.0);
    let scale = (wanted_extinction_per_m - rayleigh_550) / mie_550;
    for v in a
        .spectrum
        .mie_scattering_per_m
        .iter_mut()
        .chain(a.spectrum.mie_extinction_per_m.iter_mut())
    {
        *v *= scale;
    }
    a
}

/// A Mars-like planet. Magnitudes from the literature, not fitted: CO₂ Rayleigh scattering
/// ≈ 2.6e-7 m⁻¹ at 550 nm at the surface (610 Pa, 210 K, cross-section ≈ 2.3× air's),
/// scale height 11.1 km; dust of vertical optical depth ≈ 0.5 with scale height 11 km,
/// single-scattering albedo falling from 0.97 in the red to 0.65 in the violet (dust
/// absorbs blue: the butterscotch sky), g = 0.7; solar irradiance scaled by 1/1.524²;
/// a reddish ground of albedo 0.08–0.33.
pub fn mars() -> Atmosphere {
    let wavelengths: Vec<f64> = earth_wavelengths_nm().to_vec();
    let table = |points: &[(f64, f64)]| -> Vec<f64> {
        let (xs, ys): (Vec<f64>, Vec<f64>) = points.iter().cloned().unzip();
        wavelengths
            .iter()
            .map(|w| interpolate(&xs, &ys, *w))
            .collect()
    };
    let distance_au: f64 = 1.524;
    let dust_extinction_per_m = 0.5 / 11_000.0;
    let dust_albedo = table(&[
        (400.0, 0.65),
        (450.0, 0.78),
        (500.0, 0.88),
        (550.0, 0.93),
        (600.0, 0.96),
        (700.0, 0.975),
        (830.0, 0.98),
    ]);
    Atmosphere {
        name: "mars".into(),
        bottom_radius_km: 3389.5,
        top_radius_km: 3389.5 + 100.0,
        sun_angular_radius_rad: 0.00935 / 2.0 / distance_au,
        mu_s_min: 102.0f64.to_radians().cos(),
        mie_phase_g: 0.7,
        rayleigh_density: DensityProfile::exponential(11.1),
        mie_density: DensityProfile::exponential(11.0),
        absorption_density: DensityProfile::zero(),
        spectrum: SpectralCoefficients {
            solar_irradiance_w_m2_nm: solar_irradiance()
                .values
                .iter()
                .map(|e| e / (distance_au * distance_au))
                .collect(),
            rayleigh_scattering_per_m: wavelengths
                .iter()
                .map(|w| 2.6e-7 * (550.0 / w).powi(4))
                .collect(),
            mie_scattering_per_m: dust_albedo
                .iter()
                .map(|a| a * dust_extinction_per_m)
                .collect(),
            mie_extinction_per_m: vec![dust_extinction_per_m; wavelengths.len()],
            absorption_extinction_per_m: vec![0.0; wavelengths.len()],
            ground_albedo: table(&[(400.0, 0.08), (500.0, 0.12), (600.0, 0.28), (700.0, 0.33)]),
            wavelengths_nm: wavelengths,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_validates() {
        for name in PRESET_NAMES {
            by_name(name).unwrap().validate().unwrap();
        }
        assert!(matches!(
            by_name("venus"),
            Err(AtmosphereError::UnknownPreset(_))
        ));
    }

    #[test]
    fn dense_haze_has_three_km_visibility() {
        let b = dense_haze().rgb();
        let extinction_550_per_m =
            (b.rayleigh_scattering_per_km.y + b.mie_extinction_per_km.y) / 1000.0;
        let visibility_km = 3.912 / extinction_550_per_m / 1000.0;
        assert!((visibility_km - 3.0).abs() < 1e-9, "{visibility_km}");
    }
}

//! The atmosphere at one wavelength, as the path tracer sees it: positions are Cartesian
//! (km, planet centre at the origin), coefficients in km⁻¹, and the geometry of the two
//! spheres (ground, top boundary).

use crate::atmosphere::{spectra, Atmosphere, BandAtmosphere};
use crate::integrate::density_integrals_direct;
use glam::DVec3;

/// The wavelength-independent part of the atmosphere: radii and density profiles, carried in
/// a [`BandAtmosphere`] whose coefficients are 1 for every constituent with a non-zero profile
/// (so that [`density_integrals_direct`] integrates exactly those profiles).
#[derive(Clone, Debug)]
pub struct Profiles {
    pub carrier: BandAtmosphere,
    /// 1 for each constituent (Rayleigh, Mie, absorption) whose density never grows with
    /// altitude ([`crate::atmosphere::DensityProfile::is_non_increasing`]), else 0. Along a
    /// straight ray such a density is smallest at one end of any interval (the altitude is
    /// convex along the ray, so it is highest at an end), which gives cheap lower bounds of
    /// optical depth ([`Profiles::lower_bound_densities`]).
    pub non_increasing: DVec3,
}

impl Profiles {
    pub fn of(atmosphere: &Atmosphere) -> Profiles {
        let mut carrier = atmosphere.bands([550.0; 3]);
        let thickness = atmosphere.thickness_km();
        let unit_if_present = |profile: &crate::atmosphere::DensityProfile| {
            if profile.is_zero_below(thickness) {
                DVec3::ZERO
            } else {
                DVec3::ONE
            }
        };
        carrier.rayleigh_scattering_per_km = unit_if_present(&atmosphere.rayleigh_density);
        carrier.mie_scattering_per_km = unit_if_present(&atmosphere.mie_density);
        carrier.mie_extinction_per_km = unit_if_present(&atmosphere.mie_density);
        carrier.absorption_extinction_per_km = unit_if_present(&atmosphere.absorption_density);
        let falls = |profile: &crate::atmosphere::DensityProfile| {
            f64::from(u8::from(profile.is_non_increasing(thickness)))
        };
        let non_increasing = DVec3::new(
            falls(&atmosphere.rayleigh_density),
            falls(&atmosphere.mie_density),
            falls(&atmosphere.absorption_density),
        );
        Profiles {
            carrier,
            non_increasing,
        }
    }

    /// Densities no larger than those anywhere on the straight segment between two points of
    /// densities `a` and `b`: `min(a, b)` for the constituents that never grow with altitude,
    /// 0 for the others.
    pub fn lower_bound_densities(&self, a: DVec3, b: DVec3) -> DVec3 {
        a.min(b) * self.non_increasing
    }

    pub fn bottom_radius_km(&self) -> f64 {
        self.carrier.bottom_radius_km
    }

    pub fn top_radius_km(&self) -> f64 {
        self.carrier.top_radius_km
    }

    /// Densities (ρ_R, ρ_M, ρ_O) ∈ [0, 1] at the point `x` (km), 0 for absent constituents.
    #[inline]
    pub fn densities_at(&self, x: DVec3) -> DVec3 {
        crate::integrate::densities(&self.carrier, x.length() - self.bottom_radius_km())
    }

    /// Density integrals (∫ρ_R, ∫ρ_M, ∫ρ_O) in km over `[0, d]` from `x` along the unit
    /// direction `w`, by [`density_integrals_direct`] (adaptive Gauss–Legendre, 1e-10 relative,
    /// split at the profiles' kinks).
    pub fn density_integrals(&self, x: DVec3, w: DVec3, d: f64) -> DVec3 {
        let r = x.length();
        if r == 0.0 {
            return DVec3::ZERO;
        }
        density_integrals_direct(&self.carrier, r, (x.dot(w) / r).clamp(-1.0, 1.0), d)
    }

    /// Distance from `x` along `w` to the ground sphere, if the ray meets it ahead:
    /// `t = −b − sqrt(b² − c)` with `b = x·w`, `c = |x|² − bottom²` (written `c/(−b + √·)` for
    /// precision). A point below the ground moving downwards hits it at t = 0.
    #[inline]
    pub fn distance_to_ground(&self, x: DVec3, w: DVec3) -> Option<f64> {
        let bottom = self.bottom_radius_km();
        let b = x.dot(w);
        if b >= 0.0 {
            return None;
        }
        let c = x.length_squared() - bottom * bottom;
        let discriminant = b * b - c;
        if discriminant < 0.0 {
            return None;
        }
        Some((c / (-b + discriminant.sqrt())).max(0.0))
    }

    /// Distance from `x` (inside the top sphere) along `w` to the top boundary:
    /// `t = −b + sqrt(b² − c)`, `c = |x|² − top² ≤ 0` (written `−c/(b + √·)` when b > 0).
    #[inline]
    pub fn distance_to_top(&self, x: DVec3, w: DVec3) -> f64 {
        let top = self.top_radius_km();
        let b = x.dot(w);
        let c = (x.length_squared() - top * top).min(0.0);
        let root = (b * b - c).max(0.0).sqrt();
        if b <= 0.0 {
            -b + root
        } else {
            -c / (b + root)
        }
    }

    /// Where a ray from `x` along `w` leaves the atmosphere: the ground (distance, `true`) or
    /// the top boundary (distance, `false`).
    #[inline]
    pub fn segment(&self, x: DVec3, w: DVec3) -> (f64, bool) {
        match self.distance_to_ground(x, w) {
            Some(t) => (t, true),
            None => (self.distance_to_top(x, w), false),
        }
    }

    /// A camera at `x` looking along `w`, moved to where the ray enters the atmosphere if it is
    /// outside: the entry point `x + t w` with `t = −b − sqrt(b² − c)`, `c = |x|² − top²`.
    /// `None` if the ray misses the atmosphere.
    pub fn enter(&self, x: DVec3, w: DVec3) -> Option<DVec3> {
        let top = self.top_radius_km();
        let c = x.length_squared() - top * top;
        if c <= 0.0 {
            return Some(x);
        }
        let b = x.dot(w);
        let discriminant = b * b - c;
        if b >= 0.0 || discriminant < 0.0 {
            return None;
        }
        let t = c / (-b + discriminant.sqrt());
        // Land exactly on the top sphere (rounding could leave the point just outside).
        Some((x + w * t).normalize() * top)
    }
}

/// Coefficients of the atmosphere at one wavelength, km⁻¹ (linear interpolation of the
/// spectral arrays, clamped at the ends, as [`Atmosphere::bands`] does), and the light.
#[derive(Clone, Copy, Debug)]
pub struct Monochromatic {
    pub wavelength_nm: f64,
    pub rayleigh_scattering: f64,
    pub mie_scattering: f64,
    pub mie_extinction: f64,
    pub absorption_extinction: f64,
    pub ground_albedo: f64,
    /// W m⁻² nm⁻¹ at normal incidence, top of the atmosphere.
    pub solar_irradiance: f64,
    pub mie_phase_g: f64,
}

impl Monochromatic {
    pub fn at(atmosphere: &Atmosphere, profiles: &Profiles, wavelength_nm: f64) -> Monochromatic {
        let s = &atmosphere.spectrum;
        let at = |values: &[f64]| spectra::interpolate(&s.wavelengths_nm, values, wavelength_nm);
        const PER_M_TO_PER_KM: f64 = 1000.0;
        let c = &profiles.carrier;
        Monochromatic {
            wavelength_nm,
            rayleigh_scattering: at(&s.rayleigh_scattering_per_m)
                * PER_M_TO_PER_KM
                * c.rayleigh_scattering_per_km.x,
            mie_scattering: at(&s.mie_scattering_per_m)
                * PER_M_TO_PER_KM
                * c.mie_scattering_per_km.x,
            mie_extinction: at(&s.mie_extinction_per_m)
                * PER_M_TO_PER_KM
                * c.mie_extinction_per_km.x,
            absorption_extinction: at(&s.absorption_extinction_per_m)
                * PER_M_TO_PER_KM
                * c.absorption_extinction_per_km.x,
            ground_albedo: at(&s.ground_albedo),
            solar_irradiance: at(&s.solar_irradiance_w_m2_nm),
            mie_phase_g: atmosphere.mie_phase_g,
        }
    }

    /// Scattering coefficients `(β_R ρ_R, β_M ρ_M)` at densities ρ, km⁻¹.
    #[inline]
    pub fn scattering(&self, rho: DVec3) -> (f64, f64) {
        (
            self.rayleigh_scattering * rho.x,
            self.mie_scattering * rho.y,
        )
    }

    /// Extinction `σ_t = β_R ρ_R + β_M,ext ρ_M + β_O ρ_O` at densities ρ, km⁻¹.
    #[inline]
    pub fn extinction(&self, rho: DVec3) -> f64 {
        self.rayleigh_scattering * rho.x
            + self.mie_extinction * rho.y
            + self.absorption_extinction * rho.z
    }

    /// A bound of the extinction anywhere: the densities are clamped to [0, 1], so
    /// `σ̄ = β_R + β_M,ext + β_O` ≥ σ_t(x) (the majorant of delta tracking), km⁻¹.
    #[inline]
    pub fn majorant(&self) -> f64 {
        self.rayleigh_scattering + self.mie_extinction + self.absorption_extinction
    }

    /// Optical depth from density integrals (km): `τ = β_R ∫ρ_R + β_M,ext ∫ρ_M + β_O ∫ρ_O`.
    #[inline]
    pub fn optical_depth(&self, density_integrals: DVec3) -> f64 {
        self.extinction(density_integrals)
    }
}

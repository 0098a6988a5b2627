//! Stress atmospheres: the Earth preset pushed to the edges of what the tables, the mappings
//! and the renderer must survive (issue 5). They are test fixtures, not planets anyone lives
//! on; each is one parameter of [`super::presets::earth`] changed, so that a failure points at
//! that parameter. All of them validate ([`Atmosphere::validate`]).
//!
//! | name | change from `earth` |
//! |------|---------------------|
//! | `mie-x50` | Mie scattering and extinction × 50 (issue 5's dense haze: optical depth ≈ 0.27 of aerosols) |
//! | `tiny-planet` | bottom radius 400 km, same air (top 460 km) |
//! | `huge-planet` | bottom radius 60 000 km, same air (top 60 060 km) |
//! | `thin-air` | top − bottom = 1 km |
//! | `thick-air` | top − bottom = 500 km |
//! | `no-mie` | no aerosols |
//! | `no-rayleigh` | no Rayleigh scattering |
//! | `no-ozone` | no absorption |
//! | `vacuum` | no constituent at all (transmittance 1, no sky) |
//! | `albedo-0` | black ground |
//! | `albedo-1` | white ground |
//! | `mie-g-0.99` | a Mie phase function peaked within ~8° of the sun |
//! | `mie-g-minus-0.5` | aerosols that scatter backwards |
//! | `mie-g-0.999999` | the limit of a delta peak: aerosols that only extinguish, in effect |

use super::presets::earth;
use super::{Atmosphere, AtmosphereError, DensityProfile};

/// Names accepted by [`by_name`].
pub const STRESS_NAMES: &[&str] = &[
    "mie-x50",
    "tiny-planet",
    "huge-planet",
    "thin-air",
    "thick-air",
    "no-mie",
    "no-rayleigh",
    "no-ozone",
    "vacuum",
    "albedo-0",
    "albedo-1",
    "mie-g-0.99",
    "mie-g-minus-0.5",
    "mie-g-0.999999",
];

/// The stress atmosphere called `name` (see the module table).
pub fn by_name(name: &str) -> Result<Atmosphere, AtmosphereError> {
    let mut a = earth();
    let s = &mut a.spectrum;
    match name {
        "mie-x50" => {
            for v in s
                .mie_scattering_per_m
                .iter_mut()
                .chain(s.mie_extinction_per_m.iter_mut())
            {
                *v *= 50.0;
            }
        }
        "tiny-planet" => set_radii(&mut a, 400.0, 60.0),
        "huge-planet" => set_radii(&mut a, 60_000.0, 60.0),
        "thin-air" => set_radii(&mut a, 6360.0, 1.0),
        "thick-air" => set_radii(&mut a, 6360.0, 500.0),
        "no-mie" => a.mie_density = DensityProfile::zero(),
        "no-rayleigh" => a.rayleigh_density = DensityProfile::zero(),
        "no-ozone" => a.absorption_density = DensityProfile::zero(),
        "vacuum" => {
            a.rayleigh_density = DensityProfile::zero();
            a.mie_density = DensityProfile::zero();
            a.absorption_density = DensityProfile::zero();
        }
        "albedo-0" => s.ground_albedo.iter_mut().for_each(|x| *x = 0.0),
        "albedo-1" => s.ground_albedo.iter_mut().for_each(|x| *x = 1.0),
        "mie-g-0.99" => a.mie_phase_g = 0.99,
        "mie-g-minus-0.5" => a.mie_phase_g = -0.5,
        "mie-g-0.999999" => a.mie_phase_g = 0.999_999,
        other => return Err(AtmosphereError::UnknownPreset(other.to_string())),
    }
    a.name = name.to_string();
    Ok(a)
}

fn set_radii(a: &mut Atmosphere, bottom_km: f64, thickness_km: f64) {
    a.bottom_radius_km = bottom_km;
    a.top_radius_km = bottom_km + thickness_km;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stress_atmosphere_validates_and_differs_from_earth() {
        let e = earth();
        for name in STRESS_NAMES {
            let a = by_name(name).unwrap();
            a.validate().unwrap_or_else(|err| panic!("{name}: {err}"));
            let mut renamed = a.clone();
            renamed.name = e.name.clone();
            assert_ne!(renamed, e, "{name} is the Earth");
        }
        assert!(by_name("earth").is_err());
        let b = by_name("vacuum").unwrap().rgb();
        assert!(!b.has_rayleigh() && !b.has_mie() && !b.has_absorption());
    }
}

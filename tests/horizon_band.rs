//! Single scattering of the default tables in the band just above the horizon (0.1°–3° of
//! elevation, the sun 2°–30° up, from 2 m and 1 km) against the direct integrator: the
//! interpolation in mu_s and nu there must stay within 1 % of the luminance.

use glam::DVec3;
use skyscatter::atmosphere::{cornette_shanks_phase, rayleigh_phase, Atmosphere, BandAtmosphere};
use skyscatter::integrate::single_scattering_direct;
use skyscatter::mapping::{self, ScatteringParams, Shell};
use skyscatter::precompute::{precompute, Orders, PrecomputeOptions};
use skyscatter::tables::TableSet;

/// The preset `name` and its tables of one scattering order (whose combined table is single
/// Rayleigh), default sizes.
fn single_order_tables(name: &str) -> (BandAtmosphere, TableSet) {
    let atm = Atmosphere::preset(name).unwrap().rgb();
    let options = PrecomputeOptions {
        orders: Orders::Fixed(1),
        ..Default::default()
    };
    let (tables, _) = precompute(&atm, &options, &|_| {}).unwrap();
    (atm, tables)
}

/// Single (Rayleigh, Mie) scattering along the ray (r, mu, mu_s, nu), phase not applied: from
/// `tables`, and by the direct integrator.
fn single_scattering_both(
    atm: &BandAtmosphere,
    tables: &TableSet,
    (r, mu, mu_s, nu): (f64, f64, f64, f64),
) -> ((DVec3, DVec3), (DVec3, DVec3)) {
    let ground = mapping::ray_intersects_ground(&tables.shell, r, mu);
    let direct = single_scattering_direct(atm, ScatteringParams::new(r, mu, mu_s, nu, ground));
    (tables.scattering(r, mu, mu_s, nu, ground), direct)
}

#[test]
fn single_scattering_just_above_the_horizon_matches_the_direct_integrator() {
    let (atm, tables) = single_order_tables("earth");
    let shell = Shell::of(&atm);
    let luminance = |v: DVec3| 0.2 * v.x + 0.7 * v.y + 0.1 * v.z;
    // Phase functions applied: `R·P_R(nu) + M·P_M(nu)`.
    let radiance = |(rayleigh, mie): (DVec3, DVec3), nu: f64| {
        luminance(rayleigh * rayleigh_phase(nu) + mie * cornette_shanks_phase(atm.mie_phase_g, nu))
    };
    let mut failures = Vec::new();
    for altitude_km in [0.002, 1.0] {
        let r = shell.bottom_radius_km + altitude_km;
        for sun_deg in [2.0f64, 4.0, 10.0, 30.0] {
            let mu_s = sun_deg.to_radians().sin();
            let mut errors = Vec::new();
            for elevation_deg in [0.1f64, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0] {
                let mu = elevation_deg.to_radians().sin();
                for azimuth_deg in [0.0f64, 30.0, 60.0, 90.0, 135.0, 180.0] {
                    let sin_product = ((1.0 - mu * mu) * (1.0 - mu_s * mu_s)).sqrt();
                    let nu = mu * mu_s + sin_product * azimuth_deg.to_radians().cos();
                    let (got, want) = single_scattering_both(&atm, &tables, (r, mu, mu_s, nu));
                    errors.push(radiance(got, nu) / radiance(want, nu) - 1.0);
                }
            }
            let mean = errors.iter().sum::<f64>() / errors.len() as f64;
            let worst = errors.iter().fold(0.0f64, |w, e| w.max(e.abs()));
            println!(
                "{altitude_km} km, sun {sun_deg}°: mean {:+.2} %, worst |error| {:.2} %",
                100.0 * mean,
                100.0 * worst
            );
            if worst > 0.01 {
                failures.push(format!("{altitude_km} km, sun {sun_deg}°: {worst:.4}"));
            }
        }
    }
    assert!(failures.is_empty(), "band errors above 1 %: {failures:?}");
}

/// Dense haze's grazing rays have optical depths to the top far beyond what f32 holds as a
/// transmittance (e^−104 is below its smallest value): single Rayleigh from the tables there
/// must still be within 15 % of the direct integrator, not 0 (as when the table held
/// `exp(−τ)` and the transmittance between two points was a ratio of two underflowed values).
#[test]
fn dense_haze_grazing_rays_keep_their_single_scattering() {
    let (atm, tables) = single_order_tables("dense-haze");
    let deepest = tables
        .transmittance
        .optical_depth()
        .data
        .iter()
        .fold(0.0f32, |m, &x| m.max(x));
    assert!(
        deepest > 104.0,
        "the case needs τ beyond f32's range: {deepest}"
    );
    let shell = Shell::of(&atm);
    let r = shell.bottom_radius_km + 0.002;
    for (mu, mu_s, nu) in [(0.001, 0.5, 0.5), (0.01, 0.5, 0.5), (0.001, 0.2, 0.1)] {
        let ((got, _), (want, _)) = single_scattering_both(&atm, &tables, (r, mu, mu_s, nu));
        for band in 0..3 {
            let error = got[band] / want[band] - 1.0;
            assert!(
                error.abs() < 0.15,
                "mu {mu}, mu_s {mu_s}, band {band}: {} from the tables, {} direct",
                got[band],
                want[band]
            );
        }
    }
}

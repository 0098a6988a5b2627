//! Tests of the integrators against closed forms and independent brute-force quadrature.

use super::*;
use crate::atmosphere::{Atmosphere, BandAtmosphere};
use crate::mapping::{
    distance_to_nearest_atmosphere_boundary, distance_to_top_atmosphere_boundary,
    ray_intersects_ground, ScatteringParams, Shell,
};
use glam::DVec3;

fn earth() -> BandAtmosphere {
    Atmosphere::preset("earth").unwrap().rgb()
}

/// Zenith optical depth from the ground, in closed form: for an exponential profile
/// `∫_0^{Z} e^{−h/H} dh = H (1 − e^{−Z/H})` with Z = top − bottom = 60 km; the ozone tent
/// (0 at 10 and 40 km, 1 at 25 km) has area 15 km. `τ = β_R·8(1 − e^{−60/8}) +
/// β_M,ext·1.2(1 − e^{−50}) + β_O·15`.
fn analytic_zenith_optical_depth(atm: &BandAtmosphere) -> DVec3 {
    let z = atm.top_radius_km - atm.bottom_radius_km;
    atm.rayleigh_scattering_per_km * (8.0 * (1.0 - (-z / 8.0).exp()))
        + atm.mie_extinction_per_km * (1.2 * (1.0 - (-z / 1.2).exp()))
        + atm.absorption_extinction_per_km * 15.0
}

#[test]
fn zenith_transmittance_matches_the_closed_form() {
    let atm = earth();
    let want = transmittance_from_optical_depth(analytic_zenith_optical_depth(&atm));
    let got = DirectTransmittance::new(&atm).to_top(atm.bottom_radius_km, 1.0);
    for (g, w) in got.to_array().iter().zip(want.to_array()) {
        assert!(((g - w) / w).abs() < 1e-10, "{g} vs {w}");
    }
    // Bruneton's 500-sample trapezoid is within 1e-4 of it too.
    let shell = Shell::of(&atm);
    let trapezoid = transmittance_from_optical_depth(optical_depth_from_density_integrals(
        &atm,
        density_integrals_to_top_trapezoid(
            &atm,
            &shell,
            atm.bottom_radius_km,
            1.0,
            bruneton_samples::TRANSMITTANCE,
        ),
    ));
    for (g, w) in trapezoid.to_array().iter().zip(want.to_array()) {
        assert!(((g - w) / w).abs() < 1e-4, "{g} vs {w}");
    }
}

/// Brute force: midpoint rule with `n` steps for the optical depth of a segment.
fn brute_optical_depth(atm: &BandAtmosphere, r: f64, mu: f64, d: f64, n: usize) -> DVec3 {
    let dt = d / n as f64;
    let mut sum = DVec3::ZERO;
    for i in 0..n {
        let t = (i as f64 + 0.5) * dt;
        sum += densities(atm, radius_along_ray(r, mu, t) - atm.bottom_radius_km) * dt;
    }
    optical_depth_from_density_integrals(atm, sum)
}

#[test]
fn direct_optical_depth_converges_on_horizon_rays() {
    let atm = earth();
    let shell = Shell::of(&atm);
    for (r, mu) in [
        (6360.0, 0.0),
        (6360.0, 0.02),
        (6361.0, -0.01),
        (6400.0, -0.15),
        (6419.9, -0.05),
        (6380.0, 0.5),
    ] {
        let d = distance_to_top_atmosphere_boundary(&shell, r, mu);
        let fast = optical_depth_direct(&atm, r, mu, d);
        let brute = brute_optical_depth(&atm, r, mu, d, 400_000);
        for (f, b) in fast.to_array().iter().zip(brute.to_array()) {
            assert!(((f - b) / b).abs() < 1e-6, "r={r} mu={mu}: {f} vs {b}");
        }
    }
}

/// An independent brute-force single-scattering integrator: the view ray is marched in 3D
/// with a midpoint rule; at each point the optical depth back to the camera is accumulated
/// step by step, the sun direction cosine comes from 3D vectors, and the sun transmittance is
/// a separate fine midpoint integral. Used to check [`single_scattering_direct`] to 1e-4.
fn brute_single_scattering(
    atm: &BandAtmosphere,
    camera: DVec3,
    view: DVec3,
    sun: DVec3,
    steps: usize,
) -> (DVec3, DVec3) {
    let shell = Shell::of(atm);
    let r = camera.length();
    let mu = camera.dot(view) / r;
    let ground = ray_intersects_ground(&shell, r, mu);
    let d_max = distance_to_nearest_atmosphere_boundary(&shell, r, mu, ground);
    let dt = d_max / steps as f64;
    let mut tau = DVec3::ZERO;
    let mut rayleigh = DVec3::ZERO;
    let mut mie = DVec3::ZERO;
    let sub = 8;
    for i in 0..steps {
        // Advance the optical depth over the first half of the step, sample, then the rest.
        let t0 = i as f64 * dt;
        let t_mid = t0 + 0.5 * dt;
        let half = |from: f64| {
            let mut acc = DVec3::ZERO;
            for k in 0..sub {
                let t = from + (k as f64 + 0.5) * (0.5 * dt / sub as f64);
                let p = camera + view * t;
                acc += densities(atm, p.length() - atm.bottom_radius_km) * (0.5 * dt / sub as f64);
            }
            optical_depth_from_density_integrals(atm, acc)
        };
        tau += half(t0);
        let p = camera + view * t_mid;
        let r_p = p.length();
        let mu_s_p = p.dot(sun) / r_p;
        let d_sun = distance_to_top_atmosphere_boundary(&shell, r_p, mu_s_p);
        let tau_sun = brute_optical_depth(atm, r_p, mu_s_p, d_sun, 4000);
        let t = transmittance_from_optical_depth(tau + tau_sun)
            * sun_visible_fraction(atm, r_p, mu_s_p);
        let rho = densities(atm, r_p - atm.bottom_radius_km);
        rayleigh += t * rho.x * dt;
        mie += t * rho.y * dt;
        tau += half(t_mid);
    }
    (
        rayleigh * atm.solar_irradiance * atm.rayleigh_scattering_per_km,
        mie * atm.solar_irradiance * atm.mie_scattering_per_km,
    )
}

fn rel_err(a: DVec3, b: DVec3) -> f64 {
    ((a - b).abs() / b.abs().max(DVec3::splat(1e-300))).max_element()
}

/// `single_scattering_direct` agrees with an independent 3D brute-force integrator to 1e-4
/// relative, on rays that stress it: horizon, grazing, ground-hitting, from the top, with the
/// sun high, low and just below the horizon.
#[test]
fn direct_single_scattering_converges_to_1e_4() {
    let atm = earth();
    let cases: [(f64, f64, f64, f64); 7] = [
        // (altitude km, view elevation deg, sun elevation deg, sun azimuth deg)
        (0.0, 30.0, 40.0, 0.0),
        (0.0, 0.0, 10.0, 90.0),
        (0.0, 1.0, 2.0, 0.0),
        (2.0, -5.0, 30.0, 150.0),
        (10.0, -45.0, 60.0, 45.0),
        (59.9, -10.0, 5.0, 0.0),
        (0.5, 10.0, -0.2, 180.0),
    ];
    for (alt, view_el, sun_el, sun_az) in cases {
        let r = atm.bottom_radius_km + alt;
        let camera = DVec3::new(0.0, 0.0, r);
        let (se, ce) = view_el.to_radians().sin_cos();
        let view = DVec3::new(ce, 0.0, se);
        let (ss, cs) = sun_el.to_radians().sin_cos();
        let (sa, ca) = sun_az.to_radians().sin_cos();
        let sun = DVec3::new(cs * ca, cs * sa, ss);
        let mu = view.z;
        let shell = Shell::of(&atm);
        let ground = ray_intersects_ground(&shell, r, mu);
        let (ray_d, mie_d) = single_scattering_direct(
            &atm,
            ScatteringParams::new(r, mu, sun.z, view.dot(sun), ground),
        );
        let (ray_b, mie_b) = brute_single_scattering(&atm, camera, view, sun, 8000);
        let (er, em) = (rel_err(ray_d, ray_b), rel_err(mie_d, mie_b));
        assert!(
            er < 1e-4 && em < 1e-4,
            "case {alt} {view_el} {sun_el}: rayleigh {er:e}, mie {em:e}"
        );
        // The symmetry physics requires: mirroring the sun's azimuth about the view plane
        // leaves the radiance unchanged (the 3D integrator does not know about nu).
        let mirrored = DVec3::new(sun.x, -sun.y, sun.z);
        let (ray_m, mie_m) = brute_single_scattering(&atm, camera, view, mirrored, 2000);
        let (ray_b2, mie_b2) = brute_single_scattering(&atm, camera, view, sun, 2000);
        assert!(rel_err(ray_m, ray_b2) < 1e-12 && rel_err(mie_m, mie_b2) < 1e-12);
    }
}

#[test]
fn direct_irradiance_vanishes_for_a_sun_far_below_the_horizon() {
    let atm = earth();
    let direct = DirectTransmittance::new(&atm);
    for r in [6360.0, 6380.0, 6420.0] {
        for mu_s in [-1.0, -0.5, -0.2, -0.01] {
            assert_eq!(direct_irradiance(&direct, &atm, r, mu_s), DVec3::ZERO);
        }
    }
    let noon = direct_irradiance(&direct, &atm, 6360.0, 1.0);
    assert!(noon.min_element() > 0.5 * atm.solar_irradiance.min_element());
}

#[test]
fn single_scattering_vanishes_in_the_shadow_of_the_planet() {
    let atm = earth();
    let direct = DirectTransmittance::new(&atm);
    // Sun 30° below the horizon, looking down: every point of the ray is in the shadow.
    let mu_s = -0.5;
    let (ray, mie) = single_scattering(
        &direct,
        &atm,
        ScatteringParams::new(6360.0, -0.0, mu_s, 0.0, false),
        50,
    );
    assert!(
        ray.max_element() < 1e-12 && mie.max_element() < 1e-12,
        "{ray} {mie}"
    );
}

/// Density rules print as they parse, the default is `split-4-12-32` and Bruneton's
/// `midpoint-16`, and nonsense or out-of-range counts are errors that name the forms.
#[test]
fn density_rules_parse_print_and_refuse_nonsense() {
    use super::DensityQuadrature;
    assert_eq!(
        "split-4-12-32".parse::<DensityQuadrature>(),
        Ok(super::DENSITY_QUADRATURE)
    );
    assert_eq!(
        "midpoint-16".parse::<DensityQuadrature>(),
        Ok(super::BRUNETON_DENSITY_QUADRATURE)
    );
    for text in [
        "midpoint-16",
        "midpoint-2",
        "split-4-12-32",
        "split-1-1-1",
        "split-128-128-256",
    ] {
        let rule: DensityQuadrature = text.parse().unwrap();
        assert_eq!(rule.to_string(), text);
        assert!(!rule.is_empty());
    }
    let midpoint: DensityQuadrature = "midpoint-16".parse().unwrap();
    assert_eq!(midpoint.len(), super::DENSITY_QUADRATURE.len());
    for bad in [
        "",
        "midpoint",
        "midpoint-",
        "midpoint-1",
        "midpoint-129",
        "midpoint-16-2",
        "split-4-12",
        "split-0-12-32",
        "split-4-12-0",
        "split-4-12-257",
        "split-a-b-c",
        "gauss-16",
        "split--4-12-32",
    ] {
        let e = bad.parse::<DensityQuadrature>().unwrap_err();
        assert!(
            e.contains("midpoint-") && e.contains("split-"),
            "{bad}: {e}"
        );
    }
}

/// The density integrals' convergence (one starting panel) agrees with a much tighter one
/// (two starting panels, 1e-13) to 1e-9 relative on rays through every preset's profiles:
/// from the ground to the top, on and near the horizon, full and partial segments.
#[test]
fn density_integrals_converge_from_one_panel() {
    use super::quadrature::Convergence;
    use super::transmittance::{density_integrals_converged, DENSITY_CONVERGENCE};
    let tight = Convergence {
        start_panels: 2,
        rel_tol: 1e-13,
        abs_tol: 0.0,
    };
    for preset in ["earth", "dense-haze", "mars"] {
        let atm = Atmosphere::preset(preset).unwrap().rgb();
        let shell = Shell::of(&atm);
        let thickness = atm.top_radius_km - atm.bottom_radius_km;
        for altitude_fraction in [0.0, 1e-6, 0.01, 0.1, 0.3, 0.7, 0.999, 1.0] {
            let r = atm.bottom_radius_km + altitude_fraction * thickness;
            for mu in [
                -1.0, -0.3, -0.05, -0.01, -1e-4, 0.0, 1e-4, 0.01, 0.05, 0.3, 1.0,
            ] {
                let ground = ray_intersects_ground(&shell, r, mu);
                let d_max = distance_to_nearest_atmosphere_boundary(&shell, r, mu, ground);
                for d in [d_max, 0.37 * d_max, 0.01 * d_max] {
                    let got = density_integrals_converged(&atm, r, mu, d, DENSITY_CONVERGENCE);
                    let want = density_integrals_converged(&atm, r, mu, d, tight);
                    let scale = want.abs().max_element();
                    let error = (got - want).abs().max_element();
                    assert!(
                        error <= 1e-9 * scale + 1e-13,
                        "{preset} r={r} mu={mu} d={d}: {got} vs {want}"
                    );
                }
            }
        }
    }
}

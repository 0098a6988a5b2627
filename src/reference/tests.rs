//! Validation of the reference path tracer: single scattering against the deterministic
//! integrator, energy conservation in a white furnace, no NaN anywhere, determinism.

use super::proposals::{lit_interval, sees_sun_centre, Proposal, Proposals};
use super::rng::Rng;
use super::*;
use crate::atmosphere::{spectra, Atmosphere, RGB_WAVELENGTHS_NM};
use crate::integrate::{
    single_scattering_direct, single_scattering_radiance, view_and_sun_directions,
};
use crate::mapping::{ray_intersects_ground, ScatteringParams, Shell};
use glam::DVec3;
use std::f64::consts::PI;

/// Camera, view and sun of the ray parameters (r, mu, mu_s, nu): camera at `(0, 0, r)`.
fn ray(r: f64, mu: f64, mu_s: f64, nu: f64) -> (DVec3, DVec3, DVec3) {
    let (view, sun) = view_and_sun_directions(mu, mu_s, nu);
    (DVec3::new(0.0, 0.0, r), view, sun)
}

/// `atmosphere` made a white furnace: no absorption (ozone 0, Mie extinction = Mie
/// scattering) and a ground of albedo 1, so nothing destroys light.
fn white_furnace(mut atmosphere: Atmosphere) -> Atmosphere {
    let s = &mut atmosphere.spectrum;
    s.absorption_extinction_per_m
        .iter_mut()
        .for_each(|v| *v = 0.0);
    s.mie_extinction_per_m = s.mie_scattering_per_m.clone();
    s.ground_albedo.iter_mut().for_each(|v| *v = 1.0);
    atmosphere
}

/// Options of `samples` paths seeded with `seed`, lit by a uniform environment of radiance 1.
fn furnace_options(samples: usize, seed: u64) -> ReferenceOptions {
    ReferenceOptions {
        samples,
        seed,
        lighting: Lighting::UniformEnvironment { radiance: 1.0 },
        ..Default::default()
    }
}

/// `∫_{360}^{830} (x̄, ȳ, z̄) dλ` of the linearly interpolated CIE table: the trapezoid rule
/// on its 5 nm samples (exact for it).
fn cmf_integrals() -> [f64; 3] {
    let cmf = spectra::cie_1931();
    let trapezoid = |v: &[f64]| -> f64 { v.windows(2).map(|w| 2.5 * (w[0] + w[1])).sum() };
    [
        trapezoid(&cmf.x_bar),
        trapezoid(&cmf.y_bar),
        trapezoid(&cmf.z_bar),
    ]
}

/// With one scattering order the path tracer estimates the single-scattering integral that
/// `integrate::single_scattering_direct` computes by adaptive quadrature (converged to 1e-7).
/// Pass: |reference − direct| ≤ 4 standard errors + 1e-4·direct (the sun is a disc in the
/// tracer and a point with a smoothstep horizon in the integrator: a difference of order
/// α² ≈ 2e-5 relative away from the horizon), and the standard error is below 2 % so the test
/// can fail. Rays: zenith at noon, the horizon, looking down from 10 km, low sun near the
/// forward Mie peak, and down through the atmosphere from its top.
#[test]
fn one_order_matches_the_direct_single_scattering_integrator() {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let bands = atmosphere.rgb();
    let shell = Shell::of(&bands);
    let options = ReferenceOptions {
        max_orders: 1,
        ..ReferenceOptions::sky_only(8000, 11)
    };
    let reference = Reference::new(&atmosphere, options);
    let rays = [
        (6360.001, 1.0, 0.5, 0.5),
        (6360.001, 0.0, 0.2, 0.1),
        (6370.0, -0.5, 0.6, 0.3),
        (6360.5, 0.1, 0.05, 0.9),
        (6420.0, -0.2, 0.3, 0.5),
    ];
    for (r, mu, mu_s, nu) in rays {
        let ground = ray_intersects_ground(&shell, r, mu);
        let (rayleigh, mie) =
            single_scattering_direct(&bands, ScatteringParams::new(r, mu, mu_s, nu, ground));
        let want = single_scattering_radiance(&bands, rayleigh, mie, nu);
        let (camera, view, sun) = ray(r, mu, mu_s, nu);
        let got = reference.radiance(camera, view, sun, &RGB_WAVELENGTHS_NM);
        for band in 0..3 {
            let (m, s, w) = (got.mean[band], got.stderr[band], want[band]);
            assert!(
                (m - w).abs() <= 4.0 * s + 1e-4 * w,
                "ray {:?} band {band}: reference {m} ± {s}, direct {w}",
                (r, mu, mu_s, nu)
            );
            assert!(
                s < 0.02 * w,
                "ray {:?} band {band}: stderr {s} of {w}",
                (r, mu, mu_s, nu)
            );
            assert_eq!(got.truncated_throughput[band] > 0.0, m > 0.0);
        }
    }
}

/// The Earth without absorption (ozone and Mie absorption 0), ground albedo 1, lit by a
/// uniform environment of radiance 1: nothing creates or destroys light, so the radiance is 1
/// along every ray (the white furnace). Pass: |L − 1| < 1 % with a standard error below
/// 0.25 % (so the test can fail), and the light lost to the order cap below 1e-3.
#[test]
fn white_furnace_returns_the_environment_radiance() {
    let atmosphere = white_furnace(Atmosphere::preset("earth").unwrap());
    atmosphere.validate().unwrap();
    let sun = DVec3::Z;
    // Zenith and horizon from the ground, down from 10 km, down from orbit, the limb from
    // orbit, and a ray that misses the atmosphere; with the samples each needs for a standard
    // error below 0.25 % (the horizon has the most orders).
    let rays = [
        (DVec3::new(0.0, 0.0, 6360.001), DVec3::Z, 20_000),
        (DVec3::new(0.0, 0.0, 6360.001), DVec3::X, 80_000),
        (
            DVec3::new(0.0, 0.0, 6370.0),
            DVec3::new(0.6, 0.0, -0.8),
            60_000,
        ),
        (DVec3::new(0.0, 0.0, 8000.0), -DVec3::Z, 60_000),
        (DVec3::new(0.0, -8000.0, 6380.0), DVec3::Y, 30_000),
        (DVec3::new(0.0, -8000.0, 7000.0), DVec3::Y, 16),
    ];
    for (camera, view, samples) in rays {
        let reference = Reference::new(&atmosphere, furnace_options(samples, 5));
        let got = reference.radiance(camera, view, sun, &[440.0, 680.0]);
        for k in 0..2 {
            let (m, s, t) = (got.mean[k], got.stderr[k], got.truncated_throughput[k]);
            assert!(
                (m - 1.0).abs() < 0.01 && s < 0.0025 && t < 1e-3,
                "camera {camera} view {view} band {k}: {m} ± {s}, truncated {t}"
            );
        }
    }
}

/// The same furnace in the dense-haze preset (vertical optical depth ≈ 1.6 of aerosols, many
/// orders): still 1 within 1 %, and the order cap of 256 loses less than 1e-3.
#[test]
fn white_furnace_holds_in_dense_haze() {
    let atmosphere = white_furnace(Atmosphere::preset("dense-haze").unwrap());
    let reference = Reference::new(&atmosphere, furnace_options(120_000, 6));
    for (camera, view) in [
        (DVec3::new(0.0, 0.0, 6360.001), DVec3::new(0.0, 0.6, 0.8)),
        (DVec3::new(0.0, 0.0, 6365.0), -DVec3::Z),
    ] {
        let got = reference.radiance(camera, view, DVec3::Z, &[550.0]);
        let (m, s, t) = (got.mean[0], got.stderr[0], got.truncated_throughput[0]);
        assert!(
            (m - 1.0).abs() < 0.01 && s < 0.0025 && t < 1e-3,
            "dense haze, camera {camera} view {view}: {m} ± {s}, truncated {t}"
        );
    }
}

/// A reference of `atmosphere` with `samples` paths that adds the sun disc (the default
/// options otherwise).
fn with_sun_disc(atmosphere: &Atmosphere, samples: usize) -> Reference {
    let options = ReferenceOptions {
        samples,
        include_sun_disc: true,
        ..Default::default()
    };
    Reference::new(atmosphere, options)
}

/// Every preset, grazing and degenerate geometry (camera on the ground looking along it, on
/// the top boundary, a view tangent to the top, far outside, inside the planet), the sun
/// above and below the horizon, with the sun disc and the ground: finite, non-negative
/// estimates and standard errors, and XYZ too.
#[test]
fn no_nan_in_awkward_geometry() {
    for name in ["earth", "mars", "dense-haze"] {
        let atmosphere = Atmosphere::preset(name).unwrap();
        let reference = with_sun_disc(&atmosphere, 24);
        let bottom = atmosphere.bottom_radius_km;
        let top = atmosphere.top_radius_km;
        let cameras = [
            DVec3::new(0.0, 0.0, bottom),
            DVec3::new(0.0, 0.0, top),
            DVec3::new(0.0, 0.0, 1e6),
            DVec3::new(0.0, 0.0, bottom * 0.5),
        ];
        let views = [
            DVec3::X,
            DVec3::Z,
            -DVec3::Z,
            DVec3::new(1.0, 0.0, -1e-9).normalize(),
        ];
        let suns = [DVec3::Z, DVec3::new(1.0, 0.0, -0.1).normalize(), DVec3::X];
        for camera in cameras {
            for view in views {
                for sun in suns {
                    let e = reference.radiance(camera, view, sun, &[360.0, 555.0, 830.0]);
                    for v in e
                        .mean
                        .iter()
                        .chain(&e.stderr)
                        .chain(&e.truncated_throughput)
                    {
                        assert!(
                            v.is_finite() && *v >= 0.0,
                            "{name} {camera} {view} {sun}: {e:?}"
                        );
                    }
                }
            }
        }
        // Tangent to the top boundary from far away.
        let tangent_camera = DVec3::new(-1e4, 0.0, top);
        let xyz = reference.radiance_xyz(tangent_camera, DVec3::X, DVec3::Z);
        for v in xyz.mean.iter().chain(&xyz.stderr) {
            assert!(v.is_finite() && *v >= 0.0, "{name}: {xyz:?}");
        }
    }
}

/// The sun disc seen from space through no air has the radiance E_sun/(π sin²α) (its
/// irradiance at normal incidence is E_sun), and 0 one disc radius beside it.
#[test]
fn sun_disc_from_space_delivers_the_solar_irradiance() {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let reference = with_sun_disc(&atmosphere, 4);
    let alpha = atmosphere.sun_angular_radius_rad;
    let e = reference.radiance(DVec3::new(0.0, 0.0, 1e5), DVec3::Z, DVec3::Z, &[550.0]);
    let want = 1.8504 / (PI * alpha.sin().powi(2)); // E_sun(550 nm) quoted in atmosphere::tests
    assert!(
        (e.mean[0] - want).abs() < 1e-9 * want,
        "{} vs {want}",
        e.mean[0]
    );
    let beside = DVec3::new((2.0 * alpha).sin(), 0.0, (2.0 * alpha).cos());
    let e = reference.radiance(DVec3::new(0.0, 0.0, 1e5), beside, DVec3::Z, &[550.0]);
    assert_eq!(e.mean[0], 0.0);
}

/// The same options give the same numbers bit for bit on one thread and on the default pool.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let reference = Reference::new(&atmosphere, ReferenceOptions::sky_only(200, 3));
    let (camera, view, sun) = ray(6361.0, 0.2, 0.3, 0.4);
    let parallel = reference.radiance(camera, view, sun, &RGB_WAVELENGTHS_NM);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let serial = pool.install(|| reference.radiance(camera, view, sun, &RGB_WAVELENGTHS_NM));
    assert_eq!(parallel, serial);
    assert!(parallel.mean.iter().all(|m| *m > 0.0));
    // A different seed gives a different (but statistically compatible) estimate.
    let other = Reference::new(&atmosphere, ReferenceOptions::sky_only(200, 4)).radiance(
        camera,
        view,
        sun,
        &RGB_WAVELENGTHS_NM,
    );
    assert_ne!(other.mean, parallel.mean);
}

/// XYZ in the white furnace (radiance 1 at every wavelength): the expected value is
/// `∫_{360}^{830} (x̄, ȳ, z̄) dλ` of the linearly interpolated CIE table, which is the
/// trapezoid rule on its 5 nm samples (ȳ integrates to 106.86 nm). Pass: within 4 standard
/// errors per component, and the standard error below 2 % (so the test can fail).
#[test]
fn xyz_of_the_white_furnace_is_the_integral_of_the_colour_matching_functions() {
    let atmosphere = white_furnace(Atmosphere::preset("earth").unwrap());
    let reference = Reference::new(&atmosphere, furnace_options(20_000, 8));
    let want = cmf_integrals();
    assert!((want[1] - 106.86).abs() < 0.1, "∫ȳ = {}", want[1]);
    let got = reference.radiance_xyz(
        DVec3::new(0.0, 0.0, 6361.0),
        DVec3::new(0.6, 0.0, 0.8),
        DVec3::Z,
    );
    for (k, want) in want.iter().enumerate() {
        assert!(
            (got.mean[k] - want).abs() < 4.0 * got.stderr[k] && got.stderr[k] < 0.02 * want,
            "component {k}: {} ± {} vs {}",
            got.mean[k],
            got.stderr[k],
            want
        );
    }
}

/// The stratified, importance-sampled XYZ estimator agrees with the uniform one (both
/// unbiased: within 4 combined standard errors per component) on a noon sky ray and a ray to
/// the ground, and needs far fewer paths: its standard error of Y per path (stderr·√paths)
/// is below ⅓ of the uniform one's. And it passes the XYZ white furnace.
#[test]
fn stratified_xyz_agrees_with_uniform_xyz_at_a_fraction_of_the_paths() {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let camera = DVec3::new(0.0, 0.0, atmosphere.bottom_radius_km + 0.002);
    let sun = DVec3::new(0.5, 0.0, 0.75f64.sqrt());
    let uniform = Reference::new(
        &atmosphere,
        ReferenceOptions {
            samples: 8192,
            seed: 21,
            ..Default::default()
        },
    );
    let strata = 16;
    let stratified = Reference::new(
        &atmosphere,
        ReferenceOptions {
            samples: 8192 / strata,
            seed: 22,
            ..Default::default()
        },
    );
    for view in [DVec3::new(0.0, 0.6, 0.8), DVec3::new(0.0, 0.8, -0.6)] {
        let u = uniform.radiance_xyz(camera, view, sun);
        let s = stratified.radiance_xyz_stratified(camera, view, sun, strata);
        for k in 0..3 {
            let sigma = u.stderr[k].hypot(s.stderr[k]);
            assert!(
                (u.mean[k] - s.mean[k]).abs() < 4.0 * sigma,
                "view {view}, component {k}: uniform {} ± {}, stratified {} ± {}",
                u.mean[k],
                u.stderr[k],
                s.mean[k],
                s.stderr[k]
            );
        }
        assert!(
            s.stderr[1] < u.stderr[1] / 3.0,
            "view {view}: stderr of Y per 8192 paths, stratified {} vs uniform {}",
            s.stderr[1],
            u.stderr[1]
        );
    }
    // White furnace: ∫(x̄, ȳ, z̄) dλ.
    let furnace = white_furnace(atmosphere.clone());
    let reference = Reference::new(&furnace, furnace_options(256, 9));
    let want = cmf_integrals();
    let got = reference.radiance_xyz_stratified(camera, DVec3::new(0.6, 0.0, 0.8), sun, strata);
    for (k, want) in want.iter().enumerate() {
        assert!(
            (got.mean[k] - want).abs() < 4.0 * got.stderr[k] + 1e-3 * want,
            "furnace component {k}: {} ± {} vs {want}",
            got.mean[k],
            got.stderr[k],
        );
    }
}

/// `lit_interval` starts where the ray leaves the planet's shadow: just before `t_a` the
/// point is in the shadow, just after it sees the sun; a ray it says stays in the shadow is
/// still in it at its end. Points and directions from a fixed generator, in the shadow of a
/// sun along +x near the terminator, from the ground to 100 km.
#[test]
fn lit_interval_is_where_the_ray_leaves_the_shadow() {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let reference = Reference::new(&atmosphere, ReferenceOptions::default());
    let profiles = &reference.profiles;
    let bottom = profiles.bottom_radius_km();
    let sun = DVec3::X;
    let mut rng = Rng::new(5);
    let (mut checked, mut stays) = (0, 0);
    while checked < 2000 {
        let altitude = 100.0 * rng.uniform() * rng.uniform();
        // Near the terminator (within ~35° of it, on the night side), where rays leave the
        // shadow as often as not.
        let direction =
            sampling::direction_about(-DVec3::X, 0.6 * rng.uniform(), 2.0 * PI * rng.uniform());
        let x = direction * (bottom + altitude);
        if sees_sun_centre(x, sun, bottom) {
            continue;
        }
        let w = sampling::direction_about(
            DVec3::Z,
            2.0 * rng.uniform() - 1.0,
            2.0 * PI * rng.uniform(),
        );
        let (length, _) = profiles.segment(x, w);
        checked += 1;
        let at = |t: f64| sees_sun_centre(x + w * t, sun, bottom);
        match lit_interval(x, w, sun, bottom, length) {
            Some((t_a, t_b)) => {
                assert_eq!(t_b, length);
                assert!(
                    (0.0..length).contains(&t_a),
                    "x {x} w {w}: t_a {t_a} of {length}"
                );
                let eps = 1e-6 * length.max(1.0);
                if t_a > eps {
                    assert!(!at(t_a - eps), "x {x} w {w}: lit before t_a = {t_a}");
                }
                assert!(
                    at((t_a + eps).min(length)),
                    "x {x} w {w}: shadow after t_a = {t_a}"
                );
            }
            None => {
                stays += 1;
                assert!(
                    !at(length * (1.0 - 1e-9)),
                    "x {x} w {w}: lit at the end {length}"
                );
            }
        }
    }
    assert!(
        stays > 100 && stays < 1900,
        "{stays} of 2000 rays stay in the shadow"
    );
}

/// Asserts that two estimators' means pooled over `seeds` runs (from the sums of their means
/// and of their squared standard errors) agree within 4 standard errors of their difference;
/// `what` names the case and the two estimators in the message.
fn assert_pooled_means_agree(
    [(sum_a, var_a), (sum_b, var_b)]: [(f64, f64); 2],
    seeds: u64,
    what: impl Fn(f64, f64) -> String,
) {
    let n = seeds as f64;
    let (ma, mb, combined) = (sum_a / n, sum_b / n, (var_a + var_b).sqrt() / n);
    assert!(
        (ma - mb).abs() <= 4.0 * combined,
        "{}, combined stderr {combined}",
        what(ma, mb)
    );
}

/// `exp` of the mean of `logs`: the geometric mean of the ratios whose logarithms they are.
fn geometric_mean(logs: &[f64]) -> f64 {
    (logs.iter().sum::<f64>() / logs.len() as f64).exp()
}

/// The lit distance proposal and sunward lobe from shadowed vertices change the noise, not
/// the mean: at twilight (sun 6° and 10° below the horizon, camera on the ground and at
/// 10 km), at 550 and 440 nm, the estimate with them, pooled over three seeds, agrees with
/// plain free flight and phase sampling within 4 combined standard errors, and their relative
/// standard errors are lower (geometric mean ratio over the 24 single-seed estimates).
///
/// The mean check leaves out the second and third rays: the paths' weights are heavy-tailed
/// there, and plain sampling misses the rare bright paths with a standard error that does not
/// show it (docs/ARCHITECTURE.md, § Reference path tracer).
#[test]
fn lit_proposal_is_unbiased_and_lowers_twilight_noise() {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let bottom = atmosphere.bottom_radius_km;
    let down = |degrees: f64| -degrees.to_radians().sin();
    let rays = [
        (bottom + 0.002, 0.17, down(6.0), 0.9),
        (bottom + 0.002, 0.5, down(6.0), -0.3),
        (bottom + 0.002, 0.05, down(10.0), 0.95),
        (bottom + 10.0, -0.05, down(6.0), 0.8),
    ];
    let seeds = 3;
    // Per ray and band: (sum of means, sum of variances) of the plain and the lit estimates.
    let mut pooled = [[[(0.0, 0.0); 2]; 2]; 4];
    let mut log_ratios = Vec::new();
    for seed in 0..seeds {
        let plain = Reference {
            proposals: Proposals {
                lit_probability: 0.0,
                sunward_lobe_probability: 0.0,
                ..Proposals::default()
            },
            ..Reference::new(&atmosphere, ReferenceOptions::sky_only(4000, seed))
        };
        let lit = Reference::new(&atmosphere, ReferenceOptions::sky_only(4000, seed));
        for (k, (r, mu, mu_s, nu)) in rays.into_iter().enumerate() {
            let (camera, view, sun) = ray(r, mu, mu_s, nu);
            let a = plain.radiance(camera, view, sun, &[550.0, 440.0]);
            let b = lit.radiance(camera, view, sun, &[550.0, 440.0]);
            for (band, pooled_band) in pooled[k].iter_mut().enumerate() {
                let (ma, sa, mb, sb) = (a.mean[band], a.stderr[band], b.mean[band], b.stderr[band]);
                assert!(ma > 0.0 && mb > 0.0 && ma.is_finite() && mb.is_finite());
                for (slot, (m, s)) in pooled_band.iter_mut().zip([(ma, sa), (mb, sb)]) {
                    slot.0 += m;
                    slot.1 += s * s;
                }
                log_ratios.push(((sb / mb) / (sa / ma)).ln());
            }
        }
    }
    for k in [0, 3] {
        for (band, pair) in pooled[k].iter().enumerate() {
            assert_pooled_means_agree(*pair, seeds, |ma, mb| {
                format!(
                    "ray {:?} band {band}: free flight {ma}, lit proposal {mb}",
                    rays[k]
                )
            });
        }
    }
    let ratio = geometric_mean(&log_ratios);
    assert!(
        ratio < 0.8,
        "relative stderr, free flight -> lit proposal: geometric mean {ratio}, logs {log_ratios:?}"
    );
}

/// The sunlight proposals (the camera segment's share that follows single scattering of the
/// sun, and the sunlit distance proposal from a path's first vertices) change the noise, not
/// the mean: at sunset (sun 1° up), at noon (60° up) and from 10 km looking down at the
/// ground with the sun 3° up, the estimate with them agrees with the estimate without
/// within 4 combined standard errors at 550 and 440 nm; at sunset their relative standard
/// errors are lower (geometric mean ratio over the sunset estimates).
#[test]
fn sunlight_proposals_are_unbiased_and_lower_sunset_noise() {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let options = ReferenceOptions {
        include_ground_surface: true,
        ..ReferenceOptions::sky_only(6000, 9)
    };
    let plain = Reference {
        proposals: Proposals {
            sunlit_probability: 0.0,
            sunlight_share: 0.0,
            ..Proposals::default()
        },
        ..Reference::new(&atmosphere, options)
    };
    let guided = Reference::new(&atmosphere, options);
    let bottom = atmosphere.bottom_radius_km;
    let up = |degrees: f64| degrees.to_radians().sin();
    // (r, mu, mu_s, nu, sunset)
    let rays = [
        (bottom + 0.002, up(2.0), up(1.0), 0.7, true),
        (bottom + 0.002, up(30.0), up(1.0), 0.0, true),
        (bottom + 0.002, up(60.0), up(1.0), 0.5, true),
        (bottom + 0.002, up(20.0), up(60.0), 0.3, false),
        (bottom + 10.0, -0.3, up(3.0), 0.2, false),
    ];
    let mut sunset_ratios = Vec::new();
    for (r, mu, mu_s, nu, sunset) in rays {
        let (camera, view, sun) = ray(r, mu, mu_s, nu);
        let a = plain.radiance(camera, view, sun, &[550.0, 440.0]);
        let b = guided.radiance(camera, view, sun, &[550.0, 440.0]);
        for band in 0..2 {
            let (ma, sa, mb, sb) = (a.mean[band], a.stderr[band], b.mean[band], b.stderr[band]);
            assert!(ma > 0.0 && mb > 0.0 && ma.is_finite() && mb.is_finite());
            assert!(
                (ma - mb).abs() <= 4.0 * (sa * sa + sb * sb).sqrt(),
                "ray {:?} band {band}: plain {ma} ± {sa}, guided {mb} ± {sb}",
                (r, mu, mu_s, nu)
            );
            if sunset {
                sunset_ratios.push((sb / mb) / (sa / ma));
            }
        }
    }
    let log_ratio: f64 =
        sunset_ratios.iter().map(|q| q.ln()).sum::<f64>() / sunset_ratios.len() as f64;
    assert!(
        log_ratio.exp() < 0.8,
        "relative stderr, guided / plain, at sunset: {sunset_ratios:?}"
    );
}

/// The sunlit proposal's transmittance bound is never below the exact transmittance (which
/// keeps the MIS weights of `Reference::next_vertex_by_proposal` bounded), and not far above it where it matters:
/// random rays from random points of Earth's and the dense-haze atmosphere at 440 and 680 nm,
/// the sun straight up (every point lit), random distances along each.
#[test]
fn sunlit_transmittance_bound_is_an_upper_bound() {
    for preset in ["earth", "dense-haze"] {
        let atmosphere = Atmosphere::preset(preset).unwrap();
        let reference = Reference::new(&atmosphere, ReferenceOptions::sky_only(1, 1));
        let profiles = &reference.profiles;
        assert_eq!(
            profiles.non_increasing,
            DVec3::new(1.0, 1.0, 0.0),
            "{preset}"
        );
        let bottom = profiles.bottom_radius_km();
        let thickness = profiles.top_radius_km() - bottom;
        let mut rng = Rng::new(5);
        let mut tight = 0;
        for k in 0..400 {
            let mono = reference.monochromatic(if k % 2 == 0 { 440.0 } else { 680.0 });
            let x = DVec3::Z * (bottom + 1e-3 + thickness * rng.uniform().powi(2));
            let direction = sampling::direction_about(
                DVec3::X,
                2.0 * rng.uniform() - 1.0,
                2.0 * PI * rng.uniform(),
            );
            let (length, _) = profiles.segment(x, direction);
            let Some(p) = Proposal::along_sunlit_ray(
                &mono,
                profiles,
                reference.proposals.sun_depths(profiles),
                (x, direction, DVec3::Z),
                length,
            ) else {
                continue;
            };
            for _ in 0..8 {
                let t = length * rng.uniform();
                let exact =
                    (-mono.optical_depth(profiles.density_integrals(x, direction, t))).exp();
                let bound = p.transmittance_bound(t);
                assert!(
                    bound >= exact * (1.0 - 1e-9),
                    "{preset} x {x} w {direction} t {t}: bound {bound} < exact {exact}"
                );
                tight += usize::from(exact > 0.01 && bound < 2.0 * exact);
            }
        }
        assert!(tight > 1000, "{preset}: {tight} of 3200 bounds within 2x");
    }
}

/// Splitting paths (where their throughput is large, and from a first vertex in the
/// planet's shadow) changes the noise, not the mean: at twilight (sun 6° down) from 2 m
/// looking 25° and 10° up on the sun's side, and along a night-side limb from space
/// (tangent altitude 17 km), three seeds of 3000 paths with and without it agree within 4
/// combined standard errors at 550 nm, and with it the relative standard errors are lower
/// (geometric mean ratio; the same paths do more work).
#[test]
fn splitting_is_unbiased_and_lowers_twilight_noise() {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let bottom = atmosphere.bottom_radius_km;
    let down = |degrees: f64| -degrees.to_radians().sin();
    let up = |degrees: f64| degrees.to_radians().sin();
    let limb_mu = -(1.0 - ((bottom + 17.0) / (bottom + 100.0)).powi(2)).sqrt();
    let rays = [
        (bottom + 0.002, up(25.0), down(6.0), 0.45),
        (bottom + 0.002, up(10.0), down(6.0), 0.8),
        (bottom + 100.0, limb_mu, -0.1, -0.5),
    ];
    let seeds = 3;
    // Per ray: (sum of means, sum of variances) without and with splitting.
    let mut pooled = [[(0.0, 0.0); 2]; 3];
    let mut log_ratios = Vec::new();
    for seed in 0..seeds {
        let plain = Reference {
            proposals: Proposals {
                splitting: false,
                ..Proposals::default()
            },
            ..Reference::new(&atmosphere, ReferenceOptions::sky_only(3000, seed))
        };
        let split = Reference::new(&atmosphere, ReferenceOptions::sky_only(3000, seed));
        for (k, (r, mu, mu_s, nu)) in rays.into_iter().enumerate() {
            let (camera, view, sun) = ray(r, mu, mu_s, nu);
            let a = plain.radiance(camera, view, sun, &[550.0]);
            let b = split.radiance(camera, view, sun, &[550.0]);
            let (ma, sa, mb, sb) = (a.mean[0], a.stderr[0], b.mean[0], b.stderr[0]);
            assert!(ma > 0.0 && mb > 0.0 && ma.is_finite() && mb.is_finite());
            for (slot, (m, s)) in pooled[k].iter_mut().zip([(ma, sa), (mb, sb)]) {
                slot.0 += m;
                slot.1 += s * s;
            }
            log_ratios.push(((sb / mb) / (sa / ma)).ln());
        }
    }
    for (k, pair) in pooled.iter().enumerate() {
        assert_pooled_means_agree(*pair, seeds, |ma, mb| {
            format!("ray {:?}: without splitting {ma}, with {mb}", rays[k])
        });
    }
    let ratio = geometric_mean(&log_ratios);
    assert!(
        ratio < 0.85,
        "relative stderr, without -> with splitting: geometric mean {ratio}, logs {log_ratios:?}"
    );
}

//! Twilight and seam checks of the table path's scalar shading (`render::shade::Scene`) on
//! Earth tables at the default sizes (256×64, 48×128×32×8, 64×16: Bruneton 2017's with 48
//! r texels), 4 orders, f32, computed once for this binary. Each check looks for discontinuities the physics does
//! not have; the figures behind every tolerance are in the assertion messages.
//!
//! The smooth trend of a sampled curve `L_i` is the mean of its neighbours,
//! `(L_{i−1} + L_{i+1})/2` (for ratios: the geometric mean of the neighbouring ratios): a
//! seam is a sample that leaves it, a gradient is not.

use glam::DVec3;
use skyscatter::atmosphere::{Atmosphere, BandAtmosphere};
use skyscatter::mapping::TableSizes;
use skyscatter::precompute::{precompute, Orders, PrecomputeOptions};
use skyscatter::render::shade::Scene;
use skyscatter::tables::{Precision, TableSet};
use std::sync::OnceLock;

fn earth_tables() -> (&'static BandAtmosphere, &'static TableSet) {
    static TABLES: OnceLock<(BandAtmosphere, TableSet)> = OnceLock::new();
    let (atm, tables) = TABLES.get_or_init(|| {
        let atm = Atmosphere::preset("earth").unwrap().rgb();
        let options = PrecomputeOptions {
            sizes: TableSizes::default(),
            orders: Orders::Fixed(4),
            precision: Precision::F32,
        };
        let (tables, _) = precompute(&atm, &options, &|_| {}).unwrap();
        (atm, tables)
    });
    (atm, tables)
}

/// A view direction as a function of the camera radius (None where undefined).
type ViewAt = Box<dyn Fn(f64) -> Option<DVec3>>;

fn scene() -> Scene<'static> {
    let (atmosphere, tables) = earth_tables();
    Scene::new(tables, atmosphere)
}

/// Rec. 709 luminance of the three bands (680, 550, 440 nm) taken as R, G, B.
fn luminance(v: DVec3) -> f64 {
    0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z
}

/// A unit direction at elevation `degrees` above the local horizontal plane of a camera on
/// the z axis, in the x–z plane (azimuth 0) or the y–z plane (azimuth 90°).
fn elevation_direction(degrees: f64, azimuth_90: bool) -> DVec3 {
    let (s, c) = degrees.to_radians().sin_cos();
    if azimuth_90 {
        DVec3::new(0.0, c, s)
    } else {
        DVec3::new(c, 0.0, s)
    }
}

/// (i) Zenith luminance seen from 1 m above the ground while the sun sets from 0° to −18°
/// in 0.1° steps (sun azimuth 0). Physics: it falls monotonically and smoothly (the shadow
/// of the planet climbs through the atmosphere). Pass: every step is a fall, and every
/// step's ratio `Y_{i+1}/Y_i` is within 5 % of the geometric mean of its neighbours' ratios.
/// (With Bruneton's `mu_s_min` = cos 102° the zenith stopped falling at −12°, and with linear
/// interpolation between mu_s texels the worst step was 19 % off; the Earth preset now goes
/// to cos 108° and the tables blend mu_s by `tables::mu_s_blend`.)
#[test]
fn twilight_zenith_luminance_falls_smoothly_to_minus_18_degrees() {
    let scene = scene();
    let bottom = scene.atmosphere.bottom_radius_km;
    let camera = DVec3::new(0.0, 0.0, bottom + 0.001);
    let luminances: Vec<f64> = (0..=180)
        .map(|i| {
            let sun = elevation_direction(-0.1 * i as f64, false);
            luminance(scene.sky_radiance(camera, DVec3::Z, sun).0)
        })
        .collect();
    let mut failures = Vec::new();
    for i in 0..180 {
        if luminances[i + 1] >= luminances[i] || luminances[i + 1] <= 0.0 {
            failures.push(format!(
                "not falling from {:.1}° to {:.1}°: {:e} → {:e}",
                -0.1 * i as f64,
                -0.1 * (i + 1) as f64,
                luminances[i],
                luminances[i + 1]
            ));
        }
    }
    let mut worst = (0.0f64, 0);
    for i in 1..179 {
        let ratio = |k: usize| luminances[k + 1] / luminances[k];
        let trend = (ratio(i - 1) * ratio(i + 1)).sqrt();
        let off = ratio(i) / trend - 1.0;
        if off.abs() > worst.0.abs() {
            worst = (off, i);
        }
        if off.abs() > 0.05 {
            failures.push(format!(
                "step {:.1}° → {:.1}°: ratio {:.4}, trend {:.4} ({:+.1} %)",
                -0.1 * i as f64,
                -0.1 * (i + 1) as f64,
                ratio(i),
                trend,
                100.0 * off
            ));
        }
    }
    eprintln!(
        "twilight: zenith luminance {:e} at 0°, {:e} at −18°; worst step {:.1}° → {:.1}°, \
         {:+.2} % off its trend",
        luminances[0],
        luminances[180],
        -0.1 * worst.1 as f64,
        -0.1 * (worst.1 + 1) as f64,
        100.0 * worst.0
    );
    assert!(
        failures.is_empty(),
        "{} failures (worst step {:.1}° → {:.1}°, {:+.2} %):\n{}",
        failures.len(),
        -0.1 * worst.1 as f64,
        -0.1 * (worst.1 + 1) as f64,
        100.0 * worst.0,
        failures.join("\n")
    );
}

/// (ii) Sky radiance (in-scattering only: `Scene::sky_radiance`, no ground surface, no sun)
/// at 1 m, 1, 10 and 100 km, for view elevations in 0.01° steps across ±0.1° around the
/// horizontal and around the geometric horizon (where the view ray starts to hit the ground
/// and the tables switch halves of their mu axis). The sun at 45° elevation, azimuth 90°.
/// Physics: smooth on each side of the geometric horizon, but not linear in angle (below it,
/// the distance to the ground falls like `R(δ − sqrt(δ² − δ_h²))`), and a true jump at it (a
/// ray that grazes the ground stops at the tangent point, one that misses it goes on). So the
/// check divides the tables' radiance by single scattering computed without tables
/// (`integrate::single_scattering_direct`, adaptive quadrature, which carries the geometry)
/// and asks that ratio to be smooth. Pass: per band, the ratio at every sample whose
/// neighbours are on its side of the geometric horizon is within 1 % of its neighbours' mean.
/// (With Bruneton's r axis, `x_r = rho/H`, 1 m was blended between the ground texel and one
/// at 62 m and the ground side was 7.6 % off at 1 m; with `x_r = sqrt(rho/H)`, see
/// `mapping::scattering_unit_r`, and 48 r texels, the worst is 0.15 %.)
#[test]
fn horizon_has_no_seam_besides_the_ground() {
    use skyscatter::integrate::{single_scattering_direct, single_scattering_radiance};
    use skyscatter::mapping::{ray_intersects_ground, Shell};
    let scene = scene();
    let atm = scene.atmosphere;
    let shell = Shell::of(atm);
    let bottom = atm.bottom_radius_km;
    let sun = DVec3::new(0.0, 0.5f64.sqrt(), 0.5f64.sqrt());
    let mut failures = Vec::new();
    let mut worst = 0.0f64;
    let mut jumps = Vec::new();
    for altitude_km in [0.001, 1.0, 10.0, 100.0] {
        let r = bottom + altitude_km;
        let camera = DVec3::new(0.0, 0.0, r);
        let horizon_degrees = -(1.0 - (bottom / r).powi(2)).sqrt().asin().to_degrees();
        for centre in [0.0, horizon_degrees] {
            // (tables / single scattering per band, hits the ground); None outside the air.
            let samples: Vec<Option<(DVec3, bool)>> = (-11..=11)
                .map(|k| {
                    let view = elevation_direction(centre + 0.01 * k as f64, false);
                    let (mu, mu_s, nu) = (view.z, sun.z, view.dot(sun));
                    let ground = ray_intersects_ground(&shell, r, mu);
                    let table = scene.sky_radiance(camera, view, sun).0;
                    if altitude_km > atm.top_radius_km - bottom || table == DVec3::ZERO {
                        return None;
                    }
                    let (ray, mie) = single_scattering_direct(atm, r, mu, mu_s, nu, ground);
                    let single = single_scattering_radiance(atm, ray, mie, nu);
                    Some((table / single, ground))
                })
                .collect();
            for k in 1..samples.len() - 1 {
                let (Some(prev), Some(here), Some(next)) =
                    (samples[k - 1], samples[k], samples[k + 1])
                else {
                    continue;
                };
                if prev.1 != here.1 {
                    jumps.push(format!(
                        "{altitude_km} km: ratio {:.3?} → {:.3?}",
                        prev.0.to_array(),
                        here.0.to_array()
                    ));
                }
                if prev.1 != here.1 || next.1 != here.1 {
                    continue;
                }
                let trend = (prev.0 + next.0) * 0.5;
                for band in 0..3 {
                    let off = (here.0[band] / trend[band] - 1.0).abs();
                    worst = worst.max(off);
                    if off.is_nan() || off >= 0.01 {
                        failures.push(format!(
                            "altitude {altitude_km} km, elevation {:.3}° (horizon {:.4}°, \
                             ground {}), band {band}: tables/single {:.5} vs neighbours' mean \
                             {:.5} ({:.2} %)",
                            centre + 0.01 * (k as f64 - 11.0),
                            horizon_degrees,
                            here.1,
                            here.0[band],
                            trend[band],
                            100.0 * off
                        ));
                    }
                }
            }
        }
    }
    eprintln!(
        "horizon: worst {:.3} %; at the geometric horizon (multiple/single ratio jumps):\n{}",
        100.0 * worst,
        jumps.join("\n")
    );
    assert!(
        failures.is_empty(),
        "worst {:.3} %; {} failures:\n{}",
        100.0 * worst,
        failures.len(),
        failures.join("\n")
    );
}

/// (iii) The camera on the z axis from the ground to 10 000 km (the sun at 45°): radiance
/// (`Scene::radiance`: sky, ground through the air, no sun disc in these views) looking at the
/// nadir, 60° and 78° from it (mu = −1, −0.5, −0.2, while they meet the ground 300 km inside
/// the planet's disc) and at the limb (tangent to the sphere
/// 30 km above the ground, where defined). Physics: continuous in altitude, and constant above
/// the top for a ray that keeps meeting the atmosphere at the same place (nadir). Pass: 1 m
/// below and 1 m above the top differ by < 1 %; on a log-spaced sweep of 400 altitudes every
/// sample is within 1 % of the mean of its neighbours (interpolated in log altitude).
#[test]
fn altitude_sweep_is_continuous_through_the_top_of_the_atmosphere() {
    let scene = scene();
    let bottom = scene.atmosphere.bottom_radius_km;
    let top = scene.atmosphere.top_radius_km;
    let sun = DVec3::new(0.0, 0.5f64.sqrt(), 0.5f64.sqrt());
    // A fixed-mu view is used while it meets the ground 300 km or more inside the planet's
    // disc (its tangent radius r·sqrt(1 − mu²) below bottom − 300 km): beyond, it sweeps
    // over the limb into space, which is a real, fast change.
    let hits_ground_well_inside = move |r: f64, mu: f64| {
        (r * (1.0 - mu * mu).sqrt() < bottom - 300.0)
            .then(|| DVec3::new((1.0 - mu * mu).sqrt(), 0.0, mu))
    };
    // View directions as a function of the camera radius (None where undefined).
    let views: [(&str, ViewAt); 4] = [
        ("nadir", Box::new(|_| Some(-DVec3::Z))),
        (
            "mu -0.5",
            Box::new(move |r| hits_ground_well_inside(r, -0.5)),
        ),
        (
            "mu -0.2",
            Box::new(move |r| hits_ground_well_inside(r, -0.2)),
        ),
        (
            "limb 30 km",
            Box::new(move |r: f64| {
                let tangent = bottom + 30.0;
                (r > tangent + 1.0).then(|| {
                    let mu = -(1.0 - (tangent / r).powi(2)).sqrt();
                    DVec3::new((1.0 - mu * mu).sqrt(), 0.0, mu)
                })
            }),
        ),
    ];
    let radiance = |r: f64, view: DVec3| scene.radiance(DVec3::new(0.0, 0.0, r), view, sun);
    let mut failures = Vec::new();
    let mut worst_top = 0.0f64;
    let mut worst_sweep = 0.0f64;
    for (name, view_at) in &views {
        let (below, above) = (top - 0.001, top + 0.001);
        if let (Some(vb), Some(va)) = (view_at(below), view_at(above)) {
            let (lb, la) = (radiance(below, vb), radiance(above, va));
            for band in 0..3 {
                let off = (la[band] / lb[band] - 1.0).abs();
                worst_top = worst_top.max(off);
                if off.is_nan() || off >= 0.01 {
                    failures.push(format!(
                        "{name}, band {band}: {:e} 1 m below the top, {:e} 1 m above ({:.3} %)",
                        lb[band],
                        la[band],
                        100.0 * off
                    ));
                }
            }
        }
        // Altitudes 1 m … 10 000 km, log-spaced, plus the top itself.
        let mut altitudes: Vec<f64> = (0..400)
            .map(|i| 1e-3 * 1e7f64.powf(i as f64 / 399.0))
            .collect();
        altitudes.push(top - bottom);
        altitudes.sort_by(f64::total_cmp);
        let values: Vec<Option<DVec3>> = altitudes
            .iter()
            .map(|h| view_at(bottom + h).map(|v| radiance(bottom + h, v)))
            .collect();
        for k in 1..altitudes.len() - 1 {
            let (Some(prev), Some(here), Some(next)) = (values[k - 1], values[k], values[k + 1])
            else {
                continue;
            };
            let (lp, lh, ln) = (
                altitudes[k - 1].ln(),
                altitudes[k].ln(),
                altitudes[k + 1].ln(),
            );
            let w = (lh - lp) / (ln - lp);
            let trend = prev * (1.0 - w) + next * w;
            for band in 0..3 {
                let off = (here[band] / trend[band] - 1.0).abs();
                worst_sweep = worst_sweep.max(off);
                if off.is_nan() || off >= 0.01 {
                    failures.push(format!(
                        "{name}, altitude {:.4} km, band {band}: {:e} vs neighbours {:e} ({:.2} %)",
                        altitudes[k],
                        here[band],
                        trend[band],
                        100.0 * off
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "worst at the top {:.4} %, worst in the sweep {:.3} %; failures:\n{}",
        100.0 * worst_top,
        100.0 * worst_sweep,
        failures.join("\n")
    );
    eprintln!(
        "worst at the top {:.4} %, worst in the sweep {:.3} %",
        100.0 * worst_top,
        100.0 * worst_sweep
    );
}

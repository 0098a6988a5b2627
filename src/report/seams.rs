//! Twilight and seam checks of the table path's scalar shading ([`Scene`]), shared by the
//! report and `tests/seams.rs`. Each check looks for discontinuities the physics does not
//! have: the smooth trend of a sampled curve `L_i` is the mean of its neighbours (for ratios,
//! the geometric mean of the neighbouring ratios); a seam is a sample that leaves it, a
//! gradient is not. Luminance here is Rec. 709 of the three channels (a fixed positive
//! combination, which is all a monotonicity or smoothness check needs).

use crate::integrate::{single_scattering_direct, single_scattering_radiance};
use crate::mapping::{ray_intersects_ground, ScatteringParams, Shell};
use crate::render::shade::Scene;
use glam::DVec3;
use std::fmt::Write as _;

/// The outcome of one check: the worst deviation found (a fraction), the limit it is held to,
/// and a line per sample beyond it.
#[derive(Clone, Debug, PartialEq)]
pub struct SeamCheck {
    pub name: &'static str,
    /// What is measured, in one sentence.
    pub what: String,
    pub worst: f64,
    /// Where the worst deviation is.
    pub worst_at: String,
    pub limit: f64,
    pub failures: Vec<String>,
}

impl SeamCheck {
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }
}

/// Rec. 709 luminance of the three channels taken as R, G, B.
fn luminance(v: DVec3) -> f64 {
    0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z
}

/// A unit direction at elevation `degrees` above the horizontal plane of a camera on the z
/// axis, in the x–z plane: `(cos e, 0, sin e)`.
fn elevation_direction(degrees: f64) -> DVec3 {
    let (s, c) = degrees.to_radians().sin_cos();
    DVec3::new(c, 0.0, s)
}

/// Zenith luminance seen from 1 m above the ground while the sun sets from 0° to −18° in
/// 0.1° steps (sun azimuth 0). Physics: it falls monotonically and smoothly (the planet's
/// shadow climbs through the atmosphere). Pass: every step is a fall, and every step's ratio
/// `Y_{i+1}/Y_i` is within 5 % of the geometric mean of its neighbours' ratios.
pub fn twilight_check(scene: &Scene) -> SeamCheck {
    let bottom = scene.atmosphere.bottom_radius_km;
    let camera = DVec3::new(0.0, 0.0, bottom + 0.001);
    let luminances: Vec<f64> = (0..=180)
        .map(|i| {
            let sun = elevation_direction(-0.1 * i as f64);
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
    let mut worst = 0.0f64;
    let mut worst_at = String::new();
    for i in 1..179 {
        let ratio = |k: usize| luminances[k + 1] / luminances[k];
        let trend = (ratio(i - 1) * ratio(i + 1)).sqrt();
        let off = ratio(i) / trend - 1.0;
        if off.abs() > worst {
            worst = off.abs();
            worst_at = format!(
                "step {:.1}° → {:.1}° ({:+.2} %)",
                -0.1 * i as f64,
                -0.1 * (i + 1) as f64,
                100.0 * off
            );
        }
        if off.is_nan() || off.abs() > 0.05 {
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
    SeamCheck {
        name: "twilight",
        what: format!(
            "zenith luminance at 1 m for the sun from 0° to −18° in 0.1° steps falls \
             monotonically ({:.3e} → {:.3e}), each step within 5 % of the trend",
            luminances[0], luminances[180]
        ),
        worst,
        worst_at,
        limit: 0.05,
        failures,
    }
}

/// Sky radiance (in-scattering only, [`Scene::sky_radiance`]) at 1 m, 1 and 10 km (100 km is
/// above the Earth's atmosphere: its rays enter through the top), for view elevations in
/// 0.01° steps across ±0.1° around the horizontal and around the geometric horizon (where
/// the rays start to hit the ground and the tables switch halves of their mu axis); the sun
/// at 45°, azimuth 90°. Physics: smooth on each side of the geometric horizon, but not
/// linear in angle, and a true jump at it; so the check divides the tables' radiance by
/// single scattering computed without tables (adaptive quadrature, which carries the
/// geometry) and asks that ratio to be smooth. Pass: per band, the ratio at every sample
/// whose neighbours are on its side of the geometric horizon is within 1 % of their mean.
pub fn horizon_check(scene: &Scene) -> SeamCheck {
    let atm = scene.atmosphere;
    let shell = Shell::of(atm);
    let bottom = atm.bottom_radius_km;
    let sun = DVec3::new(0.0, 0.5f64.sqrt(), 0.5f64.sqrt());
    let mut failures = Vec::new();
    let mut worst = 0.0f64;
    let mut worst_at = String::new();
    for altitude_km in [0.001, 1.0, 10.0, 100.0] {
        let r = bottom + altitude_km;
        if r >= atm.top_radius_km {
            continue;
        }
        let camera = DVec3::new(0.0, 0.0, r);
        let horizon_degrees = -(1.0 - (bottom / r).powi(2)).sqrt().asin().to_degrees();
        for centre in [0.0, horizon_degrees] {
            // (tables / single scattering per band, hits the ground); None without light.
            let samples: Vec<Option<(DVec3, bool)>> = (-11..=11)
                .map(|k| {
                    let view = elevation_direction(centre + 0.01 * k as f64);
                    let (mu, mu_s, nu) = (view.z, sun.z, view.dot(sun));
                    let ground = ray_intersects_ground(&shell, r, mu);
                    let table = scene.sky_radiance(camera, view, sun).0;
                    if table == DVec3::ZERO {
                        return None;
                    }
                    let (ray, mie) = single_scattering_direct(
                        atm,
                        ScatteringParams::new(r, mu, mu_s, nu, ground),
                    );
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
                if prev.1 != here.1 || next.1 != here.1 {
                    continue;
                }
                let trend = (prev.0 + next.0) * 0.5;
                for band in 0..3 {
                    let off = (here.0[band] / trend[band] - 1.0).abs();
                    if off > worst {
                        worst = off;
                        worst_at = format!(
                            "altitude {altitude_km} km, elevation {:.3}°, band {band}",
                            centre + 0.01 * (k as f64 - 11.0)
                        );
                    }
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
    SeamCheck {
        name: "horizon",
        what: "sky radiance / table-free single scattering across ±0.1° around the horizontal \
               and the geometric horizon at 1 m, 1 km and 10 km, each sample within 1 % of \
               its neighbours' mean on its side of the geometric horizon"
            .to_string(),
        worst,
        worst_at,
        limit: 0.01,
        failures,
    }
}

/// The camera on the z axis from 1 m to 10 000 km (the sun at 45°): radiance
/// ([`Scene::radiance`]: sky, ground through the air) looking at the nadir, at mu = −0.5 and
/// −0.2 (while they meet the ground 300 km or more inside the planet's disc) and at the limb
/// (tangent 30 km above the ground). Physics: continuous in altitude. Pass: 1 m below and
/// 1 m above the top differ by < 1 %, and on a log-spaced sweep of 400 altitudes (plus the
/// top) every sample is within 1 % of its neighbours' trend (interpolated in log altitude).
pub fn altitude_check(scene: &Scene) -> SeamCheck {
    let bottom = scene.atmosphere.bottom_radius_km;
    let top = scene.atmosphere.top_radius_km;
    let sun = DVec3::new(0.0, 0.5f64.sqrt(), 0.5f64.sqrt());
    let well_inside = move |r: f64, mu: f64| {
        (r * (1.0 - mu * mu).sqrt() < bottom - 300.0)
            .then(|| DVec3::new((1.0 - mu * mu).sqrt(), 0.0, mu))
    };
    type ViewAt<'a> = Box<dyn Fn(f64) -> Option<DVec3> + 'a>;
    let views: [(&str, ViewAt); 4] = [
        ("nadir", Box::new(|_| Some(-DVec3::Z))),
        ("mu −0.5", Box::new(move |r| well_inside(r, -0.5))),
        ("mu −0.2", Box::new(move |r| well_inside(r, -0.2))),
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
    let mut worst = 0.0f64;
    let mut worst_at = String::new();
    for (name, view_at) in &views {
        let (below, above) = (top - 0.001, top + 0.001);
        if let (Some(vb), Some(va)) = (view_at(below), view_at(above)) {
            let (lb, la) = (radiance(below, vb), radiance(above, va));
            for band in 0..3 {
                let off = (la[band] / lb[band] - 1.0).abs();
                if off > worst {
                    worst = off;
                    worst_at = format!("{name}, band {band}, across the top");
                }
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
                if off > worst {
                    worst = off;
                    worst_at = format!("{name}, band {band}, {:.4} km", altitudes[k]);
                }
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
    SeamCheck {
        name: "altitude",
        what: "radiance along nadir, mu −0.5, mu −0.2 and limb views from 1 m to 10 000 km: \
               < 1 % across the top of the atmosphere and from each sample to its neighbours' \
               trend"
            .to_string(),
        worst,
        worst_at,
        limit: 0.01,
        failures,
    }
}

/// The three checks.
pub fn all_checks(scene: &Scene) -> Vec<SeamCheck> {
    vec![
        twilight_check(scene),
        horizon_check(scene),
        altitude_check(scene),
    ]
}

/// The report's section on the checks, run on the tables of `setting`.
pub fn markdown(checks: &[SeamCheck], setting: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## Twilight and seam checks\n");
    let _ = writeln!(
        md,
        "On the `{setting}` tables, scalar shading (the same checks run in `tests/seams.rs`).\n"
    );
    let _ = writeln!(
        md,
        "| check | what | worst (where) | limit | result |\n|---|---|---|---|---|"
    );
    for c in checks {
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} % ({}) | {:.0} % | {} |",
            c.name,
            c.what,
            100.0 * c.worst,
            c.worst_at,
            100.0 * c.limit,
            if c.passed() {
                "pass".to_string()
            } else {
                format!("**{} samples beyond**", c.failures.len())
            }
        );
    }
    for c in checks.iter().filter(|c| !c.passed()) {
        let _ = writeln!(md, "\n{} (first 10 of {}):\n", c.name, c.failures.len());
        for f in c.failures.iter().take(10) {
            let _ = writeln!(md, "- {f}");
        }
    }
    md.push('\n');
    md
}

//! Issue 5, part 2: extreme poses and extreme numbers.
//! * 10⁶ random (camera, view, sun) triples through the scalar `Scene::radiance`, cameras
//!   from 1 mm below the ground to 10⁹ km from the planet, with exact ±zenith, exact horizon,
//!   grazing rays and nu = ±1 mixed in: no NaN, no infinity, no negative radiance.
//! * 10⁴ small frames through `render_linear` (the SIMD packets for sky tiles), poses from
//!   `Camera::new` with altitudes from −1 mm to 10⁹ km and fields of view up to 179°: the
//!   same, and a camera asked to stand below the ground is clamped onto it (it sees the lit
//!   ground, exactly as at +1 mm).
//! * The scalar and x8 mappings on a grid of ±0, subnormals, huge values, ±inf and NaN, on
//!   every shell of `fuzzing::FUZZ_SHELLS_KM`, through the checks of the mapping fuzz target.

use glam::DVec3;
use rayon::prelude::*;
use skyscatter::atmosphere::BandAtmosphere;
use skyscatter::fuzzing::{mapping_roundtrip, FUZZ_SHELLS_KM};
use skyscatter::render::camera::{direction, sun_direction, Camera, Projection, View};
use skyscatter::render::frame::render_linear;
use skyscatter::render::output::LinearImage;
use skyscatter::render::shade::Scene;
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::{SplitMix64, TablesFixture};
use std::sync::OnceLock;

/// The table sets poses are shaded with: Earth (f32 and f16), the tiny planet and 1 km of
/// air, at a quarter of the default sizes.
fn scenes() -> &'static [(String, BandAtmosphere, TableSet)] {
    static SETS: OnceLock<Vec<(String, BandAtmosphere, TableSet)>> = OnceLock::new();
    SETS.get_or_init(|| {
        let mut out = Vec::new();
        for name in ["earth", "tiny-planet", "thin-air"] {
            let (atm, tables) = TablesFixture {
                atmosphere: name,
                size_scale: 0.25,
                orders: 3,
                precision: Precision::F32,
            }
            .compute();
            if name == "earth" {
                let f16 = tables.with_precision(Precision::F16);
                out.push(("earth f16".to_string(), atm.clone(), f16));
            }
            out.push((name.to_string(), atm, tables));
        }
        out
    })
}

/// Any unit vector perpendicular to `z`.
fn tangent(z: DVec3, rng: &mut SplitMix64) -> DVec3 {
    let t = z.cross(rng.direction());
    if t.length_squared() > 1e-12 {
        t.normalize()
    } else {
        z.any_orthonormal_vector()
    }
}

/// One random pose: (camera, view, sun) with the edge cases mixed in; the camera radius is
/// one of: 1 mm below the ground, the ground, 1 mm above, the top, the top ± 1e-12
/// relative, 10⁹ km, or log-uniform between 1 mm and 10⁹ km of altitude.
fn pose(atm: &BandAtmosphere, rng: &mut SplitMix64) -> (DVec3, DVec3, DVec3) {
    let bottom = atm.bottom_radius_km;
    let top = atm.top_radius_km;
    let r = match rng.below(10) {
        0 => bottom - 1e-6,
        1 => bottom,
        2 => bottom + 1e-6,
        3 => top,
        4 => top * (1.0 + (rng.unit() - 0.5) * 1e-12),
        5 => 1e9,
        _ => bottom + 10f64.powf(-6.0 + 15.0 * rng.unit()),
    };
    // The camera on the +z axis (so that zenith and horizon are exact), on another axis, or
    // anywhere.
    let up = match rng.below(4) {
        0 | 1 => DVec3::Z,
        2 => [DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, -DVec3::Z][rng.below(5) as usize],
        _ => rng.direction(),
    };
    let camera = up * r;
    let (view, sun) = view_and_sun(atm, camera, rng);
    (camera, view, sun)
}

/// The lowest camera radius shading is asked about: `Camera::new` clamps the altitude to
/// 1 mm (`view.altitude_km.max(1e-6)` in `render/camera.rs`), and so does this test for the
/// poses it feeds `Scene::radiance` directly (see `raw_cameras_at_the_ground`).
fn clamped(atm: &BandAtmosphere, camera: DVec3) -> DVec3 {
    let r = camera.length();
    camera / r * r.max(atm.bottom_radius_km + 1e-6)
}

/// A view and a sun direction for a camera at `camera`, edge cases mixed in.
fn view_and_sun(atm: &BandAtmosphere, camera: DVec3, rng: &mut SplitMix64) -> (DVec3, DVec3) {
    let bottom = atm.bottom_radius_km;
    let top = atm.top_radius_km;
    let r = camera.length();
    let up = camera / r;
    let t = tangent(up, rng);
    // A view at zenith cosine mu in the plane of `up` and `t`.
    let at_mu = |mu: f64| (up * mu + t * (1.0 - mu * mu).max(0.0).sqrt()).normalize();
    let grazing = |radius: f64| -(1.0 - (radius / r).powi(2)).max(0.0).sqrt();
    let view = match rng.below(9) {
        0 => up,
        1 => -up,
        2 => t,
        3 => at_mu(grazing(bottom)),
        4 => at_mu(grazing(top)),
        5 => at_mu(1e-7 * (rng.unit() - 0.5)),
        _ => rng.direction(),
    };
    let sun = match rng.below(9) {
        0 => view,
        1 => -view,
        2 => up,
        3 => -up,
        4 => tangent(up, rng),
        5 => (up * atm.mu_s_min + t * (1.0 - atm.mu_s_min.powi(2)).sqrt()).normalize(),
        _ => rng.direction(),
    };
    (view, sun)
}

#[test]
fn a_million_random_poses_shade_to_finite_non_negative_radiance() {
    const POSES: usize = 1_000_000;
    let sets = scenes();
    let failures: Vec<String> = (0..POSES)
        .into_par_iter()
        .filter_map(|i| {
            let (name, atm, tables) = &sets[i % sets.len()];
            let scene = Scene::new(tables, atm);
            let mut rng = SplitMix64::new(i as u64);
            let (camera, view, sun) = pose(atm, &mut rng);
            let camera = clamped(atm, camera);
            let l = scene.radiance(camera, view, sun);
            (!(l.is_finite() && l.min_element() >= 0.0))
                .then(|| format!("{name}: camera {camera:?} view {view:?} sun {sun:?}: {l}"))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {POSES} poses failed, e.g.\n{}",
        failures.len(),
        failures[..failures.len().min(10)].join("\n")
    );
}

/// `Scene::radiance` given a camera *at* or *below* the ground (no clamp by the caller) sees
/// what the camera 1 mm above it sees: `Scene::clamp_camera` lifts it. Without that lift, at
/// the ground looking down `ground_radiance` found the ground at t ≈ 1e-12 km and normalised
/// a zero vector (NaN), and 1 mm below it found no intersection ahead and returned the
/// degenerate ground half of the table (black).
#[test]
fn raw_cameras_at_the_ground() {
    let (_, atm, tables) = &scenes()[1];
    let scene = Scene::new(tables, atm);
    let bottom = atm.bottom_radius_km;
    let mut bad = Vec::new();
    for i in 0..100_000u64 {
        let mut rng = SplitMix64::new(0xd0 ^ i);
        let up = rng.direction();
        for r in [bottom - 1e-6, bottom, bottom * (1.0 + f64::EPSILON)] {
            let camera = up * r;
            let (view, sun) = view_and_sun(atm, camera, &mut rng);
            let l = scene.radiance(camera, view, sun);
            let want = scene.radiance(clamped(atm, camera), view, sun);
            // Within 1 % of the clamped camera's radiance (1 mm of altitude changes the
            // radiance by far less), or both below 1e-9 of the noon sky.
            let ok = l.is_finite()
                && l.min_element() >= 0.0
                && ((l - want).abs().max_element() <= 0.01 * want.max_element()
                    || l.max_element().max(want.max_element()) < 1e-9);
            if !ok && bad.len() < 10 {
                bad.push(format!(
                    "r = {r}, view {view:?}, sun {sun:?}: {l} vs {want}"
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn ten_thousand_small_frames_are_finite_and_non_negative() {
    const FRAMES: usize = 10_000;
    let sets = scenes();
    let sizes = [(16, 8), (9, 5), (1, 1), (65, 17), (8, 1)];
    let mut pixels = 0;
    for i in 0..FRAMES {
        let (name, atm, tables) = &sets[i % sets.len()];
        let scene = Scene::new(tables, atm);
        let mut rng = SplitMix64::new(0xf4a3e ^ i as u64);
        let pick = |rng: &mut SplitMix64, special: &[f64], lo: f64, hi: f64| {
            let k = rng.below(special.len() as u64 + 2) as usize;
            special
                .get(k)
                .copied()
                .unwrap_or_else(|| lo + (hi - lo) * rng.unit())
        };
        let view = View {
            altitude_km: match rng.below(6) {
                0 => -1e-6,
                1 => 0.0,
                2 => 1e9,
                3 => atm.top_radius_km - atm.bottom_radius_km,
                _ => 10f64.powf(-6.0 + 15.0 * rng.unit()),
            },
            view_zenith_deg: pick(&mut rng, &[0.0, 180.0, 90.0, 89.999_999], 0.0, 180.0),
            view_azimuth_deg: pick(&mut rng, &[0.0, -180.0, 360.0], -360.0, 360.0),
            sun_zenith_deg: pick(&mut rng, &[0.0, 180.0, 90.0, 102.0], 0.0, 180.0),
            sun_azimuth_deg: pick(&mut rng, &[0.0, 180.0], -180.0, 180.0),
            fov_deg: pick(&mut rng, &[179.0, 0.01, 90.0], 0.01, 179.0),
        };
        let (w, h) = sizes[rng.below(sizes.len() as u64) as usize];
        let camera = Camera::new(&view, atm.bottom_radius_km, w, h);
        let mut image = LinearImage::new(w, h);
        render_linear(
            &scene,
            &camera,
            sun_direction(&view),
            Projection::Perspective,
            &mut image,
        );
        if let Some(k) = image.rgb.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
            panic!(
                "{name}, frame {i} ({w}x{h}, {view:?}): pixel ({}, {}) = {}",
                (k / 3) % w,
                k / 3 / w,
                image.rgb[k]
            );
        }
        pixels += w * h;
    }
    assert!(pixels > 100_000, "{pixels} pixels");
}

#[test]
fn a_camera_below_the_ground_is_clamped_onto_it() {
    let (_, atm, tables) = &scenes()[1];
    let scene = Scene::new(tables, atm);
    // Looking straight down at noon: the lit ground, L ≈ albedo/π · E (~0.1/π · 1.5 W m⁻²
    // nm⁻¹ sr⁻¹ per band before the sun's cosine), never black.
    let looking_down = |altitude_km: f64| {
        let view = View {
            altitude_km,
            view_zenith_deg: 180.0,
            view_azimuth_deg: 0.0,
            sun_zenith_deg: 0.0,
            sun_azimuth_deg: 0.0,
            fov_deg: 10.0,
        };
        let camera = Camera::new(&view, atm.bottom_radius_km, 9, 5);
        let mut image = LinearImage::new(9, 5);
        render_linear(
            &scene,
            &camera,
            direction(0.0, 0.0),
            Projection::Perspective,
            &mut image,
        );
        (camera.position, image.rgb)
    };
    let (at_1mm, above) = looking_down(1e-6);
    for below in [-1e-6, -1.0, -1e9, f64::NAN] {
        let (position, image) = looking_down(below);
        assert_eq!(position, at_1mm, "altitude {below}");
        assert_eq!(image, above, "altitude {below}");
    }
    let centre = &above[(2 * 9 + 4) * 3..(2 * 9 + 4) * 3 + 3];
    for c in centre {
        assert!(*c > 0.01 && *c < 1.0, "ground radiance {centre:?}");
    }
}

/// Special f64 values for the mapping grid.
fn specials(bottom: f64, top: f64) -> Vec<f64> {
    vec![
        0.0,
        -0.0,
        f64::from_bits(1),
        -f64::from_bits(1),
        f64::MIN_POSITIVE,
        1e-300,
        1.0,
        -1.0,
        1.0 + f64::EPSILON,
        -1.0 - f64::EPSILON,
        bottom,
        top,
        bottom - 1e-9,
        top * (1.0 + f64::EPSILON),
        1e300,
        f64::MAX,
        -f64::MAX,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ]
}

#[test]
fn mappings_are_total_on_special_values() {
    let mut calls = 0;
    for (shell_index, (bottom, top)) in FUZZ_SHELLS_KM.iter().enumerate() {
        let values = specials(*bottom, *top);
        let n = values.len();
        for (i, r) in values.iter().enumerate() {
            for (j, mu) in values.iter().enumerate() {
                for (k, mu_s) in values.iter().enumerate() {
                    let nu = values[(i + j + k) % n];
                    let u = values[(i + 2 * k) % n];
                    let v = values[(j + 3 * k) % n];
                    // The fuzz target's input format: shell, mu_s_min, sizes, "raw" flags
                    // (all zero: every value is taken bit for bit), then the six values.
                    let mut bytes = vec![shell_index as u8, (i % 5) as u8, (j % 3) as u8, 0];
                    for x in [*r, *mu, *mu_s, nu, u, v] {
                        bytes.extend_from_slice(&x.to_bits().to_le_bytes());
                    }
                    mapping_roundtrip(&bytes);
                    calls += 1;
                }
            }
        }
    }
    assert_eq!(calls, FUZZ_SHELLS_KM.len() * 20 * 20 * 20);
}

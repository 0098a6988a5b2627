//! The scalar shading path on every named view: finite, non-negative radiance everywhere, and
//! the colours physics predicts (blue noon zenith, red sunset near the sun, black space).

use glam::DVec3;
use skyscatter::atmosphere::Atmosphere;
use skyscatter::atmosphere::BandAtmosphere;
use skyscatter::render::camera::{direction, sun_direction, Camera, NAMED_VIEWS};
use skyscatter::render::shade::Scene;
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::TablesFixture;

/// Earth tables at half the default sizes, 4 orders, f16, computed once for all tests here.
fn earth_tables() -> &'static (BandAtmosphere, TableSet) {
    TablesFixture::earth(0.5, 4, Precision::F16).shared()
}

#[test]
fn every_named_view_shades_to_finite_physical_radiance() {
    let (atm, tables) = earth_tables();
    let scene = Scene::new(tables, atm);
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, 64, 36);
        let sun = sun_direction(view);
        for y in 0..36 {
            for x in 0..64 {
                let l = scene.radiance(camera.position, camera.ray(x, y), sun);
                assert!(
                    l.is_finite() && l.min_element() >= 0.0,
                    "{name} ({x}, {y}): {l}"
                );
            }
        }
    }
    let ground = DVec3::new(0.0, 0.0, atm.bottom_radius_km + 0.002);
    // Noon zenith: blue over red by well over 2 (Rayleigh's λ⁻⁴).
    let zenith = scene.radiance(ground, DVec3::Z, direction(30.0, 0.0));
    assert!(zenith.z > 2.0 * zenith.x, "{zenith}");
    // Sunset, 2° from the sun at the horizon: red over blue.
    let near_sun = scene.radiance(ground, direction(88.0, 2.0), direction(89.0, 0.0));
    assert!(near_sun.x > near_sun.z, "{near_sun}");
    // Deep space away from the planet: black.
    let far = DVec3::new(0.0, 0.0, 1e6);
    assert_eq!(
        scene.radiance(far, DVec3::Z, direction(60.0, 0.0)),
        DVec3::ZERO
    );
}

/// Tile classification never changes a pixel: every named view (and a few poses that put the
/// planet, limb or sun across tile corners) is identical bit for bit with classification off.
#[test]
fn tile_classification_never_changes_a_pixel() {
    use skyscatter::render::camera::{Projection, View};
    use skyscatter::render::frame::{render_linear_with, FrameOptions};
    use skyscatter::render::output::LinearImage;
    let (atm, tables) = earth_tables();
    let scene = Scene::new(tables, atm);
    let mut views: Vec<View> = NAMED_VIEWS.iter().map(|(_, v)| *v).collect();
    // The sun in the middle of the far-space frame, beside a small planet; an oblique limb.
    let far = NAMED_VIEWS[6].1;
    views.push(View {
        view_zenith_deg: 178.0,
        sun_zenith_deg: 178.5,
        ..far
    });
    views.push(View {
        // From 2000 km the limb is 49.5° from the nadir: it crosses this frame.
        altitude_km: 2000.0,
        view_zenith_deg: 130.0,
        sun_zenith_deg: 100.0,
        ..far
    });
    let (w, h) = (200, 120);
    for view in &views {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let mut on = LinearImage::new(w, h);
        let mut off = LinearImage::new(w, h);
        // Scalar shading both ways, so only the classification differs.
        let scalar = |classify| FrameOptions {
            classify,
            simd: false,
        };
        let p = Projection::Perspective;
        render_linear_with(&scene, &camera, sun, p, &mut on, scalar(true));
        render_linear_with(&scene, &camera, sun, p, &mut off, scalar(false));
        let same = on
            .rgb
            .iter()
            .zip(&off.rgb)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{view:?}");
        assert!(on.rgb.iter().any(|x| *x > 0.0), "{view:?} is black");
    }
}

/// The packet (SIMD) path agrees with the scalar oracle pixel by pixel on every named view:
/// within 2e-3 relative + 1e-6 of the frame's maximum per channel (f32 lanes against f64
/// scalar arithmetic: the table coordinates agree to ~1e-6, which moves interpolated values by
/// ~1e-4 where the tables are steep, at the horizon; the disc uses θ² ≈ 2(1 − cos θ)).
///
/// Where the radiance itself is ill-conditioned — rays that graze the planet, whose ground
/// point moves by kilometres when the direction moves by 1e-7 rad — f32 directions cannot
/// agree to 2e-3 with f64 ones. Such a pixel passes if the packet's value lies within the
/// tolerance of the range the scalar oracle spans over the f32 direction error (rays tilted
/// by ±2.4e-7 rad, 4 ulps of 1, along the image axes); at most 0.5 % of a frame's pixels may
/// need that allowance.
#[test]
fn simd_packets_agree_with_the_scalar_path_on_every_view() {
    use skyscatter::render::camera::Projection;
    use skyscatter::render::frame::{render_linear_with, FrameOptions};
    use skyscatter::render::output::LinearImage;
    let (atm, tables) = earth_tables();
    let scene = Scene::new(tables, atm);
    let (w, h) = (160, 90);
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let mut simd = LinearImage::new(w, h);
        let mut scalar = LinearImage::new(w, h);
        let on = FrameOptions {
            classify: true,
            simd: true,
        };
        let off = FrameOptions {
            classify: true,
            simd: false,
        };
        render_linear_with(&scene, &camera, sun, Projection::Perspective, &mut simd, on);
        render_linear_with(
            &scene,
            &camera,
            sun,
            Projection::Perspective,
            &mut scalar,
            off,
        );
        let max = scalar.rgb.iter().cloned().fold(0.0f32, f32::max);
        let tolerance = |b: f32| 2e-3 * b.abs() + 1e-6 * max;
        let mut worst = 0.0f32;
        let mut ill_conditioned = 0;
        for (i, (a, b)) in simd.rgb.iter().zip(&scalar.rgb).enumerate() {
            let (x, y, channel) = ((i / 3) % w, (i / 3) / w, i % 3);
            assert!(
                a.is_finite() && *a >= 0.0,
                "{name}: pixel ({x}, {y}) is {a}"
            );
            if (a - b).abs() <= tolerance(*b) {
                worst = worst.max((a - b).abs() / (b.abs() + 1e-6 * max));
                continue;
            }
            const TILT_RAD: f64 = 2.4e-7;
            let ray = camera.ray(x, y);
            let (lo, hi) = [camera.right, -camera.right, camera.up, -camera.up]
                .iter()
                .map(|axis| {
                    let tilted = (ray + *axis * TILT_RAD).normalize();
                    scene.radiance(camera.position, tilted, sun).to_array()[channel] as f32
                })
                .fold((*b, *b), |(lo, hi), v| (lo.min(v), hi.max(v)));
            assert!(
                *a >= lo - tolerance(lo) && *a <= hi + tolerance(hi),
                "{name}: pixel ({x}, {y}) channel {channel}: simd {a} vs scalar {b} \
                 (range {lo}..{hi} over the f32 direction error)"
            );
            ill_conditioned += 1;
        }
        eprintln!(
            "{name}: worst simd/scalar relative difference {worst:e}, {ill_conditioned} \
             ill-conditioned channel values"
        );
        assert!(
            ill_conditioned * 200 <= w * h * 3,
            "{name}: {ill_conditioned} values needed the conditioning allowance"
        );
    }
}

/// The display frame is the tone mapping of the linear frame: on every named view (and a
/// frame whose width leaves a partial tile and a partial packet, 203 = 3·64 + 8 + 3 pixels),
/// in packets and in the scalar path, `render_display`'s pixels are `encode_rgb_to_u32` of its
/// own linear frame bit for bit, that linear frame is `render_linear_with`'s, and
/// `render_display_only` (which tone-maps packets from their lanes, with no linear frame)
/// gives the same pixels.
#[test]
fn display_frames_are_the_tone_mapped_linear_frames() {
    use skyscatter::render::camera::{named_view_exposure, Projection};
    use skyscatter::render::frame::{
        render_display, render_display_only, render_linear_with, FrameOptions,
    };
    use skyscatter::render::output::LinearImage;
    use skyscatter::render::tonemap::{encode_rgb_to_u32, ToneCurve, ToneMapping};
    let (atm, tables) = earth_tables();
    let scene = Scene::new(tables, atm);
    let (w, h) = (203, 37);
    for (i, (name, view)) in NAMED_VIEWS.iter().enumerate() {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let tone = ToneMapping {
            exposure: named_view_exposure(name),
            white_balance: [1.1, 1.0, 0.9],
            curve: ToneCurve::ALL[i % 3],
        };
        for simd in [true, false] {
            let options = FrameOptions {
                classify: true,
                simd,
            };
            let p = Projection::Perspective;
            let mut linear = LinearImage::new(w, h);
            let mut pixels = vec![0u32; w * h];
            render_display(
                &scene,
                &camera,
                sun,
                p,
                &tone,
                options,
                &mut linear,
                &mut pixels,
            );
            let mut reference = LinearImage::new(w, h);
            render_linear_with(&scene, &camera, sun, p, &mut reference, options);
            assert!(
                linear
                    .rgb
                    .iter()
                    .zip(&reference.rgb)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{name} simd {simd}: render_display's linear frame differs"
            );
            let mut encoded = vec![0u32; w * h];
            encode_rgb_to_u32(&linear.rgb, &mut encoded, &tone);
            assert_eq!(pixels, encoded, "{name} simd {simd}");
            let mut only = vec![0u32; w * h];
            render_display_only(&scene, &camera, sun, p, &tone, options, &mut only);
            assert_eq!(only, encoded, "{name} simd {simd}: render_display_only");
            assert!(pixels.iter().any(|p| *p != 0), "{name} is black");
        }
    }
}

/// A scene's colour matrix (the RGB mode's, fitted to Earth) is applied to every pixel of
/// every frame, and to nothing else: on every named view, in packets and in the scalar path,
/// the frame with `K` equals `K ·` the frame without it to 1e-5 relative + 1e-6 of the
/// frame's maximum (f32 lanes against f64), and the display-only frame of the scene with `K`
/// is the encoding of that linear frame.
#[test]
fn colour_matrix_applies_to_every_pixel() {
    use skyscatter::render::camera::Projection;
    use skyscatter::render::frame::{render_display_only, render_linear_with, FrameOptions};
    use skyscatter::render::output::LinearImage;
    use skyscatter::render::tonemap::{encode_rgb_to_u32, ToneMapping};
    use skyscatter::spectral::rgb_colour::fit_rgb_colour;
    let (atm, tables) = earth_tables();
    let k = fit_rgb_colour(&Atmosphere::preset("earth").unwrap()).matrix;
    assert_ne!(k, glam::DMat3::IDENTITY);
    let plain = Scene::new(tables, atm);
    let coloured = Scene::new(tables, atm).with_colour_matrix(k);
    let (w, h) = (96, 54);
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let p = Projection::Perspective;
        for simd in [true, false] {
            let options = FrameOptions {
                classify: true,
                simd,
            };
            let mut without = LinearImage::new(w, h);
            let mut with = LinearImage::new(w, h);
            render_linear_with(&plain, &camera, sun, p, &mut without, options);
            render_linear_with(&coloured, &camera, sun, p, &mut with, options);
            let max = with.rgb.iter().fold(0f32, |m, x| m.max(x.abs())) as f64;
            for (i, (a, b)) in with
                .rgb
                .chunks_exact(3)
                .zip(without.rgb.chunks_exact(3))
                .enumerate()
            {
                let want = k * DVec3::new(b[0] as f64, b[1] as f64, b[2] as f64);
                for c in 0..3 {
                    let got = a[c] as f64;
                    assert!(
                        (got - want[c]).abs() <= 1e-5 * want[c].abs() + 1e-6 * max,
                        "{name} simd {simd} pixel {i} channel {c}: {got} vs K·L {}",
                        want[c]
                    );
                }
            }
            let tone = ToneMapping::default();
            let mut encoded = vec![0u32; w * h];
            encode_rgb_to_u32(&with.rgb, &mut encoded, &tone);
            let mut only = vec![0u32; w * h];
            render_display_only(&coloured, &camera, sun, p, &tone, options, &mut only);
            assert_eq!(only, encoded, "{name} simd {simd}: render_display_only");
        }
    }
}

/// With the RGB mode's matrices per sun elevation, each frame takes the one matrix of its
/// camera (the sun elevation at the camera, moving to the global fit with altitude): on
/// every named view, in packets and in the scalar path, the frame equals the frame of a
/// scene whose only matrix is that one, bit for bit; from the ground under a sun 6° down
/// that matrix is the −6° node's, and from space the global fit.
#[test]
fn each_frame_takes_the_colour_matrix_of_its_camera() {
    use skyscatter::render::camera::Projection;
    use skyscatter::render::frame::{render_linear_with, FrameOptions};
    use skyscatter::render::output::LinearImage;
    use skyscatter::spectral::rgb_colour::fit_rgb_colours;
    let (atm, tables) = earth_tables();
    let matrices = fit_rgb_colours(&Atmosphere::preset("earth").unwrap());
    let per_sun = Scene::new(tables, atm).with_colour_matrices(matrices.clone());
    let (w, h) = (64, 36);
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let k = per_sun
            .frame_colour_matrix(camera.position, sun)
            .expect("a matrix");
        if *name == "twilight" {
            let node = matrices.at_sun((-6.0f64).to_radians().sin());
            let gap = (k - node)
                .to_cols_array()
                .iter()
                .fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(gap < 1e-4, "twilight: {k:?} vs the −6° node {node:?}");
        }
        if camera.position.length() > atm.top_radius_km {
            assert_eq!(k, matrices.global, "{name}");
        }
        let fixed = Scene::new(tables, atm).with_colour_matrix(k);
        for simd in [true, false] {
            let options = FrameOptions {
                classify: true,
                simd,
            };
            let mut a = LinearImage::new(w, h);
            let mut b = LinearImage::new(w, h);
            let p = Projection::Perspective;
            render_linear_with(&per_sun, &camera, sun, p, &mut a, options);
            render_linear_with(&fixed, &camera, sun, p, &mut b, options);
            assert_eq!(a.rgb, b.rgb, "{name} simd {simd}");
        }
    }
}

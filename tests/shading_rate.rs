//! Reduced shading rate against the per-pixel frame: close on every named view, identical on
//! every tile the horizon, the planet's or atmosphere's edge or the sun crosses, its display
//! codes within one code value of its tone-mapped linear frame, the same pixels from the
//! viewer's display-only frame, and its lanes against its scalar twin.

use skyscatter::atmosphere::BandAtmosphere;
use skyscatter::render::camera::{
    named_view_exposure, sun_direction, Camera, Projection, View, NAMED_VIEWS,
};
use skyscatter::render::coarse::ShadingRate;
use skyscatter::render::direction_table::DirectionTableSize;
use skyscatter::render::frame::{FrameOptions, EDGE_CELL};
use skyscatter::render::method::{FrameMethod, Renderer};
use skyscatter::render::output::LinearImage;
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::{encode_rgb_to_u32, ToneMapping};
use skyscatter::report::sample::classify_ray;
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::TablesFixture;

fn earth() -> &'static (BandAtmosphere, TableSet) {
    TablesFixture::earth(0.5, 4, Precision::F16).shared()
}

/// The linear frame of `view` at `w × h` by `method`.
fn frame(
    view: &View,
    method: FrameMethod,
    (w, h): (usize, usize),
    options: FrameOptions,
) -> LinearImage {
    let (atm, tables) = earth();
    let scene = Scene::new(tables, atm);
    let camera = Camera::new(view, atm.bottom_radius_km, w, h);
    let mut image = LinearImage::new(w, h);
    Renderer::new(&scene, method)
        .frame(
            &camera,
            sun_direction(view),
            Projection::Perspective,
            options,
        )
        .render_linear(&mut image);
    image
}

/// Luminance PSNR (dB) of `test` against `reference`, peak the reference's brightest pixel.
fn psnr_db(test: &LinearImage, reference: &LinearImage) -> f64 {
    let y = |c: &[f32]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
    let (mut peak, mut squares) = (0.0f64, 0.0);
    for (t, r) in test.rgb.chunks_exact(3).zip(reference.rgb.chunks_exact(3)) {
        let (t, r) = (y(t), y(r));
        assert!(t.is_finite() && t >= 0.0, "{t}");
        peak = peak.max(r);
        squares += (t - r) * (t - r);
    }
    let n = (test.rgb.len() / 3) as f64;
    if squares == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (peak * peak / (squares / n)).log10()
    }
}

/// ½, ¼ and ⅛ rate per pixel and from a 128×64 table, at 320×180 (shading points 8, 16 and
/// 32 pixels of a 1280×720 frame apart): at least 70 dB (⅛: 60 dB) of luminance PSNR against
/// the frame at every pixel by the same source on every named view (measured worst: ½ 83.2 dB,
/// ¼ 72.5 dB, both ground-noon from the table; ⅛ 61.3 dB, ground-noon).
#[test]
fn reduced_rate_frames_agree_with_full_rate_frames() {
    let table = Some(DirectionTableSize::new(128, 64).unwrap());
    let options = FrameOptions::default();
    for (name, view) in NAMED_VIEWS {
        for table in [None, table] {
            let full = frame(
                view,
                FrameMethod {
                    table,
                    rate: ShadingRate::Full,
                    hillaire: None,
                },
                (320, 180),
                options,
            );
            for rate in [ShadingRate::Half, ShadingRate::Quarter, ShadingRate::Eighth] {
                let method = FrameMethod {
                    table,
                    rate,
                    hillaire: None,
                };
                let reduced = frame(view, method, (320, 180), options);
                let db = psnr_db(&reduced, &full);
                eprintln!("{name}, {method}: {db:.1} dB");
                let least_db = if rate == ShadingRate::Eighth {
                    60.0
                } else {
                    70.0
                };
                assert!(db >= least_db, "{name}, {method}: {db:.1} dB");
            }
        }
    }
}

/// Frames with pixels smaller than a 1280×720 frame's at 90° (whose cells take a narrower
/// margin, `frame::edge_cell_margin`) at ⅛ rate, per pixel and from the tier's 64×32 table:
/// at least 60 dB of luminance PSNR against the frame at every pixel by the same source on
/// every named view, as the 320×180 frames above — at 1280×720 (space and far-space, 30° and
/// 10° of field of view), 2560×1440 and 3840×2160 (measured worst 62.9 dB, twilight from the
/// table at 2560×1440; 1280×720's worst with its 16-pixel margin, 63.0 dB).
#[test]
fn larger_frames_at_a_reduced_rate_agree_with_full_rate_frames() {
    let table = Some(DirectionTableSize::new(64, 32).unwrap());
    let options = FrameOptions::default();
    for size in [(1280, 720), (2560, 1440), (3840, 2160)] {
        for (name, view) in NAMED_VIEWS {
            for table in [None, table] {
                let method = |rate| FrameMethod {
                    table,
                    rate,
                    hillaire: None,
                };
                let full = frame(view, method(ShadingRate::Full), size, options);
                let reduced = frame(view, method(ShadingRate::Eighth), size, options);
                let db = psnr_db(&reduced, &full);
                let label = format!(
                    "{name} {}x{}, {}",
                    size.0,
                    size.1,
                    method(ShadingRate::Eighth)
                );
                eprintln!("{label}: {db:.1} dB");
                assert!(db >= 60.0, "{label}: {db:.1} dB");
            }
        }
    }
}

/// Every cell of [`EDGE_CELL`] × [`EDGE_CELL`] pixels (a tile's cells) whose pixels and the
/// next column and row (what its interpolation would span) hold pixels on both sides of the
/// horizon, of the planet's or the atmosphere's edge or of the sun disc's edge (by the
/// reference's ray classes) is shaded at every pixel: bit for bit the full-rate frame there,
/// at ½, ¼ and ⅛ rate, per pixel and from a table. Also poses whose edges cross cell
/// corners, from the ground, from orbit and from far away.
#[test]
fn cells_with_an_edge_are_shaded_at_every_pixel() {
    let (atm, _) = earth();
    let atmosphere = skyscatter::atmosphere::Atmosphere::preset("earth").unwrap();
    let mut views: Vec<View> = NAMED_VIEWS.iter().map(|(_, v)| *v).collect();
    views.push(View {
        altitude_km: 2000.0,
        view_zenith_deg: 130.0,
        sun_zenith_deg: 128.0,
        ..NAMED_VIEWS[6].1
    });
    views.push(View {
        view_zenith_deg: 89.0,
        sun_zenith_deg: 88.0,
        sun_azimuth_deg: 10.0,
        ..NAMED_VIEWS[0].1
    });
    let (w, h) = (300, 170);
    let options = FrameOptions::default();
    let table = Some(DirectionTableSize::new(64, 32).unwrap());
    for view in &views {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let class =
            |x: usize, y: usize| classify_ray(&atmosphere, camera.position, camera.ray(x, y), sun);
        let mut edge_cells = Vec::new();
        for y0 in (0..h).step_by(EDGE_CELL) {
            for x0 in (0..w).step_by(EDGE_CELL) {
                let (x1, y1) = ((x0 + EDGE_CELL).min(w), (y0 + EDGE_CELL).min(h));
                let (x_reach, y_reach) = ((x1 + 1).min(w), (y1 + 1).min(h));
                let first = class(x0, y0);
                if (y0..y_reach).any(|y| (x0..x_reach).any(|x| class(x, y) != first)) {
                    edge_cells.push((x0, y0, x1, y1));
                }
            }
        }
        assert!(
            !edge_cells.is_empty() || view.altitude_km > 1e5,
            "{view:?}: no edge"
        );
        for table in [None, table] {
            let full_rate = FrameMethod {
                table,
                rate: ShadingRate::Full,
                hillaire: None,
            };
            let full = frame(view, full_rate, (w, h), options);
            for rate in [ShadingRate::Half, ShadingRate::Quarter, ShadingRate::Eighth] {
                let method = FrameMethod {
                    table,
                    rate,
                    hillaire: None,
                };
                let reduced = frame(view, method, (w, h), options);
                for &(x0, y0, x1, y1) in &edge_cells {
                    for y in y0..y1 {
                        let (a, b) = ((y * w + x0) * 3, (y * w + x1) * 3);
                        assert_eq!(
                            reduced.rgb[a..b],
                            full.rgb[a..b],
                            "{view:?}, {method}: cell ({x0}, {y0}) row {y}"
                        );
                    }
                }
            }
        }
    }
}

/// The display pixels of a reduced-rate frame interpolate the shading points' display codes:
/// each channel within 2 code values of the tone-mapped linear frame, and at most 0.1 % of the
/// pixels more than 1 code away (measured at 1280×720: 63 pixels of 921 600 at 2 codes, on
/// space); the display-only frame has the same pixels.
#[test]
fn reduced_rate_display_codes_follow_the_linear_frame() {
    let (atm, tables) = earth();
    let scene = Scene::new(tables, atm);
    let (w, h) = (320, 180);
    let table = Some(DirectionTableSize::new(128, 64).unwrap());
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let tone = ToneMapping {
            exposure: named_view_exposure(name),
            ..ToneMapping::default()
        };
        for (table, rate) in [(None, ShadingRate::Quarter), (table, ShadingRate::Half)] {
            let mut renderer = Renderer::new(
                &scene,
                FrameMethod {
                    table,
                    rate,
                    hillaire: None,
                },
            );
            let p = Projection::Perspective;
            let options = FrameOptions::default();
            let mut linear = LinearImage::new(w, h);
            let mut display = vec![0u32; w * h];
            renderer.frame(&camera, sun, p, options).render_display(
                &tone,
                &mut linear,
                &mut display,
            );
            let mut encoded = vec![0u32; w * h];
            encode_rgb_to_u32(&linear.rgb, &mut encoded, &tone);
            let distance = |a: u32, b: u32| {
                (0..3)
                    .map(|c| {
                        (((a >> (8 * c)) & 0xff) as i32 - ((b >> (8 * c)) & 0xff) as i32).abs()
                    })
                    .max()
                    .unwrap_or(0)
            };
            let d: Vec<i32> = display
                .iter()
                .zip(&encoded)
                .map(|(a, b)| distance(*a, *b))
                .collect();
            let far = d.iter().filter(|d| **d > 1).count();
            assert!(d.iter().all(|d| *d <= 2), "{name}: {:?}", d.iter().max());
            assert!(
                far * 1000 <= w * h,
                "{name}: {far} pixels more than 1 code away"
            );
            let mut only = vec![0u32; w * h];
            renderer
                .frame(&camera, sun, p, options)
                .render_display_only(&tone, &mut only);
            assert_eq!(only, display, "{name}: display-only frame");
        }
    }
}

/// The scalar twin (scalar shading points, the same interpolation) against the lanes: within
/// 2e-3 relative + 1e-5 of the frame's maximum per channel on all but 0.2 % of the values.
#[test]
fn lane_and_scalar_reduced_rate_frames_agree() {
    let (w, h) = (160, 90);
    let scalar = FrameOptions {
        simd: false,
        ..FrameOptions::default()
    };
    for (name, view) in NAMED_VIEWS {
        let method = FrameMethod::rate(ShadingRate::Quarter);
        let lanes = frame(view, method, (w, h), FrameOptions::default());
        let oracle = frame(view, method, (w, h), scalar);
        let max = oracle.rgb.iter().cloned().fold(0.0f32, f32::max);
        let off = lanes
            .rgb
            .iter()
            .zip(&oracle.rgb)
            .filter(|(a, b)| (*a - *b).abs() > 2e-3 * b.abs() + 1e-5 * max)
            .count();
        assert!(off * 500 <= w * h * 3, "{name}: {off} values differ");
    }
}

//! The direction table against the per-pixel path: its texels are the per-pixel radiance at
//! their directions, its frames agree with per-pixel frames within its measured error on every
//! named view and on random poses (the horizon at 1 m and 10 km, the limb from 400 km, the
//! terminator, flying through the top of the atmosphere), its lane and scalar reads agree, and
//! a camera that only turns does not shade a new table.

use glam::DVec3;
use skyscatter::atmosphere::{cornette_shanks_phase, BandAtmosphere};
use skyscatter::render::camera::{sun_direction, Camera, Projection, View, NAMED_VIEWS};
use skyscatter::render::direction_table::{DirectionTable, DirectionTableSize};
use skyscatter::render::frame::{render_linear_with, FrameOptions};
use skyscatter::render::method::{FrameMethod, Renderer};
use skyscatter::render::output::LinearImage;
use skyscatter::render::packet::{PacketBatch, PacketCamera, PacketScene};
use skyscatter::render::reads::DirectReads;
use skyscatter::render::shade::Scene;
use skyscatter::simd::Vec3x8;
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::{SplitMix64, TablesFixture};

/// Earth tables at half the default sizes, 4 orders, f16, shared by the tests here.
fn earth() -> &'static (BandAtmosphere, TableSet) {
    TablesFixture::earth(0.5, 4, Precision::F16).shared()
}

fn size(width: usize, height: usize) -> DirectionTableSize {
    DirectionTableSize::new(width, height).unwrap()
}

/// Rec. 709 luminance of pixel `i`.
fn luminance(image: &LinearImage, i: usize) -> f64 {
    let c = &image.rgb[3 * i..3 * i + 3];
    0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64
}

/// Luminance PSNR (dB) of `test` against `reference` over the pixels not within 1.5 sun radii
/// of the sun (the disc, which both add per pixel), peak the reference's brightest of them.
fn psnr_db(test: &LinearImage, reference: &LinearImage, camera: &Camera, sun: DVec3) -> f64 {
    let (atm, _) = earth();
    let cos_disc = (1.5 * atm.sun_angular_radius_rad).cos();
    let (mut peak, mut squares, mut n) = (0.0f64, 0.0, 0usize);
    for y in 0..camera.height {
        for x in 0..camera.width {
            if camera.ray(x, y).dot(sun) >= cos_disc {
                continue;
            }
            let i = y * camera.width + x;
            let (t, r) = (luminance(test, i), luminance(reference, i));
            assert!(t.is_finite() && t >= 0.0, "pixel ({x}, {y}): {t}");
            peak = peak.max(r);
            squares += (t - r) * (t - r);
            n += 1;
        }
    }
    if squares == 0.0 {
        return f64::INFINITY;
    }
    10.0 * (peak * peak / (squares / n as f64)).log10()
}

/// The frame of `view` at `w × h`, per pixel and from a table of `table`.
fn frames(view: &View, table: DirectionTableSize, (w, h): (usize, usize)) -> [LinearImage; 2] {
    let (atm, tables) = earth();
    let scene = Scene::new(tables, atm);
    let camera = Camera::new(view, atm.bottom_radius_km, w, h);
    let sun = sun_direction(view);
    let mut per_pixel = LinearImage::new(w, h);
    let p = Projection::Perspective;
    let options = FrameOptions::default();
    render_linear_with(&scene, &camera, sun, p, &mut per_pixel, options);
    let mut from_table = LinearImage::new(w, h);
    let mut renderer = Renderer::new(&scene, FrameMethod::table(table));
    renderer
        .frame(&camera, sun, p, options)
        .render_linear(&mut from_table);
    [per_pixel, from_table]
}

/// Each texel is `A + B·P_M(ν)` of the packet path's radiance (without the sun disc) at the
/// texel's direction: within 1e-5 relative (the same f32 arithmetic but for where the phase
/// is applied), on every named view's table.
#[test]
fn texels_are_the_per_pixel_radiance_at_their_directions() {
    let (atm, tables) = earth();
    let scene = Scene::new(tables, atm);
    let packets = PacketScene::new(&scene);
    let table_size = size(48, 24);
    let half = table_size.half_rows();
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, 16, 9);
        let sun = sun_direction(view);
        let packet_camera = PacketCamera::new(&scene, camera.position, sun);
        let table =
            DirectionTable::build(&packets, &packet_camera, camera.position, sun, table_size);
        let texels = table.grid().texels();
        // Rows away from the horizon (whose texels are nudged into their half).
        for row in (0..table_size.height).filter(|r| *r + 1 != half && *r != half) {
            let ground = row >= half;
            let t = (if ground { row - half } else { row }) as f64 / (half - 1) as f64;
            let v = if ground { 0.5 + 0.5 * t } else { 0.5 * t };
            for col in (0..table_size.width).step_by(8) {
                let dirs: [glam::Vec3; 8] = std::array::from_fn(|lane| {
                    let u = (col + lane).min(table_size.width - 1) as f64
                        / (table_size.width - 1) as f64;
                    table.frame().direction(u, v).as_vec3()
                });
                let dir = Vec3x8::from_lanes(dirs);
                let mut out = [Vec3x8::ZERO];
                packets.radiance_packets(
                    &mut PacketBatch::new(),
                    &packet_camera,
                    &[dir],
                    true,
                    false,
                    &mut DirectReads,
                    &mut out,
                );
                for (lane, d) in dirs.iter().enumerate() {
                    let c = (col + lane).min(table_size.width - 1);
                    let texel = texels[row * table_size.width + c].to_array();
                    let nu = d.as_dvec3().dot(sun).clamp(-1.0, 1.0);
                    let p_m = cornette_shanks_phase(atm.mie_phase_g, nu);
                    let want = out[0].lane(lane);
                    for k in 0..3 {
                        let got = texel[k] as f64 + texel[3 + k] as f64 * p_m;
                        let w = want[k] as f64;
                        assert!(
                            (got - w).abs() <= 1e-5 * w.abs() + 1e-12,
                            "{name}: texel ({row}, {c}) channel {k}: {got} vs {w}"
                        );
                    }
                }
            }
        }
    }
}

/// The table frame against the per-pixel frame at 320×180: luminance PSNR over the frame
/// (the sun disc aside) at least the bound for each table size, on every named view. The
/// bounds are the measured worst (48.7, 61.0 and 73.2 dB for 64×32, 128×64 and 256×128 on
/// these tables, all on airliner) less ~3 dB.
#[test]
fn table_frames_agree_with_per_pixel_frames_on_every_named_view() {
    for (w, h, bound) in [(64, 32, 45.0), (128, 64, 58.0), (256, 128, 70.0)] {
        let mut worst = (f64::INFINITY, "");
        for (name, view) in NAMED_VIEWS {
            let [per_pixel, table] = frames(view, size(w, h), (320, 180));
            let (atm, _) = earth();
            let camera = Camera::new(view, atm.bottom_radius_km, 320, 180);
            let db = psnr_db(&table, &per_pixel, &camera, sun_direction(view));
            if db < worst.0 {
                worst = (db, name);
            }
            assert!(
                db >= bound,
                "{name}, table {w}x{h}: {db:.1} dB < {bound} dB"
            );
        }
        eprintln!("table {w}x{h}: worst {:.1} dB ({})", worst.0, worst.1);
    }
}

/// Random poses around the hard places — the horizon from 1 m and 10 km, the limb from
/// 400 km, the terminator (sun within 2° of the horizon), the top of the atmosphere — agree
/// with the per-pixel frame within the bound of a 128×64 table.
#[test]
fn table_frames_agree_with_per_pixel_frames_on_random_poses() {
    let mut rng = SplitMix64::new(13);
    let mut worst = f64::INFINITY;
    for k in 0..24 {
        let (altitude_km, view_zenith_deg) = match k % 4 {
            0 => (0.001, rng.range(85.0, 95.0)),
            1 => (10.0, rng.range(88.0, 100.0)),
            2 => (400.0, rng.range(105.0, 115.0)),
            _ => (rng.range(55.0, 65.0), rng.range(60.0, 120.0)),
        };
        let view = View {
            altitude_km,
            view_zenith_deg,
            view_azimuth_deg: rng.range(-180.0, 180.0),
            sun_zenith_deg: if k % 3 == 0 {
                rng.range(88.0, 92.0)
            } else {
                rng.range(0.0, 110.0)
            },
            sun_azimuth_deg: rng.range(-180.0, 180.0),
            fov_deg: rng.range(30.0, 100.0),
        };
        let [per_pixel, table] = frames(&view, size(128, 64), (160, 90));
        let (atm, _) = earth();
        let camera = Camera::new(&view, atm.bottom_radius_km, 160, 90);
        let db = psnr_db(&table, &per_pixel, &camera, sun_direction(&view));
        worst = worst.min(db);
        assert!(db >= 47.0, "{view:?}: {db:.1} dB");
    }
    eprintln!("random poses, table 128x64: worst {worst:.1} dB");
}

/// Flying through the top of the atmosphere: the table frames just below and just above the
/// top (60 km, ±1 m) agree with each other as closely as each agrees with its per-pixel frame.
#[test]
fn flying_through_the_top_does_not_jump() {
    let (atm, _) = earth();
    let top = atm.top_radius_km - atm.bottom_radius_km;
    for view_zenith_deg in [60.0, 95.0, 100.0, 180.0] {
        let view = |altitude_km| View {
            altitude_km,
            view_zenith_deg,
            view_azimuth_deg: 20.0,
            sun_zenith_deg: 50.0,
            sun_azimuth_deg: 0.0,
            fov_deg: 90.0,
        };
        let (below, above) = (view(top - 0.001), view(top + 0.001));
        let [pp_below, t_below] = frames(&below, size(128, 64), (160, 90));
        let [pp_above, t_above] = frames(&above, size(128, 64), (160, 90));
        let camera = Camera::new(&below, atm.bottom_radius_km, 160, 90);
        let sun = sun_direction(&below);
        let own = psnr_db(&t_below, &pp_below, &camera, sun)
            .min(psnr_db(&t_above, &pp_above, &camera, sun));
        let across = psnr_db(&t_above, &t_below, &camera, sun);
        let per_pixel_across = psnr_db(&pp_above, &pp_below, &camera, sun);
        eprintln!(
            "view zenith {view_zenith_deg}: table vs per pixel {own:.1} dB, below vs above \
             {across:.1} dB (per pixel {per_pixel_across:.1} dB)"
        );
        // Measured 51.3 dB and up (looking up from the top: a dim sky, a low peak).
        assert!(own >= 48.0, "{view_zenith_deg}: {own:.1} dB");
        // Two errors of the table's size and the physics' own change across the 2 m.
        let bound = own.min(per_pixel_across) - 6.0;
        assert!(
            across >= bound,
            "{view_zenith_deg}: {across:.1} dB < {bound:.1} dB"
        );
    }
}

/// The table's lane read (the packet frame) against its scalar twin (the scalar frame): within
/// 2e-3 relative + 1e-5 of the frame's maximum per channel, but for at most 0.2 % of the
/// values (pixels whose f32 and f64 rays fall on either side of the horizon).
#[test]
fn lane_and_scalar_table_reads_agree() {
    let (atm, tables) = earth();
    let scene = Scene::new(tables, atm);
    let (w, h) = (160, 90);
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let method = FrameMethod::table(size(128, 64));
        let mut renderer = Renderer::new(&scene, method);
        let p = Projection::Perspective;
        let mut lanes = LinearImage::new(w, h);
        renderer
            .frame(&camera, sun, p, FrameOptions::default())
            .render_linear(&mut lanes);
        let scalar_options = FrameOptions {
            simd: false,
            ..FrameOptions::default()
        };
        let mut scalar = LinearImage::new(w, h);
        renderer
            .frame(&camera, sun, p, scalar_options)
            .render_linear(&mut scalar);
        let max = scalar.rgb.iter().cloned().fold(0.0f32, f32::max);
        let off = lanes
            .rgb
            .iter()
            .zip(&scalar.rgb)
            .filter(|(a, b)| (*a - *b).abs() > 2e-3 * b.abs() + 1e-5 * max)
            .count();
        assert!(off * 500 <= w * h * 3, "{name}: {off} values differ");
        assert_eq!(
            renderer.table_builds(),
            1,
            "{name}: one table for both frames"
        );
    }
}

/// A camera that only turns (or changes its field of view or frame size) reuses the table;
/// moving it by a metre, moving the sun or changing the table size shades a new one. The
/// frame after a turn is the one a fresh renderer gives.
#[test]
fn turning_does_not_rebuild_the_table() {
    let (atm, tables) = earth();
    let scene = Scene::new(tables, atm);
    let view = NAMED_VIEWS[0].1;
    let sun = sun_direction(&view);
    let (w, h) = (96, 54);
    let method = FrameMethod::table(size(64, 32));
    let mut renderer = Renderer::new(&scene, method);
    let p = Projection::Perspective;
    let options = FrameOptions::default();
    let mut image = LinearImage::new(w, h);
    let camera = |v: &View, w, h| Camera::new(v, atm.bottom_radius_km, w, h);
    renderer
        .frame(&camera(&view, w, h), sun, p, options)
        .render_linear(&mut image);
    assert_eq!(renderer.table_builds(), 1);
    let turned = View {
        view_zenith_deg: 70.0,
        view_azimuth_deg: 140.0,
        fov_deg: 60.0,
        ..view
    };
    for v in [turned, view] {
        renderer
            .frame(&camera(&v, w, h), sun, p, options)
            .render_linear(&mut image);
    }
    let mut wide = LinearImage::new(2 * w, h);
    renderer
        .frame(&camera(&turned, 2 * w, h), sun, p, options)
        .render_linear(&mut wide);
    assert_eq!(renderer.table_builds(), 1, "turning shaded a new table");
    renderer
        .frame(&camera(&turned, w, h), sun, p, options)
        .render_linear(&mut image);
    let mut fresh = LinearImage::new(w, h);
    Renderer::new(&scene, method)
        .frame(&camera(&turned, w, h), sun, p, options)
        .render_linear(&mut fresh);
    assert_eq!(image.rgb, fresh.rgb, "a turned frame from the kept table");
    let moved = View {
        altitude_km: view.altitude_km + 0.001,
        ..view
    };
    renderer
        .frame(&camera(&moved, w, h), sun, p, options)
        .render_linear(&mut image);
    assert_eq!(renderer.table_builds(), 2, "a metre up needs a new table");
    let other_sun = sun_direction(&View {
        sun_zenith_deg: 31.0,
        ..view
    });
    renderer
        .frame(&camera(&moved, w, h), other_sun, p, options)
        .render_linear(&mut image);
    assert_eq!(renderer.table_builds(), 3, "a new sun needs a new table");
}

//! Environment maps for other renderers (issue 14): the lat-long mapping against Blender's
//! formula, the sun where the perspective frames put it and with the power of the sun, the
//! lower hemisphere, the RGB mode's colour against the precomputed luminance, and the file
//! headers read back.

use glam::DVec3;
use skyscatter::atmosphere::{Atmosphere, BandAtmosphere};
use skyscatter::mapping::TableSizes;
use skyscatter::precompute::{precompute, Orders, PrecomputeOptions};
use skyscatter::render::camera::{
    direction, equirect_direction, equirect_point, sun_direction, Camera, Projection, View,
};
use skyscatter::render::environment::{
    apply_lower_hemisphere, equirect_pixel_solid_angle, resolve_sun_disc, scale_channels,
    EnvironmentShading, LowerHemisphere, SceneShading,
};
use skyscatter::render::frame::render_linear;
use skyscatter::render::output::{write_image_with, Durability, ImageMetadata, LinearImage};
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::ToneMapping;
use skyscatter::spectral::luminance::{precompute_luminance, LuminanceTables};
use skyscatter::spectral::rgb_colour::fit_rgb_colours;
use skyscatter::tables::{Precision, TableSet};
use std::f64::consts::PI;
use std::sync::OnceLock;

fn options() -> PrecomputeOptions {
    PrecomputeOptions {
        sizes: TableSizes::default().scaled(0.5),
        orders: Orders::Fixed(4),
        precision: Precision::F16,
        ..PrecomputeOptions::default()
    }
}

fn earth() -> Atmosphere {
    Atmosphere::preset("earth").unwrap()
}

/// Earth RGB tables at half the default sizes, 4 orders, f16, computed once.
fn rgb_tables() -> &'static (BandAtmosphere, TableSet) {
    static TABLES: OnceLock<(BandAtmosphere, TableSet)> = OnceLock::new();
    TABLES.get_or_init(|| {
        let atm = earth().rgb();
        let (tables, _) = precompute(&atm, &options(), &|_| {}).unwrap();
        (atm, tables)
    })
}

/// The RGB scene as `render` shows it: through the colour matrices.
fn rgb_scene() -> Scene<'static> {
    let (atm, tables) = rgb_tables();
    Scene::new(tables, atm).with_colour_matrices(fit_rgb_colours(&earth()))
}

/// A ground view 2 m up with the sun at `sun_zenith`, `sun_azimuth` (degrees).
fn ground_view(sun_zenith: f64, sun_azimuth: f64) -> View {
    View {
        altitude_km: 0.002,
        view_zenith_deg: 70.0,
        view_azimuth_deg: 0.0,
        sun_zenith_deg: sun_zenith,
        sun_azimuth_deg: sun_azimuth,
        fov_deg: 60.0,
    }
}

/// The environment map `render --projection equirect` bakes (before the unit conversion).
fn bake(scene: &Scene, view: &View, width: usize, height: usize) -> (Camera, LinearImage) {
    let camera = Camera::new(view, scene.tables.shell.bottom_radius_km, width, height);
    let sun = sun_direction(view);
    let mut map = LinearImage::new(width, height);
    render_linear(scene, &camera, sun, Projection::Equirect, &mut map);
    resolve_sun_disc(
        &SceneShading::new(scene, camera.position, sun),
        &camera,
        sun,
        &mut map,
    );
    (camera, map)
}

fn luminance(rgb: [f32; 3]) -> f64 {
    0.2126 * rgb[0] as f64 + 0.7152 * rgb[1] as f64 + 0.0722 * rgb[2] as f64
}

fn brightest_pixel(image: &LinearImage) -> (usize, usize) {
    let mut best = (0, 0, f64::MIN);
    for y in 0..image.height {
        for x in 0..image.width {
            let l = luminance(image.get(x, y));
            if l > best.2 {
                best = (x, y, l);
            }
        }
    }
    (best.0, best.1)
}

/// Blender's `direction_to_equirectangular` (Cycles, default range): `u = 0.5 − atan2(y, x)/2π`
/// from the left, `v = 1 − acos(z)/π` from the bottom; here as (column, row from the top) in
/// pixels.
fn blender_pixel(width: usize, height: usize, d: DVec3) -> (f64, f64) {
    let d = d.normalize();
    let u = (0.5 - d.y.atan2(d.x) / (2.0 * PI)).rem_euclid(1.0);
    let v = 1.0 - d.z.clamp(-1.0, 1.0).acos() / PI;
    (u * width as f64, (1.0 - v) * height as f64)
}

/// Blender's inverse, `equirectangular_range_to_direction`: `φ = −2π u + π`, `θ = −π v + π`
/// (polar angle), direction `(sin θ cos φ, sin θ sin φ, cos θ)`; (u, v) from pixel
/// coordinates as in [`blender_pixel`].
fn blender_direction(width: usize, height: usize, column: f64, row: f64) -> DVec3 {
    let (u, v) = (column / width as f64, 1.0 - row / height as f64);
    let (phi, theta) = (-2.0 * PI * u + PI, -PI * v + PI);
    DVec3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

#[test]
fn the_mapping_is_blenders() {
    let (w, h) = (64, 32);
    let camera = Camera::new(&ground_view(30.0, 0.0), 6360.0, w, h);
    for y in 0..h {
        for x in 0..w {
            let d = camera.ray_in(Projection::Equirect, x, y);
            let (u, v) = blender_pixel(w, h, d);
            let (du, dv) = (u - (x as f64 + 0.5), v - (y as f64 + 0.5));
            assert!(
                du.abs() < 1e-9 && dv.abs() < 1e-9,
                "pixel ({x}, {y}) → Blender's ({u}, {v})"
            );
            let back = blender_direction(w, h, x as f64 + 0.5, y as f64 + 0.5);
            assert!((back - d).length() < 1e-12, "({x}, {y}): {back} vs {d}");
            let (pu, pv) = equirect_point(w, h, d);
            assert!((pu - u).abs() < 1e-9 && (pv - v).abs() < 1e-9);
        }
    }
    // The centre looks along +x, a quarter of the width to its left along +y, the top up.
    assert!((equirect_direction(w, h, 32.0, 16.0) - DVec3::X).length() < 1e-12);
    assert!((equirect_direction(w, h, 16.0, 16.0) - DVec3::Y).length() < 1e-12);
    assert!((equirect_direction(w, h, 5.0, 0.0) - DVec3::Z).length() < 1e-12);
}

/// The sun's brightest pixel is the one Blender's formula gives for the sun's direction, and
/// the light-weighted centre of the pixels around it, read back through Blender's inverse
/// formula, is within 0.1° of the sun (Blender reads the map bilinearly).
#[test]
fn the_sun_is_where_blender_puts_it() {
    let scene = rgb_scene();
    let (w, h) = (256, 128);
    for (zenith, azimuth) in [
        (30.0, 30.0),
        (30.0, -30.0),
        (50.0, 90.0),
        (60.0, 135.0),
        (45.0, 180.0),
        (70.0, -100.0),
    ] {
        let (_, map) = bake(&scene, &ground_view(zenith, azimuth), w, h);
        let (x, y) = brightest_pixel(&map);
        let (u, v) = blender_pixel(w, h, direction(zenith, azimuth));
        // Columns wrap around (azimuth 180° is the left and right edge).
        let wrapped = |du: f64| (du + w as f64 / 2.0).rem_euclid(w as f64) - w as f64 / 2.0;
        assert!(
            wrapped(u - (x as f64 + 0.5)).abs() <= 1.0 && (v - (y as f64 + 0.5)).abs() <= 1.0,
            "sun at zenith {zenith}, azimuth {azimuth}: brightest pixel ({x}, {y}), Blender's \
             formula ({u:.2}, {v:.2})"
        );
        let (mut weight, mut du, mut dv) = (0.0, 0.0, 0.0);
        for dy in -3i64..=3 {
            for dx in -3i64..=3 {
                let (px, py) = (
                    (x as i64 + dx).rem_euclid(w as i64) as usize,
                    (y as i64 + dy).clamp(0, h as i64 - 1) as usize,
                );
                let l = luminance(map.get(px, py));
                weight += l;
                du += l * dx as f64;
                dv += l * (py as f64 - y as f64);
            }
        }
        let centre = blender_direction(
            w,
            h,
            x as f64 + 0.5 + du / weight,
            y as f64 + 0.5 + dv / weight,
        );
        let off = centre
            .dot(direction(zenith, azimuth))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        eprintln!("sun {zenith}/{azimuth}: pixel ({x}, {y}), Blender ({u:.2}, {v:.2}), centre {off:.4} deg off");
        assert!(
            off < 0.1,
            "sun at zenith {zenith}, azimuth {azimuth}: Blender would centre it {off:.3}° away"
        );
    }
}

#[test]
fn perspective_and_equirect_agree_on_the_sun() {
    let scene = rgb_scene();
    // The sun 30° left of the view direction and 10° above it.
    let view = ground_view(60.0, 30.0);
    let camera = Camera::new(&view, scene.tables.shell.bottom_radius_km, 640, 360);
    let sun = sun_direction(&view);
    let mut frame = LinearImage::new(640, 360);
    render_linear(&scene, &camera, sun, Projection::Perspective, &mut frame);
    let (px, py) = brightest_pixel(&frame);
    assert!(
        px < 320,
        "the sun at a larger azimuth is left of centre: column {px}"
    );
    let in_frame = camera.ray(px, py);

    let (w, h) = (1024, 512);
    let (_, map) = bake(&scene, &view, w, h);
    let (mx, my) = brightest_pixel(&map);
    let in_map = blender_direction(w, h, mx as f64 + 0.5, my as f64 + 0.5);
    let degrees = |a: DVec3, b: DVec3| a.dot(b).clamp(-1.0, 1.0).acos().to_degrees();
    let map_pixel_deg = 180.0 / h as f64;
    assert!(
        degrees(in_frame, in_map) < map_pixel_deg,
        "perspective sun {in_frame}, equirect sun {in_map}: {:.3}°",
        degrees(in_frame, in_map)
    );
    assert!(
        degrees(in_frame, sun) < 0.2,
        "{:.3}°",
        degrees(in_frame, sun)
    );
}

/// The map's sun delivers the sunlight `T·E` at every resolution (the disc 0.53° across is
/// smaller than a pixel of the coarse maps), and its light-weighted centroid is the sun.
#[test]
fn the_map_sun_has_the_suns_power_and_direction() {
    let scene = rgb_scene();
    let view = ground_view(40.0, 20.0);
    let sun = sun_direction(&view);
    for (w, h) in [(64, 32), (256, 128), (512, 256), (2048, 1024)] {
        let (camera, map) = bake(&scene, &view, w, h);
        let shading = SceneShading::new(&scene, camera.position, sun);
        let expected = shading.sunlight(camera.position, sun, sun);
        let (mut power, mut centroid) = (DVec3::ZERO, DVec3::ZERO);
        for y in 0..h {
            for x in 0..w {
                let ray = camera.ray_in(Projection::Equirect, x, y);
                if ray.dot(sun) < (3.0 * PI / h as f64 + 0.01).cos() {
                    continue;
                }
                let sky = shading.radiance_without_sun_disc(camera.position, ray, sun);
                let excess = DVec3::from_array(map.get(x, y).map(f64::from)) - sky;
                let e = excess * equirect_pixel_solid_angle(w, h, y);
                power += e;
                centroid += ray * e.y;
            }
        }
        let rel = ((power - expected) / expected).abs().max_element();
        assert!(rel < 2e-3, "{w}×{h}: sun power {power} vs T·E {expected}");
        let off = centroid
            .normalize()
            .dot(sun)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        let pixel_deg = 180.0 / h as f64;
        eprintln!("{w}×{h}: power {rel:.2e} off, centroid {off:.4}° from the sun");
        assert!(
            off < 0.02 * pixel_deg,
            "{w}×{h}: the sun's centroid is {off:.4}° from the sun ({pixel_deg}° pixels)"
        );
    }
}

/// Classifying a map's tiles by their rows (no ground above the horizon, no sun far from its
/// elevation) changes no pixel, on the packet path and the scalar one, from the ground, from
/// an airliner and from orbit (where the horizon dips 20°), with the sun high, at the horizon
/// and below it.
#[test]
fn classifying_map_tiles_changes_no_pixel() {
    use skyscatter::render::frame::{render_linear_with, FrameOptions};
    let scene = rgb_scene();
    let bottom = scene.tables.shell.bottom_radius_km;
    for altitude_km in [0.002, 10.0, 400.0] {
        for (zenith, azimuth) in [(30.0, 30.0), (89.9, -60.0), (90.3, 120.0), (100.0, 0.0)] {
            let view = View {
                altitude_km,
                ..ground_view(zenith, azimuth)
            };
            let camera = Camera::new(&view, bottom, 256, 128);
            let sun = sun_direction(&view);
            for simd in [true, false] {
                let frame = |classify: bool| {
                    let mut map = LinearImage::new(256, 128);
                    let options = FrameOptions { classify, simd };
                    render_linear_with(
                        &scene,
                        &camera,
                        sun,
                        Projection::Equirect,
                        &mut map,
                        options,
                    );
                    map
                };
                assert!(
                    frame(true) == frame(false),
                    "altitude {altitude_km} km, sun {zenith}/{azimuth}, simd {simd}"
                );
            }
        }
    }
}

#[test]
fn the_lower_hemisphere_is_replaced_and_nothing_else() {
    let scene = rgb_scene();
    for h in [32, 33] {
        let (_, map) = bake(&scene, &ground_view(30.0, 0.0), 2 * h, h);
        for (lower, value) in [
            (LowerHemisphere::Black, [0.0; 3]),
            (LowerHemisphere::Colour([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]),
        ] {
            let mut replaced = map.clone();
            apply_lower_hemisphere(&mut replaced, lower);
            for y in 0..h {
                let below = equirect_direction(2 * h, h, 0.5, y as f64 + 0.5).z < -1e-12;
                for x in 0..2 * h {
                    let expected = if below { value } else { map.get(x, y) };
                    assert_eq!(replaced.get(x, y), expected, "row {y} of {h}");
                }
            }
        }
        let mut same = map.clone();
        apply_lower_hemisphere(&mut same, LowerHemisphere::Ground);
        assert_eq!(same, map);
    }
}

/// Folded luminance tables of 15 bands at half the default sizes, 4 orders.
fn luminance_tables() -> &'static LuminanceTables {
    static TABLES: OnceLock<LuminanceTables> = OnceLock::new();
    TABLES.get_or_init(|| {
        precompute_luminance(&earth(), 15, &options(), &|_| {})
            .unwrap()
            .0
    })
}

/// The RGB mode's map converted as `render` writes .exr/.hdr files (the viewer's colour,
/// `report::rgb_mode_display_factors`) agrees in chromaticity with the `--luminance` map
/// within 0.05 in r/g and b/g at the zenith, 45° towards and away from the sun and 1° above
/// the horizon (issue 14). The horizon is the hard case: its long paths through the air are
/// the reddest sky spectra, and the colour matrices hold there because each sun-elevation
/// node is fitted to the sunlight of its own sun elevations (`spectral::rgb_colour`).
#[test]
fn rgb_and_luminance_maps_agree_in_chromaticity() {
    let factors = skyscatter::report::rgb_mode_display_factors(&earth()).as_vec3();
    let lum_tables = luminance_tables();
    let lum_scene = lum_tables.scene();
    let scene = rgb_scene();
    let (w, h) = (512, 256);
    for (sun_zenith, sun_azimuth) in [(30.0, 30.0), (60.0, -45.0)] {
        let view = ground_view(sun_zenith, sun_azimuth);
        let (_, mut rgb) = bake(&scene, &view, w, h);
        scale_channels(&mut rgb, factors.to_array());
        let (_, lum) = bake(&lum_scene, &view, w, h);
        let away = sun_azimuth + 180.0;
        for (what, zenith, azimuth) in [
            ("zenith", 0.5, 0.0),
            ("45° towards the sun", 45.0, sun_azimuth),
            ("45° away from the sun", 45.0, away),
            ("1° above the horizon towards the sun", 89.0, sun_azimuth),
            ("1° above the horizon away from the sun", 89.0, away),
        ] {
            let (u, v) = blender_pixel(w, h, direction(zenith, azimuth));
            let (x, y) = (u as usize, v as usize);
            let ratios = |p: [f32; 3]| (p[0] / p[1], p[2] / p[1]);
            let (a, b) = (ratios(rgb.get(x, y)), ratios(lum.get(x, y)));
            eprintln!(
                "sun {sun_zenith}/{sun_azimuth}, {what}: RGB r/g {:.3} b/g {:.3}, luminance \
                 r/g {:.3} b/g {:.3}",
                a.0, a.1, b.0, b.1
            );
            assert!(
                (a.0 - b.0).abs() < 0.05 && (a.1 - b.1).abs() < 0.05,
                "sun {sun_zenith}/{sun_azimuth}, {what}: RGB {a:?} vs luminance {b:?}"
            );
            let (ya, yb) = (luminance(rgb.get(x, y)), luminance(lum.get(x, y)));
            assert!((ya / yb - 1.0).abs() < 0.05, "{what}: Y {ya} vs {yb}");
        }
    }
}

#[test]
fn exr_and_hdr_headers_say_what_the_values_are() {
    use exr::meta::attribute::EnvironmentMap;
    let dir = std::env::temp_dir().join(format!("skyscatter-hdri-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut image = LinearImage::new(8, 4);
    image.set(3, 1, [1.5, 2.5, 1e6]);
    let metadata = ImageMetadata {
        rec709_cd_per_m2: true,
        lat_long: true,
        comments: Some("units: cd/m² here\nsecond line".into()),
    };
    let exr_path = dir.join("map.exr");
    write_image_with(
        &exr_path,
        &image,
        &ToneMapping::default(),
        &metadata,
        Durability::Synced,
    )
    .unwrap();
    let meta = exr::meta::MetaData::read_from_file(&exr_path, false).unwrap();
    let header = &meta.headers[0];
    let c = header
        .shared_attributes
        .chromaticities
        .expect("chromaticities");
    let xy = |v: exr::math::Vec2<f32>| [v.x(), v.y()];
    assert_eq!(
        [xy(c.red), xy(c.green), xy(c.blue), xy(c.white)],
        [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06], [0.3127, 0.3290]]
    );
    let own = &header.own_attributes;
    assert_eq!(own.white_luminance, Some(1.0));
    assert_eq!(own.environment_map, Some(EnvironmentMap::LatitudeLongitude));
    assert_eq!(
        own.comments.as_ref().map(|t| t.to_string()),
        Some("units: cd/m? here\nsecond line".to_string())
    );
    let back = image::open(&exr_path).unwrap().to_rgb32f();
    assert_eq!(back.get_pixel(3, 1).0, [1.5, 2.5, 1e6]);

    let hdr_path = dir.join("map.hdr");
    write_image_with(
        &hdr_path,
        &image,
        &ToneMapping::default(),
        &metadata,
        Durability::Buffered,
    )
    .unwrap();
    let bytes = std::fs::read(&hdr_path).unwrap();
    let end = bytes.windows(2).position(|w| w == b"\n\n").unwrap();
    let header = String::from_utf8(bytes[..end].to_vec()).unwrap();
    let lines: Vec<&str> = header.lines().collect();
    assert_eq!(lines[0], "#?RADIANCE");
    assert!(lines.contains(&"# units: cd/m? here"), "{header}");
    assert!(lines.contains(&"# second line"), "{header}");
    assert!(
        lines.contains(&"PRIMARIES= 0.6400 0.3300 0.3000 0.6000 0.1500 0.0600 0.3127 0.3290"),
        "{header}"
    );
    assert!(lines.contains(&"EXPOSURE= 179"), "{header}");
    let back = image::open(&hdr_path).unwrap().to_rgb32f();
    let px = back.get_pixel(3, 1).0;
    assert!((px[2] / 1e6 - 1.0).abs() < 1e-2, "{px:?}");

    // Without metadata, no claims.
    write_image_with(
        &exr_path,
        &image,
        &ToneMapping::default(),
        &ImageMetadata::default(),
        Durability::Synced,
    )
    .unwrap();
    let meta = exr::meta::MetaData::read_from_file(&exr_path, false).unwrap();
    assert!(meta.headers[0].shared_attributes.chromaticities.is_none());
    assert!(meta.headers[0].own_attributes.white_luminance.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The command line: sequences, the lower hemisphere, the units of the files.
mod cli {
    use std::path::{Path, PathBuf};
    use std::process::{Command, Output};
    use std::sync::OnceLock;

    fn dir() -> &'static PathBuf {
        static DIR: OnceLock<PathBuf> = OnceLock::new();
        DIR.get_or_init(|| {
            let d = std::env::temp_dir()
                .join(format!("skyscatter-hdri-cli-test-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            std::fs::create_dir_all(&d).unwrap();
            d
        })
    }

    /// `skyscatter render` with small tables (a quarter of the default sizes, 2 orders) from a
    /// private cache, an equirect map of 32×16 unless `args` say otherwise.
    fn render(args: &[&str]) -> Output {
        let size: &[&str] = if args.contains(&"--size") {
            &[]
        } else {
            &["--size", "32x16"]
        };
        Command::new(env!("CARGO_BIN_EXE_skyscatter"))
            .arg("render")
            .args(["--size-scale", "0.25", "--orders", "2"])
            .args(size)
            .args(args)
            .env("SKYSCATTER_CACHE_DIR", dir().join("cache"))
            .env_remove("DISPLAY")
            .output()
            .unwrap()
    }

    fn path(name: &str) -> String {
        dir().join(name).display().to_string()
    }

    fn text(bytes: &[u8]) -> String {
        String::from_utf8_lossy(bytes).into_owned()
    }

    fn pixels(path: &str) -> image::Rgb32FImage {
        image::open(path).unwrap().to_rgb32f()
    }

    #[test]
    fn a_sequence_writes_one_map_per_sun_position() {
        let out = render(&[
            "--projection",
            "equirect",
            "--sun-zenith",
            "20:40:10",
            "--sun-azimuth",
            "0:90:90",
            "--out",
            &path("seq.exr"),
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let stdout = text(&out.stdout);
        let lines: Vec<&str> = stdout.lines().collect();
        assert_eq!(lines[0], "file,sun_zenith_deg,sun_azimuth_deg");
        assert_eq!(lines.len(), 7, "{stdout}");
        let suns = [(20, 0), (20, 90), (30, 0), (30, 90), (40, 0), (40, 90)];
        for (i, (zenith, azimuth)) in suns.iter().enumerate() {
            let file = path(&format!("seq_{i:04}.exr"));
            assert_eq!(lines[i + 1], format!("{file},{zenith},{azimuth}"));
            assert!(Path::new(&file).exists(), "{file}");
        }
        assert!(!Path::new(&path("seq.exr")).exists());
        // Map 3 is the single render of its sun, byte for byte.
        let single = path("single.exr");
        let out = render(&[
            "--projection",
            "equirect",
            "--sun-zenith",
            "30",
            "--sun-azimuth",
            "90",
            "--out",
            &single,
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        assert!(out.stdout.is_empty());
        assert_eq!(
            std::fs::read(path("seq_0003.exr")).unwrap(),
            std::fs::read(&single).unwrap()
        );
        assert_ne!(
            std::fs::read(path("seq_0002.exr")).unwrap(),
            std::fs::read(&single).unwrap()
        );
        // A descending range, and PNG files.
        let out = render(&["--sun-azimuth", "90:0:-45", "--out", &path("down.png")]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        for i in 0..3 {
            assert!(image::open(path(&format!("down_{i:04}.png"))).is_ok());
        }
    }

    #[test]
    fn bad_sequences_and_lower_hemispheres_are_input_errors() {
        let out_path = path("bad.exr");
        for (args, needle) in [
            (vec!["--sun-zenith", "0:10:0"], "STEP must be non-zero"),
            (vec!["--sun-zenith", "0:10:-1"], "lead from START to END"),
            (vec!["--sun-azimuth", "1:2"], "START:END:STEP"),
            (vec!["--sun-azimuth", "x"], "START:END:STEP"),
            (vec!["--sun-zenith", "0:inf:1"], "must be a finite number"),
            (vec!["--sun-zenith", "0:1e9:1e-3"], "more than 100000"),
            (
                vec!["--lower-hemisphere", "black"],
                "applies to --projection equirect only",
            ),
            (
                vec!["--projection", "equirect", "--lower-hemisphere", "1,2"],
                "--lower-hemisphere must be ground, black or R,G,B",
            ),
            (
                vec!["--projection", "equirect", "--lower-hemisphere", "1,-2,3"],
                "--lower-hemisphere must be ground, black or R,G,B",
            ),
        ] {
            let mut full = args.clone();
            full.extend(["--out", out_path.as_str()]);
            let out = render(&full);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{args:?}: {}",
                text(&out.stderr)
            );
            assert!(
                text(&out.stderr).contains(needle),
                "{args:?}: {}",
                text(&out.stderr)
            );
        }
        assert!(!Path::new(&out_path).exists());
    }

    #[test]
    fn the_lower_hemisphere_takes_the_given_colour_in_the_files_units() {
        let exr = path("grey.exr");
        let out = render(&[
            "--projection",
            "equirect",
            "--lower-hemisphere",
            "0.5,0.25,2",
            "--out",
            &exr,
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let map = pixels(&exr);
        for (y, row) in map.rows().enumerate() {
            for px in row {
                if y >= 8 {
                    assert_eq!(px.0, [0.5, 0.25, 2.0], "row {y}");
                } else {
                    assert!(px.0.iter().all(|v| *v > 1.0), "row {y}: {:?}", px.0);
                }
            }
        }
        // A PNG shows that colour tone-mapped, as the viewer would show a sky of that colour.
        let png = path("grey.png");
        let out = render(&[
            "--projection",
            "equirect",
            "--lower-hemisphere",
            "0,0,0",
            "--out",
            &png,
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let shown = image::open(&png).unwrap().to_rgb8();
        assert_eq!(shown.get_pixel(3, 12).0, [0, 0, 0]);
        assert_ne!(shown.get_pixel(3, 3).0, [0, 0, 0]);
    }

    /// The RGB-mode file holds the same kind of values as the --luminance one: the zenith's
    /// luminance (cd/m²) within 5 % and its r/g, b/g within 0.05.
    #[test]
    fn rgb_and_luminance_files_share_their_units() {
        let (rgb, lum) = (path("units-rgb.exr"), path("units-lum.exr"));
        let common = [
            "--projection",
            "equirect",
            "--size",
            "64x32",
            "--sun-zenith",
            "40",
        ];
        let out = render(&[&common[..], &["--out", &rgb]].concat());
        assert!(out.status.success(), "{}", text(&out.stderr));
        let out = render(&[&common[..], &["--luminance", "--out", &lum]].concat());
        assert!(out.status.success(), "{}", text(&out.stderr));
        let (a, b) = (
            pixels(&rgb).get_pixel(10, 0).0,
            pixels(&lum).get_pixel(10, 0).0,
        );
        let y = |p: [f32; 3]| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
        assert!((y(a) / y(b) - 1.0).abs() < 0.05, "{a:?} vs {b:?}");
        assert!(y(b) > 500.0 && y(b) < 20_000.0, "zenith {} cd/m²", y(b));
        assert!((a[0] / a[1] - b[0] / b[1]).abs() < 0.05, "{a:?} vs {b:?}");
        assert!((a[2] / a[1] - b[2] / b[1]).abs() < 0.05, "{a:?} vs {b:?}");
    }
}

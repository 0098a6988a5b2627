//! The spectral modes of the table path (issue 4, part 2): the 3-band mode is the RGB mode bit
//! for bit; band → XYZ conversion against direct integration of the embedded CIE tables; the
//! folded luminance tables against the per-triplet N-band path; the error of the folding's
//! transmittance approximation and of the RGB mode against 15 bands (measured and bounded).
//!
//! Tables: Earth at half the default sizes, f32, computed once for all tests here.

use glam::DVec3;
use skyscatter::atmosphere::{spectra, Atmosphere, BandAtmosphere};
use skyscatter::mapping::TableSizes;
use skyscatter::precompute::{precompute, PrecomputeOptions};
use skyscatter::render::camera::{direction, named_view, NAMED_VIEWS};
use skyscatter::render::shade::Scene;
use skyscatter::spectral::colour::{self, delta_uv, linear_srgb_to_xyz};
use skyscatter::spectral::luminance::{fold_to_luminance, luminance_parameter_hash};
use skyscatter::spectral::tables::{precompute_spectral, triplet_atmospheres, xyz_weights};
use skyscatter::spectral::{
    luminance_atmosphere, LuminanceTables, SpectralBands, SpectralMode, SpectralScene,
    SpectralTables,
};
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::TablesFixture;
use std::sync::OnceLock;

const CIE_CSV: &str = include_str!("../data/cie1931_2deg_5nm.csv");
const EARTH_CSV: &str = include_str!("../data/earth_spectra.csv");

fn earth() -> Atmosphere {
    Atmosphere::preset("earth").unwrap()
}

/// Earth RGB tables at half the default sizes, f32.
fn rgb_fixture(orders: u32) -> TablesFixture {
    TablesFixture::earth(0.5, orders, Precision::F32)
}

fn options(orders: u32) -> PrecomputeOptions {
    rgb_fixture(orders).options()
}

/// Columns of an embedded CSV file, parsed here independently of the crate's parser.
fn columns(csv: &str) -> Vec<Vec<f64>> {
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .collect();
    (0..rows[0].len())
        .map(|c| rows.iter().map(|r| r[c]).collect())
        .collect()
}

/// Linear interpolation of a table at x (x inside the table).
fn lerp_table(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let i = xs.partition_point(|v| *v <= x).clamp(1, xs.len() - 1);
    let t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
    ys[i - 1] + t * (ys[i] - ys[i - 1])
}

/// 15 bands, 4 orders: the N-band tables and their triplet atmospheres.
fn fifteen_bands() -> &'static (SpectralTables, Vec<BandAtmosphere>) {
    static TABLES: OnceLock<(SpectralTables, Vec<BandAtmosphere>)> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mode = SpectralMode::Bands(15);
        let (tables, _) = precompute_spectral(&earth(), mode, &options(4), &|_| {}).unwrap();
        let atmospheres = triplet_atmospheres(&earth(), &mode.bands());
        (tables, atmospheres)
    })
}

/// The 15 bands folded (same triplets, no recomputation).
fn folded() -> &'static LuminanceTables {
    static TABLES: OnceLock<LuminanceTables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let (spectral, _) = fifteen_bands();
        let hash = luminance_parameter_hash(&earth(), &spectral.bands(), &options(4));
        fold_to_luminance(&earth(), spectral, Precision::F32, hash)
    })
}

/// RGB-mode tables with the same options.
fn rgb_tables() -> &'static (BandAtmosphere, TableSet) {
    rgb_fixture(4).shared()
}

#[test]
fn three_band_mode_is_bit_identical_to_the_rgb_tables() {
    assert_eq!(
        SpectralMode::from_flags(Some(3), false),
        Ok(SpectralMode::Rgb)
    );
    let small = PrecomputeOptions {
        sizes: TableSizes::default().scaled(0.25),
        ..options(2)
    };
    let (spectral, _) = precompute_spectral(&earth(), SpectralMode::Rgb, &small, &|_| {}).unwrap();
    let (direct, _) = precompute(&earth().rgb(), &small, &|_| {}).unwrap();
    assert_eq!(spectral.sets.len(), 1);
    assert_eq!(spectral.wavelengths_nm, vec![680.0, 550.0, 440.0]);
    // Every texel, the sizes, the orders and the parameter hash (so the cache file too).
    assert_eq!(spectral.sets[0], direct);
}

#[test]
fn flat_spectrum_xyz_matches_the_cie_table_integrals() {
    // Expected: 683 × the trapezoid sums of the raw 5 nm CIE table (the exact integral of its
    // linear interpolant), computed here from the CSV text.
    let c = columns(CIE_CSV);
    let trapezoid = |ys: &[f64]| -> f64 {
        c[0].windows(2)
            .zip(ys.windows(2))
            .map(|(x, y)| 0.5 * (x[1] - x[0]) * (y[0] + y[1]))
            .sum()
    };
    let expected = DVec3::new(trapezoid(&c[1]), trapezoid(&c[2]), trapezoid(&c[3])) * 683.0;
    // Published CIE 1931 2° sums over 360–830 nm at 1 nm: X 106.865, Y 106.857, Z 106.892
    // (CIE 015:2004 tables); the 5 nm table's integral agrees to 0.1 %.
    for (got, published) in (expected / 683.0)
        .to_array()
        .iter()
        .zip([106.865, 106.857, 106.892])
    {
        assert!((got / published - 1.0).abs() < 1e-3, "{got} vs {published}");
    }
    for n in [4, 7, 15, 16, 47] {
        let bands = SpectralBands::equal_width(n);
        let xyz: DVec3 = xyz_weights(&bands).iter().sum();
        let err = ((xyz - expected) / expected).abs().max_element();
        assert!(err < 1e-12, "{n} bands: {xyz} vs {expected} ({err:e})");
    }
    // The RGB mode's piecewise-linear reading of three equal samples is the same flat spectrum.
    let rgb = colour::rgb_mode_to_xyz(DVec3::ONE);
    assert!(
        ((rgb - expected) / expected).abs().max_element() < 1e-12,
        "{rgb}"
    );
    // Luminance of 1 W m⁻² sr⁻¹ nm⁻¹, flat: 683 · 106.857 ≈ 72 983 cd m⁻² (0.1 %).
    assert!((expected.y / (683.0 * 106.857) - 1.0).abs() < 1e-3);
}

/// 683 ∫ E_sun (x̄, ȳ, z̄) dλ over 360–830 nm by the midpoint rule at 0.01 nm, both tables
/// interpolated linearly (the ASTM G-173 10 nm samples, the CIE 5 nm samples), from the raw CSV.
fn solar_xyz_direct() -> DVec3 {
    let cie = columns(CIE_CSV);
    let sun = columns(EARTH_CSV);
    let steps = 47_000;
    let h = 470.0 / steps as f64;
    let mut sum = DVec3::ZERO;
    for i in 0..steps {
        let x = 360.0 + (i as f64 + 0.5) * h;
        let e = lerp_table(&sun[0], &sun[1], x);
        let cmf = DVec3::new(
            lerp_table(&cie[0], &cie[1], x),
            lerp_table(&cie[0], &cie[2], x),
            lerp_table(&cie[0], &cie[3], x),
        );
        sum += cmf * e * h;
    }
    sum * 683.0
}

#[test]
fn solar_spectrum_xyz_converges_to_direct_integration() {
    let direct = solar_xyz_direct();
    let sun = spectra::solar_irradiance();
    // The crate's exact piecewise-linear integral and the midpoint rule agree to 1e-6.
    let exact = colour::spectrum_xyz(&sun.wavelengths_nm, &sun.values);
    assert!(
        ((exact - direct) / direct).abs().max_element() < 1e-6,
        "{exact} vs {direct}"
    );
    // Extraterrestrial solar illuminance over 360–830 nm from G-173: about 129 klx (the
    // commonly quoted solar illuminance constant is 128–134 klx).
    assert!(direct.y > 120e3 && direct.y < 140e3, "{}", direct.y);
    // N bands sampled at their centres (piecewise-constant spectrum): the error falls with N.
    // Tolerances: measured 15 bands 0.37 % in Y, 1.0 % worst of X, Y, Z; 48 bands < 0.1 %.
    let band_xyz = |n: usize| -> DVec3 {
        let bands = SpectralBands::equal_width(n);
        xyz_weights(&bands)
            .iter()
            .zip(&bands.wavelengths_nm)
            .map(|(w, l)| *w * sun.at(*l))
            .sum()
    };
    let err = |n: usize| ((band_xyz(n) - direct) / direct).abs();
    let (e15, e48) = (err(15), err(48));
    println!("solar XYZ relative error: 15 bands {e15:.3}, 48 bands {e48:.3}");
    assert!(e15.y < 0.01 && e15.max_element() < 0.02, "{e15}");
    assert!(e48.max_element() < 2e-3, "{e48}");
    assert!(e48.max_element() < e15.max_element());
    // The folded mode's sun colour is that same 15-band XYZ in sRGB.
    let sun_srgb = luminance_atmosphere(&earth(), &SpectralBands::equal_width(15)).solar_irradiance;
    let from_sun = linear_srgb_to_xyz(sun_srgb);
    assert!(
        ((from_sun - band_xyz(15)) / band_xyz(15))
            .abs()
            .max_element()
            < 1e-12
    );
    // The RGB mode's three samples read as a piecewise-linear spectrum (measured 5 % in Y).
    let e_rgb = ((colour::rgb_mode_to_xyz(earth().rgb().solar_irradiance) - direct) / direct).abs();
    println!("solar XYZ relative error of the RGB mode's 3 samples: {e_rgb:.3}");
    assert!(e_rgb.y < 0.1, "{e_rgb}");
}

/// Rays from several altitudes in several directions, suns from the zenith to below the horizon.
fn ray_grid() -> Vec<(DVec3, DVec3, DVec3)> {
    let bottom = earth().bottom_radius_km;
    let mut rays = Vec::new();
    for altitude in [0.002, 5.0, 30.0, 100.0] {
        let camera = DVec3::new(0.0, 0.0, bottom + altitude);
        for view_zenith in [0.0, 30.0, 60.0, 80.0, 88.0, 95.0] {
            for view_azimuth in [0.0, 90.0, 180.0] {
                for sun_zenith in [0.0, 45.0, 80.0, 89.0, 94.0] {
                    let view = direction(view_zenith, view_azimuth);
                    rays.push((camera, view, direction(sun_zenith, 10.0)));
                }
            }
        }
    }
    rays
}

#[test]
fn folded_tables_give_the_per_triplet_srgb_on_sky_rays() {
    let (spectral, atmospheres) = fifteen_bands();
    let reference = SpectralScene::new(spectral, atmospheres);
    let folded = folded();
    let scene = folded.scene();
    let mut worst = 0.0f64;
    for (camera, view, sun) in ray_grid() {
        let want = reference.sky_radiance_srgb(camera, view, sun);
        let got = scene.sky_radiance(camera, view, sun).0;
        // Exact up to rounding the folded texel to f32 (2⁻²⁴ of its magnitude): 1e-6 of the
        // largest channel, plus 1e-9 cd m⁻² for black sky.
        let scale = want.abs().max_element();
        let err = (got - want).abs().max_element();
        assert!(
            err <= 1e-6 * scale + 1e-9,
            "camera {camera} view {view} sun {sun}: {got} vs {want}"
        );
        if scale > 0.0 {
            worst = worst.max(err / scale);
        }
    }
    println!("folded vs per-triplet sky sRGB: worst relative difference {worst:.2e}");
    // Folded then stored as f16 (11-bit significand, scaled): within 2⁻¹⁰ of the largest
    // channel, plus the interpolation of rounded texels (2e-3 allowed).
    let hash = luminance_parameter_hash(&earth(), &spectral.bands(), &options(4));
    let half = fold_to_luminance(&earth(), spectral, Precision::F16, hash);
    assert_eq!(half.tables.precision(), Precision::F16);
    for (camera, view, sun) in ray_grid() {
        let want = reference.sky_radiance_srgb(camera, view, sun);
        let got = half.scene().sky_radiance(camera, view, sun).0;
        let err = (got - want).abs().max_element();
        assert!(
            err <= 2e-3 * want.abs().max_element() + 1e-6,
            "f16: camera {camera} view {view} sun {sun}: {got} vs {want}"
        );
    }
    // The irradiance table folds exactly too.
    let r = earth().bottom_radius_km;
    for mu_s in [-0.1, 0.0, 0.3, 0.9] {
        let want = reference.xyz_of(|s| s.tables.irradiance(r, mu_s));
        let got = linear_srgb_to_xyz(folded.tables.irradiance(r, mu_s));
        assert!((got - want).abs().max_element() <= 1e-6 * want.abs().max_element() + 1e-9);
    }
}

#[test]
fn folded_transmittance_approximation_error_is_bounded() {
    // Where the folded mode is NOT exact: the sun disc and the ground through the air, which
    // multiply by the transmittance at 680/550/440 nm. Bounds are the measured errors with
    // a margin. Measured (half-size tables, 4 orders): sun disc at zenith 30° / 80° / 88°:
    // luminance 1.2 % / 7.8 % / 39 %, Δu'v' 0.0025 / 0.012 / 0.028; ground (sun at 40°) from
    // 2 m, 10 km and 400 km: luminance 1.2–1.6 %, Δu'v' ≤ 0.0033.
    let (spectral, atmospheres) = fifteen_bands();
    let reference = SpectralScene::new(spectral, atmospheres);
    let scene = folded().scene();
    let bottom = earth().bottom_radius_km;
    let ground = DVec3::new(0.0, 0.0, bottom + 0.002);
    let mut failures = 0;
    // Sun disc centre, seen from the ground: sky + attenuated disc.
    for (sun_zenith, max_dy, max_duv) in
        [(30.0, 0.02, 0.004), (80.0, 0.1, 0.015), (88.0, 0.5, 0.04)]
    {
        let sun = direction(sun_zenith, 0.0);
        let want = linear_srgb_to_xyz(reference.radiance_srgb(ground, sun, sun));
        let got = linear_srgb_to_xyz(scene.radiance(ground, sun, sun));
        let dy = (got.y / want.y - 1.0).abs();
        let duv = delta_uv(got, want);
        println!("sun disc at zenith {sun_zenith}°: luminance error {dy:.2e}, Δu'v' {duv:.2e}");
        failures += usize::from(!(dy < max_dy && duv < max_duv));
    }
    // The ground through the air: from 10 km looking 45° down, from 400 km straight down.
    for (altitude, view_zenith, max_dy, max_duv) in [
        (0.002, 91.0, 0.025, 0.005),
        (10.0, 135.0, 0.025, 0.005),
        (10.0, 97.0, 0.025, 0.005),
        (400.0, 180.0, 0.025, 0.005),
    ] {
        let camera = DVec3::new(0.0, 0.0, bottom + altitude);
        let view = direction(view_zenith, 0.0);
        let sun = direction(40.0, 90.0);
        let want = linear_srgb_to_xyz(reference.radiance_srgb(camera, view, sun));
        let got = linear_srgb_to_xyz(scene.radiance(camera, view, sun));
        let dy = (got.y / want.y - 1.0).abs();
        let duv = delta_uv(got, want);
        println!("ground from {altitude} km: luminance error {dy:.2e}, Δu'v' {duv:.2e}");
        failures += usize::from(!(dy < max_dy && duv < max_duv));
    }
    assert_eq!(failures, 0, "see the printed errors");
}

#[test]
fn rgb_mode_against_fifteen_bands_on_the_named_views() {
    // Measurement of the RGB mode's spectral error (its three samples read as a
    // piecewise-linear spectrum) against 15 bands, on each named view's zenith ray, a ray
    // 1° above the horizon toward the view azimuth, and the view's centre ray. Bounds: the
    // measured worst case with a margin.
    let (spectral, atmospheres) = fifteen_bands();
    let reference = SpectralScene::new(spectral, atmospheres);
    let (atm, tables) = rgb_tables();
    let rgb = Scene::new(tables, atm);
    let (mut worst_dy, mut worst_duv) = (0.0f64, 0.0f64);
    println!("view,ray,Y_15_cd_m2,Y_rgb_rel_diff,delta_u'v'");
    for (name, view) in NAMED_VIEWS {
        let v = named_view(name).unwrap();
        let camera = DVec3::new(0.0, 0.0, atm.bottom_radius_km + view.altitude_km);
        let sun = direction(v.sun_zenith_deg, v.sun_azimuth_deg);
        for (ray_name, ray) in [
            ("zenith", DVec3::Z),
            ("horizon", direction(89.0, v.view_azimuth_deg)),
            ("centre", direction(v.view_zenith_deg, v.view_azimuth_deg)),
        ] {
            // Sky or ground, without the sun disc (the sunset view's horizon ray meets it).
            let no_disc = |s: &Scene| {
                s.ground_radiance(camera, ray, sun)
                    .unwrap_or_else(|| s.sky_and_sun_radiance(camera, ray, sun, false))
            };
            let want = reference.xyz_of(no_disc);
            if want.y <= 1e-3 {
                continue; // black space: no colour to compare
            }
            let got = colour::rgb_mode_to_xyz(no_disc(&rgb));
            let dy = got.y / want.y - 1.0;
            let duv = delta_uv(got, want);
            println!("{name},{ray_name},{:.4e},{dy:+.4},{duv:.4}", want.y);
            worst_dy = worst_dy.max(dy.abs());
            worst_duv = worst_duv.max(duv);
        }
    }
    println!("worst: luminance {worst_dy:.3}, Δu'v' {worst_duv:.4}");
    assert!(worst_dy < 0.3 && worst_duv < 0.05, "{worst_dy} {worst_duv}");
}

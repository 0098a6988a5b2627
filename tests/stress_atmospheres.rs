//! Issue 5, part 1: every stress atmosphere ([`skyscatter::atmosphere::stress`]) precomputes
//! to finite, non-negative tables with `Orders::Auto`, and every named view renders to a
//! finite, non-negative image; physically impossible parameters are rejected by
//! `Atmosphere::validate` with a message naming the field.
//!
//! The adaptive order count of each atmosphere is printed (`cargo test --release --test
//! stress_atmospheres -- --nocapture`) and checked against what physics allows: at least 2
//! orders whenever there is something to scatter, and many more for the hazy one.

use skyscatter::atmosphere::stress::{self, STRESS_NAMES};
use skyscatter::atmosphere::{Atmosphere, AtmosphereError, DensityProfileLayer};
use skyscatter::mapping::TableSizes;
use skyscatter::precompute::{
    precompute, Orders, PrecomputeOptions, DEFAULT_ORDER_TOLERANCE, MAX_ORDERS,
};
use skyscatter::render::camera::{sun_direction, Camera, Projection, NAMED_VIEWS};
use skyscatter::render::frame::render_linear;
use skyscatter::render::output::LinearImage;
use skyscatter::render::shade::Scene;
use skyscatter::tables::{Precision, ScatteringTable, TableSet};

/// A quarter of Bruneton's sizes: 64×16, 8×32×8×2, 16×4 (enough to exercise every code path
/// in a fraction of a second per order).
fn small_sizes() -> TableSizes {
    TableSizes::default().scaled(0.25)
}

/// Every table element of an f32 table set.
fn all_values(t: &TableSet) -> Vec<f32> {
    let four = |s: &ScatteringTable| match s {
        ScatteringTable::F32(t) => t.data.clone(),
        ScatteringTable::F16(_) => panic!("the stress tables are f32"),
    };
    let mut v = t.transmittance.optical_depth().data.clone();
    v.extend(&t.irradiance.data);
    v.extend(four(&t.scattering));
    v.extend(four(&t.single_mie_scattering));
    v
}

#[test]
fn stress_atmospheres_precompute_and_render_finite() {
    let mut counts = Vec::new();
    // The `dense-haze` preset (3 km visibility, Mie ≈ 290× Earth's) is the densest of all.
    for name in STRESS_NAMES.iter().chain(&["dense-haze"]) {
        let atm = stress::by_name(name)
            .or_else(|_| Atmosphere::preset(name))
            .unwrap()
            .rgb();
        let options = PrecomputeOptions {
            sizes: small_sizes(),
            orders: Orders::Auto {
                tolerance: DEFAULT_ORDER_TOLERANCE,
                max: MAX_ORDERS,
            },
            precision: Precision::F32,
            ..PrecomputeOptions::default()
        };
        let start = std::time::Instant::now();
        let (tables, report) =
            precompute(&atm, &options, &|_| {}).unwrap_or_else(|e| panic!("{name}: {e}"));
        let seconds = start.elapsed().as_secs_f64();
        if let Some(bad) = all_values(&tables)
            .into_iter()
            .find(|x| !(x.is_finite() && *x >= 0.0))
        {
            panic!("{name}: table value {bad}");
        }
        // Transmittance is a fraction.
        assert!(
            tables
                .transmittance
                .transmittance()
                .data
                .iter()
                .all(|t| *t <= 1.0 + 1e-6),
            "{name}: transmittance above 1"
        );
        println!(
            "{name}: {} orders (last contribution {:.2e}), {seconds:.2} s",
            report.orders,
            report.order_contributions.last().copied().unwrap_or(0.0)
        );
        assert!(
            report.orders < MAX_ORDERS,
            "{name}: the order loop did not converge"
        );
        counts.push((*name, report.orders));

        // The f32 tables, and the f16 ones the real-time path uses (their scale exponent
        // must keep every stress atmosphere's range finite).
        let f16 = tables.with_precision(Precision::F16);
        for (precision, tables) in [("f32", &tables), ("f16", &f16)] {
            let scene = Scene::new(tables, &atm);
            for (view_name, view) in NAMED_VIEWS {
                let camera = Camera::new(view, atm.bottom_radius_km, 64, 36);
                let mut image = LinearImage::new(64, 36);
                render_linear(
                    &scene,
                    &camera,
                    sun_direction(view),
                    Projection::Perspective,
                    &mut image,
                );
                if let Some(i) = image.rgb.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
                    panic!(
                        "{name} ({precision}), view {view_name}: pixel ({}, {}) has {}",
                        (i / 3) % 64,
                        i / 3 / 64,
                        image.rgb[i]
                    );
                }
            }
        }
    }
    let orders = |n: &str| counts.iter().find(|(m, _)| *m == n).unwrap().1;
    // Physics, not measured values: with nothing to scatter, order 2 adds nothing and the
    // loop stops at once; wherever there is air, order 2 adds more than 0.1 % (it is ~10 %
    // of single scattering on Earth), so at least 3 orders run; 50× the aerosols make the
    // air optically thick enough that each order adds a large fraction of the previous one.
    assert_eq!(orders("vacuum"), 2);
    for (name, n) in &counts {
        if *name != "vacuum" {
            assert!(*n >= 3, "{name}: {n} orders");
        }
    }
    for (thinner, thicker) in [("no-mie", "mie-x50"), ("mie-x50", "dense-haze")] {
        assert!(
            orders(thicker) > orders(thinner),
            "{thicker} {} vs {thinner} {}",
            orders(thicker),
            orders(thinner)
        );
    }
}

/// Every physically impossible parameter is rejected, with an error naming it.
#[test]
fn impossible_atmospheres_are_rejected_with_the_field_named() {
    type Edit = fn(&mut Atmosphere);
    let cases: &[(&str, Edit, &str)] = &[
        (
            "negative bottom radius",
            |a| a.bottom_radius_km = -1.0,
            "bottom_radius_km",
        ),
        (
            "zero bottom radius",
            |a| a.bottom_radius_km = 0.0,
            "bottom_radius_km",
        ),
        (
            "NaN bottom radius",
            |a| a.bottom_radius_km = f64::NAN,
            "bottom_radius_km",
        ),
        (
            "infinite top radius",
            |a| a.top_radius_km = f64::INFINITY,
            "top_radius_km",
        ),
        (
            "top = bottom",
            |a| a.top_radius_km = a.bottom_radius_km,
            "top_radius_km",
        ),
        (
            "top < bottom",
            |a| a.top_radius_km = a.bottom_radius_km - 1.0,
            "top_radius_km",
        ),
        (
            "top 1 cm above bottom",
            |a| a.top_radius_km = a.bottom_radius_km + 1e-5,
            "top_radius_km",
        ),
        (
            "absurd radius",
            |a| {
                a.bottom_radius_km = 1e12;
                a.top_radius_km = 2e12;
            },
            "top_radius_km",
        ),
        ("g = 1", |a| a.mie_phase_g = 1.0, "mie_phase_g"),
        ("g = -1", |a| a.mie_phase_g = -1.0, "mie_phase_g"),
        ("g = 1.5", |a| a.mie_phase_g = 1.5, "mie_phase_g"),
        ("g NaN", |a| a.mie_phase_g = f64::NAN, "mie_phase_g"),
        (
            "sun radius 0",
            |a| a.sun_angular_radius_rad = 0.0,
            "sun_angular_radius_rad",
        ),
        (
            "sun radius negative",
            |a| a.sun_angular_radius_rad = -0.01,
            "sun_angular_radius_rad",
        ),
        (
            "sun radius NaN",
            |a| a.sun_angular_radius_rad = f64::NAN,
            "sun_angular_radius_rad",
        ),
        ("mu_s_min > 0.5", |a| a.mu_s_min = 0.9, "mu_s_min"),
        ("mu_s_min < -1", |a| a.mu_s_min = -1.5, "mu_s_min"),
        ("mu_s_min NaN", |a| a.mu_s_min = f64::NAN, "mu_s_min"),
        (
            "negative Rayleigh",
            |a| a.spectrum.rayleigh_scattering_per_m[0] = -1e-6,
            "rayleigh_scattering_per_m",
        ),
        (
            "NaN Rayleigh",
            |a| a.spectrum.rayleigh_scattering_per_m[5] = f64::NAN,
            "rayleigh_scattering_per_m",
        ),
        (
            "infinite Rayleigh",
            |a| a.spectrum.rayleigh_scattering_per_m[5] = f64::INFINITY,
            "rayleigh_scattering_per_m",
        ),
        (
            "negative Mie scattering",
            |a| a.spectrum.mie_scattering_per_m[0] = -1e-6,
            "mie_scattering_per_m",
        ),
        (
            "negative Mie extinction",
            |a| a.spectrum.mie_extinction_per_m[0] = -1e-6,
            "mie_extinction_per_m",
        ),
        (
            "Mie albedo > 1",
            |a| a.spectrum.mie_scattering_per_m[2] = 1e-4,
            "mie_extinction_per_m[2]",
        ),
        (
            "negative absorption",
            |a| a.spectrum.absorption_extinction_per_m[1] = -1e-9,
            "absorption_extinction_per_m",
        ),
        (
            "extinction in km⁻¹ given as m⁻¹",
            |a| a.spectrum.mie_extinction_per_m[0] = 40.0,
            "mie_extinction_per_m",
        ),
        (
            "negative sun",
            |a| a.spectrum.solar_irradiance_w_m2_nm[0] = -1.0,
            "solar_irradiance_w_m2_nm",
        ),
        (
            "a sun that overflows f32 tables",
            |a| a.spectrum.solar_irradiance_w_m2_nm[7] = 1e300,
            "solar_irradiance_w_m2_nm",
        ),
        (
            "albedo > 1",
            |a| a.spectrum.ground_albedo[0] = 1.01,
            "ground_albedo",
        ),
        (
            "albedo < 0",
            |a| a.spectrum.ground_albedo[0] = -0.01,
            "ground_albedo",
        ),
        (
            "albedo NaN",
            |a| a.spectrum.ground_albedo[0] = f64::NAN,
            "ground_albedo",
        ),
        (
            "short spectrum",
            |a| {
                a.spectrum.ground_albedo.pop();
            },
            "ground_albedo",
        ),
        (
            "no wavelengths",
            |a| a.spectrum.wavelengths_nm.clear(),
            "wavelengths_nm",
        ),
        (
            "wavelengths out of order",
            |a| a.spectrum.wavelengths_nm.swap(0, 1),
            "wavelengths_nm",
        ),
        (
            "negative wavelength",
            |a| a.spectrum.wavelengths_nm[0] = -360.0,
            "wavelengths_nm",
        ),
        (
            "profile without layers",
            |a| a.mie_density.layers.clear(),
            "mie_density",
        ),
        (
            "profile with 3 layers",
            |a| a.rayleigh_density.layers = vec![DensityProfileLayer::default(); 3],
            "rayleigh_density",
        ),
        (
            "NaN profile term",
            |a| a.rayleigh_density.layers[0].exp_scale_per_km = f64::NAN,
            "rayleigh_density",
        ),
        (
            "infinite profile term",
            |a| a.absorption_density.layers[1].constant_term = f64::INFINITY,
            "absorption_density",
        ),
        (
            "negative layer width",
            |a| a.absorption_density.layers[0].width_km = -5.0,
            "absorption_density",
        ),
    ];
    let earth = Atmosphere::preset("earth").unwrap();
    for (what, edit, field) in cases {
        let mut a = earth.clone();
        edit(&mut a);
        match a.validate() {
            Err(e) => {
                let message = e.to_string();
                assert!(
                    message.contains(field),
                    "{what}: message '{message}' does not name {field}"
                );
                assert!(!matches!(e, AtmosphereError::UnknownPreset(_)), "{what}");
            }
            Ok(()) => panic!("{what} was accepted"),
        }
        // The same atmosphere through a scene file is rejected too (NaN and infinities
        // cannot be written as TOML floats by every writer, so only finite edits).
        let scene = skyscatter::atmosphere::Scene { atmosphere: a };
        let text = scene.to_toml();
        if !text.is_empty() {
            assert!(
                skyscatter::atmosphere::Scene::from_toml(&text).is_err(),
                "{what}: accepted from TOML"
            );
        }
    }
}

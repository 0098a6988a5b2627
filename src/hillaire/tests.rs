use super::luts::{gather_texel, gather_texel_x8};
use super::ray::RayProfile;
use super::*;
use crate::atmosphere::{presets::PRESET_NAMES, stress, Atmosphere, BandAtmosphere};
use crate::mapping::{self, Shell};
use crate::render::camera::{sun_direction, Camera, Projection, NAMED_VIEWS};
use crate::render::direction_table::DirectionTableSize;
use crate::render::frame::{render_linear_with, FrameOptions};
use crate::render::method::{FrameMethod, Renderer};
use crate::render::output::LinearImage;
use crate::render::shade::Scene;
use crate::tables::{Precision, Table2};
use crate::testing::{SplitMix64, TablesFixture};

fn earth() -> BandAtmosphere {
    Atmosphere::preset("earth").unwrap().rgb()
}

fn table_size() -> DirectionTableSize {
    DirectionTableSize::new(128, 64).unwrap()
}

/// Every value finite and non-negative.
fn all_finite_non_negative(table: &Table2) -> bool {
    table.data.iter().all(|x| x.is_finite() && *x >= 0.0)
}

/// The presets, the stress atmospheres, and the viewer's bad edits of the Earth: g at ±0.99,
/// no ozone, a white ground, aerosols × 1000.
fn hard_atmospheres() -> Vec<(String, BandAtmosphere)> {
    let mut all: Vec<(String, Atmosphere)> = PRESET_NAMES
        .iter()
        .map(|n| (n.to_string(), Atmosphere::preset(n).unwrap()))
        .chain(
            stress::STRESS_NAMES
                .iter()
                .map(|n| (n.to_string(), stress::by_name(n).unwrap())),
        )
        .collect();
    let edit = |name: &str, f: &dyn Fn(&mut Atmosphere)| {
        let mut a = Atmosphere::preset("earth").unwrap();
        f(&mut a);
        a.validate().unwrap();
        (name.to_string(), a)
    };
    all.push(edit("g-0.99", &|a| a.mie_phase_g = 0.99));
    all.push(edit("g-minus-0.99", &|a| a.mie_phase_g = -0.99));
    all.push(edit("ozone-0", &|a| {
        a.spectrum
            .absorption_extinction_per_m
            .iter_mut()
            .for_each(|x| *x = 0.0)
    }));
    all.push(edit("albedo-1", &|a| {
        a.spectrum.ground_albedo.iter_mut().for_each(|x| *x = 1.0)
    }));
    all.push(edit("aerosol-x1000", &|a| {
        let s = &mut a.spectrum;
        for v in s
            .mie_scattering_per_m
            .iter_mut()
            .chain(s.mie_extinction_per_m.iter_mut())
        {
            *v *= 1000.0;
        }
    }));
    all.into_iter().map(|(n, a)| (n, a.rgb())).collect()
}

#[test]
fn transmittance_follows_the_bruneton_table() {
    let atm = earth();
    let luts = HillaireLuts::build(&atm, &HillaireOptions::default());
    let shell = Shell::of(&atm);
    let exact = crate::precompute::compute_transmittance(&atm, &shell, &luts.sizes);
    let worst = luts
        .transmittance
        .transmittance()
        .data
        .iter()
        .zip(&exact.transmittance().data)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    eprintln!(
        "hillaire transmittance: worst |T − T_bruneton| {worst:.2e}; builds {:.1} + {:.1} ms",
        luts.transmittance_ms, luts.multiple_scattering_ms
    );
    assert!(worst < 2e-3, "{worst}");
}

#[test]
fn lane_gather_equals_the_scalar_gather() {
    let atm = earth();
    let luts = HillaireLuts::build(&atm, &HillaireOptions::default());
    let shell = Shell::of(&atm);
    let t = |r: f64, mu: f64| luts.transmittance_to_top(r, mu);
    let mut profile = RayProfile::default();
    let mut rng = SplitMix64::new(7);
    for _ in 0..40 {
        let r = rng.range(shell.bottom_radius_km, shell.top_radius_km);
        let mu_s = rng.range(-0.3, 1.0);
        let steps = 20;
        let scalar = gather_texel(&atm, &shell, &t, (r, mu_s), steps);
        let lanes = gather_texel_x8(
            &atm,
            &shell,
            &luts.sizes,
            luts.transmittance.transmittance(),
            (r, mu_s),
            steps,
            &mut profile,
        );
        for (a, b, what) in [
            (lanes.second_order, scalar.second_order, "L2"),
            (lanes.transfer, scalar.transfer, "f_ms"),
            (lanes.irradiance, scalar.irradiance, "E"),
        ] {
            for c in 0..3 {
                let peak = scalar.second_order.max_element().max(1e-12);
                let scale = if what == "L2" { peak } else { b[c].abs() };
                assert!(
                    (a[c] - b[c]).abs() <= 2e-4 * scale.max(1e-9) + 1e-9,
                    "{what} at r {r}, mu_s {mu_s}: {a} vs {b}"
                );
            }
        }
    }
}

/// Each texel of a marched direction table is [`Marcher::radiance`] at the texel's direction
/// (the f32 lanes against the f64 oracle).
#[test]
fn lane_rows_equal_the_scalar_march() {
    let atm = earth();
    let luts = HillaireLuts::build(&atm, &HillaireOptions::default());
    let marcher = Marcher::new(&atm, &luts);
    let size = table_size();
    let mut worst = 0.0f64;
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, 4, 4);
        let sun = sun_direction(view);
        let table = marcher.direction_table(camera.position, sun, size);
        let position = table.position();
        let (r, zenith) = (position.length(), position.normalize());
        let frame = table.frame();
        let half = size.half_rows();
        for row in (0..size.height).step_by(5) {
            for col in (0..size.width).step_by(7) {
                let ground = row >= half;
                let t = (row - if ground { half } else { 0 }) as f64 / (half - 1) as f64;
                let v = if ground { 0.5 + 0.5 * t } else { 0.5 * t };
                let d = frame.direction(col as f64 / (size.width - 1) as f64, v);
                let mu_s = zenith.dot(sun);
                let (a, b) = marcher.radiance(r, d.dot(zenith), mu_s, d.dot(sun), ground);
                let texel = table.grid().texels()[row * size.width + col].to_array();
                let peak = a.max_element().max(b.max_element()).max(1e-9);
                for c in 0..3 {
                    let ea = (texel[c] as f64 - a[c]).abs() / peak;
                    let eb = (texel[3 + c] as f64 - b[c]).abs() / peak;
                    worst = worst.max(ea).max(eb);
                    assert!(
                        ea < 2e-3 && eb < 2e-3,
                        "{name} row {row} col {col}: {texel:?} vs {a} {b}"
                    );
                }
            }
        }
    }
    eprintln!("hillaire lanes vs scalar: worst {worst:.2e} of the texel's peak");
}

#[test]
fn every_hard_atmosphere_gives_finite_non_negative_light() {
    let mut rng = SplitMix64::new(11);
    for (name, atm) in hard_atmospheres() {
        let luts = HillaireLuts::build(&atm, &HillaireOptions::default());
        for (what, table) in [
            ("transmittance", luts.transmittance.transmittance()),
            ("optical depth", luts.transmittance.optical_depth()),
            ("multiple scattering", &luts.multiple_scattering),
            ("sky irradiance", &luts.sky_irradiance),
        ] {
            assert!(all_finite_non_negative(table), "{name}: {what}");
        }
        assert!(
            luts.transmittance
                .transmittance()
                .data
                .iter()
                .all(|t| *t <= 1.0),
            "{name}"
        );
        let marcher = Marcher::new(&atm, &luts);
        let shell = luts.shell;
        for _ in 0..40 {
            let altitude = 10f64.powf(rng.range(-3.0, 5.0));
            let position = rng.direction() * (shell.bottom_radius_km + altitude);
            let sun = rng.direction();
            let view = rng.direction();
            let r = position.length();
            let mu = view.dot(position) / r;
            let ground = mapping::ray_intersects_ground(&shell, r, mu);
            let (a, b) = marcher.radiance(r, mu, position.dot(sun) / r, view.dot(sun), ground);
            for v in [a, b] {
                assert!(v.is_finite() && v.min_element() >= 0.0, "{name}: {a} {b}");
            }
            let table =
                marcher.direction_table(position, sun, DirectionTableSize::new(16, 8).unwrap());
            assert!(
                table
                    .grid()
                    .texels()
                    .iter()
                    .flat_map(|t| t.to_array())
                    .all(|x| x.is_finite() && x >= 0.0),
                "{name}: a table at altitude {altitude} km"
            );
        }
    }
}

/// Luminance of linear RGB.
fn y(c: &[f32]) -> f64 {
    0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64
}

/// Hillaire's frames against the Bruneton tables' per-pixel frames on every named view: the
/// mean relative luminance difference over the pixels away from the sun stays within what
/// was measured when the method was written.
#[test]
fn frames_agree_with_the_bruneton_frames() {
    let (atm, tables) = TablesFixture::earth(0.5, 4, Precision::F16).shared();
    let scene = Scene::new(tables, atm);
    let method = FrameMethod::hillaire(
        DirectionTableSize::new(256, 128).unwrap(),
        HillaireOptions::default(),
    );
    let mut renderer = Renderer::new(&scene, method);
    let (w, h) = (96, 54);
    let options = FrameOptions::default();
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let sun = sun_direction(view);
        let mut reference = LinearImage::new(w, h);
        render_linear_with(
            &scene,
            &camera,
            sun,
            Projection::Perspective,
            &mut reference,
            options,
        );
        let mut image = LinearImage::new(w, h);
        renderer
            .frame(&camera, sun, Projection::Perspective, options)
            .render_linear(&mut image);
        let cos_disc = (3.0 * atm.sun_angular_radius_rad).cos();
        let peak = reference.rgb.chunks(3).map(y).fold(0.0, f64::max);
        let (mut sum, mut n, mut low, mut high) = (0.0, 0usize, 0.0f64, 0.0f64);
        for (i, (a, b)) in image.rgb.chunks(3).zip(reference.rgb.chunks(3)).enumerate() {
            let (x, yy) = (i % w, i / w);
            let (ya, yb) = (y(a), y(b));
            assert!(ya.is_finite() && ya >= 0.0, "{name} pixel {i}: {ya}");
            if camera.ray(x, yy).dot(sun) >= cos_disc || yb <= 1e-3 * peak {
                continue;
            }
            let e = (ya - yb) / yb;
            sum += e.abs();
            n += 1;
            low = low.min(e);
            high = high.max(e);
        }
        let mean = sum / n.max(1) as f64;
        // Measured when the method was written: 1.09, 2.18, 10.98, 1.47, 1.16, 1.89, 0.80 %.
        let bound = match *name {
            "twilight" => 0.2,
            "ground-sunset" | "space" => 0.04,
            _ => 0.03,
        };
        assert!(mean < bound, "{name}: mean |dY/Y| {mean} above {bound}");
        eprintln!(
            "hillaire vs bruneton, {name}: mean |ΔY/Y| {:.2} % over {n} pixels, range {:.1} … {:.1} %",
            100.0 * mean,
            100.0 * low,
            100.0 * high
        );
    }
}

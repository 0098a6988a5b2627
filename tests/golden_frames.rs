//! Golden hashes of what the renderer computes: the default tables, the frames of every named
//! view (packet display and linear frames at 640×360, scalar linear frames at 160×90, an
//! equirect map) and a few reference path-tracer estimates, against `tests/golden/hashes.txt`.
//!
//! A restructuring must leave every hash as it is. A change that is meant to move pixels or
//! table values re-blesses the file (and says so in its commit message):
//! `SKYSCATTER_BLESS=1 cargo test --release --test golden_frames`.

use glam::DVec3;
use skyscatter::atmosphere::Atmosphere;
use skyscatter::precompute::{precompute, PrecomputeOptions};
use skyscatter::reference::{Reference, ReferenceOptions};
use skyscatter::render::camera::{
    direction, named_view_exposure, sun_direction, Camera, Projection, NAMED_VIEWS,
};
use skyscatter::render::frame::{render_display, render_linear_with, FrameOptions};
use skyscatter::render::output::LinearImage;
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::ToneMapping;
use skyscatter::spectral::rgb_colour::fit_rgb_colours;
use skyscatter::tables::{ScatteringTable, TableSet};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// FNV-1a over bytes: stable across runs, platforms and Rust versions.
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(mut self, bytes: &[u8]) -> Fnv {
        for b in bytes {
            self.0 = (self.0 ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
        }
        self
    }
    fn f32s(self, xs: &[f32]) -> Fnv {
        xs.iter()
            .fold(self, |h, x| h.bytes(&x.to_bits().to_le_bytes()))
    }
    fn f64s(self, xs: &[f64]) -> Fnv {
        xs.iter()
            .fold(self, |h, x| h.bytes(&x.to_bits().to_le_bytes()))
    }
    fn hex(self) -> String {
        format!("{:016x}", self.0)
    }
}

fn table_hash(tables: &TableSet) -> String {
    let four = |t: &ScatteringTable, h: Fnv| match t {
        ScatteringTable::F32(t) => h.f32s(&t.data),
        ScatteringTable::F16(t) => t
            .data
            .iter()
            .fold(h, |h, x| h.bytes(&x.to_bits().to_le_bytes())),
    };
    let h = Fnv::new()
        .f32s(&tables.transmittance.optical_depth().data)
        .f32s(&tables.irradiance.data);
    four(&tables.single_mie_scattering, four(&tables.scattering, h)).hex()
}

/// Everything hashed, by name.
fn compute_hashes() -> BTreeMap<String, String> {
    let atmosphere = Atmosphere::preset("earth").unwrap();
    let atm = atmosphere.rgb();
    // The viewer's tables (Earth, RGB, 4 orders, default sizes, f16), computed afresh.
    let (tables, _) = precompute(&atm, &PrecomputeOptions::default(), &|_| {}).unwrap();
    let scene = Scene::new(&tables, &atm).with_colour_matrices(fit_rgb_colours(&atmosphere));
    let mut hashes = BTreeMap::new();
    hashes.insert("tables/earth-default".to_string(), table_hash(&tables));

    for (name, view) in NAMED_VIEWS {
        let sun = sun_direction(view);
        let tone = ToneMapping {
            exposure: named_view_exposure(name),
            ..ToneMapping::default()
        };
        let (w, h) = (640, 360);
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let mut linear = LinearImage::new(w, h);
        let mut display = vec![0u32; w * h];
        let options = FrameOptions::default();
        let perspective = Projection::Perspective;
        render_display(
            &scene,
            &camera,
            sun,
            perspective,
            &tone,
            options,
            &mut linear,
            &mut display,
        );
        let pixels: Vec<u8> = display.iter().flat_map(|p| p.to_le_bytes()).collect();
        hashes.insert(format!("display/{name}"), Fnv::new().bytes(&pixels).hex());
        hashes.insert(format!("linear/{name}"), Fnv::new().f32s(&linear.rgb).hex());

        let (w, h) = (160, 90);
        let camera = Camera::new(view, atm.bottom_radius_km, w, h);
        let mut scalar = LinearImage::new(w, h);
        let options = FrameOptions {
            simd: false,
            ..FrameOptions::default()
        };
        render_linear_with(&scene, &camera, sun, perspective, &mut scalar, options);
        hashes.insert(format!("scalar/{name}"), Fnv::new().f32s(&scalar.rgb).hex());
    }

    let noon = NAMED_VIEWS[0].1;
    let camera = Camera::new(&noon, atm.bottom_radius_km, 256, 128);
    let mut map = LinearImage::new(256, 128);
    let sun = sun_direction(&noon);
    let options = FrameOptions::default();
    render_linear_with(
        &scene,
        &camera,
        sun,
        Projection::Equirect,
        &mut map,
        options,
    );
    hashes.insert(
        "equirect/ground-noon".into(),
        Fnv::new().f32s(&map.rgb).hex(),
    );

    // The reference path tracer on three rays: noon, sunset towards the sun, twilight.
    let reference = Reference::new(&atmosphere, ReferenceOptions::sky_only(256, 7));
    let ground = DVec3::new(0.0, 0.0, atm.bottom_radius_km + 0.002);
    let rays = [
        ("noon", direction(60.0, 0.0), direction(30.0, 30.0)),
        ("sunset", direction(88.0, 0.0), direction(89.0, 0.0)),
        ("twilight", direction(80.0, 0.0), direction(96.0, 0.0)),
    ];
    for (name, view, sun) in rays {
        let e = reference.radiance(ground, view, sun, &[440.0, 550.0, 680.0]);
        let h = Fnv::new().f64s(&e.mean).f64s(&e.stderr);
        hashes.insert(format!("reference/{name}"), h.hex());
        let xyz = reference.radiance_xyz(ground, view, sun);
        let h = Fnv::new().f64s(&xyz.mean).f64s(&xyz.stderr);
        hashes.insert(format!("reference-xyz/{name}"), h.hex());
    }
    hashes
}

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/hashes.txt")
}

fn format_hashes(hashes: &BTreeMap<String, String>) -> String {
    let mut text = String::from(
        "# FNV-1a hashes of tables, frames and reference estimates (tests/golden_frames.rs).\n\
         # Re-bless: SKYSCATTER_BLESS=1 cargo test --release --test golden_frames\n",
    );
    for (name, hash) in hashes {
        text.push_str(&format!("{name} {hash}\n"));
    }
    text
}

#[test]
fn tables_frames_and_reference_match_their_golden_hashes() {
    let hashes = compute_hashes();
    let path = golden_path();
    if std::env::var_os("SKYSCATTER_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, format_hashes(&hashes)).unwrap();
        eprintln!("blessed {}", path.display());
        return;
    }
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (bless it: see the module doc)", path.display()));
    let golden: BTreeMap<String, String> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (name, hash) = l.split_once(' ').expect("'name hash' lines");
            (name.to_string(), hash.trim().to_string())
        })
        .collect();
    let differing: Vec<String> = hashes
        .iter()
        .filter(|(name, hash)| golden.get(*name) != Some(hash))
        .map(|(name, hash)| format!("{name}: {hash}, golden {:?}", golden.get(name)))
        .collect();
    let missing: Vec<&String> = golden.keys().filter(|k| !hashes.contains_key(*k)).collect();
    assert!(
        differing.is_empty() && missing.is_empty(),
        "changed: {differing:#?}\nno longer computed: {missing:?}\n(a change meant to move \
         these re-blesses them: see the module doc)"
    );
}

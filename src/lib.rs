//! skyscatter: physically based planetary atmospheres on the CPU, after Bruneton & Neyret's
//! *Precomputed Atmospheric Scattering* (2008) and Bruneton's 2017 reference implementation.
//!
//! Data flow: [`atmosphere`] (parameters) → [`precompute`] (look-up tables, with rayon) →
//! [`tables`] (storage, files, cache) → rendering. [`mapping`] converts between physical
//! ray parameters and table coordinates; [`integrate`] holds the physics as plain functions.
//! [`spectral`] adds N-band tables, CIE XYZ / sRGB conversion and precomputed luminance.
//!
//! # Using the library
//!
//! A program gets tables once, then shades frames (or single rays) from them. Below: tables
//! at a quarter of the default sizes and 2 scattering orders (about a second), a frame, and a
//! packet of 8 rays checked against the scalar path.
//!
//! ```
//! use skyscatter::atmosphere::Atmosphere;
//! use skyscatter::mapping::TableSizes;
//! use skyscatter::precompute::{precompute, Orders, PrecomputeOptions};
//! use skyscatter::render::camera::{named_view, sun_direction, Camera, Projection, View};
//! use skyscatter::render::frame::{render_display, FrameOptions};
//! use skyscatter::render::output::LinearImage;
//! use skyscatter::render::packet::{PacketCamera, PacketScene};
//! use skyscatter::render::reads::DirectReads;
//! use skyscatter::render::shade::Scene;
//! use skyscatter::render::tonemap::ToneMapping;
//! use skyscatter::tables::Precision;
//! use skyscatter::simd::Vec3x8;
//!
//! // (a) Tables. `precompute` computes them; `tables::cache::load_or_compute(hash, compute)`
//! // (with `hash = precompute::parameter_hash(&atm, &options)`) reuses them from the table
//! // cache directory, and `tables::file::load(path)` / `tables::file::save(&tables, path)`
//! // read and write a table file.
//! let atm = Atmosphere::preset("earth").unwrap().rgb();
//! let options = PrecomputeOptions {
//!     sizes: TableSizes::default().scaled(0.25),
//!     orders: Orders::Fixed(2),
//!     precision: Precision::F16,
//!     ..PrecomputeOptions::default()
//! };
//! let (tables, _report) = precompute(&atm, &options, &|_progress| {}).unwrap();
//! let scene = Scene::new(&tables, &atm);
//!
//! // (b) A 64×32 frame looking straight up at noon: linear radiance in `linear`, tone-mapped
//! // 0x00RRGGBB pixels in `display`.
//! let noon = named_view("ground-noon").unwrap();
//! let view = View { view_zenith_deg: 0.0, ..noon };
//! let (width, height) = (64, 32);
//! let camera = Camera::new(&view, atm.bottom_radius_km, width, height);
//! let sun = sun_direction(&view);
//! let mut linear = LinearImage::new(width, height);
//! let mut display = vec![0u32; width * height];
//! let tone = ToneMapping::default();
//! let frame = FrameOptions::default();
//! let projection = Projection::Perspective;
//! render_display(&scene, &camera, sun, projection, &tone, frame, &mut linear, &mut display);
//! assert!(linear.rgb.iter().all(|x| x.is_finite() && *x >= 0.0));
//! let [r, _, b] = linear.get(width / 2, height / 2);
//! assert!(b > 2.0 * r, "the zenith sky is blue: r = {r}, b = {b}");
//! let pixel = display[(height / 2) * width + width / 2];
//! assert!(pixel & 0xff > pixel >> 16, "and so is its display pixel: {pixel:06x}");
//!
//! // (c) Sky radiance for 8 rays at once, as SoA lanes: elevations 5°, 15°, …, 75° towards
//! // azimuth 0, checked lane by lane against the scalar `Scene::radiance`.
//! let packets = PacketScene::new(&scene);
//! let packet_camera = PacketCamera::new(&scene, camera.position, sun);
//! let rays: [glam::DVec3; 8] = std::array::from_fn(|i| {
//!     let (sin_e, cos_e) = (5.0 + 10.0 * i as f64).to_radians().sin_cos();
//!     glam::DVec3::new(cos_e, 0.0, sin_e)
//! });
//! let dir = Vec3x8::from_lanes(rays.map(|d| d.as_vec3()));
//! // `true, true`: some lane may see the ground or the sun disc (always correct; a frame
//! // passes false for tiles that cannot, to skip that work).
//! let l = packets.radiance(&packet_camera, dir, true, true, &mut DirectReads);
//! for (lane, ray) in rays.iter().enumerate() {
//!     let want = scene.radiance(camera.position, *ray, sun);
//!     for c in 0..3 {
//!         let got = l.lane(lane)[c] as f64;
//!         // f32 lanes against the f64 scalar oracle: within 0.01 % (here ~2e-6).
//!         let error = (got - want[c]).abs() / want[c];
//!         assert!(error <= 1e-4, "lane {lane}, channel {c}: {got} vs {}", want[c]);
//!     }
//! }
//! ```

pub mod atmosphere;
#[doc(hidden)]
pub mod fuzzing;
pub mod hash;
pub mod hillaire;
pub mod integrate;
pub mod mapping;
pub mod precompute;
pub mod reference;
pub mod render;
pub mod report;
pub mod simd;
pub mod spectral;
pub mod tables;
#[doc(hidden)]
pub mod testing;

//! The error-against-run-time report (`skyscatter report`): every real-time setting of a grid
//! (table size scale, 4D table precision, scattering orders, spectral mode, frame method:
//! the Bruneton tables per pixel, from a direction table or at a reduced rate, or Hillaire's
//! method, [`hillaire_methods`]) renders the named views at the viewer's 1280×720, and each frame is timed and compared with
//! a converged path-traced reference ([`reference_image`]) at a stratified sample of the
//! frame's pixels ([`sample`]) by the metrics of [`metrics`]; the twilight and seam checks of
//! [`seams`] run on the default setting's tables. [`write`] and [`plot`] turn the results
//! into `report.md`, `report.csv` and `error_vs_time.png`.
//!
//! The real-time frame is the viewer's: [`Renderer`] by the setting's frame method,
//! `render_display_only` (packets, tiles, tone mapping) timed with the camera moving every
//! frame (so that a direction table is shaded in every timed frame) and only turning, and
//! `render_display`'s linear output converted to absolute CIE XYZ — the RGB mode's radiance at
//! 680, 550 and 440 nm (through the frame's colour matrix, [`crate::spectral::rgb_colour`], as
//! the viewer's frames are) read as the viewer shows it ([`rgb_mode_display_factors`]),
//! precomputed luminance from linear sRGB ([`linear_srgb_to_xyz`]).

pub mod metrics;
pub mod plot;
pub mod reference_image;
pub mod sample;
pub mod seams;
pub mod write;

use crate::atmosphere::Atmosphere;
use crate::hillaire::HillaireOptions;
use crate::integrate::{DensityQuadrature, BRUNETON_DENSITY_QUADRATURE, DENSITY_QUADRATURE};
use crate::precompute::Orders;
use crate::render::camera::{named_view, named_view_exposure, sun_direction, Camera, Projection};
use crate::render::coarse::ShadingRate;
use crate::render::direction_table::DirectionTableSize;
use crate::render::frame::FrameOptions;
use crate::render::method::{FrameMethod, Renderer};
use crate::render::output::LinearImage;
use crate::render::shade::Scene;
use crate::render::tonemap::ToneMapping;
use crate::spectral::colour::linear_srgb_to_xyz;
use crate::spectral::{luminance_atmosphere, SpectralMode};
use crate::tables::Precision;
use glam::DVec3;
use metrics::{image_errors, DisplayTransform, ImageErrors};
use reference_image::ReferenceImage;
use sample::PixelSample;
use std::time::Instant;

/// The views of the report (the named views of issue 3 but far-space, whose planet is a few
/// pixels wide at the report's resolution).
pub const REPORT_VIEWS: [&str; 6] = [
    "ground-noon",
    "ground-sunset",
    "twilight",
    "airliner",
    "low-orbit",
    "space",
];

/// Frames rendered before the timed ones (table slabs, caches, the thread pool).
pub const WARM_UP_FRAMES: usize = 5;

/// The viewer's frame size, at which every setting is rendered, compared and timed.
pub const REALTIME_SIZE: (usize, usize) = (1280, 720);

/// Rounds of the interleaved frame timing ([`interleaved_frame_times`]).
pub const TIMING_ROUNDS: usize = 5;

/// Name of the viewer's default setting in the report.
pub const DEFAULT_SETTING: &str = "default";

/// One real-time setting: how the tables are made and how frames are shaded from them.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    pub name: String,
    /// Factor on every table axis (1 = Bruneton's sizes).
    pub size_scale: f64,
    pub precision: Precision,
    pub orders: Orders,
    /// The scattering-density rule of the precomputation.
    pub density: DensityQuadrature,
    /// [`SpectralMode::Rgb`] or [`SpectralMode::Luminance`].
    pub mode: SpectralMode,
    /// In the RGB mode, how frames turn the three samples into colour.
    pub rgb_colour: RgbColour,
    /// Per pixel or from a direction table, at every pixel or at a reduced rate, or
    /// Hillaire's method ([`hillaire_methods`]).
    pub frame: FrameMethod,
}

impl Setting {
    /// The viewer's default: default sizes, f16 4D tables, 4 orders, RGB.
    pub fn viewer_default() -> Setting {
        Setting {
            name: DEFAULT_SETTING.to_string(),
            size_scale: 1.0,
            precision: Precision::F16,
            orders: Orders::Fixed(4),
            density: DENSITY_QUADRATURE,
            mode: SpectralMode::Rgb,
            rgb_colour: RgbColour::PerSunElevation,
            frame: FrameMethod::PER_PIXEL,
        }
    }

    /// `scale 1 · f16 · 4 orders · RGB`, and ` · direction table 256×128 at ¼ rate` for a
    /// frame that is not per pixel at every pixel; Hillaire's method and its direction table
    /// alone for a Hillaire setting (which reads none of the Bruneton tables).
    pub fn describe(&self) -> String {
        if self.frame.is_hillaire() {
            return self.frame.to_string();
        }
        format!(
            "scale {} · {} · {}{} · {}{}{}",
            self.size_scale,
            self.precision,
            orders_label(self.orders),
            if self.density == DENSITY_QUADRATURE {
                String::new()
            } else {
                format!(" · density {}", self.density)
            },
            mode_label(self.mode),
            match (self.mode, self.rgb_colour) {
                (SpectralMode::Rgb, RgbColour::Diagonal) => " without colour matrix",
                (SpectralMode::Rgb, RgbColour::Global) => " with one colour matrix",
                _ => "",
            },
            if self.frame == FrameMethod::PER_PIXEL {
                String::new()
            } else {
                format!(" · {}", self.frame)
            }
        )
    }

    /// The setting's parameters without its name (what its tables depend on besides
    /// precision).
    fn with_name(mut self, name: String) -> Setting {
        self.name = name;
        self
    }
}

/// `4 orders`, `1 order`, `auto orders`.
pub fn orders_label(orders: Orders) -> String {
    match orders {
        Orders::Fixed(1) => "1 order".to_string(),
        Orders::Fixed(n) => format!("{n} orders"),
        Orders::Auto { .. } => "auto orders".to_string(),
    }
}

/// `RGB` or `luminance-15`.
pub fn mode_label(mode: SpectralMode) -> String {
    match mode {
        SpectralMode::Rgb => "RGB".to_string(),
        SpectralMode::Luminance(n) => format!("luminance-{n}"),
        SpectralMode::Bands(n) => format!("bands-{n}"),
    }
}

/// The frame methods of the report on the default tables, by setting name: direction tables
/// of 512×256 to 64×32 texels read at every pixel (`table-512` … `table-64`), the per-pixel
/// path at ½, ¼ and ⅛ rate (`half-rate`, `quarter-rate`, `eighth-rate`), and tables of
/// 256×128 to 64×32 at ¼ and ⅛ rate (`table-256-quarter-rate` … `table-64-eighth-rate`).
pub fn frame_methods() -> Vec<(String, FrameMethod)> {
    let table = |width: usize| DirectionTableSize::new(width, width / 2).expect("a table size");
    let mut methods = Vec::new();
    for width in [512, 256, 128, 64] {
        methods.push((format!("table-{width}"), FrameMethod::table(table(width))));
    }
    let rates = [
        ("half", ShadingRate::Half),
        ("quarter", ShadingRate::Quarter),
        ("eighth", ShadingRate::Eighth),
    ];
    for (name, rate) in rates {
        methods.push((format!("{name}-rate"), FrameMethod::rate(rate)));
    }
    for (name, rate) in &rates[1..] {
        for width in [256, 128, 64] {
            let method = FrameMethod {
                table: Some(table(width)),
                rate: *rate,
                hillaire: None,
            };
            methods.push((format!("table-{width}-{name}-rate"), method));
        }
    }
    methods
}

/// The setting called `name` in either grid of the report ([`settings_grid`]).
pub fn setting_named(name: &str) -> Option<Setting> {
    [true, false]
        .into_iter()
        .flat_map(settings_grid)
        .find(|s| s.name == name)
}

/// The names of every setting of both grids, the quick grid's first.
pub fn setting_names() -> Vec<String> {
    let mut names: Vec<String> = settings_grid(true).into_iter().map(|s| s.name).collect();
    for s in settings_grid(false) {
        if !names.contains(&s.name) {
            names.push(s.name);
        }
    }
    names
}

/// The setting whose frame the viewer shows while an edit of the air refines
/// ([`hillaire_methods`]).
pub const LIVE_FAST_SETTING: &str = "hillaire-quarter-rate";

/// Hillaire's method in the report, by setting name: `hillaire` (a 256×128 direction table,
/// 32 steps per view ray), `hillaire-quarter-rate` (the viewer's fast frame,
/// [`LIVE_FAST_SETTING`]: that table read at ¼ rate, tiles with an edge at every pixel, so
/// that the frames leave most of the cores to the refinement), `hillaire-steps-16` (half the
/// steps) and `hillaire-table-512` (a 512×256 direction table).
pub fn hillaire_methods() -> Vec<(String, FrameMethod)> {
    let size = |w: usize| DirectionTableSize::new(w, w / 2).expect("a table size");
    let options = HillaireOptions::default();
    let method = |w: usize, options: HillaireOptions| FrameMethod::hillaire(size(w), options);
    vec![
        ("hillaire".to_string(), method(256, options)),
        (
            LIVE_FAST_SETTING.to_string(),
            FrameMethod {
                rate: ShadingRate::Quarter,
                ..method(256, options)
            },
        ),
        (
            "hillaire-steps-16".to_string(),
            method(
                256,
                HillaireOptions {
                    view_steps: 16,
                    ..options
                },
            ),
        ),
        ("hillaire-table-512".to_string(), method(512, options)),
    ]
}

/// The settings of the report. Quick: the default and each factor varied alone (scale ½ and
/// 2, f32, orders 1, 2 and auto, precomputed luminance with 15 bands, the RGB mode with one
/// colour matrix for every sun elevation and without any), then the default tables shaded
/// by each of [`frame_methods`]. Full: every combination of the tables (3 × 2 × 4 × 2 = 48,
/// the default's row named [`DEFAULT_SETTING`]), [`RGB_GLOBAL_SETTING`],
/// [`RGB_SAMPLES_SETTING`] and the frame methods. Both end with [`hillaire_methods`].
pub fn settings_grid(quick: bool) -> Vec<Setting> {
    let default = Setting::viewer_default();
    let auto: Orders = "auto".parse().expect("auto orders");
    let luminance = SpectralMode::Luminance(crate::spectral::bands::DEFAULT_LUMINANCE_BANDS);
    if quick {
        let vary = |name: &str, f: &dyn Fn(&mut Setting)| {
            let mut s = default.clone().with_name(name.to_string());
            f(&mut s);
            s
        };
        let mut grid = vec![
            default.clone(),
            vary("f32", &|s| s.precision = Precision::F32),
            vary("scale-0.5", &|s| s.size_scale = 0.5),
            vary("scale-2", &|s| s.size_scale = 2.0),
            vary("orders-1", &|s| s.orders = Orders::Fixed(1)),
            vary("orders-2", &|s| s.orders = Orders::Fixed(2)),
            vary("orders-auto", &|s| s.orders = auto),
            vary(DENSITY_MIDPOINT_SETTING, &|s| {
                s.density = BRUNETON_DENSITY_QUADRATURE
            }),
            vary("luminance-15", &|s| s.mode = luminance),
            vary(RGB_GLOBAL_SETTING, &|s| s.rgb_colour = RgbColour::Global),
            vary(RGB_SAMPLES_SETTING, &|s| s.rgb_colour = RgbColour::Diagonal),
        ];
        for (name, method) in frame_methods().into_iter().chain(hillaire_methods()) {
            grid.push(vary(&name, &|s| s.frame = method));
        }
        return grid;
    }
    let mut grid = Vec::new();
    for mode in [SpectralMode::Rgb, luminance] {
        for size_scale in [0.5, 1.0, 2.0] {
            for orders in [Orders::Fixed(1), Orders::Fixed(2), Orders::Fixed(4), auto] {
                for precision in [Precision::F16, Precision::F32] {
                    let s = Setting {
                        name: String::new(),
                        size_scale,
                        precision,
                        orders,
                        density: DENSITY_QUADRATURE,
                        mode,
                        rgb_colour: RgbColour::PerSunElevation,
                        frame: FrameMethod::PER_PIXEL,
                    };
                    let name = if s == Setting::viewer_default().with_name(String::new()) {
                        DEFAULT_SETTING.to_string()
                    } else {
                        format!(
                            "scale-{size_scale}-{precision}-orders-{}-{}",
                            match orders {
                                Orders::Fixed(n) => n.to_string(),
                                Orders::Auto { .. } => "auto".to_string(),
                            },
                            match mode {
                                SpectralMode::Rgb => "rgb".to_string(),
                                m => mode_label(m),
                            }
                        )
                    };
                    grid.push(s.with_name(name));
                }
            }
        }
    }
    let mut global = default.clone().with_name(RGB_GLOBAL_SETTING.to_string());
    global.rgb_colour = RgbColour::Global;
    grid.push(global);
    let mut samples = default.clone().with_name(RGB_SAMPLES_SETTING.to_string());
    samples.rgb_colour = RgbColour::Diagonal;
    grid.push(samples);
    for (name, method) in frame_methods().into_iter().chain(hillaire_methods()) {
        let mut s = default.clone().with_name(name);
        s.frame = method;
        grid.push(s);
    }
    grid
}

/// The setting with Bruneton's midpoint density rule ([`BRUNETON_DENSITY_QUADRATURE`], the
/// default's cost), to show that rule's error against the default's.
pub const DENSITY_MIDPOINT_SETTING: &str = "density-midpoint";

/// The setting that reads the RGB mode's three samples without the colour matrix (the
/// diagonal white balance alone), to show what the matrix buys.
pub const RGB_SAMPLES_SETTING: &str = "rgb-diagonal";

/// The setting that reads the RGB mode through the one colour matrix fitted over every sun
/// elevation ([`crate::spectral::rgb_colour::fit_rgb_colour`]) instead of the matrices per sun
/// elevation, to show what those buy.
pub const RGB_GLOBAL_SETTING: &str = "rgb-global-matrix";

/// How the RGB mode's frames turn its three samples into colour
/// ([`crate::spectral::rgb_colour`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RgbColour {
    /// The diagonal white balance alone.
    Diagonal,
    /// One colour matrix for every sun elevation.
    Global,
    /// The matrix of the frame's sun elevation and altitude, as the viewer shows them
    /// ([`crate::spectral::rgb_colour::ColourMatrices`]).
    PerSunElevation,
}

/// The quick report's reference noise floor, dB: 1 dB over the 50 dB that a 45 dB result
/// needs to be seen, since the floor is met on estimated deviations.
pub const QUICK_NOISE_FLOOR_DB: f64 = 51.0;

/// Resolution, pixel sample, frames and reference convergence of a report run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReportConfig {
    /// The frames' size (the viewer's [`REALTIME_SIZE`] unless `--size` says otherwise).
    pub width: usize,
    pub height: usize,
    /// The interior sample's grid (cells across, down) and the most edge pixels sampled
    /// ([`PixelSample::stratified`]).
    pub grid: (usize, usize),
    pub edge_samples: usize,
    /// Timed frames per (setting, view) at [`REALTIME_SIZE`], moving and again turning:
    /// [`TIMING_ROUNDS`] interleaved rounds of `frames / TIMING_ROUNDS`, each after
    /// [`WARM_UP_FRAMES`].
    pub frames: usize,
    pub reference: reference_image::ReferenceImageOptions,
}

impl ReportConfig {
    /// `--quick`: 1280×720 frames compared at a 96×54 grid and up to 1 024 edge pixels, 20
    /// timed frames, reference to 1.5 % (128 to 1 024 paths per pixel) and sampled for a
    /// noise floor of [`QUICK_NOISE_FLOOR_DB`] (up to 32 768 paths per pixel).
    pub fn quick() -> ReportConfig {
        ReportConfig {
            width: REALTIME_SIZE.0,
            height: REALTIME_SIZE.1,
            grid: (96, 54),
            edge_samples: 1024,
            frames: 20,
            reference: reference_image::ReferenceImageOptions {
                target_rel_stderr: 0.015,
                batch_samples: 64,
                max_samples: 1024,
                peak_rel_stderr: 0.0,
                noise_floor_db: QUICK_NOISE_FLOOR_DB,
                max_orders: 256,
                seed: 1,
            },
        }
    }

    /// The full report: 1280×720 frames compared at a 256×144 grid and up to 4 096 edge
    /// pixels, 40 timed frames, reference to 0.5 % (256 to 32 768 paths) and sampled for a
    /// noise floor of 60 dB (up to 1 048 576 paths).
    pub fn full() -> ReportConfig {
        ReportConfig {
            width: REALTIME_SIZE.0,
            height: REALTIME_SIZE.1,
            grid: (256, 144),
            edge_samples: 4096,
            frames: 40,
            reference: reference_image::ReferenceImageOptions {
                target_rel_stderr: 0.005,
                batch_samples: 128,
                max_samples: 32768,
                peak_rel_stderr: 0.0,
                noise_floor_db: 60.0,
                max_orders: 256,
                seed: 1,
            },
        }
    }

    /// The pixel sample of the frame of `camera` with the sun along `sun`.
    pub fn sample(&self, atm: &Atmosphere, camera: &Camera, sun: DVec3) -> PixelSample {
        PixelSample::stratified(atm, camera, sun, self.grid, self.edge_samples)
    }
}

/// The camera and sun of report view `name` at the report's resolution.
pub fn view_camera(name: &str, atm: &Atmosphere, config: &ReportConfig) -> Option<(Camera, DVec3)> {
    let view = named_view(name)?;
    Some((
        Camera::new(&view, atm.bottom_radius_km, config.width, config.height),
        sun_direction(&view),
    ))
}

/// How every image of view `name` is displayed for CIEDE2000: the view's exposure, white
/// balanced to the sun's colour (its linear sRGB outside the atmosphere).
pub fn view_display(name: &str, atm: &Atmosphere) -> DisplayTransform {
    let mode = SpectralMode::Luminance(crate::spectral::bands::DEFAULT_LUMINANCE_BANDS);
    let sun = luminance_atmosphere(atm, &mode.bands()).solar_irradiance;
    DisplayTransform::new(
        sun,
        f64::from(named_view_exposure(name)) * mode.exposure_scale(),
    )
}

/// One row of the report: a setting on a view.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub setting: String,
    pub view: String,
    /// The size of the frames compared.
    pub width: usize,
    pub height: usize,
    /// Median frame time at [`REALTIME_SIZE`], ms, with the camera moving every frame (a
    /// direction table shaded in each): the cost in the viewer of a moving camera.
    pub frame_ms_realtime: f64,
    /// The same with the camera only turning (a direction table kept).
    pub frame_ms_turn_realtime: f64,
    /// Wall time to build the setting's tables from nothing, ms: the Bruneton precomputation,
    /// or Hillaire's two tables.
    pub tables_ms: f64,
    pub errors: ImageErrors,
}

/// Per-channel factors that turn the RGB mode's radiance `(L_680, L_550, L_440)` into the
/// absolute linear sRGB the viewer shows: the viewer white-balances each channel by the sun's
/// irradiance at its wavelength, so it displays `L_c / E_c`, the fraction of sunlight the sky
/// sends in that band; shown against the sun's true colour that is
/// `sRGB_c = (L_c / E_c) · sun_c`, with `sun` the linear sRGB of the solar spectrum
/// (`683 ∫ E(λ)(x̄, ȳ, z̄) dλ` → sRGB). (Reading the three samples as a piecewise-linear
/// spectrum instead, [`crate::spectral::colour::rgb_mode_to_xyz`], gives a sky luminance a few per cent higher, the
/// convexity of λ⁻⁴ between 440, 550 and 680 nm; the report measures what the viewer shows.)
pub fn rgb_mode_display_factors(atm: &Atmosphere) -> DVec3 {
    let mode = SpectralMode::Luminance(crate::spectral::bands::DEFAULT_LUMINANCE_BANDS);
    let sun = luminance_atmosphere(atm, &mode.bands()).solar_irradiance;
    sun / atm.rgb().solar_irradiance
}

/// Absolute CIE XYZ (Y in cd m⁻²) of a linear image shaded in `mode`: precomputed luminance
/// is linear sRGB already; the RGB mode is read as the viewer shows it
/// ([`rgb_mode_display_factors`]).
pub fn image_xyz(image: &LinearImage, mode: SpectralMode, atm: &Atmosphere) -> Vec<DVec3> {
    let factors = match mode {
        SpectralMode::Rgb => rgb_mode_display_factors(atm),
        _ => DVec3::ONE,
    };
    image
        .rgb
        .chunks_exact(3)
        .map(|c| {
            let l = DVec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
            linear_srgb_to_xyz(l * factors)
        })
        .collect()
}

/// The tone mapping the viewer shows report view `name` with in `mode`.
fn view_tone(name: &str, mode: SpectralMode) -> ToneMapping {
    ToneMapping {
        exposure: (f64::from(named_view_exposure(name)) * mode.exposure_scale()) as f32,
        ..ToneMapping::default()
    }
}

/// The viewer's frame of `scene` shaded in `mode` by `method` for report view `name` at
/// `config`'s resolution (`render_display`'s linear frame), as absolute XYZ, at the pixels of
/// `sample` (every pixel if `None`).
pub fn render_view(
    name: &str,
    scene: &Scene,
    (mode, method): (SpectralMode, FrameMethod),
    atm: &Atmosphere,
    config: &ReportConfig,
    sample: Option<&PixelSample>,
) -> Option<Vec<DVec3>> {
    let (camera, sun) = view_camera(name, atm, config)?;
    let mut linear = LinearImage::new(config.width, config.height);
    let mut display = vec![0u32; config.width * config.height];
    Renderer::new(scene, method)
        .frame(
            &camera,
            sun,
            Projection::Perspective,
            FrameOptions::default(),
        )
        .render_display(&view_tone(name, mode), &mut linear, &mut display);
    let xyz = image_xyz(&linear, mode, atm);
    Some(match sample {
        Some(sample) => sample.pick(&xyz),
        None => xyz,
    })
}

/// How the camera changes between the timed frames of [`time_view`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Between two positions 3 m apart along the vertical: a direction table is shaded in
    /// every frame.
    Move,
    /// Between two view directions 0.1° apart in azimuth: a direction table is kept.
    Turn,
}

/// The two poses of `view` that timed frames alternate between.
fn poses(view: &crate::render::camera::View, motion: Motion) -> [crate::render::camera::View; 2] {
    let mut other = *view;
    match motion {
        Motion::Move => other.altitude_km += 0.003,
        Motion::Turn => other.view_azimuth_deg += 0.1,
    }
    [*view, other]
}

/// Wall times (ms) of `frames` display frames of report view `name` at [`REALTIME_SIZE`] as
/// the viewer renders them (`render_display_only` by `method`: no linear frame), the camera
/// alternating between the two poses of `motion`, after [`WARM_UP_FRAMES`].
pub fn time_view(
    name: &str,
    scene: &Scene,
    (mode, method): (SpectralMode, FrameMethod),
    atm: &Atmosphere,
    motion: Motion,
    frames: usize,
) -> Option<Vec<f64>> {
    let view = named_view(name)?;
    let (w, h) = REALTIME_SIZE;
    let cameras = poses(&view, motion).map(|v| Camera::new(&v, atm.bottom_radius_km, w, h));
    let sun = sun_direction(&view);
    let tone = view_tone(name, mode);
    let mut display = vec![0u32; w * h];
    let mut renderer = Renderer::new(scene, method);
    let mut times_ms = Vec::with_capacity(frames);
    for i in 0..frames + WARM_UP_FRAMES {
        let camera = &cameras[i % 2];
        let start = Instant::now();
        renderer
            .frame(
                camera,
                sun,
                Projection::Perspective,
                FrameOptions::default(),
            )
            .render_display_only(&tone, &mut display);
        if i >= WARM_UP_FRAMES {
            times_ms.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    Some(times_ms)
}

/// The errors of the frame `xyz` of view `name` (at the reference's sample pixels) against
/// `reference`, weighted as the sample says.
pub fn view_errors(
    name: &str,
    xyz: &[DVec3],
    reference: &ReferenceImage,
    atm: &Atmosphere,
) -> ImageErrors {
    image_errors(
        xyz,
        &reference.xyz,
        &reference.sample.classes,
        &view_display(name, atm),
        Some(&reference.stderr_y),
        Some(&reference.sample.weights),
    )
}

/// Frame times of every (scene, view) pair at [`REALTIME_SIZE`], interleaved so that a noisy
/// machine slows all of them alike: `rounds` rounds, each rendering every pair
/// `frames_per_round` times (after the warm-up) with the camera moving and then turning;
/// returns the medians per pair (ms, moving and turning), indexed `[scene][view]`.
pub fn interleaved_frame_times(
    scenes: &[(&Scene, SpectralMode, FrameMethod)],
    views: &[&str],
    atm: &Atmosphere,
    rounds: usize,
    frames_per_round: usize,
    progress: &dyn Fn(),
) -> Vec<Vec<(f64, f64)>> {
    let mut samples = vec![vec![(Vec::new(), Vec::new()); views.len()]; scenes.len()];
    for _ in 0..rounds.max(1) {
        for (k, (scene, mode, method)) in scenes.iter().enumerate() {
            for (v, view) in views.iter().enumerate() {
                let how = (*mode, *method);
                let frames = frames_per_round.max(1);
                if let Some(t) = time_view(view, scene, how, atm, Motion::Move, frames) {
                    samples[k][v].0.extend(t);
                }
                if let Some(t) = time_view(view, scene, how, atm, Motion::Turn, frames) {
                    samples[k][v].1.extend(t);
                }
            }
            progress();
        }
    }
    let median = |t: &[f64]| metrics::quantile(t, 0.5);
    samples
        .iter()
        .map(|per_view| {
            per_view
                .iter()
                .map(|(m, t)| (median(m), median(t)))
                .collect()
        })
        .collect()
}

/// 8-bit sRGB pixels (row-major RGB) of absolute XYZ `xyz` shown with `display`.
pub fn display_srgb8(xyz: &[DVec3], display: &DisplayTransform) -> Vec<u8> {
    xyz.iter()
        .flat_map(|c| {
            let shown = display.display_linear_srgb(*c);
            shown.to_array().map(|v| {
                (crate::render::tonemap::linear_to_srgb(v as f32).clamp(0.0, 1.0) * 255.0).round()
                    as u8
            })
        })
        .collect()
}

/// A false-colour map of the signed relative luminance error `(Y − Y_ref)/Y_ref` of `test`
/// against `reference`: white where exact, towards red where too bright and blue where too
/// dark, saturating at ±`full_scale`; pixels not compared are black, sun-disc pixels grey.
pub fn error_map_srgb8(test: &[DVec3], reference: &ReferenceImage, full_scale: f64) -> Vec<u8> {
    use metrics::PixelClass;
    test.iter()
        .zip(&reference.xyz)
        .zip(&reference.sample.classes)
        .flat_map(|((t, r), class)| match class {
            PixelClass::Space => [0, 0, 0],
            PixelClass::SunDisc => [128, 128, 128],
            _ if r.y <= 0.0 => [0, 255, 0],
            _ => {
                let e = ((t.y - r.y) / r.y / full_scale).clamp(-1.0, 1.0);
                let fade = (255.0 * (1.0 - e.abs())).round() as u8;
                if e >= 0.0 {
                    [255, fade, fade]
                } else {
                    [fade, fade, 255]
                }
            }
        })
        .collect()
}

//! `skyscatter bench --edit`: scripted edits of the air on one view, as the viewer makes them
//! (issue 16): per edit one JSON line with the steady frame time before it, the time to
//! rebuild the fast method's tables, the time from the edit to the first frame that shows it
//! (Hillaire's tables, the marched direction table, the frame), the time to the first frame
//! from the Bruneton tables refined in the background, and the worst frame meanwhile (frames
//! paced at 60 per second, the camera turning a little each frame, as a person looking
//! around would).

use super::live::{apply, Air, Edit, FastAir, Refiner};
use super::{tables_arg, Failure};
use skyscatter::atmosphere::BandAtmosphere;
use skyscatter::precompute::{self, PrecomputeOptions};
use skyscatter::render::camera::{sun_direction, Camera, Projection, View};
use skyscatter::render::frame::{render_display_only, FrameOptions};
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::ToneMapping;
use skyscatter::spectral::rgb_colour::{fit_rgb_colours, ColourMatrices};
use skyscatter::tables::TableSet;
use std::time::{Duration, Instant};

/// The scripted edits.
pub const EDITS: [(&str, Edit); 3] = [
    ("aerosol x2", Edit::Aerosol(2.0)),
    ("rayleigh x0.5", Edit::Rayleigh(0.5)),
    ("preset change", Edit::Preset(1)),
];

/// Frames of the steady frame time before each edit.
const STEADY_FRAMES: usize = 20;
/// The viewer's frame period (60 frames per second).
const FRAME_PERIOD: Duration = Duration::from_micros(16_667);
/// The longest a refinement may take before the bench gives up on it.
const REFINE_TIMEOUT: Duration = Duration::from_secs(600);

/// The scene of the current air's Bruneton tables.
fn scene<'a>(
    tables: &'a TableSet,
    band: &'a BandAtmosphere,
    matrices: &ColourMatrices,
) -> Scene<'a> {
    Scene::new(tables, band).with_colour_matrices(matrices.clone())
}

/// The viewer's frame of `scene`.
fn bruneton_frame(
    scene: &Scene,
    (camera, sun): (&Camera, glam::DVec3),
    tone: &ToneMapping,
    pixels: &mut [u32],
) {
    let p = Projection::Perspective;
    render_display_only(scene, camera, sun, p, tone, FrameOptions::default(), pixels);
}

/// Runs the edits on `view` at `width × height` in `pool`, printing one JSON line each.
pub fn run(
    air_arg: &str,
    options: PrecomputeOptions,
    view: &View,
    (width, height): (usize, usize),
    tone: &ToneMapping,
    pool: &rayon::ThreadPool,
) -> Result<(), Failure> {
    let atmosphere = tables_arg::atmosphere_named(air_arg)?;
    let mut air = Air {
        preset: air_arg.to_string(),
        atmosphere,
    };
    let mut refiner = Refiner::new(pool.current_num_threads()).map_err(Failure::other)?;
    refiner.use_cache = false;
    let mut band = air.atmosphere.rgb();
    let start = Instant::now();
    let (mut tables, _) = pool
        .install(|| precompute::precompute(&band, &options, &|_| {}))
        .map_err(Failure::other)?;
    let plain_ms = start.elapsed().as_secs_f64() * 1e3;
    let mut matrices = pool.install(|| fit_rgb_colours(&air.atmosphere));
    let mut pixels = vec![0u32; width * height];
    for (label, edit) in EDITS {
        let mut camera_view = *view;
        let camera = Camera::new(&camera_view, band.bottom_radius_km, width, height);
        let sun = sun_direction(&camera_view);
        let mut steady = Vec::with_capacity(STEADY_FRAMES + 3);
        let current = scene(&tables, &band, &matrices);
        for _ in 0..STEADY_FRAMES + 3 {
            let t = Instant::now();
            pool.install(|| bruneton_frame(&current, (&camera, sun), tone, &mut pixels));
            steady.push(t.elapsed().as_secs_f64() * 1e3);
        }
        drop(current);
        let steady = median(&mut steady[3..]);

        let edited = Instant::now();
        let (next, _) = apply(&air, edit).map_err(Failure::other)?;
        let fast = pool.install(|| FastAir::new(&next.atmosphere));
        let fast_tables_ms = edited.elapsed().as_secs_f64() * 1e3;
        refiner.start(&next.atmosphere, options);
        let camera = Camera::new(&camera_view, fast.band.bottom_radius_km, width, height);
        let table = pool.install(|| fast.table(camera.position, sun));
        pool.install(|| fast.render(&table, &camera, Some(&matrices), tone, &mut pixels));
        let first_frame_ms = edited.elapsed().as_secs_f64() * 1e3;

        let mut worst_ms = 0.0f64;
        let refined = loop {
            let tick = Instant::now();
            if let Some(outcome) = refiner.poll() {
                break outcome.map_err(Failure::other)?;
            }
            if edited.elapsed() > REFINE_TIMEOUT {
                return Err(Failure::other("the refinement took more than 10 minutes"));
            }
            camera_view.view_azimuth_deg += 0.25;
            let camera = Camera::new(&camera_view, fast.band.bottom_radius_km, width, height);
            pool.install(|| fast.render(&table, &camera, Some(&matrices), tone, &mut pixels));
            worst_ms = worst_ms.max(tick.elapsed().as_secs_f64() * 1e3);
            if let Some(rest) = FRAME_PERIOD.checked_sub(tick.elapsed()) {
                std::thread::sleep(rest);
            }
        };
        (air, band, tables, matrices) = (next, fast.band, refined.tables, refined.matrices);
        let camera = Camera::new(&camera_view, band.bottom_radius_km, width, height);
        let sun = sun_direction(&camera_view);
        let refined_scene = scene(&tables, &band, &matrices);
        pool.install(|| bruneton_frame(&refined_scene, (&camera, sun), tone, &mut pixels));
        let refine_ms = edited.elapsed().as_secs_f64() * 1e3;
        println!(
            "{{\"edit\":\"{label}\",\"air\":\"{}\",\"width\":{width},\"height\":{height},\"steady_frame_ms\":{steady:.3},\"fast_tables_ms\":{fast_tables_ms:.3},\"first_frame_ms\":{first_frame_ms:.3},\"refine_ms\":{refine_ms:.1},\"worst_frame_during_refine_ms\":{worst_ms:.3},\"plain_precompute_ms\":{plain_ms:.1}}}",
            air.label()
        );
    }
    Ok(())
}

/// The median of `samples` (sorted in place).
fn median(samples: &mut [f64]) -> f64 {
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

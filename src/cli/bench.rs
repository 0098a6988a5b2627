//! `skyscatter bench`: frame times of the named views, one JSON object per line, for one or
//! more settings and frame sizes timed interleaved in rounds (so that a noisy machine slows
//! them alike), with the camera moving, turning or still between frames.

use super::setting_arg::{self, parse_setting};
use super::view_arg::{named_view_arg, parse_size};
use super::{tables_arg, Failure, TableArgs};
use skyscatter::render::camera::{
    named_view_exposure, sun_direction, Camera, Projection, View, NAMED_VIEWS,
};
use skyscatter::render::frame::{
    record_table_reads, render_fill, replay_table_reads, FrameOptions,
};
use skyscatter::render::method::{FrameMethod, Renderer};
use skyscatter::render::output::MAX_IMAGE_SIDE;
use skyscatter::report::Setting;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub tables: TableArgs,
    /// Settings of the report to time, comma-separated (see `view --help` for the names);
    /// default: the table options above, shaded per pixel. Replaces --orders, --precision,
    /// --size-scale, --bands, --luminance and --tables.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = parse_setting,
        conflicts_with_all = ["orders", "precision", "size_scale", "bands", "luminance", "tables"]
    )]
    pub setting: Vec<Setting>,
    /// One named view (default: all of them).
    #[arg(long)]
    pub view: Option<String>,
    /// Frame sizes, WIDTHxHEIGHT, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1280x720")]
    pub size: Vec<String>,
    /// Timed frames per view, path, setting and size (after 3 warm-up frames in each round).
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Rounds: every (size, view, setting, path) is timed in each round, `frames / rounds`
    /// frames at a time, so that they are interleaved.
    #[arg(long, default_value_t = 1)]
    pub rounds: usize,
    /// Threads of the rayon pool (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Paths to time, comma-separated: simd (the real-time frame), scalar (the oracle),
    /// roofline (only the per-pixel frame's table reads), fill (a constant pixel written
    /// through the same tiles and threads: the memory floor of a frame).
    #[arg(long, value_delimiter = ',', default_values = ["simd", "scalar", "roofline"])]
    pub paths: Vec<BenchPath>,
    /// The camera between frames: `move` alternates between two positions 3 m apart (a
    /// direction table is shaded in every frame), `turn` between two view directions 0.1°
    /// apart (the table is kept), `still` renders the same frame.
    #[arg(long, value_enum, default_value = "move")]
    pub motion: Motion,
    /// Scripted edits of the air on one view (default ground-noon) instead: per edit the
    /// fast method's rebuild, the first frame that shows it, the background refinement to the
    /// Bruneton tables and the worst frame meanwhile (one JSON line each).
    #[arg(long)]
    pub edit: bool,
}

/// A way of producing a frame that `bench` times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchPath {
    Simd,
    Scalar,
    Roofline,
    Fill,
}

impl BenchPath {
    fn name(self) -> &'static str {
        match self {
            BenchPath::Simd => "simd",
            BenchPath::Scalar => "scalar",
            BenchPath::Roofline => "roofline",
            BenchPath::Fill => "fill",
        }
    }
}

/// How the camera changes from frame to frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Motion {
    Move,
    Turn,
    Still,
}

impl Motion {
    fn name(self) -> &'static str {
        match self {
            Motion::Move => "move",
            Motion::Turn => "turn",
            Motion::Still => "still",
        }
    }

    /// The two poses frames alternate between.
    fn poses(self, view: &View) -> [View; 2] {
        let other = match self {
            Motion::Move => View {
                altitude_km: view.altitude_km + 0.003,
                ..*view
            },
            Motion::Turn => View {
                view_azimuth_deg: view.view_azimuth_deg + 0.1,
                ..*view
            },
            Motion::Still => *view,
        };
        [*view, other]
    }
}

/// `p`-quantile (0..=1) of sorted samples, nearest rank.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// What is timed: a setting (none for `fill`), a path, a view and a size.
struct Job {
    setting: Option<usize>,
    path: BenchPath,
    view: usize,
    size: usize,
    times_ms: Vec<f64>,
}

pub fn run(args: &BenchArgs) -> Result<(), Failure> {
    let sizes = args
        .size
        .iter()
        .map(|s| parse_size(s))
        .collect::<Result<Vec<_>, _>>()?;
    if args.frames == 0 || args.frames > 100_000 {
        return Err(Failure::input(format!(
            "--frames must be 1 to 100000, got {}",
            args.frames
        )));
    }
    if args.rounds == 0 || args.rounds > args.frames {
        return Err(Failure::input(format!(
            "--rounds must be 1 to --frames ({}), got {}",
            args.frames, args.rounds
        )));
    }
    let threads = match args.threads {
        Some(0) => return Err(Failure::input("--threads must be at least 1")),
        Some(n) if n > 1024 => {
            return Err(Failure::input(format!("--threads {n} is more than 1024")))
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    debug_assert!(sizes
        .iter()
        .all(|(w, h)| *w <= MAX_IMAGE_SIDE && *h <= MAX_IMAGE_SIDE));
    let views: Vec<(&str, View)> = match &args.view {
        Some(name) => vec![(name.as_str(), named_view_arg(name)?)],
        None => NAMED_VIEWS.iter().map(|(n, v)| (*n, *v)).collect(),
    };
    if args.edit {
        if !args.setting.is_empty() || sizes.len() != 1 {
            return Err(Failure::input(
                "--edit times one size on the default frame: no --setting, one --size",
            ));
        }
        let mode = tables_arg::mode(&args.tables)?;
        let atm = tables_arg::shading_atmosphere(&args.tables)?;
        return run_edits(args, sizes[0], threads, mode, &atm);
    }
    let settings = if args.setting.is_empty() {
        vec![setting_arg::setting_of(&args.tables)?]
    } else {
        args.setting.clone()
    };
    // Every setting's tables and scene (kept: the timing interleaves them).
    let mut loaded = Vec::new();
    for setting in &settings {
        let targs = if args.setting.is_empty() {
            args.tables.clone()
        } else {
            setting_arg::table_args(&args.tables.atmosphere, setting, setting.precision)
        };
        let atm = tables_arg::shading_atmosphere(&targs)?;
        let tables = tables_arg::load(&targs, &atm)?;
        let mode = tables_arg::mode(&targs)?;
        loaded.push((targs, atm, tables, mode));
    }
    let scenes = loaded
        .iter()
        .zip(&settings)
        .map(|((targs, atm, tables, _), s)| setting_arg::setting_scene(targs, tables, atm, s))
        .collect::<Result<Vec<_>, _>>()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Failure::other(format!("cannot start {threads} threads: {e}")))?;

    let mut jobs = Vec::new();
    for size in 0..sizes.len() {
        for view in 0..views.len() {
            for &path in &args.paths {
                if path == BenchPath::Fill {
                    jobs.push(Job {
                        setting: None,
                        path,
                        view,
                        size,
                        times_ms: Vec::new(),
                    });
                    continue;
                }
                for (k, setting) in settings.iter().enumerate() {
                    if path == BenchPath::Roofline && setting.frame != FrameMethod::PER_PIXEL {
                        eprintln!(
                            "skyscatter: note: no roofline for {} (its frame is not the \
                             per-pixel one whose reads the roofline replays)",
                            setting.name
                        );
                        continue;
                    }
                    jobs.push(Job {
                        setting: Some(k),
                        path,
                        view,
                        size,
                        times_ms: Vec::new(),
                    });
                }
            }
        }
    }
    // One renderer per (setting, size, view): a direction table is kept between the frames
    // of its own pose only.
    let mut renderers: Vec<Vec<Vec<Renderer>>> = scenes
        .iter()
        .zip(&settings)
        .map(|(scene, s)| {
            (0..sizes.len())
                .map(|_| {
                    (0..views.len())
                        .map(|_| Renderer::new(scene, s.frame))
                        .collect()
                })
                .collect()
        })
        .collect();
    let mut pixels: Vec<Vec<u32>> = sizes.iter().map(|(w, h)| vec![0u32; w * h]).collect();
    let per_round = args.frames.div_ceil(args.rounds);
    let bottom = loaded[0].1.bottom_radius_km;
    pool.install(|| -> Result<(), Failure> {
        for _ in 0..args.rounds {
            for job in &mut jobs {
                let (width, height) = sizes[job.size];
                let (name, view) = views[job.view];
                let poses = args.motion.poses(&view);
                let cameras = poses.map(|v| Camera::new(&v, bottom, width, height));
                let sun = sun_direction(&view);
                let out = &mut pixels[job.size];
                let Some(k) = job.setting else {
                    for i in 0..per_round + 3 {
                        let start = Instant::now();
                        render_fill(width, height, i as u32, out);
                        if i >= 3 {
                            job.times_ms.push(start.elapsed().as_secs_f64() * 1e3);
                        }
                    }
                    continue;
                };
                let (_, atm, _, mode) = &loaded[k];
                let tone = super::ToneArgs {
                    exposure: None,
                    tone: Default::default(),
                }
                .tone_mapping(atm, *mode, named_view_exposure(name))?;
                let recorded = (job.path == BenchPath::Roofline).then(|| {
                    record_table_reads(&scenes[k], &cameras[0], sun, Projection::Perspective)
                });
                let renderer = &mut renderers[k][job.size][job.view];
                let options = FrameOptions {
                    simd: job.path != BenchPath::Scalar,
                    ..FrameOptions::default()
                };
                let mut checksum = 0.0f32;
                for i in 0..per_round + 3 {
                    let camera = &cameras[i % 2];
                    let start = Instant::now();
                    if let Some((reads, packet_camera)) = &recorded {
                        checksum += replay_table_reads(&scenes[k], packet_camera, reads);
                    } else {
                        renderer
                            .frame(camera, sun, Projection::Perspective, options)
                            .render_display_only(&tone, out);
                    }
                    if i >= 3 {
                        job.times_ms.push(start.elapsed().as_secs_f64() * 1e3);
                    }
                }
                std::hint::black_box(checksum);
            }
        }
        Ok(())
    })?;
    for job in &mut jobs {
        let (width, height) = sizes[job.size];
        let times = &mut job.times_ms;
        times.sort_by(f64::total_cmp);
        let median = quantile(times, 0.5);
        let setting = job.setting.map_or("-", |k| settings[k].name.as_str());
        println!(
            "{{\"view\":\"{}\",\"setting\":\"{setting}\",\"path\":\"{}\",\"motion\":\"{}\",\"width\":{width},\"height\":{height},\"threads\":{threads},\"frames\":{},\"median_ms\":{median:.3},\"p10_ms\":{:.3},\"p90_ms\":{:.3},\"mpix_per_s\":{:.2}}}",
            views[job.view].0,
            job.path.name(),
            args.motion.name(),
            times.len(),
            quantile(times, 0.1),
            quantile(times, 0.9),
            (width * height) as f64 / (median * 1e-3) / 1e6
        );
    }
    Ok(())
}

/// `bench --edit` ([`super::bench_edit`]): the RGB mode on one view.
fn run_edits(
    args: &BenchArgs,
    size: (usize, usize),
    threads: usize,
    mode: skyscatter::spectral::SpectralMode,
    atm: &skyscatter::atmosphere::BandAtmosphere,
) -> Result<(), Failure> {
    if mode != skyscatter::spectral::SpectralMode::Rgb || args.tables.tables.is_some() {
        return Err(Failure::input(
            "--edit edits the air in the RGB mode: no --tables, --bands or --luminance",
        ));
    }
    let name = args.view.as_deref().unwrap_or("ground-noon");
    let view = named_view_arg(name)?;
    let tone = super::ToneArgs {
        exposure: None,
        tone: Default::default(),
    }
    .tone_mapping(atm, mode, named_view_exposure(name))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Failure::other(format!("cannot start {threads} threads: {e}")))?;
    let options = tables_arg::options(&args.tables)?;
    super::bench_edit::run(&args.tables.atmosphere, options, &view, size, &tone, &pool)
}

//! `skyscatter bench`: frame times of the named views, one JSON object per line.

use super::view_arg::{named_view_arg, parse_size};
use super::{tables_arg, Failure, TableArgs};
use skyscatter::render::camera::{
    named_view_exposure, sun_direction, Camera, Projection, NAMED_VIEWS,
};
use skyscatter::render::frame::replay_table_reads;
use skyscatter::render::frame::{record_table_reads, render_display_only, FrameOptions};
use skyscatter::render::output::MAX_IMAGE_SIDE;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub tables: TableArgs,
    /// One named view (default: all of them).
    #[arg(long)]
    pub view: Option<String>,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    pub size: String,
    /// Timed frames per view and path (after 3 warm-up frames).
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Threads of the rayon pool (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Paths to time, comma-separated: simd (the real-time frame), scalar (the oracle),
    /// roofline (only the frame's table reads).
    #[arg(long, value_delimiter = ',', default_values = ["simd", "scalar", "roofline"])]
    pub paths: Vec<BenchPath>,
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
}

/// `p`-quantile (0..=1) of sorted samples, nearest rank.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

pub fn run(args: &BenchArgs) -> Result<(), Failure> {
    let (width, height) = parse_size(&args.size)?;
    if args.frames == 0 || args.frames > 100_000 {
        return Err(Failure::input(format!(
            "--frames must be 1 to 100000, got {}",
            args.frames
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
    debug_assert!(width <= MAX_IMAGE_SIDE && height <= MAX_IMAGE_SIDE);
    let views: Vec<(&str, _)> = match &args.view {
        Some(name) => {
            vec![(name.as_str(), named_view_arg(name)?)]
        }
        None => NAMED_VIEWS.iter().map(|(n, v)| (*n, *v)).collect(),
    };
    let mode = tables_arg::mode(&args.tables)?;
    let atm = tables_arg::shading_atmosphere(&args.tables)?;
    if args.edit {
        return run_edits(args, (width, height), threads, mode, &atm);
    }
    let tables = tables_arg::load(&args.tables, &atm)?;
    let scene = tables_arg::display_scene(&args.tables, &tables, &atm)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Failure::other(format!("cannot start {threads} threads: {e}")))?;
    let mut pixels = vec![0u32; width * height];
    for (name, view) in views {
        let tone = super::ToneArgs {
            exposure: None,
            tone: Default::default(),
        }
        .tone_mapping(&atm, mode, named_view_exposure(name))?;
        let camera = Camera::new(&view, atm.bottom_radius_km, width, height);
        let sun = sun_direction(&view);
        for &path in &args.paths {
            let options = FrameOptions {
                simd: path != BenchPath::Scalar,
                ..FrameOptions::default()
            };
            let recorded = (path == BenchPath::Roofline).then(|| {
                pool.install(|| record_table_reads(&scene, &camera, sun, Projection::Perspective))
            });
            let mut times_ms = Vec::with_capacity(args.frames);
            let mut checksum = 0.0f32;
            pool.install(|| {
                for i in 0..args.frames + 3 {
                    let start = Instant::now();
                    if path == BenchPath::Roofline {
                        if let Some((reads, packet_camera)) = &recorded {
                            checksum += replay_table_reads(&scene, packet_camera, reads);
                        }
                    } else {
                        render_display_only(
                            &scene,
                            &camera,
                            sun,
                            Projection::Perspective,
                            &tone,
                            options,
                            &mut pixels,
                        );
                    }
                    if i >= 3 {
                        times_ms.push(start.elapsed().as_secs_f64() * 1e3);
                    }
                }
            });
            std::hint::black_box(checksum);
            times_ms.sort_by(f64::total_cmp);
            let median = quantile(&times_ms, 0.5);
            let path = match path {
                BenchPath::Simd => "simd",
                BenchPath::Scalar => "scalar",
                BenchPath::Roofline => "roofline",
            };
            println!(
                "{{\"view\":\"{name}\",\"path\":\"{path}\",\"width\":{width},\"height\":{height},\"threads\":{threads},\"frames\":{},\"median_ms\":{median:.3},\"p10_ms\":{:.3},\"p90_ms\":{:.3},\"mpix_per_s\":{:.2}}}",
                args.frames,
                quantile(&times_ms, 0.1),
                quantile(&times_ms, 0.9),
                (width * height) as f64 / (median * 1e-3) / 1e6
            );
        }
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

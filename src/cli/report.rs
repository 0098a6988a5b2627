//! `skyscatter report [--quick] --out DIR`: the error-against-run-time report
//! ([`skyscatter::report`]): reference images of the views, then every setting's tables
//! (from the cache, computed the first time), frames timed and compared; writes
//! `DIR/report.md`, `DIR/report.csv`, `DIR/reference.csv` and `DIR/error_vs_time.png`.

use super::{setting_arg, tables_arg, Failure};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use skyscatter::atmosphere::Atmosphere;
use skyscatter::hillaire::HillaireLuts;
use skyscatter::render::shade::Scene;
use skyscatter::report::reference_image::{render_reference_sample, ReferenceImage};
use skyscatter::report::sample::PixelSample;
use skyscatter::report::write::{self, ReferenceRun, Report, SettingRun};
use skyscatter::report::{
    display_srgb8, error_map_srgb8, interleaved_frame_times, metrics, plot, render_view,
    settings_grid, view_camera, view_display, view_errors, ReportConfig, Row, REPORT_VIEWS,
    TIMING_ROUNDS,
};
use skyscatter::tables::Precision;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct ReportArgs {
    /// A smaller sample of each frame's pixels (a 96×54 grid and up to 1 024 edge pixels), a
    /// looser reference (1.5 % standard error, a 51 dB noise floor) and the settings varied
    /// one at a time: about 20 minutes on 2 cores with the tables cached (16 of them the
    /// references), plus one precomputation from nothing per distinct table set (the
    /// `tables_ms` column).
    #[arg(long)]
    pub quick: bool,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Atmosphere: a preset name or a scene file ending in .toml.
    #[arg(long, default_value = "earth")]
    pub atmosphere: String,
    /// Views, comma-separated (default: ground-noon, ground-sunset, twilight, airliner,
    /// low-orbit, space).
    #[arg(long, value_delimiter = ',')]
    pub views: Option<Vec<String>>,
    /// Only these settings of the grid, comma-separated by name (default: all; `default` is
    /// the viewer's).
    #[arg(long, value_delimiter = ',')]
    pub settings: Option<Vec<String>>,
    /// Frame size WIDTHxHEIGHT the errors are measured on (default 1280x720, the viewer's;
    /// frame times are always at 1280x720).
    #[arg(long)]
    pub size: Option<String>,
    /// Relative standard error of luminance each reference pixel is converged to (default
    /// 0.015 with --quick, else 0.005).
    #[arg(long)]
    pub reference_stderr: Option<f64>,
    /// Most reference paths per pixel, at least 32 (default 1024 with --quick, else 32768).
    #[arg(long)]
    pub max_samples: Option<usize>,
    /// Standard error of luminance, relative to the view's peak, that a reference pixel at
    /// --max-samples must also reach to stop (else it goes on to 8× --max-samples): the
    /// bright pixels that set the PSNR's noise floor get the paths (default 0, off: the
    /// noise-floor rule of --reference-floor-db does that job; 0.006 was --quick's before it).
    #[arg(long)]
    pub reference_peak_stderr: Option<f64>,
    /// Noise-floor PSNR (dB) each reference image is sampled for: every pixel also gets its
    /// share of the paths that floor needs, in proportion to its noise (default 51 with
    /// --quick, else 60; 0 turns it off).
    #[arg(long)]
    pub reference_floor_db: Option<f64>,
    /// Also write DIR/maps/: each frame as PNG, each view's reference at its sample pixels
    /// (black elsewhere), and a false-colour map of each frame's relative luminance error at
    /// those pixels (±10 % full scale).
    #[arg(long)]
    pub maps: bool,
}

/// The configuration of `args`, checked.
fn config(args: &ReportArgs) -> Result<ReportConfig, Failure> {
    let mut config = if args.quick {
        ReportConfig::quick()
    } else {
        ReportConfig::full()
    };
    if let Some(size) = &args.size {
        let (w, h) = super::view_arg::parse_size(size)?;
        if w * h > 1 << 24 {
            return Err(Failure::input(format!(
                "--size {w}x{h}: at most 2^24 pixels"
            )));
        }
        (config.width, config.height) = (w, h);
    }
    if let Some(e) = args.reference_stderr {
        if !(e.is_finite() && e > 0.0 && e < 1.0) {
            return Err(Failure::input(format!(
                "--reference-stderr must lie in (0, 1), got {e}"
            )));
        }
        config.reference.target_rel_stderr = e;
    }
    if let Some(e) = args.reference_peak_stderr {
        if !(e.is_finite() && (0.0..1.0).contains(&e)) {
            return Err(Failure::input(format!(
                "--reference-peak-stderr must lie in [0, 1), got {e}"
            )));
        }
        config.reference.peak_rel_stderr = e;
    }
    if let Some(db) = args.reference_floor_db {
        if !(db.is_finite() && (0.0..=200.0).contains(&db)) {
            return Err(Failure::input(format!(
                "--reference-floor-db must lie in [0, 200], got {db}"
            )));
        }
        config.reference.noise_floor_db = db;
    }
    if let Some(n) = args.max_samples {
        // At least two rounds of one group of paths (one per wavelength stratum).
        let least = 2 * skyscatter::report::reference_image::WAVELENGTH_STRATA;
        if !(least..=1 << 24).contains(&n) {
            return Err(Failure::input(format!(
                "--max-samples must be {least} to 16777216, got {n}"
            )));
        }
        config.reference.max_samples = n;
        config.reference.batch_samples = config.reference.batch_samples.min(n);
    }
    Ok(config)
}

fn bar(multi: &MultiProgress, len: u64, template: &str) -> ProgressBar {
    let bar = multi.add(ProgressBar::new(len));
    bar.set_style(
        ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// A frame of the report's size, black but at the pixels of `sample`, which get `rgb` (8-bit
/// RGB per sample pixel, in the sample's order).
fn paint(sample: &PixelSample, rgb: &[u8]) -> Vec<u8> {
    let mut frame = vec![0u8; sample.width * sample.height * 3];
    for (&(x, y), px) in sample.pixels.iter().zip(rgb.chunks_exact(3)) {
        let i = 3 * (y * sample.width + x);
        frame[i..i + 3].copy_from_slice(px);
    }
    frame
}

/// Writes `rgb` (8-bit, the report's size) as PNG `name` in `dir`, creating it.
fn save_png(
    dir: &std::path::Path,
    name: &str,
    rgb: &[u8],
    config: &ReportConfig,
) -> Result<(), Failure> {
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::other(format!("cannot create {}: {e}", dir.display())))?;
    let path = dir.join(name);
    image::save_buffer(
        &path,
        rgb,
        config.width as u32,
        config.height as u32,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| Failure::other(format!("cannot write {}: {e}", path.display())))
}

pub fn run(args: &ReportArgs) -> Result<(), Failure> {
    let started = Instant::now();
    let config = config(args)?;
    let atm: Atmosphere = tables_arg::atmosphere_named(&args.atmosphere)?;
    let views: Vec<String> = match &args.views {
        Some(v) => v.clone(),
        None => REPORT_VIEWS.iter().map(|s| s.to_string()).collect(),
    };
    for v in &views {
        if view_camera(v, &atm, &config).is_none() {
            return Err(Failure::input(format!(
                "unknown view '{v}' (known: {})",
                skyscatter::render::camera::NAMED_VIEWS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    let mut settings = settings_grid(args.quick);
    if let Some(names) = &args.settings {
        for n in names {
            if !settings.iter().any(|s| &s.name == n) {
                return Err(Failure::input(format!(
                    "unknown setting '{n}' (known: {})",
                    settings
                        .iter()
                        .map(|s| s.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        }
        settings.retain(|s| names.contains(&s.name));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Failure::other(format!("cannot create {}: {e}", args.out.display())))?;
    for file in [
        "report.md",
        "report.csv",
        "reference.csv",
        "error_vs_time.png",
    ] {
        super::out_path::check_writable(&args.out.join(file))?;
    }

    let multi = MultiProgress::new();
    // Reference images at each view's pixel sample, one bar per view.
    let mut references: Vec<(String, PixelSample, ReferenceImage)> = Vec::new();
    for view in &views {
        let (camera, sun) = view_camera(view, &atm, &config).expect("checked above");
        let sample = config.sample(&atm, &camera, sun);
        let bar = bar(
            &multi,
            1,
            &format!(
                "{{spinner}} reference {view:<14} [{{bar:30}}] {{percent:>3}}% ({{elapsed}}, eta {{eta}})"
            ),
        );
        let image = render_reference_sample(
            &atm,
            &camera,
            &sample,
            sun,
            &config.reference,
            &|done, total| {
                bar.set_length(total.max(1));
                bar.set_position(done.min(total));
            },
        );
        bar.finish();
        references.push((view.clone(), sample, image));
    }
    let maps = args.out.join("maps");
    if args.maps {
        for (view, sample, image) in &references {
            let display = view_display(view, &atm);
            let rgb = display_srgb8(&image.xyz, &display);
            let painted = paint(sample, &rgb);
            save_png(&maps, &format!("{view}-reference.png"), &painted, &config)?;
        }
    }
    let reference_runs: Vec<ReferenceRun> = references
        .iter()
        .map(|(view, sample, image)| {
            let stderr = image.sky_relative_stderr();
            let samples: Vec<f64> = image
                .samples
                .iter()
                .zip(&image.sample.classes)
                .filter(|(_, c)| c.compared())
                .map(|(n, _)| *n as f64)
                .collect();
            ReferenceRun {
                view: view.clone(),
                seconds: image.seconds,
                median_samples: metrics::quantile(&samples, 0.5) as usize,
                max_samples: samples.iter().copied().fold(0.0, f64::max) as usize,
                median_rel_stderr: metrics::quantile(&stderr, 0.5),
                noise_mean_rel_err: (2.0 / std::f64::consts::PI).sqrt()
                    * stderr.iter().sum::<f64>()
                    / stderr.len().max(1) as f64,
                p95_rel_stderr: metrics::quantile(&stderr, 0.95),
                noise_floor_psnr_db: image.noise_floor_psnr_db(),
                truncated_throughput: image.truncated_throughput,
                edge_samples: sample.edge_samples,
                edge_pixels: sample.edge_pixels,
                interior_samples: sample.len() - sample.edge_samples,
                interior_pixels: sample.interior_pixels,
            }
        })
        .collect();

    // Every setting's tables (kept: the frame timing interleaves the settings).
    let loading = bar(
        &multi,
        settings.len() as u64,
        "{spinner} tables   [{bar:30}] {pos}/{len} {msg} ({elapsed})",
    );
    let mut setting_runs = Vec::new();
    let mut loaded = Vec::new();
    // Precomputation times from nothing by parameter hash (settings that differ only in how
    // frames read the tables share them).
    let mut precompute_ms: Vec<(u64, f64)> = Vec::new();
    for setting in &settings {
        loading.set_message(setting.name.clone());
        // f32 tables: f16 ones are converted from them, as the precomputation itself does.
        let targs = setting_arg::table_args(&args.atmosphere, setting, Precision::F32);
        let tables_start = Instant::now();
        let shading = tables_arg::shading_atmosphere(&targs)?;
        let tables = tables_arg::load(&targs, &shading)?;
        let tables = if setting.precision == Precision::F32 {
            tables
        } else {
            tables.with_precision(setting.precision)
        };
        let tables_seconds = tables_start.elapsed().as_secs_f64();
        let (table_bytes, orders_done, tables_ms) = match setting.frame.hillaire {
            // Hillaire's settings read only their own two tables (the Bruneton ones loaded
            // above give the scene its atmosphere and colour matrices).
            Some(options) if setting.frame.is_hillaire() => {
                let start = Instant::now();
                let luts = HillaireLuts::build(&shading, &options);
                let ms = start.elapsed().as_secs_f64() * 1e3;
                let bytes = 4
                    * (2 * luts.transmittance.optical_depth().data.len()
                        + luts.multiple_scattering.data.len()
                        + luts.sky_irradiance.data.len());
                (bytes, 0, ms)
            }
            _ => {
                let hash = tables_arg::parameter_hash(&targs, &shading)?;
                let ms = match precompute_ms.iter().find(|(h, _)| *h == hash) {
                    Some((_, ms)) => *ms,
                    None => {
                        loading.set_message(format!("{}: precomputing from nothing", setting.name));
                        let ms = tables_arg::precompute_ms(&targs, &shading)?;
                        precompute_ms.push((hash, ms));
                        ms
                    }
                };
                (tables.bytes(), tables.orders, ms)
            }
        };
        setting_runs.push(SettingRun {
            setting: setting.clone(),
            table_bytes,
            orders_done,
            tables_seconds,
            tables_ms,
        });
        loaded.push((tables, shading, targs));
        loading.inc(1);
    }
    loading.finish_and_clear();
    let scenes = loaded
        .iter()
        .zip(&settings)
        .map(|((tables, shading, targs), setting)| {
            setting_arg::setting_scene(targs, tables, shading, setting)
        })
        .collect::<Result<Vec<Scene>, Failure>>()?;

    // The twilight and seam checks on the default setting (or the first one run).
    let seams_index = settings
        .iter()
        .position(|s| s.name == skyscatter::report::DEFAULT_SETTING)
        .unwrap_or(0);
    let checks = skyscatter::report::seams::all_checks(&scenes[seams_index]);
    let seams_markdown = skyscatter::report::seams::markdown(&checks, &settings[seams_index].name);

    // Errors: each (setting, view) frame against the reference at its sample pixels.
    let comparing = bar(
        &multi,
        (settings.len() * views.len()) as u64,
        "{spinner} compare  [{bar:30}] {pos}/{len} {msg} ({elapsed})",
    );
    let mut errors = Vec::new();
    for (setting, scene) in settings.iter().zip(&scenes) {
        for (view, sample, reference) in &references {
            comparing.set_message(format!("{}: {view}", setting.name));
            let how = (setting.mode, setting.frame);
            let frame =
                render_view(view, scene, how, &atm, &config, None).expect("views checked above");
            let xyz = sample.pick(&frame);
            errors.push(view_errors(view, &xyz, reference, &atm));
            if args.maps {
                let display = view_display(view, &atm);
                let name = &setting.name;
                let shown = display_srgb8(&frame, &display);
                save_png(&maps, &format!("{view}-{name}.png"), &shown, &config)?;
                let error = paint(sample, &error_map_srgb8(&xyz, reference, 0.1));
                save_png(&maps, &format!("{view}-{name}-error.png"), &error, &config)?;
            }
            comparing.inc(1);
        }
    }
    comparing.finish_and_clear();

    // Frame times at 1280×720, interleaved over the settings, moving and turning.
    let timing = bar(
        &multi,
        (TIMING_ROUNDS * settings.len()) as u64,
        "{spinner} timing   [{bar:30}] {pos}/{len} ({elapsed})",
    );
    let triples: Vec<_> = scenes
        .iter()
        .zip(&settings)
        .map(|(s, st)| (s, st.mode, st.frame))
        .collect();
    let view_names: Vec<&str> = views.iter().map(String::as_str).collect();
    let times = interleaved_frame_times(
        &triples,
        &view_names,
        &atm,
        TIMING_ROUNDS,
        config.frames.div_ceil(TIMING_ROUNDS),
        &|| timing.inc(1),
    );
    timing.finish_and_clear();
    let mut rows = Vec::new();
    for (k, setting) in settings.iter().enumerate() {
        for (v, view) in views.iter().enumerate() {
            let (moving, turning) = times[k][v];
            rows.push(Row {
                setting: setting.name.clone(),
                view: view.clone(),
                width: config.width,
                height: config.height,
                frame_ms_realtime: moving,
                frame_ms_turn_realtime: turning,
                tables_ms: setting_runs[k].tables_ms,
                errors: errors[k * views.len() + v],
            });
        }
    }

    let threads = rayon::current_num_threads();
    let command = std::env::args()
        .enumerate()
        .map(|(i, a)| if i == 0 { "skyscatter".to_string() } else { a })
        .collect::<Vec<_>>()
        .join(" ");
    let report = Report {
        command,
        config,
        threads,
        settings: setting_runs,
        references: reference_runs,
        rows,
        seams_markdown,
        seconds: started.elapsed().as_secs_f64(),
    };
    let write_file = |name: &str, text: &str| {
        let path = args.out.join(name);
        std::fs::write(&path, text)
            .map_err(|e| Failure::other(format!("cannot write {}: {e}", path.display())))
    };
    write_file("report.csv", &write::csv(&report.rows))?;
    write_file("reference.csv", &write::reference_csv(&report.references))?;
    write_file("report.md", &write::markdown(&report))?;
    plot::write_png(
        &write::summaries(&report.rows),
        &format!(
            "error of {}×{} frames vs the path tracer, against frame time (1280×720, moving, {} threads)",
            report.config.width, report.config.height, threads
        ),
        &args.out.join("error_vs_time.png"),
    )
    .map_err(Failure::other)?;
    print!("{}", write::summary_markdown(&report.rows));
    print!("{}", write::bars_markdown(&report.rows, &report.references));
    println!(
        "\nwrote {}/report.md, report.csv, reference.csv, error_vs_time.png in {:.0} s",
        args.out.display(),
        report.seconds
    );
    Ok(())
}

//! Getting tables for a command: from `--tables FILE`, or the cache (computing them with a
//! progress bar the first time), in the spectral mode `--bands` / `--luminance` select.

use super::{Failure, TableArgs};
use indicatif::{ProgressBar, ProgressStyle};
use skyscatter::atmosphere::{scene::atmosphere_from_arg, Atmosphere, BandAtmosphere};
use skyscatter::mapping::TableSizes;
use skyscatter::precompute::{self, PrecomputeOptions, PrecomputeReport, ProgressEvent};
use skyscatter::render::shade::Scene;
use skyscatter::spectral::{
    luminance, luminance_atmosphere, rgb_colour, tables::precompute_spectral,
    tables::triplet_atmospheres, SpectralMode, SpectralTables,
};
use skyscatter::tables::{cache, file, TableSet};
use std::path::{Path, PathBuf};

/// Largest `--size-scale` accepted (4× every axis is already 256× the default memory).
const MAX_SIZE_SCALE: f64 = 4.0;

pub fn atmosphere(args: &TableArgs) -> Result<Atmosphere, Failure> {
    atmosphere_named(&args.atmosphere)
}

/// The validated atmosphere of `--atmosphere NAME|FILE.toml`.
pub fn atmosphere_named(arg: &str) -> Result<Atmosphere, Failure> {
    let a = atmosphere_from_arg(arg).map_err(Failure::input)?;
    a.validate().map_err(Failure::input)?;
    Ok(a)
}

pub fn options(args: &TableArgs) -> Result<PrecomputeOptions, Failure> {
    if !(args.size_scale > 0.0 && args.size_scale <= MAX_SIZE_SCALE) {
        return Err(Failure::input(format!(
            "--size-scale must lie in (0, {MAX_SIZE_SCALE}], got {}",
            args.size_scale
        )));
    }
    let sizes = TableSizes::default().scaled(args.size_scale);
    sizes.validate().map_err(Failure::input)?;
    Ok(PrecomputeOptions {
        sizes,
        orders: args.orders,
        precision: args.precision,
        density: args.density_rule,
    })
}

/// The spectral mode of `--bands` and `--luminance`.
pub fn mode(args: &TableArgs) -> Result<SpectralMode, Failure> {
    SpectralMode::from_flags(args.bands, args.luminance).map_err(Failure::input)
}

/// How lookups of the tables of `mode` interpolate between mu_s texels: linearly for the
/// folded `--luminance` tables (the fold commutes only with linear interpolation), else the
/// power-mean blend ([`skyscatter::tables::mu_s_blend`]).
pub fn mu_s_blend(mode: SpectralMode) -> skyscatter::tables::MuSBlend {
    match mode {
        SpectralMode::Luminance(_) => skyscatter::tables::MuSBlend::Linear,
        _ => skyscatter::tables::MuSBlend::PowerMean,
    }
}

/// The scene the viewer, `render`, `bench` and `report` show `tables` with: mu_s blended as
/// [`mu_s_blend`] says, and in the RGB mode through the colour matrices fitted to the
/// atmosphere per sun elevation ([`skyscatter::spectral::rgb_colour::fit_rgb_colours`]:
/// three samples → the spectral colour; folded tables hold linear sRGB already).
pub fn display_scene<'a>(
    args: &TableArgs,
    tables: &'a TableSet,
    atm: &'a BandAtmosphere,
) -> Result<Scene<'a>, Failure> {
    let colours = display_colours(args)?;
    Ok(scene_with_colours(tables, atm, mode(args)?, colours))
}

/// The colour matrices of [`display_scene`]: fitted in the RGB mode, none otherwise.
pub fn display_colours(args: &TableArgs) -> Result<Option<rgb_colour::ColourMatrices>, Failure> {
    Ok(match mode(args)? {
        SpectralMode::Rgb => Some(rgb_colour::fit_rgb_colours(&atmosphere(args)?)),
        _ => None,
    })
}

/// The scene of [`display_scene`] from its colour matrices ([`display_colours`]).
pub fn scene_with_colours<'a>(
    tables: &'a TableSet,
    atm: &'a BandAtmosphere,
    mode: SpectralMode,
    colours: Option<rgb_colour::ColourMatrices>,
) -> Scene<'a> {
    let scene = Scene::with_mu_s_blend(tables, atm, mu_s_blend(mode));
    match colours {
        Some(colours) => scene.with_colour_matrices(colours),
        None => scene,
    }
}

/// The atmosphere a three-channel table set is shaded with: the RGB mode's, or for
/// `--luminance` the one of [`luminance_atmosphere`] (the sun in linear sRGB). Plain
/// `--bands N > 3` has no three-channel tables: an input error naming the alternatives.
pub fn shading_atmosphere(args: &TableArgs) -> Result<BandAtmosphere, Failure> {
    let atm = atmosphere(args)?;
    match mode(args)? {
        SpectralMode::Rgb => Ok(atm.rgb()),
        SpectralMode::Luminance(n) => Ok(luminance_atmosphere(
            &atm,
            &SpectralMode::Luminance(n).bands(),
        )),
        SpectralMode::Bands(n) => Err(bands_need_luminance(n)),
    }
}

/// The error of a three-channel command given `--bands n` (n > 3) without `--luminance`.
fn bands_need_luminance(n: usize) -> Failure {
    Failure::input(format!(
        "--bands {n} without --luminance has {} table sets, which only `render` and \
         `precompute` can use; add --luminance to fold them into one",
        n.div_ceil(3)
    ))
}

fn progress_bar() -> ProgressBar {
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{spinner} precomputing tables [{bar:30}] {msg} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

fn progress_handler(bar: &ProgressBar) -> impl Fn(ProgressEvent) + Sync + '_ {
    move |e: ProgressEvent| {
        bar.set_position((e.fraction_done * 1000.0) as u64);
        bar.set_message(if e.order > 1 {
            format!("{} (order {})", e.stage, e.order)
        } else {
            e.stage.to_string()
        });
    }
}

/// Runs the precomputation with a progress bar on stderr.
pub fn compute_with_progress(
    atm: &BandAtmosphere,
    options: &PrecomputeOptions,
) -> Result<(TableSet, PrecomputeReport), Failure> {
    let bar = progress_bar();
    let on_progress = progress_handler(&bar);
    let result = precompute::precompute(atm, options, &on_progress);
    bar.finish_and_clear();
    result.map_err(Failure::other)
}

/// Tables for a command, shaded with `atm` (from [`shading_atmosphere`]): `--tables FILE` if
/// given (checked against the parameters), else the cache. With `--luminance` the folded
/// tables, keyed by their own parameter hash.
pub fn load(args: &TableArgs, atm: &BandAtmosphere) -> Result<TableSet, Failure> {
    match mode(args)? {
        SpectralMode::Rgb => load_band(args, atm),
        SpectralMode::Luminance(n) => load_luminance(args, n),
        SpectralMode::Bands(n) => Err(bands_need_luminance(n)),
    }
}

/// The folded tables of `--luminance` with `bands` bands, from `--tables FILE` or the cache.
fn load_luminance(args: &TableArgs, bands: usize) -> Result<TableSet, Failure> {
    let spectral = atmosphere(args)?;
    let options = options(args)?;
    let hash = luminance::luminance_parameter_hash(
        &spectral,
        &SpectralMode::Luminance(bands).bands(),
        &options,
    );
    if let Some(path) = &args.tables {
        return file::load_expecting(path, hash).map_err(Failure::input);
    }
    let (tables, outcome) = cache::load_or_compute(hash, || {
        let bar = progress_bar();
        let result =
            luminance::precompute_luminance(&spectral, bands, &options, &progress_handler(&bar));
        bar.finish_and_clear();
        result.map(|(t, _, _)| t.tables).map_err(Failure::other)
    })?;
    if let cache::CacheOutcome::NotSaved(reason) = &outcome {
        eprintln!("skyscatter: note: tables not cached ({reason})");
    }
    Ok(tables)
}

/// The table sets of every triplet of `--bands N` (each cached under its own parameter hash)
/// and the atmosphere of each.
pub fn load_spectral(args: &TableArgs) -> Result<(SpectralTables, Vec<BandAtmosphere>), Failure> {
    if args.tables.is_some() {
        return Err(Failure::input(
            "--tables FILE holds one table set; --bands N > 3 needs one per triplet (use the cache)",
        ));
    }
    let bands = mode(args)?.bands();
    let atmospheres = triplet_atmospheres(&atmosphere(args)?, &bands);
    let sets = atmospheres
        .iter()
        .map(|atm| load_band(args, atm))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((
        SpectralTables {
            wavelengths_nm: bands.wavelengths_nm,
            band_widths_nm: bands.band_widths_nm,
            sets,
        },
        atmospheres,
    ))
}

/// The parameter hash of the tables of `args` shaded with `atm` (from [`shading_atmosphere`]):
/// what the cache keys them by.
pub fn parameter_hash(args: &TableArgs, atm: &BandAtmosphere) -> Result<u64, Failure> {
    let options = options(args)?;
    match mode(args)? {
        SpectralMode::Rgb => Ok(precompute::parameter_hash(atm, &options)),
        SpectralMode::Luminance(n) => Ok(luminance::luminance_parameter_hash(
            &atmosphere(args)?,
            &SpectralMode::Luminance(n).bands(),
            &options,
        )),
        SpectralMode::Bands(n) => Err(bands_need_luminance(n)),
    }
}

/// Wall time (ms) of precomputing the tables of `args` shaded with `atm` from nothing (no
/// `--tables`, no cache; the tables are dropped).
pub fn precompute_ms(args: &TableArgs, atm: &BandAtmosphere) -> Result<f64, Failure> {
    let options = options(args)?;
    let start = std::time::Instant::now();
    match mode(args)? {
        SpectralMode::Rgb => {
            precompute::precompute(atm, &options, &|_| {}).map_err(Failure::other)?;
        }
        SpectralMode::Luminance(n) => {
            luminance::precompute_luminance(&atmosphere(args)?, n, &options, &|_| {})
                .map_err(Failure::other)?;
        }
        SpectralMode::Bands(n) => return Err(bands_need_luminance(n)),
    }
    Ok(start.elapsed().as_secs_f64() * 1e3)
}

/// The three-band tables of `atm` from `--tables FILE` or the cache.
fn load_band(args: &TableArgs, atm: &BandAtmosphere) -> Result<TableSet, Failure> {
    let options = options(args)?;
    let hash = precompute::parameter_hash(atm, &options);
    if let Some(path) = &args.tables {
        return file::load_expecting(path, hash).map_err(Failure::input);
    }
    let (tables, outcome) = cache::load_or_compute(hash, || {
        compute_with_progress(atm, &options).map(|(t, _)| t)
    })?;
    if let cache::CacheOutcome::NotSaved(reason) = &outcome {
        eprintln!("skyscatter: note: tables not cached ({reason})");
    }
    Ok(tables)
}

pub fn precompute_command(args: &TableArgs, out: &Path) -> Result<(), Failure> {
    if args.tables.is_some() {
        return Err(Failure::input(
            "precompute writes tables; --tables makes no sense here",
        ));
    }
    // Before any precomputation, for every mode (the triplet files of --bands go next to OUT).
    super::out_path::check_writable(out)?;
    match mode(args)? {
        SpectralMode::Rgb => {}
        SpectralMode::Luminance(n) => return precompute_luminance_command(args, n, out),
        SpectralMode::Bands(_) => return precompute_bands_command(args, out),
    }
    let atm = atmosphere(args)?.rgb();
    let options = options(args)?;
    let (tables, report) = compute_with_progress(&atm, &options)?;
    file::save(&tables, out).map_err(Failure::other)?;
    println!("stage,seconds");
    for (stage, seconds) in report.seconds_by_stage() {
        println!("{stage},{seconds:.3}");
    }
    println!("total,{:.3}", report.total_seconds());
    println!(
        "# orders {}; order contributions {:?}; {} MiB ({} 4D tables); written to {}",
        report.orders,
        report
            .order_contributions
            .iter()
            .map(|c| format!("{c:.2e}"))
            .collect::<Vec<_>>(),
        tables.bytes() as f64 / (1 << 20) as f64,
        tables.precision(),
        out.display()
    );
    Ok(())
}

/// Prints per-stage seconds summed over the triplets' reports, then `fold` and `total`.
fn print_stage_times(reports: &[PrecomputeReport], fold_seconds: Option<f64>) {
    let mut totals: Vec<(&'static str, f64)> = Vec::new();
    for report in reports {
        for (stage, seconds) in report.seconds_by_stage() {
            match totals.iter_mut().find(|(n, _)| *n == stage) {
                Some((_, t)) => *t += seconds,
                None => totals.push((stage, seconds)),
            }
        }
    }
    println!("stage,seconds");
    for (stage, seconds) in &totals {
        println!("{stage},{seconds:.3}");
    }
    if let Some(fold) = fold_seconds {
        println!("fold,{fold:.3}");
    }
    let total: f64 = totals.iter().map(|(_, s)| s).sum::<f64>() + fold_seconds.unwrap_or(0.0);
    println!("total,{total:.3}");
}

fn precompute_luminance_command(args: &TableArgs, bands: usize, out: &Path) -> Result<(), Failure> {
    let spectral = atmosphere(args)?;
    let options = options(args)?;
    let bar = progress_bar();
    let result =
        luminance::precompute_luminance(&spectral, bands, &options, &progress_handler(&bar));
    bar.finish_and_clear();
    let (folded, reports, fold_seconds) = result.map_err(Failure::other)?;
    file::save(&folded.tables, out).map_err(Failure::other)?;
    print_stage_times(&reports, Some(fold_seconds));
    println!(
        "# precomputed luminance: {bands} bands in {} triplets folded to linear sRGB; {} MiB; written to {}",
        reports.len(),
        folded.tables.bytes() as f64 / (1 << 20) as f64,
        out.display()
    );
    Ok(())
}

/// `OUT` with `.t{k}` before its extension: the file of triplet k.
fn triplet_path(out: &Path, k: usize) -> PathBuf {
    super::out_path::with_stem_suffix(out, &format!(".t{k}"))
}

fn precompute_bands_command(args: &TableArgs, out: &Path) -> Result<(), Failure> {
    let spectral = atmosphere(args)?;
    let options = options(args)?;
    let mode = mode(args)?;
    let bar = progress_bar();
    let result = precompute_spectral(&spectral, mode, &options, &progress_handler(&bar));
    bar.finish_and_clear();
    let (tables, reports) = result.map_err(Failure::other)?;
    let mut paths = Vec::new();
    for (k, set) in tables.sets.iter().enumerate() {
        let path = triplet_path(out, k);
        file::save(set, &path).map_err(Failure::other)?;
        paths.push(path.display().to_string());
    }
    print_stage_times(&reports, None);
    println!(
        "# {} bands in {} triplets; written to {}",
        tables.band_count(),
        tables.sets.len(),
        paths.join(", ")
    );
    Ok(())
}

//! Getting tables for a command: from `--tables FILE`, or the cache (computing them with a
//! progress bar the first time).

use super::{Failure, TableArgs};
use indicatif::{ProgressBar, ProgressStyle};
use skyscatter::atmosphere::{scene::atmosphere_from_arg, Atmosphere, BandAtmosphere};
use skyscatter::mapping::TableSizes;
use skyscatter::precompute::{self, PrecomputeOptions, PrecomputeReport, ProgressEvent};
use skyscatter::tables::{cache, file, TableSet};
use std::path::Path;

/// Largest `--size-scale` accepted (4× every axis is already 256× the default memory).
const MAX_SIZE_SCALE: f64 = 4.0;

pub fn atmosphere(args: &TableArgs) -> Result<Atmosphere, Failure> {
    let a = atmosphere_from_arg(&args.atmosphere).map_err(Failure::input)?;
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
    })
}

/// Runs the precomputation with a progress bar on stderr.
pub fn compute_with_progress(
    atm: &BandAtmosphere,
    options: &PrecomputeOptions,
) -> Result<(TableSet, PrecomputeReport), Failure> {
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{spinner} precomputing tables [{bar:30}] {msg} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let on_progress = |e: ProgressEvent| {
        bar.set_position((e.fraction_done * 1000.0) as u64);
        bar.set_message(if e.order > 1 {
            format!("{} (order {})", e.stage, e.order)
        } else {
            e.stage.to_string()
        });
    };
    let result = precompute::precompute(atm, options, &on_progress);
    bar.finish_and_clear();
    result.map_err(Failure::other)
}

/// Tables for a command: `--tables FILE` if given (checked against the parameters), else the
/// cache.
pub fn load(args: &TableArgs, atm: &BandAtmosphere) -> Result<TableSet, Failure> {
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
    let atm = atmosphere(args)?.rgb();
    let options = options(args)?;
    super::out_path::check_writable(out)?;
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

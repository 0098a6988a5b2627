//! The report's files: `report.csv` (one row per setting and view), `reference.csv` (one row per
//! view's reference image), `report.md` (what was run, the reference's convergence, a summary per
//! setting, the issue's bars, one table per view) and the data of `error_vs_time.png`
//! ([`summaries`], [`pareto_front`]).

use super::{ReportConfig, Row, Setting, DEFAULT_SETTING};
use std::fmt::Write as _;

/// A setting as run: its tables' size and scattering orders, and how long getting them took.
#[derive(Clone, Debug, PartialEq)]
pub struct SettingRun {
    pub setting: Setting,
    /// Bytes of the table set (all four tables).
    pub table_bytes: usize,
    /// Orders the tables hold (the adaptive setting's stopping order).
    pub orders_done: u32,
    /// Wall time to get the tables (s): a precomputation on a cache miss, else a cache read.
    pub tables_seconds: f64,
    /// Wall time to build the setting's tables from nothing (ms): the Bruneton
    /// precomputation, or Hillaire's two tables.
    pub tables_ms: f64,
}

/// The reference image of a view, summarised.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceRun {
    pub view: String,
    pub seconds: f64,
    /// Paths per compared pixel: median and largest.
    pub median_samples: usize,
    pub max_samples: usize,
    /// Relative standard error of Y over the sky pixels: median and 95th percentile.
    pub median_rel_stderr: f64,
    pub p95_rel_stderr: f64,
    /// The mean relative luminance error the reference's noise alone adds on sky pixels,
    /// `√(2/π) · mean(stderr(Y)/Y)` (the mean of |N(0, σ)| is `σ√(2/π)`).
    pub noise_mean_rel_err: f64,
    /// PSNR of the reference's own noise ([`super::reference_image::ReferenceImage::noise_floor_psnr_db`]).
    pub noise_floor_psnr_db: f64,
    pub truncated_throughput: f64,
    /// Pixels of the frame sampled: edge pixels (and the edge stratum's size) and interior
    /// pixels (and the interior's size); see [`super::sample`].
    pub edge_samples: usize,
    pub edge_pixels: usize,
    pub interior_samples: usize,
    pub interior_pixels: usize,
}

/// Everything a report holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The command line that produced it.
    pub command: String,
    pub config: ReportConfig,
    pub threads: usize,
    pub settings: Vec<SettingRun>,
    pub references: Vec<ReferenceRun>,
    pub rows: Vec<Row>,
    /// Markdown of the twilight and seam checks ([`super::seams`]).
    pub seams_markdown: String,
    /// Wall time of the whole run, s.
    pub seconds: f64,
}

/// One setting over all views: mean frame time, worst PSNR, mean of the views' mean
/// relative errors, worst mean CIEDE2000.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub setting: String,
    /// Mean over the views of the median frame time at [`super::REALTIME_SIZE`] with the
    /// camera moving, ms (the plot's x and the time of the bars).
    pub frame_ms_realtime: f64,
    /// The same with the camera only turning.
    pub frame_ms_turn_realtime: f64,
    pub min_psnr_db: f64,
    pub min_psnr_view: String,
    pub mean_rel_err: f64,
    /// Mean over the views of the RMS relative error with the reference's noise removed (the
    /// plot's y and the Pareto front's error: twilight's noisy reference does not swamp it).
    pub mean_rms_denoised: f64,
    pub max_mean_de2000: f64,
}

/// The CSV header of `reference.csv`.
pub const REFERENCE_CSV_HEADER: &str = "view,seconds,paths_median,rel_stderr_median,noise_floor_db";

/// `reference.csv`: [`REFERENCE_CSV_HEADER`] and one line per view's reference image (its
/// wall time in s, the median paths per sampled pixel, the median relative standard error
/// of luminance over the sky pixels as a fraction, and its noise-floor PSNR in dB).
pub fn reference_csv(references: &[ReferenceRun]) -> String {
    let mut out = String::from(REFERENCE_CSV_HEADER);
    out.push('\n');
    for r in references {
        let _ = writeln!(
            out,
            "{},{:.1},{},{:.5},{:.2}",
            r.view, r.seconds, r.median_samples, r.median_rel_stderr, r.noise_floor_psnr_db
        );
    }
    out
}

/// The CSV header of `report.csv`.
pub const CSV_HEADER: &str = "setting,view,width,height,frame_ms_1280x720,frame_ms_turn_1280x720,\
                              psnr_db,mean_rel_err,p95_rel_err,max_rel_err,mean_de2000,tables_ms";

/// `report.csv`: [`CSV_HEADER`] and one line per row (errors as fractions; frame times with
/// the camera moving every frame and only turning).
pub fn csv(rows: &[Row]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in rows {
        let e = &r.errors;
        let _ = writeln!(
            out,
            "{},{},{},{},{:.4},{:.4},{:.2},{:.5},{:.5},{:.5},{:.4},{:.1}",
            r.setting,
            r.view,
            r.width,
            r.height,
            r.frame_ms_realtime,
            r.frame_ms_turn_realtime,
            e.psnr_db,
            e.mean_rel_err,
            e.p95_rel_err,
            e.max_rel_err,
            e.mean_de2000,
            r.tables_ms
        );
    }
    out
}

/// Per-setting summaries in the order the settings first appear in `rows`.
pub fn summaries(rows: &[Row]) -> Vec<Summary> {
    let mut names: Vec<&str> = Vec::new();
    for r in rows {
        if !names.contains(&r.setting.as_str()) {
            names.push(&r.setting);
        }
    }
    names
        .into_iter()
        .map(|name| {
            let mine: Vec<&Row> = rows.iter().filter(|r| r.setting == name).collect();
            let n = mine.len() as f64;
            let worst = mine
                .iter()
                .min_by(|a, b| a.errors.psnr_db.total_cmp(&b.errors.psnr_db))
                .expect("a setting has rows");
            Summary {
                setting: name.to_string(),
                frame_ms_realtime: mine.iter().map(|r| r.frame_ms_realtime).sum::<f64>() / n,
                frame_ms_turn_realtime: mine.iter().map(|r| r.frame_ms_turn_realtime).sum::<f64>()
                    / n,
                min_psnr_db: worst.errors.psnr_db,
                min_psnr_view: worst.view.clone(),
                mean_rel_err: mine.iter().map(|r| r.errors.mean_rel_err).sum::<f64>() / n,
                mean_rms_denoised: mine
                    .iter()
                    .map(|r| r.errors.rms_rel_err_denoised)
                    .sum::<f64>()
                    / n,
                max_mean_de2000: mine
                    .iter()
                    .map(|r| r.errors.mean_de2000)
                    .fold(0.0, f64::max),
            }
        })
        .collect()
}

/// Indices of the summaries on the Pareto front of (frame time at the viewer's size, mean
/// denoised RMS relative error): no other setting is at least as fast and at least as accurate, and better
/// in one. Sorted by frame time.
pub fn pareto_front(summaries: &[Summary]) -> Vec<usize> {
    let mut front: Vec<usize> = (0..summaries.len())
        .filter(|&i| {
            let a = &summaries[i];
            !summaries.iter().any(|b| {
                b.frame_ms_realtime <= a.frame_ms_realtime
                    && b.mean_rms_denoised <= a.mean_rms_denoised
                    && (b.frame_ms_realtime < a.frame_ms_realtime
                        || b.mean_rms_denoised < a.mean_rms_denoised)
            })
        })
        .collect();
    front.sort_by(|&i, &j| {
        summaries[i]
            .frame_ms_realtime
            .total_cmp(&summaries[j].frame_ms_realtime)
    });
    front
}

fn percent(x: f64) -> String {
    format!("{:.2}", 100.0 * x)
}

/// The row of `setting` on `view`.
fn row<'a>(rows: &'a [Row], setting: &str, view: &str) -> Option<&'a Row> {
    rows.iter().find(|r| r.setting == setting && r.view == view)
}

/// `report.md`.
pub fn markdown(report: &Report) -> String {
    let mut md = String::new();
    let c = &report.config;
    let _ = writeln!(md, "# skyscatter error-against-run-time report\n");
    let _ = writeln!(
        md,
        "Produced by `{}` in {:.0} s ({} threads). Every setting renders the views at {}×{} with \
         the viewer's real-time frame (`Renderer` by the setting's frame method; \
         `render_display_only`: packets, tiles, tone mapping; the errors from `render_display`'s \
         linear frame of the same shading). Frame time is the median of {} frames at 1280×720 \
         after {} warm-up frames, in {} rounds interleaved over the settings, with the camera \
         moving 3 m between frames (so that a per-position direction table is shaded in every \
         timed frame), and again with the camera only turning 0.1°. The errors are measured at \
         a stratified sample of each frame's pixels (a {}×{} grid over the interior and up to {} \
         pixels along the horizon, the planet's and the atmosphere's edges and around the sun, \
         each weighted by the pixels of its stratum: the weighted means estimate the frame's), \
         against a spectral path-traced reference of the same atmosphere at those pixels (no \
         tables; 360–830 nm, CIE 1931), both in absolute CIE XYZ: the RGB mode's radiance at \
         680/550/440 nm white-balanced to the sun as the viewer shows it (`L_c / E_c` of the \
         sun's irradiance E at each wavelength, times the sun's linear sRGB), precomputed \
         luminance from linear sRGB.\n",
        report.command,
        report.seconds,
        report.threads,
        c.width,
        c.height,
        c.frames,
        super::WARM_UP_FRAMES,
        super::TIMING_ROUNDS,
        c.grid.0,
        c.grid.1,
        c.edge_samples
    );
    let _ = writeln!(
        md,
        "- **PSNR**: `10 log10(Y_peak² / MSE)` of luminance Y over every pixel whose ray meets \
         the air or the planet, except the sun disc (the reference leaves it out); Y_peak is the \
         reference's brightest such pixel.\n- **relative error**: `|Y − Y_ref| / Y_ref` over the \
         sky pixels (not the ground): mean, 95th percentile, max. The reference's own noise is in \
         these: a perfect image would still show the \"noise alone\" mean error of the table \
         below, and the max is mostly noise.\n- **ΔE00**: \
         mean CIEDE2000 between the two images as displayed (the view's exposure, white-balanced \
         to the sun, tone curve 1 − e^(−x), D65 white).\n"
    );
    let _ = writeln!(md, "## Reference images\n");
    let _ = writeln!(
        md,
        "Converged per pixel to a relative standard error of luminance of {} % (rounds of {} \
         paths, at most {} per pixel){}{}; at most {} vertices per path, Russian roulette from \
         order 4.\n",
        percent(c.reference.target_rel_stderr),
        c.reference.batch_samples,
        c.reference.max_samples,
        if c.reference.peak_rel_stderr > 0.0 {
            format!(
                ", or up to {} while the standard error exceeds {} % of the view's peak \
                 luminance",
                c.reference.max_samples * crate::report::reference_image::BRIGHT_SAMPLES_FACTOR,
                percent(c.reference.peak_rel_stderr)
            )
        } else {
            String::new()
        },
        if c.reference.noise_floor_db > 0.0 {
            format!(
                ", and sampled for a noise floor of {:.0} dB: each pixel also gets its share of \
                 the paths that floor needs, in proportion to its noise, up to {} \
                 (`reference_image`'s module documentation)",
                c.reference.noise_floor_db,
                c.reference.max_samples * crate::report::reference_image::FLOOR_SAMPLES_FACTOR
            )
        } else {
            String::new()
        },
        c.reference.max_orders
    );
    let _ = writeln!(
        md,
        "| view | pixels sampled: edge (of) / interior (of) | seconds | paths/pixel median (max) | rel. stderr of Y, median / p95 (%) | noise-floor PSNR (dB) | mean rel. err of the noise alone (%) | truncated throughput |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for r in &report.references {
        let _ = writeln!(
            md,
            "| {} | {} ({}) / {} ({}) | {:.0} | {} ({}) | {} / {} | {:.1} | {} | {:.1e} |",
            r.view,
            r.edge_samples,
            r.edge_pixels,
            r.interior_samples,
            r.interior_pixels,
            r.seconds,
            r.median_samples,
            r.max_samples,
            percent(r.median_rel_stderr),
            percent(r.p95_rel_stderr),
            r.noise_floor_psnr_db,
            percent(r.noise_mean_rel_err),
            r.truncated_throughput
        );
    }
    let _ = writeln!(md, "\n## Settings\n");
    let _ = writeln!(
        md,
        "| setting | tables | orders held | MiB | seconds to get the tables (precompute, or cache read) | ms to build them from nothing |\n|---|---|---|---|---|---|"
    );
    for s in &report.settings {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} | {:.1} | {:.0} |",
            s.setting.name,
            s.setting.describe(),
            if s.setting.frame.is_hillaire() {
                "all (Ψ_ms)".to_string()
            } else {
                s.orders_done.to_string()
            },
            s.table_bytes as f64 / (1u64 << 20) as f64,
            s.tables_seconds,
            s.tables_ms,
        );
    }
    md.push_str(&summary_markdown(&report.rows));
    md.push_str(&bars_markdown(&report.rows, &report.references));
    let _ = writeln!(md, "\n## Per view\n");
    let mut views: Vec<&str> = Vec::new();
    for r in &report.rows {
        if !views.contains(&r.view.as_str()) {
            views.push(&r.view);
        }
    }
    for view in views {
        let _ = writeln!(md, "### {view}\n");
        let _ = writeln!(
            md,
            "| setting | frame ms at 1280×720, moving / turning | PSNR dB | mean / p95 / max rel. err (%) | RMS rel. err, reference noise removed (%) | mean ΔE00 |\n|---|---|---|---|---|---|"
        );
        for r in report.rows.iter().filter(|r| r.view == view) {
            let e = &r.errors;
            let _ = writeln!(
                md,
                "| {} | {:.2} / {:.2} | {:.2} | {} / {} / {} | {} | {:.3} |",
                r.setting,
                r.frame_ms_realtime,
                r.frame_ms_turn_realtime,
                e.psnr_db,
                percent(e.mean_rel_err),
                percent(e.p95_rel_err),
                percent(e.max_rel_err),
                percent(e.rms_rel_err_denoised),
                e.mean_de2000
            );
        }
        md.push('\n');
    }
    if !report.seams_markdown.is_empty() {
        md.push_str(&report.seams_markdown);
    }
    md
}

/// The summary table (also what the README shows): one line per setting.
pub fn summary_markdown(rows: &[Row]) -> String {
    let mut md = String::new();
    let sums = summaries(rows);
    let front = pareto_front(&sums);
    let default_ms = sums
        .iter()
        .find(|s| s.setting == DEFAULT_SETTING)
        .map(|s| s.frame_ms_realtime);
    let _ = writeln!(md, "\n## Summary\n");
    let _ = writeln!(
        md,
        "Frame time: mean over the views of each view's median at the viewer's 1280×720 \
         (interleaved over the settings), with the camera moving every frame, and only turning. \
         ★: on the Pareto front of the moving frame time and the mean over the views of the RMS \
         relative error with the reference's noise removed.\n"
    );
    let _ = writeln!(
        md,
        "| setting | frame ms at 1280×720 | × default | turning: frame ms | worst PSNR dB (view) | mean rel. err, ground-noon / ground-sunset / airliner (%) | same, RMS with the reference noise removed (%) | mean of views' mean rel. err (%) | mean of views' RMS rel. err, noise removed (%) | worst mean ΔE00 |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for (i, s) in sums.iter().enumerate() {
        let key = |view: &str| {
            row(rows, &s.setting, view)
                .map_or("–".to_string(), |r| percent(r.errors.mean_rel_err))
        };
        let denoised = |view: &str| {
            row(rows, &s.setting, view).map_or("–".to_string(), |r| {
                percent(r.errors.rms_rel_err_denoised)
            })
        };
        let _ =
            writeln!(
            md,
            "| {}{} | {:.2} | {} | {:.2} | {:.2} ({}) | {} / {} / {} | {} / {} / {} | {} | {} | {:.3} |",
            s.setting,
            if front.contains(&i) { " ★" } else { "" },
            s.frame_ms_realtime,
            default_ms.map_or("–".to_string(), |d| format!("{:.2}", s.frame_ms_realtime / d)),
            s.frame_ms_turn_realtime,
            s.min_psnr_db,
            s.min_psnr_view,
            key("ground-noon"),
            key("ground-sunset"),
            key("airliner"),
            denoised("ground-noon"),
            denoised("ground-sunset"),
            denoised("airliner"),
            percent(s.mean_rel_err),
            percent(s.mean_rms_denoised),
            s.max_mean_de2000
        );
    }
    md
}

/// The PSNR (dB) with the reference's noise removed: `−10 log₁₀(10^(−psnr/10) − 10^(−floor/10))`
/// from the measured PSNR and the reference's noise-floor PSNR (same peak, same pixels), or
/// infinity if the measured MSE is within the noise.
pub fn psnr_noise_removed_db(psnr_db: f64, noise_floor_db: f64) -> f64 {
    let excess = 10f64.powf(-psnr_db / 10.0) - 10f64.powf(-noise_floor_db / 10.0);
    if excess > 0.0 {
        -10.0 * excess.log10()
    } else {
        f64::INFINITY
    }
}

/// The issue's bars, checked on the rows; `references` adds each view's noise floor (a view
/// whose reference cannot resolve 40 dB is named).
pub fn bars_markdown(rows: &[Row], references: &[ReferenceRun]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "\n## Bars\n");
    let default: Vec<&Row> = rows
        .iter()
        .filter(|r| r.setting == DEFAULT_SETTING)
        .collect();
    if default.is_empty() {
        let _ = writeln!(md, "No `{DEFAULT_SETTING}` rows.");
        return md;
    }
    let verdict = |ok: bool| if ok { "**pass**" } else { "**FAIL**" };
    let worst = default
        .iter()
        .min_by(|a, b| a.errors.psnr_db.total_cmp(&b.errors.psnr_db))
        .expect("non-empty");
    let _ = writeln!(
        md,
        "- Default setting, luminance PSNR ≥ 40 dB on every view (goal 45): {} — lowest {:.2} dB \
         ({}); all: {}.",
        verdict(worst.errors.psnr_db >= 40.0),
        worst.errors.psnr_db,
        worst.view,
        default
            .iter()
            .map(|r| format!("{} {:.1}", r.view, r.errors.psnr_db))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let unresolved: Vec<String> = references
        .iter()
        .filter(|r| r.noise_floor_psnr_db < 40.0)
        .map(|r| {
            format!(
                "{} (noise floor {:.1} dB, median relative standard error {} %)",
                r.view,
                r.noise_floor_psnr_db,
                percent(r.median_rel_stderr)
            )
        })
        .collect();
    if !unresolved.is_empty() {
        let _ = writeln!(
            md,
            "  The reference cannot resolve 40 dB on {}: its own noise caps any PSNR there; \
             that view's figures bound the error from above.",
            unresolved.join(", ")
        );
    }
    if worst.errors.psnr_db < 40.0 {
        // E[MSE] = MSE_true + mean(s²): the measured MSE carries the reference's variance,
        // the denominator of its noise-floor PSNR (same pixels, same peak).
        let denoised: Vec<(String, f64)> = default
            .iter()
            .map(|r| {
                let floor = references
                    .iter()
                    .find(|f| f.view == r.view)
                    .map_or(f64::INFINITY, |f| f.noise_floor_psnr_db);
                (
                    r.view.clone(),
                    psnr_noise_removed_db(r.errors.psnr_db, floor),
                )
            })
            .collect();
        let ok = denoised.iter().all(|(_, db)| *db >= 40.0);
        let _ = writeln!(
            md,
            "  With the reference's noise removed: {} — `10 log₁₀(Y_peak² / (MSE − mean s²))`, \
             the measured MSE less the reference's mean variance (its expectation is the true \
             MSE plus that variance, the denominator of the noise-floor PSNR), is {}.",
            verdict(ok),
            denoised
                .iter()
                .map(|(view, db)| format!("{view} {db:.1} dB"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let key: Vec<&&Row> = default
        .iter()
        .filter(|r| ["ground-noon", "ground-sunset", "airliner"].contains(&r.view.as_str()))
        .collect();
    let ok = key.iter().all(|r| r.errors.mean_rel_err <= 0.02);
    let _ = writeln!(
        md,
        "- Default setting, mean relative luminance error ≤ 2 % on the sky of ground-noon, \
         ground-sunset, airliner: {} — {}.",
        verdict(ok && key.len() == 3),
        key.iter()
            .map(|r| format!("{} {} %", r.view, percent(r.errors.mean_rel_err)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if !ok && key.len() == 3 {
        // The measured mean |e| carries the reference's noise (E|e| ≈ 0.8 s for e_true ≪ s);
        // the noise-removed RMS estimates sqrt(mean(e_true²)) ≥ mean|e_true|.
        let bound_ok = key.iter().all(|r| r.errors.rms_rel_err_denoised <= 0.02);
        let _ = writeln!(
            md,
            "  With the reference's noise removed: {} — the RMS relative error \
             `sqrt(mean(e² − s²))`, which bounds the noise-free mean error from above \
             (mean |e| ≤ RMS e), is {}.",
            if bound_ok { "**pass**" } else { "**FAIL**" },
            key.iter()
                .map(|r| format!("{} {} %", r.view, percent(r.errors.rms_rel_err_denoised)))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let twilight_grade = default
        .iter()
        .all(|r| r.errors.psnr_db >= 45.0 && r.errors.mean_rel_err <= 0.03);
    let _ = writeln!(
        md,
        "- Default setting, ≥ 45 dB and ≤ 3 % mean relative luminance error on every view \
         (issue 15): {} — {}.",
        verdict(twilight_grade),
        default
            .iter()
            .map(|r| format!(
                "{} {:.1} dB / {} %",
                r.view,
                r.errors.psnr_db,
                percent(r.errors.mean_rel_err)
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if !references.is_empty() {
        let floors_ok = references.iter().all(|r| r.noise_floor_psnr_db >= 50.0);
        let _ = writeln!(
            md,
            "- Reference noise floor ≥ 50 dB on every view (issue 15): {} — {}; {:.0} s of \
             references in all.",
            verdict(floors_ok),
            references
                .iter()
                .map(|r| format!("{} {:.1} dB", r.view, r.noise_floor_psnr_db))
                .collect::<Vec<_>>()
                .join(", "),
            references.iter().map(|r| r.seconds).sum::<f64>()
        );
    }
    let sums = summaries(rows);
    let default_ms = sums
        .iter()
        .find(|s| s.setting == DEFAULT_SETTING)
        .map_or(f64::NAN, |s| s.frame_ms_realtime);
    for (db, ratio, goal, goal_text, ratio_text) in
        [(40.0, 0.5, 0.2, "⅕", "½"), (35.0, 0.2, 0.1, "1/10", "⅕")]
    {
        let _ = writeln!(
            md,
            "{}",
            speed_bar(
                &sums,
                default_ms,
                db,
                (ratio, ratio_text),
                (goal, goal_text)
            )
        );
    }
    md.push_str(&default_bar(rows, &sums, default_ms));
    md
}

/// The bar "a setting with ≥ `db` dB on every view at ≤ `ratio` × the default's frame time
/// (goal ≤ `goal` ×)": which settings pass, the fastest first.
fn speed_bar(
    sums: &[Summary],
    default_ms: f64,
    db: f64,
    (ratio, ratio_text): (f64, &str),
    (goal, goal_text): (f64, &str),
) -> String {
    let mut fast: Vec<&Summary> = sums
        .iter()
        .filter(|s| s.min_psnr_db >= db && s.frame_ms_realtime <= ratio * default_ms)
        .collect();
    fast.sort_by(|a, b| a.frame_ms_realtime.total_cmp(&b.frame_ms_realtime));
    let head = format!(
        "- A setting with ≥ {db:.0} dB on every view at ≤ {ratio_text} the default's 1280×720 \
         frame time with the camera moving (goal ≤ {goal_text}):"
    );
    if fast.is_empty() {
        let (lo, hi) = sums.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), s| {
            let r = s.frame_ms_realtime / default_ms;
            (lo.min(r), hi.max(r))
        });
        return format!(
            "{head} **none**. The settings' frame times are {lo:.2}–{hi:.2} × the default's."
        );
    }
    let goal_met = fast
        .iter()
        .any(|s| s.frame_ms_realtime <= goal * default_ms);
    format!(
        "{head} **pass**{} — {}.",
        if goal_met {
            ", goal met"
        } else {
            ", goal not met"
        },
        fast.iter()
            .map(|s| format!(
                "{} ({:.3} × default, worst {:.1} dB, {})",
                s.setting,
                s.frame_ms_realtime / default_ms,
                s.min_psnr_db,
                s.min_psnr_view
            ))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// The bar "a setting faster than the default and at least as accurate (PSNR) on every view":
/// such a setting would become the default.
fn default_bar(rows: &[Row], sums: &[Summary], default_ms: f64) -> String {
    let psnr = |setting: &str, view: &str| row(rows, setting, view).map(|r| r.errors.psnr_db);
    let views: Vec<&str> = rows
        .iter()
        .filter(|r| r.setting == DEFAULT_SETTING)
        .map(|r| r.view.as_str())
        .collect();
    let better: Vec<&Summary> = sums
        .iter()
        .filter(|s| s.setting != DEFAULT_SETTING && s.frame_ms_realtime < default_ms)
        .filter(|s| {
            views.iter().all(|v| {
                matches!((psnr(&s.setting, v), psnr(DEFAULT_SETTING, v)), (Some(a), Some(b)) if a >= b)
            })
        })
        .collect();
    if better.is_empty() {
        "- A setting faster than the default and at least as accurate (PSNR) on every view: \
         **none** — the default stays the viewer's.\n"
            .to_string()
    } else {
        format!(
            "- A setting faster than the default and at least as accurate (PSNR) on every view: \
             {}.\n",
            better
                .iter()
                .map(|s| format!(
                    "{} ({:.3} × default)",
                    s.setting,
                    s.frame_ms_realtime / default_ms
                ))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::super::metrics::ImageErrors;
    use super::*;

    fn row(setting: &str, view: &str, frame_ms: f64, psnr: f64, rel: f64) -> Row {
        Row {
            setting: setting.into(),
            view: view.into(),
            width: 4,
            height: 2,
            frame_ms_realtime: frame_ms * 10.0,
            frame_ms_turn_realtime: frame_ms * 5.0,
            tables_ms: 12.5,
            errors: ImageErrors {
                psnr_db: psnr,
                mean_rel_err: rel,
                p95_rel_err: rel,
                max_rel_err: rel,
                mean_de2000: 0.5,
                rms_rel_err_denoised: rel,
                compared_pixels: 8,
                sky_pixels: 4,
            },
        }
    }

    #[test]
    fn pareto_front_keeps_the_undominated() {
        let rows = vec![
            row("default", "a", 2.0, 45.0, 0.01),
            row("slow-exact", "a", 3.0, 50.0, 0.001),
            row("slow-bad", "a", 3.0, 30.0, 0.05),
            row("fast-bad", "a", 1.0, 30.0, 0.05),
        ];
        let sums = summaries(&rows);
        let front: Vec<&str> = pareto_front(&sums)
            .iter()
            .map(|&i| sums[i].setting.as_str())
            .collect();
        assert_eq!(front, ["fast-bad", "default", "slow-exact"]);
    }

    #[test]
    fn reference_csv_has_a_line_per_view() {
        let run = |view: &str, floor: f64| ReferenceRun {
            view: view.to_string(),
            seconds: 65.04,
            median_samples: 320,
            max_samples: 2112,
            median_rel_stderr: 0.0146,
            p95_rel_stderr: 0.015,
            noise_mean_rel_err: 0.0116,
            noise_floor_psnr_db: floor,
            truncated_throughput: 0.0,
            edge_samples: 1024,
            edge_pixels: 2560,
            interior_samples: 5184,
            interior_pixels: 919040,
        };
        let text = reference_csv(&[run("ground-noon", 45.64), run("space", 46.4)]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], REFERENCE_CSV_HEADER);
        assert_eq!(lines[1], "ground-noon,65.0,320,0.01460,45.64");
        assert_eq!(lines[2], "space,65.0,320,0.01460,46.40");
        assert_eq!(lines.len(), 3);
    }

    #[test]
    fn csv_has_the_issue_columns_and_a_line_per_row() {
        let rows = vec![
            row("default", "a", 2.0, 45.0, 0.01),
            row("f32", "a", 2.1, 46.0, 0.009),
        ];
        let text = csv(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines.len(), 3);
        assert!(lines[1].starts_with("default,a,4,2,20.0000,10.0000,45.00,0.01000,"));
        assert!(lines[1].ends_with(",12.5"), "{}", lines[1]);
        let bars = bars_markdown(&rows, &[]);
        assert!(bars.contains("lowest 45.00 dB"), "{bars}");
        assert!(bars.contains("**none**"), "{bars}");
    }

    /// A mean error that fails only through the reference's noise gets the noise-removed
    /// bound as a second verdict; one whose bound fails too says so.
    #[test]
    fn mean_error_bar_names_the_noise_removed_bound() {
        let rows = |rms: f64| -> Vec<Row> {
            ["ground-noon", "ground-sunset", "airliner"]
                .iter()
                .map(|v| {
                    let mut r = row("default", v, 2.0, 45.0, 0.03);
                    r.errors.rms_rel_err_denoised = rms;
                    r
                })
                .collect()
        };
        let bars = bars_markdown(&rows(0.008), &[]);
        assert!(bars.contains("≤ 2 % on the sky"), "{bars}");
        assert!(bars.contains("**FAIL** — ground-noon 3"), "{bars}");
        assert!(bars.contains("noise removed: **pass**"), "{bars}");
        let bars = bars_markdown(&rows(0.025), &[]);
        assert!(bars.contains("noise removed: **FAIL**"), "{bars}");
        let mut passing = rows(0.008);
        for r in &mut passing {
            r.errors.mean_rel_err = 0.01;
        }
        assert!(!bars_markdown(&passing, &[]).contains("noise removed"));
    }

    /// A PSNR below 40 dB gets the noise-removed PSNR of every view as a second verdict:
    /// 38.54 dB measured over a 43.6 dB noise floor is 40.2 dB without the noise.
    #[test]
    fn psnr_bar_names_the_noise_removed_psnr() {
        let db = psnr_noise_removed_db(38.54, 43.6);
        assert!((db - 40.17).abs() < 0.01, "{db}");
        assert_eq!(psnr_noise_removed_db(44.0, 43.6), f64::INFINITY);
        let reference = |view: &str, floor: f64| ReferenceRun {
            view: view.into(),
            seconds: 1.0,
            median_samples: 64,
            max_samples: 64,
            median_rel_stderr: 0.01,
            p95_rel_stderr: 0.02,
            noise_mean_rel_err: 0.008,
            noise_floor_psnr_db: floor,
            truncated_throughput: 0.0,
            edge_samples: 0,
            edge_pixels: 0,
            interior_samples: 8,
            interior_pixels: 8,
        };
        let rows = [
            row("default", "ground-noon", 2.0, 45.0, 0.01),
            row("default", "twilight", 2.0, 38.54, 0.01),
        ];
        let refs = [reference("ground-noon", 50.0), reference("twilight", 43.6)];
        let bars = bars_markdown(&rows, &refs);
        assert!(
            bars.contains("**FAIL** — lowest 38.54 dB (twilight)"),
            "{bars}"
        );
        assert!(bars.contains("noise removed: **pass** — `10 log"), "{bars}");
        assert!(bars.contains("twilight 40.2 dB"), "{bars}");
        let refs = [reference("ground-noon", 50.0), reference("twilight", 60.0)];
        let bars = bars_markdown(&rows, &refs);
        assert!(bars.contains("noise removed: **FAIL** — `10 log"), "{bars}");
        // Issue 15's bars: 45 dB and 3 % on every view, a 50 dB floor on every reference.
        assert!(
            bars.contains("(issue 15): **FAIL** — ground-noon 45.0 dB / 1"),
            "{bars}"
        );
        assert!(
            bars.contains(
                "every view (issue 15): **pass** — ground-noon 50.0 dB, twilight 60.0 dB; 2 s"
            ),
            "{bars}"
        );
        let good = [
            row("default", "ground-noon", 2.0, 45.0, 0.03),
            row("default", "twilight", 2.0, 46.0, 0.01),
        ];
        let bars = bars_markdown(&good, &[reference("twilight", 49.9)]);
        assert!(bars.contains("(issue 15): **pass**"), "{bars}");
        assert!(
            bars.contains("(issue 15): **FAIL** — twilight 49.9 dB"),
            "{bars}"
        );
        let mut bad = good.clone();
        bad[1].errors.mean_rel_err = 0.0301;
        assert!(bars_markdown(&bad, &[]).contains("(issue 15): **FAIL** — ground-noon"));
    }
}

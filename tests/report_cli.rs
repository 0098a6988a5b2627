//! `skyscatter report` end to end at a tiny size: the files it writes, their columns, that the
//! errors it measures tell a good setting from a poor one, and its refusal of bad input.

use skyscatter::testing::{assert_fails_with, scratch_path, text, Cli};
use std::path::{Path, PathBuf};
use std::process::Output;

/// A path with nothing there yet (the report creates its directories).
fn temp(name: &str) -> PathBuf {
    scratch_path(&format!("report-{name}"))
}

fn report(args: &[&str], cache: &Path) -> Output {
    let args = [&["report"], args].concat();
    Cli::new(env!("CARGO_BIN_EXE_skyscatter"), cache).run(args)
}

/// Three settings on one view at 24×12 frames (every pixel sampled): `default` (4 orders),
/// `orders-1` (single scattering only, which misses ~25 % of the noon sky) and `hillaire` (whose
/// tables build far faster). Pass: exit 0; report.csv has the header (frame times at
/// 1280×720, moving and turning; the tables' build time) and one finite row per (setting, view);
/// orders-1 is measurably worse (PSNR lower by > 3 dB, mean relative error higher); report.md
/// has the summary, the bars and the seam checks; the plot is a PNG of the plot's size; --maps
/// wrote the reference, each frame and error maps.
#[test]
fn quick_report_end_to_end() {
    let out_dir = temp("out");
    let cache = temp("cache");
    let out = report(
        &[
            "--quick",
            "--views",
            "ground-noon",
            "--settings",
            "default,orders-1,hillaire",
            "--size",
            "24x12",
            "--max-samples",
            "256",
            "--maps",
            "--out",
            out_dir.to_str().unwrap(),
        ],
        &cache,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(out_dir.join("report.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "setting,view,width,height,frame_ms_1280x720,frame_ms_turn_1280x720,psnr_db,mean_rel_err,\
         p95_rel_err,max_rel_err,mean_de2000,tables_ms"
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 3, "{csv}");
    let number = |row: &[String], i: usize| row[i].parse::<f64>().unwrap();
    for row in &rows {
        assert_eq!(row[1], "ground-noon");
        assert_eq!((row[2].as_str(), row[3].as_str()), ("24", "12"));
        for i in 4..12 {
            let v = number(row, i);
            assert!(v.is_finite() && v >= 0.0, "{row:?}");
        }
        assert!(number(row, 4) > 0.0, "frame time measured: {row:?}");
        assert!(number(row, 5) > 0.0, "turning frame time measured: {row:?}");
        assert!(number(row, 11) > 0.0, "tables built: {row:?}");
    }
    let (default, single, hillaire) = (&rows[0], &rows[1], &rows[2]);
    assert_eq!(hillaire[0], "hillaire");
    // Hillaire's two small tables build in milliseconds, the Bruneton tables in seconds.
    assert!(
        number(hillaire, 11) * 5.0 < number(default, 11),
        "tables_ms: hillaire {}, default {}",
        hillaire[11],
        default[11]
    );
    assert_eq!(
        (default[0].as_str(), single[0].as_str()),
        ("default", "orders-1")
    );
    assert!(
        number(default, 6) > number(single, 6) + 3.0,
        "PSNR: default {} dB, orders-1 {} dB",
        default[6],
        single[6]
    );
    assert!(number(single, 7) > number(default, 7), "{csv}");
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    for section in [
        "## Reference images",
        "## Summary",
        "## Bars",
        "## Twilight and seam checks",
    ] {
        assert!(md.contains(section), "no {section} in:\n{md}");
    }
    let reference = std::fs::read_to_string(out_dir.join("reference.csv")).unwrap();
    let lines: Vec<&str> = reference.lines().collect();
    assert_eq!(
        lines,
        [skyscatter::report::write::REFERENCE_CSV_HEADER, lines[1]],
        "one view"
    );
    let fields: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(fields[0], "ground-noon");
    for (i, field) in fields.iter().enumerate().skip(1) {
        let v: f64 = field.parse().unwrap();
        assert!(
            v.is_finite() && v > 0.0,
            "reference.csv field {i}: {}",
            lines[1]
        );
    }
    let plot = image::open(out_dir.join("error_vs_time.png")).unwrap();
    assert_eq!(
        (plot.width(), plot.height()),
        skyscatter::report::plot::PLOT_SIZE
    );
    for map in [
        "ground-noon-reference",
        "ground-noon-default",
        "ground-noon-orders-1-error",
    ] {
        let img = image::open(out_dir.join("maps").join(format!("{map}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (24, 12), "{map}");
    }
    let _ = std::fs::remove_dir_all(&out_dir);
    let _ = std::fs::remove_dir_all(&cache);
}

/// Nonsense is refused before any work: exit code 2 and a message naming the problem.
#[test]
fn bad_report_arguments_are_input_errors() {
    let cache = temp("bad-cache");
    let out_dir = temp("bad-out");
    let out = out_dir.to_str().unwrap();
    for (args, needle) in [
        (vec!["--out", out, "--views", "nowhere"], "unknown view"),
        (
            vec!["--out", out, "--settings", "fastest"],
            "unknown setting",
        ),
        (vec!["--out", out, "--size", "0x0"], "--size"),
        (vec!["--out", out, "--size", "5000x5000"], "--size"),
        (
            vec!["--out", out, "--reference-stderr", "0"],
            "--reference-stderr",
        ),
        (
            vec!["--out", out, "--reference-stderr", "nan"],
            "--reference-stderr",
        ),
        (
            vec!["--out", out, "--reference-peak-stderr", "1.5"],
            "--reference-peak-stderr",
        ),
        (
            vec!["--out", out, "--reference-floor-db", "500"],
            "--reference-floor-db",
        ),
        (
            vec!["--out", out, "--reference-floor-db", "nan"],
            "--reference-floor-db",
        ),
        (vec!["--out", out, "--max-samples", "1"], "--max-samples"),
        (vec!["--out", out, "--max-samples", "31"], "--max-samples"),
        (vec!["--out", out, "--atmosphere", "jupiter"], "jupiter"),
    ] {
        let o = report(&args, &cache);
        assert_fails_with(&o, 2, needle, &args);
    }
    // An output path that is a file: a plain failure, exit 1.
    let file = temp("file");
    std::fs::write(&file, b"x").unwrap();
    let o = report(&["--out", file.to_str().unwrap()], &cache);
    assert_fails_with(&o, 1, "cannot", "--out names a file");
    let _ = std::fs::remove_file(&file);
    let _ = std::fs::remove_dir_all(&out_dir);
    let _ = std::fs::remove_dir_all(&cache);
}

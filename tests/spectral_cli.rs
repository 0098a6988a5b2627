//! `--bands` and `--luminance` on the command line: precompute, render, probe and bench accept
//! them, the 3-band mode writes the RGB mode's file byte for byte, folded tables are cached
//! under their own key, and impossible combinations are input errors (exit code 2).
//! Tables are computed at a quarter of the default size, 2 orders, in a private cache.

use skyscatter::testing::{assert_fails_with, parse_csv, scratch_dir, text, Cli};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

fn temp_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| scratch_dir("spectral-cli-test"))
}

fn run_in(cache: &Path, args: &[&str], stdin: &str) -> Output {
    Cli::new(env!("CARGO_BIN_EXE_skyscatter"), cache).run_with_input(args, stdin)
}

fn run(args: &[&str]) -> Output {
    run_in(&temp_dir().join("cache"), args, "")
}

const SMALL: &[&str] = &["--size-scale", "0.25", "--orders", "2"];

fn with_small<'a>(args: &[&'a str]) -> Vec<&'a str> {
    let mut v = args.to_vec();
    v.extend_from_slice(SMALL);
    v
}

fn path(name: &str) -> String {
    temp_dir().join(name).display().to_string()
}

#[test]
fn three_bands_write_the_rgb_file_byte_for_byte() {
    let (a, b) = (path("rgb.sstab"), path("bands3.sstab"));
    let out = run(&with_small(&["precompute", "--out", &a]));
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = run(&with_small(&["precompute", "--bands", "3", "--out", &b]));
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn luminance_precompute_writes_folded_tables_with_their_own_hash() {
    let (rgb, lum) = (path("rgb-h.sstab"), path("lum.sstab"));
    assert!(run(&with_small(&["precompute", "--out", &rgb]))
        .status
        .success());
    let out = run(&with_small(&[
        "precompute",
        "--luminance",
        "--bands",
        "6",
        "--out",
        &lum,
    ]));
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("fold,") && stdout.contains("6 bands in 2 triplets"),
        "{stdout}"
    );
    let rgb = skyscatter::tables::file::load(&rgb).unwrap();
    let lum = skyscatter::tables::file::load(&lum).unwrap();
    assert_ne!(rgb.parameter_hash, lum.parameter_hash);
    assert_eq!(rgb.sizes, lum.sizes);
    // Transmittance at 680/550/440 nm, like the RGB tables.
    assert_eq!(rgb.transmittance, lum.transmittance);
    // Plain --bands 6 writes one file per triplet.
    let out = run(&with_small(&[
        "precompute",
        "--bands",
        "6",
        "--out",
        &path("b6.sstab"),
    ]));
    assert!(out.status.success(), "{}", text(&out.stderr));
    for k in 0..2 {
        let set = skyscatter::tables::file::load(path(&format!("b6.t{k}.sstab"))).unwrap();
        assert_eq!(set.sizes, rgb.sizes);
    }
}

#[test]
fn probe_caches_folded_and_rgb_tables_under_different_keys() {
    let cache = temp_dir().join("probe-cache");
    let input = "r_km,mu,mu_s,nu\n6360.5,0.5,0.8,0.4\n";
    let files = || -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&cache)
            .map(|d| {
                d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    };
    let rgb = run_in(
        &cache,
        &["probe", "--size-scale", "0.25", "--orders", "1"],
        input,
    );
    assert!(rgb.status.success(), "{}", text(&rgb.stderr));
    let after_rgb = files();
    assert_eq!(after_rgb.len(), 1, "{after_rgb:?}");
    let luminance = [
        "probe",
        "--luminance",
        "--bands",
        "6",
        "--size-scale",
        "0.25",
        "--orders",
        "1",
    ];
    let lum = run_in(&cache, &luminance, input);
    assert!(lum.status.success(), "{}", text(&lum.stderr));
    let after_lum = files();
    assert_eq!(after_lum.len(), 2, "{after_lum:?}");
    // Same transmittance (680/550/440 nm) in both modes; different sky values (sRGB / sun sRGB
    // instead of band radiance / band irradiance).
    let row = |o: &Output| -> Vec<f64> { parse_csv(&text(&o.stdout)).1.remove(0) };
    let (a, b) = (row(&rgb), row(&lum));
    assert_eq!(a[5..8], b[5..8]);
    assert_ne!(a[17..20], b[17..20]);
    // A second luminance run is a cache hit: no new file, same numbers.
    let again = run_in(&cache, &luminance, input);
    assert_eq!(files(), after_lum);
    assert_eq!(text(&again.stdout), text(&lum.stdout));
}

/// (R, G, B) of pixel (x, y) of an 8-bit RGB PNG.
fn pixel(file: &str, x: u32, y: u32) -> [u8; 3] {
    let img = image::open(file).unwrap().to_rgb8();
    img.get_pixel(x, y).0
}

#[test]
fn render_accepts_bands_and_luminance() {
    let mut skies = Vec::new();
    for (name, extra) in [
        ("rgb", vec![]),
        ("b6", vec!["--bands", "6"]),
        ("lum6", vec!["--luminance", "--bands", "6"]),
    ] {
        let out_file = path(&format!("render-{name}.png"));
        let mut args = with_small(&["render", "--view", "ground-noon", "--size", "24x12"]);
        args.extend_from_slice(&extra);
        args.extend_from_slice(&["--out", &out_file]);
        let out = run(&args);
        assert!(out.status.success(), "{name}: {}", text(&out.stderr));
        let sky = pixel(&out_file, 12, 1);
        // Noon sky above the horizon: blue dominates in every mode.
        assert!(sky[2] > sky[0], "{name}: {sky:?}");
        skies.push(sky);
    }
    // The folded and the per-triplet paths agree on the sky (exact up to f32 rounding and
    // the 8-bit encoding): within 1 code value.
    for c in 0..3 {
        assert!(
            (skies[1][c] as i32 - skies[2][c] as i32).abs() <= 1,
            "{skies:?}"
        );
    }
}

#[test]
fn bench_accepts_luminance() {
    let out = run(&with_small(&[
        "bench",
        "--luminance",
        "--bands",
        "6",
        "--view",
        "ground-noon",
        "--size",
        "32x16",
        "--frames",
        "1",
        "--threads",
        "1",
    ]));
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("\"median_ms\""));
}

#[test]
fn impossible_band_options_are_input_errors() {
    for (args, message) in [
        (
            vec!["precompute", "--bands", "2", "--out", "x.sstab"],
            "--bands must be 3 to",
        ),
        (
            vec!["bench", "--bands", "6", "--frames", "1"],
            "add --luminance",
        ),
        (
            vec!["view", "--bands", "6", "--frames", "1"],
            "add --luminance",
        ),
        (
            vec![
                "render", "--bands", "6", "--tables", "x.sstab", "--out", "x.png",
            ],
            "one per triplet",
        ),
    ] {
        let out = run(&args);
        assert_fails_with(&out, 2, message, &args);
    }
}

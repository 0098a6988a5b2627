//! The interactive viewer: without a display it fails cleanly (exit 1, a hint towards
//! `skyscatter render`, never a panic); under Xvfb it opens, renders the ground-noon view (a
//! blue sky over a lit ground), tours every named view and exits after `--frames N`.
//!
//! The Xvfb tests need `xvfb-run` (Debian packages `xvfb xauth`). When it is missing they print
//! "skipping: xvfb-run not found" and pass, unless `SKYSCATTER_REQUIRE_XVFB` is set (as on CI),
//! in which case they fail.

use skyscatter::testing::{scratch_dir, text, Cli};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::{Mutex, OnceLock};

fn cache_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| scratch_dir("viewer-test"))
}

/// The binary with this test binary's cache directory (and no display unless wrapped).
fn cli() -> Cli {
    Cli::new(env!("CARGO_BIN_EXE_skyscatter"), cache_dir())
}

fn without_display(args: &[&str]) -> Output {
    cli().run(args)
}

#[test]
fn view_without_display_exits_1_and_suggests_render() {
    let out = without_display(&["view", "--frames", "1"]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert!(err.contains("skyscatter render"), "stderr: {err}");
    assert!(err.contains("DISPLAY"), "stderr: {err}");
    assert!(!err.contains("panicked"), "stderr: {err}");
}

#[test]
fn no_arguments_runs_the_viewer() {
    let out = without_display(&[]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert!(err.contains("skyscatter render"), "stderr: {err}");
}

#[test]
fn bad_viewer_input_exits_2() {
    for args in [
        &["view", "--view", "nowhere"][..],
        &["view", "--size", "12"],
        &["view", "--exposure", "0"],
        &["view", "--screenshot-after", "3", "shot.jpg"],
    ] {
        let out = without_display(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
}

/// `xvfb-run` from PATH; `None` (after printing why) when the Xvfb tests should be skipped.
fn xvfb_run() -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join("xvfb-run"))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        if std::env::var_os("SKYSCATTER_REQUIRE_XVFB").is_some() {
            panic!("xvfb-run not found but SKYSCATTER_REQUIRE_XVFB is set (apt-get install xvfb xauth)");
        }
        println!("skipping: xvfb-run not found");
    }
    found
}

/// Runs `skyscatter view ARGS` inside a fresh Xvfb server (one at a time: parallel
/// `xvfb-run -a` can race for a display number).
fn under_xvfb(xvfb: &Path, args: &[&str]) -> Output {
    static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let args = [&["view", "--size-scale", "0.25"], args].concat();
    cli()
        .wrapped(xvfb, &["-a", "-s", "-screen 0 1280x720x24"])
        .run(args)
}

#[test]
fn xvfb_ground_noon_frame_is_blue_sky_over_lit_ground() {
    let Some(xvfb) = xvfb_run() else { return };
    let shot = cache_dir().join("ground-noon.png");
    let _ = std::fs::remove_file(&shot);
    let out = under_xvfb(
        &xvfb,
        &[
            "--size",
            "320x180",
            "--frames",
            "5",
            "--screenshot-after",
            "2",
            shot.to_str().unwrap(),
        ],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {err}");
    let img = image::open(&shot)
        .unwrap_or_else(|e| panic!("{}: {e}; stderr: {err}", shot.display()))
        .to_rgb8();
    assert_eq!(img.dimensions(), (320, 180));
    for x in [10, 160, 310] {
        let [r, g, b] = img.get_pixel(x, 5).0;
        assert!(
            b > r && b > 60,
            "top of the sky at x={x} is not blue: {r},{g},{b}"
        );
        let [r, g, b] = img.get_pixel(x, 175).0;
        assert!(
            u32::from(r) + u32::from(g) + u32::from(b) > 60,
            "ground at x={x} is black: {r},{g},{b}"
        );
    }
}

#[test]
fn xvfb_script_tours_every_named_view() {
    let Some(xvfb) = xvfb_run() else { return };
    let shot = cache_dir().join("script.png");
    let _ = std::fs::remove_file(&shot);
    // 7 views × 10 frames, then a screenshot back in the first view.
    let out = under_xvfb(
        &xvfb,
        &[
            "--size",
            "96x54",
            "--script",
            "--frames",
            "75",
            "--screenshot-after",
            "72",
            shot.to_str().unwrap(),
        ],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {err}");
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (96, 54));
    assert!(img.pixels().any(|p| p.0 != [0, 0, 0]), "frame is all black");
}

/// Tab through settings whose frames differ (`orders-1` → `orders-2`, whose tables load in
/// the background while `orders-1` stays on screen, → `orders-auto`): every frame shown is the
/// frame of the setting the viewer says it shows (stderr: "setting NAME from frame N"),
/// within 2 code values of `render --setting NAME` of the same view (a reduced-rate frame's
/// display codes are interpolated), and none is blank.
#[test]
fn xvfb_switching_settings_never_shows_a_blank_or_stale_frame() {
    let Some(xvfb) = xvfb_run() else { return };
    static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = cache_dir().join("settings");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (size, frames) = ("96x54", 600u64);
    // A screenshot every 10 frames.
    let shots: Vec<(u64, PathBuf)> = (1..frames / 10)
        .map(|k| (10 * k, dir.join(format!("frame-{}.png", 10 * k))))
        .collect();
    let mut args: Vec<String> = ["view", "--setting", "orders-1", "--size", size]
        .map(String::from)
        .to_vec();
    args.extend(["--cycle-settings", "2", "--frames", &frames.to_string()].map(String::from));
    for (n, file) in &shots {
        args.extend(["--screenshot-after".to_string(), n.to_string()]);
        args.push(file.to_str().unwrap().to_string());
    }
    let out = cli()
        .wrapped(&xvfb, &["-a", "-s", "-screen 0 1280x720x24"])
        .run(&args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {err}");
    // "setting NAME from frame N", in order.
    let switches: Vec<(String, u64)> = err
        .lines()
        .filter_map(|l| l.strip_prefix("skyscatter: setting "))
        .filter_map(|l| {
            let (name, frame) = l.split_once(" from frame ")?;
            Some((name.to_string(), frame.trim().parse().ok()?))
        })
        .collect();
    assert!(
        switches.len() >= 2 && switches[0] == ("orders-1".to_string(), 1),
        "stderr: {err}"
    );
    let shown_at = |frame: u64| {
        switches
            .iter()
            .rev()
            .find(|(_, from)| *from <= frame)
            .map(|(name, _)| name.clone())
            .unwrap()
    };
    let mut references = std::collections::BTreeMap::new();
    for (name, _) in &switches {
        let file = dir.join(format!("render-{name}.png"));
        let o = cli().run([
            "render",
            "--setting",
            name,
            "--view",
            "ground-noon",
            "--size",
            size,
            "--out",
            file.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "render {name}: {}", text(&o.stderr));
        references.insert(name.clone(), image::open(&file).unwrap().to_rgb8());
    }
    let (orders_1, orders_2) = (&references["orders-1"], &references["orders-2"]);
    let distance = |a: &image::RgbImage, b: &image::RgbImage| {
        a.as_raw()
            .iter()
            .zip(b.as_raw())
            .map(|(x, y)| (i32::from(*x) - i32::from(*y)).abs())
            .max()
            .unwrap()
    };
    assert!(
        distance(orders_1, orders_2) > 10,
        "the two settings look alike"
    );
    for (n, file) in &shots {
        let shot = image::open(file)
            .unwrap_or_else(|e| panic!("{}: {e}; stderr: {err}", file.display()))
            .to_rgb8();
        assert!(
            shot.pixels().any(|p| p.0 != [0, 0, 0]),
            "frame {n} is blank"
        );
        let name = shown_at(*n);
        let d = distance(&shot, &references[&name]);
        assert!(
            d <= 2,
            "frame {n} is not {name}'s ({d} codes away); stderr: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

//! Issue 5, part 5: every subcommand given nonsense exits with a clear message on stderr and
//! a non-zero code that is not 101 (Rust's panic code), without computing tables first where
//! the nonsense can be seen before (so every case here takes milliseconds).
//!
//! `tests/cli.rs` checks a few of these with their exact wording; this is the matrix:
//! subcommands × {unknown view, negative / zero / huge sizes, NaN and infinite numbers,
//! missing files, unwritable outputs, corrupt and mismatched table files, bad scene files,
//! unknown presets, malformed options}. The viewer runs without `DISPLAY`: its inputs are
//! checked before it looks for a display, so nonsense is reported as nonsense (code 2).

use skyscatter::testing::{scratch_dir, text, Cli};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// A private directory with the fixture files (and the table cache of these runs).
fn dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = scratch_dir("nonsense");
        std::fs::write(d.join("garbage.sstab"), b"GIF89a this is not a table file").unwrap();
        let mut header = b"SKYSCTAB".to_vec();
        header.extend_from_slice(&skyscatter::tables::file::FORMAT_VERSION.to_le_bytes());
        header.resize(96, 0);
        std::fs::write(d.join("zero-header.sstab"), &header).unwrap();
        std::fs::write(d.join("empty.sstab"), b"").unwrap();
        std::fs::write(d.join("garbage.toml"), b"[atmosphere\nname = ").unwrap();
        std::fs::write(d.join("empty.toml"), b"").unwrap();
        std::fs::write(
            d.join("impossible.toml"),
            skyscatter::atmosphere::Scene {
                atmosphere: {
                    let mut a = skyscatter::atmosphere::Atmosphere::preset("earth").unwrap();
                    a.mie_phase_g = 1.5;
                    a
                },
            }
            .to_toml(),
        )
        .unwrap();
        std::fs::create_dir_all(d.join("a-directory.toml")).unwrap();
        std::fs::create_dir_all(d.join("a-directory.png")).unwrap();
        std::fs::write(d.join("a-file"), b"").unwrap();
        d
    })
}

fn path(name: &str) -> String {
    dir().join(name).to_str().unwrap().to_string()
}

struct Case {
    args: Vec<String>,
    stdin: &'static str,
    /// Text the message must contain (lower-cased comparison).
    needle: &'static str,
}

fn case(args: &[&str], needle: &'static str) -> Case {
    Case {
        args: args.iter().map(|s| s.to_string()).collect(),
        stdin: "",
        needle,
    }
}

fn run(c: &Case) -> (Option<i32>, String, Duration) {
    let cli = Cli::new(env!("CARGO_BIN_EXE_skyscatter"), dir().join("cache"));
    let start = Instant::now();
    let out = cli.run_with_input(&c.args, c.stdin);
    (out.status.code(), text(&out.stderr), start.elapsed())
}

/// The cases of the subcommands that take table arguments, with `command` in front. Small
/// tables, so that a case that did reach the precomputation would still end quickly (and
/// fail the time limit rather than hang).
fn table_command_cases(command: &str, out: Option<&str>) -> Vec<Case> {
    let mut base = vec![command, "--size-scale", "0.05"];
    if let Some(flag_and_file) = out {
        base.extend(["--out", flag_and_file]);
    }
    let with = |extra: &[&str], needle| {
        let mut args = base.clone();
        args.extend_from_slice(extra);
        case(&args, needle)
    };
    let (garbage, zero, empty) = (
        path("garbage.sstab"),
        path("zero-header.sstab"),
        path("empty.sstab"),
    );
    let (bad_toml, empty_toml, impossible, dir_toml) = (
        path("garbage.toml"),
        path("empty.toml"),
        path("impossible.toml"),
        path("a-directory.toml"),
    );
    let mut cases = vec![
        with(
            &["--atmosphere", "venus"],
            "unknown atmosphere preset 'venus'",
        ),
        with(&["--atmosphere", ""], "unknown atmosphere preset"),
        with(
            &["--atmosphere", "/nonexistent/x.toml"],
            "cannot read scene file",
        ),
        with(&["--atmosphere", &bad_toml], "invalid scene toml"),
        with(&["--atmosphere", &empty_toml], "invalid scene toml"),
        with(&["--atmosphere", &impossible], "mie_phase_g"),
        with(&["--atmosphere", &dir_toml], "cannot read scene file"),
        with(&["--orders", "0"], "orders"),
        with(&["--orders=-3"], "orders"),
        with(&["--orders", "NaN"], "orders"),
        with(&["--orders", "1000"], "orders"),
        with(&["--precision", "f8"], "precision"),
        with(&["--size-scale", "0"], "--size-scale"),
        with(&["--size-scale=-1"], "--size-scale"),
        with(&["--size-scale", "NaN"], "--size-scale"),
        with(&["--size-scale", "inf"], "--size-scale"),
        with(&["--density-rule", "gauss-16"], "unknown density rule"),
        with(&["--density-rule", "split-4-12-0"], "out of range"),
        with(&["--size-scale", "1e300"], "--size-scale"),
        with(&["--no-such-option"], "unexpected argument"),
        with(&["--bands", "0"], "bands"),
        with(&["--bands=-1"], "bands"),
        with(&["--bands", "100000"], "bands"),
        with(&["--bands", "NaN", "--luminance"], "bands"),
    ];
    if command != "precompute" {
        cases.extend([
            with(
                &["--tables", "/nonexistent/t.sstab"],
                "could not access table file",
            ),
            with(&["--tables", &garbage], "not a skyscatter table file"),
            with(&["--tables", &zero], "header is corrupt"),
            with(&["--tables", &empty], "truncated"),
            with(&["--tables", &path("a-file")], "truncated"),
            with(
                &["--tables", &path("a-directory.png")],
                "not a regular file",
            ),
        ]);
    }
    cases
}

#[test]
fn every_subcommand_refuses_nonsense_clearly() {
    let png = path("out.png");
    let mut cases: Vec<Case> = Vec::new();

    // render
    cases.extend(table_command_cases("render", Some(&png)));
    let render = |extra: &[&str], needle| {
        let mut args = vec!["render", "--size-scale", "0.05"];
        if !extra.iter().any(|a| a.starts_with("--size")) {
            args.extend(["--size", "8x8"]);
        }
        if !extra.contains(&"--out") {
            args.extend(["--out", &png]);
        }
        args.extend_from_slice(extra);
        case(&args, needle)
    };
    let unwritable_dir = path("a-file/x.png");
    let directory_out = path("a-directory.png");
    cases.extend([
        render(&["--view", "nowhere"], "unknown view 'nowhere'"),
        render(&["--view", ""], "unknown view"),
        render(&["--size=-5x3"], "--size must be widthxheight"),
        render(&["--size", "0x0"], "each side must be 1 to"),
        render(&["--size", "100000x100000"], "each side must be 1 to"),
        render(&["--size", "12"], "--size must be widthxheight"),
        render(&["--size", "NaNxNaN"], "--size must be widthxheight"),
        render(
            &["--sun-zenith", "NaN"],
            "--sun-zenith must be a finite number",
        ),
        render(
            &["--sun-azimuth", "inf"],
            "--sun-azimuth must be a finite number",
        ),
        render(
            &["--view-zenith=-inf"],
            "--view-zenith must be a finite number",
        ),
        render(
            &["--view-azimuth", "nan"],
            "--view-azimuth must be a finite number",
        ),
        render(
            &["--altitude-km", "NaN"],
            "--altitude-km must be a finite number",
        ),
        render(&["--altitude-km", "1e30"], "beyond 1e9 km"),
        render(&["--fov", "NaN"], "--fov must be a finite number"),
        render(&["--fov", "0"], "--fov must lie in"),
        render(&["--fov", "180"], "--fov must lie in"),
        render(&["--fov=-10"], "--fov must lie in"),
        render(&["--exposure", "NaN"], "--exposure must be positive"),
        render(&["--exposure", "inf"], "--exposure must be positive"),
        render(&["--exposure", "0"], "--exposure must be positive"),
        render(&["--tone", "sepia"], "tone"),
        render(&["--projection", "fisheye"], "projection"),
        render(&["--out", "/tmp/x.jpg"], "jpg"),
        render(&["--out", &unwritable_dir], "cannot write"),
        render(&["--out", "/nonexistent-dir/x.png"], "cannot write"),
        render(&["--out", &directory_out], "cannot write"),
        case(&["render"], "--out"),
    ]);

    // precompute
    let sstab = path("out.sstab");
    cases.extend(table_command_cases("precompute", Some(&sstab)));
    cases.extend([
        case(&["precompute"], "--out"),
        case(
            &["precompute", "--out", "/nonexistent-dir/t.sstab"],
            "cannot write",
        ),
        case(
            &["precompute", "--out", &path("a-file/t.sstab")],
            "cannot write",
        ),
        case(
            &["precompute", "--out", &path("a-directory.png")],
            "cannot write",
        ),
        case(
            &["precompute", "--out", &sstab, "--tables", &sstab],
            "--tables makes no sense",
        ),
    ]);

    // bench
    cases.extend(table_command_cases("bench", None));
    let bench = |extra: &[&str], needle| {
        let mut args = vec!["bench", "--size-scale", "0.05"];
        if !extra.iter().any(|a| a.starts_with("--size")) {
            args.extend(["--size", "8x8"]);
        }
        args.extend_from_slice(extra);
        case(&args, needle)
    };
    cases.extend([
        bench(&["--view", "nowhere"], "unknown view 'nowhere'"),
        bench(&["--size", "0x0"], "each side must be 1 to"),
        bench(&["--size=-1x-1"], "--size must be widthxheight"),
        bench(&["--size", "100000x100000"], "each side must be 1 to"),
        bench(&["--frames", "0"], "--frames must be 1 to"),
        bench(&["--frames=-1"], "frames"),
        bench(&["--frames", "1e9"], "frames"),
        bench(&["--threads", "0"], "--threads must be at least 1"),
        bench(&["--threads", "100000"], "more than 1024"),
    ]);

    // probe: options, and nonsense on stdin (tables are not needed to see it)
    let mut probe_cases = table_command_cases("probe", None);
    for c in &mut probe_cases {
        c.stdin = "r_km,mu,mu_s,nu\n6400,0.5,0.5,0.5\n";
    }
    cases.extend(probe_cases);
    for (stdin, needle) in [
        ("", "no input"),
        ("\u{0}\u{1}\u{2}", "no column"),
        ("r_km,mu,mu_s,nu\n6400,inf,0,0\n", "not finite"),
        ("r_km,mu,mu_s,nu\n6400,0,0,-NaN\n", "not finite"),
        ("r_km,mu,mu_s,nu\n1e400,0,0,0\n", "r_km"),
        ("r_km,mu,mu_s,nu\n6400,0,0\n", "missing column"),
        ("r_km,mu,mu_s,nu\n6400,0,0,0,7\n", "line 2"),
    ] {
        let mut c = case(&["probe", "--size-scale", "0.05"], needle);
        c.stdin = stdin;
        cases.push(c);
    }
    cases.push(case(&["probe", "--method", "guess"], "method"));

    // atmosphere
    cases.extend([
        case(
            &["atmosphere", "venus"],
            "unknown atmosphere preset 'venus'",
        ),
        case(&["atmosphere", ""], "unknown atmosphere preset"),
        case(
            &["atmosphere", "/nonexistent/x.toml"],
            "cannot read scene file",
        ),
        case(&["atmosphere", &path("garbage.toml")], "invalid scene toml"),
        case(&["atmosphere", &path("impossible.toml")], "mie_phase_g"),
        case(
            &["atmosphere", &path("a-directory.toml")],
            "cannot read scene file",
        ),
        case(&["atmosphere"], "name"),
        case(&["atmosphere", "earth", "--spectral=maybe"], "spectral"),
    ]);

    // view (no display: inputs are checked first)
    cases.extend(table_command_cases("view", None));
    let view = |extra: &[&str], needle| {
        let mut args = vec!["view", "--size-scale", "0.05"];
        args.extend_from_slice(extra);
        case(&args, needle)
    };
    cases.extend([
        view(&["--view", "nowhere"], "unknown view 'nowhere'"),
        view(&["--size", "0x0"], "each side must be 1 to"),
        view(&["--size=-5x3"], "--size must be widthxheight"),
        view(&["--size", "100000x100000"], "each side must be 1 to"),
        view(&["--exposure", "NaN"], "--exposure must be positive"),
        view(&["--exposure=-inf"], "--exposure must be positive"),
        view(&["--frames=-1"], "frames"),
        view(&["--screenshot-after", "0", "x.png"], "at least 1"),
        view(&["--screenshot-after", "x", "x.png"], "frame count"),
        view(&["--screenshot-after", "3", "x.bmp"], ".png"),
        view(
            &["--screenshot-after", "3", "/nonexistent-dir/x.png"],
            "cannot write",
        ),
    ]);

    let mut failures = Vec::new();
    for c in &cases {
        let (code, stderr, elapsed) = run(c);
        let lower = stderr.to_lowercase();
        let problems: Vec<&str> = [
            (code == Some(0), "exit code 0"),
            (code == Some(101) || lower.contains("panicked"), "a panic"),
            (code.is_none(), "killed by a signal"),
            (stderr.trim().is_empty(), "no message"),
            (
                !lower.contains(&c.needle.to_lowercase()),
                "message lacks the needle",
            ),
            (elapsed > Duration::from_secs(20), "slow (computed tables?)"),
        ]
        .iter()
        .filter(|(bad, _)| *bad)
        .map(|(_, what)| *what)
        .collect();
        if !problems.is_empty() {
            failures.push(format!(
                "{:?} (needle '{}'): {problems:?}, code {code:?}, {elapsed:?}, stderr: {}",
                c.args,
                c.needle,
                stderr.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    assert!(cases.len() > 150, "{} cases", cases.len());
    // Nothing was written where the output was refused.
    assert!(!Path::new(&unwritable_dir).exists());
}

//! The command line as a user runs it: `atmosphere`, `precompute`, `probe`, and bad input.
//! Tables are computed at a quarter of the default size into a private cache directory.

use skyscatter::testing::{assert_fails_with, column, parse_csv, scratch_dir, text, Cli};
use std::path::PathBuf;
use std::process::Output;
use std::sync::OnceLock;

fn cache_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| scratch_dir("cli-test"))
}

fn run(args: &[&str], stdin: &str) -> Output {
    Cli::new(env!("CARGO_BIN_EXE_skyscatter"), cache_dir()).run_with_input(args, stdin)
}

const SMALL: &[&str] = &["--size-scale", "0.25"];

fn probe(extra: &[&str], input: &str) -> Output {
    let mut args = vec!["probe"];
    args.extend_from_slice(SMALL);
    args.extend_from_slice(extra);
    run(&args, input)
}

/// Parses probe output into (header, rows of numbers).
fn parse(out: &Output) -> (Vec<String>, Vec<Vec<f64>>) {
    parse_csv(&text(&out.stdout))
}

#[test]
fn atmosphere_prints_a_scene_that_reads_back() {
    for name in ["earth", "mars", "dense-haze"] {
        let out = run(&["atmosphere", name], "");
        assert!(out.status.success(), "{}", text(&out.stderr));
        let toml = text(&out.stdout);
        assert!(toml.contains("bottom_radius_km") && toml.contains("top_radius_km"));
        let scene = skyscatter::atmosphere::Scene::from_toml(&toml).unwrap();
        assert_eq!(scene.atmosphere.name, name);
    }
    let out = run(&["atmosphere", "earth", "--spectral"], "");
    let scene = skyscatter::atmosphere::Scene::from_toml(&text(&out.stdout)).unwrap();
    assert_eq!(scene.atmosphere.spectrum.wavelengths_nm.len(), 48);
    let out = run(&["atmosphere", "venus"], "");
    assert_fails_with(&out, 2, "unknown atmosphere preset 'venus'", "venus");
}

#[test]
fn probe_has_every_column_and_physical_values() {
    let input = "r_km,mu,mu_s,nu,comment\n6360,1,1,1,zenith noon\n6360,0.1,0.3,0.2,x\n6370,-0.2,0.5,0.1,x\n1e6,-1,0.5,-0.5,space\n6360,0.5,-0.9,0,night\n";
    for method in ["tables", "direct"] {
        let out = probe(&["--method", method], input);
        assert!(out.status.success(), "{method}: {}", text(&out.stderr));
        let (header, rows) = parse(&out);
        let want = "r_km,mu,mu_s,nu,ray_intersects_ground,transmittance_r,transmittance_g,transmittance_b,rayleigh_r,rayleigh_g,rayleigh_b,mie_r,mie_g,mie_b,irradiance_direct_r,irradiance_direct_g,irradiance_direct_b,sky_radiance_r,sky_radiance_g,sky_radiance_b";
        assert_eq!(header.join(","), want);
        assert_eq!(rows.len(), 5);
        for row in &rows {
            assert!(row.iter().all(|x| x.is_finite()), "{row:?}");
        }
        let g = column(&header, "ray_intersects_ground");
        assert_eq!(
            rows.iter().map(|r| r[g]).collect::<Vec<_>>(),
            [0.0, 0.0, 1.0, 1.0, 0.0]
        );
        // Blue sky: more blue than red in the zenith at noon.
        let (sr, sb) = (
            column(&header, "sky_radiance_r"),
            column(&header, "sky_radiance_b"),
        );
        assert!(rows[0][sb] > 1.5 * rows[0][sr]);
        // Night: no direct irradiance, no single scattering.
        let e = column(&header, "irradiance_direct_g");
        let ray = column(&header, "rayleigh_g");
        assert_eq!(rows[4][e], 0.0);
        assert_eq!(rows[4][ray], 0.0);
        // Zenith transmittance from the ground: exp(-tau) with tau of a few tenths.
        let t = column(&header, "transmittance_g");
        assert!((rows[0][t] - 0.8677).abs() < 2e-3, "{}", rows[0][t]);
        // Direct irradiance at noon, per unit solar irradiance, equals the transmittance.
        assert!((rows[0][e] - rows[0][t]).abs() < 1e-9);
    }
}

/// `--method tables` against `--method direct` at the default table sizes, on rays in the
/// lowest kilometres where Mie matters. Tolerance 1 %: the measured differences are at most
/// 0.1 % (transmittance), 0.3 % (Rayleigh) and 0.6 % (Mie) on these rays; the table's r axis
/// is too coarse near the ground for better (its texels are ~1 Mie scale height apart at 5 km).
#[test]
fn probe_methods_agree_for_transmittance_and_single_scattering() {
    let input = "r_km,mu,mu_s,nu\n6360,0.5,0.5,0.8\n6361,0.3,0.7,0.5\n6360,0.05,0.2,0.1\n\
                 6362,-0.1,0.6,0.3\n6360.5,0.02,0.9,0.1\n";
    let (h, tables) = parse(&run(&["probe"], input));
    let (_, direct) = parse(&run(&["probe", "--method", "direct"], input));
    assert_eq!(tables.len(), 5);
    let ground = column(&h, "ray_intersects_ground");
    for name in ["transmittance_g", "rayleigh_b", "mie_r", "mie_b"] {
        let c = column(&h, name);
        for (t, d) in tables.iter().zip(&direct) {
            if name.starts_with("transmittance") && d[ground] == 1.0 {
                continue; // below the horizon the table holds no transmittance (clamped)
            }
            let rel = (t[c] - d[c]).abs() / d[c];
            assert!(rel < 0.01, "{name}: tables {} vs direct {}", t[c], d[c]);
        }
    }
}

#[test]
fn bad_probe_input_is_a_clear_error_with_no_output() {
    for (input, needle) in [
        (
            "r_km,mu,mu_s,nu\n6360,abc,0,0\n",
            "line 2: mu = 'abc' is not a number",
        ),
        (
            "r_km,mu,mu_s,nu\n6360,0,0,0\n6360,0,0\n",
            "line 3: missing column 'nu'",
        ),
        (
            "r_km,mu,mu_s,nu\n-1,0,0,0\n",
            "line 2: r_km = -1 is negative",
        ),
        ("r_km,mu,nu\n6360,0,0\n", "no column 'mu_s'"),
        ("", "no input"),
        ("r_km,mu,mu_s,nu\n6360,2,0,0\n", "not a cosine"),
        ("r_km,mu,mu_s,nu\n6360,NaN,0,0\n", "not finite"),
    ] {
        let out = probe(&[], input);
        assert_fails_with(&out, 2, needle, input);
        assert!(out.stdout.is_empty(), "{input:?}: partial output");
    }
    let out = probe(&["--orders", "0"], "r_km,mu,mu_s,nu\n");
    assert_eq!(out.status.code(), Some(2));
    let out = probe(
        &["--atmosphere", "/nonexistent/scene.toml"],
        "r_km,mu,mu_s,nu\n6360,0,0,0\n",
    );
    assert_fails_with(&out, 2, "cannot read scene file", "missing scene file");
}

#[test]
fn precompute_writes_a_file_that_probe_reads() {
    let path = cache_dir().join("cli-test.sstab");
    let out = run(
        &[
            "precompute",
            "--size-scale",
            "0.25",
            "--orders",
            "2",
            "--precision",
            "f16",
            "--out",
            path.to_str().unwrap(),
        ],
        "",
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let report = text(&out.stdout);
    for stage in [
        "transmittance",
        "single scattering",
        "scattering density",
        "multiple scattering",
        "total",
    ] {
        assert!(report.contains(stage), "{report}");
    }
    let input = "r_km,mu,mu_s,nu\n6360,0.5,0.5,0.5\n";
    let args = [
        "--orders",
        "2",
        "--precision",
        "f16",
        "--tables",
        path.to_str().unwrap(),
    ];
    let out = probe(&args, input);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // The same file with other parameters is refused, naming the problem.
    let out = probe(
        &["--orders", "3", "--tables", path.to_str().unwrap()],
        input,
    );
    assert_fails_with(&out, 2, "parameter", "--orders 3 with a 2-order file");
    // A corrupt file too.
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 1;
    std::fs::write(&path, &bytes).unwrap();
    let out = probe(&args, input);
    assert_fails_with(&out, 2, "checksum", "corrupt file");
}

#[test]
fn render_writes_every_format_and_refuses_nonsense() {
    let dir = cache_dir().join("render");
    std::fs::create_dir_all(&dir).unwrap();
    for (view, file) in [
        ("ground-sunset", "a.png"),
        ("space", "b.exr"),
        ("twilight", "c.hdr"),
    ] {
        let out_path = dir.join(file);
        let out = run(
            &[
                "render",
                "--size-scale",
                "0.25",
                "--view",
                view,
                "--size",
                "48x27",
                "--out",
                out_path.to_str().unwrap(),
            ],
            "",
        );
        assert!(out.status.success(), "{view}: {}", text(&out.stderr));
        assert!(image::open(&out_path).is_ok(), "{file} does not read back");
    }
    let env = dir.join("env.exr");
    let out = run(
        &[
            "render",
            "--size-scale",
            "0.25",
            "--projection",
            "equirect",
            "--size",
            "32x16",
            "--out",
            env.to_str().unwrap(),
        ],
        "",
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let png = dir.join("x.png");
    let png = png.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--size", "8x8", "--view", "nope"],
            "unknown view 'nope'",
        ),
        (vec!["--size", "0x0"], "each side must be 1 to"),
        (vec!["--size=-5x3"], "--size must be WIDTHxHEIGHT"),
        (vec!["--size", "100000x100000"], "each side must be 1 to"),
        (vec!["--size", "8x8", "--fov", "0"], "--fov must lie in"),
        (
            vec!["--size", "8x8", "--sun-zenith", "NaN"],
            "must be a finite number",
        ),
        (
            vec!["--size", "8x8", "--exposure", "-1"],
            "--exposure must be positive",
        ),
    ] {
        let mut full = vec!["render", "--size-scale", "0.25", "--out", png];
        full.extend(args.iter());
        let out = run(&full, "");
        assert_fails_with(&out, 2, needle, &args);
    }
    let out = run(&["render", "--size", "8x8", "--out", "/tmp/x.jpg"], "");
    assert_eq!(out.status.code(), Some(2));
    let bad_dir = dir.join("a.png").join("x.png");
    let out = run(
        &[
            "render",
            "--size-scale",
            "0.25",
            "--size",
            "8x8",
            "--out",
            bad_dir.to_str().unwrap(),
        ],
        "",
    );
    assert_fails_with(&out, 1, "cannot write", "an output under a file");
}

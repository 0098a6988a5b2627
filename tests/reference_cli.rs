//! `skyscatter probe --method reference`: the path-traced sky radiance with its standard error,
//! through the command line. No tables are needed, so nothing is precomputed.

use skyscatter::testing::{assert_fails_with, column, parse_csv, text, Cli};
use std::process::Output;

/// `skyscatter probe ARGS` with `stdin`, with a private table cache directory.
fn probe(args: &[&str], stdin: &str) -> Output {
    let cache = std::env::temp_dir().join(format!("skyscatter-ref-cli-{}", std::process::id()));
    let args = [&["probe"], args].concat();
    Cli::new(env!("CARGO_BIN_EXE_skyscatter"), cache).run_with_input(args, stdin)
}

/// (header, rows) of a successful run.
fn parse(out: &Output) -> (Vec<String>, Vec<Vec<f64>>) {
    assert!(out.status.success(), "{}", text(&out.stderr));
    parse_csv(&text(&out.stdout))
}

/// Zenith at noon, the horizon with a low sun, down from 10 km, the limb (27 km tangent altitude) from 100 km.
const RAYS: &str = "r_km,mu,mu_s,nu\n6360.001,1,0.5,0.5\n6360.001,0,0.1,0.1\n6370,-0.5,0.6,0.3\n6460,-0.15,0.2,0.9\n";

#[test]
fn reference_probe_adds_stderr_columns_and_agrees_with_direct_elsewhere() {
    let (h, reference) = parse(&probe(&["--method", "reference", "--samples", "400"], RAYS));
    let (hd, direct) = parse(&probe(
        &["--method", "direct", "--size-scale", "0.25"],
        RAYS,
    ));
    assert_eq!(h.len(), hd.len() + 3);
    assert_eq!(&h[..hd.len()], &hd[..], "the usual columns come first");
    let first_sky = column(&h, "sky_radiance_r");
    for (k, band) in ["r", "g", "b"].iter().enumerate() {
        let sky = column(&h, &format!("sky_radiance_{band}"));
        let err = column(&h, &format!("sky_radiance_stderr_{band}"));
        assert_eq!(err, hd.len() + k);
        for (row, d) in reference.iter().zip(&direct) {
            // Transmittance, single scattering and direct irradiance are the quadrature's.
            assert_eq!(&row[..first_sky], &d[..first_sky]);
            assert!(
                row[sky] > 0.0 && row[err] > 0.0 && row[err] < 0.2 * row[sky],
                "{row:?}"
            );
        }
    }
    // All orders exceed single scattering (R·P_R + M·P_M from the direct columns), and by less
    // than 4× on these rays: the largest ratio, 3.1, is the blue horizon with a low sun
    // (measured with `probe --method tables --orders auto` at full size). 4σ slack below.
    for row in &reference {
        let nu: f64 = row[3];
        let p_r = 3.0 / (16.0 * std::f64::consts::PI) * (1.0 + nu * nu);
        let g: f64 = 0.8;
        let p_m = 3.0 / (8.0 * std::f64::consts::PI) * (1.0 - g * g) / (2.0 + g * g)
            * (1.0 + nu * nu)
            / (1.0 + g * g - 2.0 * g * nu).powf(1.5);
        for k in 0..3 {
            let single = row[column(&h, ["rayleigh_r", "rayleigh_g", "rayleigh_b"][k])] * p_r
                + row[column(&h, ["mie_r", "mie_g", "mie_b"][k])] * p_m;
            let sky = row[17 + k];
            let err = row[20 + k];
            assert!(sky + 4.0 * err > single && sky < 4.0 * single, "{row:?}");
        }
    }
}

#[test]
fn reference_probe_is_deterministic_and_converges_as_one_over_root_n() {
    let one = "r_km,mu,mu_s,nu\n6361,0.3,0.4,0.2\n";
    let a = probe(
        &["--method", "reference", "--samples", "300", "--seed", "9"],
        one,
    );
    let b = probe(
        &["--method", "reference", "--samples", "300", "--seed", "9"],
        one,
    );
    assert_eq!(a.stdout, b.stdout, "same seed, same bytes");
    let (_, c) = parse(&probe(
        &["--method", "reference", "--samples", "300", "--seed", "10"],
        one,
    ));
    let (h, a) = parse(&a);
    assert_ne!(a[0][17..20], c[0][17..20], "another seed, other paths");
    // 16× the samples: the standard error falls by √16 = 4 (the ratio of two estimated
    // standard errors of 300 and 4800 samples varies by ~10 %: accept 3 to 5.3).
    let (_, big) = parse(&probe(
        &["--method", "reference", "--samples", "4800", "--seed", "9"],
        one,
    ));
    for k in 0..3 {
        let e = column(
            &h,
            [
                "sky_radiance_stderr_r",
                "sky_radiance_stderr_g",
                "sky_radiance_stderr_b",
            ][k],
        );
        let ratio = a[0][e] / big[0][e];
        assert!(
            (3.0..5.3).contains(&ratio),
            "band {k}: stderr ratio {ratio}"
        );
        // The two estimates agree within 4 combined standard errors.
        let s = e - 3;
        let combined = (a[0][e].powi(2) + big[0][e].powi(2)).sqrt();
        assert!((a[0][s] - big[0][s]).abs() < 4.0 * combined);
    }
}

#[test]
fn zero_samples_is_a_clear_input_error() {
    let out = probe(
        &["--method", "reference", "--samples", "0"],
        "r_km,mu,mu_s,nu\n6361,1,1,1\n",
    );
    assert_fails_with(&out, 2, "--samples must be at least 1", "--samples 0");
    assert!(out.stdout.is_empty());
}

//! `skyscatter probe`: the numerical window onto the core. CSV rays in, CSV physics out.
//! Every radiance and irradiance is divided by the solar irradiance of its band (with
//! `--luminance`: by the sun's linear sRGB, channel by channel).

use super::{tables_arg, Failure, TableArgs};
use glam::DVec3;
use rayon::prelude::*;
use skyscatter::atmosphere::{cornette_shanks_phase, rayleigh_phase, BandAtmosphere};
use skyscatter::integrate::{self, DirectTransmittance, TransmittanceSource};
use skyscatter::mapping::{self, Shell};
use skyscatter::reference::{Reference, ReferenceOptions};
use skyscatter::tables::{MuSBlend, TableSet};
use std::io::{Read, Write};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Transmittance, single scattering and direct irradiance by adaptive quadrature.
    Direct,
    /// Everything from the precomputed tables.
    Tables,
    /// Sky radiance by the Monte-Carlo path tracer (`skyscatter::reference`, no tables, all
    /// orders), with its standard error; the other columns as `direct`.
    Reference,
}

/// Options of `--method reference`.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct ReferenceArgs {
    /// Monte-Carlo paths per ray and band (`--method reference`).
    #[arg(long, default_value_t = 4096)]
    pub samples: usize,
    /// Seed of the Monte-Carlo paths (`--method reference`).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// One input ray.
#[derive(Clone, Copy, Debug)]
struct Ray {
    r_km: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
}

const OUTPUT_HEADER: &str = "r_km,mu,mu_s,nu,ray_intersects_ground,\
transmittance_r,transmittance_g,transmittance_b,\
rayleigh_r,rayleigh_g,rayleigh_b,mie_r,mie_g,mie_b,\
irradiance_direct_r,irradiance_direct_g,irradiance_direct_b,\
sky_radiance_r,sky_radiance_g,sky_radiance_b";

/// Extra columns of `--method reference`.
const STDERR_HEADER: &str = "sky_radiance_stderr_r,sky_radiance_stderr_g,sky_radiance_stderr_b";

/// Parses the whole input first, so that bad input produces no output at all.
fn parse_input(text: &str) -> Result<Vec<Ray>, Failure> {
    let mut lines = text.lines().enumerate();
    let header = loop {
        match lines.next() {
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((_, l)) => break l,
            None => {
                return Err(Failure::input(
                    "no input: expected a CSV header r_km,mu,mu_s,nu",
                ))
            }
        }
    };
    let names: Vec<&str> = header.split(',').map(|s| s.trim()).collect();
    let column = |name: &str| {
        names.iter().position(|n| *n == name).ok_or_else(|| {
            Failure::input(format!(
                "line 1: the header has no column '{name}' (expected r_km,mu,mu_s,nu, got '{header}')"
            ))
        })
    };
    let cols = [
        column("r_km")?,
        column("mu")?,
        column("mu_s")?,
        column("nu")?,
    ];
    let mut rays = Vec::new();
    for (index, line) in lines {
        let line_no = index + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(|s| s.trim()).collect();
        // More fields than the header names: a misplaced comma, not data to ignore.
        if fields.len() > names.len() {
            return Err(Failure::input(format!(
                "line {line_no}: {} fields, but the header has {} columns: '{line}'",
                fields.len(),
                names.len()
            )));
        }
        let mut values = [0.0; 4];
        for (k, &c) in cols.iter().enumerate() {
            let name = ["r_km", "mu", "mu_s", "nu"][k];
            let field = fields.get(c).ok_or_else(|| {
                Failure::input(format!(
                    "line {line_no}: missing column '{name}' in '{line}'"
                ))
            })?;
            let v: f64 = field.parse().map_err(|_| {
                Failure::input(format!(
                    "line {line_no}: {name} = '{field}' is not a number"
                ))
            })?;
            if !v.is_finite() {
                return Err(Failure::input(format!(
                    "line {line_no}: {name} = {v} is not finite"
                )));
            }
            values[k] = v;
        }
        let [r_km, mu, mu_s, nu] = values;
        if r_km < 0.0 {
            return Err(Failure::input(format!(
                "line {line_no}: r_km = {r_km} is negative (a radius from the planet centre)"
            )));
        }
        for (name, v) in [("mu", mu), ("mu_s", mu_s), ("nu", nu)] {
            if v.abs() > 1.0 + 1e-9 {
                return Err(Failure::input(format!(
                    "line {line_no}: {name} = {v} is not a cosine (outside [-1, 1])"
                )));
            }
        }
        rays.push(Ray { r_km, mu, mu_s, nu });
    }
    Ok(rays)
}

pub fn run(args: &TableArgs, method: Method, reference: ReferenceArgs) -> Result<(), Failure> {
    let mut input = String::new();
    std::io::stdin()
        .read_to_string(&mut input)
        .map_err(|e| Failure::input(format!("cannot read stdin: {e}")))?;
    let rays = parse_input(&input)?;
    if reference.samples == 0 {
        return Err(Failure::input("--samples must be at least 1"));
    }
    if method == Method::Reference {
        let spectral = tables_arg::atmosphere(args)?;
        let atm = spectral.rgb();
        let tracer = Reference::new(
            &spectral,
            ReferenceOptions::sky_only(reference.samples, reference.seed),
        );
        let rows: Vec<String> = rays
            .par_iter()
            .map(|ray| probe_row(&atm, Physics::Reference(&tracer), ray))
            .collect();
        return write_rows(&format!("{OUTPUT_HEADER},{STDERR_HEADER}"), rows);
    }
    let atm = tables_arg::shading_atmosphere(args)?;
    let tables = tables_arg::load(args, &atm)?;
    // Single Rayleigh scattering is not a table of its own in an N-order set (the combined
    // table adds the multiple orders to it); an order-1 set's combined table is exactly it.
    let single_order = if method == Method::Tables && tables.orders != 1 {
        let single_args = TableArgs {
            orders: skyscatter::precompute::Orders::Fixed(1),
            tables: None,
            ..args.clone()
        };
        Some(tables_arg::load(&single_args, &atm)?)
    } else {
        None
    };
    let single = single_order.as_ref().unwrap_or(&tables);
    let blend = tables_arg::mu_s_blend(tables_arg::mode(args)?);
    let physics = match method {
        Method::Direct => Physics::Direct(&tables, blend),
        _ => Physics::Tables(&tables, single, blend),
    };
    let rows: Vec<String> = rays
        .par_iter()
        .map(|ray| probe_row(&atm, physics, ray))
        .collect();
    write_rows(OUTPUT_HEADER, rows)
}

fn write_rows(header: &str, rows: Vec<String>) -> Result<(), Failure> {
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let write = |out: &mut dyn Write, s: &str| {
        writeln!(out, "{s}").map_err(|e| Failure::other(format!("cannot write stdout: {e}")))
    };
    write(&mut out, header)?;
    for row in rows {
        write(&mut out, &row)?;
    }
    out.flush()
        .map_err(|e| Failure::other(format!("cannot write stdout: {e}")))
}

/// Physics of one ray; see the issue text for the definition of each column.
/// Where a probe takes its transmittance from.
enum Source<'a> {
    Direct(DirectTransmittance<'a>),
    Tables(&'a TableSet),
}

impl TransmittanceSource for Source<'_> {
    fn to_top(&self, r: f64, mu: f64) -> DVec3 {
        match self {
            Source::Direct(d) => d.to_top(r, mu),
            Source::Tables(t) => t.transmittance_to_top(r, mu),
        }
    }
    fn optical_depth_to_top(&self, r: f64, mu: f64) -> DVec3 {
        match self {
            Source::Direct(d) => d.optical_depth_to_top(r, mu),
            Source::Tables(t) => t.optical_depth_to_top(r, mu),
        }
    }
}

/// What a probe row is computed from.
#[derive(Clone, Copy)]
enum Physics<'a> {
    /// Quadrature; the sky radiance from the tables (read with that mu_s interpolation).
    Direct(&'a TableSet, MuSBlend),
    /// The tables, a table set of one scattering order (its combined table is single
    /// Rayleigh), and how both are read in mu_s.
    Tables(&'a TableSet, &'a TableSet, MuSBlend),
    /// Quadrature; the sky radiance from the path tracer.
    Reference(&'a Reference),
}

fn probe_row(atm: &BandAtmosphere, physics: Physics, ray: &Ray) -> String {
    let shell = Shell::of(atm);
    let mu = mapping::clamp_cosine(ray.mu);
    let mu_s = mapping::clamp_cosine(ray.mu_s);
    // nu must be compatible with mu and mu_s (the angle between two directions whose
    // zenith angles are fixed lies in a range).
    let (nu_lo, nu_hi) = mapping::nu_range(mu, mu_s);
    let nu = mapping::clamp_cosine(ray.nu).clamp(nu_lo, nu_hi);
    // A camera inside the planet is clamped to the ground (inside `enter_atmosphere`).
    let r = ray.r_km.max(shell.bottom_radius_km);
    let ground = mapping::ray_intersects_ground(&shell, r, mu);
    let per_sun = |v: DVec3| {
        let e = atm.solar_irradiance;
        DVec3::new(
            if e.x > 0.0 { v.x / e.x } else { 0.0 },
            if e.y > 0.0 { v.y / e.y } else { 0.0 },
            if e.z > 0.0 { v.z / e.z } else { 0.0 },
        )
    };
    let source = match physics {
        Physics::Tables(tables, _, _) => Source::Tables(tables),
        _ => Source::Direct(DirectTransmittance::new(atm)),
    };
    let mut sky_stderr = None;
    let entry = mapping::enter_atmosphere(&shell, r, mu, mu_s, nu);
    let (transmittance, rayleigh, mie, sky) = match entry {
        None => (DVec3::ONE, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO),
        Some((r_a, mu_a, mu_s_a, _)) => {
            let transmittance = source.to_top(r_a, mu_a);
            let (rayleigh, mie) = match physics {
                Physics::Tables(_, single, blend) => {
                    single.scattering_with(r_a, mu_a, mu_s_a, nu, ground, blend)
                }
                _ => integrate::single_scattering_direct(
                    atm,
                    mapping::ScatteringParams::new(r_a, mu_a, mu_s_a, nu, ground),
                ),
            };
            let sky = match physics {
                Physics::Direct(tables, blend) | Physics::Tables(tables, _, blend) => {
                    let (scattering, single_mie) =
                        tables.scattering_with(r_a, mu_a, mu_s_a, nu, ground, blend);
                    scattering * rayleigh_phase(nu)
                        + single_mie * cornette_shanks_phase(atm.mie_phase_g, nu)
                }
                Physics::Reference(tracer) => {
                    let (view, sun) = integrate::view_and_sun_directions(mu_a, mu_s_a, nu);
                    let camera = DVec3::new(0.0, 0.0, r_a);
                    let e = tracer.radiance(camera, view, sun, &atm.wavelengths_nm);
                    sky_stderr = Some(DVec3::from_slice(&e.stderr));
                    DVec3::from_slice(&e.mean)
                }
            };
            (transmittance, rayleigh, mie, sky)
        }
    };
    let irradiance =
        integrate::direct_irradiance(&source, atm, mapping::clamp_radius(&shell, r), mu_s);
    let mut fields = vec![
        ray.r_km.to_string(),
        ray.mu.to_string(),
        ray.mu_s.to_string(),
        ray.nu.to_string(),
        (ground as u8).to_string(),
    ];
    for v in [
        transmittance,
        per_sun(rayleigh),
        per_sun(mie),
        per_sun(irradiance),
        per_sun(sky),
    ] {
        fields.extend(v.to_array().iter().map(|x| format!("{x:e}")));
    }
    if let Physics::Reference(_) = physics {
        let stderr = per_sun(sky_stderr.unwrap_or(DVec3::ZERO));
        fields.extend(stderr.to_array().iter().map(|x| format!("{x:e}")));
    }
    fields.join(",")
}

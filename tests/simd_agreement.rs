//! The SIMD (f32x8) mappings and table lookups against their scalar f64 twins, lane by lane.
//!
//! Every comparison feeds the scalar function the *same* f32 values the lanes hold (widened
//! to f64), so the differences measured are those of the f32 arithmetic alone, not of
//! rounding the inputs.
//!
//! Tolerances and where they come from:
//! * Coordinates: 2e-5 absolute (in [0, 1] units). The f32 twins are written so that no
//!   expression cancels (see `skyscatter::simd::mapping`): the remaining error is a few f32
//!   ulps (ε = 6e-8) of distances of the size of the radii (~6400 km), normalised by
//!   distance ranges of at least ~800 km (Earth, Mars), i.e. ~1e-6. This includes lanes
//!   within a few ulps of the horizon, where the naive f32 ground discriminant would give
//!   errors of sqrt(ε) ≈ 2.4e-4.
//! * `ray_intersects_ground`: lanes may disagree only where the f64 discriminant
//!   `(r·mu)² − (r² − bottom²)` is within 1e-12·r² of 0 (the compensated f32 discriminant's
//!   error is ~ε²·r² ≈ 1.5e-7 km² at Earth's radius).
//! * Distances (km): 1e-6·(|r| + top) for r at most top; for r far above the top, where the
//!   discriminant cancels in both versions, sqrt(8ε)·r.
//! * Table samples: 1e-4·|ref| + 1e-7·max|table|, against `Table4::sample` and
//!   `Table2::bilinear` on a precomputed Earth table (f32 and f16); `Table4::sample` at the
//!   lanes' own f32 texel position (`lane_coord`).

use glam::DVec3;
use skyscatter::atmosphere::Atmosphere;
use skyscatter::mapping::{self, ScatteringCoord, Shell, TableSizes};
use skyscatter::simd::lanes::full::{
    bilinear_x8, sample_scattering_table_x8, sample_scattering_x8, transmittance_to_top_x8,
    GatherTexel,
};
use skyscatter::simd::{self, ScatteringCoordX8, ShellX8};
use skyscatter::tables::{Precision, ScatteringTable, Table4, TableSet, Texel};
use skyscatter::testing::{SplitMix64, TablesFixture};
use std::time::Instant;
use wide::f32x8;

/// `x` moved by `k` f32 ulps.
fn ulps(x: f32, k: i32) -> f32 {
    if k == 0 || !x.is_finite() {
        return x;
    }
    let mut y = x;
    for _ in 0..k.abs() {
        y = if k > 0 { next_up(y) } else { -next_up(-y) };
    }
    y
}

fn next_up(x: f32) -> f32 {
    if x == 0.0 {
        return f32::from_bits(1);
    }
    let b = x.to_bits();
    f32::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
}

fn shells() -> Vec<(&'static str, Shell)> {
    ["earth", "mars"]
        .iter()
        .map(|name| (*name, Shell::of(&Atmosphere::preset(name).unwrap().rgb())))
        .collect()
}

/// Cosine of the horizon seen from radius r (rays just below it hit the ground).
fn horizon_mu(shell: &Shell, r: f64) -> f64 {
    let b = shell.bottom_radius_km;
    -((r - b) * (r + b)).max(0.0).sqrt() / r
}

/// A radius: mostly inside the shell, with the edges, near-edges and out-of-domain values.
fn radius(rng: &mut SplitMix64, s: &Shell) -> f32 {
    let (b, t) = (s.bottom_radius_km, s.top_radius_km);
    match rng.next_u64() % 16 {
        0 => b as f32,
        1 => t as f32,
        2 => ulps(b as f32, (rng.next_u64() % 64) as i32),
        3 => ulps(t as f32, -((rng.next_u64() % 64) as i32)),
        4 => rng.range(b, b + 0.01) as f32,
        5 => rng.pick(&[f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0]),
        6 => rng.range(b - 100.0, b) as f32,
        7 => rng.range(t, 1e5) as f32,
        _ => rng.range(b, t) as f32,
    }
}

/// A cosine: uniform, the edges, the horizon ± ulps (for radius r), and out-of-domain values.
fn cosine(rng: &mut SplitMix64, s: &Shell, r: f32) -> f32 {
    match rng.next_u64() % 16 {
        0 => rng.pick(&[-1.0, 1.0, 0.0, -0.0, 1e-30, -1e-30]),
        1 => rng.pick(&[f32::NAN, 1.5, -1.5, f32::INFINITY, f32::NEG_INFINITY]),
        2 => s.mu_s_min as f32,
        3..=6 => {
            let h = horizon_mu(s, r as f64) as f32;
            ulps(h, (rng.next_u64() % 17) as i32 - 8)
        }
        _ => rng.range(-1.0, 1.0) as f32,
    }
}

/// Largest error seen for one output, and where.
struct Worst {
    name: &'static str,
    tolerance: f64,
    max: f64,
    at: String,
    count: usize,
}

impl Worst {
    fn new(name: &'static str, tolerance: f64) -> Worst {
        Worst {
            name,
            tolerance,
            max: 0.0,
            at: String::new(),
            count: 0,
        }
    }
    /// Records `|got − want|` against a per-sample tolerance `tol` (reported relative to it).
    fn check(&mut self, got: f64, want: f64, tol: f64, at: impl FnOnce() -> String) {
        self.count += 1;
        assert!(
            got.is_finite(),
            "{}: non-finite {got} at {}",
            self.name,
            at()
        );
        let ratio = (got - want).abs() / tol;
        if ratio > self.max || ratio.is_nan() {
            self.max = ratio;
            self.at = format!("{} (got {got}, want {want}, tol {tol:.3e})", at());
        }
    }
    fn finish(&self) {
        println!(
            "{:<28} {:>8} samples, worst error {:.3} of tolerance {:.1e}  at {}",
            self.name, self.count, self.max, self.tolerance, self.at
        );
        assert!(
            self.max <= 1.0,
            "{}: error {:.3}× the tolerance at {}",
            self.name,
            self.max,
            self.at
        );
    }
}

fn lanes(x: f32x8) -> [f32; 8] {
    x.to_array()
}

const COORD_TOL: f64 = 2e-5;

#[test]
fn mappings_agree_with_scalar() {
    let sizes = TableSizes::default();
    let mut rng = SplitMix64::new(7);
    let mut w_t = [
        Worst::new("transmittance u", COORD_TOL),
        Worst::new("transmittance v", COORD_TOL),
    ];
    let mut w_s = [
        Worst::new("scattering u_r", COORD_TOL),
        Worst::new("scattering u_mu", COORD_TOL),
        Worst::new("scattering u_mu_s", COORD_TOL),
        Worst::new("scattering u_nu", COORD_TOL),
    ];
    let mut w_i = [
        Worst::new("irradiance u", COORD_TOL),
        Worst::new("irradiance v", COORD_TOL),
    ];
    let mut w_mu_s = Worst::new("scattering_u_mu_s", COORD_TOL);
    for (name, shell) in shells() {
        let sx = ShellX8::new(&shell);
        for _ in 0..40_000 {
            let mut r = [0f32; 8];
            let mut mu = [0f32; 8];
            let mut mu_s = [0f32; 8];
            let mut nu = [0f32; 8];
            let mut ground = [false; 8];
            for l in 0..8 {
                r[l] = radius(&mut rng, &shell);
                mu[l] = cosine(&mut rng, &shell, r[l]);
                mu_s[l] = cosine(&mut rng, &shell, r[l]);
                nu[l] = cosine(&mut rng, &shell, r[l]);
                // The scalar bit for the clamped ray, and 1 lane in 8 the wrong one.
                let rc = mapping::clamp_radius(&shell, r[l] as f64);
                ground[l] = mapping::ray_intersects_ground(&shell, rc, mu[l] as f64)
                    ^ (rng.next_u64() % 8 == 0);
            }
            let (rv, muv, mu_sv, nuv) = (
                f32x8::from(r),
                f32x8::from(mu),
                f32x8::from(mu_s),
                f32x8::from(nu),
            );
            let (tu, tv) = simd::transmittance_uv_x8(&sx, &sizes, rv, muv);
            let c = simd::scattering_coord_x8(
                &sx,
                &sizes,
                rv,
                muv,
                mu_sv,
                nuv,
                simd::mask_from_bools(ground),
            );
            let (iu, iv) = simd::irradiance_uv_x8(&sx, &sizes, rv, mu_sv);
            let ums = simd::scattering_u_mu_s_x8(&sx, &sizes, mu_sv);
            for l in 0..8 {
                let (r64, mu64, mu_s64, nu64) =
                    (r[l] as f64, mu[l] as f64, mu_s[l] as f64, nu[l] as f64);
                let at = || {
                    format!(
                        "{name} r={:e} mu={:e} mu_s={:e} nu={:e} ground={}",
                        r[l], mu[l], mu_s[l], nu[l], ground[l]
                    )
                };
                let (u, v) = mapping::transmittance_uv(&shell, &sizes, r64, mu64);
                w_t[0].check(lanes(tu)[l] as f64, u, COORD_TOL, at);
                w_t[1].check(lanes(tv)[l] as f64, v, COORD_TOL, at);
                let sc =
                    mapping::scattering_coord(&shell, &sizes, r64, mu64, mu_s64, nu64, ground[l]);
                let got = c.lane(l);
                w_s[0].check(got.u_r, sc.u_r, COORD_TOL, at);
                w_s[1].check(got.u_mu, sc.u_mu, COORD_TOL, at);
                w_s[2].check(got.u_mu_s, sc.u_mu_s, COORD_TOL, at);
                w_s[3].check(got.u_nu, sc.u_nu, COORD_TOL, at);
                for x in [got.u_r, got.u_mu, got.u_mu_s, got.u_nu] {
                    assert!((0.0..=1.0).contains(&x), "{x} out of [0, 1] at {}", at());
                }
                let (u, v) = mapping::irradiance_uv(&shell, &sizes, r64, mu_s64);
                w_i[0].check(lanes(iu)[l] as f64, u, COORD_TOL, at);
                w_i[1].check(lanes(iv)[l] as f64, v, COORD_TOL, at);
                let want = mapping::scattering_u_mu_s(&shell, &sizes, mu_s64);
                w_mu_s.check(lanes(ums)[l] as f64, want, COORD_TOL, at);
            }
        }
    }
    for w in w_t.iter().chain(&w_s).chain(&w_i).chain([&w_mu_s]) {
        w.finish();
    }
}

/// Rays within a few ulps of the horizon, both sides, from the ground to the top: the
/// ground half of u_mu takes the square root of a discriminant that vanishes there.
#[test]
fn horizon_lanes_agree_with_scalar() {
    let sizes = TableSizes::default();
    let mut w = Worst::new("u_mu at the horizon", COORD_TOL);
    let mut w_d = Worst::new("ground distance at horizon", 1.0);
    for (name, shell) in shells() {
        let sx = ShellX8::new(&shell);
        let (b, t) = (shell.bottom_radius_km, shell.top_radius_km);
        let mut radii: Vec<f32> = vec![b as f32, ulps(b as f32, 1), ulps(b as f32, 7)];
        radii.extend([1e-3, 0.1, 1.0, 10.0, 30.0].map(|h| (b + h) as f32));
        radii.extend([t as f32, ulps(t as f32, -1)]);
        for &r in &radii {
            let h = horizon_mu(&shell, r as f64) as f32;
            for k0 in (-40..40).step_by(8) {
                let mu: [f32; 8] = std::array::from_fn(|i| ulps(h, k0 + i as i32));
                for flip in [false, true] {
                    let ground: [bool; 8] = std::array::from_fn(|i| {
                        mapping::ray_intersects_ground(&shell, r as f64, mu[i] as f64) ^ flip
                    });
                    let c = simd::scattering_coord_x8(
                        &sx,
                        &sizes,
                        f32x8::splat(r),
                        f32x8::from(mu),
                        f32x8::splat(0.3),
                        f32x8::splat(0.1),
                        simd::mask_from_bools(ground),
                    );
                    let d = simd::distance_to_bottom_x8(&sx, f32x8::splat(r), f32x8::from(mu));
                    for l in 0..8 {
                        let at = || format!("{name} r={r:e} mu={:e} ground={}", mu[l], ground[l]);
                        let sc = mapping::scattering_coord(
                            &shell,
                            &sizes,
                            r as f64,
                            mu[l] as f64,
                            0.3,
                            0.1,
                            ground[l],
                        );
                        w.check(c.lane(l).u_mu, sc.u_mu, COORD_TOL, at);
                        let want = mapping::distance_to_bottom_atmosphere_boundary(
                            &shell,
                            r as f64,
                            mu[l] as f64,
                        );
                        // Near tangency the f64 distance itself is good to ~sqrt(ε64)·rho.
                        let tol = 1e-6 * (r as f64 + b) + 1e-7 * (r as f64);
                        w_d.check(lanes(d)[l] as f64, want, tol, at);
                    }
                }
            }
        }
    }
    w.finish();
    w_d.finish();
}

#[test]
fn ground_test_and_distances_agree_with_scalar() {
    let mut rng = SplitMix64::new(11);
    let mut disagreements = 0usize;
    let mut w_top = Worst::new("distance to top", 1.0);
    let mut w_bottom = Worst::new("distance to bottom", 1.0);
    let mut lanes_seen = 0usize;
    for (name, shell) in shells() {
        let sx = ShellX8::new(&shell);
        let (b, t) = (shell.bottom_radius_km, shell.top_radius_km);
        for _ in 0..40_000 {
            let r: [f32; 8] = std::array::from_fn(|_| radius(&mut rng, &shell));
            let mu: [f32; 8] = std::array::from_fn(|l| cosine(&mut rng, &shell, r[l]));
            let (rv, muv) = (f32x8::from(r), f32x8::from(mu));
            let g = simd::mask_to_bools(simd::ray_intersects_ground_x8(&sx, rv, muv));
            let d_top = lanes(simd::distance_to_top_x8(&sx, rv, muv));
            let d_bottom = lanes(simd::distance_to_bottom_x8(&sx, rv, muv));
            for l in 0..8 {
                lanes_seen += 1;
                let (r64, mu64) = (r[l] as f64, mu[l] as f64);
                let at = || format!("{name} r={:e} mu={:e}", r[l], mu[l]);
                let want = mapping::ray_intersects_ground(&shell, r64, mu64);
                if g[l] != want {
                    let disc = (r64 * mu64).powi(2) - (r64 - b) * (r64 + b);
                    assert!(
                        disc.abs() <= 1e-12 * r64 * r64,
                        "ground test differs at {} (discriminant {disc:e})",
                        at()
                    );
                    disagreements += 1;
                }
                // The distances are not clamped (nor are the scalar ones, which give inf or
                // NaN there): compared on the physical domain only.
                if !r64.is_finite() || r64 < 0.0 || mu64.abs() > 1.0 || mu64.is_nan() {
                    continue;
                }
                let tol = if r64 <= t {
                    1e-6 * (r64 + t)
                } else {
                    (8.0 * f32::EPSILON as f64).sqrt() * r64
                };
                let want = mapping::distance_to_top_atmosphere_boundary(&shell, r64, mu64);
                let want = if want.is_nan() { 0.0 } else { want };
                w_top.check(d_top[l] as f64, want, tol, at);
                let want = mapping::distance_to_bottom_atmosphere_boundary(&shell, r64, mu64);
                let want = if want.is_nan() { 0.0 } else { want };
                w_bottom.check(d_bottom[l] as f64, want, tol, at);
            }
        }
    }
    println!("ray_intersects_ground: {disagreements} of {lanes_seen} lanes differ (all at |disc| ≤ 1e-12 r²)");
    w_top.finish();
    w_bottom.finish();
}

/// `v` rounded to f32 and widened back (what the lanes hold).
fn f32_rounded(v: DVec3) -> DVec3 {
    v.as_vec3().as_dvec3()
}

/// Entry points from above the atmosphere (`AboveCameraX8::enter`) against
/// `mapping::enter_atmosphere` on the same f32 direction, zenith and sun (the scalar gets
/// them widened and renormalised in f64), from 1 km above the top to 10⁶ km, in random orientations, for rays
/// aimed at the planet: uniformly over the disc of the top sphere seen from the camera, and
/// within ±1e-5 in sin θ of the ground's and the top's limbs.
///
/// Tolerance. The lanes resolve the angle θ from the nadir to a few f32 ulps ε, so the
/// discriminant `disc = top² − r²·sin²θ` (`= (top·mu')²`) to
/// `δ = 8ε·r²·min(sin θ, |cos θ|) + 8ε·top²` (see the function's doc); the hit test may differ
/// only where `|disc| ≤ δ`, the entry cosine by `δ/(2·top·sqrt(disc)) + 2ε` and the sun
/// cosine there by that plus `8ε` (its `r·(mu_s − mu·nu)` term is `(r·sin θ)·O(ε)/top`).
#[test]
fn entry_points_from_above_agree_with_scalar() {
    use skyscatter::simd::mapping::AboveCameraX8;
    let eps = f32::EPSILON as f64;
    let mut rng = SplitMix64::new(13);
    let mut w_disc = Worst::new("entry discriminant", 1.0);
    let mut w_mu = Worst::new("entry mu", 1.0);
    let mut w_mu_s = Worst::new("entry mu_s", 1.0);
    let (mut hits, mut lanes_seen) = (0usize, 0usize);
    for (name, shell) in shells() {
        let (b, t) = (shell.bottom_radius_km, shell.top_radius_km);
        for altitude_km in [t - b + 1.0, 400.0, 2000.0, 40_000.0, 1e6] {
            let r = b + altitude_km;
            for _ in 0..2_000 {
                // The lanes hold the f32 vectors; the scalar gets them renormalised.
                let (zenith, sun) = (rng.direction(), rng.direction());
                let camera = AboveCameraX8::new(&shell, r, f32_rounded(zenith), f32_rounded(sun));
                let (zenith, sun) = (
                    f32_rounded(zenith).normalize(),
                    f32_rounded(sun).normalize(),
                );
                // An orthonormal frame around the nadir.
                let nadir = -zenith;
                let e1 = nadir.any_orthonormal_vector();
                let e2 = nadir.cross(e1);
                let dirs: [DVec3; 8] = std::array::from_fn(|_| {
                    let sin_theta = match rng.next_u64() % 4 {
                        0 => b / r + rng.range(-1e-5, 1e-5),
                        1 => t / r + rng.range(-1e-5, 1e-5),
                        _ => (t / r) * rng.unit().sqrt(),
                    }
                    .clamp(0.0, 1.0);
                    let cos_theta = (1.0 - sin_theta * sin_theta).sqrt();
                    let phi = rng.range(0.0, std::f64::consts::TAU);
                    let side = e1 * phi.cos() + e2 * phi.sin();
                    f32_rounded(nadir * cos_theta + side * sin_theta)
                });
                let lane = |axis: usize| f32x8::from(dirs.map(|d| d[axis] as f32));
                let (entry, _) = camera.enter(&simd::Vec3x8::new(lane(0), lane(1), lane(2)));
                let hit = simd::mask_to_bools(entry.hit);
                let (mu_lanes, mu_s_lanes) = (lanes(entry.mu), lanes(entry.mu_s));
                for l in 0..8 {
                    lanes_seen += 1;
                    let d = dirs[l].normalize();
                    let mu = zenith.dot(d);
                    let (mu_s, nu) = (zenith.dot(sun), sun.dot(d).clamp(-1.0, 1.0));
                    let want = mapping::enter_atmosphere(&shell, r, mu, mu_s, nu);
                    let disc = (r * mu).powi(2) - (r - t) * (r + t);
                    let sin_theta = d.cross(zenith).length();
                    let tol = 8.0 * eps * r * r * sin_theta.min(mu.abs()) + 8.0 * eps * t * t;
                    let at = || format!("{name} r={r} mu={mu:e} disc={disc:e} tol={tol:e}");
                    if hit[l] != want.is_some() {
                        assert!(disc.abs() <= tol, "hit test differs at {}", at());
                        continue;
                    }
                    let Some((_, mu_top, mu_s_top, _)) = want else {
                        assert_eq!((mu_lanes[l], mu_s_lanes[l]), (0.0, 0.0), "{}", at());
                        continue;
                    };
                    hits += 1;
                    let got_disc = (t * mu_lanes[l] as f64).powi(2);
                    w_disc.check(got_disc, disc.max(0.0), tol, at);
                    let cos_tol = tol / (2.0 * t * disc.max(tol).sqrt()) + 2.0 * eps;
                    w_mu.check(mu_lanes[l] as f64, mu_top, cos_tol, at);
                    w_mu_s.check(mu_s_lanes[l] as f64, mu_s_top, cos_tol + 8.0 * eps, at);
                }
            }
        }
    }
    println!("entry points: {hits} of {lanes_seen} lanes hit the atmosphere");
    assert!(
        hits * 2 > lanes_seen,
        "too few rays hit: {hits} of {lanes_seen}"
    );
    w_disc.finish();
    w_mu.finish();
    w_mu_s.finish();
}

/// Earth tables at half the default sizes, 2 orders, f32 (computed once for this binary).
const TABLES: TablesFixture = TablesFixture::earth(0.5, 2, Precision::F32);

/// The f32 tables and their f16 conversion.
fn tables() -> (&'static TableSet, &'static TableSet) {
    (&TABLES.shared().1, &TABLES.shared_as(Precision::F16).1)
}

fn table_max<T: Texel>(t: &Table4<T>) -> f64 {
    let unscale = t.unscale();
    t.data
        .iter()
        .map(|x| x.to_f32() as f64 * unscale)
        .fold(0.0, |m, x| m.max(x.abs()))
}

/// A table coordinate: uniform, texel centres and boundaries, the ends, and out of range.
fn table_coord(rng: &mut SplitMix64, n: usize) -> f32 {
    let n = n as f64;
    match rng.next_u64() % 10 {
        0 => rng.pick(&[
            0.0,
            1.0,
            -0.25,
            1.25,
            f32::NAN,
            f32::INFINITY,
            -f32::INFINITY,
        ]),
        1 => (((rng.next_u64() % n as u64) as f64 + 0.5) / n) as f32,
        2 => ((rng.next_u64() % (n as u64 + 1)) as f64 / n) as f32,
        3 => ((rng.next_u64() % n as u64) as f64 / (n - 1.0)) as f32,
        _ => rng.unit() as f32,
    }
}

/// The coordinate whose texel position in f64 is the one the lanes compute for `u` on an
/// axis of `n` texels, `x = fl32(u·n − 0.5)` (`lanes::axis_x8`, one fused rounding): the
/// scalar twin then interpolates at the lanes' own position, so the comparison measures the
/// interpolation's arithmetic, not the rounding of the position (half an ulp of x, up to
/// 2⁻¹⁹ texel at 48 texels, times the step between two texels, which across the ground/sky
/// halves of the mu axis can be as large as the table's maximum).
fn lane_coord(u: f64, n: usize) -> f64 {
    let x = (u as f32).mul_add(n as f32, -0.5);
    (x as f64 + 0.5) / n as f64
}

/// [`lane_coord`] on the nu axis, whose position is `x = fl32(u_nu·(n − 1))`
/// (`lanes::nu_axis_x8`).
fn lane_coord_nu(u: f64, n: usize) -> f64 {
    ((u as f32) * (n - 1) as f32) as f64 / (n - 1) as f64
}

fn check_scattering_table<T: GatherTexel>(label: &'static str, table: &Table4<T>) {
    let mut rng = SplitMix64::new(3);
    let max = table_max(table);
    let mut w = Worst::new(label, 1e-4);
    for _ in 0..50_000 {
        let c: [ScatteringCoord; 8] = std::array::from_fn(|_| ScatteringCoord {
            u_r: table_coord(&mut rng, table.n_r) as f64,
            u_mu: table_coord(&mut rng, table.n_mu) as f64,
            u_mu_s: table_coord(&mut rng, table.n_mu_s) as f64,
            u_nu: table_coord(&mut rng, table.n_nu) as f64,
        });
        let cx = ScatteringCoordX8::from_lanes(&c);
        let got = sample_scattering_x8(table, &cx).to_array();
        for (l, cl) in c.iter().enumerate() {
            let at_lane_position = ScatteringCoord {
                u_r: lane_coord(cl.u_r, table.n_r),
                u_mu: lane_coord(cl.u_mu, table.n_mu),
                u_mu_s: lane_coord(cl.u_mu_s, table.n_mu_s),
                u_nu: lane_coord_nu(cl.u_nu, table.n_nu),
            };
            let want = table.sample(at_lane_position).to_array();
            for ch in 0..3 {
                let tol = 1e-4 * want[ch].abs() + 1e-7 * max;
                w.check(got[ch].to_array()[l] as f64, want[ch], tol, || {
                    format!("{cl:?} channel {ch}")
                });
            }
        }
    }
    w.finish();
}

#[test]
fn scattering_samples_agree_f32_and_f16() {
    let (f32_set, f16_set) = tables();
    for set in [f32_set, f16_set] {
        for (which, t) in [
            ("scattering", &set.scattering),
            ("single Mie", &set.single_mie_scattering),
        ] {
            match t {
                ScatteringTable::F32(t) => check_scattering_table(
                    if which == "scattering" {
                        "f32 scattering"
                    } else {
                        "f32 single Mie"
                    },
                    t,
                ),
                ScatteringTable::F16(t) => check_scattering_table(
                    if which == "scattering" {
                        "f16 scattering"
                    } else {
                        "f16 single Mie"
                    },
                    t,
                ),
            }
        }
    }
}

#[test]
fn transmittance_and_irradiance_samples_agree() {
    let (set, _) = tables();
    let sx = ShellX8::new(&set.shell);
    let mut rng = SplitMix64::new(5);
    for (label, table) in [
        ("transmittance sample", set.transmittance.transmittance()),
        ("optical depth sample", set.transmittance.optical_depth()),
        ("irradiance sample", &set.irradiance),
    ] {
        let max = table
            .data
            .iter()
            .fold(0.0f64, |m, &x| m.max((x as f64).abs()));
        let mut w = Worst::new(label, 1e-4);
        for _ in 0..50_000 {
            let u: [f32; 8] = std::array::from_fn(|_| table_coord(&mut rng, table.width));
            let v: [f32; 8] = std::array::from_fn(|_| table_coord(&mut rng, table.height));
            let got = bilinear_x8(table, f32x8::from(u), f32x8::from(v)).to_array();
            for l in 0..8 {
                let want = table.bilinear(u[l] as f64, v[l] as f64).to_array();
                for ch in 0..3 {
                    let tol = 1e-4 * want[ch].abs() + 1e-7 * max;
                    w.check(got[ch].to_array()[l] as f64, want[ch], tol, || {
                        format!("u={} v={} channel {ch}", u[l], v[l])
                    });
                }
            }
        }
        w.finish();
    }
    // The whole transmittance path, physical (r, mu) in: mapping then sample.
    let mut w = Worst::new("transmittance_to_top", 1.0);
    let shell = set.shell;
    for _ in 0..20_000 {
        let r: [f32; 8] = std::array::from_fn(|_| radius(&mut rng, &shell));
        let mu: [f32; 8] = std::array::from_fn(|l| cosine(&mut rng, &shell, r[l]));
        let got = transmittance_to_top_x8(
            &sx,
            &set.sizes,
            &set.transmittance,
            f32x8::from(r),
            f32x8::from(mu),
        )
        .to_array();
        for l in 0..8 {
            let want = set
                .transmittance_to_top(r[l] as f64, mu[l] as f64)
                .to_array();
            for ch in 0..3 {
                // Coordinate error 2e-5 times the largest texel-to-texel slope (≤ 1 per
                // texel for a transmittance in [0, 1], × 256 texels per unit).
                let tol = 1e-4 * want[ch] + 2e-5 * 256.0;
                w.check(got[ch].to_array()[l] as f64, want[ch], tol, || {
                    format!("r={:e} mu={:e}", r[l], mu[l])
                });
            }
        }
    }
    w.finish();
}

/// Throughput of the scalar and SIMD scattering lookups, printed (not asserted); meaningful
/// in a release build: `cargo test --release --test simd_agreement -- --nocapture throughput`.
#[test]
fn throughput_scalar_vs_simd() {
    const N: usize = 1 << 20;
    let (f32_set, f16_set) = tables();
    let shell = f32_set.shell;
    let sizes = f32_set.sizes;
    let sx = ShellX8::new(&shell);
    let mut rng = SplitMix64::new(99);
    // Physical parameters of 1M random samples inside the shell.
    let mut params: Vec<[f32; 4]> = Vec::with_capacity(N);
    let mut ground: Vec<bool> = Vec::with_capacity(N);
    for _ in 0..N {
        let r = rng.range(shell.bottom_radius_km, shell.top_radius_km) as f32;
        let mu = rng.range(-1.0, 1.0) as f32;
        let mu_s = rng.range(-0.3, 1.0) as f32;
        let nu = rng.range(-1.0, 1.0) as f32;
        params.push([r, mu, mu_s, nu]);
        ground.push(mapping::ray_intersects_ground(&shell, r as f64, mu as f64));
    }
    let coords: Vec<ScatteringCoord> = params
        .iter()
        .zip(&ground)
        .map(|(p, &g)| {
            mapping::scattering_coord(
                &shell,
                &sizes,
                p[0] as f64,
                p[1] as f64,
                p[2] as f64,
                p[3] as f64,
                g,
            )
        })
        .collect();
    let packets: Vec<(f32x8, f32x8, f32x8, f32x8, f32x8)> = params
        .chunks_exact(8)
        .zip(ground.chunks_exact(8))
        .map(|(p, g)| {
            let col = |k: usize| f32x8::from(std::array::from_fn::<f32, 8, _>(|i| p[i][k]));
            let g: [bool; 8] = std::array::from_fn(|i| g[i]);
            (col(0), col(1), col(2), col(3), simd::mask_from_bools(g))
        })
        .collect();
    let coord_packets: Vec<ScatteringCoordX8> = coords
        .chunks_exact(8)
        .map(|c| ScatteringCoordX8::from_lanes(&std::array::from_fn(|i| c[i])))
        .collect();

    let time = |f: &dyn Fn() -> f64| {
        // Best of 3 runs (the first also warms the caches).
        (0..3)
            .map(|_| {
                let t0 = Instant::now();
                std::hint::black_box(f());
                t0.elapsed().as_secs_f64() * 1e9 / N as f64
            })
            .fold(f64::INFINITY, f64::min)
    };
    println!(
        "throughput, {N} samples, {} build; ns/sample (best of 3):",
        if cfg!(debug_assertions) {
            "debug (not representative)"
        } else {
            "release"
        }
    );
    println!(
        "{:<5} {:>16} {:>16} {:>6} | {:>14} {:>14} {:>6}",
        "", "TableSet::scat.", "coord_x8+2×x8", "ratio", "Table4::sample", "sample_x8", "ratio"
    );
    for set in [f32_set, f16_set] {
        let scalar_full = time(&|| {
            let mut acc = 0.0;
            for (p, &g) in params.iter().zip(&ground) {
                let (a, b) = set.scattering(p[0] as f64, p[1] as f64, p[2] as f64, p[3] as f64, g);
                acc += a.x + b.z;
            }
            acc
        });
        let simd_full = time(&|| {
            let mut acc = f32x8::ZERO;
            for &(r, mu, mu_s, nu, g) in &packets {
                let c = simd::scattering_coord_x8(&sx, &sizes, r, mu, mu_s, nu, g);
                let a = sample_scattering_table_x8(&set.scattering, &c);
                let b = sample_scattering_table_x8(&set.single_mie_scattering, &c);
                acc += a.x + b.z;
            }
            acc.reduce_add() as f64
        });
        let scalar_sample = time(&|| {
            let mut acc = 0.0;
            for c in &coords {
                acc += set.scattering.sample(*c).x;
            }
            acc
        });
        let simd_sample = time(&|| {
            let mut acc = f32x8::ZERO;
            for c in &coord_packets {
                acc += sample_scattering_table_x8(&set.scattering, c).x;
            }
            acc.reduce_add() as f64
        });
        println!(
            "{:<5} {:>16.2} {:>16.2} {:>6.2} | {:>14.2} {:>14.2} {:>6.2}",
            set.precision().to_string(),
            scalar_full,
            simd_full,
            scalar_full / simd_full,
            scalar_sample,
            simd_sample,
            scalar_sample / simd_sample
        );
    }
}

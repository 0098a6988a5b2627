//! Property tests of `skyscatter::mapping` (docs/ARCHITECTURE.md, § Mappings): round trips,
//! ranges, monotonicity, texel-centre parameters and the ground-intersection predicate.
//!
//! Every property runs over five shells (Earth, a tiny planet, a 1 km thin shell, a 500 km
//! thick one, Earth with mu_s_min = cos 120°) and four table sizes (default, `scaled(0.25)`,
//! an odd custom size, the minimal sizes), with generators that mix exact edge values (r at
//! bottom/top and a few ulps inside, mu = ±1, the horizon and a few ulps either side, mu_s_min
//! and a few ulps either side, ±1) with uniform and log-spaced ranges. Tolerances are derived
//! from the f64 conditioning of each formula and documented where they are defined; the
//! observed errors quoted there come from 300 000-case runs (`MAPPING_PROPS_CASES=300000`).

use proptest::prelude::*;
use skyscatter::mapping::*;

// ---------------------------------------------------------------------------------------------
// Fixtures
// ---------------------------------------------------------------------------------------------

/// (bottom km, top km, sun zenith angle of mu_s_min in degrees).
const SHELLS: [(f64, f64, f64); 5] = [
    (6360.0, 6420.0, 102.0), // Earth
    (400.0, 460.0, 102.0),   // tiny planet
    (6360.0, 6361.0, 102.0), // thin shell
    (6360.0, 6860.0, 102.0), // thick shell
    (6360.0, 6420.0, 120.0), // Earth, mu_s_min = cos 120°
];

fn shell(i: usize) -> Shell {
    let (b, t, deg) = SHELLS[i];
    Shell::new(b, t, deg.to_radians().cos())
}

fn sizes(i: usize) -> TableSizes {
    match i {
        0 => TableSizes::default(),
        1 => TableSizes::default().scaled(0.25),
        // Odd everywhere it may be (scattering_mu must be even; its half is odd).
        2 => TableSizes {
            transmittance_mu: 63,
            transmittance_r: 17,
            scattering_r: 9,
            scattering_mu: 34,
            scattering_mu_s: 7,
            scattering_nu: 3,
            irradiance_mu_s: 15,
            irradiance_r: 5,
        },
        // The smallest sizes `TableSizes::validate` accepts.
        _ => TableSizes {
            transmittance_mu: 2,
            transmittance_r: 2,
            scattering_r: 2,
            scattering_mu: 4,
            scattering_mu_s: 2,
            scattering_nu: 2,
            irradiance_mu_s: 2,
            irradiance_r: 2,
        },
    }
}

const N_SIZES: usize = 4;

/// 2000 cases per property (the whole file runs in well under a second in release);
/// `MAPPING_PROPS_CASES=n` overrides it for a deeper run.
fn config() -> ProptestConfig {
    let cases = std::env::var("MAPPING_PROPS_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    ProptestConfig {
        cases,
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Floating-point helpers
// ---------------------------------------------------------------------------------------------

fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        x
    } else if x == 0.0 {
        f64::from_bits(1)
    } else if x > 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        f64::from_bits(x.to_bits() - 1)
    }
}

fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

/// `x` moved by `k` ulps (towards +inf for k > 0).
fn ulps(x: f64, k: i32) -> f64 {
    let mut y = x;
    for _ in 0..k.unsigned_abs() {
        y = if k > 0 { next_up(y) } else { next_down(y) };
    }
    y
}

/// The horizon cosine as the brief writes it: `-sqrt(1 - (bottom/r)²)`.
fn horizon_mu(s: &Shell, r: f64) -> f64 {
    let q = s.bottom_radius_km / r;
    -(1.0 - q * q).max(0.0).sqrt()
}

/// The constant A of the mu_s mapping, computed independently of `Shell`'s cached copy:
/// the distance from the ground to the top along mu_s_min, normalised into [top − bottom, H].
fn mu_s_min_unit_distance(s: &Shell) -> f64 {
    let (b, t, h) = (s.bottom_radius_km, s.top_radius_km, s.horizon_distance_km);
    let m = s.mu_s_min;
    let d = -b * m + (b * b * (m * m - 1.0) + t * t).sqrt();
    (d - (t - b)) / (h - (t - b))
}

fn rho_of(s: &Shell, r: f64) -> f64 {
    (r * r - s.bottom_radius_km * s.bottom_radius_km)
        .max(0.0)
        .sqrt()
}

// ---------------------------------------------------------------------------------------------
// Generators (edge values mixed with uniform ranges)
// ---------------------------------------------------------------------------------------------

fn shell_and_sizes() -> impl Strategy<Value = (Shell, TableSizes)> {
    (0..SHELLS.len(), 0..N_SIZES).prop_map(|(i, j)| (shell(i), sizes(j)))
}

/// r in [bottom, top], with bottom and top exactly, a few ulps inside, and log-spaced
/// distances from either boundary.
fn radius(s: Shell) -> impl Strategy<Value = f64> {
    let (b, t) = (s.bottom_radius_km, s.top_radius_km);
    prop_oneof![
        3 => Just(b),
        3 => Just(t),
        1 => (1..8i32).prop_map(move |k| ulps(b, k)),
        1 => (1..8i32).prop_map(move |k| ulps(t, -k)),
        1 => (-14.0..0.0f64).prop_map(move |e| (b + 10f64.powf(e) * (t - b)).min(t)),
        1 => (-14.0..0.0f64).prop_map(move |e| (t - 10f64.powf(e) * (t - b)).max(b)),
        5 => b..=t,
    ]
}

/// mu in [-1, 1], with ±1, 0, the horizon at r (two ways of computing it) and a few ulps
/// either side of it, and log-spaced distances from ±1 and from the horizon.
fn view_cosine(s: Shell, r: f64) -> impl Strategy<Value = f64> {
    let mu_h = horizon_mu(&s, r);
    let mu_h2 = -rho_of(&s, r) / r;
    prop_oneof![
        2 => Just(-1.0),
        2 => Just(1.0),
        1 => Just(0.0),
        1 => Just(-0.0),
        3 => Just(mu_h),
        1 => Just(mu_h2),
        4 => (-6..=6i32).prop_map(move |k| ulps(mu_h, k)),
        2 => (-15.0..-1.0f64, any::<bool>()).prop_map(move |(e, above)| {
            let step = 10f64.powf(e);
            (if above { mu_h + step } else { mu_h - step }).clamp(-1.0, 1.0)
        }),
        1 => (-15.0..-1.0f64).prop_map(|e| 1.0 - 10f64.powf(e)),
        1 => (-15.0..-1.0f64).prop_map(|e| -1.0 + 10f64.powf(e)),
        6 => -1.0..=1.0f64,
    ]
}

/// mu_s in [-1, 1], with mu_s_min exactly and a few ulps either side, ±1, 0.
fn sun_cosine(s: Shell) -> impl Strategy<Value = f64> {
    let m = s.mu_s_min;
    prop_oneof![
        3 => Just(m),
        2 => (-4..=4i32).prop_map(move |k| ulps(m, k)),
        2 => Just(1.0),
        2 => Just(-1.0),
        1 => Just(0.0),
        1 => (-15.0..-1.0f64).prop_map(|e| 1.0 - 10f64.powf(e)),
        4 => m..=1.0,
        2 => -1.0..=m,
    ]
}

fn nu_cosine() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(-1.0),
        1 => Just(1.0),
        1 => Just(0.0),
        4 => -1.0..=1.0f64,
    ]
}

/// A texture coordinate in the texel-centre range [0.5/n, 1 - 0.5/n], ends included.
fn centre_coord(n: usize) -> impl Strategy<Value = f64> {
    let lo = 0.5 / n as f64;
    let hi = 1.0 - lo;
    prop_oneof![
        1 => Just(lo),
        1 => Just(hi),
        1 => (0..n).prop_map(move |i| (i as f64 + 0.5) / n as f64),
        4 => lo..=hi,
    ]
}

/// (shell, sizes, r, mu)
fn r_mu_sample() -> impl Strategy<Value = (Shell, TableSizes, f64, f64)> {
    shell_and_sizes()
        .prop_flat_map(|(s, z)| (Just(s), Just(z), radius(s)))
        .prop_flat_map(|(s, z, r)| (Just(s), Just(z), Just(r), view_cosine(s, r)))
}

/// (shell, sizes, r, mu, mu_s, nu)
#[allow(clippy::type_complexity)]
fn scattering_sample() -> impl Strategy<Value = (Shell, TableSizes, f64, f64, f64, f64)> {
    r_mu_sample().prop_flat_map(|(s, z, r, mu)| {
        (
            Just(s),
            Just(z),
            Just(r),
            Just(mu),
            sun_cosine(s),
            nu_cosine(),
        )
    })
}

// ---------------------------------------------------------------------------------------------
// Tolerances
// ---------------------------------------------------------------------------------------------

const EPS: f64 = f64::EPSILON;

/// Radius round trips, relative to `top`. `r = sqrt(rho² + bottom²)` with `rho = H·x` is well
/// conditioned (|∂r/∂rho| = rho/r ≤ 1), so only a few ulps of r are lost: observed ≤ 1.4e-16·top.
/// 1e-13·top (0.6 µm on Earth) leaves a margin of ~700.
const TOL_R_REL: f64 = 1e-13;

/// Distances to a boundary, in km, for a ray whose discriminant root is `root`:
/// 4 × [`root_noise`]. The distance is `−r·mu ± sqrt(disc)` with disc a difference of O(top²)
/// terms; its f64 evaluation is good to ≈ ulp(top²)/root — tiny for most rays, but next to a
/// tangent (the horizon for ground rays, a horizontal ray at the top for sky rays) the square
/// root turns the few-ulp error of disc into up to ≈ sqrt(8 ulp(top²)) ≈ 2.4e-4 km on Earth,
/// so the tolerance is at most 9.8e-4 km = 1.5e-7·top there. A round trip (mu → d → mu' and
/// back) adds the rounding of mu' times |∂d/∂mu| = r·d/root, which has the same 1/root form.
/// Observed: the error is ≤ 0.5 × root_noise (scattering) and ≤ 0.15 × (transmittance) over
/// 300 000 cases; 4× leaves a margin of 8.
///
/// Why d and not mu: d is the quantity `u` linearises, so comparing d checks exactly what
/// the table stores; mu is ill-conditioned where ∂d/∂mu → 0 (close to the ground, every mu in
/// [−1, horizon] maps into a tiny range of ground distances) and not recoverable at all at
/// r = top for mu ≥ 0, where every such ray has d = 0.
fn tol_distance(s: &Shell, root: f64) -> f64 {
    4.0 * root_noise(s.top_radius_km, root)
}

/// Rounding noise (km) of a distance `−r·mu ± sqrt(disc)` computed in f64, where `disc` is a
/// sum of terms of magnitude ≤ scale² (scale = top): disc carries ≲ 8 ulp(scale²) of error,
/// i.e. δsqrt ≈ 8 ulp(scale²)/(2·root), at most sqrt(8 ulp(scale²)) at a tangent (root → 0),
/// plus ≲ 8 ulp(scale) from the final sum.
fn root_noise(scale: f64, root: f64) -> f64 {
    let e = 8.0 * ulp(scale * scale);
    let sqrt_part = if root > 0.0 {
        (e / root).min(e.sqrt())
    } else {
        e.sqrt()
    };
    sqrt_part + 8.0 * ulp(scale)
}

/// The root `sqrt(r²(mu² − 1) + top²)` of the distance to the top (0 if disc < 0).
fn top_root(s: &Shell, r: f64, mu: f64) -> f64 {
    let t = s.top_radius_km;
    (r * r * (mu * mu - 1.0) + t * t).max(0.0).sqrt()
}

/// The root of the distance the scattering u_mu encodes, in the code's form:
/// `sqrt((r·mu)² − r² + b²)` for ground rays, `sqrt((r·mu)² − r² + b² + H²)` otherwise.
fn nearest_root(s: &Shell, r: f64, mu: f64, ground: bool) -> f64 {
    let b = s.bottom_radius_km;
    let h2 = if ground {
        0.0
    } else {
        s.horizon_distance_km * s.horizon_distance_km
    };
    ((r * mu) * (r * mu) - r * r + b * b + h2).max(0.0).sqrt()
}

/// Coordinate round trips, in texels (the brief's 1e-6 texel), before the conditioning terms
/// added by [`rho_quantum`] and [`tol_distance`] where they apply (documented at each use).
const TOL_TEXEL: f64 = 1e-6;

/// `nu ↔ u_nu` is `(nu + 1)/2` and `2u − 1`: two roundings each.
const TOL_NU: f64 = 4.0 * EPS;

/// Band of the ground discriminant, relative to r², inside which rounding may put a ray on
/// either side of the horizon: disc carries a few ulps of r² of error (≈ 2.2e-16·r² each);
/// observed |disc| ≤ 3.1e-16·r² for the rays that change side in a round trip.
const DISC_BAND_REL: f64 = 1e-14;

/// mu_s round trip. mu_s is recovered from the distance to the top at the ground,
/// `d = −b·mu_s + sqrt(b²mu_s² + H²)`; near mu_s = 1, |∂d/∂mu_s| ≈ b(t − b)/t, so the few-ulp
/// error of d (≈ eps·b, from the cancellation of `−b·mu_s` against the root) becomes
/// ≈ eps·t/(t − b) in mu_s: 1.4e-12 for the thin shell (observed 1.3e-12). 64·eps·t/(t − b).
fn tol_mu_s(s: &Shell) -> f64 {
    64.0 * EPS * (s.top_radius_km / (s.top_radius_km - s.bottom_radius_km)).max(1.0)
}

fn ulp(x: f64) -> f64 {
    let a = x.abs();
    next_up(a) - a
}

/// Error of `rho = sqrt(r² − bottom²)` caused by r being an f64 (and r² − b² being evaluated
/// in f64): δ(rho²) ≈ 4 ulp(r²), so δrho ≈ min(δ(rho²)/rho, sqrt(δ(rho²))). Near the ground
/// this is large — the smallest r above `bottom` already has rho ≈ 1.1e-4 km on Earth — so
/// coordinates linear in rho (u_r, transmittance v) cannot round-trip better than this.
fn rho_quantum(r: f64, rho: f64) -> f64 {
    let d_rho2 = 4.0 * ulp(r * r);
    if rho > 0.0 {
        (d_rho2 / rho).min(d_rho2.sqrt())
    } else {
        d_rho2.sqrt()
    }
}

/// `r²(mu² − 1) + bottom²` in the well-conditioned form `(b − r·s)(b + r·s)`,
/// `s = sqrt((1 − mu)(1 + mu))`: positive for rays whose closest approach is below the ground.
fn ground_discriminant(s: &Shell, r: f64, mu: f64) -> f64 {
    let sin = ((1.0 - mu) * (1.0 + mu)).max(0.0).sqrt();
    let b = s.bottom_radius_km;
    (b - r * sin) * (b + r * sin)
}

/// The ground discriminant exactly as the mapping computes it.
fn code_discriminant(s: &Shell, r: f64, mu: f64) -> f64 {
    r * r * (mu * mu - 1.0) + s.bottom_radius_km * s.bottom_radius_km
}

// ---------------------------------------------------------------------------------------------
// More generators
// ---------------------------------------------------------------------------------------------

/// Any finite f64: every exponent, both signs, zeros, subnormals, and dense ordinary ranges.
fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64 as f;
    prop_oneof![
        3 => f::POSITIVE | f::NEGATIVE | f::NORMAL | f::SUBNORMAL | f::ZERO,
        2 => -1e9..1e9f64,
        2 => -2.0..2.0f64,
        1 => Just(0.0),
        1 => Just(-0.0),
        1 => Just(f64::MAX),
        1 => Just(f64::MIN),
        1 => Just(f64::MIN_POSITIVE),
    ]
}

/// A radius anywhere: 0 to 1e9 km, below the ground, or any finite f64.
fn any_radius() -> impl Strategy<Value = f64> {
    prop_oneof![
        2 => 0.0..1e9f64,
        2 => 0.0..7000.0f64,
        2 => finite(),
    ]
}

/// Mostly non-finite: NaN, ±inf, with some finite values mixed in.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        2 => Just(f64::NAN),
        1 => Just(-f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        2 => finite(),
    ]
}

/// A sorted pair from four draws of a value strategy: two independent values, a value and a
/// few ulps above it, or a value and a log-spaced step above it.
fn sorted_pair<S: Strategy<Value = f64>>(
    a: S,
    b: S,
    c: S,
    d: S,
) -> impl Strategy<Value = (f64, f64)> {
    prop_oneof![
        2 => (a, b),
        1 => (c, 1..64i32).prop_map(|(x, k)| (x, ulps(x, k))),
        1 => (d, -16.0..0.0f64).prop_map(|(x, e)| (x, x + 10f64.powf(e) * x.abs().max(1.0))),
    ]
    .prop_map(|(x, y)| if x <= y { (x, y) } else { (y, x) })
}

/// A texture coordinate in the texel-centre range, including log-spaced offsets from its ends.
fn centre_coord_edgy(n: usize) -> impl Strategy<Value = f64> {
    let lo = 0.5 / n as f64;
    let hi = 1.0 - lo;
    prop_oneof![
        4 => centre_coord(n),
        1 => (-15.0..-1.0f64).prop_map(move |e| (lo + 10f64.powf(e)).min(hi)),
        1 => (-15.0..-1.0f64).prop_map(move |e| (hi - 10f64.powf(e)).max(lo)),
    ]
}

fn in_unit(x: f64) -> bool {
    (0.0..=1.0).contains(&x)
}

fn cosine_ok(x: f64) -> bool {
    (-1.0..=1.0).contains(&x)
}

fn radius_ok(s: &Shell, r: f64) -> bool {
    r >= s.bottom_radius_km && r <= s.top_radius_km
}

// ---------------------------------------------------------------------------------------------
// 1. Round trips
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config())]

    /// Transmittance (r, mu) → (u, v) → (r', mu') over the whole domain, edges included.
    ///
    /// * |r − r'| ≤ TOL_R_REL·top (see [`TOL_R_REL`]).
    /// * mu is compared through the distance to the top boundary, which is what u encodes:
    ///   |d(r', mu') − d_expected| ≤ [`tol_distance`] (root: the smaller of the two rays'),
    ///   where d_expected is d(r, mu) clamped to the horizon distance rho + H, because rays below the horizon are
    ///   outside the table's domain and clamp onto the horizon.
    /// * (r', mu') never hits the ground, except inside the rounding band of the horizon
    ///   ([`DISC_BAND_REL`]).
    #[test]
    fn transmittance_round_trip((s, z, r, mu) in r_mu_sample()) {
        let (u, v) = transmittance_uv(&s, &z, r, mu);
        let (r2, mu2) = transmittance_r_mu(&s, &z, u, v);
        prop_assert!((r - r2).abs() <= TOL_R_REL * s.top_radius_km, "r {r} -> {r2}");
        let d_expected = distance_to_top_atmosphere_boundary(&s, r, mu)
            .min(rho_of(&s, r) + s.horizon_distance_km);
        let d2 = distance_to_top_atmosphere_boundary(&s, r2, mu2);
        let tol = tol_distance(&s, top_root(&s, r, mu).min(top_root(&s, r2, mu2)));
        prop_assert!(
            (d_expected - d2).abs() <= tol,
            "d {d_expected} -> {d2} (mu {mu} -> {mu2}, r {r} -> {r2}, uv {u} {v})"
        );
        prop_assert!(
            !ray_intersects_ground(&s, r2, mu2)
                || code_discriminant(&s, r2, mu2).abs() <= DISC_BAND_REL * r2 * r2,
            "(r', mu') = ({r2}, {mu2}) hits the ground"
        );
    }

    /// Transmittance (u, v) → (r, mu) → (u', v') for (u, v) in the texel-centre range.
    ///
    /// Tolerance, in texels: TOL_TEXEL plus the conditioning of the way back. v is linear in
    /// rho, whose f64 resolution near the ground is [`rho_quantum`], so
    /// n_r·|δv| ≤ TOL_TEXEL + (n_r − 1)·2·rho_quantum/H. u is linear in d over
    /// [top − r, rho + H], so n_mu·|δu| ≤ TOL_TEXEL + (n_mu − 1)·(tol_distance + 2·rho_quantum)/range.
    #[test]
    fn transmittance_reverse_round_trip(
        (s, z, u, v) in shell_and_sizes().prop_flat_map(|(s, z)| {
            (Just(s), Just(z), centre_coord_edgy(z.transmittance_mu),
             centre_coord_edgy(z.transmittance_r))
        })
    ) {
        let (r, mu) = transmittance_r_mu(&s, &z, u, v);
        let (u2, v2) = transmittance_uv(&s, &z, r, mu);
        let (n_mu, n_r) = (z.transmittance_mu as f64, z.transmittance_r as f64);
        let h = s.horizon_distance_km;
        let rho = h * unit_range_from_texcoord(v, z.transmittance_r);
        let rq = rho_quantum(r, rho);
        let tol_v = TOL_TEXEL + (n_r - 1.0) * 2.0 * rq / h;
        prop_assert!((v2 - v).abs() * n_r <= tol_v, "v {v} -> {v2} (r {r}), tol {tol_v} texel");
        let range = rho + h - (s.top_radius_km - r);
        let tol_d = tol_distance(&s, top_root(&s, r, mu));
        let tol_u = TOL_TEXEL + (n_mu - 1.0) * (tol_d + 2.0 * rq) / range;
        prop_assert!(
            (u2 - u).abs() * n_mu <= tol_u,
            "u {u} -> {u2} (r {r}, mu {mu}), error {} texel, tol {tol_u} texel",
            (u2 - u).abs() * n_mu
        );
    }

    /// Scattering (r, mu, mu_s, nu, ground = ray_intersects_ground(r, mu)) → coord → params.
    ///
    /// * The ground bit always survives, bit-identical (u_mu < 0.5 encodes it, and the two
    ///   halves never reach 0.5). (r', mu') itself may fall on the other side of the horizon
    ///   only inside the rounding band [`DISC_BAND_REL`].
    /// * |r − r'| ≤ TOL_R_REL·top.
    /// * mu through the distance to the nearest boundary (ground if the bit is set, else top),
    ///   |δd| ≤ [`tol_distance`]. This also covers the degenerate cases where mu is not
    ///   recoverable at all: at r = bottom every ground ray has d = 0 and comes back as
    ///   mu' = −1 (the ground half of the mu axis collapses to one point), and at r = top every
    ///   ray with mu ≥ 0 has d = 0 and comes back as mu' = 1.
    /// * mu_s: |mu_s' − max(mu_s, mu_s_min)| ≤ [`tol_mu_s`] — below mu_s_min the mapping clamps.
    /// * nu: |nu' − nu| ≤ TOL_NU.
    #[test]
    fn scattering_round_trip((s, z, r, mu, mu_s, nu) in scattering_sample()) {
        let ground = ray_intersects_ground(&s, r, mu);
        let c = scattering_coord(&s, &z, r, mu, mu_s, nu, ground);
        let p = scattering_params(&s, &z, c);
        prop_assert_eq!(p.ray_r_mu_intersects_ground, ground);
        prop_assert!(
            ray_intersects_ground(&s, p.r, p.mu) == ground
                || code_discriminant(&s, p.r, p.mu).abs() <= DISC_BAND_REL * p.r * p.r,
            "(r', mu') = ({}, {}) is on the other side of the horizon", p.r, p.mu
        );
        prop_assert!((p.r - r).abs() <= TOL_R_REL * s.top_radius_km, "r {r} -> {}", p.r);
        let d = distance_to_nearest_atmosphere_boundary(&s, r, mu, ground);
        let d2 = distance_to_nearest_atmosphere_boundary(&s, p.r, p.mu, ground);
        let root = nearest_root(&s, r, mu, ground).min(nearest_root(&s, p.r, p.mu, ground));
        prop_assert!(
            (d - d2).abs() <= tol_distance(&s, root),
            "d {d} -> {d2} (mu {mu} -> {}, ground {ground}, {c:?})", p.mu
        );
        let mu_s_expected = mu_s.max(s.mu_s_min);
        prop_assert!(
            (p.mu_s - mu_s_expected).abs() <= tol_mu_s(&s),
            "mu_s {mu_s} -> {} (expected {mu_s_expected})", p.mu_s
        );
        prop_assert!((p.nu - nu).abs() <= TOL_NU, "nu {nu} -> {}", p.nu);
    }

    /// Scattering coord → params → coord' for coordinates in the texel-centre ranges (u_mu in
    /// either half's range: [0.25/half, 0.5 − 0.25/half] or [0.5 + 0.25/half, 1 − 0.25/half]).
    ///
    /// Tolerances, in texels: u_r TOL_TEXEL + the rho_quantum term through `x_r =
    /// sqrt(rho/H)` (δx_r = min(δrho/(2 sqrt(rho·H)), sqrt(δrho/H))); u_mu
    /// TOL_TEXEL + (half − 1)·(tol_distance + 2·rho_quantum)/range, range the span of distances
    /// of that half at r (the ground half at low altitude has a tiny range, so near the horizon
    /// the allowance in texels grows — the distance itself is still good to tol_distance); u_mu_s
    /// TOL_TEXEL; u_nu TOL_NU. Degenerate case: at r = bottom the ground half maps every u_mu
    /// to mu = −1, which comes back as the centre of the ground half's texel next to 0.5.
    #[test]
    fn scattering_reverse_round_trip(
        (s, z, u_r, x_mu, ground, u_mu_s, u_nu) in shell_and_sizes().prop_flat_map(|(s, z)| {
            (Just(s), Just(z), centre_coord_edgy(z.scattering_r),
             centre_coord_edgy(z.scattering_mu / 2), any::<bool>(),
             centre_coord_edgy(z.scattering_mu_s),
             prop_oneof![Just(0.0), Just(1.0), 0.0..=1.0f64])
        })
    ) {
        let u_mu = if ground { 0.5 - 0.5 * x_mu } else { 0.5 + 0.5 * x_mu };
        let c = ScatteringCoord { u_r, u_mu, u_mu_s, u_nu };
        let p = scattering_params(&s, &z, c);
        prop_assert_eq!(p.ray_r_mu_intersects_ground, ground);
        let c2 = scattering_coord(&s, &z, p.r, p.mu, p.mu_s, p.nu, p.ray_r_mu_intersects_ground);
        let h = s.horizon_distance_km;
        let (b, t) = (s.bottom_radius_km, s.top_radius_km);
        let n_r = z.scattering_r as f64;
        // The r axis: x_r = sqrt(rho/H) (`mapping::scattering_unit_r`).
        let x_r = unit_range_from_texcoord(u_r, z.scattering_r);
        let rho = h * x_r * x_r;
        let rq = rho_quantum(p.r, rho);
        let x_r_quantum = if rho > 0.0 {
            (2.0 * rq / (2.0 * (rho * h).sqrt())).min((2.0 * rq / h).sqrt())
        } else {
            (2.0 * rq / h).sqrt()
        };
        let tol_r = TOL_TEXEL + (n_r - 1.0) * x_r_quantum;
        prop_assert!((c2.u_r - u_r).abs() * n_r <= tol_r, "u_r {u_r} -> {}", c2.u_r);
        let n_mu = z.scattering_mu as f64;
        let half = (z.scattering_mu / 2) as f64;
        if ground && rho == 0.0 {
            prop_assert!((c2.u_mu - (0.5 - 0.25 / half)).abs() * n_mu <= TOL_TEXEL, "{c2:?}");
            prop_assert_eq!(p.mu, -1.0);
        } else {
            let range = if ground { rho - (p.r - b) } else { rho + h - (t - p.r) };
            let tol_d = tol_distance(&s, nearest_root(&s, p.r, p.mu, ground));
            let tol_mu = TOL_TEXEL + (half - 1.0) * (tol_d + 2.0 * rq) / range;
            prop_assert!(
                (c2.u_mu - u_mu).abs() * n_mu <= tol_mu,
                "u_mu {u_mu} -> {} ({p:?}), error {} texel, tol {tol_mu}",
                c2.u_mu, (c2.u_mu - u_mu).abs() * n_mu
            );
        }
        let n_mu_s = z.scattering_mu_s as f64;
        prop_assert!(
            (c2.u_mu_s - u_mu_s).abs() * n_mu_s <= TOL_TEXEL,
            "u_mu_s {u_mu_s} -> {} (mu_s {})", c2.u_mu_s, p.mu_s
        );
        prop_assert!((c2.u_nu - u_nu).abs() <= TOL_NU, "u_nu {u_nu} -> {}", c2.u_nu);
    }

    /// Irradiance (r, mu_s) → (u, v) → (r', mu_s'): the mapping is affine, so the round trip
    /// loses a few roundings only: |δr| ≤ 4·eps·top, |δmu_s| ≤ 4·eps.
    #[test]
    fn irradiance_round_trip(
        (s, z, r, mu_s) in shell_and_sizes()
            .prop_flat_map(|(s, z)| (Just(s), Just(z), radius(s), sun_cosine(s)))
    ) {
        let (u, v) = irradiance_uv(&s, &z, r, mu_s);
        let (r2, mu_s2) = irradiance_r_mu_s(&s, &z, u, v);
        prop_assert!((r2 - r).abs() <= 4.0 * EPS * s.top_radius_km, "r {r} -> {r2}");
        prop_assert!((mu_s2 - mu_s).abs() <= 4.0 * EPS, "mu_s {mu_s} -> {mu_s2}");
    }

    /// Irradiance (u, v) in the texel-centre range → (r, mu_s) → (u', v'), within TOL_TEXEL.
    #[test]
    fn irradiance_reverse_round_trip(
        (s, z, u, v) in shell_and_sizes().prop_flat_map(|(s, z)| {
            (Just(s), Just(z), centre_coord_edgy(z.irradiance_mu_s),
             centre_coord_edgy(z.irradiance_r))
        })
    ) {
        let (r, mu_s) = irradiance_r_mu_s(&s, &z, u, v);
        let (u2, v2) = irradiance_uv(&s, &z, r, mu_s);
        prop_assert!((u2 - u).abs() * z.irradiance_mu_s as f64 <= TOL_TEXEL, "u {u} -> {u2}");
        prop_assert!((v2 - v).abs() * z.irradiance_r as f64 <= TOL_TEXEL, "v {v} -> {v2}");
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Totality: any input gives finite, in-range outputs
// ---------------------------------------------------------------------------------------------

/// Checks every forward mapping at one input: all coordinates finite, in [0, 1], and — a
/// stronger statement — inside the texel-centre range of their axis (u_mu inside one of the
/// two halves' ranges; u_nu anywhere in [0, 1]). Slack of 4 eps for the rounding of
/// `0.5/n + x·(1 − 1/n)`.
fn check_forward(
    s: &Shell,
    z: &TableSizes,
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
    ground: bool,
) -> Result<(), TestCaseError> {
    let centre = |x: f64, n: usize| {
        let lo = 0.5 / n as f64;
        x.is_finite() && in_unit(x) && x >= lo - 4.0 * EPS && x <= 1.0 - lo + 4.0 * EPS
    };
    let (u, v) = transmittance_uv(s, z, r, mu);
    prop_assert!(
        centre(u, z.transmittance_mu) && centre(v, z.transmittance_r),
        "T {u} {v}"
    );
    let c = scattering_coord(s, z, r, mu, mu_s, nu, ground);
    prop_assert!(centre(c.u_r, z.scattering_r), "{c:?}");
    prop_assert!(centre(c.u_mu_s, z.scattering_mu_s), "{c:?}");
    prop_assert!(c.u_nu.is_finite() && in_unit(c.u_nu), "{c:?}");
    let half = z.scattering_mu / 2;
    let x = if ground {
        1.0 - 2.0 * c.u_mu
    } else {
        2.0 * c.u_mu - 1.0
    };
    prop_assert!(
        in_unit(c.u_mu) && (ground == (c.u_mu < 0.5)) && centre(x, half),
        "{c:?} ground {ground}"
    );
    let (u, v) = irradiance_uv(s, z, r, mu_s);
    prop_assert!(
        centre(u, z.irradiance_mu_s) && centre(v, z.irradiance_r),
        "E {u} {v}"
    );
    Ok(())
}

/// Checks every inverse mapping at one coordinate tuple: r finite in [bottom, top], cosines
/// finite in [−1, 1], the ground bit equal to `u_mu < 0.5` (NaN counts as 0).
fn check_inverse(
    s: &Shell,
    z: &TableSizes,
    a: f64,
    b: f64,
    c: f64,
    d: f64,
) -> Result<(), TestCaseError> {
    let (r, mu) = transmittance_r_mu(s, z, a, b);
    prop_assert!(
        radius_ok(s, r) && cosine_ok(mu),
        "T ({a}, {b}) -> ({r}, {mu})"
    );
    let coord = ScatteringCoord {
        u_r: a,
        u_mu: b,
        u_mu_s: c,
        u_nu: d,
    };
    let p = scattering_params(s, z, coord);
    prop_assert!(
        radius_ok(s, p.r) && cosine_ok(p.mu) && cosine_ok(p.mu_s) && cosine_ok(p.nu),
        "{coord:?} -> {p:?}"
    );
    prop_assert!(p.mu_s >= s.mu_s_min - tol_mu_s(s), "{coord:?} -> {p:?}");
    prop_assert_eq!(p.ray_r_mu_intersects_ground, b.is_nan() || b < 0.5);
    let (r, mu_s) = irradiance_r_mu_s(s, z, c, d);
    prop_assert!(
        radius_ok(s, r) && cosine_ok(mu_s),
        "E ({c}, {d}) -> ({r}, {mu_s})"
    );
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    /// Forward mappings on any finite input, in or out of the domain (r from 0 to 1e9 km and
    /// any finite f64, below the ground, |cosines| > 1, a ground bit inconsistent with
    /// (r, mu)): see [`check_forward`]. Exact range checks (4 eps slack).
    #[test]
    fn forward_total_on_finite_inputs(
        (s, z) in shell_and_sizes(),
        r in any_radius(), mu in finite(), mu_s in finite(), nu in finite(),
        ground in any::<bool>(),
    ) {
        check_forward(&s, &z, r, mu, mu_s, nu, ground)?;
    }

    /// Forward mappings on NaN and ±inf inputs (mixed with finite ones): no NaN anywhere, all
    /// coordinates in range, as in [`check_forward`].
    #[test]
    fn forward_total_on_non_finite_inputs(
        (s, z) in shell_and_sizes(),
        r in wild(), mu in wild(), mu_s in wild(), nu in wild(), ground in any::<bool>(),
    ) {
        check_forward(&s, &z, r, mu, mu_s, nu, ground)?;
    }

    /// Inverse mappings on any coordinate — finite, outside [0, 1], NaN or ±inf: see
    /// [`check_inverse`]. Also `scattering_texel_params` with indices past the end of each axis
    /// (up to 4× the size) stays in the domain.
    #[test]
    fn inverse_total(
        (s, z) in shell_and_sizes(),
        a in prop_oneof![wild(), -0.5..1.5f64], b in prop_oneof![wild(), -0.5..1.5f64],
        c in prop_oneof![wild(), -0.5..1.5f64], d in prop_oneof![wild(), -0.5..1.5f64],
        idx in (0..4096usize, 0..4096usize, 0..4096usize, 0..4096usize),
    ) {
        check_inverse(&s, &z, a, b, c, d)?;
        let p = scattering_texel_params(
            &s, &z,
            idx.0 % (4 * z.scattering_r), idx.1 % (4 * z.scattering_mu),
            idx.2 % (4 * z.scattering_mu_s), idx.3 % (4 * z.scattering_nu),
        );
        prop_assert!(
            radius_ok(&s, p.r) && cosine_ok(p.mu) && cosine_ok(p.mu_s) && cosine_ok(p.nu),
            "{idx:?} -> {p:?}"
        );
    }
}

/// The documented clamp of a radius: into [bottom, top], NaN → bottom.
fn expected_radius_clamp(s: &Shell, r: f64) -> f64 {
    if r.is_nan() {
        s.bottom_radius_km
    } else {
        r.clamp(s.bottom_radius_km, s.top_radius_km)
    }
}

/// The documented clamp of a cosine: into [−1, 1], NaN → −1.
fn expected_cosine_clamp(x: f64) -> f64 {
    if x.is_nan() {
        -1.0
    } else {
        x.clamp(-1.0, 1.0)
    }
}

/// The documented clamp of a texture coordinate on an axis of n texels: into the texel-centre
/// range [0.5/n, 1 − 0.5/n], NaN → the low end.
fn expected_coord_clamp(u: f64, n: usize) -> f64 {
    let lo = 0.5 / n as f64;
    if u.is_nan() {
        lo
    } else {
        u.clamp(lo, 1.0 - lo)
    }
}

proptest! {
    #![proptest_config(config())]

    /// Out-of-domain inputs clamp (docs/ARCHITECTURE.md, § Mappings): every forward mapping at any input — finite
    /// or not — returns exactly (bit for bit) what it returns at the input clamped into the
    /// domain (r into [bottom, top], cosines into [−1, 1], NaN to the low end).
    #[test]
    fn out_of_domain_inputs_clamp(
        (s, z) in shell_and_sizes(),
        r in prop_oneof![any_radius(), wild()], mu in prop_oneof![finite(), wild()],
        mu_s in prop_oneof![finite(), wild()], nu in prop_oneof![finite(), wild()],
        ground in any::<bool>(),
    ) {
        let rc = expected_radius_clamp(&s, r);
        let (muc, mu_sc, nuc) = (
            expected_cosine_clamp(mu), expected_cosine_clamp(mu_s), expected_cosine_clamp(nu)
        );
        prop_assert_eq!(transmittance_uv(&s, &z, r, mu), transmittance_uv(&s, &z, rc, muc));
        prop_assert_eq!(
            scattering_coord(&s, &z, r, mu, mu_s, nu, ground),
            scattering_coord(&s, &z, rc, muc, mu_sc, nuc, ground)
        );
        prop_assert_eq!(irradiance_uv(&s, &z, r, mu_s), irradiance_uv(&s, &z, rc, mu_sc));
    }

    /// Out-of-range coordinates clamp: each inverse mapping at any coordinates returns exactly
    /// what it returns at the coordinates clamped into the texel-centre range of their axis
    /// (NaN to the low end), except u_mu, which is clamped into [0, 1] (its two halves have
    /// their own ranges) and u_nu, clamped into [0, 1].
    #[test]
    fn out_of_range_coordinates_clamp(
        (s, z) in shell_and_sizes(),
        a in prop_oneof![wild(), -0.5..1.5f64], b in prop_oneof![wild(), -0.5..1.5f64],
        c in prop_oneof![wild(), -0.5..1.5f64], d in prop_oneof![wild(), -0.5..1.5f64],
    ) {
        prop_assert_eq!(
            transmittance_r_mu(&s, &z, a, b),
            transmittance_r_mu(
                &s, &z,
                expected_coord_clamp(a, z.transmittance_mu), expected_coord_clamp(b, z.transmittance_r)
            )
        );
        prop_assert_eq!(
            irradiance_r_mu_s(&s, &z, a, b),
            irradiance_r_mu_s(
                &s, &z,
                expected_coord_clamp(a, z.irradiance_mu_s), expected_coord_clamp(b, z.irradiance_r)
            )
        );
        let unit = |x: f64| if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
        let coord = ScatteringCoord { u_r: a, u_mu: b, u_mu_s: c, u_nu: d };
        let clamped = ScatteringCoord {
            u_r: expected_coord_clamp(a, z.scattering_r),
            u_mu: unit(b),
            u_mu_s: expected_coord_clamp(c, z.scattering_mu_s),
            u_nu: unit(d),
        };
        prop_assert_eq!(scattering_params(&s, &z, coord), scattering_params(&s, &z, clamped));
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Monotonicity
// ---------------------------------------------------------------------------------------------

/// A shell, sizes, r in the domain and a sorted pair of view cosines at that r.
#[allow(clippy::type_complexity)]
fn mu_pair_sample() -> impl Strategy<Value = (Shell, TableSizes, f64, (f64, f64))> {
    shell_and_sizes()
        .prop_flat_map(|(s, z)| (Just(s), Just(z), radius(s)))
        .prop_flat_map(|(s, z, r)| {
            (
                Just(s),
                Just(z),
                Just(r),
                sorted_pair(
                    view_cosine(s, r),
                    view_cosine(s, r),
                    view_cosine(s, r),
                    view_cosine(s, r),
                ),
            )
        })
}

/// A shell, sizes and a sorted pair of radii (in the domain, plus a little outside it).
fn r_pair_sample() -> impl Strategy<Value = (Shell, TableSizes, (f64, f64))> {
    shell_and_sizes().prop_flat_map(|(s, z)| {
        let out = s.bottom_radius_km * 0.9..s.top_radius_km * 1.1;
        (
            Just(s),
            Just(z),
            prop_oneof![
                4 => sorted_pair(radius(s), radius(s), radius(s), radius(s)),
                1 => sorted_pair(out.clone(), out.clone(), out.clone(), out),
            ],
        )
    })
}

/// A sorted pair of cosines over [−1.2, 1.2] (edge values of mu_s included).
fn cosine_pair(s: Shell) -> impl Strategy<Value = (f64, f64)> {
    let c = move || prop_oneof![4 => sun_cosine(s), 1 => -1.2..1.2f64, 1 => nu_cosine()];
    sorted_pair(c(), c(), c(), c())
}

/// A sorted pair of coordinates over [−0.1, 1.1], with texel centres and edges.
fn coord_pair(n: usize) -> impl Strategy<Value = (f64, f64)> {
    let c = move || prop_oneof![4 => centre_coord_edgy(n), 1 => -0.1..1.1f64];
    sorted_pair(c(), c(), c(), c())
}

// The monotonicity properties hold exactly for the true functions; the computed ones may step
// back by the rounding noise of the distance ([`root_noise`]) between two close inputs
// (observed: 3e-15 in transmittance u for a 1-ulp step of mu at the ground, 3e-10 in u_mu at
// r = top across mu = 0 where the sky distance is a tangent, 1.6e-14 in u_mu_s near mu_s = 1).

/// Rounding noise of a cosine recovered as `num/(2·r·d)` where `num` is a sum of terms whose
/// magnitudes add up to `terms`: ≲ 8 eps·terms/(2·r·d), plus 8 eps for the division; infinite
/// (no check) when d is not positive — then the code returns ±1 exactly.
fn cosine_noise(terms: f64, r: f64, d: f64) -> f64 {
    if d > 0.0 {
        8.0 * EPS * terms / (2.0 * r * d) + 8.0 * EPS
    } else {
        f64::INFINITY
    }
}

proptest! {
    #![proptest_config(config())]

    /// Transmittance: u non-increasing in mu at fixed r (u is the normalised distance to the
    /// top, which shrinks as mu grows; below the horizon u is clamped at its maximum), up to
    /// the rounding noise of the distance, (1 − 1/n)·[`root_noise`]/range + 4 eps.
    #[test]
    fn transmittance_u_monotonic_in_mu((s, z, r, (mu_a, mu_b)) in mu_pair_sample()) {
        let (u_a, _) = transmittance_uv(&s, &z, r, mu_a);
        let (u_b, _) = transmittance_uv(&s, &z, r, mu_b);
        let t = s.top_radius_km;
        let root = |mu: f64| (r * r * (mu * mu - 1.0) + t * t).max(0.0).sqrt();
        let range = rho_of(&s, r) + s.horizon_distance_km - (t - r);
        let n = z.transmittance_mu as f64;
        let slack = (1.0 - 1.0 / n) * root_noise(t, root(mu_a).min(root(mu_b))) / range
            + 4.0 * EPS;
        prop_assert!(
            u_a >= u_b - slack,
            "u({mu_a}) = {u_a} < u({mu_b}) = {u_b} - {slack} at r {r}"
        );
    }

    /// Transmittance v, scattering u_r and irradiance v non-decreasing in r, over the domain
    /// and a little outside it (clamped). Exact: each is a composition of rounded monotonic
    /// operations of r alone (rho = sqrt(r·r − b²), affine maps), and rounding is monotonic.
    #[test]
    fn coordinates_of_r_monotonic((s, z, (r_a, r_b)) in r_pair_sample(), mu in -1.0..=1.0f64) {
        let (_, v_a) = transmittance_uv(&s, &z, r_a, mu);
        let (_, v_b) = transmittance_uv(&s, &z, r_b, mu);
        prop_assert!(v_a <= v_b, "T v({r_a}) = {v_a} > v({r_b}) = {v_b}");
        let g = ray_intersects_ground(&s, r_a, mu);
        let c_a = scattering_coord(&s, &z, r_a, mu, 0.0, 0.0, g);
        let c_b = scattering_coord(&s, &z, r_b, mu, 0.0, 0.0, g);
        prop_assert!(c_a.u_r <= c_b.u_r, "u_r({r_a}) = {} > u_r({r_b}) = {}", c_a.u_r, c_b.u_r);
        let (_, v_a) = irradiance_uv(&s, &z, r_a, mu);
        let (_, v_b) = irradiance_uv(&s, &z, r_b, mu);
        prop_assert!(v_a <= v_b, "E v({r_a}) = {v_a} > v({r_b}) = {v_b}");
    }

    /// Scattering u_mu at fixed r: non-increasing in mu within the ground half (the distance to
    /// the ground grows from r − bottom at mu = −1 to rho at the horizon and is stored
    /// reversed, 0.5 − ½·texcoord) and within the sky half (the distance to the top shrinks
    /// as mu grows; 0.5 + ½·texcoord); every ground ray is below 0.5, every other ray above.
    /// Pairs are compared only when ray_intersects_ground agrees on both, up to the rounding
    /// noise ½(1 − 1/half)·[`root_noise`]/range + 4 eps.
    #[test]
    fn scattering_u_mu_monotonic_in_mu((s, z, r, (mu_a, mu_b)) in mu_pair_sample()) {
        let g_a = ray_intersects_ground(&s, r, mu_a);
        let g_b = ray_intersects_ground(&s, r, mu_b);
        let c_a = scattering_coord(&s, &z, r, mu_a, 0.0, 0.0, g_a);
        let c_b = scattering_coord(&s, &z, r, mu_b, 0.0, 0.0, g_b);
        prop_assert_eq!(c_a.u_mu < 0.5, g_a);
        prop_assert_eq!(c_b.u_mu < 0.5, g_b);
        if g_a == g_b {
            let (b, t, h) = (s.bottom_radius_km, s.top_radius_km, s.horizon_distance_km);
            let rho = rho_of(&s, r);
            let disc = |mu: f64| {
                (r * mu) * (r * mu) - r * r + b * b + if g_a { 0.0 } else { h * h }
            };
            let root = disc(mu_a).max(0.0).sqrt().min(disc(mu_b).max(0.0).sqrt());
            let range = if g_a { rho - (r - b) } else { rho + h - (t - r) };
            let half = (z.scattering_mu / 2) as f64;
            let slack = if range > 0.0 {
                0.5 * (1.0 - 1.0 / half) * root_noise(t, root) / range + 4.0 * EPS
            } else {
                0.0
            };
            prop_assert!(
                c_a.u_mu >= c_b.u_mu - slack,
                "u_mu({mu_a}) = {} < u_mu({mu_b}) = {} - {slack} at r {r}, ground {g_a}",
                c_a.u_mu, c_b.u_mu
            );
        }
    }

    /// Scattering u_mu_s non-decreasing in mu_s (the distance to the top from the ground along
    /// mu_s shrinks as mu_s grows, and x = max(1 − a/A, 0)/(1 + a) decreases in that distance;
    /// constant below mu_s_min), up to (1 − 1/n)(1 + 1/A)·[`root_noise`]/(H − (top − bottom))
    /// + 4 eps (|∂x/∂a| ≤ 1 + 1/A). Exactly (compositions of monotonic rounded operations):
    /// u_nu non-decreasing in nu, irradiance u non-decreasing in mu_s.
    #[test]
    fn coordinates_of_cosines_monotonic(
        (s, z, (x_a, x_b)) in shell_and_sizes()
            .prop_flat_map(|(s, z)| (Just(s), Just(z), cosine_pair(s))),
        r in 6360.0..6420.0f64,
        mu in -1.0..=1.0f64,
    ) {
        let g = ray_intersects_ground(&s, r, mu);
        let a = scattering_coord(&s, &z, r, mu, x_a, x_a, g);
        let b = scattering_coord(&s, &z, r, mu, x_b, x_b, g);
        let (bot, t, h) = (s.bottom_radius_km, s.top_radius_km, s.horizon_distance_km);
        let root = |m: f64| {
            let m = m.clamp(-1.0, 1.0);
            (bot * bot * (m * m - 1.0) + t * t).max(0.0).sqrt()
        };
        let n = z.scattering_mu_s as f64;
        let slack = (1.0 - 1.0 / n) * (1.0 + 1.0 / mu_s_min_unit_distance(&s))
            * root_noise(t, root(x_a).min(root(x_b))) / (h - (t - bot))
            + 4.0 * EPS;
        prop_assert!(
            a.u_mu_s <= b.u_mu_s + slack,
            "u_mu_s({x_a}) = {} > u_mu_s({x_b}) = {} + {slack}", a.u_mu_s, b.u_mu_s
        );
        prop_assert!(a.u_nu <= b.u_nu, "u_nu({x_a}) = {} > u_nu({x_b}) = {}", a.u_nu, b.u_nu);
        let (u_a, _) = irradiance_uv(&s, &z, r, x_a);
        let (u_b, _) = irradiance_uv(&s, &z, r, x_b);
        prop_assert!(u_a <= u_b, "E u({x_a}) = {u_a} > u({x_b}) = {u_b}");
    }

    /// The inverse mappings are monotonic the same way. Exactly (compositions of monotonic
    /// rounded operations): transmittance and scattering r non-decreasing in v and u_r,
    /// scattering nu in u_nu, irradiance r and mu_s in v and u. Up to [`cosine_noise`] (the
    /// cosine is a quotient `num/(2rd)` whose numerator cancels): transmittance mu
    /// non-increasing in u at fixed v; scattering mu non-increasing in u_mu within each half;
    /// scattering mu_s non-decreasing in u_mu_s.
    #[test]
    fn inverse_monotonic(
        (s, z, (a, b), (c, d), w) in shell_and_sizes().prop_flat_map(|(s, z)| {
            (Just(s), Just(z), coord_pair(z.scattering_mu_s), coord_pair(z.scattering_mu / 2),
             centre_coord_edgy(z.transmittance_r))
        }),
        ground in any::<bool>(),
    ) {
        let (bot, t, h) = (s.bottom_radius_km, s.top_radius_km, s.horizon_distance_km);
        // Transmittance mu in u, at v = w.
        let (r_a, mu_a) = transmittance_r_mu(&s, &z, a, w);
        let (r_b, mu_b) = transmittance_r_mu(&s, &z, b, w);
        prop_assert_eq!(r_a, r_b);
        let rho = h * unit_range_from_texcoord(w, z.transmittance_r);
        let (d_min, d_max) = (t - r_a, rho + h);
        let d_b = d_min + unit_range_from_texcoord(b, z.transmittance_mu) * (d_max - d_min);
        let slack = cosine_noise(h * h + rho * rho + d_max * d_max, r_a, d_b);
        prop_assert!(mu_a >= mu_b - slack, "T mu({a}) = {mu_a} < mu({b}) = {mu_b} - {slack}");
        // Transmittance r in v.
        let (r_a, _) = transmittance_r_mu(&s, &z, 0.3, a);
        let (r_b, _) = transmittance_r_mu(&s, &z, 0.3, b);
        prop_assert!(r_a <= r_b, "T r({a}) = {r_a} > r({b}) = {r_b}");
        // Scattering: a u_mu pair inside one half (x along the half, growing away from 0.5),
        // u_r = w, and the (a, b) pair on u_mu_s and u_nu.
        // (x = 0 is u_mu = 0.5, which belongs to the sky half, so the ground x starts at 2 eps.)
        let x_min = if ground { 2.0 * EPS } else { 0.0 };
        let (c, d) = (c.clamp(x_min, 1.0), d.clamp(x_min, 1.0));
        let (um_a, um_b) = if ground { (0.5 - 0.5 * d, 0.5 - 0.5 * c) } else {
            (0.5 + 0.5 * c, 0.5 + 0.5 * d)
        };
        let ca = ScatteringCoord { u_r: w, u_mu: um_a, u_mu_s: a, u_nu: a };
        let cb = ScatteringCoord { u_r: w, u_mu: um_b, u_mu_s: b, u_nu: b };
        let pa = scattering_params(&s, &z, ca);
        let pb = scattering_params(&s, &z, cb);
        prop_assert!(pa.ray_r_mu_intersects_ground == pb.ray_r_mu_intersects_ground);
        let r = pa.r;
        let rho = h * unit_range_from_texcoord(w, z.scattering_r);
        let half = z.scattering_mu / 2;
        let slack = if ground {
            // d runs from r − b (x = 0, u_mu near 0.5) to rho; the smaller d is a's.
            let d_a = (r - bot) + (rho - (r - bot)) * unit_range_from_texcoord(1.0 - 2.0 * um_a, half);
            cosine_noise(2.0 * rho * rho, r, d_a)
        } else {
            // d runs from top − r (x = 0) to rho + H; the smaller d is a's.
            let d_a = (t - r) + (rho + h - (t - r)) * unit_range_from_texcoord(2.0 * um_a - 1.0, half);
            cosine_noise(h * h + rho * rho + (rho + h) * (rho + h), r, d_a)
        };
        prop_assert!(pa.mu >= pb.mu - slack, "{ca:?} -> {pa:?}, {cb:?} -> {pb:?}, slack {slack}");
        prop_assert!(pa.nu <= pb.nu, "{ca:?} -> {pa:?}, {cb:?} -> {pb:?}");
        // mu_s: d = d_min + a·(H − d_min) ≤ (1 + A)·H along the axis; b's d is the smaller.
        let x_b = unit_range_from_texcoord(b, z.scattering_mu_s);
        let big_a = mu_s_min_unit_distance(&s);
        let a_b = (big_a - x_b * big_a) / (1.0 + x_b * big_a);
        let d_b = (t - bot) + a_b * (h - (t - bot));
        let d_far = (t - bot) + big_a * (h - (t - bot));
        let slack = cosine_noise(h * h + d_far * d_far, bot, d_b);
        prop_assert!(pa.mu_s <= pb.mu_s + slack, "{ca:?} -> {pa:?}, {cb:?} -> {pb:?}, slack {slack}");
        // Scattering r in u_r.
        let pa = scattering_params(&s, &z, ScatteringCoord { u_r: a, ..ca });
        let pb = scattering_params(&s, &z, ScatteringCoord { u_r: b, ..ca });
        prop_assert!(pa.r <= pb.r, "u_r {a} -> {}, {b} -> {}", pa.r, pb.r);
        // Irradiance.
        let (r_a, mu_s_a) = irradiance_r_mu_s(&s, &z, a, a);
        let (r_b, mu_s_b) = irradiance_r_mu_s(&s, &z, b, b);
        prop_assert!(
            r_a <= r_b && mu_s_a <= mu_s_b,
            "E ({a}) -> ({r_a}, {mu_s_a}), ({b}) -> ({r_b}, {mu_s_b})"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Texel-centre parameters
// ---------------------------------------------------------------------------------------------

/// Checks one scattering texel: params finite and in the domain, nu inside nu_range(mu, mu_s)
/// and equal to the texel's own nu whenever that is allowed, the ground bit equal to
/// `i_mu < half`, and the coordinates of the params back at the texel centre: u_r and u_mu_s
/// within TOL_TEXEL (u_r plus the rho_quantum term, which is 0 here: rho is exactly 0 at
/// i_r = 0 and ≥ H/(n_r − 1)² elsewhere), u_mu within TOL_TEXEL + (half − 1)·tol_distance/range
/// (see `scattering_reverse_round_trip`). Degenerate: at i_r = 0 (r = bottom) every ground
/// texel maps to mu = −1, i.e. back to the centre of texel half − 1.
fn check_texel(
    s: &Shell,
    z: &TableSizes,
    i_r: usize,
    i_mu: usize,
    i_mu_s: usize,
    i_nu: usize,
) -> Result<(), TestCaseError> {
    let p = scattering_texel_params(s, z, i_r, i_mu, i_mu_s, i_nu);
    let idx = (i_r, i_mu, i_mu_s, i_nu);
    prop_assert!(
        p.r.is_finite() && p.mu.is_finite() && p.mu_s.is_finite() && p.nu.is_finite(),
        "{idx:?} {p:?}"
    );
    prop_assert!(
        radius_ok(s, p.r) && cosine_ok(p.mu) && cosine_ok(p.mu_s) && cosine_ok(p.nu),
        "{idx:?} {p:?}"
    );
    let half = z.scattering_mu / 2;
    prop_assert_eq!(p.ray_r_mu_intersects_ground, i_mu < half);
    let (lo, hi) = nu_range(p.mu, p.mu_s);
    prop_assert!(
        lo <= p.nu && p.nu <= hi,
        "{idx:?} {p:?} nu range [{lo}, {hi}]"
    );
    let own_nu = -1.0 + 2.0 * i_nu as f64 / (z.scattering_nu - 1) as f64;
    if lo <= own_nu && own_nu <= hi {
        prop_assert!(
            (p.nu - own_nu).abs() <= TOL_NU,
            "{idx:?} {p:?} own nu {own_nu}"
        );
    }
    let c = scattering_coord(s, z, p.r, p.mu, p.mu_s, p.nu, p.ray_r_mu_intersects_ground);
    let texels = |u: f64, n: usize, i: usize| (u * n as f64 - (i as f64 + 0.5)).abs();
    prop_assert!(
        texels(c.u_r, z.scattering_r, i_r) <= TOL_TEXEL,
        "{idx:?} {p:?} {c:?}"
    );
    prop_assert!(
        texels(c.u_mu_s, z.scattering_mu_s, i_mu_s) <= TOL_TEXEL,
        "{idx:?} {c:?}"
    );
    let (b, t, h) = (s.bottom_radius_km, s.top_radius_km, s.horizon_distance_km);
    // The r axis: rho = H·x_r² (`mapping::scattering_unit_r`).
    let x_r = i_r as f64 / (z.scattering_r - 1) as f64;
    let rho = h * x_r * x_r;
    if i_r == 0 && i_mu < half {
        prop_assert!(
            texels(c.u_mu, z.scattering_mu, half - 1) <= TOL_TEXEL,
            "{idx:?} {c:?}"
        );
    } else {
        let range = if i_mu < half {
            rho - (p.r - b)
        } else {
            rho + h - (t - p.r)
        };
        let root = nearest_root(s, p.r, p.mu, p.ray_r_mu_intersects_ground);
        let tol = TOL_TEXEL + (half as f64 - 1.0) * tol_distance(s, root) / range;
        let e = texels(c.u_mu, z.scattering_mu, i_mu);
        prop_assert!(
            e <= tol,
            "{idx:?} {p:?} {c:?}: u_mu off by {e} texel, tol {tol}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10 * config().cases, ..config() })]

    /// 20 000 random texels of the default-size grid, over every shell: see [`check_texel`].
    #[test]
    fn texel_params_default_sizes(
        (si, i_r, i_mu, i_mu_s, i_nu) in {
            let z = TableSizes::default();
            (0..SHELLS.len(), 0..z.scattering_r, 0..z.scattering_mu, 0..z.scattering_mu_s,
             0..z.scattering_nu)
        },
    ) {
        let z = TableSizes::default();
        // The default keeps the texel count (and memory) of its first shape, 48 × 128 × 32 × 8.
        prop_assert_eq!(z.scattering_texels(), 48 * 128 * 32 * 8);
        check_texel(&shell(si), &z, i_r, i_mu, i_mu_s, i_nu)?;
    }
}

proptest! {
    #![proptest_config(config())]

    /// Random texels of the other grids (scaled, odd, minimal), every shell: [`check_texel`].
    #[test]
    fn texel_params_other_sizes(
        (s, z, i_r, i_mu, i_mu_s, i_nu) in (0..SHELLS.len(), 1..N_SIZES)
            .prop_flat_map(|(si, zi)| {
                let z = sizes(zi);
                (Just(shell(si)), Just(z), 0..z.scattering_r, 0..z.scattering_mu,
                 0..z.scattering_mu_s, 0..z.scattering_nu)
            })
    ) {
        check_texel(&s, &z, i_r, i_mu, i_mu_s, i_nu)?;
    }
}

/// Every (i_r, i_mu, i_mu_s) texel of the default grid for every shell (nu cycling through
/// its texels), checked with [`check_texel`]: 5 × 131 072 texels, exhaustive because the
/// worst u_mu errors sit on particular rows (the horizon texels at low altitude).
#[test]
fn texel_params_exhaustive_r_mu_mu_s() {
    let z = TableSizes::default();
    for si in 0..SHELLS.len() {
        let s = shell(si);
        for i_r in 0..z.scattering_r {
            for i_mu in 0..z.scattering_mu {
                for i_mu_s in 0..z.scattering_mu_s {
                    let i_nu = (i_r + i_mu + i_mu_s) % z.scattering_nu;
                    if let Err(e) = check_texel(&s, &z, i_r, i_mu, i_mu_s, i_nu) {
                        panic!("shell {si}: {e}");
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 5. The ground predicate
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(config())]

    /// `ray_intersects_ground(r, mu)` against geometry, for r in [bottom, top], mu in [−1, 1]:
    /// * it is `mu < 0 && disc ≥ 0` with disc computed independently in the well-conditioned
    ///   form (b − r·sinθ)(b + r·sinθ); the two may disagree only inside the rounding band
    ///   |disc| ≤ DISC_BAND_REL·r²;
    /// * at r = bottom it is exactly `mu < 0`;
    /// * for a ground ray, the distance to the ground is finite, ≥ 0, ≤ the distance to the top,
    ///   lands on the ground (|radius at d − bottom| ≤ 1e-13·r: the hit radius is insensitive
    ///   to the error of d at a tangent, and is a few roundings elsewhere; observed 3e-16·r),
    ///   and is > 0 whenever r − bottom > 1e-10·bottom. (Closer to the ground the true
    ///   distance, ≥ r − bottom, is within the few-ulp-of-r rounding error of −r·mu − sqrt(disc)
    ///   and may round to 0: e.g. Earth r = 6360.000000000001, mu = −0.999999998537709.)
    /// * for a ray with mu ≥ 0 the distance to the ground is 0; rays that miss the ground
    ///   with mu < 0 return −r·mu (the formula's clamped root), not checked;
    /// * the distance to the top always lands on the top sphere (|radius − top| ≤ 1e-13·top,
    ///   same reasoning as the hit radius).
    #[test]
    fn ground_predicate_matches_geometry((s, _z, r, mu) in r_mu_sample()) {
        let b = s.bottom_radius_km;
        let hit = ray_intersects_ground(&s, r, mu);
        let disc = ground_discriminant(&s, r, mu);
        if disc.abs() > DISC_BAND_REL * r * r {
            prop_assert_eq!(hit, mu < 0.0 && disc > 0.0, "disc {}", disc);
        }
        if r == b {
            prop_assert_eq!(hit, mu < 0.0);
        }
        let d_bottom = distance_to_bottom_atmosphere_boundary(&s, r, mu);
        let d_top = distance_to_top_atmosphere_boundary(&s, r, mu);
        prop_assert!(d_top.is_finite() && d_top >= 0.0 && d_bottom.is_finite() && d_bottom >= 0.0);
        if hit {
            prop_assert!(d_bottom <= d_top, "d_bottom {d_bottom} > d_top {d_top}");
            let r_hit = (r * r + d_bottom * d_bottom + 2.0 * r * mu * d_bottom).max(0.0).sqrt();
            prop_assert!((r_hit - b).abs() <= 1e-13 * r, "hit radius {r_hit} (d {d_bottom})");
            if r - b > 1e-10 * b {
                prop_assert!(d_bottom > 0.0, "d_bottom = 0 at r {r}, mu {mu}");
            }
            prop_assert_eq!(
                distance_to_nearest_atmosphere_boundary(&s, r, mu, true), d_bottom
            );
        } else {
            prop_assert_eq!(distance_to_nearest_atmosphere_boundary(&s, r, mu, false), d_top);
        }
        if mu >= 0.0 {
            prop_assert_eq!(d_bottom, 0.0);
        }
        // The top is always ahead: a ray leaves the shell at the top unless it hits the ground.
        let r_exit = (r * r + d_top * d_top + 2.0 * r * mu * d_top).max(0.0).sqrt();
        prop_assert!(
            (r_exit - s.top_radius_km).abs() <= 1e-13 * s.top_radius_km,
            "exit radius {r_exit} (d_top {d_top})"
        );
    }
}

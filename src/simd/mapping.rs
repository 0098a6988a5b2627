//! Lane-wise twins of [`crate::mapping`]: physical ray parameters → table coordinates, 8 lanes
//! at a time in f32, branch-free.
//!
//! Precision. The scalar mappings are f64; in f32 three of their expressions lose most of
//! their bits, so the twins evaluate algebraically identical forms instead:
//! * `r² − bottom²` is `(r − bottom)(r + bottom)` (`r − bottom` is exact for r in the shell);
//! * the sky discriminant `r²mu² − r² + top²` is `(r·mu)² + (top − r)(top + r)`, a sum of two
//!   non-negative terms inside the shell (no cancellation);
//! * the ground discriminant `(r·mu)² − rho²` cancels completely at the horizon, where the
//!   mappings take its square root: it is evaluated with error-free products and sums
//!   (FMA two-product, two-sum), so its absolute error is ~ε²·rho² rather than ~ε·rho², and
//!   the ground distance is `rho²/(−r·mu + sqrt(disc))` rather than `−r·mu − sqrt(disc)`.
//!
//! With these, the coordinates agree with the f64 mappings (on the same f32 inputs) to ~1e-6
//! everywhere, horizon included (`tests/simd_agreement.rs`).

use super::{clamp_cosine, clamp_unit, max_zero, safe_sqrt, RadiusX8, ShellX8, Vec3x8};
use crate::mapping::{ScatteringCoord, TableSizes};
use wide::{f32x8, CmpGe, CmpGt, CmpLt};

/// Scattering table coordinates of 8 samples (twin of [`ScatteringCoord`]), each in [0, 1].
#[derive(Clone, Copy, Debug)]
pub struct ScatteringCoordX8 {
    pub u_r: f32x8,
    pub u_mu: f32x8,
    pub u_mu_s: f32x8,
    pub u_nu: f32x8,
}

impl ScatteringCoordX8 {
    /// Lane `i` as a scalar coordinate.
    pub fn lane(&self, i: usize) -> ScatteringCoord {
        ScatteringCoord {
            u_r: self.u_r.as_array_ref()[i] as f64,
            u_mu: self.u_mu.as_array_ref()[i] as f64,
            u_mu_s: self.u_mu_s.as_array_ref()[i] as f64,
            u_nu: self.u_nu.as_array_ref()[i] as f64,
        }
    }

    /// Packs 8 scalar coordinates (rounded to f32).
    pub fn from_lanes(c: &[ScatteringCoord; 8]) -> ScatteringCoordX8 {
        ScatteringCoordX8 {
            u_r: f32x8::from(c.map(|c| c.u_r as f32)),
            u_mu: f32x8::from(c.map(|c| c.u_mu as f32)),
            u_mu_s: f32x8::from(c.map(|c| c.u_mu_s as f32)),
            u_nu: f32x8::from(c.map(|c| c.u_nu as f32)),
        }
    }
}

/// Coordinates of 8 samples in a cut of the scattering tables at a fixed radius
/// ([`crate::simd::lanes`]): u_mu, u_mu_s, u_nu as in [`ScatteringCoordX8`] (the camera
/// slice, at a fixed mu_s too, reads only u_mu and u_nu).
#[derive(Clone, Copy, Debug)]
pub struct CutCoordX8 {
    pub u_mu: f32x8,
    pub u_mu_s: f32x8,
    pub u_nu: f32x8,
}

/// `a + b = s + e` exactly (Knuth's two-sum).
#[inline(always)]
fn two_sum(a: f32x8, b: f32x8) -> (f32x8, f32x8) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// The radial quantities of radius `r = r.hi + r.lo` (not clamped): `dr = r − bottom` and
/// `rho² = (r − bottom)(r + bottom) = p + p_lo` (double-f32).
#[inline(always)]
fn radial(shell: &ShellX8, r: RadiusX8) -> (f32x8, f32x8, f32x8) {
    let dr = ((r.hi - shell.bottom) - shell.bottom_lo) + r.lo;
    let (rp, rp_lo) = two_sum(r.hi, shell.bottom);
    let p = dr * rp;
    let p_lo = dr.mul_sub(rp, p) + dr * (rp_lo + shell.bottom_lo + r.lo);
    (dr, p, p_lo)
}

/// `r·mu = s + s_lo` for a double-f32 radius (FMA two-product, plus `r.lo·mu`).
#[inline(always)]
fn radius_times_cosine(r: RadiusX8, mu: f32x8) -> (f32x8, f32x8) {
    let s = r.hi * mu;
    (s, r.hi.mul_sub(mu, s) + r.lo * mu)
}

/// The ground discriminant `r²mu² − r² + bottom² = (r·mu)² − rho²` from `r·mu = s + s_lo`
/// and `rho² = p + p_lo`, with the leading terms subtracted exactly.
#[inline(always)]
fn ground_discriminant(s: f32x8, s_lo: f32x8, p: f32x8, p_lo: f32x8) -> f32x8 {
    let q = s * s;
    let q_lo = s.mul_sub(s, q) + (s + s) * s_lo;
    (q - p) + (q_lo - p_lo)
}

/// Distance to the ground from `s = r·mu`, its discriminant `disc = s² − rho²` and `rho²`:
/// `−s − safe_sqrt(disc)`, evaluated for `s < 0` as `(s² − max(disc, 0))/(−s + sqrt(disc))`
/// (`= rho²/(−s + sqrt(disc))` when disc ≥ 0), which does not cancel near `mu = −1`.
/// Not clamped at 0.
#[inline(always)]
fn ground_distance(s: f32x8, disc: f32x8, rho2: f32x8) -> f32x8 {
    let q = safe_sqrt(disc);
    let naive = -s - q;
    let num = disc.cmp_gt(f32x8::ZERO).blend(rho2, s * s);
    let stable = num / (q - s);
    s.cmp_lt(f32x8::ZERO).blend(stable, naive)
}

/// `(d − d_min)/(d_max − d_min)` clamped to [0, 1] (NaN → 0), 0 where the range is empty
/// (twin of the scalar `normalise`).
#[inline(always)]
fn normalise(d: f32x8, d_min: f32x8, d_max: f32x8) -> f32x8 {
    let range = d_max - d_min;
    let t = clamp_unit((d - d_min) / range);
    range.cmp_gt(f32x8::ZERO).blend(t, f32x8::ZERO)
}

/// `0.5/n + clamp(x, 0, 1)·(1 − 1/n)` (twin of [`crate::mapping::texcoord_from_unit_range`]).
#[inline(always)]
pub fn texcoord_from_unit_range_x8(x: f32x8, n: usize) -> f32x8 {
    let n = n as f64;
    clamp_unit(x).mul_add(
        f32x8::splat((1.0 - 1.0 / n) as f32),
        f32x8::splat((0.5 / n) as f32),
    )
}

/// Distance (km) from radius `r` along `mu` to the top boundary,
/// `d = max(−r·mu + sqrt(r²(mu² − 1) + top²), 0)`, r and mu not clamped (twin of
/// [`crate::mapping::distance_to_top_atmosphere_boundary`]). The discriminant is evaluated as
/// `(r·mu)² + (top − r)(top + r)`, exact to a few ulps for r ≤ top; for r > top it cancels
/// like the scalar one does (absolute error ~ε·r², so ~sqrt(ε)·r in d for rays grazing the
/// top from outside). NaN lanes give 0.
#[inline]
pub fn distance_to_top_x8(shell: &ShellX8, r: f32x8, mu: f32x8) -> f32x8 {
    let s = r * mu;
    let disc = s.mul_add(s, (shell.top - r) * (shell.top + r));
    max_zero(safe_sqrt(disc) - s)
}

/// The ground terms of a ray from radius `r` along `mu`: `s = r·mu`, the compensated ground
/// discriminant `disc = s² − rho²` ([`ground_discriminant`]) and `rho² = r² − bottom²`.
#[inline(always)]
fn ground_terms(shell: &ShellX8, r: RadiusX8, mu: f32x8) -> (f32x8, f32x8, f32x8) {
    let (_, p, p_lo) = radial(shell, r);
    let (s, s_lo) = radius_times_cosine(r, mu);
    (s, ground_discriminant(s, s_lo, p, p_lo), p + p_lo)
}

/// Distance (km) from radius `r` along `mu` to the ground,
/// `d = max(−r·mu − sqrt(r²(mu² − 1) + bottom²), 0)`, r and mu not clamped (twin of
/// [`crate::mapping::distance_to_bottom_atmosphere_boundary`]). Uses the compensated
/// discriminant and the non-cancelling form `rho²/(−r·mu + sqrt(disc))` (see the module doc).
/// NaN lanes give 0.
#[inline]
pub fn distance_to_bottom_x8(shell: &ShellX8, r: impl Into<RadiusX8>, mu: f32x8) -> f32x8 {
    let (s, disc, rho2) = ground_terms(shell, r.into(), mu);
    max_zero(ground_distance(s, disc, rho2))
}

/// Where a ray from radius `r` along `mu` meets the ground: the distance `d` (km, as
/// [`distance_to_bottom_x8`]) and the cosine there, `mu_ground = (r·mu + d)/bottom =
/// −sqrt(disc)/bottom` with `disc = (r·mu)² − (r² − bottom²)` compensated (the second form
/// does not cancel: `r·mu + d` would lose every bit for rays looking straight down). Only
/// meaningful for lanes whose ray hits the ground (see [`ray_intersects_ground_x8`]); the
/// cosine is clamped to [−1, 0].
#[inline]
pub fn ground_hit_x8(shell: &ShellX8, r: impl Into<RadiusX8>, mu: f32x8) -> (f32x8, f32x8) {
    let (s, disc, rho2) = ground_terms(shell, r.into(), mu);
    let d = max_zero(ground_distance(s, disc, rho2));
    let mu_ground = -(safe_sqrt(disc) / shell.bottom).fast_min(f32x8::ONE);
    (d, mu_ground)
}

/// Mask of the lanes whose ray hits the ground: `mu < 0 and r²(mu² − 1) + bottom² ≥ 0`, r and
/// mu not clamped (twin of [`crate::mapping::ray_intersects_ground`]). The discriminant is
/// compensated (see the module doc): it differs from the scalar f64 one by ~1e-7 km² at
/// Earth's radius, so the two disagree only for rays within ~1e-11 of the horizon in mu.
/// NaN lanes give false; lanes with an infinite r or mu use the plain formula in f32 (IEEE
/// semantics as in the scalar: `mu = −inf` hits the ground, `r = ±inf` does not unless
/// `mu < −1`).
#[inline]
pub fn ray_intersects_ground_x8(shell: &ShellX8, r: impl Into<RadiusX8>, mu: f32x8) -> f32x8 {
    let r = r.into();
    let (_, disc, _) = ground_terms(shell, r, mu);
    // Infinite inputs make the compensation terms NaN (inf − inf); there the plain formula
    // has the scalar's IEEE semantics.
    let b = shell.bottom;
    let plain = (r.hi * r.hi).mul_add(mu.mul_sub(mu, f32x8::ONE), b * b);
    let disc = disc.is_nan().blend(plain, disc);
    mu.cmp_lt(f32x8::ZERO) & disc.cmp_ge(f32x8::ZERO)
}

/// Transmittance table coordinates (u, v) of (r, mu) (twin of
/// [`crate::mapping::transmittance_uv`]): r clamped to [bottom, top], mu to [−1, 1],
/// `rho = sqrt(r² − bottom²)`, `d` the distance to the top, `u = texcoord((d − d_min)/(d_max −
/// d_min))` with `d_min = top − r`, `d_max = rho + H`, and `v = texcoord(rho/H)`.
#[inline]
pub fn transmittance_uv_x8(
    shell: &ShellX8,
    sizes: &TableSizes,
    r: impl Into<RadiusX8>,
    mu: f32x8,
) -> (f32x8, f32x8) {
    let r = shell.clamp_radius_x2(r.into());
    let mu = clamp_cosine(mu);
    let (_, p, p_lo) = radial(shell, r);
    let rho = safe_sqrt(p + p_lo);
    // The distance to the top as `distance_to_top_x8`, with `top − r` from both parts of r.
    let d_min = (shell.top - r.hi) - r.lo;
    let s = r.hi * mu;
    let d = max_zero(safe_sqrt(s.mul_add(s, d_min * (shell.top + r.hi))) - s);
    let x_mu = normalise(d, d_min, rho + shell.horizon_distance);
    let x_r = rho * shell.inv_horizon_distance;
    (
        texcoord_from_unit_range_x8(x_mu, sizes.transmittance_mu),
        texcoord_from_unit_range_x8(x_r, sizes.transmittance_r),
    )
}

/// The `u_mu_s` scattering coordinate alone (twin of [`crate::mapping::scattering_u_mu_s`]):
/// mu_s clamped to [−1, 1], `d` the distance to the top from the ground along mu_s,
/// `a = (d − d_min)/(d_max − d_min)` with `d_min = top − bottom`, `d_max = H`,
/// `u_mu_s = texcoord(max(1 − a/A, 0)/(1 + a))`.
#[inline]
pub fn scattering_u_mu_s_x8(shell: &ShellX8, sizes: &TableSizes, mu_s: f32x8) -> f32x8 {
    let mu_s = clamp_cosine(mu_s);
    let s = shell.bottom * mu_s;
    // bottom²(mu_s² − 1) + top² = (bottom·mu_s)² + H².
    let d = s.mul_add(s, shell.horizon_distance_sq).sqrt() - s;
    let a = (d - shell.thickness) / shell.mu_s_distance_range;
    let x = max_zero(f32x8::ONE - a / shell.mu_s_min_unit_distance) / (f32x8::ONE + a);
    texcoord_from_unit_range_x8(x, sizes.scattering_mu_s)
}

/// Scattering table coordinates of 8 samples (twin of [`crate::mapping::scattering_coord`],
/// Bruneton's `GetScatteringTextureUvwzFromRMuMuSNu`), r clamped to [bottom, top] and the
/// cosines to [−1, 1]:
/// * `u_r = texcoord(sqrt(rho/H))`, `rho = sqrt(r² − bottom²)` (see
///   [`crate::mapping::scattering_unit_r`]);
/// * `u_mu` see [`scattering_u_mu_x8`];
/// * `u_mu_s` see [`scattering_u_mu_s_x8`];
/// * `u_nu = (nu + 1)/2`.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn scattering_coord_x8(
    shell: &ShellX8,
    sizes: &TableSizes,
    r: impl Into<RadiusX8>,
    mu: f32x8,
    mu_s: f32x8,
    nu: f32x8,
    ground: f32x8,
) -> ScatteringCoordX8 {
    let r = shell.clamp_radius_x2(r.into());
    let (_, p, p_lo) = radial(shell, r);
    let rho = safe_sqrt(p + p_lo);
    ScatteringCoordX8 {
        u_r: texcoord_from_unit_range_x8(
            (rho * shell.inv_horizon_distance).sqrt(),
            sizes.scattering_r,
        ),
        u_mu: scattering_u_mu_x8(shell, sizes, r, mu, ground),
        u_mu_s: scattering_u_mu_s_x8(shell, sizes, mu_s),
        u_nu: scattering_u_nu_x8(nu),
    }
}

/// `u_nu = (clamp(nu, −1, 1) + 1)/2`.
#[inline(always)]
pub fn scattering_u_nu_x8(nu: f32x8) -> f32x8 {
    (clamp_cosine(nu) + f32x8::ONE) * f32x8::splat(0.5)
}

/// The `u_mu` scattering coordinate alone, r clamped to [bottom, top] and mu to [−1, 1], from
/// the distance to the nearest boundary: for lanes set in `ground` (rays that hit the ground,
/// a mask as from [`ray_intersects_ground_x8`]) `0.5 − 0.5·texcoord_{n/2}((d − (r −
/// bottom))/(rho − (r − bottom)))` with `d` the distance to the ground, otherwise `0.5 +
/// 0.5·texcoord_{n/2}((d − (top − r))/(rho + H − (top − r)))` with `d` the distance to the
/// top. Both halves are computed and the ground mask selects one per lane.
#[inline]
pub fn scattering_u_mu_x8(
    shell: &ShellX8,
    sizes: &TableSizes,
    r: impl Into<RadiusX8>,
    mu: f32x8,
    ground: f32x8,
) -> f32x8 {
    let r = shell.clamp_radius_x2(r.into());
    let mu = clamp_cosine(mu);
    let (dr, p, p_lo) = radial(shell, r);
    let dr = max_zero(dr);
    let rho2 = p + p_lo;
    let rho = safe_sqrt(rho2);
    let (s, s_lo) = radius_times_cosine(r, mu);
    // Rays that hit the ground: distance to the ground in [r − bottom, rho].
    let disc = ground_discriminant(s, s_lo, p, p_lo);
    let d_ground = ground_distance(s, disc, rho2);
    let x_ground = normalise(d_ground, dr, rho);
    // Rays that do not: distance to the top in [top − r, rho + H].
    let d_min_sky = (shell.top - r.hi) - r.lo;
    let d_sky = safe_sqrt(s.mul_add(s, d_min_sky * (shell.top + r.hi))) - s;
    let x_sky = normalise(d_sky, d_min_sky, rho + shell.horizon_distance);

    let x = ground.blend(x_ground, x_sky);
    let half = f32x8::splat(0.5);
    let sign = ground.blend(-half, half);
    let t = texcoord_from_unit_range_x8(x, sizes.scattering_mu / 2);
    t.mul_add(sign, half)
}

/// Irradiance table coordinates (u, v) of (r, mu_s) (twin of
/// [`crate::mapping::irradiance_uv`]): `u = texcoord((mu_s + 1)/2)`,
/// `v = texcoord((r − bottom)/(top − bottom))`, r clamped to [bottom, top], mu_s to [−1, 1].
#[inline]
pub fn irradiance_uv_x8(
    shell: &ShellX8,
    sizes: &TableSizes,
    r: f32x8,
    mu_s: f32x8,
) -> (f32x8, f32x8) {
    let r = shell.clamp_radius(r);
    let dr = max_zero((r - shell.bottom) - shell.bottom_lo);
    let x_r = dr * shell.inv_thickness;
    let half = f32x8::splat(0.5);
    let x_mu_s = clamp_cosine(mu_s).mul_add(half, half);
    (
        texcoord_from_unit_range_x8(x_mu_s, sizes.irradiance_mu_s),
        texcoord_from_unit_range_x8(x_r, sizes.irradiance_r),
    )
}

/// The transmittance table's u coordinate for 8 view cosines at one fixed radius r (twin of
/// the u of [`crate::mapping::transmittance_uv`]): with r fixed, `rho`, `d_min = top − r`,
/// `d_max = rho + H` and `top² − r²` are per-frame constants, and per lane
/// `d = max(sqrt((r·mu)² + top² − r²) − r·mu, 0)`,
/// `u = texcoord(clamp((d − d_min)/(d_max − d_min), 0, 1))` (0 where the range is empty).
#[derive(Clone, Copy, Debug)]
pub struct TransmittanceURow {
    r: f32x8,
    top2_minus_r2: f32x8,
    d_min: f32x8,
    inv_range: f32x8,
    texcoord_scale: f32x8,
    texcoord_offset: f32x8,
}

impl TransmittanceURow {
    /// The row at radius `r` (km, clamped to the shell), constants in f64.
    pub fn new(shell: &crate::mapping::Shell, sizes: &TableSizes, r: f64) -> TransmittanceURow {
        let r = crate::mapping::clamp_radius(shell, r);
        let (bottom, top) = (shell.bottom_radius_km, shell.top_radius_km);
        let rho = ((r - bottom) * (r + bottom)).max(0.0).sqrt();
        let d_min = top - r;
        let range = rho + shell.horizon_distance_km - d_min;
        let n = sizes.transmittance_mu as f64;
        let s = |x: f64| f32x8::splat(x as f32);
        TransmittanceURow {
            r: s(r),
            top2_minus_r2: s((top - r) * (top + r)),
            d_min: s(d_min),
            inv_range: s(if range > 0.0 { 1.0 / range } else { 0.0 }),
            texcoord_scale: s(1.0 - 1.0 / n),
            texcoord_offset: s(0.5 / n),
        }
    }

    /// u of 8 view cosines (clamped to [−1, 1]; NaN → u of 0 distance).
    #[inline(always)]
    pub fn u(&self, mu: f32x8) -> f32x8 {
        let s = self.r * clamp_cosine(mu);
        let d = max_zero(safe_sqrt(s.mul_add(s, self.top2_minus_r2)) - s);
        let x = clamp_unit((d - self.d_min) * self.inv_range);
        x.mul_add(self.texcoord_scale, self.texcoord_offset)
    }
}

/// What the renderer needs of 8 view rays from one fixed radius r (the camera inside the
/// atmosphere): [`CameraRowX8::view`].
#[derive(Clone, Copy, Debug)]
pub struct CameraRayX8 {
    /// Lanes whose ray hits the ground (as [`ray_intersects_ground_x8`]).
    pub ground: f32x8,
    /// The scattering `u_mu` coordinate (as [`scattering_u_mu_x8`] with that mask).
    pub u_mu: f32x8,
    /// For ground lanes: the distance to the ground (km) and the view cosine there (as
    /// [`ground_hit_x8`]); other lanes hold unused values.
    pub d_ground: f32x8,
    pub mu_ground: f32x8,
}

/// The radial constants of the scattering `u_mu` mapping and of the ground intersection at one
/// fixed radius r (km, clamped to the shell), computed once per frame in f64: `rho² = r² −
/// bottom²` as a double-f32, `rho`, `r − bottom`, `top − r`, `top + r` and the reciprocals of
/// the two distance ranges, so that per lane only the terms in mu remain (one compensated
/// discriminant shared by the ground test, the ground distance, `u_mu` and the cosine at the
/// ground).
#[derive(Clone, Copy, Debug)]
pub struct CameraRowX8 {
    r: RadiusX8,
    p: f32x8,
    p_lo: f32x8,
    dr: f32x8,
    inv_ground_range: f32x8,
    d_min_sky: f32x8,
    top_plus_r: f32x8,
    inv_sky_range: f32x8,
    inv_bottom: f32x8,
    half_scale: f32x8,
    half_offset: f32x8,
}

impl CameraRowX8 {
    /// The constants at radius `r` (km, clamped to the shell).
    pub fn new(shell: &crate::mapping::Shell, sizes: &TableSizes, r: f64) -> CameraRowX8 {
        let r = crate::mapping::clamp_radius(shell, r);
        let (bottom, top, h) = (
            shell.bottom_radius_km,
            shell.top_radius_km,
            shell.horizon_distance_km,
        );
        let rho2 = ((r - bottom) * (r + bottom)).max(0.0);
        let rho = rho2.sqrt();
        let dr = (r - bottom).max(0.0);
        let d_min_sky = top - r;
        let inv = |range: f64| if range > 0.0 { 1.0 / range } else { 0.0 };
        let s = |x: f64| f32x8::splat(x as f32);
        let p = rho2 as f32;
        let n = (sizes.scattering_mu / 2) as f64;
        CameraRowX8 {
            r: RadiusX8::splat(r),
            p: f32x8::splat(p),
            p_lo: s(rho2 - p as f64),
            dr: s(dr),
            inv_ground_range: s(inv(rho - dr)),
            d_min_sky: s(d_min_sky),
            top_plus_r: s(top + r),
            inv_sky_range: s(inv(rho + h - d_min_sky)),
            inv_bottom: s(1.0 / bottom),
            half_scale: s(1.0 - 1.0 / n),
            half_offset: s(0.5 / n),
        }
    }

    /// The ground test, `u_mu`, the distance to the ground and the cosine there for 8 view
    /// cosines (clamped to [−1, 1]).
    #[inline(always)]
    pub fn view(&self, mu: f32x8) -> CameraRayX8 {
        let mu = clamp_cosine(mu);
        let (s, disc, ground) = self.ground_terms(mu);
        let d_ground = max_zero(ground_distance(s, disc, self.p + self.p_lo));
        let x_ground = clamp_unit((d_ground - self.dr) * self.inv_ground_range);
        let d_sky = safe_sqrt(s.mul_add(s, self.d_min_sky * self.top_plus_r)) - s;
        let x_sky = clamp_unit((d_sky - self.d_min_sky) * self.inv_sky_range);
        let x = ground.blend(x_ground, x_sky);
        let half = f32x8::splat(0.5);
        let t = x.mul_add(self.half_scale, self.half_offset);
        CameraRayX8 {
            ground,
            u_mu: t.mul_add(ground.blend(-half, half), half),
            d_ground,
            mu_ground: -(safe_sqrt(disc) * self.inv_bottom).fast_min(f32x8::ONE),
        }
    }

    /// The ground test of [`Self::view`] alone: the lanes of the 8 view cosines (clamped to
    /// [−1, 1]) whose ray meets the ground.
    #[inline(always)]
    pub fn meets_ground(&self, mu: f32x8) -> f32x8 {
        self.ground_terms(clamp_cosine(mu)).2
    }

    /// `s = r·mu`, the compensated ground discriminant and the ground mask of clamped view
    /// cosines `mu`.
    #[inline(always)]
    fn ground_terms(&self, mu: f32x8) -> (f32x8, f32x8, f32x8) {
        let (s, s_lo) = radius_times_cosine(self.r, mu);
        let disc = ground_discriminant(s, s_lo, self.p, self.p_lo);
        let ground = mu.cmp_lt(f32x8::ZERO) & disc.cmp_ge(f32x8::ZERO);
        (s, disc, ground)
    }
}

/// `a·b − c·d` with an error of a few ulps of the result, also where the products cancel
/// (Kahan's FMA algorithm: `c·d = p + e` exactly, then `(a·b − p) − e`).
#[inline(always)]
fn difference_of_products(a: f32x8, b: f32x8, c: f32x8, d: f32x8) -> f32x8 {
    let p = c * d;
    let e = c.mul_sub(d, p);
    a.mul_sub(b, p) - e
}

/// A camera above the atmosphere (radius `r` > top) as [`AboveCameraX8::enter`] needs it: the
/// radius, its unit zenith `z` and the sun direction `s` (unit), splatted into lanes once per
/// frame (the radial constants in f64, rounded once).
#[derive(Clone, Copy, Debug)]
pub struct AboveCameraX8 {
    /// `r`, `r²` and `top²`, and `r² − top²` (km, km², double-f32).
    r: RadiusX8,
    r2: RadiusX8,
    top2: RadiusX8,
    r2_minus_top2: RadiusX8,
    inv_top: f32x8,
    zenith: Vec3x8,
    sun: Vec3x8,
}

/// Where 8 rays from a camera above the atmosphere enter it ([`AboveCameraX8::enter`]).
#[derive(Clone, Copy, Debug)]
pub struct EntryX8 {
    /// Lanes whose ray meets the atmosphere.
    pub hit: f32x8,
    /// The view cosine `mu'` and the sun zenith cosine `mu_s'` at the entry point (radius
    /// top); 0 in lanes that miss.
    pub mu: f32x8,
    pub mu_s: f32x8,
}

impl AboveCameraX8 {
    /// The camera at radius `r` (km, above `shell`'s top) with unit zenith `zenith` and the
    /// sun along `sun` (unit).
    pub fn new(
        shell: &crate::mapping::Shell,
        r: f64,
        zenith: glam::DVec3,
        sun: glam::DVec3,
    ) -> AboveCameraX8 {
        let top = shell.top_radius_km;
        let s = |x: f64| f32x8::splat(x as f32);
        let v = |v: glam::DVec3| Vec3x8::splat(v.as_vec3());
        AboveCameraX8 {
            r: RadiusX8::splat(r),
            r2: RadiusX8::splat(r * r),
            top2: RadiusX8::splat(top * top),
            r2_minus_top2: RadiusX8::splat((r - top) * (r + top)),
            inv_top: s(1.0 / top),
            zenith: v(zenith),
            sun: v(sun),
        }
    }

    /// The entry points of the rays `dir` (unit, SoA) and their cosine nu with the sun (lane
    /// twin of [`crate::mapping::enter_atmosphere`] for `r` > top, on the same directions).
    ///
    /// With `mu = z·d = −cos θ` (θ from the nadir) and `sin²θ = |d × z|²`, the ray meets the
    /// top sphere iff `mu < 0` and `disc = r²mu² − r² + top² ≥ 0`. The discriminant is
    /// evaluated in double-f32 as `top² − r²·sin²θ` where `sin θ < |mu|` and as
    /// `(r·mu)² − (r² − top²)` elsewhere: an f32 cosine near ±1 does not resolve the small
    /// angles from the nadir under which the planet is seen from far away, nor an f32 sine
    /// near 1 the rays that graze it from near by; the smaller of the two resolves the angle
    /// to ~1 ulp. The entry distance is `d = −r·mu − sqrt(disc)`, so `mu' = (r·mu + d)/top = −sqrt(disc)/top` and
    /// `mu_s' = (r·mu_s + d·nu)/top = (r·(mu_s − mu·nu) − sqrt(disc)·nu)/top` with
    /// `mu_s − mu·nu = (d × z)·(d × s)`: no form cancels the large `r·mu` against `d`, nor
    /// two cosines near ±1 against each other. The errors are a few f32 ulps of `b` and of
    /// the cosines, i.e. those of moving the f32 direction by ~1e-7 rad (which the f32
    /// direction carries already).
    #[inline(always)]
    pub fn enter(&self, dir: &Vec3x8) -> (EntryX8, f32x8) {
        let z = &self.zenith;
        let mu = dir.dot(*z);
        let nu = clamp_cosine(dir.dot(self.sun));
        // d × z, each component `a·b − c·d` accurate relative to itself: near the nadir the
        // two products cancel to ~θ.
        let w = Vec3x8::new(
            difference_of_products(dir.y, z.z, dir.z, z.y),
            difference_of_products(dir.z, z.x, dir.x, z.z),
            difference_of_products(dir.x, z.y, dir.y, z.x),
        );
        let sin2 = w.dot(w);
        // top² − r²·sin²θ, r²·sin²θ = b2 + b2_lo.
        let b2 = self.r2.hi * sin2;
        let b2_lo = self.r2.hi.mul_sub(sin2, b2) + self.r2.lo * sin2;
        let disc_sin = (self.top2.hi - b2) + (self.top2.lo - b2_lo);
        // (r·mu)² − (r² − top²), compensated as the ground discriminant.
        let (s_mu, s_mu_lo) = radius_times_cosine(self.r, mu);
        let c = &self.r2_minus_top2;
        let disc_cos = ground_discriminant(s_mu, s_mu_lo, c.hi, c.lo);
        let disc = sin2.cmp_lt(mu * mu).blend(disc_sin, disc_cos);
        let hit = mu.cmp_lt(f32x8::ZERO) & disc.cmp_ge(f32x8::ZERO);
        let q = safe_sqrt(disc);
        let mu_top = clamp_cosine(-q * self.inv_top);
        // mu_s − mu·nu = (d × z)·(d × s) (Binet–Cauchy, |d| = 1): small where d is near ±z
        // and accurate relative to |d × z|, unlike the difference of the two cosines.
        let mu_s_minus_mu_nu = w.dot(dir.cross(self.sun));
        let mu_s_top = clamp_cosine(self.r.hi.mul_sub(mu_s_minus_mu_nu, q * nu) * self.inv_top);
        let entry = EntryX8 {
            hit,
            mu: hit.blend(mu_top, f32x8::ZERO),
            mu_s: hit.blend(mu_s_top, f32x8::ZERO),
        };
        (entry, nu)
    }
}

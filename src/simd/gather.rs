//! Table lookups for 8 lanes: bilinear on [`Table2`] (transmittance, irradiance) and
//! quadrilinear on [`Table4`] (scattering), lane-wise twins of [`Table2::bilinear`],
//! [`Table4::sample`] and [`Table4::sample_radiance`] (mu_s blended by
//! [`crate::tables::mu_s_blend`]).
//!
//! Per lane the tap indices are computed in lanes (texel position `u·n − 0.5`, clamped,
//! floored, converted to i32), then the taps are read per lane into SoA arrays and blended
//! with FMAs. On each axis the first tap is clamped to `n − 2` (weight of the second up to 1)
//! rather than the second to `n − 1` (as the scalar code does): the value is the same, and the
//! two taps are always adjacent, so the two mu_s neighbours of a 4D tap (and the two x
//! neighbours of a 2D tap) are one contiguous run of 6 elements (2 texels × 3 channels).
//!
//! The reads are unchecked (`get_unchecked`) after one bounds assertion per call on the
//! table's shape, which together with the index clamp bounds every read; the `_checked`
//! variants do the same with bounds-checked reads (see the throughput printed by
//! `tests/simd_agreement.rs`).

use super::mapping::{CutCoordX8, ScatteringCoordX8};
use super::{clamp_nan_low, ShellX8};
use crate::mapping::TableSizes;
use crate::tables::lanes::{CameraSlice, LaneRow, ScatteringSlab};
use crate::tables::{MuSBlend, ScatteringTable, Table2, Table4, Texel, CHANNELS};
use half::f16;
use half::slice::HalfFloatSliceExt;
use wide::{f32x8, i32x8};

/// A table element that can be converted 8 lanes at a time (f16 with F16C via `half`'s bulk
/// conversion).
pub trait GatherTexel: Texel + Default {
    /// The 8 elements as f32 lanes.
    fn to_f32x8(x: [Self; 8]) -> f32x8;
}

impl GatherTexel for f32 {
    #[inline(always)]
    fn to_f32x8(x: [f32; 8]) -> f32x8 {
        f32x8::from(x)
    }
}

impl GatherTexel for f16 {
    #[inline(always)]
    fn to_f32x8(x: [f16; 8]) -> f32x8 {
        let mut out = [0.0f32; 8];
        x.convert_to_f32_slice(&mut out);
        f32x8::from(out)
    }
}

/// The taps of 8 lanes on one axis: first texel (second = first + 1) and the weight of the
/// second.
#[derive(Clone, Copy, Debug)]
pub struct AxisTapsX8 {
    pub i0: i32x8,
    pub f: f32x8,
}

/// Taps for a position `x` in texel units, clamped to [0, n − 1] (NaN → 0): `i0 =
/// min(floor(x), n − 2)`, `f = x − i0` (twin of [`crate::tables::node_axis`], same value with
/// the first tap clamped instead of the second). Needs n ≥ 2.
#[inline(always)]
pub fn node_axis_x8(x: f32x8, n: usize) -> AxisTapsX8 {
    debug_assert!(n >= 2);
    let x = clamp_nan_low(x, f32x8::ZERO, f32x8::splat((n - 1) as f32));
    let i0 = x.floor().fast_min(f32x8::splat((n - 2) as f32));
    AxisTapsX8 {
        i0: i0.fast_trunc_int(),
        f: x - i0,
    }
}

/// Taps of texture coordinate `u` on an axis of `n` texels: position `u·n − 0.5` (twin of
/// [`crate::tables::axis`]).
#[inline(always)]
pub fn axis_x8(u: f32x8, n: usize) -> AxisTapsX8 {
    node_axis_x8(u.mul_add(f32x8::splat(n as f32), f32x8::splat(-0.5)), n)
}

/// Taps on the nu axis of a scattering table: position `u_nu·(n − 1)` (twin of
/// [`crate::tables::nu_axis`]).
#[inline(always)]
pub fn nu_axis_x8(u_nu: f32x8, n: usize) -> AxisTapsX8 {
    node_axis_x8(u_nu * f32x8::splat((n - 1) as f32), n)
}

/// `x^(1/8)` lane by lane by three square roots (twin of [`crate::tables::eighth_root`]; NaN
/// and negative lanes give 0).
#[inline(always)]
pub fn eighth_root_x8(x: f32x8) -> f32x8 {
    x.fast_max(f32x8::ZERO).sqrt().sqrt().sqrt()
}

/// `x⁸` by three squarings.
#[inline(always)]
fn pow8(x: f32x8) -> f32x8 {
    let x2 = x * x;
    let x4 = x2 * x2;
    x4 * x4
}

/// The mu_s blend of the radiance tables lane by lane (twin of
/// [`crate::tables::mu_s_blend_with_roots`], same operations): from the texels `a`, `b`, their
/// eighth roots and the weight f of b, with `m = max(a, b)`, `a' = max(a, m/16)`,
/// `b' = max(b, m/16)`: `P = ((1 − f)·a'^{1/8} + f·b'^{1/8})⁸ − (1 − f)(a' − a) − f(b' − b)`
/// (evaluated as `a + (P(f) − P(0)) − f((b' − b) − (a' − a))`, exactly a at f = 0),
/// `L = (1 − f)a + f b`, `blend = max(L + w·(P − L), 0)`, w ramping from 0 to 1 as the ratio
/// of the raised roots goes from `1.5^{1/8}` to `4^{1/8}`.
#[inline(always)]
pub fn mu_s_blend_x8(a: f32x8, b: f32x8, root_a: f32x8, root_b: f32x8, f: f32x8) -> f32x8 {
    // (m/16)^(1/8) = m^(1/8)/sqrt(2).
    let low_root = root_a.max(root_b) * f32x8::splat(std::f32::consts::FRAC_1_SQRT_2);
    let (ra, rb) = (root_a.max(low_root), root_b.max(low_root));
    // The power mean's rise from f = 0, so that the blend is a itself there.
    let rise = pow8((rb - ra).mul_add(f, ra)) - pow8(ra);
    let low = a.max(b) * f32x8::splat((1.0 / crate::tables::MU_S_BLEND_MAX_RATIO) as f32);
    let (ca, cb) = (
        (low - a).fast_max(f32x8::ZERO),
        (low - b).fast_max(f32x8::ZERO),
    );
    let power = (cb - ca).mul_add(-f, rise) + a;
    let (hi, lo) = (ra.max(rb), ra.min(rb));
    let w = ((hi - f32x8::splat(RAMP_LOW) * lo) * f32x8::splat(RAMP_SCALE)
        / lo.fast_max(f32x8::splat(f32::MIN_POSITIVE)))
    .fast_max(f32x8::ZERO)
    .fast_min(f32x8::ONE);
    let linear = (b - a).mul_add(f, a);
    (power - linear).mul_add(w, linear).fast_max(f32x8::ZERO)
}

/// [`crate::tables`]' ramp constants in f32.
const RAMP_LOW: f32 = 1.051_991_4;
const RAMP_SCALE: f32 = (1.0 / (1.189_207_115_002_721 - 1.051_991_365_316_131)) as f32;

/// `a + (b − a)·f`.
#[inline(always)]
fn lerp(a: f32x8, b: f32x8, f: f32x8) -> f32x8 {
    (b - a).mul_add(f, a)
}

/// Reads, for each lane and each of the `K` offsets, the 6 elements at `base[lane] + offset`,
/// transposed into lanes: `out[k][j]` lane `l` is `data[base[l] + offsets[k] + j]`.
///
/// `CHECKED = false` reads without bounds checks; the caller guarantees
/// `base[l] + offsets[k] + 6 ≤ data.len()` for every lane and offset.
#[inline(always)]
fn gather6<T: GatherTexel, const K: usize, const CHECKED: bool>(
    data: &[T],
    base: i32x8,
    offsets: &[usize; K],
) -> [[f32x8; 6]; K] {
    let mut raw = [[[T::default(); 8]; 6]; K];
    for (lane, &b) in base.to_array().iter().enumerate() {
        let b = b as usize;
        for (k, &off) in offsets.iter().enumerate() {
            let o = b + off;
            let run: &[T] = if CHECKED {
                &data[o..o + 6]
            } else {
                debug_assert!(o + 6 <= data.len(), "tap {o} of {}", data.len());
                // SAFETY: the callers clamp every tap index so that `o + 6 ≤ data.len()`
                // (each first tap is at most n − 2 on its axis, and they assert the table's
                // shape against `data.len()` once per call; see `checked_shape` and
                // `bilinear_impl`); checked above in debug builds.
                unsafe { data.get_unchecked(o..o + 6) }
            };
            for (dst, &x) in raw[k].iter_mut().zip(run) {
                dst[lane] = x;
            }
        }
    }
    raw.map(|taps| taps.map(T::to_f32x8))
}

/// The taps of a quadrilinear lookup of 8 lanes in a table of a given shape: the element
/// index of each lane's first corner, the offsets of the 8 (r, mu, nu) corners (each a run
/// holding both mu_s taps), and the weights on each axis.
#[derive(Clone, Copy, Debug)]
struct QuadTaps {
    base: i32x8,
    offsets: [usize; 8],
    r: f32x8,
    mu: f32x8,
    mu_s: f32x8,
    nu: f32x8,
}

/// Checks that `table`'s data matches its sizes (which bounds every read of
/// [`blend_quad`]; see its SAFETY comment) and returns its shape.
#[inline(always)]
fn checked_shape<T: GatherTexel>(table: &Table4<T>) -> (usize, usize, usize, usize) {
    let (n_r, n_mu, n_mu_s, n_nu) = (table.n_r, table.n_mu, table.n_mu_s, table.n_nu);
    let len = n_r * n_mu * n_mu_s * n_nu * CHANNELS;
    // Bounds every read: with each first tap in [0, n − 2], the last element read is
    // element 2 of texel (n_r − 1, n_mu − 1, n_mu_s − 1, n_nu − 1), index len − 1.
    assert!(
        n_r >= 2 && n_mu >= 2 && n_mu_s >= 2 && n_nu >= 2,
        "scattering table axes must have at least 2 texels"
    );
    assert!(
        table.data.len() >= len && len <= i32::MAX as usize,
        "scattering table data ({}) does not match its sizes ({len})",
        table.data.len()
    );
    (n_r, n_mu, n_mu_s, n_nu)
}

#[inline(always)]
fn quad_taps(
    (n_r, n_mu, n_mu_s, n_nu): (usize, usize, usize, usize),
    c: &ScatteringCoordX8,
) -> QuadTaps {
    let r = axis_x8(c.u_r, n_r);
    let mu = axis_x8(c.u_mu, n_mu);
    let mu_s = axis_x8(c.u_mu_s, n_mu_s);
    let nu = nu_axis_x8(c.u_nu, n_nu);
    let base = ((((r.i0 * n_mu as i32) + mu.i0) * n_nu as i32 + nu.i0) * n_mu_s as i32 + mu_s.i0)
        * CHANNELS as i32;
    let s_nu = n_mu_s * CHANNELS;
    let s_mu = n_nu * s_nu;
    let s_r = n_mu * s_mu;
    // Corner k = 4·(r + 1 tap) + 2·(mu + 1 tap) + (nu + 1 tap); each run holds both mu_s taps.
    let offsets: [usize; 8] =
        std::array::from_fn(|k| (k >> 2) * s_r + ((k >> 1) & 1) * s_mu + (k & 1) * s_nu);
    QuadTaps {
        base,
        offsets,
        r: r.f,
        mu: mu.f,
        mu_s: mu_s.f,
        nu: nu.f,
    }
}

/// Gathers the taps of `q` from `table` (whose shape [`checked_shape`] has checked and
/// [`quad_taps`] has used) and blends them in the order mu_s (by [`mu_s_blend_x8`] if
/// `MU_S_BLEND`, else linearly), mu, r, nu.
#[inline(always)]
fn blend_quad<T: GatherTexel, const CHECKED: bool, const MU_S_BLEND: bool>(
    table: &Table4<T>,
    q: &QuadTaps,
) -> [f32x8; 3] {
    let taps = gather6::<T, 8, CHECKED>(&table.data, q.base, &q.offsets);
    let unscale = f32x8::splat(table.unscale() as f32);
    std::array::from_fn(|ch| {
        let t: [f32x8; 8] = std::array::from_fn(|k| {
            let (a, b) = (taps[k][ch], taps[k][3 + ch]);
            if MU_S_BLEND {
                mu_s_blend_x8(a, b, eighth_root_x8(a), eighth_root_x8(b), q.mu_s)
            } else {
                lerp(a, b, q.mu_s)
            }
        });
        let trilinear = |n: usize| {
            let a = lerp(t[n], t[2 + n], q.mu);
            let b = lerp(t[4 + n], t[6 + n], q.mu);
            lerp(a, b, q.r)
        };
        lerp(trilinear(0), trilinear(1), q.nu) * unscale
    })
}

#[inline(always)]
fn sample_scattering_impl<T: GatherTexel, const CHECKED: bool, const MU_S_BLEND: bool>(
    table: &Table4<T>,
    c: &ScatteringCoordX8,
) -> [f32x8; 3] {
    let q = quad_taps(checked_shape(table), c);
    blend_quad::<T, CHECKED, MU_S_BLEND>(table, &q)
}

/// Two quadrilinear lookups at the same coordinates in two tables of the same shape (the
/// combined scattering and the single Mie scattering): the taps are computed once.
#[inline(always)]
fn sample_pair_impl<T: GatherTexel>(
    a: &Table4<T>,
    b: &Table4<T>,
    c: &ScatteringCoordX8,
) -> ([f32x8; 3], [f32x8; 3]) {
    let shape = checked_shape(a);
    assert_eq!(shape, checked_shape(b), "paired tables differ in shape");
    let q = quad_taps(shape, c);
    (
        blend_quad::<T, false, true>(a, &q),
        blend_quad::<T, false, true>(b, &q),
    )
}

/// The combined scattering and the single Mie scattering at the same 8 coordinates (twin of
/// [`crate::tables::TableSet::scattering`] after the mapping): one tap computation, two
/// gathers. Tables of mixed precision take two separate lookups.
///
/// Panics if a table's data does not match its sizes, or the two differ in shape.
#[inline]
pub fn sample_scattering_pair_x8(
    scattering: &ScatteringTable,
    mie: &ScatteringTable,
    coord: &ScatteringCoordX8,
) -> ([f32x8; 3], [f32x8; 3]) {
    match (scattering, mie) {
        (ScatteringTable::F16(a), ScatteringTable::F16(b)) => sample_pair_impl(a, b, coord),
        (ScatteringTable::F32(a), ScatteringTable::F32(b)) => sample_pair_impl(a, b, coord),
        _ => (
            sample_scattering_table_x8(scattering, coord),
            sample_scattering_table_x8(mie, coord),
        ),
    }
}

/// Quadrilinear lookup of 8 samples at (u_r, u_mu, u_mu_s, u_nu), RGB lanes (twin of
/// [`Table4::sample`]): on each axis taps `i0 = min(floor(x), n − 2)`, `i0 + 1` with weight
/// `f = x − i0`, `x = clamp(u·n − 0.5, 0, n − 1)` (nu: `x = clamp(u_nu·(n_nu − 1), 0, n_nu −
/// 1)`); per lane 16 taps (2 nu slices × 8 (r, mu, mu_s) corners), blended in the order mu_s,
/// mu, r, nu, times `2^−scale_log2`.
///
/// Panics if the table's data does not match its sizes or an axis has fewer than 2 texels.
#[inline]
pub fn sample_scattering_x8<T: GatherTexel>(
    table: &Table4<T>,
    coord: &ScatteringCoordX8,
) -> [f32x8; 3] {
    sample_scattering_impl::<T, false, false>(table, coord)
}

/// [`sample_scattering_x8`] with bounds-checked reads (same result).
#[inline]
pub fn sample_scattering_x8_checked<T: GatherTexel>(
    table: &Table4<T>,
    coord: &ScatteringCoordX8,
) -> [f32x8; 3] {
    sample_scattering_impl::<T, true, false>(table, coord)
}

/// The radiance lookup of 8 samples (twin of [`Table4::sample_radiance`]): as
/// [`sample_scattering_x8`] with each pair of mu_s taps blended by [`mu_s_blend_x8`].
#[inline]
pub fn sample_radiance_x8<T: GatherTexel>(
    table: &Table4<T>,
    coord: &ScatteringCoordX8,
) -> [f32x8; 3] {
    sample_scattering_impl::<T, false, true>(table, coord)
}

/// [`sample_radiance_x8`] on a table of either precision (twin of
/// [`ScatteringTable::sample`]).
#[inline]
pub fn sample_scattering_table_x8(
    table: &ScatteringTable,
    coord: &ScatteringCoordX8,
) -> [f32x8; 3] {
    match table {
        ScatteringTable::F32(t) => sample_radiance_x8(t, coord),
        ScatteringTable::F16(t) => sample_radiance_x8(t, coord),
    }
}

#[inline(always)]
fn bilinear_impl<const CHECKED: bool>(table: &Table2, u: f32x8, v: f32x8) -> [f32x8; 3] {
    let (w, h) = (table.width, table.height);
    let len = w * h * CHANNELS;
    // Bounds every read below: with x0 ≤ w − 2 and y0 ≤ h − 2 the last element read is
    // element 2 of texel (w − 1, h − 1), index len − 1.
    assert!(
        w >= 2 && h >= 2,
        "2D table axes must have at least 2 texels"
    );
    assert!(
        table.data.len() >= len && len <= i32::MAX as usize,
        "2D table data ({}) does not match its sizes ({len})",
        table.data.len()
    );
    let x = axis_x8(u, w);
    let y = axis_x8(v, h);
    let base = (y.i0 * w as i32 + x.i0) * CHANNELS as i32;
    let rows = gather6::<f32, 2, CHECKED>(&table.data, base, &[0, w * CHANNELS]);
    std::array::from_fn(|ch| {
        let a = lerp(rows[0][ch], rows[0][3 + ch], x.f);
        let b = lerp(rows[1][ch], rows[1][3 + ch], x.f);
        lerp(a, b, y.f)
    })
}

/// Bilinear lookup of 8 samples at texture coordinates (u, v), clamp-to-edge, RGB lanes (twin
/// of [`Table2::bilinear`]): taps `x0 = min(floor(x), w − 2)`, `x0 + 1` with weight `x − x0`,
/// `x = clamp(u·w − 0.5, 0, w − 1)`, the same in v; blended in u, then v.
///
/// Panics if the table's data does not match its sizes or an axis has fewer than 2 texels.
#[inline]
pub fn bilinear_x8(table: &Table2, u: f32x8, v: f32x8) -> [f32x8; 3] {
    bilinear_impl::<false>(table, u, v)
}

/// [`bilinear_x8`] with bounds-checked reads (same result).
#[inline]
pub fn bilinear_x8_checked(table: &Table2, u: f32x8, v: f32x8) -> [f32x8; 3] {
    bilinear_impl::<true>(table, u, v)
}

/// Transmittance to the top at texture coordinates (u, v) (see
/// [`super::transmittance_uv_x8`]): [`bilinear_x8`] on the transmittance table.
#[inline]
pub fn sample_transmittance_x8(table: &Table2, u: f32x8, v: f32x8) -> [f32x8; 3] {
    bilinear_x8(table, u, v)
}

/// Indirect ground irradiance at texture coordinates (u, v) (see
/// [`super::irradiance_uv_x8`]): [`bilinear_x8`] on the irradiance table.
#[inline]
pub fn sample_irradiance_x8(table: &Table2, u: f32x8, v: f32x8) -> [f32x8; 3] {
    bilinear_x8(table, u, v)
}

/// T(r, mu) to the top for 8 lanes (twin of [`crate::tables::TableSet::transmittance_to_top`]):
/// [`super::transmittance_uv_x8`] then [`sample_transmittance_x8`].
#[inline]
pub fn transmittance_to_top_x8(
    shell: &ShellX8,
    sizes: &TableSizes,
    table: &Table2,
    r: impl Into<super::RadiusX8>,
    mu: f32x8,
) -> [f32x8; 3] {
    let (u, v) = super::transmittance_uv_x8(shell, sizes, r, mu);
    sample_transmittance_x8(table, u, v)
}

/// `a + (b − a)·f` of one lane's 8 channels with a scalar weight.
#[inline(always)]
fn lerp_lanes(a: f32x8, b: f32x8, f: f32) -> f32x8 {
    lerp(a, b, f32x8::splat(f))
}

/// Texel `i` of a lane-layout table, read without a bounds check.
///
/// The callers bound every index by construction: each axis' first tap is clamped to
/// `[0, n − 2]` by [`node_axis_x8`] (NaN → 0), so the largest index a lookup forms is the last
/// texel of its table, whose length they assert against its shape once per call.
#[inline(always)]
fn texel(texels: &[f32x8], i: usize) -> f32x8 {
    debug_assert!(i < texels.len(), "texel {i} of {}", texels.len());
    // SAFETY: `i < texels.len()` (see above: the callers' clamped taps and shape assertion;
    // checked in debug builds).
    unsafe { *texels.get_unchecked(i) }
}

/// The blend coefficients of texel pair `i` of a slab, read without a bounds check (twin of
/// [`texel`]: `pairs` has the length of the slab's texels, asserted once per call).
#[inline(always)]
fn pair_coefficients(pairs: &[[f32x8; 4]], i: usize) -> [f32x8; 4] {
    debug_assert!(i < pairs.len(), "pair {i} of {}", pairs.len());
    // SAFETY: `i < pairs.len()`: the same clamped taps as `texel`, and the caller asserts
    // `pairs.len() == texels.len()` (checked in debug builds).
    unsafe { *pairs.get_unchecked(i) }
}

/// Whether texel pair `i` of a slab blends linearly, read without a bounds check (twin of
/// [`texel`]: `linear_pairs` has the length of the slab's texels, asserted once per call).
#[inline(always)]
fn pair_is_linear(linear_pairs: &[bool], i: usize) -> bool {
    debug_assert!(i < linear_pairs.len(), "pair {i} of {}", linear_pairs.len());
    // SAFETY: `i < linear_pairs.len()`: the same clamped taps as `texel`, and the caller
    // asserts `linear_pairs.len() == texels.len()` (checked in debug builds).
    unsafe { *linear_pairs.get_unchecked(i) }
}

/// The per-lane results (each an `f32x8` of `[S_r, S_g, S_b, M_r, M_g, M_b, 0, 0]`) as SoA
/// lanes: (combined scattering RGB, single Mie RGB).
#[inline(always)]
fn texels_to_soa(per_lane: [f32x8; 8]) -> ([f32x8; 3], [f32x8; 3]) {
    let t = f32x8::transpose(per_lane);
    ([t[0], t[1], t[2]], [t[3], t[4], t[5]])
}

/// Trilinear lookup of 8 samples at (u_mu, u_mu_s, u_nu) in a scattering slab (twin of
/// [`ScatteringSlab::sample`]): per lane 4 texel pairs (each `f32x8` holding both tables),
/// blended in the order mu_s (from the pairs' stored coefficients,
/// `max(k0 + f·k1 + (α + f·Δ)⁸, 0)`, [`crate::tables::mu_s_blend_pair`], or linearly as the
/// slab's `mu_s_blend` says), mu, nu (linearly)
/// with the lane's weights broadcast, then transposed into SoA lanes. Returns (combined
/// scattering, single Mie).
#[inline(always)]
pub fn sample_slab_x8(slab: &ScatteringSlab, c: &CutCoordX8) -> ([f32x8; 3], [f32x8; 3]) {
    let (n_mu, n_mu_s, n_nu) = (slab.n_mu, slab.n_mu_s, slab.n_nu);
    assert!(n_mu >= 2 && n_mu_s >= 2 && n_nu >= 2 && slab.texels.len() == n_mu * n_mu_s * n_nu);
    let mu = axis_x8(c.u_mu, n_mu);
    let mu_s = axis_x8(c.u_mu_s, n_mu_s);
    let nu = nu_axis_x8(c.u_nu, n_nu);
    let base = (mu.i0 * n_nu as i32 + nu.i0) * n_mu_s as i32 + mu_s.i0;
    let (s_nu, s_mu) = (n_mu_s, n_nu * n_mu_s);
    let (base, f_mu, f_mu_s, f_nu) = (
        base.to_array(),
        mu.f.to_array(),
        mu_s.f.to_array(),
        nu.f.to_array(),
    );
    let (t, pairs, linear_pairs) = (&slab.texels, &slab.pairs, &slab.linear_pairs);
    let power_mean = slab.mu_s_blend == MuSBlend::PowerMean;
    if power_mean {
        assert!(pairs.len() == t.len() && linear_pairs.len() == t.len());
    }
    let mut per_lane = [f32x8::ZERO; 8];
    for (l, out) in per_lane.iter_mut().enumerate() {
        let b = base[l] as usize;
        let f = f32x8::splat(f_mu_s[l]);
        // Where the lane's four pairs blend linearly, their texels give the same values as the
        // coefficients (see `ScatteringSlab::linear_pairs`) from half the bytes.
        let power_mean = power_mean && {
            let linear = |o: usize| pair_is_linear(linear_pairs, b + o);
            !(linear(0) && linear(s_mu) && linear(s_nu) && linear(s_mu + s_nu))
        };
        let pair = |o: usize| {
            let i = b + o;
            if power_mean {
                let [alpha, delta, k0, k1] = pair_coefficients(pairs, i);
                (pow8(delta.mul_add(f, alpha)) + k1.mul_add(f, k0)).fast_max(f32x8::ZERO)
            } else {
                lerp(texel(t, i), texel(t, i + 1), f)
            }
        };
        let nu0 = lerp_lanes(pair(0), pair(s_mu), f_mu[l]);
        let nu1 = lerp_lanes(pair(s_nu), pair(s_mu + s_nu), f_mu[l]);
        *out = lerp_lanes(nu0, nu1, f_nu[l]);
    }
    texels_to_soa(per_lane)
}

/// Bilinear lookup of 8 samples at (u_mu, u_nu) in a camera slice (twin of
/// [`CameraSlice::sample`]): per lane 4 texels blended in mu then nu, transposed into SoA
/// lanes. Returns (combined scattering, single Mie).
#[inline(always)]
pub fn sample_slice_x8(slice: &CameraSlice, c: &CutCoordX8) -> ([f32x8; 3], [f32x8; 3]) {
    let (n_mu, n_nu) = (slice.n_mu, slice.n_nu);
    assert!(n_mu >= 2 && n_nu >= 2 && slice.texels.len() == n_mu * n_nu);
    let mu = axis_x8(c.u_mu, n_mu);
    let nu = nu_axis_x8(c.u_nu, n_nu);
    let base = (mu.i0 * n_nu as i32 + nu.i0).to_array();
    let (f_mu, f_nu) = (mu.f.to_array(), nu.f.to_array());
    let t = &slice.texels;
    let mut per_lane = [f32x8::ZERO; 8];
    for (l, out) in per_lane.iter_mut().enumerate() {
        let b = base[l] as usize;
        let nu0 = lerp_lanes(texel(t, b), texel(t, b + n_nu), f_mu[l]);
        let nu1 = lerp_lanes(texel(t, b + 1), texel(t, b + n_nu + 1), f_mu[l]);
        *out = lerp_lanes(nu0, nu1, f_nu[l]);
    }
    texels_to_soa(per_lane)
}

/// Linear lookup of 8 samples at texture coordinate u in a [`LaneRow`] (twin of
/// [`LaneRow::sample`], and of [`Table2::bilinear`] at the row's v): per lane 2 texels blended
/// with the lane's weight broadcast, transposed into SoA lanes.
#[inline(always)]
pub fn linear_lanes_x8(row: &LaneRow, u: f32x8) -> [f32x8; 3] {
    let n = row.texels.len();
    assert!(n >= 2);
    let x = axis_x8(u, n);
    let (base, f) = (x.i0.to_array(), x.f.to_array());
    let t = &row.texels;
    let mut per_lane = [f32x8::ZERO; 8];
    for (l, out) in per_lane.iter_mut().enumerate() {
        let b = base[l] as usize;
        *out = lerp_lanes(texel(t, b), texel(t, b + 1), f[l]);
    }
    let t = f32x8::transpose(per_lane);
    [t[0], t[1], t[2]]
}

/// The bytes `table[idx[l]]` of 8 lanes as i32 lanes, indices clamped to `[0, table.len() − 4]`
/// (a byte table read this way needs 3 bytes of padding after its last entry): 8 scalar
/// reads. (An AVX2 `vpgatherdd` of the 4 bytes at each index was the slower choice on Zen 1,
/// where the three gathers of a packet's display encoding cost 3.5 % of the ground-noon
/// frame: 15.03 → 14.50 ms with scalar reads.)
///
/// Panics if `table` is shorter than 4 bytes or longer than `i32::MAX`.
#[inline(always)]
pub fn bytes_x8(table: &[u8], idx: i32x8) -> i32x8 {
    assert!(table.len() >= 4 && table.len() <= i32::MAX as usize);
    let last = (table.len() - 4) as i32;
    let idx = idx.max(i32x8::ZERO).min(i32x8::splat(last));
    i32x8::from(idx.to_array().map(|i| i32::from(table[i as usize])))
}

#[cfg(test)]
mod byte_tests {
    use super::*;

    #[test]
    fn bytes_x8_reads_the_indexed_bytes_and_clamps() {
        let table: Vec<u8> = (0..300u32).map(|i| (i * 7 % 251) as u8).collect();
        let idx = i32x8::from([0, 1, 2, 150, 295, 296, -5, i32::MAX]);
        let got = bytes_x8(&table, idx).to_array();
        let want = [0, 1, 2, 150, 295, 296, 0, 296].map(|i: usize| i32::from(table[i]));
        assert_eq!(got, want);
    }
}

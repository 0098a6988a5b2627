//! Lane twins of the full-table lookups, [`Table2::bilinear`] and [`Table4::sample`] /
//! [`Table4::sample_radiance`], with bounds-checked reads.
//!
//! The renderer does not use them (it reads the cuts of [`super`]); they are here as the
//! baseline of the `sampling` bench (what a cut saves over the full quadrilinear lookup), as
//! what `tests/simd_agreement.rs` checks against the scalar lookups, and for code that must
//! read a 2D table at arbitrary coordinates.
//!
//! On each axis the first tap is clamped to `n − 2` (weight of the second up to 1) rather than
//! the second to `n − 1` (as the scalar code does): the value is the same, and the two taps
//! are adjacent, so the two mu_s neighbours of a 4D tap (and the two x neighbours of a 2D tap)
//! are one contiguous run of 6 elements (2 texels × 3 channels).

use super::{axis_x8, nu_axis_x8};
use crate::mapping::TableSizes;
use crate::simd::blend::{eighth_root_x8, lerp, mu_s_blend_x8};
use crate::simd::mapping::ScatteringCoordX8;
use crate::simd::vec3::Vec3x8;
use crate::simd::{RadiusX8, ShellX8};
use crate::tables::{ScatteringTable, Table2, Table4, Texel, TransmittanceTable, CHANNELS};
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

/// Reads, for each lane and each of the `K` offsets, the 6 elements at `base[lane] + offset`,
/// transposed into lanes: `out[k][j]` lane `l` is `data[base[l] + offsets[k] + j]`.
#[inline(always)]
fn gather6<T: GatherTexel, const K: usize>(
    data: &[T],
    base: i32x8,
    offsets: &[usize; K],
) -> [[f32x8; 6]; K] {
    let mut raw = [[[T::default(); 8]; 6]; K];
    for (lane, &b) in base.to_array().iter().enumerate() {
        let b = b as usize;
        for (k, &off) in offsets.iter().enumerate() {
            let o = b + off;
            for (dst, &x) in raw[k].iter_mut().zip(&data[o..o + 6]) {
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

/// The shape of `table`, checked: at least 2 texels per axis and data matching the sizes.
#[inline(always)]
fn checked_shape<T: GatherTexel>(table: &Table4<T>) -> (usize, usize, usize, usize) {
    let (n_r, n_mu, n_mu_s, n_nu) = (table.n_r, table.n_mu, table.n_mu_s, table.n_nu);
    let len = [n_r, n_mu, n_mu_s, n_nu, CHANNELS]
        .iter()
        .try_fold(1usize, |p, n| p.checked_mul(*n));
    let axes_ok = [n_r, n_mu, n_mu_s, n_nu]
        .iter()
        .all(|n| (2..=super::MAX_AXIS_TEXELS).contains(n));
    assert!(
        axes_ok && len == Some(table.data.len()) && table.data.len() <= i32::MAX as usize,
        "scattering table data ({}) does not match its sizes {:?}",
        table.data.len(),
        (n_r, n_mu, n_mu_s, n_nu)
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

/// Gathers the taps of `q` from `table` and blends them in the order mu_s (by
/// [`mu_s_blend_x8`] if `MU_S_BLEND`, else linearly), mu, r, nu.
#[inline(always)]
fn blend_quad<T: GatherTexel, const MU_S_BLEND: bool>(table: &Table4<T>, q: &QuadTaps) -> Vec3x8 {
    let taps = gather6::<T, 8>(&table.data, q.base, &q.offsets);
    let unscale = f32x8::splat(table.unscale() as f32);
    let channel = |ch: usize| {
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
    };
    Vec3x8::new(channel(0), channel(1), channel(2))
}

/// Two quadrilinear radiance lookups at the same coordinates in two tables of the same shape:
/// the taps are computed once.
#[inline(always)]
fn sample_pair_impl<T: GatherTexel>(
    a: &Table4<T>,
    b: &Table4<T>,
    c: &ScatteringCoordX8,
) -> (Vec3x8, Vec3x8) {
    let shape = checked_shape(a);
    assert_eq!(shape, checked_shape(b), "paired tables differ in shape");
    let q = quad_taps(shape, c);
    (blend_quad::<T, true>(a, &q), blend_quad::<T, true>(b, &q))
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
) -> (Vec3x8, Vec3x8) {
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
) -> Vec3x8 {
    blend_quad::<T, false>(table, &quad_taps(checked_shape(table), coord))
}

/// The radiance lookup of 8 samples (twin of [`Table4::sample_radiance`]): as
/// [`sample_scattering_x8`] with each pair of mu_s taps blended by [`mu_s_blend_x8`].
#[inline]
pub fn sample_radiance_x8<T: GatherTexel>(table: &Table4<T>, coord: &ScatteringCoordX8) -> Vec3x8 {
    blend_quad::<T, true>(table, &quad_taps(checked_shape(table), coord))
}

/// [`sample_radiance_x8`] on a table of either precision (twin of
/// [`ScatteringTable::sample`]).
#[inline]
pub fn sample_scattering_table_x8(table: &ScatteringTable, coord: &ScatteringCoordX8) -> Vec3x8 {
    match table {
        ScatteringTable::F32(t) => sample_radiance_x8(t, coord),
        ScatteringTable::F16(t) => sample_radiance_x8(t, coord),
    }
}

/// Bilinear lookup of 8 samples at texture coordinates (u, v), clamp-to-edge, RGB lanes (twin
/// of [`Table2::bilinear`]): taps `x0 = min(floor(x), w − 2)`, `x0 + 1` with weight `x − x0`,
/// `x = clamp(u·w − 0.5, 0, w − 1)`, the same in v; blended in u, then v.
///
/// Panics if the table's data does not match its sizes or an axis has fewer than 2 texels.
#[inline]
pub fn bilinear_x8(table: &Table2, u: f32x8, v: f32x8) -> Vec3x8 {
    let (w, h) = (table.width, table.height);
    let len = w.checked_mul(h).and_then(|n| n.checked_mul(CHANNELS));
    let axes_ok = [w, h]
        .iter()
        .all(|n| (2..=super::MAX_AXIS_TEXELS).contains(n));
    assert!(
        axes_ok && len == Some(table.data.len()) && table.data.len() <= i32::MAX as usize,
        "2D table data ({}) does not match its sizes {w}×{h}",
        table.data.len()
    );
    let x = axis_x8(u, w);
    let y = axis_x8(v, h);
    let base = (y.i0 * w as i32 + x.i0) * CHANNELS as i32;
    let rows = gather6::<f32, 2>(&table.data, base, &[0, w * CHANNELS]);
    let channel = |ch: usize| {
        let a = lerp(rows[0][ch], rows[0][3 + ch], x.f);
        let b = lerp(rows[1][ch], rows[1][3 + ch], x.f);
        lerp(a, b, y.f)
    };
    Vec3x8::new(channel(0), channel(1), channel(2))
}

/// T(r, mu) to the top for 8 lanes (twin of [`crate::tables::TableSet::transmittance_to_top`]):
/// [`crate::simd::transmittance_uv_x8`] then [`bilinear_x8`] of the texels' `exp(−τ)`.
#[inline]
pub fn transmittance_to_top_x8(
    shell: &ShellX8,
    sizes: &TableSizes,
    table: &TransmittanceTable,
    r: impl Into<RadiusX8>,
    mu: f32x8,
) -> Vec3x8 {
    let (u, v) = crate::simd::transmittance_uv_x8(shell, sizes, r, mu);
    bilinear_x8(table.transmittance(), u, v)
}

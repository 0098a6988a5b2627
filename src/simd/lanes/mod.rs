//! The tables laid out for the 8-lane renderer, each cut with its scalar and its 8-lane
//! sampler side by side (the scalar one is the oracle of the other).
//!
//! Every scattering lookup of a frame is at one of three kinds of points: the camera (one
//! radius and one sun zenith cosine for the whole frame), the ground (r = bottom, the first
//! texel of the r axis) or, for a camera above the atmosphere, where a ray enters it (r = top,
//! the last texel). Interpolation is a tensor product, so a quadrilinear lookup at a fixed r is
//! a trilinear lookup in the slab of the table at that r ([`ScatteringSlab`], 8 taps instead of
//! 16), and at a fixed r and mu_s a bilinear lookup in a per-frame slice ([`CameraSlice`], 4
//! taps) whose texels are the (r, mu_s) interpolation done once per frame. The 2D tables are
//! read at the rays' start radius or at the ground, so one row of them ([`LaneRow`]) turns a
//! bilinear lookup into a linear one.
//!
//! One `f32x8` per texel: the combined scattering and the single Mie scattering side by side
//! (`[S_r, S_g, S_b, M_r, M_g, M_b, 0, 0]`, values unscaled), or `[R, G, B, 0, …]` for a row,
//! so each tap of a lane is one aligned 32-byte load serving both tables, blended with the
//! lane's weights broadcast and transposed into SoA lanes at the end.
//!
//! Soundness: the sizes of a cut are private and checked against its texels when it is built
//! (each axis in `[2, MAX_AXIS_TEXELS]`, the product by `checked_mul`, within `i32` lane
//! indices); a lookup clamps every first tap into `[0, n − 2]` (NaN → 0), so the unchecked
//! reads of [`super::gather`] stay inside the texels for any input.
//!
//! [`full`] holds the lane twins of the full-table lookups, which the renderer does not use.

pub mod full;
mod grid;
mod row;
mod slab;
mod slice;

pub use grid::LaneGrid;
pub use row::{LaneRow, TransmittanceRow};
pub use slab::ScatteringSlab;
pub use slice::CameraSlice;

use super::vec3::Vec3x8;
use super::{clamp_nan_low, LANES};
use glam::DVec3;
use wide::{f32x8, i32x8};

/// Most texels on one axis of a lane-layout cut: tap positions are computed in f32, which
/// holds every whole number up to 2²⁴ exactly (so the clamp to `n − 2` is exact).
pub const MAX_AXIS_TEXELS: usize = 1 << 24;

/// A cut whose sizes do not describe its texels.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{what}: {reason}")]
pub struct ShapeError {
    pub what: &'static str,
    pub reason: String,
}

/// Checks that a cut of axes `axes` can hold `len` texels: every axis in
/// `[2, MAX_AXIS_TEXELS]`, their product (without overflow) equal to `len` and at most
/// `i32::MAX` (lane indices are i32).
fn check_shape(what: &'static str, axes: &[usize], len: usize) -> Result<(), ShapeError> {
    let error = |reason: String| Err(ShapeError { what, reason });
    if let Some(n) = axes.iter().find(|n| !(2..=MAX_AXIS_TEXELS).contains(*n)) {
        return error(format!(
            "an axis of {n} texels (each needs 2 to {MAX_AXIS_TEXELS})"
        ));
    }
    let product = axes.iter().try_fold(1usize, |p, n| p.checked_mul(*n));
    match product {
        None => error(format!("axes {axes:?} overflow")),
        Some(p) if p > i32::MAX as usize => error(format!("axes {axes:?} exceed i32 indices")),
        Some(p) if p != len => error(format!("axes {axes:?} need {p} texels, got {len}")),
        Some(_) => Ok(()),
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
/// min(floor(x), n − 2)`, `f = x − i0` (twin of [`crate::tables::node_axis`], the same value
/// with the first tap clamped instead of the second, so that both taps are adjacent). Needs
/// `2 ≤ n ≤ MAX_AXIS_TEXELS`; then `0 ≤ i0 ≤ n − 2` for every input.
#[inline(always)]
pub fn node_axis_x8(x: f32x8, n: usize) -> AxisTapsX8 {
    debug_assert!((2..=MAX_AXIS_TEXELS).contains(&n));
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

/// The 8 lanes of a scattering texel: combined scattering and single Mie (unscaled), two
/// zeros.
#[inline]
fn texel_lanes(s: DVec3, m: DVec3) -> f32x8 {
    f32x8::from([
        s.x as f32, s.y as f32, s.z as f32, m.x as f32, m.y as f32, m.z as f32, 0.0, 0.0,
    ])
}

/// The per-lane results of a cut (each an `f32x8` of `[S_r, S_g, S_b, M_r, M_g, M_b, 0, 0]`)
/// as SoA lanes: (combined scattering, single Mie).
#[inline(always)]
fn texels_to_soa(per_lane: [f32x8; LANES]) -> (Vec3x8, Vec3x8) {
    let t = f32x8::transpose(per_lane);
    (Vec3x8::new(t[0], t[1], t[2]), Vec3x8::new(t[3], t[4], t[5]))
}

/// Six f64 values (combined scattering RGB, single Mie RGB) with the arithmetic a scalar
/// lerp of texels needs.
#[derive(Clone, Copy)]
struct Pair([f64; 6]);

impl Pair {
    /// The six value lanes of a texel in f64.
    #[inline]
    fn of(x: f32x8) -> Pair {
        let a = x.to_array();
        Pair(std::array::from_fn(|i| a[i] as f64))
    }

    /// (combined scattering, single Mie).
    #[inline]
    fn split(self) -> (DVec3, DVec3) {
        let a = self.0;
        (DVec3::new(a[0], a[1], a[2]), DVec3::new(a[3], a[4], a[5]))
    }

    /// `self·(1 − f) + b·f`.
    #[inline]
    fn lerp(self, b: Pair, f: f64) -> Pair {
        Pair(std::array::from_fn(|i| self.0[i] * (1.0 - f) + b.0[i] * f))
    }
}

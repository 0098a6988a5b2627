//! The lane layer: 8 rays (pixels) per packet in SoA [`f32x8`] lanes, and everything that
//! reads or blends tables 8 lanes at a time.
//!
//! Every function here is the lane-wise twin of a scalar f64 function in [`crate::mapping`] or
//! [`crate::tables`], which stays the oracle (`tests/simd_agreement.rs` and `tests/lanes.rs`
//! check them lane by lane). The twins are branch-free (masks and blends), total (NaN, ±inf and
//! out-of-domain lanes are clamped by the same conventions as the scalar code: NaN → the low
//! end), and computed in f32. Where the scalar formula loses more than a few f32 ulps, the
//! twin uses an algebraically identical form that does not (documented on each function).
//!
//! * [`mapping`]: physical ray parameters → table coordinates.
//! * [`lanes`]: the tables' cuts in the renderer's lane layout, each with its scalar and its
//!   8-lane sampler; [`lanes::full`] the lane twins of the full-table lookups.
//! * [`blend`]: the interpolation arithmetic the samplers share (a leaf).
//! * [`codes`]: display codes 16 pixels at a time in fixed-point 16-bit lanes (the reduced
//!   shading rate's interpolation).
//! * [`gather`]: the unchecked texel reads the samplers are built on, the crate's only
//!   `unsafe fn`s (the only other `unsafe` code: [`codes`]' AVX2 intrinsics).
//! * [`vec3`]: [`Vec3x8`], 8 vectors or RGB triplets.
//!
//! Masks are comparison masks (all bits set = true), as returned by `wide`'s `cmp_*`; a lane
//! is "true" when its sign bit is set (what `blend` reads).

pub mod blend;
pub mod codes;
pub mod gather;
pub mod lanes;
pub mod mapping;
pub mod vec3;

pub use mapping::{
    distance_to_bottom_x8, distance_to_top_x8, irradiance_uv_x8, ray_intersects_ground_x8,
    scattering_coord_x8, scattering_u_mu_s_x8, transmittance_uv_x8, ScatteringCoordX8,
};
pub use vec3::Vec3x8;

use crate::mapping::Shell;
use wide::{f32x8, CmpEq};
#[cfg(any(test, not(target_feature = "avx")))]
use wide::{CmpGt, CmpLt};

/// Lanes per packet.
pub const LANES: usize = 8;

/// Clamps into [lo, hi] lane-wise; NaN gives `lo` (twin of [`crate::mapping::clamp_nan_low`],
/// `x.max(lo).min(hi)` in f64).
///
/// Not `x.max(lo).min(hi)` in `wide`: its `max` is `self < rhs ? rhs : self`, which keeps a
/// NaN `self`, and the following `min` then returns `hi`. Here a lane is kept only where
/// `x > lo` (false for NaN) and `x < hi`: with AVX, `vmaxps(x, lo)` then `vminps(·, hi)`
/// (`fast_max`/`fast_min`), which return their second operand unless the first is greater
/// (resp. less), so for NaN and for equal lanes alike — the same lanes, bit for bit, as the
/// compare-and-blend form used without AVX, in 2 instructions instead of 4.
#[inline(always)]
pub fn clamp_nan_low(x: f32x8, lo: f32x8, hi: f32x8) -> f32x8 {
    #[cfg(target_feature = "avx")]
    {
        x.fast_max(lo).fast_min(hi)
    }
    #[cfg(not(target_feature = "avx"))]
    {
        let x = x.cmp_gt(lo).blend(x, lo);
        x.cmp_lt(hi).blend(x, hi)
    }
}

/// `max(x, 0)` lane-wise with NaN → 0 (and −0 → +0): one `vmaxps(x, 0)` with AVX (see
/// [`clamp_nan_low`]).
#[inline(always)]
pub fn max_zero(x: f32x8) -> f32x8 {
    #[cfg(target_feature = "avx")]
    {
        x.fast_max(f32x8::ZERO)
    }
    #[cfg(not(target_feature = "avx"))]
    {
        x.cmp_gt(f32x8::ZERO).blend(x, f32x8::ZERO)
    }
}

/// `sqrt(max(x, 0))`, NaN → 0 (twin of [`crate::mapping::safe_sqrt`]).
#[inline(always)]
pub fn safe_sqrt(x: f32x8) -> f32x8 {
    max_zero(x).sqrt()
}

/// `1/√x` to within ~2e-7 relative (a few f32 ulps): the hardware estimate (`vrsqrtps`,
/// 12 bits) refined by one Newton step, `y·(3 − x·y²)/2`; on the multiply–add units instead of
/// the divider, which a `sqrt` and a division share. For x > 0 and finite; `x = 0` gives NaN.
#[inline(always)]
pub fn rsqrt_x8(x: f32x8) -> f32x8 {
    let y = x.recip_sqrt();
    let half_y = f32x8::splat(0.5) * y;
    half_y * (x * y).mul_neg_add(y, f32x8::splat(3.0))
}

/// `e^x` for `x ≤ 0` to within ~3e-7 relative (a transmittance from an optical depth): `x`
/// clamped to [−126 ln 2, 0] (NaN → the low end), `x = n ln 2 + r` with n the nearest integer
/// to `x·log₂e` (ln 2 in two parts, so r keeps x's precision), `e^r` by a degree-5 polynomial
/// fitted on [−½ ln 2, ½ ln 2] (exactly 1 at r = 0), and `2^n` put into the exponent bits.
/// Half the work of `f32x8::exp`, which also handles x > 0 and its range checks; below the
/// clamp the result is 2⁻¹²⁶ ≈ 1.2e-38 instead of 0.
#[inline(always)]
pub fn exp_nonpositive_x8(x: f32x8) -> f32x8 {
    let lowest = f32x8::splat(-126.0 * std::f32::consts::LN_2);
    let x = clamp_nan_low(x, lowest, f32x8::ZERO);
    let n = (x * f32x8::splat(std::f32::consts::LOG2_E)).round();
    let r = n.mul_neg_add(f32x8::splat(0.693_359_4), x);
    let r = n.mul_neg_add(f32x8::splat(-2.121_944_4e-4), r);
    let p = f32x8::splat(0.008_375_129)
        .mul_add(r, f32x8::splat(0.041_917_53))
        .mul_add(r, f32x8::splat(0.166_664_15))
        .mul_add(r, f32x8::splat(0.499_988_7))
        .mul_add(r, f32x8::ONE)
        .mul_add(r, f32x8::ONE);
    let bits = (n.fast_round_int() + wide::i32x8::splat(127)) << 23;
    p * bytemuck::cast::<wide::i32x8, f32x8>(bits)
}

/// Clamps a cosine into [−1, 1], NaN → −1 (twin of [`crate::mapping::clamp_cosine`]).
#[inline(always)]
pub fn clamp_cosine(mu: f32x8) -> f32x8 {
    clamp_nan_low(mu, f32x8::splat(-1.0), f32x8::ONE)
}

/// Clamps into [0, 1], NaN → 0.
#[inline(always)]
pub fn clamp_unit(x: f32x8) -> f32x8 {
    clamp_nan_low(x, f32x8::ZERO, f32x8::ONE)
}

/// A lane mask (all bits set where `b[i]`), the form `blend` and the `_x8` functions take.
#[inline]
pub fn mask_from_bools(b: [bool; LANES]) -> f32x8 {
    let t = f32::from_bits(u32::MAX);
    f32x8::from(b.map(|b| if b { t } else { 0.0 }))
}

/// The lanes of a mask as booleans (sign bit set = true, as `blend` reads it).
#[inline]
pub fn mask_to_bools(m: f32x8) -> [bool; LANES] {
    let bits = m.move_mask();
    std::array::from_fn(|i| bits & (1 << i) != 0)
}

/// The constants of a [`Shell`] splatted into lanes (computed in f64, rounded once to f32).
///
/// `bottom` is split into `bottom + bottom_lo` (the f32 nearest the f64 radius and the rest),
/// so that `r − bottom` stays accurate near the ground even for radii that are not f32
/// values (for the presets, `bottom_lo = 0`).
#[derive(Clone, Copy, Debug)]
pub struct ShellX8 {
    /// Bottom radius (km), rounded to f32.
    pub bottom: f32x8,
    /// `bottom_radius_km − bottom` (km), the part of the radius f32 `bottom` misses.
    pub bottom_lo: f32x8,
    /// Top radius (km).
    pub top: f32x8,
    /// `H = sqrt(top² − bottom²)` (km).
    pub horizon_distance: f32x8,
    /// `H²` (km²).
    pub horizon_distance_sq: f32x8,
    /// `1/H` (0 for a degenerate shell, matching the scalar `if h > 0 { rho/h } else { 0 }`).
    pub inv_horizon_distance: f32x8,
    /// `1/(top − bottom)` (0 for a degenerate shell).
    pub inv_thickness: f32x8,
    /// `top − bottom` (km): `d_min` of the mu_s mapping.
    pub thickness: f32x8,
    /// `H − (top − bottom)` (km): `d_max − d_min` of the mu_s mapping.
    pub mu_s_distance_range: f32x8,
    /// Cosine of the lowest sun zenith angle the tables cover.
    pub mu_s_min: f32x8,
    /// `A` of the mu_s mapping (see [`Shell::mu_s_min_unit_distance`]).
    pub mu_s_min_unit_distance: f32x8,
}

impl ShellX8 {
    /// Splats the constants of `shell`.
    pub fn new(shell: &Shell) -> ShellX8 {
        let b = shell.bottom_radius_km;
        let t = shell.top_radius_km;
        let h = shell.horizon_distance_km;
        let b32 = b as f32;
        let s = |x: f64| f32x8::splat(x as f32);
        ShellX8 {
            bottom: f32x8::splat(b32),
            bottom_lo: s(b - b32 as f64),
            top: s(t),
            horizon_distance: s(h),
            horizon_distance_sq: s(h * h),
            inv_horizon_distance: s(if h > 0.0 { 1.0 / h } else { 0.0 }),
            inv_thickness: s(if t > b { 1.0 / (t - b) } else { 0.0 }),
            thickness: s(t - b),
            mu_s_distance_range: s(h - (t - b)),
            mu_s_min: s(shell.mu_s_min),
            mu_s_min_unit_distance: s(shell.mu_s_min_unit_distance),
        }
    }

    /// Clamps a radius into [bottom, top], NaN → bottom (twin of
    /// [`crate::mapping::clamp_radius`]).
    #[inline(always)]
    pub fn clamp_radius(&self, r: f32x8) -> f32x8 {
        clamp_nan_low(r, self.bottom, self.top)
    }

    /// [`Self::clamp_radius`] of a double-f32 radius: lanes clamped to a boundary (or NaN)
    /// lose their `lo` part.
    #[inline(always)]
    pub fn clamp_radius_x2(&self, r: RadiusX8) -> RadiusX8 {
        let hi = self.clamp_radius(r.hi);
        let kept = hi.cmp_eq(r.hi);
        RadiusX8 {
            hi,
            lo: kept.blend(r.lo, f32x8::ZERO),
        }
    }
}

/// A radius (km) in 8 lanes as an unevaluated sum `hi + lo` of two f32 (a "double-f32"):
/// f32 alone resolves 0.5 m at Earth's radius, too coarse for a camera 1 m above the ground,
/// so the camera's radius carries its rounding error in `lo` (0 for radii computed in lanes).
#[derive(Clone, Copy, Debug)]
pub struct RadiusX8 {
    pub hi: f32x8,
    pub lo: f32x8,
}

impl RadiusX8 {
    /// The radius `r` (km, f64) split into `hi = f32(r)` and `lo = f32(r − hi)`.
    pub fn splat(r: f64) -> RadiusX8 {
        let hi = r as f32;
        RadiusX8 {
            hi: f32x8::splat(hi),
            lo: f32x8::splat((r - hi as f64) as f32),
        }
    }
}

impl From<f32x8> for RadiusX8 {
    #[inline(always)]
    fn from(hi: f32x8) -> RadiusX8 {
        RadiusX8 {
            hi,
            lo: f32x8::ZERO,
        }
    }
}

impl From<&Shell> for ShellX8 {
    fn from(shell: &Shell) -> ShellX8 {
        ShellX8::new(shell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_nonpositive_is_exp_within_3e7_and_exactly_1_at_0() {
        let xs: Vec<f32> = (0..=80_000)
            .map(|i| -(i as f32) * 1e-3)
            .chain([
                -87.0,
                -87.4,
                -100.0,
                -1e30,
                f32::NEG_INFINITY,
                f32::NAN,
                0.0,
                1e-3,
            ])
            .collect();
        for chunk in xs.chunks(8) {
            let mut lanes = [0.0f32; 8];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let got = exp_nonpositive_x8(f32x8::from(lanes)).to_array();
            for (&x, &y) in chunk.iter().zip(&got) {
                let want = (x as f64).min(0.0).exp();
                let floor = 2f64.powi(-126);
                if x.is_nan() || want < floor {
                    assert!(((y as f64) - floor).abs() <= 1e-5 * floor, "{x}: {y}");
                } else {
                    assert!(
                        ((y as f64) - want).abs() <= 3e-7 * want,
                        "{x}: {y} vs {want}"
                    );
                }
            }
        }
        assert_eq!(exp_nonpositive_x8(f32x8::ZERO).to_array(), [1.0; 8]);
    }

    #[test]
    fn clamp_nan_low_matches_scalar() {
        let x = f32x8::from([
            f32::NAN,
            -2.0,
            0.5,
            3.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            1.0,
        ]);
        let got = clamp_nan_low(x, f32x8::splat(-1.0), f32x8::ONE).to_array();
        for (i, xi) in x.to_array().iter().enumerate() {
            let want = crate::mapping::clamp_nan_low(*xi as f64, -1.0, 1.0) as f32;
            assert_eq!(got[i], want, "lane {i}: {xi}");
        }
        assert_eq!(safe_sqrt(f32x8::splat(f32::NAN)).to_array(), [0.0; 8]);
    }

    #[test]
    fn clamps_equal_the_compare_and_blend_form_bit_for_bit() {
        // The AVX min/max forms against the portable compare-and-blend ones, on every pair of
        // special values (NaN, ±0, ±inf, the bounds themselves, subnormals) as x and bounds.
        let specials = [
            f32::NAN,
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            -2.0,
            3.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            1e-45,
            -1e-45,
            f32::MAX,
            f32::MIN,
            1.0 - f32::EPSILON,
            -1.0 + f32::EPSILON,
        ];
        let blend_clamp = |x: f32x8, lo: f32x8, hi: f32x8| {
            let x = x.cmp_gt(lo).blend(x, lo);
            x.cmp_lt(hi).blend(x, hi)
        };
        let bits = |v: f32x8| v.to_array().map(f32::to_bits);
        for chunk in specials.chunks(8) {
            let mut a = [0.0f32; 8];
            a[..chunk.len()].copy_from_slice(chunk);
            let x = f32x8::from(a);
            for (lo, hi) in [(-1.0, 1.0), (0.0, 1.0), (0.0, 7.0), (-0.0, 0.0), (2.0, 2.0)] {
                let (lo, hi) = (f32x8::splat(lo), f32x8::splat(hi));
                assert_eq!(bits(clamp_nan_low(x, lo, hi)), bits(blend_clamp(x, lo, hi)));
            }
            let zero = f32x8::ZERO;
            assert_eq!(bits(max_zero(x)), bits(x.cmp_gt(zero).blend(x, zero)));
        }
    }

    #[test]
    fn masks_round_trip() {
        let b = [true, false, false, true, true, false, true, false];
        assert_eq!(mask_to_bools(mask_from_bools(b)), b);
    }
}

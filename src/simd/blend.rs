//! Blends of 8 lanes: the interpolation arithmetic every table sampler of [`super::lanes`]
//! shares. A leaf: it knows nothing of table layouts.

use crate::tables::{MU_S_BLEND_MAX_RATIO, MU_S_BLEND_RAMP_LOW, MU_S_BLEND_RAMP_SCALE};
use wide::f32x8;

/// `a + (b − a)·f` (one FMA).
#[inline(always)]
pub fn lerp(a: f32x8, b: f32x8, f: f32x8) -> f32x8 {
    (b - a).mul_add(f, a)
}

/// [`lerp`] with one weight for all 8 lanes.
#[inline(always)]
pub fn lerp_splat(a: f32x8, b: f32x8, f: f32) -> f32x8 {
    lerp(a, b, f32x8::splat(f))
}

/// `x⁸` by three squarings.
#[inline(always)]
pub fn pow8(x: f32x8) -> f32x8 {
    let x2 = x * x;
    let x4 = x2 * x2;
    x4 * x4
}

/// `x^(1/8)` lane by lane by three square roots (twin of [`crate::tables::eighth_root`]; NaN
/// and negative lanes give 0).
#[inline(always)]
pub fn eighth_root_x8(x: f32x8) -> f32x8 {
    x.fast_max(f32x8::ZERO).sqrt().sqrt().sqrt()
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
    let low = a.max(b) * f32x8::splat((1.0 / MU_S_BLEND_MAX_RATIO) as f32);
    let (ca, cb) = (
        (low - a).fast_max(f32x8::ZERO),
        (low - b).fast_max(f32x8::ZERO),
    );
    let power = (cb - ca).mul_add(-f, rise) + a;
    let (hi, lo) = (ra.max(rb), ra.min(rb));
    let w = ((hi - f32x8::splat(MU_S_BLEND_RAMP_LOW as f32) * lo)
        * f32x8::splat(MU_S_BLEND_RAMP_SCALE as f32)
        / lo.fast_max(f32x8::splat(f32::MIN_POSITIVE)))
    .fast_max(f32x8::ZERO)
    .fast_min(f32x8::ONE);
    let linear = lerp(a, b, f);
    (power - linear).mul_add(w, linear).fast_max(f32x8::ZERO)
}

/// [`crate::tables::mu_s_blend_from_pair`] lane by lane: `max((α + f·Δ)⁸ + k0 + f·k1, 0)`
/// from a pair's stored coefficients `[α, Δ, k0, k1]`.
#[inline(always)]
pub fn mu_s_blend_from_pair_x8([alpha, delta, k0, k1]: [f32x8; 4], f: f32x8) -> f32x8 {
    (pow8(delta.mul_add(f, alpha)) + k1.mul_add(f, k0)).fast_max(f32x8::ZERO)
}

/// `3t² − 2t³` of `t = clamp((x − a)/(b − a), 0, 1)` (GLSL smoothstep; twin of
/// [`crate::integrate::smoothstep`]).
#[inline(always)]
pub fn smoothstep_x8(a: f32, b: f32, x: f32x8) -> f32x8 {
    let t = super::clamp_unit((x - f32x8::splat(a)) * f32x8::splat(1.0 / (b - a)));
    t * t * f32x8::splat(3.0).mul_sub(f32x8::ONE, t + t)
}

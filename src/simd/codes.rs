//! Display codes 16 pixels at a time in 16-bit lanes: what the reduced shading rate
//! interpolates between its shading points (`render::coarse`).
//!
//! A channel's codes (0 to 255) are held in fixed point, `code · 64` in an `i16`, in the lane
//! order [`PIXEL_OF_LANE`]: pixels 0–3, 8–11, 4–7, 12–15 of a run of 16. That is the order in
//! which AVX2's 128-bit-lane packing leaves two runs of 8 (`vpackssdw`), and the one whose
//! 16-bit interleave (`vpunpcklwd`/`vpunpckhwd`) gives back pixels 0–7 then 8–15, so neither
//! step needs a lane permutation. Without AVX2 the same results come from plain arrays.

use wide::{f32x8, i16x16};

/// The pixel (0..16) of each lane of a run of 16 codes.
pub const PIXEL_OF_LANE: [usize; 16] = [0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7, 12, 13, 14, 15];

/// The lane of each pixel of a run of 16 (the inverse of [`PIXEL_OF_LANE`]).
pub const LANE_OF_PIXEL: [usize; 16] = [0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7, 12, 13, 14, 15];

/// Fixed-point scale of a code: 64 per code.
pub const CODE_SCALE: f32 = 64.0;

/// Codes of pixels 0–7 (`first`) and 8–15 (`second`) as fixed-point lanes in the order
/// [`PIXEL_OF_LANE`]: `round(code · 64)` (to nearest, ties to even), saturated to the `i16`
/// range (codes 0 to 255 need 14 bits).
#[inline(always)]
pub fn fixed_codes_x16(first: f32x8, second: f32x8) -> i16x16 {
    let scale = f32x8::splat(CODE_SCALE);
    let (a, b) = (
        (first * scale).fast_round_int(),
        (second * scale).fast_round_int(),
    );
    #[cfg(target_feature = "avx2")]
    {
        use std::arch::x86_64::{__m256i, _mm256_packs_epi32};
        let (a, b): (__m256i, __m256i) = (bytemuck::cast(a), bytemuck::cast(b));
        // SAFETY: the intrinsic only needs AVX2, which this build's cfg says the target
        // has; it reads no memory.
        bytemuck::cast(unsafe { _mm256_packs_epi32(a, b) })
    }
    #[cfg(not(target_feature = "avx2"))]
    {
        let (a, b) = (a.to_array(), b.to_array());
        let saturate = |v: i32| v.clamp(i16::MIN as i32, i16::MAX as i32) as i16;
        i16x16::from(std::array::from_fn::<i16, 16, _>(|lane| {
            let p = PIXEL_OF_LANE[lane];
            saturate(if p < 8 { a[p] } else { b[p - 8] })
        }))
    }
}

/// Writes 16 pixels 0x00RRGGBB into `out`, in pixel order, from the codes `r`, `g`, `b` (each
/// lane 0 to 255) in the lane order [`PIXEL_OF_LANE`].
#[inline(always)]
pub fn write_pixels_x16(r: i16x16, g: i16x16, b: i16x16, out: &mut [u32; 16]) {
    let low: i16x16 = b | (g << 8_i32);
    #[cfg(target_feature = "avx2")]
    {
        use std::arch::x86_64::{__m256i, _mm256_unpackhi_epi16, _mm256_unpacklo_epi16};
        let (low, high): (__m256i, __m256i) = (bytemuck::cast(low), bytemuck::cast(r));
        // SAFETY: the intrinsics only need AVX2, which this build's cfg says the target
        // has; they read no memory.
        let (first, second) = unsafe {
            (
                _mm256_unpacklo_epi16(low, high),
                _mm256_unpackhi_epi16(low, high),
            )
        };
        let out: &mut [[u32; 8]; 2] = bytemuck::cast_mut(out);
        out[0] = bytemuck::cast(first);
        out[1] = bytemuck::cast(second);
    }
    #[cfg(not(target_feature = "avx2"))]
    {
        let (low, r) = (low.to_array(), r.to_array());
        for (p, px) in out.iter_mut().enumerate() {
            let lane = LANE_OF_PIXEL[p];
            *px = (low[lane] as u16 as u32) | ((r[lane] as u16 as u32) << 16);
        }
    }
}

/// The fixed-point codes of one channel (bits `shift..shift + 8` of each 0x00RRGGBB point) of
/// 16 pixels between points every `STEP` pixels (`points[0]` at pixel 0, `16/STEP + 1`
/// points), in the lane order [`PIXEL_OF_LANE`]: pixel `p` between points `i = p / STEP` and
/// `i + 1` is `64·a_i + (64/STEP)·(p mod STEP)·(a_{i+1} − a_i)`, exact in integers (the
/// value [`fixed_codes_x16`] gives of the same interpolation in f32, where it is exact too).
#[inline(always)]
pub fn spread_codes_x16<const STEP: usize>(points: &[u32], shift: u32) -> i16x16 {
    let cells = 16 / STEP;
    let code = |i: usize| i16x16::splat(((points[i] >> shift) & 0xff) as i16);
    // Lane l's cell and position in it.
    let cell_of = |lane: usize| PIXEL_OF_LANE[lane] / STEP;
    let mut first = code(0);
    let mut next = code(1);
    for i in 1..cells {
        let in_cell = i16x16::from(std::array::from_fn::<i16, 16, _>(|lane| {
            if cell_of(lane) >= i {
                -1
            } else {
                0
            }
        }));
        first = in_cell.blend(code(i), first);
        next = in_cell.blend(code(i + 1), next);
    }
    let along = i16x16::from(std::array::from_fn::<i16, 16, _>(|lane| {
        ((PIXEL_OF_LANE[lane] % STEP) * (64 / STEP)) as i16
    }));
    (first << 6_i32) + (next - first) * along
}

/// `(a + mulhrs(step, w)) >> 6` in every lane, the code of a pixel between two fixed-point
/// codes `a + 32` and `a + step + 32` at weight `w/32768` of the second (`mulhrs(x, y)` is
/// `(x·y + 2¹⁴) >> 15`, and the 32 rounds the shift to the nearest code): the scalar twin of
/// the lanes' arithmetic in `render::coarse`.
#[inline]
pub fn blend_code(a_plus_half: i16, step: i16, w: i16) -> i16 {
    let product = ((step as i32 * w as i32 + (1 << 14)) >> 15) as i16;
    a_plus_half.wrapping_add(product) >> 6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_orders_are_inverse() {
        for (lane, &p) in PIXEL_OF_LANE.iter().enumerate() {
            assert_eq!(LANE_OF_PIXEL[p], lane);
        }
    }

    /// Fixed-point codes land in [`PIXEL_OF_LANE`] order and pixels come back in pixel order,
    /// with the arithmetic of [`blend_code`] in lanes.
    #[test]
    fn codes_round_trip_through_the_lane_order() {
        let code = |p: usize, c: usize| ((p * 17 + c * 50) % 256) as f32;
        let channel = |c: usize| {
            let first = f32x8::from(std::array::from_fn::<f32, 8, _>(|p| code(p, c)));
            let second = f32x8::from(std::array::from_fn::<f32, 8, _>(|p| code(p + 8, c)));
            fixed_codes_x16(first, second)
        };
        let [r, g, b] = [0, 1, 2].map(channel);
        for (lane, &p) in PIXEL_OF_LANE.iter().enumerate() {
            assert_eq!(r.to_array()[lane], (code(p, 0) * 64.0) as i16);
        }
        let shift = |v: i16x16| v >> 6;
        let mut pixels = [0u32; 16];
        write_pixels_x16(shift(r), shift(g), shift(b), &mut pixels);
        for (p, px) in pixels.iter().enumerate() {
            let want = (code(p, 0) as u32) << 16 | (code(p, 1) as u32) << 8 | code(p, 2) as u32;
            assert_eq!(*px, want, "pixel {p}");
        }
        // Saturation and rounding: 255.99 codes is 16383 fixed, −1 is −64.
        let v = fixed_codes_x16(f32x8::splat(255.99), f32x8::splat(-1.0)).to_array();
        assert_eq!((v[0], v[4]), (16383, -64));
        // The lanes' blend equals the scalar one.
        let (a, step, w) = (i16x16::splat(100 * 64 + 32), i16x16::splat(-640), 12288);
        let lanes: i16x16 = (a + step.mul_scale_round(i16x16::splat(w))) >> 6_i32;
        assert_eq!(lanes.to_array()[0], blend_code(100 * 64 + 32, -640, w));
        assert_eq!(blend_code(100 * 64 + 32, -640, w), 96);
    }
}

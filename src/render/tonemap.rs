//! Display encoding: linear radiance → exposure → white balance → tone curve → sRGB 8-bit.
//!
//! For a pixel with linear radiance `L_c` (channel `c` ∈ {R, G, B}) the displayed code value is
//!
//! ```text
//! v_c    = L_c · exposure · white_balance[c]           (scene-referred, ≥ 0)
//! t_c    = curve(v_c) ∈ [0, 1]                          (display-referred, linear)
//! code_c = round(255 · srgb_oetf(t_c)) ∈ 0..=255
//! pixel  = code_R << 16 | code_G << 8 | code_B          (0x00RRGGBB, as minifb wants)
//! ```
//!
//! [`encode_pixel`] evaluates this exactly (in `f64`) and is the oracle; [`encode_rgb_to_u32`]
//! is the per-frame hot path (8 pixels per step with `wide::f32x8`, the tone curve and the
//! OETF together through an [`OETF_LUT_SIZE`]-entry table per curve) and agrees with the
//! oracle to within one code value per channel.

use std::fmt;
use std::str::FromStr;
use std::sync::OnceLock;

use bytemuck::cast;
use wide::{f32x8, i32x8, CmpEq};

use crate::simd::max_zero;
use crate::simd::Vec3x8;

/// Rec. 709 / sRGB luminance weights: `Y = 0.2126 R + 0.7152 G + 0.0722 B`.
pub const REC709_LUMINANCE: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Number of entries of the sRGB OETF table used by the fast path. The table is indexed by
/// `u = √t` to spread its entries evenly over the code values: entry `i` holds
/// `round(255 · srgb_oetf((i / (N − 1))²))`, and a display-linear value `t ∈ [0, 1]` is looked
/// up at `i = round(√t · (N − 1))`. The encoded code as a function of `u` has slope at most
/// ≈ 370 codes per unit (at the OETF's knee; a table indexed by `t` directly would have
/// 12.92 · 255 ≈ 3295), so with N = 16384 the look-up error is below 0.012 code values and the
/// result is within one code of `round(255 · srgb_oetf(t))` (and equal to it except very close
/// to a rounding boundary).
pub const OETF_LUT_SIZE: usize = 16384;

/// Scene values above this are clamped before the tone curve. Every curve already saturates
/// to exactly 1 there (`1 − e^{−10⁴}` = 1 in f32, ACES reaches 1 at x ≈ 7.24), so the clamp only
/// keeps `inf` (an overflowing product of finite factors) out of the arithmetic.
const SCENE_MAX: f32 = 1.0e4;

/// The tone-mapping parameters of the display transform (see the module doc for the formula).
///
/// The input is linear radiance in the units of the precomputed tables
/// (W m⁻² sr⁻¹ nm⁻¹ per band, i.e. spectral radiance at the band's wavelength). Bruneton's demo
/// uses `exposure = 10` and the curve `1 − exp(−x)`, which is the [`Default`].
///
/// Non-finite, negative or NaN factors are treated as 0 (the channel renders black): the
/// effective per-channel scale is `s_c = exposure · white_balance[c]` if that is finite and
/// ≥ 0, else 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneMapping {
    /// Exposure multiplier applied to the linear radiance before the tone curve.
    pub exposure: f32,
    /// Per-channel (R, G, B) multipliers applied together with the exposure; see
    /// [`white_balance_from_white_point`].
    pub white_balance: [f32; 3],
    /// The curve mapping scene values `v ≥ 0` to display values in `[0, 1]`.
    pub curve: ToneCurve,
}

impl Default for ToneMapping {
    /// `exposure = 10`, `white_balance = [1, 1, 1]`, `curve = Exponential` (Bruneton's demo).
    fn default() -> Self {
        ToneMapping {
            exposure: 10.0,
            white_balance: [1.0, 1.0, 1.0],
            curve: ToneCurve::Exponential,
        }
    }
}

impl ToneMapping {
    /// The effective per-channel scale `s_c = exposure · white_balance[c]`, or 0 if that is not
    /// finite and ≥ 0.
    fn channel_scale(&self) -> [f32; 3] {
        self.white_balance.map(|wb| {
            let s = self.exposure * wb;
            if s.is_finite() && s >= 0.0 {
                s
            } else {
                0.0
            }
        })
    }
}

/// The tone curve `t = curve(v)` from scene values `v ≥ 0` to display-linear `t ∈ [0, 1]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ToneCurve {
    /// `t = 1 − e^{−v}` (Bruneton's demo). Name: `"exponential"`.
    #[default]
    Exponential,
    /// Narkowicz 2015 fit of the ACES filmic curve,
    /// `t = clamp(v (2.51 v + 0.03) / (v (2.43 v + 0.59) + 0.14), 0, 1)`. Name: `"aces"`.
    AcesFitted,
    /// `t = min(v, 1)`: linear with hard clipping. Name: `"clamp"`.
    Clamp,
}

impl ToneCurve {
    /// All curves, in declaration order.
    pub const ALL: [ToneCurve; 3] = [
        ToneCurve::Exponential,
        ToneCurve::AcesFitted,
        ToneCurve::Clamp,
    ];

    /// The curve's name as accepted by [`FromStr`] and printed by [`Display`](fmt::Display):
    /// `"exponential"`, `"aces"` or `"clamp"`.
    pub fn name(self) -> &'static str {
        match self {
            ToneCurve::Exponential => "exponential",
            ToneCurve::AcesFitted => "aces",
            ToneCurve::Clamp => "clamp",
        }
    }

    /// Evaluates the curve in `f32` for one value (see the variants for the formulas); the
    /// result is in `[0, 1]`. Negative and NaN `v` give 0, `+inf` gives 1.
    pub fn apply(self, v: f32) -> f32 {
        if v.is_nan() || v <= 0.0 {
            return 0.0;
        }
        let v = v.min(SCENE_MAX);
        let t = match self {
            ToneCurve::Exponential => -(-v).exp_m1(),
            ToneCurve::AcesFitted => (v * (2.51 * v + 0.03)) / (v * (2.43 * v + 0.59) + 0.14),
            ToneCurve::Clamp => v,
        };
        t.clamp(0.0, 1.0)
    }

    /// `f64` version of [`apply`](Self::apply) for the oracle; `v` must be finite and ≥ 0.
    fn apply_f64(self, v: f64) -> f64 {
        let t = match self {
            ToneCurve::Exponential => -(-v).exp_m1(),
            ToneCurve::AcesFitted => (v * (2.51 * v + 0.03)) / (v * (2.43 * v + 0.59) + 0.14),
            ToneCurve::Clamp => v,
        };
        t.clamp(0.0, 1.0)
    }
}

impl fmt::Display for ToneCurve {
    /// Prints [`ToneCurve::name`].
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error of [`ToneCurve::from_str`]: the string was not one of the curve names.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown tone curve \"{0}\" (expected exponential, aces or clamp)")]
pub struct ParseToneCurveError(pub String);

impl FromStr for ToneCurve {
    type Err = ParseToneCurveError;

    /// Parses `"exponential"`, `"aces"` or `"clamp"` (ASCII case-insensitive, surrounding
    /// whitespace ignored).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let trimmed = s.trim();
        ToneCurve::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(trimmed))
            .ok_or_else(|| ParseToneCurveError(s.to_string()))
    }
}

/// White-balance multipliers that map the colour `white` to grey of the same luminance:
/// with `Y = 0.2126 R + 0.7152 G + 0.0722 B` (Rec. 709) of `white`, returns
/// `m_c = Y / white_c`, so that `white_c · m_c = Y` for every channel.
///
/// Use the linear colour of the light that should look white (e.g. the sun's radiance through
/// the atmosphere, or the sky irradiance on a white ground). If any component of `white` is not
/// finite and > 0 (zero, negative, NaN, infinite), or a multiplier would not be finite, returns
/// `[1, 1, 1]` (no white balance).
pub fn white_balance_from_white_point(white: [f32; 3]) -> [f32; 3] {
    const IDENTITY: [f32; 3] = [1.0, 1.0, 1.0];
    if !white.iter().all(|w| w.is_finite() && *w > 0.0) {
        return IDENTITY;
    }
    let y: f64 = white
        .iter()
        .zip(REC709_LUMINANCE)
        .map(|(&w, k)| f64::from(w) * f64::from(k))
        .sum();
    let m = white.map(|w| (y / f64::from(w)) as f32);
    if m.iter().all(|m| m.is_finite() && *m > 0.0) {
        m
    } else {
        IDENTITY
    }
}

/// The exact sRGB opto-electronic transfer function (IEC 61966-2-1), linear → encoded:
/// `12.92 x` for `x ≤ 0.0031308`, else `1.055 x^{1/2.4} − 0.055`.
///
/// Not clamped: `x < 0` stays on the linear segment and `x > 1` extends the power segment
/// (clamp to `[0, 1]` first for display). NaN gives NaN.
pub fn linear_to_srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse of [`linear_to_srgb`] (the sRGB EOTF), encoded → linear:
/// `y / 12.92` for `y ≤ 0.04045`, else `((y + 0.055) / 1.055)^{2.4}`. Not clamped.
pub fn srgb_to_linear(y: f32) -> f32 {
    if y <= 0.040_45 {
        y / 12.92
    } else {
        ((y + 0.055) / 1.055).powf(2.4)
    }
}

/// `f64` OETF for the oracle and the table.
fn linear_to_srgb_f64(x: f64) -> f64 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The exact 8-bit code `round(255 · srgb_oetf(t))` of a display-linear `t ∈ [0, 1]`.
fn srgb8_exact(t: f64) -> u8 {
    (255.0 * linear_to_srgb_f64(t.clamp(0.0, 1.0))).round() as u8
}

/// The OETF table indexed by `√t` (built once, lazily): the tests' reference for the
/// display tables' resolution.
#[cfg(test)]
fn oetf_lut() -> &'static [u8; OETF_LUT_SIZE] {
    static LUT: OnceLock<Box<[u8; OETF_LUT_SIZE]>> = OnceLock::new();
    LUT.get_or_init(|| {
        let mut lut = Box::new([0u8; OETF_LUT_SIZE]);
        let n1 = (OETF_LUT_SIZE - 1) as f64;
        for (i, e) in lut.iter_mut().enumerate() {
            let u = i as f64 / n1;
            *e = srgb8_exact(u * u);
        }
        lut
    })
}

/// Scene values below `2^DISPLAY_MIN_EXP` encode to 0 with every curve (each has `t ≤ v`, and
/// `255 · 12.92 · 2⁻¹³ = 0.40` rounds to 0); from `2^DISPLAY_MAX_EXP` = 8 up they encode to 255
/// (`1 − e⁻⁸` gives 254.96, ACES is 1 from 7.24, the clamp curve from 1).
const DISPLAY_MIN_EXP: i32 = -13;
const DISPLAY_MAX_EXP: i32 = 3;
/// Display-table entries per octave of scene values: the table covers
/// `2^DISPLAY_MIN_EXP … 2^DISPLAY_MAX_EXP` with [`OETF_LUT_SIZE`] entries.
const DISPLAY_BINS_PER_OCTAVE: usize = OETF_LUT_SIZE / (DISPLAY_MAX_EXP - DISPLAY_MIN_EXP) as usize;
/// The display table is indexed by the bits of the f32 scene value: the exponent and the top
/// `log2(DISPLAY_BINS_PER_OCTAVE)` bits of the mantissa, `(bits(v) − bits(2^DISPLAY_MIN_EXP))
/// >> DISPLAY_SHIFT`.
const DISPLAY_SHIFT: u32 = 23 - DISPLAY_BINS_PER_OCTAVE.trailing_zeros();
const DISPLAY_BASE_BITS: i32 = (127 + DISPLAY_MIN_EXP) << 23;
/// Length of a display table: [`OETF_LUT_SIZE`] entries and 4 bytes of padding.
const DISPLAY_LUT_LEN: usize = OETF_LUT_SIZE + 4;

/// The display table of a tone curve (built once per curve, lazily): the whole display
/// transform `round(255 · srgb_oetf(curve(v)))` of scene values `v`, on bins of equal width
/// within each octave from `2^DISPLAY_MIN_EXP` to `2^DISPLAY_MAX_EXP`
/// ([`DISPLAY_BINS_PER_OCTAVE`] per octave, relative width ≤ 2⁻¹⁰); entry `i` is the code of
/// the centre of bin `i`, the f32 with bits `bits(2^DISPLAY_MIN_EXP) + (i + ½)·2^DISPLAY_SHIFT`.
/// The hot path finds a value's bin from its bits alone (no division, no square root): values
/// below the table encode as its first entry (0), values above it as its last (255).
///
/// Error: the code as a function of ln v has slope at most 255/2.4·1.055 ≈ 112 codes per unit
/// (the OETF's power segment at t = 1; the exponential and ACES curves stay below that), and a
/// bin spans at most 2⁻¹⁰ in ln v, so the table is within 2⁻¹¹·112 ≈ 0.055 code values of the
/// exact code: within one code of [`encode_pixel`], equal to it except very close to a
/// rounding boundary.
///
/// The table is followed by 4 copies of its last entry: [`bytes_x8`], which
/// [`DisplayEncoder::encode_x8`] reads it with, clamps its indices to `len − 4` (room for a
/// 4-byte read at each index), and every index the encoder makes is below that.
fn display_lut(curve: ToneCurve) -> &'static [u8; DISPLAY_LUT_LEN] {
    static LUTS: [OnceLock<Box<[u8; DISPLAY_LUT_LEN]>>; 3] =
        [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    let slot = ToneCurve::ALL
        .iter()
        .position(|c| *c == curve)
        .expect("every curve is in ToneCurve::ALL");
    LUTS[slot].get_or_init(|| {
        let mut lut = Box::new([0u8; DISPLAY_LUT_LEN]);
        for (i, e) in lut.iter_mut().enumerate() {
            let i = i.min(OETF_LUT_SIZE - 1);
            let centre = DISPLAY_BASE_BITS as u32 + ((2 * i as u32 + 1) << (DISPLAY_SHIFT - 1));
            *e = srgb8_exact(curve.apply_f64(f64::from(f32::from_bits(centre))));
        }
        lut
    })
}

/// Packs three 8-bit codes as `0x00RRGGBB`.
#[inline(always)]
fn pack(r: u8, g: u8, b: u8) -> u32 {
    (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b)
}

/// The scalar oracle: encodes one linear RGB pixel exactly as the module doc says, in `f64`
/// (`code_c = round(255 · srgb_oetf(curve(L_c · s_c)))`, `s_c` as in [`ToneMapping`]), and
/// returns `0x00RRGGBB`.
///
/// If any channel is not finite (NaN, ±inf) the pixel is black (0). Negative channels are
/// clamped to 0 (so an all-negative pixel is black); huge finite values saturate to 255.
pub fn encode_pixel(rgb: [f32; 3], tm: &ToneMapping) -> u32 {
    if !rgb.iter().all(|c| c.is_finite()) {
        return 0;
    }
    let s = tm.channel_scale();
    let code = |c: usize| {
        let v = (f64::from(rgb[c]) * f64::from(s[c])).max(0.0);
        srgb8_exact(tm.curve.apply_f64(v))
    };
    pack(code(0), code(1), code(2))
}

/// Convenience: encodes one pixel to `[R, G, B]` sRGB 8-bit codes, bit-identical to what
/// [`encode_rgb_to_u32`] produces for it (i.e. to what the viewer shows).
pub fn to_srgb8(rgb: [f32; 3], tm: &ToneMapping) -> [u8; 3] {
    let mut out = [0u32];
    encode_rgb_to_u32(&rgb, &mut out, tm);
    let p = out[0];
    [(p >> 16) as u8, (p >> 8) as u8, p as u8]
}

/// The fast path: encodes `n` interleaved linear RGB pixels (`linear_rgb.len() == 3 n`,
/// row-major, any order really) into `out` (`n` pixels, `0x00RRGGBB` as minifb wants) with
/// the display transform of the module doc:
/// `code_c = LUT_curve[bin(max(L_c · s_c, 0))]` with the curve's [`OETF_LUT_SIZE`]-entry
/// display table (tone curve and OETF together, on bins of ≤ 2⁻¹⁰ relative width found from
/// the bits of the f32 value; see `display_lut`). The result is within one code value per
/// channel of [`encode_pixel`] (and usually equal to it).
///
/// Works 8 pixels (24 floats = three `f32x8`) at a time directly on the interleaved data (the
/// per-lane channel pattern repeats every 3 vectors, so no deinterleave is needed); a tail of
/// fewer than 8 pixels goes through the same kernel via a zero-padded buffer, so every pixel is
/// encoded identically wherever it sits. Single-threaded: to use several cores, call it on
/// disjoint row bands.
///
/// Pixels with any non-finite channel are black (0); negative channels are clamped to 0. Never
/// panics on any input value.
///
/// # Panics
/// If `linear_rgb.len() != 3 * out.len()`.
pub fn encode_rgb_to_u32(linear_rgb: &[f32], out: &mut [u32], tm: &ToneMapping) {
    assert_eq!(
        linear_rgb.len(),
        3 * out.len(),
        "encode_rgb_to_u32: {} floats for {} pixels (need 3 per pixel)",
        linear_rgb.len(),
        out.len()
    );
    encode_with(linear_rgb, out, tm)
}

/// The per-channel scale as three vectors matching the interleaved layout: lane `j` of vector
/// `k` holds float `8k + j` of a 24-float block, i.e. channel `(8k + j) mod 3`.
fn interleaved_scale(s: [f32; 3]) -> [f32x8; 3] {
    std::array::from_fn(|k| f32x8::from(std::array::from_fn::<f32, 8, _>(|j| s[(8 * k + j) % 3])))
}

/// Monomorphised driver of [`encode_rgb_to_u32`] for one curve.
#[inline(always)]
fn encode_with(linear_rgb: &[f32], out: &mut [u32], tm: &ToneMapping) {
    let scale = interleaved_scale(tm.channel_scale());
    let lut = display_lut(tm.curve);
    let mut src_chunks = linear_rgb.chunks_exact(24);
    let mut dst_chunks = out.chunks_exact_mut(8);
    for (src, dst) in (&mut src_chunks).zip(&mut dst_chunks) {
        let src: &[f32; 24] = src.try_into().expect("chunk of 24");
        let dst: &mut [u32; 8] = dst.try_into().expect("chunk of 8");
        encode8(src, dst, &scale, lut);
    }
    let (src, dst) = (src_chunks.remainder(), dst_chunks.into_remainder());
    if !dst.is_empty() {
        let mut s = [0f32; 24];
        s[..src.len()].copy_from_slice(src);
        let mut d = [0u32; 8];
        encode8(&s, &mut d, &scale, lut);
        dst.copy_from_slice(&d[..dst.len()]);
    }
}

/// The display-table indices of 8 floats `x` with per-lane scales `scale` (see
/// [`display_lut`]): `clamp((bits(v) − bits(2^DISPLAY_MIN_EXP)) >> DISPLAY_SHIFT, 0, N − 1)`
/// with `v = max(x·scale, 0)` (NaN and negatives → 0, whose bits give index 0; +inf gives
/// N − 1), and a bit mask (bit i) of the lanes whose `x` is not finite.
#[inline(always)]
fn lut_indices(x: f32x8, scale: f32x8) -> ([i32; 8], u32) {
    let bad = (!x.is_finite()).move_mask() as u32 & 0xff;
    (lut_index_lanes(x, scale).to_array(), bad)
}

/// The display-table indices of [`lut_indices`] in lanes.
#[inline(always)]
fn lut_index_lanes(x: f32x8, scale: f32x8) -> i32x8 {
    // NaN and negatives → 0.
    let v = max_zero(x * scale);
    let bits: i32x8 = cast(v);
    let i = (bits - i32x8::splat(DISPLAY_BASE_BITS)) >> DISPLAY_SHIFT as i32;
    i.max(i32x8::ZERO)
        .min(i32x8::splat(OETF_LUT_SIZE as i32 - 1))
}

/// Encodes 8 interleaved pixels. See [`encode_rgb_to_u32`].
#[inline(always)]
fn encode8(src: &[f32; 24], dst: &mut [u32; 8], scale: &[f32x8; 3], lut: &[u8; DISPLAY_LUT_LEN]) {
    const MASK: usize = OETF_LUT_SIZE - 1;
    let mut idx = [0i32; 24];
    // Bit i set ⇔ float i of the block is not finite.
    let mut bad = 0u32;
    for k in 0..3 {
        let x = f32x8::from(<[f32; 8]>::try_from(&src[8 * k..8 * k + 8]).expect("8 floats"));
        let (i, b) = lut_indices(x, scale[k]);
        bad |= b << (8 * k);
        idx[8 * k..8 * k + 8].copy_from_slice(&i);
    }
    for (p, d) in dst.iter_mut().enumerate() {
        // The mask keeps the look-up in bounds whatever the lanes hold (t ∈ [0, 1] gives
        // indices in 0..N already).
        let code = |c: usize| lut[idx[3 * p + c] as usize & MASK];
        let px = pack(code(0), code(1), code(2));
        *d = if bad & (0b111 << (3 * p)) != 0 { 0 } else { px };
    }
}

/// The display transform of one [`ToneMapping`] ready for a frame: the per-channel scale in
/// lanes and the curve's display table. [`DisplayEncoder::encode_x8`] encodes 8 pixels held
/// as SoA lanes (as packet shading produces them) bit-identically to [`encode_rgb_to_u32`]
/// on the same values, without an interleaved buffer in between.
#[derive(Clone, Copy)]
pub struct DisplayEncoder {
    scale: [f32x8; 3],
    lut: &'static [u8; DISPLAY_LUT_LEN],
}

impl fmt::Debug for DisplayEncoder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DisplayEncoder")
            .field("scale", &self.scale.map(|s| s.to_array()[0]))
            .finish_non_exhaustive()
    }
}

impl DisplayEncoder {
    /// The encoder of `tm`.
    pub fn new(tm: &ToneMapping) -> DisplayEncoder {
        DisplayEncoder {
            scale: tm.channel_scale().map(f32x8::splat),
            lut: display_lut(tm.curve),
        }
    }

    /// The pixel value of black (linear 0 in every channel).
    pub fn black(&self) -> u32 {
        self.encode_x8(&Vec3x8::ZERO)[0]
    }

    /// Encodes 8 pixels whose linear R, G, B are the lanes of `rgb.x`, `rgb.y`, `rgb.z`
    /// (pixel `p` in lane `p`), exactly as [`encode_rgb_to_u32`] encodes them: the table
    /// indices in lanes, one byte read per lane and channel ([`bytes_x8`]), packed in lanes.
    #[inline(always)]
    pub fn encode_x8(&self, rgb: &Vec3x8) -> [u32; 8] {
        let lut: &[u8] = &self.lut[..];
        let rgb = rgb.to_array();
        let code = |c: usize| bytes_x8(lut, lut_index_lanes(rgb[c], self.scale[c]));
        let px = (code(0) << 16) | (code(1) << 8) | code(2);
        // Pixels with a channel that is not finite are black: `x·0` is 0 for finite x and NaN
        // for ±inf and NaN, so the sum of the three is 0 exactly when all three are finite.
        let zero = f32x8::ZERO;
        let z = rgb[2].mul_add(zero, rgb[1].mul_add(zero, rgb[0] * zero));
        let px = px & cast::<f32x8, i32x8>(z.cmp_eq(zero));
        cast(px)
    }
}

/// The bytes `table[idx[l]]` of 8 lanes as i32 lanes, indices clamped to `[0, table.len() − 4]`
/// (a byte table read this way needs 3 bytes of padding after its last entry): 8 scalar
/// reads, which were faster than an AVX2 gather of 4 bytes per index.
///
/// Panics if `table` is shorter than 4 bytes or longer than `i32::MAX`.
#[inline(always)]
fn bytes_x8(table: &[u8], idx: i32x8) -> i32x8 {
    assert!(table.len() >= 4 && table.len() <= i32::MAX as usize);
    let last = (table.len() - 4) as i32;
    let idx = idx.max(i32x8::ZERO).min(i32x8::splat(last));
    i32x8::from(idx.to_array().map(|i| i32::from(table[i as usize])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// Values at the edges of the encoding: signed zeros, subnormals, the OETF's knee, the
    /// display table's range, infinities, NaN and negatives.
    const EDGE_VALUES: [f32; 20] = [
        0.0,
        -0.0,
        f32::MIN_POSITIVE,
        1e-45,
        1e-40,
        1e-30,
        1e-8,
        0.003_130_8,
        0.1,
        0.5,
        1.0,
        7.24,
        1e30,
        f32::MAX,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -1.0,
        -1e-40,
        -f32::MAX,
    ];

    #[test]
    fn bytes_x8_reads_the_indexed_bytes_and_clamps() {
        let table: Vec<u8> = (0..300u32).map(|i| (i * 7 % 251) as u8).collect();
        let idx = i32x8::from([0, 1, 2, 150, 295, 296, -5, i32::MAX]);
        let got = bytes_x8(&table, idx).to_array();
        let want = [0, 1, 2, 150, 295, 296, 0, 296].map(|i: usize| i32::from(table[i]));
        assert_eq!(got, want);
    }

    /// The shared test generator, with the draws these tests need.
    struct Rng(crate::testing::SplitMix64);
    impl Rng {
        fn new(seed: u64) -> Rng {
            Rng(crate::testing::SplitMix64::new(seed))
        }
        fn unit(&mut self) -> f32 {
            self.0.unit_f32()
        }
        /// Log-uniform magnitude in [1e-6, 1e3], occasionally negative.
        fn radiance(&mut self) -> f32 {
            let m = 10f32.powf(-6.0 + 9.0 * self.unit());
            if self.0.below(16) == 0 {
                -m
            } else {
                m
            }
        }
    }

    fn channels(p: u32) -> [i32; 3] {
        [
            (p >> 16) as i32 & 0xff,
            (p >> 8) as i32 & 0xff,
            p as i32 & 0xff,
        ]
    }

    fn max_channel_diff(a: u32, b: u32) -> i32 {
        let (a, b) = (channels(a), channels(b));
        (0..3).map(|c| (a[c] - b[c]).abs()).max().unwrap()
    }

    fn tone_mappings() -> Vec<ToneMapping> {
        let mut v = Vec::new();
        for curve in ToneCurve::ALL {
            for (exposure, wb) in [
                (10.0, [1.0, 1.0, 1.0]),
                (1.0, [1.2, 1.0, 0.7]),
                (0.37, [0.9, 1.1, 2.5]),
            ] {
                v.push(ToneMapping {
                    exposure,
                    white_balance: wb,
                    curve,
                });
            }
        }
        v
    }

    #[test]
    fn oetf_known_values_and_inverse() {
        assert_eq!(linear_to_srgb(0.0), 0.0);
        assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
        assert!((linear_to_srgb(0.001) - 0.012_92).abs() < 1e-7);
        // Continuity at the knee.
        let k = 0.003_130_8f32;
        assert!((linear_to_srgb(k) - linear_to_srgb(k * (1.0 + 1e-6))).abs() < 1e-5);
        assert!((linear_to_srgb(0.18) - 0.461_356).abs() < 1e-5);
        assert!(linear_to_srgb(f32::NAN).is_nan());
        for i in 0..=10_000 {
            let x = i as f32 / 10_000.0;
            let y = linear_to_srgb(x);
            assert!(
                (srgb_to_linear(y) - x).abs() <= 2e-6 * x.max(1e-3),
                "x = {x}"
            );
        }
    }

    #[test]
    fn lut_within_one_code_of_exact_oetf_dense_sweep() {
        // Through the whole fast path with the identity scene transform (Clamp, exposure 1).
        let tm = ToneMapping {
            exposure: 1.0,
            white_balance: [1.0; 3],
            curve: ToneCurve::Clamp,
        };
        let n = 1usize << 22;
        let t: Vec<f32> = (0..n).map(|i| i as f32 / (n - 1) as f32).collect();
        let rgb: Vec<f32> = t.iter().flat_map(|&t| [t, t, t]).collect();
        let mut out = vec![0u32; n];
        encode_rgb_to_u32(&rgb, &mut out, &tm);
        let mut mismatches = 0usize;
        for (i, (&t, &p)) in t.iter().zip(&out).enumerate() {
            let exact = i32::from(srgb8_exact(f64::from(t)));
            for c in channels(p) {
                let d = (c - exact).abs();
                assert!(d <= 1, "t[{i}] = {t}: lut {c} exact {exact}");
                mismatches += usize::from(d != 0);
            }
        }
        // Also the table entries themselves: every code 0..=255 appears and is monotonic.
        let lut = oetf_lut();
        assert!(lut.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!((lut[0], lut[OETF_LUT_SIZE - 1]), (0, 255));
        println!("LUT dense sweep: {n} values, {mismatches} off-by-one channel codes");
    }

    #[test]
    fn wide_exp_is_accurate() {
        // The Exponential curve uses wide's f32x8::exp on [-1e4, 0].
        let mut worst = 0f64;
        let n = 200_000;
        for i in 0..n {
            let x = -87.0 * i as f32 / n as f32;
            let got = f64::from(f32x8::splat(x).exp().to_array()[0]);
            let want = f64::from(x).exp();
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst <= 1e-6, "worst relative error {worst}");
        assert_eq!(f32x8::splat(-1e4).exp().to_array()[0], 0.0);
        println!("wide f32x8::exp worst relative error on [-87, 0]: {worst:.2e}");
    }

    #[test]
    fn fast_path_matches_oracle_random_and_edges() {
        let mut rng = Rng::new(0x1234_5678_9abc_def1);
        let edges = EDGE_VALUES;
        let n = 200_003; // not a multiple of 8: exercises the tail
        let mut rgb: Vec<f32> = (0..3 * n).map(|_| rng.radiance()).collect();
        // Put every ordered pair of edge values into some pixels.
        let mut k = 0;
        for &a in &edges {
            for &b in &edges {
                rgb[3 * k] = a;
                rgb[3 * k + 1] = b;
                rgb[3 * k + 2] = edges[k % edges.len()];
                k += 1;
            }
        }
        for tm in tone_mappings() {
            let mut out = vec![0u32; n];
            encode_rgb_to_u32(&rgb, &mut out, &tm);
            let mut differing = 0usize;
            for (i, &p) in out.iter().enumerate() {
                let px = [rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]];
                let oracle = encode_pixel(px, &tm);
                let d = max_channel_diff(p, oracle);
                assert!(
                    d <= 1,
                    "{tm:?} pixel {px:?}: fast {p:06x} oracle {oracle:06x}"
                );
                assert_eq!(p & 0xff00_0000, 0);
                differing += usize::from(p != oracle);
                if px.iter().any(|c| !c.is_finite()) {
                    assert_eq!(p, 0, "{px:?}");
                }
            }
            println!("{tm:?}: {differing}/{n} pixels differ from the oracle by one code");
            assert!(
                differing * 100 < n,
                "too many off-by-one pixels: {differing}"
            );
        }
    }

    #[test]
    fn packet_encoder_equals_interleaved_encoder() {
        // `DisplayEncoder::encode_x8` on SoA lanes against `encode_rgb_to_u32` on the same
        // pixels interleaved, bit for bit: random radiance and every edge value in every
        // channel and lane.
        let mut rng = Rng::new(0x5eed);
        let edges = EDGE_VALUES;
        for tm in tone_mappings() {
            let enc = DisplayEncoder::new(&tm);
            assert_eq!(enc.black(), encode_pixel([0.0; 3], &tm));
            for k in 0..2000 {
                let px: [[f32; 3]; 8] = std::array::from_fn(|lane| {
                    std::array::from_fn(|c| {
                        if k < 300 && (lane + c + k) % 3 == 0 {
                            edges[(k + lane * 7 + c) % edges.len()]
                        } else {
                            rng.radiance()
                        }
                    })
                });
                let soa = Vec3x8::from_lanes(px.map(glam::Vec3::from_array));
                let interleaved: Vec<f32> = px.iter().flatten().copied().collect();
                let mut want = [0u32; 8];
                encode_rgb_to_u32(&interleaved, &mut want, &tm);
                assert_eq!(enc.encode_x8(&soa), want, "{tm:?} {px:?}");
            }
        }
    }

    #[test]
    fn edge_cases_exact() {
        let tm = ToneMapping::default();
        for tm in [
            tm,
            ToneMapping {
                curve: ToneCurve::AcesFitted,
                ..tm
            },
            ToneMapping {
                curve: ToneCurve::Clamp,
                ..tm
            },
        ] {
            for px in [
                [0.0; 3],
                [-1.0; 3],
                [1e-45; 3],
                [-f32::MAX; 3],
                [f32::NAN, 1.0, 1.0],
                [1.0, f32::INFINITY, 1.0],
                [1.0, 1.0, f32::NEG_INFINITY],
            ] {
                assert_eq!(to_srgb8(px, &tm), [0, 0, 0], "{tm:?} {px:?}");
                assert_eq!(encode_pixel(px, &tm), 0);
            }
            for px in [[1e30; 3], [f32::MAX; 3], [1e4; 3]] {
                assert_eq!(to_srgb8(px, &tm), [255, 255, 255], "{tm:?} {px:?}");
                assert_eq!(encode_pixel(px, &tm), 0xff_ffff);
            }
            assert_eq!(to_srgb8([1e30, -5.0, 0.0], &tm), [255, 0, 0]);
        }
        // Broken parameters give black, not garbage.
        for exposure in [f32::NAN, f32::INFINITY, -1.0, 0.0] {
            let tm = ToneMapping {
                exposure,
                ..ToneMapping::default()
            };
            assert_eq!(to_srgb8([1.0, 0.5, 0.2], &tm), [0, 0, 0]);
            assert_eq!(encode_pixel([1.0, 0.5, 0.2], &tm), 0);
        }
    }

    #[test]
    fn position_independent_and_tail_lengths() {
        let mut rng = Rng::new(99);
        for n in 0..=33 {
            let rgb: Vec<f32> = (0..3 * n).map(|_| rng.radiance() * 0.1).collect();
            let mut out = vec![0xdead_beef; n];
            let tm = ToneMapping::default();
            encode_rgb_to_u32(&rgb, &mut out, &tm);
            for i in 0..n {
                let single = to_srgb8([rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]], &tm);
                assert_eq!(
                    out[i],
                    pack(single[0], single[1], single[2]),
                    "n = {n}, i = {i}"
                );
            }
        }
    }

    #[test]
    #[should_panic(expected = "need 3 per pixel")]
    fn length_mismatch_panics() {
        encode_rgb_to_u32(&[0.0; 7], &mut [0u32; 2], &ToneMapping::default());
    }

    #[test]
    fn curves_formulas() {
        let x = 0.7f32;
        assert!((ToneCurve::Exponential.apply(x) - (1.0 - (-x).exp())).abs() < 1e-7);
        let aces = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
        assert!((ToneCurve::AcesFitted.apply(x) - aces).abs() < 1e-7);
        assert_eq!(ToneCurve::AcesFitted.apply(8.0), 1.0);
        assert_eq!(ToneCurve::Clamp.apply(x), x);
        assert_eq!(ToneCurve::Clamp.apply(3.0), 1.0);
        for c in ToneCurve::ALL {
            assert_eq!(c.apply(f32::NAN), 0.0);
            assert_eq!(c.apply(-2.0), 0.0);
            assert_eq!(c.apply(f32::INFINITY), 1.0);
        }
    }

    #[test]
    fn curve_names_round_trip() {
        for c in ToneCurve::ALL {
            assert_eq!(c.to_string().parse::<ToneCurve>(), Ok(c));
        }
        assert_eq!("ACES".parse::<ToneCurve>(), Ok(ToneCurve::AcesFitted));
        assert_eq!(
            " Exponential ".parse::<ToneCurve>(),
            Ok(ToneCurve::Exponential)
        );
        let e = "filmic".parse::<ToneCurve>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown tone curve \"filmic\" (expected exponential, aces or clamp)"
        );
        assert_eq!(ToneMapping::default().curve, ToneCurve::Exponential);
        assert_eq!(ToneMapping::default().exposure, 10.0);
    }

    #[test]
    fn white_balance_maps_white_to_grey_of_same_luminance() {
        let white = [1.3f32, 1.0, 0.6];
        let m = white_balance_from_white_point(white);
        let y: f32 = white.iter().zip(REC709_LUMINANCE).map(|(w, k)| w * k).sum();
        for c in 0..3 {
            assert!((white[c] * m[c] - y).abs() < 1e-6 * y);
        }
        let grey = white_balance_from_white_point([0.5; 3]);
        assert!(grey.iter().all(|m| (m - 1.0).abs() < 1e-6), "{grey:?}");
        for bad in [
            [0.0, 1.0, 1.0],
            [f32::NAN, 1.0, 1.0],
            [1.0, -1.0, 1.0],
            [1.0, 1.0, f32::INFINITY],
            [1e-45, 1.0, 1e38],
        ] {
            assert_eq!(white_balance_from_white_point(bad), [1.0; 3], "{bad:?}");
        }
    }

    /// A scalar version of the fast path (same LUT, f32 scalar curve), for the timing only:
    /// tells whether the f32x8 kernel pays.
    fn encode_scalar_lut(linear_rgb: &[f32], out: &mut [u32], tm: &ToneMapping) {
        let s = tm.channel_scale();
        let lut = oetf_lut();
        for (px, o) in linear_rgb.chunks_exact(3).zip(out.iter_mut()) {
            if !px.iter().all(|c| c.is_finite()) {
                *o = 0;
                continue;
            }
            let code = |c: usize| {
                let t = tm.curve.apply(px[c] * s[c]);
                lut[(t.sqrt() * (OETF_LUT_SIZE - 1) as f32 + 0.5) as usize & (OETF_LUT_SIZE - 1)]
            };
            *o = pack(code(0), code(1), code(2));
        }
    }

    #[test]
    fn timing_1280x720() {
        let (w, h) = (1280usize, 720usize);
        let n = w * h;
        let mut rng = Rng::new(7);
        let rgb: Vec<f32> = (0..3 * n).map(|_| rng.unit() * 0.3).collect();
        let mut out = vec![0u32; n];
        let best = |f: &mut dyn FnMut()| {
            (0..7)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min)
        };
        for curve in ToneCurve::ALL {
            let tm = ToneMapping {
                curve,
                ..ToneMapping::default()
            };
            encode_rgb_to_u32(&rgb, &mut out, &tm); // warm the LUT
            let fast = best(&mut || encode_rgb_to_u32(&rgb, &mut out, &tm));
            let scalar = best(&mut || encode_scalar_lut(&rgb, &mut out, &tm));
            let oracle = best(&mut || {
                for (px, o) in rgb.chunks_exact(3).zip(out.iter_mut()) {
                    *o = encode_pixel([px[0], px[1], px[2]], &tm);
                }
            });
            // The same pixel count as 900 cache-resident 64×16 tiles (no DRAM traffic).
            let tile = 64 * 16;
            let tiled = best(&mut || {
                for _ in 0..n / tile {
                    encode_rgb_to_u32(&rgb[..3 * tile], &mut out[..tile], &tm);
                }
            });
            println!(
                "encode 1280x720 {curve}: fast path on 900 in-cache 64x16 tiles {tiled:.2} ms"
            );
            println!(
                "encode 1280x720 {curve}: oracle {oracle:.2} ms, scalar+LUT {scalar:.2} ms, f32x8 fast path {fast:.2} ms \
                 (oracle/fast {:.1}x, scalar/fast {:.1}x)",
                oracle / fast,
                scalar / fast
            );
        }
    }
}

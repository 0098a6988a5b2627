//! Table storage: flat, texel-major, channel-interleaved arrays (one texel's channels are
//! adjacent), f32 or f16; scalar bilinear and quadrilinear lookups with the same conventions
//! as GPU textures with clamp-to-edge (texel centres at `(i + 0.5)/n`).

pub mod cache;
pub mod file;
mod transmittance;

pub use transmittance::TransmittanceTable;

use crate::mapping::{self, Shell, TableSizes};
use glam::DVec3;
use half::f16;

/// A table element: f32 or f16.
pub trait Texel: Copy + Send + Sync + 'static {
    fn to_f32(self) -> f32;
    fn from_f32(x: f32) -> Self;
}

impl Texel for f32 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self
    }
    #[inline(always)]
    fn from_f32(x: f32) -> Self {
        x
    }
}

impl Texel for f16 {
    #[inline(always)]
    fn to_f32(self) -> f32 {
        f16::to_f32(self)
    }
    #[inline(always)]
    fn from_f32(x: f32) -> Self {
        f16::from_f32(x)
    }
}

/// Storage precision of the 4D scattering tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F16,
}

impl std::str::FromStr for Precision {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "f32" => Ok(Precision::F32),
            "f16" => Ok(Precision::F16),
            other => Err(format!("unknown precision '{other}' (expected f32 or f16)")),
        }
    }
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Precision::F32 => "f32",
            Precision::F16 => "f16",
        })
    }
}

/// Number of channels of every table (three wavelength bands).
pub const CHANNELS: usize = 3;

/// A 2D table of RGB texels: `width` along u, `height` along v, row-major
/// (`index = (y·width + x)·3 + channel`).
#[derive(Clone, Debug, PartialEq)]
pub struct Table2 {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Table2 {
    pub fn zeros(width: usize, height: usize) -> Table2 {
        Table2 {
            width,
            height,
            data: vec![0.0; width * height * CHANNELS],
        }
    }

    /// The table whose texel (x, y) is `f(x, y)`, rows computed in parallel (rayon).
    pub fn from_fn_par(
        width: usize,
        height: usize,
        f: impl Fn(usize, usize) -> DVec3 + Sync,
    ) -> Table2 {
        Table2::from_rows_par(width, height, |y, row| {
            for (x, texel) in row.chunks_exact_mut(CHANNELS).enumerate() {
                texel.copy_from_slice(&f(x, y).as_vec3().to_array());
            }
        })
    }

    /// The table whose row y (`width × CHANNELS` floats, zero on entry) `fill_row(y, row)`
    /// writes, rows computed in parallel (rayon).
    pub fn from_rows_par(
        width: usize,
        height: usize,
        fill_row: impl Fn(usize, &mut [f32]) + Sync,
    ) -> Table2 {
        use rayon::prelude::*;
        let mut table = Table2::zeros(width, height);
        table
            .data
            .par_chunks_mut(width * CHANNELS)
            .enumerate()
            .for_each(|(y, row)| fill_row(y, row));
        table
    }

    #[inline]
    pub fn texel(&self, x: usize, y: usize) -> DVec3 {
        let i = (y * self.width + x) * CHANNELS;
        DVec3::new(
            self.data[i] as f64,
            self.data[i + 1] as f64,
            self.data[i + 2] as f64,
        )
    }

    #[inline]
    pub fn set(&mut self, x: usize, y: usize, value: DVec3) {
        let i = (y * self.width + x) * CHANNELS;
        self.data[i] = value.x as f32;
        self.data[i + 1] = value.y as f32;
        self.data[i + 2] = value.z as f32;
    }

    /// Bilinear lookup at texture coordinates (u, v) in [0, 1], clamp-to-edge.
    #[inline]
    pub fn bilinear(&self, u: f64, v: f64) -> DVec3 {
        let x = axis(u, self.width);
        let y = axis(v, self.height);
        let a = self.texel(x.i0, y.i0).lerp(self.texel(x.i1, y.i0), x.f);
        let b = self.texel(x.i0, y.i1).lerp(self.texel(x.i1, y.i1), x.f);
        a.lerp(b, y.f)
    }
}

/// The two texels around a coordinate on one axis and the weight of the second.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisTaps {
    pub i0: usize,
    pub i1: usize,
    pub f: f64,
}

/// Splits texture coordinate `u` on an axis of `n` texels into the two texels around it and
/// the weight of the second: texel position `u·n − 0.5`, clamped to [0, n − 1].
#[inline(always)]
pub fn axis(u: f64, n: usize) -> AxisTaps {
    node_axis(u * n as f64 - 0.5, n)
}

/// Taps for a position `x` in texel units (texel i at x = i), clamped to [0, n − 1].
#[inline(always)]
pub fn node_axis(x: f64, n: usize) -> AxisTaps {
    let x = mapping::clamp_nan_low(x, 0.0, (n - 1) as f64);
    let i0 = (x as usize).min(n - 1);
    AxisTaps {
        i0,
        i1: (i0 + 1).min(n - 1),
        f: x - i0 as f64,
    }
}

/// The nu axis of a scattering table: texels sit at `u_nu = j/(n − 1)` exactly.
#[inline(always)]
pub fn nu_axis(u_nu: f64, n: usize) -> AxisTaps {
    node_axis(u_nu * (n - 1) as f64, n)
}

/// How lookups of the radiance tables interpolate between mu_s texels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MuSBlend {
    /// [`mu_s_blend`]: follows the exponential fall of the sky below the horizon. For tables
    /// of non-negative radiance (everything the precomputation makes).
    #[default]
    PowerMean,
    /// Linear, as on every other axis. For tables whose lookups must commute with linear
    /// combinations of tables: the precomputed-luminance mode's folded linear-sRGB tables
    /// (which may hold negative values) and the per-band-triplet reference they are checked
    /// against (`crate::spectral`).
    Linear,
}

/// Largest ratio between the two texels of a mu_s pair that [`mu_s_blend`] interpolates as a
/// power mean (see there).
pub const MU_S_BLEND_MAX_RATIO: f64 = 16.0;

/// Eighth roots of the pair ratios between which [`mu_s_blend`] ramps from linear (ratio 1.5)
/// to the power mean (ratio 4): `1.5^(1/8)` and `1/(4^(1/8) − 1.5^(1/8))`.
pub const MU_S_BLEND_RAMP_LOW: f64 = 1.051_991_365_316_131;
pub const MU_S_BLEND_RAMP_SCALE: f64 = 1.0 / (1.189_207_115_002_721 - MU_S_BLEND_RAMP_LOW);

/// `x⁸` by three squarings.
#[inline(always)]
fn pow8(x: f64) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    x4 * x4
}

/// `x^(1/8)` of `max(x, 0)` by three square roots.
#[inline(always)]
pub fn eighth_root(x: f64) -> f64 {
    x.max(0.0).sqrt().sqrt().sqrt()
}

/// Interpolation of the radiance tables between two neighbouring texels `a` (weight 1 − f)
/// and `b` (weight f) of the mu_s axis: where they differ by more than ×4, a power mean with
/// exponent 1/8 on the values raised to at least `m/16` (`m = max(a, b)`), corrected back to
/// a and b at the texels; where they differ by less than ×1.5, linear; in between a mix:
/// `a' = max(a, m/16)`, `b' = max(b, m/16)`,
/// `P = ((1 − f)·a'^{1/8} + f·b'^{1/8})⁸ − (1 − f)(a' − a) − f(b' − b)`, `L = (1 − f)a + f b`,
/// `blend = max(L + w·(P − L), 0)` with `w = clamp((ρ' − 1.5^{1/8})/(4^{1/8} − 1.5^{1/8}),
/// 0, 1)` of the ratio of the raised roots `ρ' = max(a', b')^{1/8}/min(a', b')^{1/8}`.
///
/// The power mean follows the sky's exponential fall below the horizon, where a linear blend
/// bends its log-slope at every texel; the raise to m/16 keeps it Lipschitz (f16 rounding of a
/// tiny texel is not amplified); the ramp keeps the linear blend where the sky changes slowly
/// (docs/ARCHITECTURE.md, § The mu_s blend, has the measurements). The blend is continuous in
/// a, b and f, equals a at f = 0 exactly (P is evaluated as
/// `a + (P(f) − P(0)) − f((b' − b) − (a' − a))`, `P(0) = a'`) and b at f = 1 to rounding, is 0
/// for a = b = 0, and scales with its inputs (f16 scale exponents pass through it).
#[inline]
pub fn mu_s_blend(a: f64, b: f64, f: f64) -> f64 {
    mu_s_blend_with_roots(a, b, eighth_root(a), eighth_root(b), f)
}

/// The terms of [`mu_s_blend`] that do not depend on f: the raised roots `a'^{1/8}`,
/// `b'^{1/8}`, the raises `a' − a`, `b' − b` and the ramp weight w.
struct BlendTerms {
    ra: f64,
    rb: f64,
    ca: f64,
    cb: f64,
    w: f64,
}

impl BlendTerms {
    #[inline(always)]
    fn new(a: f64, b: f64, root_a: f64, root_b: f64) -> BlendTerms {
        // (m/16)^(1/8) = m^(1/8)/sqrt(2).
        let low_root = root_a.max(root_b) * std::f64::consts::FRAC_1_SQRT_2;
        let (ra, rb) = (root_a.max(low_root), root_b.max(low_root));
        let low = a.max(b) * (1.0 / MU_S_BLEND_MAX_RATIO);
        let (ca, cb) = ((low - a).max(0.0), (low - b).max(0.0));
        // Linear below a ratio of 1.5, the power mean above 4 (ramped in the roots' ratio).
        let w = ((ra.max(rb) - MU_S_BLEND_RAMP_LOW * ra.min(rb)) * MU_S_BLEND_RAMP_SCALE
            / ra.min(rb).max(f64::MIN_POSITIVE))
        .clamp(0.0, 1.0);
        BlendTerms { ra, rb, ca, cb, w }
    }
}

/// [`mu_s_blend`] from the values and their eighth roots, in the operations of
/// its lane twin (in the lane layer) repeats.
#[inline]
pub fn mu_s_blend_with_roots(a: f64, b: f64, root_a: f64, root_b: f64, f: f64) -> f64 {
    let BlendTerms { ra, rb, ca, cb, w } = BlendTerms::new(a, b, root_a, root_b);
    // The power mean's rise from f = 0, so that the blend is a itself there (no rounding).
    let rise = pow8((rb - ra).mul_add(f, ra)) - pow8(ra);
    let power = (cb - ca).mul_add(-f, rise) + a;
    let linear = (b - a).mul_add(f, a);
    (power - linear).mul_add(w, linear).max(0.0)
}

/// [`mu_s_blend`] of a fixed pair (a, b) as a function of f alone:
/// `blend(f) = max(k0 + f·k1 + (α + f·Δ)⁸, 0)` with `α = w^{1/8}·a'^{1/8}`,
/// `Δ = w^{1/8}·(b'^{1/8} − a'^{1/8})`, `k0 = a − w·a'`, `k1 = (1 − w)(b − a) − w((b' − b) −
/// (a' − a))` (the terms of `mu_s_blend` regrouped; a', b', w as there). Returns
/// `[α, Δ, k0, k1]`: the lane-layout slabs store them per texel pair, so a lookup costs one
/// FMA, three squarings and two adds per tap instead of the blend's 25 operations.
pub fn mu_s_blend_pair(a: f64, b: f64) -> [f64; 4] {
    let BlendTerms { ra, rb, ca, cb, w } = BlendTerms::new(a, b, eighth_root(a), eighth_root(b));
    let w8 = eighth_root(w);
    [
        w8 * ra,
        w8 * (rb - ra),
        a - w * pow8(ra),
        (1.0 - w) * (b - a) - w * (cb - ca),
    ]
}

/// [`mu_s_blend`] at f from the coefficients of [`mu_s_blend_pair`].
#[inline]
pub fn mu_s_blend_from_pair([alpha, delta, k0, k1]: [f64; 4], f: f64) -> f64 {
    (pow8(delta.mul_add(f, alpha)) + k1.mul_add(f, k0)).max(0.0)
}

/// A 4D scattering table over (r, mu, mu_s, nu), laid out as Bruneton's 3D texture:
/// `index = (((i_r·n_mu + i_mu)·n_nu + i_nu)·n_mu_s + i_mu_s)·3 + channel`.
///
/// Elements hold `value · 2^scale_log2`. f32 tables use 0; f16 tables pick the exponent that
/// puts the largest value near 2¹⁴, so that the faint twilight sky (10⁻⁸ of the noon sky)
/// stays in f16's normal range instead of flushing to zero.
#[derive(Clone, Debug, PartialEq)]
pub struct Table4<T: Texel> {
    pub n_r: usize,
    pub n_mu: usize,
    pub n_mu_s: usize,
    pub n_nu: usize,
    pub scale_log2: i8,
    pub data: Vec<T>,
}

impl<T: Texel> Table4<T> {
    pub fn zeros(sizes: &TableSizes) -> Table4<T> {
        Table4 {
            n_r: sizes.scattering_r,
            n_mu: sizes.scattering_mu,
            n_mu_s: sizes.scattering_mu_s,
            n_nu: sizes.scattering_nu,
            scale_log2: 0,
            data: vec![T::from_f32(0.0); sizes.scattering_texels() * CHANNELS],
        }
    }

    /// Index of the first channel of texel (i_r, i_mu, i_mu_s, i_nu).
    #[inline(always)]
    pub fn index(&self, i_r: usize, i_mu: usize, i_mu_s: usize, i_nu: usize) -> usize {
        (((i_r * self.n_mu + i_mu) * self.n_nu + i_nu) * self.n_mu_s + i_mu_s) * CHANNELS
    }

    /// The stored (scaled) texel at `index`; multiply by [`Table4::unscale`] for the value.
    #[inline(always)]
    pub fn stored_at(&self, index: usize) -> DVec3 {
        DVec3::new(
            self.data[index].to_f32() as f64,
            self.data[index + 1].to_f32() as f64,
            self.data[index + 2].to_f32() as f64,
        )
    }

    /// The texel value at `index` (first channel).
    #[inline(always)]
    pub fn texel_at(&self, index: usize) -> DVec3 {
        self.stored_at(index) * self.unscale()
    }

    /// `2^−scale_log2`: converts stored elements to values.
    #[inline(always)]
    pub fn unscale(&self) -> f64 {
        (-(self.scale_log2 as f64)).exp2()
    }

    /// Quadrilinear lookup at (u_r, u_mu, u_mu_s, u_nu): two trilinear samples of the
    /// (r, mu, mu_s) volume in the nu slices around `u_nu·(n_nu − 1)`, blended in nu; linear
    /// on every axis (the precomputation's lookups; the renderer's are
    /// [`Table4::sample_radiance`]).
    pub fn sample(&self, c: mapping::ScatteringCoord) -> DVec3 {
        self.sample_taps(
            axis(c.u_r, self.n_r),
            axis(c.u_mu, self.n_mu),
            axis(c.u_mu_s, self.n_mu_s),
            nu_axis(c.u_nu, self.n_nu),
        )
    }

    /// Quadrilinear interpolation from precomputed taps on each axis (the precomputation
    /// shares the r and mu taps between many samples).
    #[inline]
    pub fn sample_taps(&self, r: AxisTaps, mu: AxisTaps, mu_s: AxisTaps, nu: AxisTaps) -> DVec3 {
        self.sample_taps_with::<false>(r, mu, mu_s, nu)
    }

    /// The lookup of the finished radiance tables at (u_r, u_mu, u_mu_s, u_nu): as
    /// [`Table4::sample`] with each pair of mu_s texels blended by [`mu_s_blend`] instead of
    /// linearly. (The precomputation reads its per-order tables with the linear
    /// [`Table4::sample`]; its own mu_s interpolation only shapes smooth integrands.)
    pub fn sample_radiance(&self, c: mapping::ScatteringCoord) -> DVec3 {
        self.sample_taps_with::<true>(
            axis(c.u_r, self.n_r),
            axis(c.u_mu, self.n_mu),
            axis(c.u_mu_s, self.n_mu_s),
            nu_axis(c.u_nu, self.n_nu),
        )
    }

    /// [`Table4::sample_radiance`] or, for [`MuSBlend::Linear`], [`Table4::sample`].
    pub fn sample_with(&self, c: mapping::ScatteringCoord, blend: MuSBlend) -> DVec3 {
        match blend {
            MuSBlend::PowerMean => self.sample_radiance(c),
            MuSBlend::Linear => self.sample(c),
        }
    }

    /// Quadrilinear interpolation, mu_s blended by [`mu_s_blend`] if `MU_S_BLEND`, else
    /// linearly; then mu, r, nu linearly.
    #[inline(always)]
    fn sample_taps_with<const MU_S_BLEND: bool>(
        &self,
        r: AxisTaps,
        mu: AxisTaps,
        mu_s: AxisTaps,
        nu: AxisTaps,
    ) -> DVec3 {
        let trilinear = |n: usize| {
            let t = |ir: usize, im: usize| {
                let base = self.index(ir, im, 0, n);
                let a = self.stored_at(base + mu_s.i0 * CHANNELS);
                let b = self.stored_at(base + mu_s.i1 * CHANNELS);
                if MU_S_BLEND {
                    DVec3::new(
                        mu_s_blend(a.x, b.x, mu_s.f),
                        mu_s_blend(a.y, b.y, mu_s.f),
                        mu_s_blend(a.z, b.z, mu_s.f),
                    )
                } else {
                    a.lerp(b, mu_s.f)
                }
            };
            let a = t(r.i0, mu.i0).lerp(t(r.i0, mu.i1), mu.f);
            let b = t(r.i1, mu.i0).lerp(t(r.i1, mu.i1), mu.f);
            a.lerp(b, r.f)
        };
        let stored = if nu.f == 0.0 {
            trilinear(nu.i0)
        } else {
            trilinear(nu.i0).lerp(trilinear(nu.i1), nu.f)
        };
        stored * self.unscale()
    }

    /// Memory of the payload in bytes.
    pub fn bytes(&self) -> usize {
        self.data.len() * std::mem::size_of::<T>()
    }

    /// The same table in another precision with scale exponent `scale_log2`.
    pub fn convert<U: Texel>(&self, scale_log2: i8) -> Table4<U> {
        let k = ((scale_log2 as i32 - self.scale_log2 as i32) as f32).exp2();
        Table4 {
            n_r: self.n_r,
            n_mu: self.n_mu,
            n_mu_s: self.n_mu_s,
            n_nu: self.n_nu,
            scale_log2,
            data: self
                .data
                .iter()
                .map(|x| U::from_f32(x.to_f32() * k))
                .collect(),
        }
    }

    /// The scale exponent that maps the largest |value| to [2¹³, 2¹⁴) (0 for an all-zero
    /// table), clamped to ±60: used for f16 storage (largest finite f16: 65504).
    pub fn f16_scale_log2(&self) -> i8 {
        let unscale = self.unscale() as f32;
        let max = self
            .data
            .iter()
            .map(|x| (x.to_f32() * unscale).abs())
            .filter(|x| x.is_finite())
            .fold(0.0f32, f32::max);
        if max > 0.0 {
            (14.0 - max.log2().floor() - 1.0).clamp(-60.0, 60.0) as i8
        } else {
            0
        }
    }
}

/// A scattering table in either precision.
#[derive(Clone, Debug, PartialEq)]
pub enum ScatteringTable {
    F32(Table4<f32>),
    F16(Table4<f16>),
}

impl ScatteringTable {
    /// The radiance lookup [`Table4::sample_radiance`] (mu_s blended by [`mu_s_blend`]).
    pub fn sample(&self, c: mapping::ScatteringCoord) -> DVec3 {
        self.sample_with(c, MuSBlend::PowerMean)
    }

    /// [`Table4::sample_with`].
    pub fn sample_with(&self, c: mapping::ScatteringCoord, blend: MuSBlend) -> DVec3 {
        match self {
            ScatteringTable::F32(t) => t.sample_with(c, blend),
            ScatteringTable::F16(t) => t.sample_with(c, blend),
        }
    }
    /// The value of texel (i_r, i_mu, i_mu_s, i_nu) (unscaled).
    pub fn texel(&self, i_r: usize, i_mu: usize, i_mu_s: usize, i_nu: usize) -> DVec3 {
        match self {
            ScatteringTable::F32(t) => t.texel_at(t.index(i_r, i_mu, i_mu_s, i_nu)),
            ScatteringTable::F16(t) => t.texel_at(t.index(i_r, i_mu, i_mu_s, i_nu)),
        }
    }
    pub fn bytes(&self) -> usize {
        match self {
            ScatteringTable::F32(t) => t.bytes(),
            ScatteringTable::F16(t) => t.bytes(),
        }
    }
    pub fn precision(&self) -> Precision {
        match self {
            ScatteringTable::F32(_) => Precision::F32,
            ScatteringTable::F16(_) => Precision::F16,
        }
    }
    pub fn from_f32(table: Table4<f32>, precision: Precision) -> ScatteringTable {
        match precision {
            Precision::F32 => ScatteringTable::F32(table),
            Precision::F16 => ScatteringTable::F16(table.convert(table.f16_scale_log2())),
        }
    }

    /// Scale exponent of the stored elements (see [`Table4`]).
    pub fn scale_log2(&self) -> i8 {
        match self {
            ScatteringTable::F32(t) => t.scale_log2,
            ScatteringTable::F16(t) => t.scale_log2,
        }
    }
}

/// Everything the renderer needs, computed for one atmosphere at three bands.
///
/// * `transmittance`: T(r, mu) to the top boundary, f32 (small; ratios of it must stay exact).
/// * `scattering`: single Rayleigh plus all multiple-scattering orders divided by the Rayleigh
///   phase (Bruneton's combined convention), phase not applied, solar irradiance included.
/// * `single_mie_scattering`: single Mie scattering, phase not applied.
/// * `irradiance`: indirect ground irradiance for horizontal surfaces (direct sun excluded).
#[derive(Clone, Debug, PartialEq)]
pub struct TableSet {
    pub shell: Shell,
    pub sizes: TableSizes,
    /// Hash of everything the tables depend on (atmosphere, sizes, orders, integrator version).
    pub parameter_hash: u64,
    /// Scattering orders summed in the tables.
    pub orders: u32,
    /// The optical depth to the top τ(r, mu) and its `exp(−τ)`.
    pub transmittance: TransmittanceTable,
    pub scattering: ScatteringTable,
    pub single_mie_scattering: ScatteringTable,
    pub irradiance: Table2,
}

impl TableSet {
    pub fn precision(&self) -> Precision {
        self.scattering.precision()
    }

    /// Total memory of the tables in bytes.
    pub fn bytes(&self) -> usize {
        (2 * self.transmittance.optical_depth().data.len() + self.irradiance.data.len()) * 4
            + self.scattering.bytes()
            + self.single_mie_scattering.bytes()
    }

    /// The same tables with the 4D tables stored at another precision.
    pub fn with_precision(&self, precision: Precision) -> TableSet {
        let to = |t: &ScatteringTable| match (t, precision) {
            (ScatteringTable::F32(t), Precision::F16) => {
                ScatteringTable::F16(t.convert(t.f16_scale_log2()))
            }
            (ScatteringTable::F16(t), Precision::F32) => ScatteringTable::F32(t.convert(0)),
            (t, _) => t.clone(),
        };
        TableSet {
            scattering: to(&self.scattering),
            single_mie_scattering: to(&self.single_mie_scattering),
            ..self.clone()
        }
    }

    /// T(r, mu) to the top boundary (bilinear in the texels' `exp(−τ)`).
    pub fn transmittance_to_top(&self, r: f64, mu: f64) -> DVec3 {
        let (u, v) = mapping::transmittance_uv(&self.shell, &self.sizes, r, mu);
        self.transmittance.transmittance_at(u, v)
    }

    /// τ(r, mu) to the top boundary (bilinear).
    pub fn optical_depth_to_top(&self, r: f64, mu: f64) -> DVec3 {
        let (u, v) = mapping::transmittance_uv(&self.shell, &self.sizes, r, mu);
        self.transmittance.optical_depth_at(u, v)
    }

    /// Indirect ground irradiance at (r, mu_s) (bilinear).
    pub fn irradiance(&self, r: f64, mu_s: f64) -> DVec3 {
        let (u, v) = mapping::irradiance_uv(&self.shell, &self.sizes, r, mu_s);
        self.irradiance.bilinear(u, v)
    }

    /// (combined Rayleigh + multiple, single Mie) scattering at (r, mu, mu_s, nu) of a ray that
    /// meets the ground iff `ground`, phase not applied ([`ScatteringTable::sample`]: mu_s
    /// blended by [`mu_s_blend`]).
    pub fn scattering(&self, r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool) -> (DVec3, DVec3) {
        self.scattering_with(r, mu, mu_s, nu, ground, MuSBlend::PowerMean)
    }

    /// [`TableSet::scattering`] with the mu_s interpolation `blend`.
    pub fn scattering_with(
        &self,
        r: f64,
        mu: f64,
        mu_s: f64,
        nu: f64,
        ground: bool,
        blend: MuSBlend,
    ) -> (DVec3, DVec3) {
        let c = mapping::scattering_coord(&self.shell, &self.sizes, r, mu, mu_s, nu, ground);
        (
            self.scattering.sample_with(c, blend),
            self.single_mie_scattering.sample_with(c, blend),
        )
    }
}

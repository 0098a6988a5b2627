//! The tables laid out for the 8-lane renderer: one `f32x8` per texel, so that each tap of a
//! lane is one aligned 32-byte load, blended with the lane's weights broadcast and transposed
//! into SoA lanes at the end (see `simd::gather`).
//!
//! Scattering: cuts of the 4D tables at a fixed radius (and for the camera, a fixed sun
//! angle), which the renderer reads instead of the full quadrilinear lookup.
//!
//! Every scattering lookup of a frame is at one of three kinds of points: the camera (one
//! radius r_c and one sun zenith cosine mu_s,c for the whole frame), the ground (r = bottom,
//! the first texel on the r axis, weight exactly 0 of the second), or, for a camera above the
//! atmosphere, the point where a ray enters it (r = top, the last texel). Interpolation is a
//! tensor product, so a quadrilinear lookup at a fixed r equals a trilinear lookup in the slab
//! of the table at that r ([`ScatteringSlab`], 8 taps instead of 16), and at fixed r and mu_s a
//! bilinear lookup in a per-frame slice ([`CameraSlice`], 4 taps), whose texels are the (r,
//! mu_s) interpolation done once per frame.
//!
//! Both store the combined scattering and the single Mie scattering of a texel side by side in
//! one `f32x8` (`[S_r, S_g, S_b, M_r, M_g, M_b, 0, 0]`, values unscaled): one aligned 32-byte
//! load per tap serves both tables, with no f16 conversion. A slab of the default sizes
//! (128 × 32 × 8 texels) is 1 MiB and stays in the L2 cache; a slice (128 × 8) is 32 KiB.
//!
//! 2D tables (transmittance, irradiance): every lookup of a frame is at the radius where the
//! rays start or at the ground, so a row of the table at that radius ([`LaneRow`], texel
//! `[R, G, B, 0, 0, 0, 0, 0]`) turns the bilinear lookup into a linear one.

use super::{axis, mu_s_blend_from_pair, mu_s_blend_pair, MuSBlend, Table2, TableSet};
use crate::mapping;
use crate::simd::gather::{eighth_root_x8, mu_s_blend_x8};
use glam::DVec3;
use wide::{f32x8, CmpLe};

/// The 8 lanes of a texel: combined scattering and single Mie (unscaled), two zeros.
#[inline]
fn texel_lanes(s: DVec3, m: DVec3) -> f32x8 {
    f32x8::from([
        s.x as f32, s.y as f32, s.z as f32, m.x as f32, m.y as f32, m.z as f32, 0.0, 0.0,
    ])
}

/// The 3D (mu, mu_s, nu) slab of the scattering tables at one texel of the r axis; texel
/// (i_mu, i_mu_s, i_nu) at `(i_mu·n_nu + i_nu)·n_mu_s + i_mu_s` (the 4D layout without r),
/// and for [`MuSBlend::PowerMean`] the coefficients of the mu_s blend of each texel with its
/// mu_s neighbour ([`super::mu_s_blend_pair`]; blending the texels themselves per lookup
/// made views from space 1.8× slower).
#[derive(Clone, Debug, PartialEq)]
pub struct ScatteringSlab {
    pub n_mu: usize,
    pub n_mu_s: usize,
    pub n_nu: usize,
    pub texels: Vec<f32x8>,
    /// How lookups blend mu_s.
    pub mu_s_blend: MuSBlend,
    /// For [`MuSBlend::PowerMean`], `[α, Δ, k0, k1]` lane by lane of the pair (texel i, texel
    /// i + 1 on the mu_s axis; the last texel paired with itself) at index i; empty for
    /// [`MuSBlend::Linear`].
    pub pairs: Vec<[f32x8; 4]>,
    /// For [`MuSBlend::PowerMean`], whether pair i blends exactly linearly in every lane
    /// (`α = Δ = 0`, `k0 = a`, `k1 = b − a` in f32: the ramp weight is 0, the two texels
    /// within a ratio of 1.5), so that a lookup may lerp the texels instead of reading the
    /// coefficients, with the same result bit for bit; false for the last texel of each mu_s
    /// row (no neighbour). Empty for [`MuSBlend::Linear`].
    pub linear_pairs: Vec<bool>,
}

impl ScatteringSlab {
    /// The slab of `tables` at r texel `i_r` (0: the ground, `n_r − 1`: the top), for lookups
    /// with [`MuSBlend::PowerMean`] (those of [`TableSet::scattering`]).
    pub fn at_radius_texel(tables: &TableSet, i_r: usize) -> ScatteringSlab {
        Self::at_radius_texel_with(tables, i_r, MuSBlend::PowerMean)
    }

    /// The slab of `tables` at r texel `i_r` for lookups with the mu_s interpolation `blend`.
    pub fn at_radius_texel_with(tables: &TableSet, i_r: usize, blend: MuSBlend) -> ScatteringSlab {
        let s = &tables.sizes;
        let (n_mu, n_mu_s, n_nu) = (s.scattering_mu, s.scattering_mu_s, s.scattering_nu);
        assert!(i_r < s.scattering_r, "r texel {i_r} outside the table");
        let mut texels = Vec::with_capacity(n_mu * n_mu_s * n_nu);
        for i_mu in 0..n_mu {
            for i_nu in 0..n_nu {
                for i_mu_s in 0..n_mu_s {
                    texels.push(texel_lanes(
                        tables.scattering.texel(i_r, i_mu, i_mu_s, i_nu),
                        tables.single_mie_scattering.texel(i_r, i_mu, i_mu_s, i_nu),
                    ));
                }
            }
        }
        let pairs = match blend {
            MuSBlend::PowerMean => (0..texels.len())
                .map(|i| {
                    let next = if (i + 1) % n_mu_s == 0 { i } else { i + 1 };
                    let (a, b) = (texels[i].to_array(), texels[next].to_array());
                    let c: [[f64; 4]; 8] =
                        std::array::from_fn(|k| mu_s_blend_pair(a[k] as f64, b[k] as f64));
                    std::array::from_fn(|j| f32x8::from(c.map(|c| c[j] as f32)))
                })
                .collect(),
            MuSBlend::Linear => Vec::new(),
        };
        // Equal as numbers (±0 alike: the blend adds `(α + f·Δ)⁸ = +0` and clamps at 0).
        let equal = |a: f32x8, b: f32x8| a.to_array() == b.to_array();
        let linear_pairs = pairs
            .iter()
            .enumerate()
            .map(|(i, [alpha, delta, k0, k1])| {
                let has_next = (i + 1) % n_mu_s != 0;
                has_next
                    && equal(*alpha, f32x8::ZERO)
                    && equal(*delta, f32x8::ZERO)
                    && equal(*k0, texels[i])
                    && equal(*k1, texels[i + 1] - texels[i])
            })
            .collect();
        ScatteringSlab {
            n_mu,
            n_mu_s,
            n_nu,
            texels,
            mu_s_blend: blend,
            pairs,
            linear_pairs,
        }
    }

    /// Whether any texel of the ground half (i_mu < n_mu/2: rays that hit the ground) is
    /// non-zero. At the ground those rays have zero length, so precomputed tables hold 0.
    pub fn ground_half_is_nonzero(&self) -> bool {
        let half = self.index(self.n_mu / 2, 0, 0);
        self.texels[..half]
            .iter()
            .any(|t| t.to_array().iter().any(|x| *x != 0.0))
    }

    /// Index of texel (i_mu, i_mu_s, i_nu).
    #[inline(always)]
    pub fn index(&self, i_mu: usize, i_mu_s: usize, i_nu: usize) -> usize {
        (i_mu * self.n_nu + i_nu) * self.n_mu_s + i_mu_s
    }

    /// Trilinear lookup at (u_mu, u_mu_s, u_nu), blended in the order mu_s (by
    /// [`super::mu_s_blend`] from the stored pair coefficients, or linearly, as `mu_s_blend`
    /// says), mu, nu
    /// (linearly) (the scalar twin of
    /// [`crate::simd::gather::sample_slab_x8`]): (combined, single Mie).
    pub fn sample(&self, u_mu: f64, u_mu_s: f64, u_nu: f64) -> (DVec3, DVec3) {
        let mu = axis(u_mu, self.n_mu);
        let mu_s = axis(u_mu_s, self.n_mu_s);
        let nu = super::nu_axis(u_nu, self.n_nu);
        let t = |i_mu: usize, i_nu: usize| {
            let (i, j) = (
                self.index(i_mu, mu_s.i0, i_nu),
                self.index(i_mu, mu_s.i1, i_nu),
            );
            match self.mu_s_blend {
                MuSBlend::PowerMean => {
                    let c = self.pairs[i].map(lanes_to_pair);
                    Pair(std::array::from_fn(|k| {
                        mu_s_blend_from_pair([c[0].0[k], c[1].0[k], c[2].0[k], c[3].0[k]], mu_s.f)
                    }))
                }
                MuSBlend::Linear => {
                    let (a, b) = (lanes_to_pair(self.texels[i]), lanes_to_pair(self.texels[j]));
                    a * (1.0 - mu_s.f) + b * mu_s.f
                }
            }
        };
        let n0 = t(mu.i0, nu.i0) * (1.0 - mu.f) + t(mu.i1, nu.i0) * mu.f;
        let n1 = t(mu.i0, nu.i1) * (1.0 - mu.f) + t(mu.i1, nu.i1) * mu.f;
        split(n0 * (1.0 - nu.f) + n1 * nu.f)
    }
}

/// The 2D (mu, nu) slice of the scattering tables at one radius and one sun zenith cosine
/// (the camera's); texel (i_mu, i_nu) at `i_mu·n_nu + i_nu`.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSlice {
    pub n_mu: usize,
    pub n_nu: usize,
    pub texels: Vec<f32x8>,
}

impl CameraSlice {
    /// The slice at radius `r` (km, clamped to the shell) and sun zenith cosine `mu_s`, for
    /// lookups with [`MuSBlend::PowerMean`]: each texel is the table interpolated in mu_s (by
    /// [`super::mu_s_blend`]) and r (linearly) at
    /// the coordinates [`mapping::scattering_coord`] gives them, in f32 lanes
    /// ([`mu_s_blend_x8`]: the per-frame cost of the blend's square roots stays ~25 µs).
    pub fn new(tables: &TableSet, r: f64, mu_s: f64) -> CameraSlice {
        Self::new_with(tables, r, mu_s, MuSBlend::PowerMean)
    }

    /// [`CameraSlice::new`] with the mu_s interpolation `blend`.
    pub fn new_with(tables: &TableSet, r: f64, mu_s: f64, blend: MuSBlend) -> CameraSlice {
        let s = &tables.sizes;
        let r = mapping::clamp_radius(&tables.shell, r);
        let c = mapping::scattering_coord(&tables.shell, s, r, 1.0, mu_s, 1.0, false);
        let r_taps = axis(c.u_r, s.scattering_r);
        let mu_s_taps = axis(c.u_mu_s, s.scattering_mu_s);
        let (f_mu_s, f_r) = (
            f32x8::splat(mu_s_taps.f as f32),
            f32x8::splat(r_taps.f as f32),
        );
        let value = |i_mu: usize, i_nu: usize| {
            let at = |i_r: usize| {
                let texel = |i_mu_s: usize| {
                    texel_lanes(
                        tables.scattering.texel(i_r, i_mu, i_mu_s, i_nu),
                        tables.single_mie_scattering.texel(i_r, i_mu, i_mu_s, i_nu),
                    )
                };
                let (a, b) = (texel(mu_s_taps.i0), texel(mu_s_taps.i1));
                // Where no lane's pair differs by more than ×1.5 the blend is linear (its
                // ramp weight is 0): skip the square roots (most texels in daylight).
                let within_ramp = a.max(b).cmp_le(a.min(b) * f32x8::splat(1.5)).all();
                match blend {
                    MuSBlend::PowerMean if !within_ramp => {
                        mu_s_blend_x8(a, b, eighth_root_x8(a), eighth_root_x8(b), f_mu_s)
                    }
                    _ => (b - a).mul_add(f_mu_s, a),
                }
            };
            let (a, b) = (at(r_taps.i0), at(r_taps.i1));
            (b - a).mul_add(f_r, a)
        };
        let (n_mu, n_nu) = (s.scattering_mu, s.scattering_nu);
        let mut texels = Vec::with_capacity(n_mu * n_nu);
        for i_mu in 0..n_mu {
            for i_nu in 0..n_nu {
                texels.push(value(i_mu, i_nu));
            }
        }
        CameraSlice { n_mu, n_nu, texels }
    }

    /// Bilinear lookup at (u_mu, u_nu), blended in mu then nu (the scalar twin of
    /// [`crate::simd::gather::sample_slice_x8`]): (combined, single Mie).
    pub fn sample(&self, u_mu: f64, u_nu: f64) -> (DVec3, DVec3) {
        let mu = axis(u_mu, self.n_mu);
        let nu = super::nu_axis(u_nu, self.n_nu);
        let t = |i_mu: usize, i_nu: usize| lanes_to_pair(self.texels[i_mu * self.n_nu + i_nu]);
        let n0 = t(mu.i0, nu.i0) * (1.0 - mu.f) + t(mu.i1, nu.i0) * mu.f;
        let n1 = t(mu.i0, nu.i1) * (1.0 - mu.f) + t(mu.i1, nu.i1) * mu.f;
        split(n0 * (1.0 - nu.f) + n1 * nu.f)
    }
}

/// The six value lanes of a texel in f64.
#[inline]
fn lanes_to_pair(x: f32x8) -> Pair {
    let a = x.to_array();
    Pair(std::array::from_fn(|i| a[i] as f64))
}

#[inline]
fn split(p: Pair) -> (DVec3, DVec3) {
    let a = p.0;
    (DVec3::new(a[0], a[1], a[2]), DVec3::new(a[3], a[4], a[5]))
}

/// Six f64 values (combined scattering RGB, single Mie RGB) with the arithmetic a lerp needs.
#[derive(Clone, Copy)]
struct Pair([f64; 6]);

impl std::ops::Mul<f64> for Pair {
    type Output = Pair;
    fn mul(self, k: f64) -> Pair {
        Pair(self.0.map(|x| x * k))
    }
}

impl std::ops::Add for Pair {
    type Output = Pair;
    fn add(self, o: Pair) -> Pair {
        Pair(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

/// One row of a 2D RGB table with one `f32x8` per texel (`[R, G, B, 0, …]`): the
/// transmittance or irradiance table at a fixed radius, where a bilinear lookup is a linear one
/// along u (the layout of [`crate::simd::gather::linear_lanes_x8`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LaneRow {
    pub texels: Vec<f32x8>,
}

impl LaneRow {
    /// The row of `table` at texture coordinate `v`: texel x is the table interpolated
    /// linearly in v between the two rows around `v·height − 0.5` (a row itself when v falls
    /// on one, as at the ground, `v = 0.5/height`, and at the top, `v = 1 − 0.5/height`).
    pub fn at(table: &Table2, v: f64) -> LaneRow {
        let y = axis(v, table.height);
        let texels = (0..table.width)
            .map(|x| {
                let t = table.texel(x, y.i0).lerp(table.texel(x, y.i1), y.f);
                f32x8::from([t.x as f32, t.y as f32, t.z as f32, 0.0, 0.0, 0.0, 0.0, 0.0])
            })
            .collect();
        LaneRow { texels }
    }

    /// Linear lookup at texture coordinate u (the scalar twin of
    /// [`crate::simd::gather::linear_lanes_x8`]).
    pub fn sample(&self, u: f64) -> DVec3 {
        let x = axis(u, self.texels.len());
        let t = |i: usize| {
            let a = self.texels[i].to_array();
            DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64)
        };
        t(x.i0).lerp(t(x.i1), x.f)
    }
}

//! [`ScatteringSlab`]: the scattering tables at one texel of the r axis.

use super::{axis_x8, check_shape, nu_axis_x8, texel_lanes, texels_to_soa, Pair, ShapeError};
use crate::simd::blend::{lerp, lerp_splat, mu_s_blend_from_pair_x8};
use crate::simd::gather::read_unchecked;
use crate::simd::mapping::CutCoordX8;
use crate::simd::vec3::Vec3x8;
use crate::tables::{axis, mu_s_blend_from_pair, mu_s_blend_pair, nu_axis, MuSBlend, TableSet};
use glam::DVec3;
use wide::f32x8;

/// The 3D (mu, mu_s, nu) slab of the scattering tables at one texel of the r axis; texel
/// (i_mu, i_mu_s, i_nu) at `(i_mu·n_nu + i_nu)·n_mu_s + i_mu_s` (the 4D layout without r),
/// and for [`MuSBlend::PowerMean`] the coefficients of the mu_s blend of each texel with its
/// mu_s neighbour ([`crate::tables::mu_s_blend_pair`]), so that a lookup does not evaluate
/// the blend's roots.
#[derive(Clone, Debug, PartialEq)]
pub struct ScatteringSlab {
    n_mu: usize,
    n_mu_s: usize,
    n_nu: usize,
    texels: Vec<f32x8>,
    mu_s_blend: MuSBlend,
    /// For [`MuSBlend::PowerMean`], `[α, Δ, k0, k1]` lane by lane of the pair (texel i, texel
    /// i + 1 on the mu_s axis; the last texel paired with itself) at index i; empty for
    /// [`MuSBlend::Linear`].
    pairs: Vec<[f32x8; 4]>,
    /// For [`MuSBlend::PowerMean`], whether pair i blends exactly linearly in every lane
    /// (`α = Δ = 0`, `k0 = a`, `k1 = b − a` in f32: the ramp weight is 0), so that a lookup
    /// may lerp the texels instead of reading the coefficients, with the same result bit for
    /// bit; false for the last texel of each mu_s row. Empty for [`MuSBlend::Linear`].
    linear_pairs: Vec<bool>,
}

impl ScatteringSlab {
    /// The slab of `tables` at r texel `i_r` (0: the ground, `n_r − 1`: the top), for lookups
    /// with [`MuSBlend::PowerMean`] (those of [`TableSet::scattering`]).
    ///
    /// Panics if `i_r` is outside the table or the table's sizes cannot make a slab.
    pub fn at_radius_texel(tables: &TableSet, i_r: usize) -> ScatteringSlab {
        Self::at_radius_texel_with(tables, i_r, MuSBlend::PowerMean)
    }

    /// The slab of `tables` at r texel `i_r` for lookups with the mu_s interpolation `blend`.
    ///
    /// Panics if `i_r` is outside the table or the table's sizes cannot make a slab.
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
        Self::from_texels([n_mu, n_mu_s, n_nu], texels, blend).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The slab of sizes `[n_mu, n_mu_s, n_nu]` holding `texels` (the layout of
    /// [`ScatteringSlab`]), with the pair coefficients `blend` needs computed from them; an
    /// error if the sizes do not describe the texels.
    pub fn from_texels(
        [n_mu, n_mu_s, n_nu]: [usize; 3],
        texels: Vec<f32x8>,
        blend: MuSBlend,
    ) -> Result<ScatteringSlab, ShapeError> {
        check_shape("scattering slab", &[n_mu, n_mu_s, n_nu], texels.len())?;
        let pairs: Vec<[f32x8; 4]> = match blend {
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
        Ok(ScatteringSlab {
            n_mu,
            n_mu_s,
            n_nu,
            texels,
            mu_s_blend: blend,
            pairs,
            linear_pairs,
        })
    }

    /// Sizes `[n_mu, n_mu_s, n_nu]`.
    pub fn sizes(&self) -> [usize; 3] {
        [self.n_mu, self.n_mu_s, self.n_nu]
    }

    /// The texels, in the layout of [`ScatteringSlab`].
    pub fn texels(&self) -> &[f32x8] {
        &self.texels
    }

    /// How lookups blend mu_s.
    pub fn mu_s_blend(&self) -> MuSBlend {
        self.mu_s_blend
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
    /// [`crate::tables::mu_s_blend`] from the stored pair coefficients, or linearly, as
    /// [`Self::mu_s_blend`] says), mu, nu (linearly): (combined, single Mie). The scalar twin
    /// of [`Self::sample_x8`].
    pub fn sample(&self, u_mu: f64, u_mu_s: f64, u_nu: f64) -> (DVec3, DVec3) {
        let mu = axis(u_mu, self.n_mu);
        let mu_s = axis(u_mu_s, self.n_mu_s);
        let nu = nu_axis(u_nu, self.n_nu);
        let t = |i_mu: usize, i_nu: usize| {
            let (i, j) = (
                self.index(i_mu, mu_s.i0, i_nu),
                self.index(i_mu, mu_s.i1, i_nu),
            );
            match self.mu_s_blend {
                MuSBlend::PowerMean => {
                    let c = self.pairs[i].map(Pair::of);
                    Pair(std::array::from_fn(|k| {
                        mu_s_blend_from_pair([c[0].0[k], c[1].0[k], c[2].0[k], c[3].0[k]], mu_s.f)
                    }))
                }
                MuSBlend::Linear => Pair::of(self.texels[i]).lerp(Pair::of(self.texels[j]), mu_s.f),
            }
        };
        let n0 = t(mu.i0, nu.i0).lerp(t(mu.i1, nu.i0), mu.f);
        let n1 = t(mu.i0, nu.i1).lerp(t(mu.i1, nu.i1), mu.f);
        n0.lerp(n1, nu.f).split()
    }

    /// Trilinear lookup of 8 samples at (u_mu, u_mu_s, u_nu): per lane 4 texel pairs (each
    /// `f32x8` holding both tables), blended in the order mu_s (from the pairs' stored
    /// coefficients, `max(k0 + f·k1 + (α + f·Δ)⁸, 0)`, or linearly), mu, nu (linearly) with the
    /// lane's weights broadcast, then transposed into SoA lanes: (combined scattering, single
    /// Mie). The lane twin of [`Self::sample`].
    #[inline(always)]
    pub fn sample_x8(&self, c: &CutCoordX8) -> (Vec3x8, Vec3x8) {
        let (n_mu, n_mu_s, n_nu) = (self.n_mu, self.n_mu_s, self.n_nu);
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
        let (t, pairs, linear_pairs) = (&self.texels, &self.pairs, &self.linear_pairs);
        let power_mean = self.mu_s_blend == MuSBlend::PowerMean;
        let mut per_lane = [f32x8::ZERO; 8];
        for (l, out) in per_lane.iter_mut().enumerate() {
            // Every index read below is `base[l] + o + {0, 1}` with o ≤ s_mu + s_nu: with the
            // taps' first texels at most n − 2 on each axis, at most the last texel.
            let b = base[l] as usize;
            let f = f32x8::splat(f_mu_s[l]);
            // Where the lane's four pairs blend linearly, their texels give the same values as
            // the coefficients from half the bytes.
            let power_mean = power_mean && {
                // SAFETY: in bounds (see above); `linear_pairs` has the texels' length for
                // PowerMean (built so by `from_texels`).
                let linear = |o: usize| unsafe { read_unchecked(linear_pairs, b + o) };
                !(linear(0) && linear(s_mu) && linear(s_nu) && linear(s_mu + s_nu))
            };
            let pair = |o: usize| {
                let i = b + o;
                if power_mean {
                    // SAFETY: in bounds (see above); `pairs` has the texels' length for
                    // PowerMean (built so by `from_texels`).
                    let coefficients = unsafe { read_unchecked(pairs, i) };
                    mu_s_blend_from_pair_x8(coefficients, f)
                } else {
                    // SAFETY: `i + 1` is in bounds (see above).
                    let (a, b) = unsafe { (read_unchecked(t, i), read_unchecked(t, i + 1)) };
                    lerp(a, b, f)
                }
            };
            let nu0 = lerp_splat(pair(0), pair(s_mu), f_mu[l]);
            let nu1 = lerp_splat(pair(s_nu), pair(s_mu + s_nu), f_mu[l]);
            *out = lerp_splat(nu0, nu1, f_nu[l]);
        }
        texels_to_soa(per_lane)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tables::Precision;
    use crate::testing::{SplitMix64, TablesFixture};

    /// The slab lookup's shortcut for texel pairs that blend linearly (`linear_pairs`: lerp the
    /// texels instead of evaluating the stored power-mean coefficients) changes no bit: lookups at
    /// random coordinates, and at texel nodes and cell edges (weights exactly 0 and 1), equal
    /// those of the same slab with every pair marked non-linear, on both slabs, where both kinds of
    /// pair occur.
    #[test]
    fn linear_pair_shortcut_changes_no_bit() {
        let (_, tables) = TablesFixture::earth(0.5, 2, Precision::F16).shared();
        let sizes = tables.sizes;
        let mut rng = SplitMix64::new(0x11ea);
        for i_r in [0, sizes.scattering_r - 1] {
            let slab = ScatteringSlab::at_radius_texel(tables, i_r);
            let linear = slab.linear_pairs.iter().filter(|l| **l).count();
            let rows = slab.n_mu * slab.n_nu;
            // Every pair but the last of each mu_s row has a neighbour; both kinds occur.
            assert!(
                linear > 0 && linear < slab.texels.len() - rows,
                "{linear} linear pairs"
            );
            let mut never = slab.clone();
            never.linear_pairs.fill(false);
            let node = |rng: &mut SplitMix64, n: usize| {
                let i = (rng.unit() * n as f64) as usize;
                ((i as f64 + 0.5) / n as f64) as f32
            };
            for k in 0..4096 {
                let u: [[f32; 8]; 3] = std::array::from_fn(|axis| {
                    let n = [slab.n_mu, slab.n_mu_s, slab.n_nu][axis];
                    std::array::from_fn(|_| match k % 3 {
                        0 => rng.unit() as f32,
                        1 => node(&mut rng, n),
                        _ => [0.0, 1.0][(rng.unit() * 2.0) as usize],
                    })
                });
                let coord = CutCoordX8 {
                    u_mu: f32x8::from(u[0]),
                    u_mu_s: f32x8::from(u[1]),
                    u_nu: f32x8::from(u[2]),
                };
                let bits = |(s, m): (Vec3x8, Vec3x8)| {
                    [s, m].map(|v| v.to_array().map(|c| c.to_array().map(f32::to_bits)))
                };
                assert_eq!(
                    bits(slab.sample_x8(&coord)),
                    bits(never.sample_x8(&coord)),
                    "r texel {i_r}, coordinates {u:?}"
                );
            }
        }
    }
}

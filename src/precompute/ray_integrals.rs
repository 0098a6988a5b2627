//! The two stages that integrate along every view ray of the 4D table: single scattering and
//! multiple scattering of one order (from its scattering density).
//!
//! Both run per (r, mu) row of the table and sample-major: what depends on the sample point
//! only (its radius, the view-ray quadrature weight, the densities, the look-up taps in r and
//! mu, or in the transmittance table's r) is computed once per sample and shared by the
//! n_nu × n_mu_s texels of the row. What differs per texel is the sun zenith cosine at the
//! sample, `mu_s_d = (r·mu_s + d·nu)/r_d`: it is mapped to table taps four texels at a time in
//! f64 lanes, bit for bit as the scalar mappings do ([`super::ray_simd`]), and each texel then
//! needs only a two-tap interpolation (per nu slice) of a 1D row blended once per sample, in
//! f32 lanes over the three bands. The taps of all texels are computed first, then the
//! look-ups, so that the long dependency chain of the mapping (a square root and divisions)
//! does not stall the loads.

use super::ray_simd::{index, index_lanes, lanes, sun_cosine_along_ray, MuSAxis, SunAtRadius};
use super::row_len;
use crate::atmosphere::BandAtmosphere;
use crate::integrate::{self, bruneton_samples, radius_along_ray, TransmittanceLookup};
use crate::mapping::{self, clamp_cosine, nu_range, Shell, TableSizes};
use crate::tables::{axis, nu_axis, AxisTaps, Table4, CHANNELS};
use glam::DVec3;
use rayon::prelude::*;
use wide::{f32x8, f64x4, CmpEq};

/// One (r, mu) row: its view ray and its texels as lanes. Lane `j` holds texel
/// `texel[j] = i_nu·n_mu_s + i_mu_s`; lanes `..single` read one nu slice of the table (their
/// nu is on a node, or its second tap has weight 0), lanes `single..` two. Both groups are
/// padded to a multiple of 4 lanes with copies of their last texel (which compute the same
/// value again).
#[derive(Default)]
struct RowTexels {
    r: f64,
    mu: f64,
    ground: bool,
    /// mu_s of every i_mu_s.
    mu_s: Vec<f64>,
    /// `r·mu_s` per lane.
    r_mu_s: Vec<f64>,
    nu: Vec<f64>,
    /// First entry of the lane's nu slices in a row over (nu, mu_s): `i_nu·n_mu_s`.
    slice0: Vec<f64>,
    slice1: Vec<f64>,
    /// Weights of the two nu slices, `(1 − f_nu, f_nu)`.
    w_nu: Vec<[f32; 2]>,
    texel: Vec<usize>,
    single: usize,
    /// `(texel, source)`: texels whose mu_s, nu and nu taps equal those of the texel `source`
    /// of the previous nu (where the nu range has collapsed and both nu are clamped to the
    /// same bound): they get no lane and take the source's value.
    copies: Vec<(usize, usize)>,
}

impl RowTexels {
    /// The texels of row (i_r, i_mu), at the parameters of
    /// [`mapping::scattering_texel_params`]: mu_s per i_mu_s, and
    /// `nu = clamp(−1 + 2 i_nu/(n_nu − 1), nu_range(mu, mu_s))`. With `nu_taps`, their nu
    /// taps: exactly the node's slice when nu is on it, else [`nu_axis`] of `(nu + 1)/2`;
    /// without, every lane is in the one-slice group.
    fn fill(&mut self, shell: &Shell, sizes: &TableSizes, i_r: usize, i_mu: usize, nu_taps: bool) {
        let (n_nu, n_mu_s) = (sizes.scattering_nu, sizes.scattering_mu_s);
        let p = mapping::scattering_texel_params(shell, sizes, i_r, i_mu, 0, 0);
        (self.r, self.mu, self.ground) = (p.r, p.mu, p.ray_r_mu_intersects_ground);
        self.mu_s.clear();
        self.mu_s.extend(
            (0..n_mu_s)
                .map(|i| mapping::scattering_texel_params(shell, sizes, i_r, i_mu, i, 0).mu_s),
        );
        for v in [
            &mut self.r_mu_s,
            &mut self.nu,
            &mut self.slice0,
            &mut self.slice1,
        ] {
            v.clear();
        }
        self.w_nu.clear();
        self.texel.clear();
        self.copies.clear();
        for two_slices in [false, true] {
            let start = self.nu.len();
            // Per i_mu_s, the nu and taps of the previous nu.
            let mut previous: Vec<Option<(f64, AxisTaps)>> = vec![None; n_mu_s];
            for i_nu in 0..n_nu {
                let node_nu = -1.0 + 2.0 * i_nu as f64 / (n_nu - 1) as f64;
                // As `scattering_texel_params`: u_nu = i_nu/(n_nu − 1), nu = 2 u_nu − 1.
                let node = clamp_cosine(i_nu as f64 / (n_nu - 1) as f64 * 2.0 - 1.0);
                for (i_mu_s, &mu_s) in self.mu_s.iter().enumerate() {
                    let (lo, hi) = nu_range(self.mu, mu_s);
                    let nu = node.clamp(lo, hi);
                    debug_assert_eq!(
                        nu,
                        mapping::scattering_texel_params(shell, sizes, i_r, i_mu, i_mu_s, i_nu).nu
                    );
                    let taps = if !nu_taps || nu == node_nu {
                        AxisTaps {
                            i0: i_nu,
                            i1: i_nu,
                            f: 0.0,
                        }
                    } else {
                        nu_axis((nu + 1.0) * 0.5, n_nu)
                    };
                    let same = previous[i_mu_s].replace((nu, taps)).is_some_and(|(n, t)| {
                        n == nu && (!nu_taps || (t.i0, t.i1, t.f) == (taps.i0, taps.i1, taps.f))
                    });
                    if (taps.f != 0.0) != two_slices {
                        continue;
                    }
                    let texel = i_nu * n_mu_s + i_mu_s;
                    if same {
                        self.copies.push((texel, texel - n_mu_s));
                        continue;
                    }
                    self.r_mu_s.push(self.r * mu_s);
                    self.nu.push(nu);
                    self.slice0.push((taps.i0 * n_mu_s) as f64);
                    self.slice1.push((taps.i1 * n_mu_s) as f64);
                    self.w_nu.push([(1.0 - taps.f) as f32, taps.f as f32]);
                    self.texel.push(texel);
                }
            }
            while (self.nu.len() - start) % 4 != 0 {
                let j = self.nu.len() - 1;
                self.r_mu_s.push(self.r_mu_s[j]);
                self.nu.push(self.nu[j]);
                self.slice0.push(self.slice0[j]);
                self.slice1.push(self.slice1[j]);
                self.w_nu.push(self.w_nu[j]);
                self.texel.push(self.texel[j]);
            }
            if !two_slices {
                self.single = self.nu.len();
            }
        }
    }

    fn lanes(&self) -> usize {
        self.nu.len()
    }

    /// Gives every texel of `copies` its source's value in the row `out`, in nu order (a
    /// source may itself be a copy).
    fn copy_duplicates(&self, out: &mut [f32]) {
        for &(texel, source) in &self.copies {
            out.copy_within(source * CHANNELS..source * CHANNELS + 3, texel * CHANNELS);
        }
    }

    /// `mu_s_d = clamp((r·mu_s + d·nu)/r_d, −1, 1)` of lanes j..j+4.
    #[inline(always)]
    fn mu_s_at(&self, j: usize, d: f64x4, r_d: f64x4) -> f64x4 {
        sun_cosine_along_ray(lanes(&self.r_mu_s, j), lanes(&self.nu, j), d, r_d)
    }

    /// The view-ray samples of the row ([`integrate::RaySamples`]), as the plain integrators
    /// compute them.
    fn ray_samples(
        &self,
        atm: &BandAtmosphere,
        lut: &TransmittanceLookup,
        samples: usize,
    ) -> integrate::RaySamples {
        integrate::RaySamples::new(lut, atm, &lut.shell, self.r, self.mu, self.ground, samples)
    }
}

/// Resizes every vector to `n` zeros.
fn zeroed<T: Clone + Default>(vs: &mut [&mut Vec<T>], n: usize) {
    for v in vs {
        v.clear();
        v.resize(n, T::default());
    }
}

/// Per-thread scratch of the single-scattering stage.
#[derive(Default)]
struct SingleScratch {
    texels: RowTexels,
    /// The transmittance table at the sample's r (its two rows blended) times the sample's
    /// weights, over u: `[W ρ_R T, 0, W ρ_M T, 0]` (three bands each).
    row: Vec<f32x8>,
    /// Per lane: `[Σ W ρ_R T_sun, 0, Σ W ρ_M T_sun, 0]`.
    sums: Vec<f32x8>,
    /// For one sample, per lane of the groups of four lanes listed in `groups` (those where
    /// some lane sees the sun): the u taps (as [`index_lanes`]) and their weights, the sun
    /// fraction folded in.
    x0: Vec<f64>,
    x1: Vec<f64>,
    w0: Vec<f64>,
    w1: Vec<f64>,
    groups: Vec<usize>,
}

/// Single scattering tables (Rayleigh, Mie), phase not applied: Bruneton's
/// `ComputeSingleScatteringTexture` with [`integrate::RaySamples`] weights (the
/// quadrature of [`integrate::single_scattering`]):
/// `(R, M) = E_sun·(β_R, β_M)·Σ_i W_i·(ρ_R, ρ_M)(r_i)·T_sun(r_i, mu_s_i)` over the samples
/// `d_i = iΔ`, `r_i = sqrt(d_i² + 2 r mu d_i + r²)`, `mu_s_i = (r mu_s + d_i nu)/r_i`, with
/// `T_sun = T(r_i, mu_s_i)·smoothstep(−e, e, mu_s_i − cos θ_h)`
/// ([`integrate::transmittance_to_sun`]).
///
/// Per (r, mu) row, the sample points, their densities and the view-ray weights `W_i` are
/// computed once. Per sample, r_i fixes the v taps of the transmittance table, so its two rows
/// are blended once (and multiplied by `W_i (ρ_R, ρ_M)(r_i)`) into a 1D table over u; each
/// texel then needs the sun-disc fraction and the u taps of its `mu_s_i` (four texels at a
/// time, [`SunAtRadius`]) and a two-tap interpolation. Groups of four texels that all see the
/// sun below the horizon (`T_sun = 0`) are skipped.
pub fn compute_single_scattering(
    atm: &BandAtmosphere,
    lut: &TransmittanceLookup,
) -> (Table4<f32>, Table4<f32>) {
    let sizes = lut.sizes;
    let shell = lut.shell;
    let mut rayleigh: Table4<f32> = Table4::zeros(&sizes);
    let mut mie: Table4<f32> = Table4::zeros(&sizes);
    let samples = bruneton_samples::SINGLE_SCATTERING;
    let with_mie = atm.has_mie_scattering();
    let with_rayleigh = atm.has_rayleigh();
    // T_sun is a single transmittance: bilinear in the texels' exp(−τ).
    let table = lut.table.transmittance();
    let (width, height) = (table.width, table.height);
    // Every transmittance texel twice, for the Rayleigh and the Mie half of the lanes.
    let t8: Vec<f32x8> = table
        .data
        .chunks_exact(CHANNELS)
        .map(|c| f32x8::from([c[0], c[1], c[2], 0.0, c[0], c[1], c[2], 0.0]))
        .collect();
    let factor_r = atm.solar_irradiance * atm.rayleigh_scattering_per_km;
    let factor_m = atm.solar_irradiance * atm.mie_scattering_per_km;
    rayleigh
        .data
        .par_chunks_mut(row_len(&sizes))
        .zip(mie.data.par_chunks_mut(row_len(&sizes)))
        .enumerate()
        .for_each_init(SingleScratch::default, |scratch, (row, (out_r, out_m))| {
            let (i_r, i_mu) = (row / sizes.scattering_mu, row % sizes.scattering_mu);
            let SingleScratch {
                texels,
                row: t_row,
                sums,
                x0: lane_x0,
                x1: lane_x1,
                w0: lane_w0,
                w1: lane_w1,
                groups,
            } = scratch;
            texels.fill(&shell, &sizes, i_r, i_mu, false);
            let (r, mu) = (texels.r, texels.mu);
            let ray = texels.ray_samples(atm, lut, samples);
            let (dx, weights) = (ray.dx, ray.single_scattering_weights());
            zeroed(&mut [sums, t_row], texels.lanes().max(width));
            zeroed(&mut [lane_x0, lane_x1, lane_w0, lane_w1], texels.lanes());
            let (sums, t_row) = (&mut sums[..texels.lanes()], &mut t_row[..width]);
            for (i, w) in weights.iter().enumerate() {
                let d = i as f64 * dx;
                let r_d = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d));
                let (w_r, w_m) = *w;
                let w8 = f32x8::from(
                    [w_r.x, w_r.y, w_r.z, 0.0, w_m.x, w_m.y, w_m.z, 0.0].map(|x| x as f32),
                );
                // The v taps of r_d, and the weighted transmittance row there.
                let (_, v) = mapping::transmittance_uv(&shell, &sizes, r_d, 1.0);
                let ty = axis(v, height);
                let row0 = &t8[ty.i0 * width..(ty.i0 + 1) * width];
                let row1 = &t8[ty.i1 * width..(ty.i1 + 1) * width];
                let fy = f32x8::splat(ty.f as f32);
                for ((t, a), b) in t_row.iter_mut().zip(row0).zip(row1) {
                    *t = (*b - *a).mul_add(fy, *a) * w8;
                }
                let sun = SunAtRadius::new(atm, &shell, sizes.transmittance_mu, width, r_d);
                let (d4, r_d4) = (f64x4::splat(d), f64x4::splat(r_d));
                // Pass 1: the taps and weights of the lanes.
                groups.clear();
                for (j, (((x0, x1), w0), w1)) in lane_x0
                    .chunks_exact_mut(4)
                    .zip(lane_x1.chunks_exact_mut(4))
                    .zip(lane_w0.chunks_exact_mut(4))
                    .zip(lane_w1.chunks_exact_mut(4))
                    .enumerate()
                {
                    let mu_s_d = texels.mu_s_at(4 * j, d4, r_d4);
                    let fraction = sun.fraction(mu_s_d);
                    if fraction.cmp_eq(f64x4::ZERO).all() {
                        continue; // the sun is below the horizon: T_sun = 0
                    }
                    groups.push(4 * j);
                    let t = sun.taps(mu_s_d);
                    x0.copy_from_slice(&index_lanes(t.i0));
                    x1.copy_from_slice(&index_lanes(t.i1));
                    w0.copy_from_slice(&((f64x4::ONE - t.f) * fraction).to_array());
                    w1.copy_from_slice(&(t.f * fraction).to_array());
                }
                // Pass 2: Σ += T[x0]·(1 − f)·fraction + T[x1]·f·fraction.
                for &j in groups.iter() {
                    let l = j..j + 4;
                    for ((((sum, &x0), &x1), &w0), &w1) in sums[l.clone()]
                        .iter_mut()
                        .zip(&lane_x0[l.clone()])
                        .zip(&lane_x1[l.clone()])
                        .zip(&lane_w0[l.clone()])
                        .zip(&lane_w1[l])
                    {
                        let s = t_row[index(x0)].mul_add(f32x8::splat(w0 as f32), *sum);
                        *sum = t_row[index(x1)].mul_add(f32x8::splat(w1 as f32), s);
                    }
                }
            }
            for (&k, s) in texels.texel.iter().zip(sums.iter()) {
                let s = s.to_array().map(f64::from);
                let o = k * CHANNELS..k * CHANNELS + 3;
                if with_rayleigh {
                    let v = DVec3::new(s[0], s[1], s[2]) * factor_r;
                    out_r[o.clone()].copy_from_slice(&v.as_vec3().to_array());
                }
                if with_mie {
                    let v = DVec3::new(s[4], s[5], s[6]) * factor_m;
                    out_m[o].copy_from_slice(&v.as_vec3().to_array());
                }
            }
            texels.copy_duplicates(out_r);
            texels.copy_duplicates(out_m);
        });
    (rayleigh, mie)
}

/// Per-thread scratch of the multiple-scattering stage.
#[derive(Default)]
struct MultipleScratch {
    texels: RowTexels,
    /// The density at the sample's (r, mu) times its view-ray weight, over (nu, mu_s): entry
    /// `e = i_nu·n_mu_s + i_mu_s` at floats `4e..4e + 4` (bands 0, 1, 2, then 0), and one zero
    /// entry at the end.
    row: Vec<f32>,
    /// Per lane: the sum of the (band 0, 1, 2, 0) halves is the texel's radiance.
    sums: Vec<f32x8>,
    /// For one sample, per lane: the row entries of its first mu_s tap in its nu slices 0 and
    /// 1 (as [`index_lanes`]), and the mu_s weight f.
    e0: Vec<f64>,
    e1: Vec<f64>,
    f: Vec<f64>,
}

/// The entries e and e + 1 of a row of four-float entries: `row[4e..4e + 8]`.
#[inline(always)]
fn entry_pair(row: &[f32], e: usize) -> f32x8 {
    let a: [f32; 8] = row[4 * e..4 * e + 8].try_into().expect("8 floats");
    f32x8::from(a)
}

/// `(1 − f, f)` on the two halves of the lanes, each rounded to f32 from f64 (so that each
/// keeps its relative precision however small it is).
#[inline(always)]
fn pair_weights(f: f64) -> f32x8 {
    let (a, b) = ((1.0 - f) as f32, f as f32);
    f32x8::from([a, a, a, a, b, b, b, b])
}

/// Multiple scattering of one order from its scattering density (Bruneton's
/// `ComputeMultipleScatteringTexture` with [`integrate::RaySamples`] weights, the
/// quadrature of [`integrate::multiple_scattering`]): `L = Σ_i W_i·J(r_i, mu_i, mu_s_i, nu)`
/// over the samples `d_i = iΔ`, with `r_i = sqrt(d_i² + 2 r mu d_i + r²)`,
/// `mu_i = (r mu + d_i)/r_i`, `mu_s_i = (r mu_s + d_i nu)/r_i` and J looked up
/// quadrilinearly in the density table.
///
/// Per (r, mu) row the sample points, their r and mu taps and the view-ray weights are shared
/// by all texels. Per sample, the four (r, mu) corners of the density table are blended once,
/// with `W_i` folded in, into a row over (nu, mu_s) (contiguous loads); each texel then maps
/// its `mu_s_i` (four texels at a time, [`MuSAxis`]) and interpolates that row between the
/// mu_s texels m and m + 1 — adjacent, so both come in one 8-lane load, weighted `(1 − f, f)` —
/// in one nu slice when its nu is on a node, else in two.
pub fn compute_multiple_scattering(
    atm: &BandAtmosphere,
    lut: &TransmittanceLookup,
    density: &Table4<f32>,
) -> Table4<f32> {
    compute_multiple_scattering_with(atm, lut, density, &DensityWeights::new(atm, lut))
}

/// The view-ray weights `(Δ, W_i)` of the multiple-scattering integral of every (r, mu) row
/// ([`integrate::RaySamples::density_weights`], [`bruneton_samples::MULTIPLE_SCATTERING`]
/// intervals): the same for every order, so computed once.
pub struct DensityWeights {
    rows: Vec<(f64, Vec<DVec3>)>,
}

impl DensityWeights {
    pub fn new(atm: &BandAtmosphere, lut: &TransmittanceLookup) -> DensityWeights {
        let (shell, sizes) = (lut.shell, lut.sizes);
        let rows = (0..sizes.scattering_r * sizes.scattering_mu)
            .into_par_iter()
            .map(|row| {
                let (i_r, i_mu) = (row / sizes.scattering_mu, row % sizes.scattering_mu);
                let p = mapping::scattering_texel_params(&shell, &sizes, i_r, i_mu, 0, 0);
                let ground = p.ray_r_mu_intersects_ground;
                let samples = bruneton_samples::MULTIPLE_SCATTERING;
                let ray = integrate::RaySamples::new(lut, atm, &shell, p.r, p.mu, ground, samples);
                (ray.dx, ray.density_weights(atm))
            })
            .collect();
        DensityWeights { rows }
    }
}

/// [`compute_multiple_scattering`] with the view-ray weights computed beforehand.
pub fn compute_multiple_scattering_with(
    atm: &BandAtmosphere,
    lut: &TransmittanceLookup,
    density: &Table4<f32>,
    weights: &DensityWeights,
) -> Table4<f32> {
    let sizes = lut.sizes;
    let shell = lut.shell;
    let mut out: Table4<f32> = Table4::zeros(&sizes);
    if !atm.has_rayleigh() && !atm.has_mie_scattering() {
        return out; // nothing scatters: every order is zero
    }
    let (n_mu, n_nu, n_mu_s) = (
        sizes.scattering_mu,
        sizes.scattering_nu,
        sizes.scattering_mu_s,
    );
    let entries = n_nu * n_mu_s;
    // The density with each texel's bands padded to four floats.
    let mut density4 = vec![0.0f32; density.data.len() / CHANNELS * 4];
    density4
        .par_chunks_mut(4 * entries)
        .zip(density.data.par_chunks(CHANNELS * entries))
        .for_each(|(out, row)| {
            for (o, c) in out.chunks_exact_mut(4).zip(row.chunks_exact(CHANNELS)) {
                o[..3].copy_from_slice(c);
            }
        });
    let mu_s_axis = MuSAxis::new(&shell, n_mu_s);
    out.data
        .par_chunks_mut(row_len(&sizes))
        .enumerate()
        .for_each_init(MultipleScratch::default, |scratch, (row, out_row)| {
            let (i_r, i_mu) = (row / n_mu, row % n_mu);
            let MultipleScratch {
                texels,
                row: j_row,
                sums,
                e0: lane_e0,
                e1: lane_e1,
                f: lane_f,
            } = scratch;
            texels.fill(&shell, &sizes, i_r, i_mu, true);
            let (r, mu, ground) = (texels.r, texels.mu, texels.ground);
            let (dx, weights) = (weights.rows[row].0, &weights.rows[row].1);
            let (lanes_n, single) = (texels.lanes(), texels.single);
            zeroed(&mut [sums], lanes_n);
            zeroed(&mut [lane_e0, lane_e1, lane_f], lanes_n);
            zeroed(&mut [j_row], 4 * (entries + 1));
            let body = 4 * entries / 8 * 8;
            for (i, w) in weights.iter().enumerate() {
                let d = i as f64 * dx;
                let r_d = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d));
                let mu_d = clamp_cosine((r * mu + d) / r_d);
                let c = mapping::scattering_coord(&shell, &sizes, r_d, mu_d, 1.0, 0.0, ground);
                let tr = axis(c.u_r, sizes.scattering_r);
                let tm = axis(c.u_mu, n_mu);
                // The four (r, mu) corners and their weights times W_i, per band.
                let corner = |ir: usize, im: usize, weight: f64| {
                    let start = 4 * (ir * n_mu + im) * entries;
                    let k = (*w * weight).to_array().map(|x| x as f32);
                    (
                        &density4[start..start + 4 * entries],
                        f32x8::from([k[0], k[1], k[2], 0.0, k[0], k[1], k[2], 0.0]),
                    )
                };
                let (c00, w00) = corner(tr.i0, tm.i0, (1.0 - tr.f) * (1.0 - tm.f));
                let (c01, w01) = corner(tr.i0, tm.i1, (1.0 - tr.f) * tm.f);
                let (c10, w10) = corner(tr.i1, tm.i0, tr.f * (1.0 - tm.f));
                let (c11, w11) = corner(tr.i1, tm.i1, tr.f * tm.f);
                let blend = |a: &[f32], b: &[f32], c: &[f32], e: &[f32]| {
                    let v = |s: &[f32]| f32x8::from(<[f32; 8]>::try_from(s).expect("8 floats"));
                    v(e).mul_add(w11, v(c).mul_add(w10, v(b).mul_add(w01, v(a) * w00)))
                };
                for ((((j, a), b), c), e) in j_row[..body]
                    .chunks_exact_mut(8)
                    .zip(c00.chunks_exact(8))
                    .zip(c01.chunks_exact(8))
                    .zip(c10.chunks_exact(8))
                    .zip(c11.chunks_exact(8))
                {
                    j.copy_from_slice(&blend(a, b, c, e).to_array());
                }
                if body < 4 * entries {
                    // An odd number of entries: the last one alone.
                    let last = |s: &[f32]| {
                        let mut a = [0.0; 8];
                        a[..4].copy_from_slice(&s[body..]);
                        a
                    };
                    let v = blend(&last(c00), &last(c01), &last(c10), &last(c11)).to_array();
                    j_row[body..body + 4].copy_from_slice(&v[..4]);
                }
                let j_row = &j_row[..];
                let (d4, r_d4) = (f64x4::splat(d), f64x4::splat(r_d));
                // Pass 1: the taps of the lanes.
                for (j, ((e0, e1), f)) in lane_e0
                    .chunks_exact_mut(4)
                    .zip(lane_e1.chunks_exact_mut(4))
                    .zip(lane_f.chunks_exact_mut(4))
                    .enumerate()
                {
                    let t = mu_s_axis.taps(texels.mu_s_at(4 * j, d4, r_d4));
                    e0.copy_from_slice(&index_lanes(lanes(&texels.slice0, 4 * j) + t.i0));
                    e1.copy_from_slice(&index_lanes(lanes(&texels.slice1, 4 * j) + t.i0));
                    f.copy_from_slice(&t.f.to_array());
                }
                // Pass 2, one nu slice: Σ += (1 − f)·J[s0 + m] + f·J[s0 + m + 1] (at
                // m = n_mu_s − 1, f = 0 and the second entry is the next slice's or the zero
                // padding).
                for ((sum, &e), &f) in sums[..single]
                    .iter_mut()
                    .zip(&lane_e0[..single])
                    .zip(&lane_f[..single])
                {
                    *sum = entry_pair(j_row, index(e)).mul_add(pair_weights(f), *sum);
                }
                // Two nu slices, weighted (1 − f_nu, f_nu).
                for ((((sum, &e0), &e1), &f), &[g0, g1]) in sums[single..]
                    .iter_mut()
                    .zip(&lane_e0[single..])
                    .zip(&lane_e1[single..])
                    .zip(&lane_f[single..])
                    .zip(&texels.w_nu[single..])
                {
                    let w = pair_weights(f);
                    let s = entry_pair(j_row, index(e0)).mul_add(w * f32x8::splat(g0), *sum);
                    *sum = entry_pair(j_row, index(e1)).mul_add(w * f32x8::splat(g1), s);
                }
            }
            for (&k, s) in texels.texel.iter().zip(sums.iter()) {
                let s = s.to_array();
                out_row[k * CHANNELS..k * CHANNELS + 3].copy_from_slice(&[
                    s[0] + s[4],
                    s[1] + s[5],
                    s[2] + s[6],
                ]);
            }
            texels.copy_duplicates(out_row);
        });
    out
}

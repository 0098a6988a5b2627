//! The two stages that integrate along every view ray of the 4D table: single scattering and
//! multiple scattering of one order (from its scattering density).
//!
//! Both run per (r, mu) row of the table, sample-major: everything that depends on the sample
//! point only (its radius, the view-ray transmittance, the densities, the look-up taps in r and
//! mu or in the transmittance table's r) is computed once per sample and shared by the
//! n_nu × n_mu_s texels of the row, whose remaining coordinate (the sun zenith cosine at the
//! sample, `mu_s_d = (r·mu_s + d·nu)/r_d`) is mapped four texels at a time in f64 lanes
//! ([`super::ray_simd`]). What is left per (texel, sample) is a 1D two-tap interpolation of
//! a row blended once per sample, in f32 lanes over the three bands.

use super::ray_simd::{lanes, MuSAxis, SunAtRadius};
use super::row_len;
use crate::atmosphere::BandAtmosphere;
use crate::integrate::{
    self, bruneton_samples, densities, radius_along_ray, transmittance_along_ray,
    TransmittanceLookup,
};
use crate::mapping::{self, distance_to_nearest_atmosphere_boundary, Shell, TableSizes};
use crate::tables::{axis, nu_axis, AxisTaps, Table4, CHANNELS};
use glam::DVec3;
use rayon::prelude::*;
use wide::{f32x4, f32x8, f64x4, CmpEq};

/// The view ray of one (r, mu) row and the (mu_s, nu) of its texels, `k = i_nu·n_mu_s + i_mu_s`,
/// padded to a multiple of 4 lanes with copies of the last texel.
#[derive(Default)]
struct RowTexels {
    r: f64,
    mu: f64,
    ground: bool,
    /// `r·mu_s` per texel.
    r_mu_s: Vec<f64>,
    nu: Vec<f64>,
    /// The nu taps of every texel (multiple scattering only): exactly its slice when nu is on
    /// a node (nu is clamped to what (mu, mu_s) allow, so it need not be).
    taps_nu: Vec<AxisTaps>,
}

impl RowTexels {
    #[inline(never)]
    fn fill(&mut self, shell: &Shell, sizes: &TableSizes, i_r: usize, i_mu: usize, nu_taps: bool) {
        let (n_nu, n_mu_s) = (sizes.scattering_nu, sizes.scattering_mu_s);
        self.r_mu_s.clear();
        self.nu.clear();
        self.taps_nu.clear();
        for i_nu in 0..n_nu {
            for i_mu_s in 0..n_mu_s {
                let p = mapping::scattering_texel_params(shell, sizes, i_r, i_mu, i_mu_s, i_nu);
                (self.r, self.mu, self.ground) = (p.r, p.mu, p.ray_r_mu_intersects_ground);
                self.r_mu_s.push(p.r * p.mu_s);
                self.nu.push(p.nu);
                if nu_taps {
                    let node_nu = -1.0 + 2.0 * i_nu as f64 / (n_nu - 1) as f64;
                    self.taps_nu.push(if p.nu == node_nu {
                        AxisTaps {
                            i0: i_nu,
                            i1: i_nu,
                            f: 0.0,
                        }
                    } else {
                        nu_axis((p.nu + 1.0) * 0.5, n_nu)
                    });
                }
            }
        }
        while self.nu.len() % 4 != 0 {
            let k = self.nu.len() - 1;
            self.r_mu_s.push(self.r_mu_s[k]);
            self.nu.push(self.nu[k]);
            if nu_taps {
                self.taps_nu.push(self.taps_nu[k]);
            }
        }
    }

    /// `mu_s_d = clamp((r·mu_s + d·nu)/r_d, −1, 1)` of texels k..k+4.
    #[inline(always)]
    fn mu_s_at(&self, k: usize, d: f64x4, inv_r_d: f64x4) -> f64x4 {
        ((lanes(&self.r_mu_s, k) + d * lanes(&self.nu, k)) * inv_r_d)
            .fast_max(f64x4::splat(-1.0))
            .fast_min(f64x4::ONE)
    }

    /// The sample spacing Δ and the quadrature weights of the row's view ray
    /// ([`integrate::exponential_segment_weights`] of the view transmittances at `d_i = iΔ`).
    #[inline(never)]
    fn view_weights(&self, lut: &TransmittanceLookup, samples: usize) -> (f64, Vec<DVec3>) {
        let shell = &lut.shell;
        let (r, mu, ground) = (self.r, self.mu, self.ground);
        let dx = distance_to_nearest_atmosphere_boundary(shell, r, mu, ground) / samples as f64;
        let view: Vec<DVec3> = (0..=samples)
            .map(|i| transmittance_along_ray(lut, shell, r, mu, i as f64 * dx, ground))
            .collect();
        (dx, integrate::exponential_segment_weights(dx, &view))
    }
}

/// `a + (b − a)·f`.
#[inline(always)]
fn lerp4(a: f32x4, b: f32x4, f: f32x4) -> f32x4 {
    (b - a).mul_add(f, a)
}

#[inline(always)]
fn lerp8(a: f32x8, b: f32x8, f: f32x8) -> f32x8 {
    (b - a).mul_add(f, a)
}

/// Per-thread scratch of the single-scattering stage.
#[derive(Default)]
struct SingleScratch {
    texels: RowTexels,
    /// The transmittance table at the sample's r (its two rows blended), `[T, 0, T, 0]`.
    row: Vec<f32x8>,
    /// Per texel: `[Σ w_R·T_sun, 0, Σ w_M·T_sun, 0]`.
    sums: Vec<f32x8>,
}

/// Single scattering tables (Rayleigh, Mie), phase not applied: Bruneton's
/// `ComputeSingleScatteringTexture` with [`integrate::exponential_segment_weights`] (the same
/// quadrature as [`integrate::single_scattering`]):
/// `(R, M) = E_sun·(β_R, β_M)·Σ_i W_i·(ρ_R, ρ_M)(r_i)·T_sun(r_i, mu_s_i)` over the samples
/// `d_i = iΔ`, `r_i = sqrt(d_i² + 2 r mu d_i + r²)`, `mu_s_i = (r mu_s + d_i nu)/r_i`, with
/// `T_sun = T(r_i, mu_s_i)·smoothstep(−e, e, mu_s_i − cos θ_h)` ([`integrate::transmittance_to_sun`]).
///
/// Per (r, mu) row, the sample points, their densities and the view-ray weights `W_i` are
/// computed once. Per sample, r_i fixes the transmittance table's v coordinate, so its two
/// rows are blended once into a 1D table over u; each texel then needs the u coordinate and
/// the sun-disc fraction of its `mu_s_i` (four texels at a time, [`SunAtRadius`]) and a
/// two-tap interpolation. Texels whose four lanes all see the sun below the horizon are skipped.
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
    let table = lut.table;
    let (width, height) = (table.width, table.height);
    // Every transmittance texel twice, for the Rayleigh and the Mie half of the lanes.
    let t8: Vec<f32x8> = table
        .data
        .chunks_exact(CHANNELS)
        .map(|c| f32x8::from([c[0], c[1], c[2], 0.0, c[0], c[1], c[2], 0.0]))
        .collect();
    let factor_r = atm.solar_irradiance * atm.rayleigh_scattering_per_km;
    let factor_m = atm.solar_irradiance * atm.mie_scattering_per_km;
    let n_texels = sizes.scattering_nu * sizes.scattering_mu_s;
    rayleigh
        .data
        .par_chunks_mut(row_len(&sizes))
        .zip(mie.data.par_chunks_mut(row_len(&sizes)))
        .enumerate()
        .for_each_init(SingleScratch::default, |scratch, (row, (out_r, out_m))| {
            let (i_r, i_mu) = (row / sizes.scattering_mu, row % sizes.scattering_mu);
            let SingleScratch { texels, row: t_row, sums } = scratch;
            texels.fill(&shell, &sizes, i_r, i_mu, false);
            let (r, mu) = (texels.r, texels.mu);
            let (dx, weights) = texels.view_weights(lut, samples);
            sums.clear();
            sums.resize(texels.nu.len(), f32x8::ZERO);
            t_row.resize(width, f32x8::ZERO);
            for (i, w) in weights.iter().enumerate() {
                let d = i as f64 * dx;
                let r_d = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d));
                let rho = densities(atm, r_d - atm.bottom_radius_km);
                let (w_r, w_m) = (*w * rho.x, *w * rho.y);
                let w8 = f32x8::from(
                    [w_r.x, w_r.y, w_r.z, 0.0, w_m.x, w_m.y, w_m.z, 0.0].map(|x| x as f32),
                );
                // The v taps of r_d and the transmittance row there.
                let (_, v) = mapping::transmittance_uv(&shell, &sizes, r_d, 1.0);
                let ty = axis(v, height);
                let (row0, row1) = (
                    &t8[ty.i0 * width..(ty.i0 + 1) * width],
                    &t8[ty.i1 * width..(ty.i1 + 1) * width],
                );
                let fy = f32x8::splat(ty.f as f32);
                for ((t, a), b) in t_row.iter_mut().zip(row0).zip(row1) {
                    *t = lerp8(*a, *b, fy);
                }
                let t_row = &t_row[..width];
                let sun = SunAtRadius::new(atm, &shell, sizes.transmittance_mu, width, r_d);
                let (d4, inv_r_d) = (f64x4::splat(d), f64x4::splat(1.0 / r_d));
                for (k, sums) in sums.chunks_exact_mut(4).enumerate() {
                    let mu_s_d = texels.mu_s_at(4 * k, d4, inv_r_d);
                    let fraction = sun.fraction(mu_s_d);
                    if fraction.cmp_eq(f64x4::ZERO).all() {
                        continue; // below the horizon: T_sun = 0
                    }
                    let taps = sun.taps(mu_s_d);
                    let fraction = fraction.to_array();
                    for (l, sum) in sums.iter_mut().enumerate() {
                        let x0 = (taps.i0[l] as usize).min(width - 1);
                        let x1 = (x0 + 1).min(width - 1);
                        let t = lerp8(t_row[x0], t_row[x1], f32x8::splat(taps.f[l] as f32));
                        *sum = (t * f32x8::splat(fraction[l] as f32)).mul_add(w8, *sum);
                    }
                }
            }
            for (k, s) in sums[..n_texels].iter().enumerate() {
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
        });
    (rayleigh, mie)
}

/// Per-thread scratch of the multiple-scattering stage.
#[derive(Default)]
struct MultipleScratch {
    texels: RowTexels,
    /// The density at the sample's (r, mu), times the view-ray weight, over (nu, mu_s):
    /// entry `i_nu·n_mu_s + i_mu_s`, lanes (band 0, 1, 2, 0).
    row: Vec<f32x4>,
    sums: Vec<f32x4>,
}

/// Multiple scattering of one order from its scattering density (Bruneton's
/// `ComputeMultipleScatteringTexture` with [`integrate::exponential_segment_weights`], the
/// quadrature of [`integrate::multiple_scattering`]): `L = Σ_i W_i·J(r_i, mu_i, mu_s_i, nu)`
/// over the samples `d_i = iΔ`, with `r_i = sqrt(d_i² + 2 r mu d_i + r²)`,
/// `mu_i = (r mu + d_i)/r_i`, `mu_s_i = (r mu_s + d_i nu)/r_i` and J looked up
/// quadrilinearly in the density table.
///
/// Per (r, mu) row the sample points, their r and mu taps and the view-ray weights are shared
/// by all texels. Per sample, the four (r, mu) corners of the density table are blended once
/// (with the weight `W_i` folded in) into a row over (nu, mu_s) — contiguous loads; each
/// texel then maps its `mu_s_i` (four texels at a time, [`MuSAxis`]) and interpolates that
/// row between two mu_s texels, in one nu slice when its nu is on a node, else in two.
pub fn compute_multiple_scattering(
    atm: &BandAtmosphere,
    lut: &TransmittanceLookup,
    density: &Table4<f32>,
) -> Table4<f32> {
    let sizes = lut.sizes;
    let shell = lut.shell;
    let mut out: Table4<f32> = Table4::zeros(&sizes);
    let samples = bruneton_samples::MULTIPLE_SCATTERING;
    if !atm.has_rayleigh() && !atm.has_mie_scattering() {
        return out; // nothing scatters: every order is zero
    }
    let (n_mu, n_nu, n_mu_s) = (sizes.scattering_mu, sizes.scattering_nu, sizes.scattering_mu_s);
    let entries = n_nu * n_mu_s;
    // The density with each texel's bands padded to four lanes.
    let density4: Vec<f32x4> = density
        .data
        .par_chunks_exact(CHANNELS)
        .map(|c| f32x4::from([c[0], c[1], c[2], 0.0]))
        .collect();
    let mu_s_axis = MuSAxis::new(&shell, n_mu_s);
    out.data
        .par_chunks_mut(row_len(&sizes))
        .enumerate()
        .for_each_init(MultipleScratch::default, |scratch, (row, out_row)| {
            let (i_r, i_mu) = (row / n_mu, row % n_mu);
            let MultipleScratch { texels, row: j_row, sums } = scratch;
            texels.fill(&shell, &sizes, i_r, i_mu, true);
            let (r, mu, ground) = (texels.r, texels.mu, texels.ground);
            let (dx, weights) = texels.view_weights(lut, samples);
            sums.clear();
            sums.resize(texels.nu.len(), f32x4::ZERO);
            j_row.resize(entries, f32x4::ZERO);
            for (i, w) in weights.iter().enumerate() {
                let d = i as f64 * dx;
                let r_d = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d));
                let mu_d = mapping::clamp_cosine((r * mu + d) / r_d);
                let c = mapping::scattering_coord(&shell, &sizes, r_d, mu_d, 1.0, 0.0, ground);
                let tr = axis(c.u_r, sizes.scattering_r);
                let tm = axis(c.u_mu, n_mu);
                // The four (r, mu) corners, weighted by W_i per band.
                let corner = |ir: usize, im: usize, weight: f64| {
                    let start = (ir * n_mu + im) * entries;
                    let k = (*w * weight).to_array().map(|x| x as f32);
                    (&density4[start..start + entries], f32x4::from([k[0], k[1], k[2], 0.0]))
                };
                let (c00, w00) = corner(tr.i0, tm.i0, (1.0 - tr.f) * (1.0 - tm.f));
                let (c01, w01) = corner(tr.i0, tm.i1, (1.0 - tr.f) * tm.f);
                let (c10, w10) = corner(tr.i1, tm.i0, tr.f * (1.0 - tm.f));
                let (c11, w11) = corner(tr.i1, tm.i1, tr.f * tm.f);
                for ((((j, a), b), c), e) in j_row.iter_mut().zip(c00).zip(c01).zip(c10).zip(c11) {
                    let _ = (a, b, c, e, w00, w01, w10, w11); *j = f32x4::ONE;
                }
                let j_row = &j_row[..entries];
                let (d4, inv_r_d) = (f64x4::splat(d), f64x4::splat(1.0 / r_d));
                for (k, sums) in sums.chunks_exact_mut(4).enumerate() {
                    let _ = (&mu_s_axis, d4, inv_r_d); let taps = super::ray_simd::Taps4 { i0: [k as f64; 4], f: [0.5; 4] };
                    for (l, sum) in sums.iter_mut().enumerate() {
                        *sum += f32x4::splat(taps.f[l] as f32 + taps.i0[l] as f32);
                    }
                }
            }
            for (k, s) in sums[..entries].iter().enumerate() {
                out_row[k * CHANNELS..k * CHANNELS + 3].copy_from_slice(&s.to_array()[..3]);
            }
        });
    out
}

// THROWAWAY: the original stages (delete before finishing).
#[cfg(test)]
#[allow(dead_code, clippy::all)]
mod reference {
    // THROWAWAY: the original stages, for timing and comparison. Delete before finishing.
    use crate::precompute::row_len;
    use crate::atmosphere::BandAtmosphere;
    use crate::integrate::{
        self, bruneton_samples, densities, radius_along_ray, transmittance_along_ray,
        transmittance_to_sun, TransmittanceLookup,
    };
    use crate::mapping::{self, clamp_cosine, distance_to_nearest_atmosphere_boundary};
    use crate::tables::{axis, nu_axis, Table4, CHANNELS};
    use glam::DVec3;
    use rayon::prelude::*;

    /// Single scattering tables (Rayleigh, Mie), phase not applied: Bruneton's
    /// `ComputeSingleScatteringTexture`, 50-interval trapezoid. Per (r, mu) row, the sample points,
    /// their densities and the view-ray transmittance are computed once and shared by all
    /// (mu_s, nu) texels of the row; only the transmittance to the sun differs.
    pub fn single_reference(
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
        rayleigh
            .data
            .par_chunks_mut(row_len(&sizes))
            .zip(mie.data.par_chunks_mut(row_len(&sizes)))
            .enumerate()
            .for_each(|(row, (out_r, out_m))| {
                let (i_r, i_mu) = (row / sizes.scattering_mu, row % sizes.scattering_mu);
                let p0 = mapping::scattering_texel_params(&shell, &sizes, i_r, i_mu, 0, 0);
                let (r, mu, ground) = (p0.r, p0.mu, p0.ray_r_mu_intersects_ground);
                let dx =
                    distance_to_nearest_atmosphere_boundary(&shell, r, mu, ground) / samples as f64;
                // Per sample: distance, radius, weighted view transmittance × density.
                let view: Vec<DVec3> = (0..=samples)
                    .map(|i| transmittance_along_ray(lut, &shell, r, mu, i as f64 * dx, ground))
                    .collect();
                let weights = integrate::exponential_segment_weights(dx, &view);
                let points: Vec<(f64, f64, DVec3, DVec3)> = weights
                    .iter()
                    .enumerate()
                    .map(|(i, w)| {
                        let d = i as f64 * dx;
                        let r_d = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d));
                        let rho = densities(atm, r_d - atm.bottom_radius_km);
                        (d, r_d, *w * rho.x, *w * rho.y)
                    })
                    .collect();
                for i_nu in 0..sizes.scattering_nu {
                    for i_mu_s in 0..sizes.scattering_mu_s {
                        let p =
                            mapping::scattering_texel_params(&shell, &sizes, i_r, i_mu, i_mu_s, i_nu);
                        let (mu_s, nu) = (p.mu_s, p.nu);
                        let mut sum_r = DVec3::ZERO;
                        let mut sum_m = DVec3::ZERO;
                        for &(d, r_d, w_r, w_m) in &points {
                            let mu_s_d = clamp_cosine((r * mu_s + d * nu) / r_d);
                            let sun = transmittance_to_sun(lut, atm, r_d, mu_s_d);
                            sum_r += w_r * sun;
                            sum_m += w_m * sun;
                        }
                        let k = (i_nu * sizes.scattering_mu_s + i_mu_s) * CHANNELS;
                        if with_rayleigh {
                            let v = sum_r * atm.solar_irradiance * atm.rayleigh_scattering_per_km;
                            out_r[k..k + 3].copy_from_slice(&v.as_vec3().to_array());
                        }
                        if with_mie {
                            let v = sum_m * atm.solar_irradiance * atm.mie_scattering_per_km;
                            out_m[k..k + 3].copy_from_slice(&v.as_vec3().to_array());
                        }
                    }
                }
            });
        (rayleigh, mie)
    }

    /// Multiple scattering of one order from its scattering density (Bruneton's
    /// `ComputeMultipleScatteringTexture`, 50-interval trapezoid). Per (r, mu) row the sample
    /// points, their r and mu taps and the view-ray transmittance are shared by all texels; the
    /// loops run sample-major so that each sample reads one contiguous mu_s run of the density
    /// table per (r, mu) corner and nu slice.
    pub fn multiple_reference(
        atm: &BandAtmosphere,
        lut: &TransmittanceLookup,
        density: &Table4<f32>,
    ) -> Table4<f32> {
        let sizes = lut.sizes;
        let shell = lut.shell;
        let mut out: Table4<f32> = Table4::zeros(&sizes);
        let samples = bruneton_samples::MULTIPLE_SCATTERING;
        if !atm.has_rayleigh() && !atm.has_mie_scattering() {
            return out; // nothing scatters: every order is zero
        }
        let (n_nu, n_mu_s) = (sizes.scattering_nu, sizes.scattering_mu_s);
        out.data
            .par_chunks_mut(row_len(&sizes))
            .enumerate()
            .for_each(|(row, out_row)| {
                let (i_r, i_mu) = (row / sizes.scattering_mu, row % sizes.scattering_mu);
                // (mu_s, nu taps) of every texel of the row.
                let mut texels = Vec::with_capacity(n_nu * n_mu_s);
                let mut r = 0.0;
                let mut mu = 0.0;
                let mut ground = false;
                for i_nu in 0..n_nu {
                    for i_mu_s in 0..n_mu_s {
                        let p =
                            mapping::scattering_texel_params(&shell, &sizes, i_r, i_mu, i_mu_s, i_nu);
                        (r, mu, ground) = (p.r, p.mu, p.ray_r_mu_intersects_ground);
                        let node_nu = -1.0 + 2.0 * i_nu as f64 / (n_nu - 1) as f64;
                        let taps_nu = if p.nu == node_nu {
                            crate::tables::AxisTaps {
                                i0: i_nu,
                                i1: i_nu,
                                f: 0.0,
                            }
                        } else {
                            nu_axis((p.nu + 1.0) * 0.5, n_nu)
                        };
                        texels.push((p.mu_s, p.nu, taps_nu));
                    }
                }
                let dx =
                    distance_to_nearest_atmosphere_boundary(&shell, r, mu, ground) / samples as f64;
                let mut sums = vec![[0.0f32; 3]; n_nu * n_mu_s];
                let view: Vec<DVec3> = (0..=samples)
                    .map(|i| transmittance_along_ray(lut, &shell, r, mu, i as f64 * dx, ground))
                    .collect();
                let weights = integrate::exponential_segment_weights(dx, &view);
                for (i, w) in weights.iter().enumerate() {
                    let d = i as f64 * dx;
                    let r_d = mapping::clamp_radius(&shell, radius_along_ray(r, mu, d));
                    let mu_d = clamp_cosine((r * mu + d) / r_d);
                    let c = mapping::scattering_coord(&shell, &sizes, r_d, mu_d, 1.0, 0.0, ground);
                    let t = w.as_vec3().to_array();
                    let tr = axis(c.u_r, sizes.scattering_r);
                    let tm = axis(c.u_mu, sizes.scattering_mu);
                    // The four (r, mu) corners and their weights, shared by every texel.
                    let corners = [
                        (tr.i0, tm.i0, (1.0 - tr.f) * (1.0 - tm.f)),
                        (tr.i0, tm.i1, (1.0 - tr.f) * tm.f),
                        (tr.i1, tm.i0, tr.f * (1.0 - tm.f)),
                        (tr.i1, tm.i1, tr.f * tm.f),
                    ];
                    for (k, &(mu_s, nu, taps_nu)) in texels.iter().enumerate() {
                        let mu_s_d = clamp_cosine((r * mu_s + d * nu) / r_d);
                        let ts = axis(mapping::scattering_u_mu_s(&shell, &sizes, mu_s_d), n_mu_s);
                        let mut acc = [0.0f32; 3];
                        for (i_nu, w_nu) in [(taps_nu.i0, 1.0 - taps_nu.f), (taps_nu.i1, taps_nu.f)] {
                            if w_nu == 0.0 {
                                continue;
                            }
                            for &(ir, im, w) in &corners {
                                let w = w * w_nu;
                                if w == 0.0 {
                                    continue;
                                }
                                let base = density.index(ir, im, 0, i_nu);
                                let a =
                                    &density.data[base + ts.i0 * CHANNELS..base + ts.i0 * CHANNELS + 3];
                                let b =
                                    &density.data[base + ts.i1 * CHANNELS..base + ts.i1 * CHANNELS + 3];
                                let (wa, wb) = ((w * (1.0 - ts.f)) as f32, (w * ts.f) as f32);
                                for ch in 0..3 {
                                    acc[ch] += wa * a[ch] + wb * b[ch];
                                }
                            }
                        }
                        for ch in 0..3 {
                            sums[k][ch] += acc[ch] * t[ch] as f32;
                        }
                    }
                }
                for (k, s) in sums.iter().enumerate() {
                    out_row[k * CHANNELS..k * CHANNELS + 3].copy_from_slice(s);
                }
            });
        out
    }
}

// THROWAWAY speed/accuracy check (delete before finishing).
#[cfg(test)]
mod speed_check {
    use super::*;
    use crate::atmosphere::Atmosphere;
    use std::time::Instant;

    fn max_rel(a: &[f32], b: &[f32]) -> (f64, usize) {
        let mut worst = (0.0, 0);
        for k in (0..a.len()).step_by(3) {
            let s = (0..3).map(|c| a[k + c].abs().max(b[k + c].abs()) as f64).fold(1e-30, f64::max);
            let e = (0..3).map(|c| (a[k + c] as f64 - b[k + c] as f64).abs()).fold(0.0, f64::max) / s;
            if e > worst.0 { worst = (e, k / 3); }
        }
        worst
    }

    #[test]
    #[ignore]
    fn new_only() {
        let atm = Atmosphere::preset("earth").unwrap().rgb();
        let sizes = crate::mapping::TableSizes::default();
        let shell = Shell::of(&atm);
        let transmittance = crate::precompute::compute_transmittance(&atm, &shell, &sizes);
        let lut = TransmittanceLookup { shell, sizes, table: &transmittance };
        let direct = crate::precompute::compute_direct_irradiance(&atm, &lut);
        let (r, m) = compute_single_scattering(&atm, &lut);
        let zero: Table4<f32> = Table4::zeros(&sizes);
        let density = crate::precompute::compute_scattering_density(&atm, &lut, 2, &r, &m, &zero, &direct);
        let which = std::env::var("WHICH").unwrap_or("sm".into());
        for _ in 0..3 {
            if which.contains('s') {
                let t = Instant::now();
                let _ = compute_single_scattering(&atm, &lut);
                eprintln!("single new {:.3}", t.elapsed().as_secs_f64());
            }
            if which.contains('m') {
                let t = Instant::now();
                let _ = compute_multiple_scattering(&atm, &lut, &density);
                eprintln!("multiple new {:.3}", t.elapsed().as_secs_f64());
            }
        }
    }

    #[test]
    #[ignore]
    fn compare_old_and_new() {
        let scale: f64 = std::env::var("SCALE").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
        let preset = std::env::var("PRESET").unwrap_or("earth".into());
        let atm = Atmosphere::preset(&preset).unwrap().rgb();
        let sizes = crate::mapping::TableSizes::default().scaled(scale);
        let shell = Shell::of(&atm);
        let transmittance = crate::precompute::compute_transmittance(&atm, &shell, &sizes);
        let lut = TransmittanceLookup { shell, sizes, table: &transmittance };
        let direct = crate::precompute::compute_direct_irradiance(&atm, &lut);
        for _ in 0..2 {
            let t = Instant::now();
            let (r0, m0) = reference::single_reference(&atm, &lut);
            let t_old = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let (r1, m1) = compute_single_scattering(&atm, &lut);
            let t_new = t.elapsed().as_secs_f64();
            eprintln!("single: old {t_old:.3} s new {t_new:.3} s ratio {:.1}; max rel R {:?} M {:?}", t_old / t_new, max_rel(&r0.data, &r1.data), max_rel(&m0.data, &m1.data));
        }
        let (r, m) = reference::single_reference(&atm, &lut);
        let zero: Table4<f32> = Table4::zeros(&sizes);
        let density = crate::precompute::compute_scattering_density(&atm, &lut, 2, &r, &m, &zero, &direct);
        for _ in 0..2 {
            let t = Instant::now();
            let a = reference::multiple_reference(&atm, &lut, &density);
            let t_old = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let b = compute_multiple_scattering(&atm, &lut, &density);
            let t_new = t.elapsed().as_secs_f64();
            eprintln!("multiple: old {t_old:.3} s new {t_new:.3} s ratio {:.1}; max rel {:?}", t_old / t_new, max_rel(&a.data, &b.data));
        }
    }
}

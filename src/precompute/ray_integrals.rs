//! The two stages that integrate along every view ray of the 4D table: single scattering and
//! multiple scattering of one order (from its scattering density).

use super::row_len;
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
    rayleigh
        .data
        .par_chunks_mut(row_len(&sizes))
        .zip(mie.data.par_chunks_mut(row_len(&sizes)))
        .enumerate()
        .for_each(|(row, (out_r, out_m))| {
            let (i_r, i_mu) = (row / sizes.scattering_mu, row % sizes.scattering_mu);
            let p0 = mapping::scattering_texel_params(&shell, &sizes, i_r, i_mu, 0, 0);
            let (r, mu, ground) = (p0.r, p0.mu, p0.ray_r_mu_intersects_ground);
            let dx = distance_to_nearest_atmosphere_boundary(&shell, r, mu, ground) / samples as f64;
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
                        crate::tables::AxisTaps { i0: i_nu, i1: i_nu, f: 0.0 }
                    } else {
                        nu_axis((p.nu + 1.0) * 0.5, n_nu)
                    };
                    texels.push((p.mu_s, p.nu, taps_nu));
                }
            }
            let dx = distance_to_nearest_atmosphere_boundary(&shell, r, mu, ground) / samples as f64;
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
                            let a = &density.data[base + ts.i0 * CHANNELS..base + ts.i0 * CHANNELS + 3];
                            let b = &density.data[base + ts.i1 * CHANNELS..base + ts.i1 * CHANNELS + 3];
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


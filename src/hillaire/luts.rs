//! The two tables of Hillaire's method (module doc of [`super`]): transmittance and multiple
//! scattering (with the sky irradiance its directions also give).

use super::ray::RayProfile;
use super::HillaireOptions;
use crate::atmosphere::BandAtmosphere;
use crate::integrate::{smoothstep, sun_visible_fraction};
use crate::mapping::{self, Shell, TableSizes};
use crate::simd::blend::smoothstep_x8;
use crate::simd::lanes::full::bilinear_x8;
use crate::simd::{max_zero, transmittance_uv_x8, RadiusX8, ShellX8, Vec3x8};
use crate::tables::{Table2, TransmittanceTable, CHANNELS};
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;
use wide::f32x8;

/// Most of the light a point may pass on to the next order, `f_ms` (the multiple-scattering
/// series `1/(1 − f_ms)` then stays finite for air that scatters nearly all of it).
pub const MAX_TRANSFER: f64 = 0.999;

/// Directions of a multiple-scattering texel: 8 bands of equal `cos θ` steps × 8 azimuths,
/// each of solid angle 4π/64 (the paper's 64 uniformly spread directions).
const ZENITH_BANDS: usize = 8;
const AZIMUTHS: usize = 8;

/// The tables of Hillaire's method for one atmosphere.
#[derive(Clone, Debug, PartialEq)]
pub struct HillaireLuts {
    pub shell: Shell,
    pub options: HillaireOptions,
    /// The texel counts of the tables in the fields of the mappings they use: the
    /// transmittance table in `transmittance_mu` × `transmittance_r`
    /// ([`mapping::transmittance_uv`]), the multiple-scattering and sky-irradiance tables in
    /// `irradiance_mu_s` × `irradiance_r` ([`mapping::irradiance_uv`]: affine in mu_s and in
    /// the altitude); the scattering fields are unused.
    pub sizes: TableSizes,
    /// `τ(r, mu)` and `T(r, mu)` to the top.
    pub transmittance: TransmittanceTable,
    /// `Ψ_ms(r, mu_s)` per unit solar irradiance (sr⁻¹): `σ_s Ψ_ms` is the radiance scattered
    /// per km by every order from the second on.
    pub multiple_scattering: Table2,
    /// Sky irradiance on a horizontal surface per unit solar irradiance, `E_sky(r, mu_s)`.
    pub sky_irradiance: Table2,
    /// Wall times (ms) of the two builds (the second includes the sky irradiance).
    pub transmittance_ms: f64,
    pub multiple_scattering_ms: f64,
}

impl HillaireLuts {
    /// Builds both tables for `atm` (validated) with `options` ([`HillaireOptions::clamped`]).
    pub fn build(atm: &BandAtmosphere, options: &HillaireOptions) -> HillaireLuts {
        let options = &options.clamped();
        let shell = Shell::of(atm);
        let sizes = TableSizes {
            transmittance_mu: options.transmittance_mu,
            transmittance_r: options.transmittance_r,
            irradiance_mu_s: options.multiple_scattering_mu_s,
            irradiance_r: options.multiple_scattering_altitude,
            ..TableSizes::default()
        };
        let start = Instant::now();
        let transmittance = build_transmittance(atm, &shell, &sizes, options.transmittance_steps);
        let transmittance_ms = start.elapsed().as_secs_f64() * 1e3;
        let start = Instant::now();
        let (multiple_scattering, sky_irradiance) = build_multiple_scattering(
            atm,
            &shell,
            &sizes,
            transmittance.transmittance(),
            options.multiple_scattering_steps,
        );
        HillaireLuts {
            shell,
            options: *options,
            sizes,
            transmittance,
            multiple_scattering,
            sky_irradiance,
            transmittance_ms,
            multiple_scattering_ms: start.elapsed().as_secs_f64() * 1e3,
        }
    }

    /// The frame base of these tables ([`crate::render::shade::FrameBase`]): their shell and
    /// transmittance table, `atm` (the atmosphere they were built for) and `colour_matrices`.
    pub fn base<'a>(
        &'a self,
        atm: &'a BandAtmosphere,
        colour_matrices: Option<&'a crate::spectral::rgb_colour::ColourMatrices>,
    ) -> crate::render::shade::FrameBase<'a> {
        crate::render::shade::FrameBase {
            shell: self.shell,
            sizes: self.sizes,
            transmittance: &self.transmittance,
            atmosphere: atm,
            colour_matrices,
        }
    }

    /// Both builds' wall time (ms).
    pub fn build_ms(&self) -> f64 {
        self.transmittance_ms + self.multiple_scattering_ms
    }

    /// `T(r, mu)` to the top from the table (bilinear).
    pub fn transmittance_to_top(&self, r: f64, mu: f64) -> DVec3 {
        let (u, v) = mapping::transmittance_uv(&self.shell, &self.sizes, r, mu);
        self.transmittance.transmittance_at(u, v)
    }

    /// `T(r, mu_s)` times the visible fraction of the sun disc
    /// ([`crate::integrate::sun_visible_fraction`]).
    pub fn transmittance_to_sun(&self, atm: &BandAtmosphere, r: f64, mu_s: f64) -> DVec3 {
        let fraction = sun_visible_fraction(atm, r, mu_s);
        if fraction == 0.0 {
            DVec3::ZERO
        } else {
            self.transmittance_to_top(r, mu_s) * fraction
        }
    }

    /// `Ψ_ms(r, mu_s)` (bilinear).
    pub fn multiple_scattering_at(&self, r: f64, mu_s: f64) -> DVec3 {
        self.at_mu_s(&self.multiple_scattering, r, mu_s)
    }

    /// `E_sky(r, mu_s)` per unit solar irradiance (bilinear).
    pub fn sky_irradiance_at(&self, r: f64, mu_s: f64) -> DVec3 {
        self.at_mu_s(&self.sky_irradiance, r, mu_s)
    }

    /// `table` (one of the two in the (mu_s, altitude) mapping) at (r, mu_s), bilinear.
    fn at_mu_s(&self, table: &Table2, r: f64, mu_s: f64) -> DVec3 {
        let (u, v) = mapping::irradiance_uv(&self.shell, &self.sizes, r, mu_s);
        table.bilinear(u, v)
    }
}

/// The transmittance table: at every texel centre (r, mu) of the Bruneton mapping,
/// `τ = Σ σ_t(t_i) Δ` (and `T = exp(−τ)`) over `steps` midpoints of the ray to the top,
/// eight texels of a row (one radius, eight view cosines) in f32 lanes, rows in parallel. The
/// altitude at a step is `(r² − R² + t(t + 2 r mu))/(r_t + R)`, which does not cancel near
/// the ground.
pub fn build_transmittance(
    atm: &BandAtmosphere,
    shell: &Shell,
    sizes: &TableSizes,
    steps: usize,
) -> TransmittanceTable {
    let (width, height) = (sizes.transmittance_mu, sizes.transmittance_r);
    let bottom = shell.bottom_radius_km;
    let b = |v: DVec3| Vec3x8::splat(v.as_vec3());
    let (beta_r, beta_m, beta_o) = (
        b(atm.rayleigh_scattering_per_km),
        b(atm.mie_extinction_per_km),
        b(atm.absorption_extinction_per_km),
    );
    let optical_depth = Table2::from_rows_par(width, height, |y, row| {
        let v = (y as f64 + 0.5) / height as f64;
        for x0 in (0..width).step_by(8) {
            let params: [(f64, f64, f64); 8] = std::array::from_fn(|lane| {
                let x = (x0 + lane).min(width - 1);
                let u = (x as f64 + 0.5) / width as f64;
                let (r, mu) = mapping::transmittance_r_mu(shell, sizes, u, v);
                let d = mapping::distance_to_top_atmosphere_boundary(shell, r, mu);
                (r, mu, d / steps as f64)
            });
            let lanes =
                |f: &dyn Fn(&(f64, f64, f64)) -> f64| f32x8::from(params.map(|p| f(&p) as f32));
            let dt = lanes(&|p| p.2);
            let rho2 = lanes(&|p| (p.0 - bottom) * (p.0 + bottom));
            let two_r_mu = lanes(&|p| 2.0 * p.0 * p.1);
            let big_r = f32x8::splat(bottom as f32);
            let mut depth = [f32x8::ZERO; 3];
            for i in 0..steps {
                let t = dt * f32x8::splat(i as f32 + 0.5);
                let q = max_zero(t.mul_add(t + two_r_mu, rho2));
                let h = q / ((q + big_r * big_r).sqrt() + big_r);
                depth[0] += super::ray::density_x8(&atm.rayleigh_density, h);
                depth[1] += super::ray::density_x8(&atm.mie_density, h);
                depth[2] += super::ray::density_x8(&atm.absorption_density, h);
            }
            let tau = (beta_r * (depth[0] * dt))
                + (beta_m * (depth[1] * dt))
                + (beta_o * (depth[2] * dt));
            let t = tau.to_array().map(|c| c.to_array());
            let texels = row[x0 * CHANNELS..].chunks_exact_mut(CHANNELS).take(8);
            for (lane, texel) in texels.enumerate() {
                texel.copy_from_slice(&[t[0][lane], t[1][lane], t[2][lane]]);
            }
        }
    });
    TransmittanceTable::from_optical_depth(optical_depth)
}

/// What one multiple-scattering texel gathers over its 64 directions (per unit sunlight).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TexelGather {
    /// `Σ L'(ω)/64 = (1/4π) ∫ L' dω`: the second order's source.
    pub second_order: DVec3,
    /// `f_ms = (1/4π) ∫ ∫ T σ_s dt dω`.
    pub transfer: DVec3,
    /// `∫_{ω_z > 0} L'(ω) ω_z dω` (4π/64 per direction): the sky irradiance of that order.
    pub irradiance: DVec3,
}

impl TexelGather {
    /// `(Ψ_ms, E_sky)`: `L₂·F_ms` and the irradiance times `F_ms`, with
    /// `F_ms = 1/(1 − min(f_ms, MAX_TRANSFER))`.
    pub fn finish(&self) -> (DVec3, DVec3) {
        let amplification = (DVec3::ONE - self.transfer.min(DVec3::splat(MAX_TRANSFER))).recip();
        (
            self.second_order * amplification,
            self.irradiance * amplification,
        )
    }
}

/// The 8 zenith cosines of a texel's directions, `1 − 2(j + ½)/8`, and the cosines and sines of
/// the 8 azimuths `2π(i + ½)/8`.
fn directions() -> ([f64; ZENITH_BANDS], [(f64, f64); AZIMUTHS]) {
    (
        std::array::from_fn(|j| 1.0 - 2.0 * (j as f64 + 0.5) / ZENITH_BANDS as f64),
        std::array::from_fn(|i| {
            let phi = 2.0 * PI * (i as f64 + 0.5) / AZIMUTHS as f64;
            (phi.cos(), phi.sin())
        }),
    )
}

/// The ground's direct irradiance per unit sunlight at sun cosine `mu_s_ground`:
/// `T(bottom, mu_s)·smoothstep(−α, α, mu_s)·max(mu_s, 0)` (as the per-pixel path).
fn ground_sunlight(luts_t: &dyn Fn(f64, f64) -> DVec3, atm: &BandAtmosphere, mu_s: f64) -> DVec3 {
    let alpha = atm.sun_angular_radius_rad;
    let factor = smoothstep(-alpha, alpha, mu_s) * mu_s.max(0.0);
    if factor == 0.0 {
        DVec3::ZERO
    } else {
        luts_t(atm.bottom_radius_km, mu_s) * factor
    }
}

/// The scalar gather of the texel at radius `r` with the sun at `mu_s` (the oracle of the
/// lane gather [`gather_texel_x8`]): for each of the 64 directions ω (zenith cosine `mu`,
/// `nu = ω·s`), `L'(ω) = Σ_i w_i σ_s,i T_sun(t_i)/(4π) + T(end)·(albedo/π)·E_sun,ground` on
/// rays that end on the ground, and `Σ_i w_i σ_s,i` for the transfer.
pub fn gather_texel(
    atm: &BandAtmosphere,
    shell: &Shell,
    transmittance_to_top: &dyn Fn(f64, f64) -> DVec3,
    (r, mu_s): (f64, f64),
    steps: usize,
) -> TexelGather {
    let (cosines, azimuths) = directions();
    let sun_sin = (1.0 - mu_s * mu_s).max(0.0).sqrt();
    let solid_angle = 4.0 * PI / (ZENITH_BANDS * AZIMUTHS) as f64;
    let mut gather = TexelGather::default();
    let mut profile = RayProfile::default();
    for mu in cosines {
        let ground = mapping::ray_intersects_ground(shell, r, mu);
        profile.fill(atm, shell, (r, mu), ground, steps);
        let sin = (1.0 - mu * mu).max(0.0).sqrt();
        for step in &profile.steps {
            gather.transfer += step.weight * (step.rayleigh + step.mie);
        }
        for (cos_phi, _) in azimuths {
            let nu = sin * cos_phi * sun_sin + mu * mu_s;
            let mut l = DVec3::ZERO;
            for step in &profile.steps {
                let mu_s_t = mapping::clamp_cosine((r * mu_s + step.distance * nu) / step.r);
                let fraction = sun_visible_fraction(atm, step.r, mu_s_t);
                if fraction > 0.0 {
                    let sun = transmittance_to_top(step.r, mu_s_t) * fraction;
                    l += step.weight * (step.rayleigh + step.mie) * sun;
                }
            }
            l /= 4.0 * PI;
            if ground {
                let mu_s_g =
                    mapping::clamp_cosine((r * mu_s + profile.end * nu) / shell.bottom_radius_km);
                l += profile.transmittance
                    * atm.ground_albedo
                    * (1.0 / PI)
                    * ground_sunlight(transmittance_to_top, atm, mu_s_g);
            }
            gather.second_order += l / (ZENITH_BANDS * AZIMUTHS) as f64;
            if mu > 0.0 {
                gather.irradiance += l * mu * solid_angle;
            }
        }
    }
    gather.transfer /= ZENITH_BANDS as f64;
    gather
}

/// [`gather_texel`] with the 8 azimuths of each zenith band in lanes (one radial profile per
/// band, the sun's transmittance read by [`bilinear_x8`]).
pub fn gather_texel_x8(
    atm: &BandAtmosphere,
    shell: &Shell,
    sizes: &TableSizes,
    transmittance: &Table2,
    (r, mu_s): (f64, f64),
    steps: usize,
    profile: &mut RayProfile,
) -> TexelGather {
    let (cosines, azimuths) = directions();
    let lanes = ShellX8::new(shell);
    let sun_sin = (1.0 - mu_s * mu_s).max(0.0).sqrt();
    let cos_phi = f32x8::from(azimuths.map(|(c, _)| c as f32));
    let solid_angle = 4.0 * PI / (ZENITH_BANDS * AZIMUTHS) as f64;
    let alpha = atm.sun_angular_radius_rad as f32;
    let albedo = Vec3x8::splat((atm.ground_albedo / PI).as_vec3());
    let r_mu_s = f32x8::splat((r * mu_s) as f32);
    let mut gather = TexelGather::default();
    for mu in cosines {
        let ground = mapping::ray_intersects_ground(shell, r, mu);
        profile.fill(atm, shell, (r, mu), ground, steps);
        let sin = (1.0 - mu * mu).max(0.0).sqrt();
        let nu = cos_phi.mul_add(
            f32x8::splat((sin * sun_sin) as f32),
            f32x8::splat((mu * mu_s) as f32),
        );
        let mut l = Vec3x8::ZERO;
        for step in &profile.steps {
            let scattering = step.rayleigh + step.mie;
            gather.transfer += step.weight * scattering;
            let sun = sun_transmittance_x8(
                &lanes,
                sizes,
                transmittance,
                atm,
                step,
                nu.mul_add(f32x8::splat(step.distance as f32), r_mu_s),
            );
            l = sun.mul_add(Vec3x8::splat((step.weight * scattering).as_vec3()), l);
        }
        l = l * Vec3x8::splat_lanes(f32x8::splat((1.0 / (4.0 * PI)) as f32));
        if ground {
            let bottom = shell.bottom_radius_km;
            let mu_s_g = crate::simd::clamp_cosine(
                nu.mul_add(f32x8::splat(profile.end as f32), r_mu_s)
                    * f32x8::splat((1.0 / bottom) as f32),
            );
            let factor = smoothstep_x8(-alpha, alpha, mu_s_g) * max_zero(mu_s_g);
            let (u, v) = transmittance_uv_x8(&lanes, sizes, RadiusX8::splat(bottom), mu_s_g);
            let sun = bilinear_x8(transmittance, u, v) * Vec3x8::splat_lanes(factor);
            let seen = Vec3x8::splat(profile.transmittance.as_vec3()) * albedo;
            l = sun.mul_add(seen, l);
        }
        let sum = lane_sum(l);
        gather.second_order += sum / (ZENITH_BANDS * AZIMUTHS) as f64;
        if mu > 0.0 {
            gather.irradiance += sum * mu * solid_angle;
        }
    }
    gather.transfer /= ZENITH_BANDS as f64;
    gather
}

/// The sun's transmittance at the radius of `step` for the 8 sun cosines `r·mu_s` (the
/// numerator `r₀ mu_s₀ + t·nu`, divided here by the step's radius): `T(r_t, mu_s_t)` times the
/// visible fraction of the disc (twin of [`sun_visible_fraction`]).
#[inline(always)]
pub(super) fn sun_transmittance_x8(
    lanes: &ShellX8,
    sizes: &TableSizes,
    transmittance: &Table2,
    atm: &BandAtmosphere,
    step: &super::ray::ProfileStep,
    r_mu_s: f32x8,
) -> Vec3x8 {
    let mu_s = crate::simd::clamp_cosine(r_mu_s * f32x8::splat((1.0 / step.r) as f32));
    let sin_h = (atm.bottom_radius_km / step.r).min(1.0);
    let cos_h = -(1.0 - sin_h * sin_h).max(0.0).sqrt();
    let edge = (sin_h * atm.sun_angular_radius_rad) as f32;
    let fraction = smoothstep_x8(-edge, edge, mu_s - f32x8::splat(cos_h as f32));
    let (u, v) = transmittance_uv_x8(lanes, sizes, RadiusX8::splat(step.r), mu_s);
    bilinear_x8(transmittance, u, v) * Vec3x8::splat_lanes(fraction)
}

/// The sum of the 8 lanes of each channel, in f64.
fn lane_sum(l: Vec3x8) -> DVec3 {
    let sum = |x: f32x8| x.to_array().iter().map(|v| *v as f64).sum::<f64>();
    DVec3::new(sum(l.x), sum(l.y), sum(l.z))
}

/// The multiple-scattering and sky-irradiance tables: every texel's [`gather_texel_x8`],
/// finished ([`TexelGather::finish`]); rows (altitudes) in parallel.
pub fn build_multiple_scattering(
    atm: &BandAtmosphere,
    shell: &Shell,
    sizes: &TableSizes,
    transmittance: &Table2,
    steps: usize,
) -> (Table2, Table2) {
    let (width, height) = (sizes.irradiance_mu_s, sizes.irradiance_r);
    let mut psi = Table2::zeros(width, height);
    let mut irradiance = Table2::zeros(width, height);
    psi.data
        .par_chunks_mut(width * CHANNELS)
        .zip(irradiance.data.par_chunks_mut(width * CHANNELS))
        .enumerate()
        .for_each_init(RayProfile::default, |profile, (y, (psi_row, e_row))| {
            for x in 0..width {
                let u = (x as f64 + 0.5) / width as f64;
                let v = (y as f64 + 0.5) / height as f64;
                let (r, mu_s) = mapping::irradiance_r_mu_s(shell, sizes, u, v);
                let gather =
                    gather_texel_x8(atm, shell, sizes, transmittance, (r, mu_s), steps, profile);
                let (p, e) = gather.finish();
                let at = x * CHANNELS..(x + 1) * CHANNELS;
                psi_row[at.clone()].copy_from_slice(&p.as_vec3().to_array());
                e_row[at].copy_from_slice(&e.as_vec3().to_array());
            }
        });
    (psi, irradiance)
}

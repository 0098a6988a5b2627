//! The view-ray march of Hillaire's method (module doc of [`super`]): a scalar f64 oracle per
//! ray ([`Marcher::radiance`]) and its 8-lane twin, which shades a row of the direction table
//! ([`DirectionMarch::shade_row`]).

use super::luts::{sun_transmittance_x8, HillaireLuts};
use super::ray::RayProfile;
use crate::atmosphere::{rayleigh_phase, BandAtmosphere};
use crate::integrate::smoothstep;
use crate::mapping;
use crate::render::direction_table::{DirectionTable, DirectionTableSize, TableRowDirections};
use crate::simd::blend::smoothstep_x8;
use crate::simd::lanes::full::bilinear_x8;
use crate::simd::{clamp_cosine, irradiance_uv_x8, max_zero, transmittance_uv_x8};
use crate::simd::{RadiusX8, ShellX8, Vec3x8};
use glam::DVec3;
use std::f64::consts::PI;
use wide::f32x8;

/// Marches view rays through one atmosphere's [`HillaireLuts`].
pub struct Marcher<'a> {
    pub atmosphere: &'a BandAtmosphere,
    pub luts: &'a HillaireLuts,
    /// Steps per view ray.
    pub steps: usize,
    lanes: ShellX8,
}

impl<'a> Marcher<'a> {
    /// The marcher of `luts` (built for `atmosphere`) with the luts' view steps.
    pub fn new(atmosphere: &'a BandAtmosphere, luts: &'a HillaireLuts) -> Marcher<'a> {
        Marcher {
            atmosphere,
            luts,
            steps: luts.options.view_steps.max(1),
            lanes: ShellX8::new(&luts.shell),
        }
    }

    /// `(A, B)` along the ray from a camera at radius `r` (km) with view zenith cosine `mu`,
    /// sun zenith cosine `mu_s` and view–sun cosine `nu`, on the side `ground` (the ray ends on
    /// the ground, else at the top; a camera above the atmosphere is moved to where the ray
    /// enters it): `A = E_sun [Σ_i w_i (σ_R,i P_R(ν) T_sun,i + σ_s,i Ψ_ms,i) + T_end (albedo/π)
    /// (E_sun,ground + E_sky)]`, `B = E_sun Σ_i w_i σ_M,i T_sun,i` (the radiance is
    /// `A + B·P_M(ν)`), with [`RayProfile`]'s step weights `w_i`. Both 0 for a ray that
    /// misses the atmosphere. The scalar oracle of [`DirectionMarch::shade_row`].
    pub fn radiance(&self, r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool) -> (DVec3, DVec3) {
        let (atm, luts) = (self.atmosphere, self.luts);
        let mut profile = RayProfile::default();
        profile.fill(atm, &luts.shell, (r, mu), ground, self.steps);
        if profile.steps.is_empty() {
            return (DVec3::ZERO, DVec3::ZERO);
        }
        let p_r = rayleigh_phase(nu);
        let (mut a, mut b) = (DVec3::ZERO, DVec3::ZERO);
        for step in &profile.steps {
            let mu_s_t = mapping::clamp_cosine((r * mu_s + step.distance * nu) / step.r);
            let sun = luts.transmittance_to_sun(atm, step.r, mu_s_t);
            let psi = luts.multiple_scattering_at(step.r, mu_s_t);
            a += step.weight * (step.rayleigh * sun * p_r + (step.rayleigh + step.mie) * psi);
            b += step.weight * step.mie * sun;
        }
        if ground {
            let bottom = luts.shell.bottom_radius_km;
            let mu_s_g = mapping::clamp_cosine((r * mu_s + profile.end * nu) / bottom);
            let alpha = atm.sun_angular_radius_rad;
            let direct = luts.transmittance_to_top(bottom, mu_s_g)
                * (smoothstep(-alpha, alpha, mu_s_g) * mu_s_g.max(0.0));
            let light = direct + luts.sky_irradiance_at(bottom, mu_s_g);
            a += profile.transmittance * atm.ground_albedo * (1.0 / PI) * light;
        }
        (a * atm.solar_irradiance, b * atm.solar_irradiance)
    }

    /// The marcher of one camera position and sun, which shades direction-table rows.
    pub fn for_camera(&'a self, position: DVec3, sun: DVec3) -> DirectionMarch<'a> {
        let r = position.length();
        DirectionMarch {
            marcher: self,
            r,
            mu_s: mapping::clamp_cosine(position.dot(sun) / r),
            sun,
        }
    }

    /// The direction table of `size` for a camera at `position` (km) with the sun along `sun`
    /// (unit), every texel marched ([`DirectionTable::from_rows`]). The camera is lifted as
    /// the frames lift it ([`crate::render::shade::clamp_camera`]).
    pub fn direction_table(
        &self,
        position: DVec3,
        sun: DVec3,
        size: DirectionTableSize,
    ) -> DirectionTable {
        let shell = &self.luts.shell;
        let position = crate::render::shade::clamp_camera(shell, position);
        let march = self.for_camera(position, sun);
        DirectionTable::from_rows(shell, position, sun, size, |row, out| {
            march.shade_row(row, out)
        })
    }
}

/// A [`Marcher`] for one camera position and sun.
pub struct DirectionMarch<'a> {
    marcher: &'a Marcher<'a>,
    /// The camera's radius (km), sun zenith cosine and the sun's direction.
    r: f64,
    mu_s: f64,
    sun: DVec3,
}

impl DirectionMarch<'_> {
    /// Shades one direction-table row into `out` (one texel per column,
    /// `[A_r, A_g, A_b, B_r, B_g, B_b, 0, 0]`): the lane twin of [`Marcher::radiance`] for the
    /// row's directions, 8 columns per lane vector, all sharing the row's radial profile (one
    /// zenith cosine); the last vector repeats the last column in its unused lanes.
    pub fn shade_row(&self, row: &TableRowDirections, out: &mut [f32x8]) {
        let m = self.marcher;
        let (atm, luts) = (m.atmosphere, m.luts);
        let mut profile = RayProfile::default();
        profile.fill(atm, &luts.shell, (self.r, row.mu), row.ground, m.steps);
        if profile.steps.is_empty() {
            out.fill(f32x8::ZERO);
            return;
        }
        let last = row.directions.len() - 1;
        let r_mu_s = f32x8::splat((self.r * self.mu_s) as f32);
        let solar = Vec3x8::splat(atm.solar_irradiance.as_vec3());
        for (chunk_index, texels) in out.chunks_mut(8).enumerate() {
            let nu: [f32; 8] = std::array::from_fn(|lane| {
                let col = (chunk_index * 8 + lane).min(last);
                row.directions[col].dot(self.sun).clamp(-1.0, 1.0) as f32
            });
            let nu = f32x8::from(nu);
            let p_r = f32x8::splat((3.0 / (16.0 * PI)) as f32) * nu.mul_add(nu, f32x8::ONE);
            let (mut a, mut b) = (Vec3x8::ZERO, Vec3x8::ZERO);
            for step in &profile.steps {
                let r_mu_s_t = nu.mul_add(f32x8::splat(step.distance as f32), r_mu_s);
                let sun = sun_transmittance_x8(
                    &m.lanes,
                    &luts.sizes,
                    luts.transmittance.transmittance(),
                    atm,
                    step,
                    r_mu_s_t,
                );
                let mu_s_t = clamp_cosine(r_mu_s_t * f32x8::splat((1.0 / step.r) as f32));
                let (u, v) =
                    irradiance_uv_x8(&m.lanes, &luts.sizes, f32x8::splat(step.r as f32), mu_s_t);
                let psi = bilinear_x8(&luts.multiple_scattering, u, v);
                let w = step.weight;
                let single = Vec3x8::splat((w * step.rayleigh).as_vec3());
                let multiple = Vec3x8::splat((w * (step.rayleigh + step.mie)).as_vec3());
                a = (sun * single).mul_add(Vec3x8::splat_lanes(p_r), a);
                a = psi.mul_add(multiple, a);
                b = sun.mul_add(Vec3x8::splat((w * step.mie).as_vec3()), b);
            }
            if row.ground {
                a = a + self.ground_x8(&profile, nu);
            }
            let (a, b) = (a * solar, b * solar);
            let a = a.to_array().map(|c| c.to_array());
            let b = b.to_array().map(|c| c.to_array());
            for (lane, texel) in texels.iter_mut().enumerate() {
                *texel = f32x8::from([
                    a[0][lane], a[1][lane], a[2][lane], b[0][lane], b[1][lane], b[2][lane], 0.0,
                    0.0,
                ]);
            }
        }
    }

    /// The Lambertian ground at the end of the row's rays for the 8 view–sun cosines `nu`,
    /// seen through the air, per unit sunlight: `T_end (albedo/π)(E_sun,ground + E_sky)`.
    fn ground_x8(&self, profile: &RayProfile, nu: f32x8) -> Vec3x8 {
        let m = self.marcher;
        let (atm, luts) = (m.atmosphere, m.luts);
        let bottom = luts.shell.bottom_radius_km;
        let mu_s_g = clamp_cosine(
            nu.mul_add(
                f32x8::splat(profile.end as f32),
                f32x8::splat((self.r * self.mu_s) as f32),
            ) * f32x8::splat((1.0 / bottom) as f32),
        );
        let alpha = atm.sun_angular_radius_rad as f32;
        let factor = smoothstep_x8(-alpha, alpha, mu_s_g) * max_zero(mu_s_g);
        let (u, v) = transmittance_uv_x8(&m.lanes, &luts.sizes, RadiusX8::splat(bottom), mu_s_g);
        let direct =
            bilinear_x8(luts.transmittance.transmittance(), u, v) * Vec3x8::splat_lanes(factor);
        let (u, v) = irradiance_uv_x8(&m.lanes, &luts.sizes, f32x8::splat(bottom as f32), mu_s_g);
        let sky = bilinear_x8(&luts.sky_irradiance, u, v);
        let seen = (profile.transmittance * atm.ground_albedo * (1.0 / PI)).as_vec3();
        (direct + sky) * Vec3x8::splat(seen)
    }
}

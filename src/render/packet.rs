//! Shading 8 pixel rays at once in `f32x8` lanes (structure of arrays): the SIMD twin of
//! [`super::shade::Scene::sky_and_sun_radiance`] for rays that do not meet the ground. The
//! scalar path stays the oracle (`tests/render_views.rs` compares them per pixel).

use super::shade::Scene;
use crate::simd::gather::{sample_scattering_table_x8, transmittance_to_top_x8};
use crate::simd::mapping::{ray_intersects_ground_x8, scattering_coord_x8};
use crate::simd::{clamp_cosine, safe_sqrt, ShellX8};
use glam::DVec3;
use std::f32::consts::PI;
use wide::{f32x8, CmpGe, CmpGt, CmpLt};

/// Per-frame constants of packet shading.
pub struct PacketScene<'a> {
    pub scene: &'a Scene<'a>,
    pub shell: ShellX8,
    /// `3/(16π)`.
    rayleigh_k: f32x8,
    /// `3/(8π)·(1 − g²)/(2 + g²)`, `1 + g²`, `−2g`.
    mie_k: f32x8,
    mie_1g2: f32x8,
    mie_m2g: f32x8,
    /// `cos α` of the sun's angular radius α, `1/α²`, and the disc radiance
    /// `E_sun / (π α² (1 − u/3))` per band.
    cos_sun_radius: f32x8,
    inv_alpha_sq: f32x8,
    sun_radiance: [f32x8; 3],
}

/// Limb-darkening coefficient u of the sun disc (as [`Scene::sun_disc_radiance`]).
const LIMB_U: f32 = 0.6;

impl<'a> PacketScene<'a> {
    pub fn new(scene: &'a Scene<'a>) -> PacketScene<'a> {
        let atm = scene.atmosphere;
        let g = atm.mie_phase_g as f32;
        let alpha = atm.sun_angular_radius_rad;
        let disc = atm.solar_irradiance
            / (std::f64::consts::PI * alpha * alpha)
            / (1.0 - LIMB_U as f64 / 3.0);
        PacketScene {
            scene,
            shell: ShellX8::new(&scene.tables.shell),
            rayleigh_k: f32x8::splat(3.0 / (16.0 * PI)),
            mie_k: f32x8::splat(3.0 / (8.0 * PI) * (1.0 - g * g) / (2.0 + g * g)),
            mie_1g2: f32x8::splat(1.0 + g * g),
            mie_m2g: f32x8::splat(-2.0 * g),
            cos_sun_radius: f32x8::splat(alpha.cos() as f32),
            inv_alpha_sq: f32x8::splat((1.0 / (alpha * alpha)) as f32),
            sun_radiance: disc.to_array().map(|e| f32x8::splat(e as f32)),
        }
    }

    /// Sky radiance (phase functions applied) plus, if `with_sun_disc`, the attenuated sun
    /// disc, for 8 rays from `camera` (km) with directions `dir` (unit, SoA), none of which
    /// meets the ground. Twin of [`Scene::sky_and_sun_radiance`]: a camera above the top is
    /// moved per lane to where its ray enters the atmosphere
    /// (`d = −r·mu − sqrt(r²mu² − r² + top²)`, `mu' = (r·mu + d)/top`,
    /// `mu_s' = (r·mu_s + d·nu)/top`); lanes that miss it get 0 sky and transmittance 1. The
    /// disc uses `θ² ≈ 2(1 − cos θ)` (relative error θ²/12 < 2e-6 inside the disc).
    pub fn sky_and_sun_radiance(
        &self,
        camera: DVec3,
        dir: [f32x8; 3],
        sun: DVec3,
        with_sun_disc: bool,
    ) -> [f32x8; 3] {
        let tables = self.scene.tables;
        let sizes = &tables.sizes;
        let r0 = camera.length();
        let cam = (camera / r0).as_vec3();
        let r0_x8 = f32x8::splat(r0 as f32);
        let mu0 = dir[0].mul_add(
            f32x8::splat(cam.x),
            dir[1].mul_add(f32x8::splat(cam.y), dir[2] * f32x8::splat(cam.z)),
        );
        let s = sun.as_vec3();
        let nu = clamp_cosine(dir[0].mul_add(
            f32x8::splat(s.x),
            dir[1].mul_add(f32x8::splat(s.y), dir[2] * f32x8::splat(s.z)),
        ));
        let mu_s0 = f32x8::splat((camera.dot(sun) / r0) as f32);
        let top = self.shell.top;
        let (r, mu, mu_s, inside) = if r0 <= tables.shell.top_radius_km {
            (
                r0_x8,
                clamp_cosine(mu0),
                clamp_cosine(mu_s0),
                f32x8::splat(-1.0).cmp_lt(f32x8::ZERO),
            )
        } else {
            let r_mu = r0_x8 * mu0;
            let discriminant = r_mu.mul_add(r_mu, (top - r0_x8) * (top + r0_x8));
            let d = -r_mu - safe_sqrt(discriminant);
            let hit = discriminant.cmp_ge(f32x8::ZERO) & d.cmp_gt(f32x8::ZERO);
            let inv_top = f32x8::splat(1.0) / top;
            (
                top,
                clamp_cosine((r_mu + d) * inv_top),
                clamp_cosine(r0_x8.mul_add(mu_s0, d * nu) * inv_top),
                hit,
            )
        };
        let ground = ray_intersects_ground_x8(&self.shell, r, mu);
        let t = transmittance_to_top_x8(&self.shell, sizes, &tables.transmittance, r, mu);
        let coord = scattering_coord_x8(&self.shell, sizes, r, mu, mu_s, nu, ground);
        let scattering = sample_scattering_table_x8(&tables.scattering, &coord);
        let mie = sample_scattering_table_x8(&tables.single_mie_scattering, &coord);
        let one = f32x8::splat(1.0);
        let one_plus_nu2 = nu.mul_add(nu, one);
        let p_r = self.rayleigh_k * one_plus_nu2;
        let denom = self
            .mie_m2g
            .mul_add(nu, self.mie_1g2)
            .max(f32x8::splat(1e-20));
        let p_m = self.mie_k * one_plus_nu2 / (denom * denom.sqrt());
        // Outside the disc (or sun-free tile) the disc term is zero.
        let disc = if with_sun_disc {
            let x2 = (f32x8::splat(2.0) * (one - nu) * self.inv_alpha_sq).min(one);
            let darkening = one - f32x8::splat(LIMB_U) * (one - safe_sqrt(one - x2));
            nu.cmp_gt(self.cos_sun_radius).blend(darkening, f32x8::ZERO)
        } else {
            f32x8::ZERO
        };
        let mut out = [f32x8::ZERO; 3];
        for c in 0..3 {
            let sky = scattering[c].mul_add(p_r, mie[c] * p_m);
            // No transmittance for lanes whose ray meets the ground (none should here).
            let transmittance = ground.blend(f32x8::ZERO, t[c]);
            let with_disc = (transmittance * self.sun_radiance[c]).mul_add(disc, sky);
            // Lanes that miss the atmosphere see the sun unattenuated.
            let outside = self.sun_radiance[c] * disc;
            out[c] = inside.blend(with_disc, outside);
        }
        out
    }
}

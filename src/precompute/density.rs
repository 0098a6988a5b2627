//! The scattering-density stage, restructured (docs/ARCHITECTURE.md, § Precomputation, the
//! gather-once scattering density): for a fixed (r, mu_s) the
//! radiance arriving from every direction of the quadrature sphere is gathered once; every
//! (mu, nu) texel of that slice is then a phase-weighted sum over the same samples,
//! `J_j = β_R Σ_k P_R(v_j·ω_k) L_k dω_k + β_M Σ_k P_M(v_j·ω_k) L_k dω_k`, evaluated eight
//! directions at a time in f32x8 lanes. This replaces one 4D look-up per (texel, direction)
//! with one per (r, mu_s, direction).

use std::f32::consts::PI as PI32;
use wide::f32x8;

/// The gathered incoming radiance over the sphere for one (r, mu_s), structure of arrays,
/// padded to a multiple of 8 with zero radiance. `l_*` hold `L_k · dω_k` per band.
#[derive(Default)]
pub struct SphereSamples {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    pub l_r: Vec<f32>,
    pub l_g: Vec<f32>,
    pub l_b: Vec<f32>,
}

impl SphereSamples {
    pub fn clear(&mut self) {
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.l_r,
            &mut self.l_g,
            &mut self.l_b,
        ] {
            v.clear();
        }
    }

    pub fn push(&mut self, direction: [f64; 3], weighted_radiance: [f64; 3]) {
        self.x.push(direction[0] as f32);
        self.y.push(direction[1] as f32);
        self.z.push(direction[2] as f32);
        self.l_r.push(weighted_radiance[0] as f32);
        self.l_g.push(weighted_radiance[1] as f32);
        self.l_b.push(weighted_radiance[2] as f32);
    }

    /// Pads with zero-radiance samples to a multiple of 8 lanes.
    pub fn pad(&mut self) {
        while self.x.len() % 8 != 0 {
            self.push([0.0, 0.0, 1.0], [0.0; 3]);
        }
    }
}

/// Phase-weighted sums for one view direction `v`:
/// returns `(Σ_k P_R(v·ω_k) L_k dω_k, Σ_k P_M(v·ω_k) L_k dω_k)` per band, where
/// `P_R(c) = 3/(16π)(1 + c²)` and `P_M(c) = 3/(8π)(1 − g²)/(2 + g²)(1 + c²)/(1 + g² − 2gc)^{3/2}`.
/// `with_rayleigh`/`with_mie` skip a constituent the atmosphere does not have.
pub fn phase_weighted_sums(
    samples: &SphereSamples,
    v: [f64; 3],
    g: f64,
    with_rayleigh: bool,
    with_mie: bool,
) -> ([f64; 3], [f64; 3]) {
    debug_assert_eq!(samples.x.len() % 8, 0);
    let vx = f32x8::splat(v[0] as f32);
    let vy = f32x8::splat(v[1] as f32);
    let vz = f32x8::splat(v[2] as f32);
    let g = g as f32;
    let one = f32x8::splat(1.0);
    let mie_k = f32x8::splat(3.0 / (8.0 * PI32) * (1.0 - g * g) / (2.0 + g * g));
    let ray_k = f32x8::splat(3.0 / (16.0 * PI32));
    let g_sq1 = f32x8::splat(1.0 + g * g);
    let minus_2g = f32x8::splat(-2.0 * g);
    let tiny = f32x8::splat(1e-20);
    let mut ray = [f32x8::ZERO; 3];
    let mut mie = [f32x8::ZERO; 3];
    let lanes = |s: &[f32], i: usize| -> f32x8 {
        let a: [f32; 8] = s[i..i + 8].try_into().expect("8 lanes");
        f32x8::from(a)
    };
    for i in (0..samples.x.len()).step_by(8) {
        let c = lanes(&samples.x, i).mul_add(
            vx,
            lanes(&samples.y, i).mul_add(vy, lanes(&samples.z, i) * vz),
        );
        let one_plus_c2 = c.mul_add(c, one);
        let l = [
            lanes(&samples.l_r, i),
            lanes(&samples.l_g, i),
            lanes(&samples.l_b, i),
        ];
        if with_rayleigh {
            let p = ray_k * one_plus_c2;
            for b in 0..3 {
                ray[b] = p.mul_add(l[b], ray[b]);
            }
        }
        if with_mie {
            let denom = minus_2g.mul_add(c, g_sq1).max(tiny);
            let p = mie_k * one_plus_c2 / (denom * denom.sqrt());
            for b in 0..3 {
                mie[b] = p.mul_add(l[b], mie[b]);
            }
        }
    }
    let sum = |x: f32x8| x.to_array().iter().map(|v| *v as f64).sum::<f64>();
    (
        [sum(ray[0]), sum(ray[1]), sum(ray[2])],
        [sum(mie[0]), sum(mie[1]), sum(mie[2])],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase};

    #[test]
    fn simd_sums_match_scalar_phase_functions() {
        let mut s = SphereSamples::default();
        let mut expect_r = [0.0f64; 3];
        let mut expect_m = [0.0f64; 3];
        let v = [0.6, 0.0, 0.8];
        let g = 0.8;
        for k in 0..37 {
            let t = k as f64 * 0.37;
            let d = [
                t.cos() * 0.6,
                t.sin() * 0.6,
                0.8f64 * (k as f64 * 0.1).cos(),
            ];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let d = [d[0] / n, d[1] / n, d[2] / n];
            let l = [1.0 + k as f64, 2.0, 0.5 * k as f64];
            s.push(d, l);
            let c = d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
            for b in 0..3 {
                expect_r[b] += rayleigh_phase(c) * l[b];
                expect_m[b] += cornette_shanks_phase(g, c) * l[b];
            }
        }
        s.pad();
        let (r, m) = phase_weighted_sums(&s, v, g, true, true);
        for b in 0..3 {
            assert!((r[b] - expect_r[b]).abs() < 1e-5 * expect_r[b].abs().max(1.0));
            assert!((m[b] - expect_m[b]).abs() < 1e-5 * expect_m[b].abs().max(1.0));
        }
    }
}

//! The scattering-density stage, restructured (docs/ARCHITECTURE.md, § Precomputation, the
//! gather-once scattering density): for a fixed (r, mu_s) the
//! radiance arriving from every direction of the quadrature sphere is gathered once; every
//! (mu, nu) texel of that slice is then a phase-weighted sum over the same samples,
//! `J_j = β_R Σ_k P_R(v_j·ω_k) L_k dω_k + β_M Σ_k P_M(v_j·ω_k) L_k dω_k`, evaluated eight
//! directions at a time in f32x8 lanes (the Rayleigh sums from the sphere's moments). This replaces one 4D look-up per (texel, direction)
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

/// The phase-weighted sums of one gathered sphere for any view direction `v`:
/// `(Σ_k P_R(v·ω_k) L_k dω_k, Σ_k P_M(v·ω_k) L_k dω_k)` per band, where
/// `P_R(c) = 3/(16π)(1 + c²)` and `P_M(c) = 3/(8π)(1 − g²)/(2 + g²)(1 + c²)/(1 + g² − 2gc)^{3/2}`.
///
/// `P_R` is a quadratic in `c = v·ω`, so its sum is exactly `3/(16π)(S + vᵀ M v)` with the
/// moments `S = Σ L_k dω_k` and `M = Σ L_k dω_k ω_k ω_kᵀ`, taken once per sphere; the Mie sum
/// runs over the samples, eight at a time in f32 lanes.
pub struct PhaseSums {
    /// Per band: `S, M_xx, M_yy, M_zz, M_xy, M_xz, M_yz`.
    rayleigh_moments: Option<[[f64; 7]; 3]>,
    mie_phase_g: f64,
    with_mie: bool,
}

impl PhaseSums {
    /// The sums of `samples` (padded, [`SphereSamples::pad`]) for a Mie phase of asymmetry
    /// `g`; `with_rayleigh`/`with_mie` skip a constituent the atmosphere does not have.
    pub fn new(samples: &SphereSamples, g: f64, with_rayleigh: bool, with_mie: bool) -> PhaseSums {
        let rayleigh_moments = with_rayleigh.then(|| {
            let mut m = [[0.0f64; 7]; 3];
            for k in 0..samples.x.len() {
                let (x, y, z) = (
                    samples.x[k] as f64,
                    samples.y[k] as f64,
                    samples.z[k] as f64,
                );
                let terms = [1.0, x * x, y * y, z * z, x * y, x * z, y * z];
                for (band, l) in [&samples.l_r, &samples.l_g, &samples.l_b]
                    .iter()
                    .enumerate()
                {
                    let l = l[k] as f64;
                    for (acc, t) in m[band].iter_mut().zip(terms) {
                        *acc += l * t;
                    }
                }
            }
            m
        });
        PhaseSums {
            rayleigh_moments,
            mie_phase_g: g,
            with_mie,
        }
    }

    /// The (Rayleigh, Mie) sums for view direction `v` (unit vector) over `samples`, the
    /// sphere [`PhaseSums::new`] was given.
    pub fn at(&self, samples: &SphereSamples, v: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        let mut out = Vec::with_capacity(1);
        self.at_each(samples, &[v], &mut out);
        out[0]
    }

    /// [`PhaseSums::at`] of every view direction of `views`, into `out` (cleared first); the
    /// Mie sums run two views per pass over the samples, each with the operations of one.
    pub fn at_each(
        &self,
        samples: &SphereSamples,
        views: &[[f64; 3]],
        out: &mut Vec<([f64; 3], [f64; 3])>,
    ) {
        out.clear();
        for v in views {
            let ray = self.rayleigh_moments.map_or([0.0; 3], |m| {
                let [x, y, z] = *v;
                let quadric = |m: &[f64; 7]| {
                    m[0] + x * x * m[1]
                        + y * y * m[2]
                        + z * z * m[3]
                        + 2.0 * (x * y * m[4] + x * z * m[5] + y * z * m[6])
                };
                let k = 3.0 / (16.0 * std::f64::consts::PI);
                [k * quadric(&m[0]), k * quadric(&m[1]), k * quadric(&m[2])]
            });
            out.push((ray, [0.0; 3]));
        }
        if !self.with_mie {
            return;
        }
        let g = self.mie_phase_g;
        let mut pairs = views.chunks_exact(2);
        let mut k = 0;
        for pair in &mut pairs {
            let mie = mie_weighted_sums(samples, [pair[0], pair[1]], g);
            out[k].1 = mie[0];
            out[k + 1].1 = mie[1];
            k += 2;
        }
        if let [v] = pairs.remainder() {
            out[k].1 = mie_weighted_sums(samples, [*v], g)[0];
        }
    }
}

/// The 8-lane groups of a padded sample array.
fn chunks(s: &[f32]) -> impl Iterator<Item = f32x8> + '_ {
    s.chunks_exact(8)
        .map(|c| f32x8::from(<[f32; 8]>::try_from(c).expect("8 lanes")))
}

/// `Σ_k P_M(v·ω_k) L_k dω_k` per band over the padded samples for each of `N` view
/// directions, in f32 lanes (correctly rounded square root and division, so that the tables
/// do not depend on the CPU); the samples are loaded once for all `N`.
#[inline(always)]
fn mie_weighted_sums<const N: usize>(
    samples: &SphereSamples,
    views: [[f64; 3]; N],
    g: f64,
) -> [[f64; 3]; N] {
    debug_assert_eq!(samples.x.len() % 8, 0);
    let vx = views.map(|v| f32x8::splat(v[0] as f32));
    let vy = views.map(|v| f32x8::splat(v[1] as f32));
    let vz = views.map(|v| f32x8::splat(v[2] as f32));
    let g = g as f32;
    let one = f32x8::splat(1.0);
    let mie_k = f32x8::splat(3.0 / (8.0 * PI32) * (1.0 - g * g) / (2.0 + g * g));
    let g_sq1 = f32x8::splat(1.0 + g * g);
    let minus_2g = f32x8::splat(-2.0 * g);
    let tiny = f32x8::splat(1e-20);
    let mut mie = [[f32x8::ZERO; 3]; N];
    for (((((x, y), z), l_r), l_g), l_b) in chunks(&samples.x)
        .zip(chunks(&samples.y))
        .zip(chunks(&samples.z))
        .zip(chunks(&samples.l_r))
        .zip(chunks(&samples.l_g))
        .zip(chunks(&samples.l_b))
    {
        for n in 0..N {
            let c = x.mul_add(vx[n], y.mul_add(vy[n], z * vz[n]));
            let denom = minus_2g.mul_add(c, g_sq1).max(tiny);
            let p = mie_k * c.mul_add(c, one) / (denom * denom.sqrt());
            mie[n][0] = p.mul_add(l_r, mie[n][0]);
            mie[n][1] = p.mul_add(l_g, mie[n][1]);
            mie[n][2] = p.mul_add(l_b, mie[n][2]);
        }
    }
    let sum = |x: f32x8| x.to_array().iter().map(|v| *v as f64).sum::<f64>();
    mie.map(|m| m.map(sum))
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
        let (r, m) = PhaseSums::new(&s, g, true, true).at(&s, v);
        for b in 0..3 {
            assert!((r[b] - expect_r[b]).abs() < 1e-5 * expect_r[b].abs().max(1.0));
            assert!((m[b] - expect_m[b]).abs() < 1e-5 * expect_m[b].abs().max(1.0));
        }
    }
}

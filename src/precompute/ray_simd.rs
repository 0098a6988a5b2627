//! Four-lane f64 kernels of the ray-integral stages ([`super::ray_integrals`]): the table
//! coordinates that differ for every (texel, sample) pair, evaluated for four texels at once.
//! Each kernel reproduces a scalar function of [`crate::mapping`] / [`crate::integrate`]
//! operation by operation (only divisions by per-sample constants become multiplications by
//! their reciprocal), so the results agree with the scalar code to a few ulps in f64.

use crate::atmosphere::BandAtmosphere;
use crate::mapping::Shell;
use wide::f64x4;

/// Four consecutive values of a slice as lanes.
#[inline(always)]
pub(crate) fn lanes(s: &[f64], i: usize) -> f64x4 {
    let a: [f64; 4] = s[i..i + 4].try_into().expect("4 lanes");
    f64x4::from(a)
}

/// Linear taps on a texel axis for four lanes: `i0 = ⌊x⌋` (as an exact f64 integer) and
/// `f = x − i0` for the texel position `x = clamp(u·n − 0.5, 0, n − 1)`, as
/// [`crate::tables::axis`] computes them; `i1 = min(i0 + 1, n − 1)` is left to the caller.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Taps4 {
    pub i0: [f64; 4],
    pub f: [f64; 4],
}

/// Position of texture coordinate `texcoord(x, n) = 0.5/n + x·(1 − 1/n)` on an axis of `n`
/// texels, split into taps: `x_t = clamp(texcoord·n − 0.5, 0, n − 1)`.
#[derive(Clone, Copy, Debug)]
struct UnitAxis {
    half_over_n: f64x4,
    scale: f64x4,
    n: f64x4,
    last: f64x4,
}

impl UnitAxis {
    /// `n_texcoord` is the size of [`crate::mapping::texcoord_from_unit_range`], `n_axis` that
    /// of [`crate::tables::axis`] (the same for a consistent table).
    fn new(n_texcoord: usize, n_axis: usize) -> UnitAxis {
        let n = n_texcoord as f64;
        UnitAxis {
            half_over_n: f64x4::splat(0.5 / n),
            scale: f64x4::splat(1.0 - 1.0 / n),
            n: f64x4::splat(n_axis as f64),
            last: f64x4::splat((n_axis - 1) as f64),
        }
    }

    /// Taps of the unit-range values `x` (already clamped to [0, 1]).
    #[inline(always)]
    fn taps(&self, x: f64x4) -> Taps4 {
        let zero = f64x4::ZERO;
        let u = self.half_over_n + x * self.scale;
        let pos = (u * self.n - f64x4::splat(0.5)).fast_max(zero).fast_min(self.last);
        let i0 = pos.floor();
        Taps4 {
            i0: i0.to_array(),
            f: (pos - i0).to_array(),
        }
    }
}

/// The mu_s axis of the scattering table ([`crate::mapping::scattering_u_mu_s`] followed by
/// [`crate::tables::axis`]): with `d = max(−b·mu_s + sqrt(max(b²(mu_s² − 1) + t², 0)), 0)`
/// the distance to the top from the ground, `a = (d − d_min)/(d_max − d_min)`,
/// `x = clamp(max(1 − a/A, 0)/(1 + a), 0, 1)`, then the texel taps of `texcoord(x, n)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MuSAxis {
    minus_bottom: f64x4,
    bottom_sq: f64x4,
    top_sq: f64x4,
    d_min: f64x4,
    inv_range: f64x4,
    inv_big_a: f64x4,
    axis: UnitAxis,
}

impl MuSAxis {
    pub fn new(shell: &Shell, n_mu_s: usize) -> MuSAxis {
        let (b, t) = (shell.bottom_radius_km, shell.top_radius_km);
        let d_min = t - b;
        MuSAxis {
            minus_bottom: f64x4::splat(-b),
            bottom_sq: f64x4::splat(b * b),
            top_sq: f64x4::splat(t * t),
            d_min: f64x4::splat(d_min),
            inv_range: f64x4::splat(1.0 / (shell.horizon_distance_km - d_min)),
            inv_big_a: f64x4::splat(1.0 / shell.mu_s_min_unit_distance),
            axis: UnitAxis::new(n_mu_s, n_mu_s),
        }
    }

    /// Taps of four sun zenith cosines, already clamped to [−1, 1].
    #[inline(always)]
    pub fn taps(&self, mu_s: f64x4) -> Taps4 {
        let (zero, one) = (f64x4::ZERO, f64x4::ONE);
        let discriminant = self.bottom_sq * (mu_s * mu_s - one) + self.top_sq;
        let d = (self.minus_bottom * mu_s + discriminant.fast_max(zero).sqrt()).fast_max(zero);
        let a = (d - self.d_min) * self.inv_range;
        let x = ((one - a * self.inv_big_a).fast_max(zero) / (one + a))
            .fast_max(zero)
            .fast_min(one);
        self.axis.taps(x)
    }
}

/// Transmittance to the sun at a fixed radius r (Bruneton's `GetTransmittanceToSun`) for four
/// sun zenith cosines mu_s: the u taps of the transmittance table
/// ([`crate::mapping::transmittance_uv`]: `d = max(−r·mu_s + sqrt(max(r²(mu_s² − 1) + t², 0)), 0)`,
/// `x = clamp((d − d_min)/(d_max − d_min), 0, 1)` with `d_min = t − r`, `d_max = rho + H`) and
/// the visible fraction of the sun disc ([`crate::integrate::sun_visible_fraction`]:
/// `smoothstep(−e, e, mu_s − cos θ_h)`, `e = sin θ_h·α`). The v taps depend on r only and are
/// the caller's.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SunAtRadius {
    minus_r: f64x4,
    r_sq: f64x4,
    top_sq: f64x4,
    d_min: f64x4,
    inv_range: f64x4,
    cos_theta_h: f64x4,
    edge: f64x4,
    inv_two_edge: f64x4,
    axis: UnitAxis,
}

impl SunAtRadius {
    /// `r` must already be clamped to [bottom, top]. `n_u_texcoord`/`n_u_axis`: the u size of
    /// the transmittance mapping and of the table.
    pub fn new(
        atm: &BandAtmosphere,
        shell: &Shell,
        n_u_texcoord: usize,
        n_u_axis: usize,
        r: f64,
    ) -> SunAtRadius {
        let (b, t, h) = (shell.bottom_radius_km, shell.top_radius_km, shell.horizon_distance_km);
        let rho = crate::mapping::safe_sqrt(r * r - b * b);
        let d_min = t - r;
        let range = (rho + h) - d_min;
        let sin_theta_h = (atm.bottom_radius_km / r).min(1.0);
        let cos_theta_h = -crate::mapping::safe_sqrt(1.0 - sin_theta_h * sin_theta_h);
        let edge = sin_theta_h * atm.sun_angular_radius_rad;
        SunAtRadius {
            minus_r: f64x4::splat(-r),
            r_sq: f64x4::splat(r * r),
            top_sq: f64x4::splat(t * t),
            d_min: f64x4::splat(d_min),
            // A degenerate range maps to x = 0, as `normalise` does.
            inv_range: f64x4::splat(if range > 0.0 { 1.0 / range } else { 0.0 }),
            cos_theta_h: f64x4::splat(cos_theta_h),
            edge: f64x4::splat(edge),
            // Infinite for a point sun: the clamps below then give the step function that
            // `smoothstep` gives for a zero-width edge (NaN at the step → 0).
            inv_two_edge: f64x4::splat(1.0 / (edge + edge)),
            axis: UnitAxis::new(n_u_texcoord, n_u_axis),
        }
    }

    /// The sun-disc fraction alone (all zero: the sun is below the horizon in every lane).
    #[inline(always)]
    pub fn fraction(&self, mu_s: f64x4) -> f64x4 {
        let (zero, one) = (f64x4::ZERO, f64x4::ONE);
        let t = (((mu_s - self.cos_theta_h) + self.edge) * self.inv_two_edge)
            .fast_max(zero)
            .fast_min(one);
        t * t * (f64x4::splat(3.0) - f64x4::splat(2.0) * t)
    }

    /// The u taps of four sun zenith cosines, already clamped to [−1, 1].
    #[inline(always)]
    pub fn taps(&self, mu_s: f64x4) -> Taps4 {
        let (zero, one) = (f64x4::ZERO, f64x4::ONE);
        let discriminant = self.r_sq * (mu_s * mu_s - one) + self.top_sq;
        let d = (self.minus_r * mu_s + discriminant.fast_max(zero).sqrt()).fast_max(zero);
        let x = ((d - self.d_min) * self.inv_range).fast_max(zero).fast_min(one);
        self.axis.taps(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::Atmosphere;
    use crate::integrate::sun_visible_fraction;
    use crate::mapping::{self, TableSizes};
    use crate::tables::{axis, AxisTaps};

    fn close(got: (f64, f64), want: AxisTaps, what: &str) {
        // Equal taps, or the two sides of a node (i0 + f the same position).
        let (i0, f) = got;
        let pos_got = i0 + f;
        let pos_want = want.i0 as f64 + want.f;
        assert!((pos_got - pos_want).abs() < 1e-9, "{what}: {got:?} vs {want:?}");
        if i0 as usize == want.i0 {
            assert!((f - want.f).abs() < 1e-9, "{what}: {got:?} vs {want:?}");
        }
    }

    /// The lanes equal the scalar mappings they replace, over the whole range of mu_s and r.
    #[test]
    fn kernels_equal_the_scalar_mappings() {
        let atm = Atmosphere::preset("earth").unwrap().rgb();
        let shell = Shell::of(&atm);
        let sizes = TableSizes::default();
        let mu_s_axis = MuSAxis::new(&shell, sizes.scattering_mu_s);
        let n = 4001;
        let mu: Vec<f64> = (0..n + 3)
            .map(|i| (-1.0 + 2.0 * i as f64 / (n - 1) as f64).min(1.0))
            .collect();
        for r in [shell.bottom_radius_km, 6361.3, 6390.0, shell.top_radius_km] {
            let sun = SunAtRadius::new(
                &atm,
                &shell,
                sizes.transmittance_mu,
                sizes.transmittance_mu,
                r,
            );
            for i in (0..n).step_by(4) {
                let m = lanes(&mu, i);
                let taps = mu_s_axis.taps(m);
                let u_taps = sun.taps(m);
                let frac = sun.fraction(m).to_array();
                for l in 0..4 {
                    let mu_s = mu[i + l];
                    let want = axis(
                        mapping::scattering_u_mu_s(&shell, &sizes, mu_s),
                        sizes.scattering_mu_s,
                    );
                    close((taps.i0[l], taps.f[l]), want, "mu_s axis");
                    let (u, _) = mapping::transmittance_uv(&shell, &sizes, r, mu_s);
                    close(
                        (u_taps.i0[l], u_taps.f[l]),
                        axis(u, sizes.transmittance_mu),
                        "transmittance u",
                    );
                    let want = sun_visible_fraction(&atm, r, mu_s);
                    assert!((frac[l] - want).abs() < 1e-12, "{r} {mu_s}: {} vs {want}", frac[l]);
                }
            }
        }
    }
}

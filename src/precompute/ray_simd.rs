//! Four-lane f64 kernels of the ray-integral stages ([`super::ray_integrals`]): the table taps
//! that differ for every (texel, sample) pair, for four texels at once.
//!
//! Each kernel repeats the scalar functions of [`crate::mapping`], [`crate::tables`] and
//! [`crate::integrate`] it replaces operation by operation (the same operations in the same
//! order, divisions included), so its lanes are bit for bit what the scalar code gives. That
//! matters: near the terminator the density and the transmittance can change by many orders
//! of magnitude from one texel to the next, and an interpolation weight off by one ulp there
//! changes the result far more than f32 rounding does.

use crate::atmosphere::BandAtmosphere;
use crate::mapping::{safe_sqrt, Shell};
use wide::f64x4;

/// Four consecutive values of a slice as lanes.
#[inline(always)]
pub(crate) fn lanes(s: &[f64], i: usize) -> f64x4 {
    let a: [f64; 4] = s[i..i + 4].try_into().expect("4 lanes");
    f64x4::from(a)
}

/// Linear taps on a texel axis for four lanes, as [`crate::tables::axis`] computes them for
/// the texel position `x = clamp(u·n − 0.5, 0, n − 1)`: `i0 = ⌊x⌋`, `i1 = min(i0 + 1, n − 1)`
/// (both whole numbers, see [`index_lanes`]) and `f = x − i0`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Taps4 {
    pub i0: f64x4,
    pub i1: f64x4,
    pub f: f64x4,
}

/// 2^52: for a whole number 0 ≤ x < 2^32, the low 32 bits of `x + 2^52` are x.
const INDEX_MAGIC: f64 = 4_503_599_627_370_496.0;

/// Whole numbers `0 ≤ x < 2^32` in f64 lanes, in the form [`index`] reads back (`x + 2^52`):
/// four indices without a saturating float-to-integer conversion per lane.
#[inline(always)]
pub(crate) fn index_lanes(x: f64x4) -> [f64; 4] {
    (x + f64x4::splat(INDEX_MAGIC)).to_array()
}

/// The index a lane of [`index_lanes`] holds.
#[inline(always)]
pub(crate) fn index(lane: f64) -> usize {
    (lane.to_bits() & 0xFFFF_FFFF) as usize
}

/// [`crate::mapping::texcoord_from_unit_range`] on an axis of `n_texcoord` texels followed by
/// [`crate::tables::axis`] on `n_axis` texels (the same for a consistent table):
/// `u = 0.5/n + clamp(x, 0, 1)·(1 − 1/n)`, `x_t = clamp(u·n − 0.5, 0, n − 1)`.
#[derive(Clone, Copy, Debug)]
struct UnitAxis {
    half_over_n: f64x4,
    scale: f64x4,
    n: f64x4,
    last: f64x4,
}

impl UnitAxis {
    fn new(n_texcoord: usize, n_axis: usize) -> UnitAxis {
        let n = n_texcoord as f64;
        UnitAxis {
            half_over_n: f64x4::splat(0.5 / n),
            scale: f64x4::splat(1.0 - 1.0 / n),
            n: f64x4::splat(n_axis as f64),
            last: f64x4::splat((n_axis - 1) as f64),
        }
    }

    /// Taps of the unit-range values `x`.
    #[inline(always)]
    fn taps(&self, x: f64x4) -> Taps4 {
        let zero = f64x4::ZERO;
        let u = self.half_over_n + clamp(x, zero, f64x4::ONE) * self.scale;
        let pos = clamp(u * self.n - f64x4::splat(0.5), zero, self.last);
        let i0 = pos.floor();
        Taps4 {
            i0,
            i1: (i0 + f64x4::ONE).fast_min(self.last),
            f: pos - i0,
        }
    }
}

/// [`crate::mapping::clamp_nan_low`]: `x.max(lo).min(hi)`, NaN → lo (`vmaxpd` returns its
/// second operand when the first is NaN).
#[inline(always)]
fn clamp(x: f64x4, lo: f64x4, hi: f64x4) -> f64x4 {
    x.fast_max(lo).fast_min(hi)
}

/// [`crate::mapping::distance_to_top_atmosphere_boundary`] from radius r, in the same
/// operations (bit-identical): `max(−r·mu + sqrt(max((r·mu)² + (t − r)(t + r), 0)), 0)`, with
/// `(t − r)(t + r)` given.
#[inline(always)]
fn distance_to_top(minus_r: f64x4, top2_minus_r2: f64x4, mu: f64x4) -> f64x4 {
    let zero = f64x4::ZERO;
    let minus_r_mu = minus_r * mu;
    let discriminant = minus_r_mu * minus_r_mu + top2_minus_r2;
    (minus_r_mu + discriminant.fast_max(zero).sqrt()).fast_max(zero)
}

/// The sun zenith cosine at distance d along a view ray (`integrate::sun_cosine_along_ray`):
/// `mu_s_d = clamp((r·mu_s + d·nu)/r_d, −1, 1)`, from `r·mu_s` and nu per lane.
#[inline(always)]
pub(crate) fn sun_cosine_along_ray(r_mu_s: f64x4, nu: f64x4, d: f64x4, r_d: f64x4) -> f64x4 {
    clamp((r_mu_s + d * nu) / r_d, f64x4::splat(-1.0), f64x4::ONE)
}

/// The mu_s axis of the scattering table: [`crate::mapping::scattering_u_mu_s`] followed by
/// [`crate::tables::axis`]. With `d` the distance to the top from the ground along mu_s,
/// `a = (d − d_min)/(d_max − d_min)`, `x = clamp(max(1 − a/A, 0)/(1 + a), 0, 1)`, then the taps
/// of `texcoord(x, n)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MuSAxis {
    minus_bottom: f64x4,
    /// `(t − b)(t + b)`.
    top2_minus_bottom2: f64x4,
    d_min: f64x4,
    range: f64x4,
    big_a: f64x4,
    axis: UnitAxis,
}

impl MuSAxis {
    pub fn new(shell: &Shell, n_mu_s: usize) -> MuSAxis {
        let (b, t) = (shell.bottom_radius_km, shell.top_radius_km);
        let d_min = t - b;
        MuSAxis {
            minus_bottom: f64x4::splat(-b),
            top2_minus_bottom2: f64x4::splat((t - b) * (t + b)),
            d_min: f64x4::splat(d_min),
            range: f64x4::splat(shell.horizon_distance_km - d_min),
            big_a: f64x4::splat(shell.mu_s_min_unit_distance),
            axis: UnitAxis::new(n_mu_s, n_mu_s),
        }
    }

    /// Taps of four sun zenith cosines, already clamped to [−1, 1].
    #[inline(always)]
    pub fn taps(&self, mu_s: f64x4) -> Taps4 {
        let (zero, one) = (f64x4::ZERO, f64x4::ONE);
        let d = distance_to_top(self.minus_bottom, self.top2_minus_bottom2, mu_s);
        let a = (d - self.d_min) / self.range;
        let x = (one - a / self.big_a).fast_max(zero) / (one + a);
        self.axis.taps(clamp(x, zero, one))
    }
}

/// Transmittance to the sun at a fixed radius r (Bruneton's `GetTransmittanceToSun`) for four
/// sun zenith cosines mu_s: the visible fraction of the sun disc
/// ([`crate::integrate::sun_visible_fraction`]: `smoothstep(−e, e, mu_s − cos θ_h)`,
/// `e = sin θ_h·α`) and the u taps of the transmittance table
/// ([`crate::mapping::transmittance_uv`]: the distance d to the top along mu_s,
/// `x = clamp((d − d_min)/(d_max − d_min), 0, 1)` with `d_min = t − r`, `d_max = rho + H`). The v
/// taps depend on r only and are the caller's.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SunAtRadius {
    minus_r: f64x4,
    /// `(t − r)(t + r)`.
    top2_minus_r2: f64x4,
    d_min: f64x4,
    /// `d_max − d_min`, None when not positive (`normalise` then gives 0).
    range: Option<f64x4>,
    cos_theta_h: f64x4,
    edge: f64x4,
    two_edge: f64x4,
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
        let (b, t, h) = (
            shell.bottom_radius_km,
            shell.top_radius_km,
            shell.horizon_distance_km,
        );
        let rho = safe_sqrt(r * r - b * b);
        let d_min = t - r;
        let range = (rho + h) - d_min;
        let sin_theta_h = (atm.bottom_radius_km / r).min(1.0);
        let cos_theta_h = -safe_sqrt(1.0 - sin_theta_h * sin_theta_h);
        let edge = sin_theta_h * atm.sun_angular_radius_rad;
        SunAtRadius {
            minus_r: f64x4::splat(-r),
            top2_minus_r2: f64x4::splat((t - r) * (t + r)),
            d_min: f64x4::splat(d_min),
            range: (range > 0.0).then(|| f64x4::splat(range)),
            cos_theta_h: f64x4::splat(cos_theta_h),
            edge: f64x4::splat(edge),
            // `smoothstep(a, b, x)` divides `x − a` by `b − a`: with a = −e these are exactly
            // `x + e` and `e + e`.
            two_edge: f64x4::splat(edge + edge),
            axis: UnitAxis::new(n_u_texcoord, n_u_axis),
        }
    }

    /// The sun-disc fraction `t²(3 − 2t)`, `t = clamp((mu_s − cos θ_h + e)/(2e), 0, 1)`.
    #[inline(always)]
    pub fn fraction(&self, mu_s: f64x4) -> f64x4 {
        let t = clamp(
            ((mu_s - self.cos_theta_h) + self.edge) / self.two_edge,
            f64x4::ZERO,
            f64x4::ONE,
        );
        t * t * (f64x4::splat(3.0) - f64x4::splat(2.0) * t)
    }

    /// The u taps of four sun zenith cosines, already clamped to [−1, 1].
    #[inline(always)]
    pub fn taps(&self, mu_s: f64x4) -> Taps4 {
        let x = match self.range {
            Some(range) => {
                let d = distance_to_top(self.minus_r, self.top2_minus_r2, mu_s);
                clamp((d - self.d_min) / range, f64x4::ZERO, f64x4::ONE)
            }
            None => f64x4::ZERO,
        };
        self.axis.taps(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::Atmosphere;
    use crate::integrate::sun_visible_fraction;
    use crate::mapping::{self, clamp_cosine, TableSizes};
    use crate::tables::{axis, AxisTaps};

    fn same(t: &Taps4, l: usize, want: AxisTaps, what: &str) {
        let got = (
            index(index_lanes(t.i0)[l]),
            index(index_lanes(t.i1)[l]),
            t.f.to_array()[l],
        );
        assert_eq!(got, (want.i0, want.i1, want.f), "{what}");
    }

    /// The lanes are bit for bit the scalar mappings they replace, over the whole range of
    /// mu_s and r, along view rays as the stages evaluate them.
    #[test]
    fn kernels_equal_the_scalar_mappings() {
        for preset in ["earth", "mars", "dense-haze"] {
            let atm = Atmosphere::preset(preset).unwrap().rgb();
            let shell = Shell::of(&atm);
            let sizes = TableSizes::default();
            let mu_s_axis = MuSAxis::new(&shell, sizes.scattering_mu_s);
            let n = 2001;
            let cosines: Vec<f64> = (0..n + 3)
                .map(|i| (-1.0 + 2.0 * i as f64 / (n - 1) as f64).min(1.0))
                .collect();
            let (bottom, top) = (shell.bottom_radius_km, shell.top_radius_km);
            for r in [bottom, bottom + 0.013, 0.5 * (bottom + top), top] {
                let sun = SunAtRadius::new(&atm, &shell, sizes.transmittance_mu, 256, r);
                for i in (0..n).step_by(4) {
                    let (d, r_d) = (37.25, r.max(bottom + 1.0));
                    let r_mu_s = lanes(&cosines, i) * f64x4::splat(r);
                    let nu = lanes(&cosines, (7 * i + 5) % (n - 4));
                    for mu_s in [
                        lanes(&cosines, i),
                        sun_cosine_along_ray(r_mu_s, nu, f64x4::splat(d), f64x4::splat(r_d)),
                    ] {
                        let (taps, u_taps) = (mu_s_axis.taps(mu_s), sun.taps(mu_s));
                        let fraction = sun.fraction(mu_s).to_array();
                        for (l, &mu_s) in mu_s.to_array().iter().enumerate() {
                            let want = axis(
                                mapping::scattering_u_mu_s(&shell, &sizes, mu_s),
                                sizes.scattering_mu_s,
                            );
                            same(&taps, l, want, "mu_s axis");
                            let (u, _) = mapping::transmittance_uv(&shell, &sizes, r, mu_s);
                            same(&u_taps, l, axis(u, 256), "transmittance u");
                            assert_eq!(fraction[l], sun_visible_fraction(&atm, r, mu_s));
                        }
                    }
                    let got = sun_cosine_along_ray(r_mu_s, nu, f64x4::splat(d), f64x4::splat(r_d));
                    for l in 0..4 {
                        let want =
                            clamp_cosine((r_mu_s.to_array()[l] + d * nu.to_array()[l]) / r_d);
                        assert_eq!(got.to_array()[l], want);
                    }
                }
            }
        }
    }
}

//! [`CameraSlice`]: the scattering tables at the camera's radius and sun angle.

use super::{axis_x8, check_shape, nu_axis_x8, texel_lanes, texels_to_soa, Pair, ShapeError};
use crate::mapping;
use crate::simd::blend::{eighth_root_x8, lerp_splat, mu_s_blend_x8};
use crate::simd::gather::read_unchecked;
use crate::simd::mapping::CutCoordX8;
use crate::simd::vec3::Vec3x8;
use crate::tables::{axis, nu_axis, MuSBlend, TableSet};
use glam::DVec3;
use wide::{f32x8, CmpLe};

/// The 2D (mu, nu) slice of the scattering tables at one radius and one sun zenith cosine
/// (the camera's); texel (i_mu, i_nu) at `i_mu·n_nu + i_nu`.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSlice {
    n_mu: usize,
    n_nu: usize,
    texels: Vec<f32x8>,
}

impl CameraSlice {
    /// The slice at radius `r` (km, clamped to the shell) and sun zenith cosine `mu_s`, for
    /// lookups with [`MuSBlend::PowerMean`]: each texel is the table interpolated in mu_s (by
    /// [`crate::tables::mu_s_blend`]) and r (linearly) at the coordinates
    /// [`mapping::scattering_coord`] gives them, in f32 lanes ([`mu_s_blend_x8`]).
    pub fn new(tables: &TableSet, r: f64, mu_s: f64) -> CameraSlice {
        Self::new_with(tables, r, mu_s, MuSBlend::PowerMean)
    }

    /// [`CameraSlice::new`] with the mu_s interpolation `blend`.
    ///
    /// Panics if the table's sizes cannot make a slice.
    pub fn new_with(tables: &TableSet, r: f64, mu_s: f64, blend: MuSBlend) -> CameraSlice {
        let s = &tables.sizes;
        let r = mapping::clamp_radius(&tables.shell, r);
        let c = mapping::scattering_coord(&tables.shell, s, r, 1.0, mu_s, 1.0, false);
        let r_taps = axis(c.u_r, s.scattering_r);
        let mu_s_taps = axis(c.u_mu_s, s.scattering_mu_s);
        let (f_mu_s, f_r) = (
            f32x8::splat(mu_s_taps.f as f32),
            f32x8::splat(r_taps.f as f32),
        );
        let value = |i_mu: usize, i_nu: usize| {
            let at = |i_r: usize| {
                let texel = |i_mu_s: usize| {
                    texel_lanes(
                        tables.scattering.texel(i_r, i_mu, i_mu_s, i_nu),
                        tables.single_mie_scattering.texel(i_r, i_mu, i_mu_s, i_nu),
                    )
                };
                let (a, b) = (texel(mu_s_taps.i0), texel(mu_s_taps.i1));
                // Where no lane's pair differs by more than ×1.5 the blend is linear (its
                // ramp weight is 0): skip the square roots (most texels in daylight).
                let within_ramp = a.max(b).cmp_le(a.min(b) * f32x8::splat(1.5)).all();
                match blend {
                    MuSBlend::PowerMean if !within_ramp => {
                        mu_s_blend_x8(a, b, eighth_root_x8(a), eighth_root_x8(b), f_mu_s)
                    }
                    _ => (b - a).mul_add(f_mu_s, a),
                }
            };
            let (a, b) = (at(r_taps.i0), at(r_taps.i1));
            (b - a).mul_add(f_r, a)
        };
        let (n_mu, n_nu) = (s.scattering_mu, s.scattering_nu);
        let mut texels = Vec::with_capacity(n_mu * n_nu);
        for i_mu in 0..n_mu {
            for i_nu in 0..n_nu {
                texels.push(value(i_mu, i_nu));
            }
        }
        Self::from_texels([n_mu, n_nu], texels).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The slice of sizes `[n_mu, n_nu]` holding `texels` (the layout of [`CameraSlice`]); an
    /// error if the sizes do not describe the texels.
    pub fn from_texels([n_mu, n_nu]: [usize; 2], texels: Vec<f32x8>) -> Result<Self, ShapeError> {
        check_shape("camera slice", &[n_mu, n_nu], texels.len())?;
        Ok(CameraSlice { n_mu, n_nu, texels })
    }

    /// Sizes `[n_mu, n_nu]`.
    pub fn sizes(&self) -> [usize; 2] {
        [self.n_mu, self.n_nu]
    }

    /// The texels, in the layout of [`CameraSlice`].
    pub fn texels(&self) -> &[f32x8] {
        &self.texels
    }

    /// Bilinear lookup at (u_mu, u_nu), blended in mu then nu: (combined, single Mie). The
    /// scalar twin of [`Self::sample_x8`].
    pub fn sample(&self, u_mu: f64, u_nu: f64) -> (DVec3, DVec3) {
        let mu = axis(u_mu, self.n_mu);
        let nu = nu_axis(u_nu, self.n_nu);
        let t = |i_mu: usize, i_nu: usize| Pair::of(self.texels[i_mu * self.n_nu + i_nu]);
        let n0 = t(mu.i0, nu.i0).lerp(t(mu.i1, nu.i0), mu.f);
        let n1 = t(mu.i0, nu.i1).lerp(t(mu.i1, nu.i1), mu.f);
        n0.lerp(n1, nu.f).split()
    }

    /// Bilinear lookup of 8 samples at (u_mu, u_nu): per lane 4 texels blended in mu then nu,
    /// transposed into SoA lanes: (combined scattering, single Mie). The lane twin of
    /// [`Self::sample`]; `u_mu_s` is not read (the slice is at one sun angle).
    #[inline(always)]
    pub fn sample_x8(&self, c: &CutCoordX8) -> (Vec3x8, Vec3x8) {
        let (n_mu, n_nu) = (self.n_mu, self.n_nu);
        let mu = axis_x8(c.u_mu, n_mu);
        let nu = nu_axis_x8(c.u_nu, n_nu);
        let base = (mu.i0 * n_nu as i32 + nu.i0).to_array();
        let (f_mu, f_nu) = (mu.f.to_array(), nu.f.to_array());
        let t = &self.texels;
        let mut per_lane = [f32x8::ZERO; 8];
        for (l, out) in per_lane.iter_mut().enumerate() {
            let b = base[l] as usize;
            // SAFETY: with both first taps at most n − 2, `b + n_nu + 1` is at most the last
            // texel (`from_texels` checked `texels.len() == n_mu·n_nu`).
            let texel = |i: usize| unsafe { read_unchecked(t, i) };
            let nu0 = lerp_splat(texel(b), texel(b + n_nu), f_mu[l]);
            let nu1 = lerp_splat(texel(b + 1), texel(b + n_nu + 1), f_mu[l]);
            *out = lerp_splat(nu0, nu1, f_nu[l]);
        }
        texels_to_soa(per_lane)
    }
}

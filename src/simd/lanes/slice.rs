//! [`CameraSlice`]: the scattering tables at the camera's radius and sun angle.

use super::{texel_lanes, LaneGrid, ShapeError};
use crate::mapping;
use crate::simd::blend::{eighth_root_x8, mu_s_blend_x8};
use crate::simd::mapping::CutCoordX8;
use crate::simd::vec3::Vec3x8;
use crate::tables::{axis, MuSBlend, TableSet};
use glam::DVec3;
use wide::{f32x8, CmpLe};

/// The 2D (mu, nu) slice of the scattering tables at one radius and one sun zenith cosine
/// (the camera's); texel (i_mu, i_nu) at `i_mu·n_nu + i_nu`: a [`LaneGrid`] of mu rows and nu
/// columns, read at texel centres on the mu axis (`u·n − 0.5`) and at nodes on the nu axis
/// (`u·(n − 1)`, [`crate::tables::nu_axis`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSlice {
    grid: LaneGrid,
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
    pub fn from_texels(sizes: [usize; 2], texels: Vec<f32x8>) -> Result<Self, ShapeError> {
        LaneGrid::from_texels(sizes, texels)
            .map(|grid| CameraSlice { grid })
            .map_err(|e| ShapeError {
                what: "camera slice",
                ..e
            })
    }

    /// Sizes `[n_mu, n_nu]`.
    pub fn sizes(&self) -> [usize; 2] {
        self.grid.sizes()
    }

    /// The texels, in the layout of [`CameraSlice`].
    pub fn texels(&self) -> &[f32x8] {
        self.grid.texels()
    }

    /// Bilinear lookup at (u_mu, u_nu), blended in mu then nu: (combined, single Mie). The
    /// scalar twin of [`Self::sample_x8`].
    pub fn sample(&self, u_mu: f64, u_nu: f64) -> (DVec3, DVec3) {
        let [n_mu, n_nu] = self.grid.sizes();
        self.grid
            .sample(u_mu * n_mu as f64 - 0.5, u_nu * (n_nu - 1) as f64)
    }

    /// Bilinear lookup of 8 samples at (u_mu, u_nu): per lane 4 texels blended in mu then nu,
    /// transposed into SoA lanes: (combined scattering, single Mie). The lane twin of
    /// [`Self::sample`]; `u_mu_s` is not read (the slice is at one sun angle).
    #[inline(always)]
    pub fn sample_x8(&self, c: &CutCoordX8) -> (Vec3x8, Vec3x8) {
        let [n_mu, n_nu] = self.grid.sizes();
        let mu = c
            .u_mu
            .mul_add(f32x8::splat(n_mu as f32), f32x8::splat(-0.5));
        let nu = c.u_nu * f32x8::splat((n_nu - 1) as f32);
        self.grid.sample_x8(mu, nu)
    }
}

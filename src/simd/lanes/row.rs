//! [`LaneRow`]: one row of a 2D table; [`TransmittanceRow`]: one row of the transmittance
//! table, T and τ side by side.

use super::{axis_x8, check_shape, ShapeError};
use crate::simd::blend::lerp_splat;
use crate::simd::gather::read_unchecked;
use crate::simd::vec3::Vec3x8;
use crate::tables::{axis, Table2, TransmittanceTable};
use glam::DVec3;
use wide::f32x8;

/// One row of a 2D RGB table with one `f32x8` per texel (`[R, G, B, 0, …]`): the
/// transmittance or irradiance table at a fixed radius, where a bilinear lookup is a linear
/// one along u.
#[derive(Clone, Debug, PartialEq)]
pub struct LaneRow {
    texels: Vec<f32x8>,
}

impl LaneRow {
    /// The row of `table` at texture coordinate `v`: texel x is the table interpolated
    /// linearly in v between the two rows around `v·height − 0.5` (a row itself when v falls
    /// on one, as at the ground, `v = 0.5/height`, and at the top, `v = 1 − 0.5/height`).
    ///
    /// Panics if the table is narrower than 2 texels.
    pub fn at(table: &Table2, v: f64) -> LaneRow {
        let y = axis(v, table.height);
        let texels = (0..table.width)
            .map(|x| {
                let t = table.texel(x, y.i0).lerp(table.texel(x, y.i1), y.f);
                f32x8::from([t.x as f32, t.y as f32, t.z as f32, 0.0, 0.0, 0.0, 0.0, 0.0])
            })
            .collect();
        Self::from_texels(texels).unwrap_or_else(|e| panic!("{e}"))
    }

    /// The row holding `texels`; an error for fewer than 2 (or more than
    /// [`super::MAX_AXIS_TEXELS`]).
    pub fn from_texels(texels: Vec<f32x8>) -> Result<LaneRow, ShapeError> {
        check_shape("table row", &[texels.len()], texels.len())?;
        Ok(LaneRow { texels })
    }

    /// The texels (`[R, G, B, 0, …]` each).
    pub fn texels(&self) -> &[f32x8] {
        &self.texels
    }

    /// Linear lookup at texture coordinate u. The scalar twin of [`Self::sample_x8`].
    pub fn sample(&self, u: f64) -> DVec3 {
        self.sample_floats(u, 0)
    }

    /// Linear lookup at texture coordinate u of the texels' floats `first..first + 3`.
    fn sample_floats(&self, u: f64, first: usize) -> DVec3 {
        let x = axis(u, self.texels.len());
        let t = |i: usize| {
            let a = self.texels[i].to_array();
            DVec3::new(a[first] as f64, a[first + 1] as f64, a[first + 2] as f64)
        };
        t(x.i0).lerp(t(x.i1), x.f)
    }

    /// Linear lookup of 8 samples at texture coordinate u (the lookup of
    /// [`Table2::bilinear`] at the row's v): per lane 2 texels blended with the lane's weight
    /// broadcast, transposed into SoA lanes. The lane twin of [`Self::sample`].
    #[inline(always)]
    pub fn sample_x8(&self, u: f32x8) -> Vec3x8 {
        let t = self.transposed_x8(u);
        Vec3x8::new(t[0], t[1], t[2])
    }

    /// The linear lookup of all 8 floats of the texels at the 8 lanes' u, transposed: entry k
    /// holds float k of every lane's blend.
    #[inline(always)]
    fn transposed_x8(&self, u: f32x8) -> [f32x8; 8] {
        let t = &self.texels;
        let x = axis_x8(u, t.len());
        let (base, f) = (x.i0.to_array(), x.f.to_array());
        let mut per_lane = [f32x8::ZERO; 8];
        for (l, out) in per_lane.iter_mut().enumerate() {
            let b = base[l] as usize;
            // SAFETY: the first tap is at most n − 2, so `b + 1 < texels.len()`
            // (`from_texels` checked n ≥ 2).
            let (t0, t1) = unsafe { (read_unchecked(t, b), read_unchecked(t, b + 1)) };
            *out = lerp_splat(t0, t1, f[l]);
        }
        f32x8::transpose(per_lane)
    }
}

/// One row of a [`TransmittanceTable`] at a fixed radius: per texel `[T, 0, τ, 0]` (three
/// bands each) in one `f32x8`, so that one linear lookup along u serves either.
#[derive(Clone, Debug, PartialEq)]
pub struct TransmittanceRow {
    row: LaneRow,
}

impl TransmittanceRow {
    /// The row of `table` at texture coordinate `v`, T and τ each interpolated linearly in v
    /// as [`LaneRow::at`] does.
    ///
    /// Panics if the table is narrower than 2 texels.
    pub fn at(table: &TransmittanceTable, v: f64) -> TransmittanceRow {
        let y = axis(v, table.height());
        let (t, tau) = (table.transmittance(), table.optical_depth());
        let texels = (0..table.width())
            .map(|x| {
                let a = t.texel(x, y.i0).lerp(t.texel(x, y.i1), y.f).as_vec3();
                let b = tau.texel(x, y.i0).lerp(tau.texel(x, y.i1), y.f).as_vec3();
                f32x8::from([a.x, a.y, a.z, 0.0, b.x, b.y, b.z, 0.0])
            })
            .collect();
        let row = LaneRow::from_texels(texels).unwrap_or_else(|e| panic!("{e}"));
        TransmittanceRow { row }
    }

    /// Linear lookup of the transmittance T at texture coordinate u (scalar twin of
    /// [`Self::transmittance_x8`]).
    pub fn transmittance(&self, u: f64) -> DVec3 {
        self.row.sample(u)
    }

    /// Linear lookup of the optical depth τ at texture coordinate u (scalar twin of
    /// [`Self::optical_depth_x8`]).
    pub fn optical_depth(&self, u: f64) -> DVec3 {
        self.row.sample_floats(u, 4)
    }

    /// Linear lookup of T for 8 lanes ([`LaneRow::sample_x8`]).
    #[inline(always)]
    pub fn transmittance_x8(&self, u: f32x8) -> Vec3x8 {
        self.row.sample_x8(u)
    }

    /// Linear lookup of τ for 8 lanes (the floats 4–6 of the texels, as
    /// [`LaneRow::sample_x8`] reads 0–2).
    #[inline(always)]
    pub fn optical_depth_x8(&self, u: f32x8) -> Vec3x8 {
        let t = self.row.transposed_x8(u);
        Vec3x8::new(t[4], t[5], t[6])
    }
}

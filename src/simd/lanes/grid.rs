//! [`LaneGrid`]: a 2D grid of lane-layout texels read bilinearly at positions in texel units,
//! the sampler under [`super::CameraSlice`] and the renderer's direction table
//! ([`crate::render::direction_table`]).

use super::{check_shape, node_axis_x8, texels_to_soa, Pair, ShapeError};
use crate::simd::blend::lerp_splat;
use crate::simd::gather::read_unchecked;
use crate::simd::vec3::Vec3x8;
use crate::tables::node_axis;
use glam::DVec3;
use wide::f32x8;

/// A `rows × cols` grid of texels, texel (i, j) at `i·cols + j`, each one `f32x8` of two RGB
/// triplets (`[a_r, a_g, a_b, b_r, b_g, b_b, 0, 0]`).
#[derive(Clone, Debug, PartialEq)]
pub struct LaneGrid {
    rows: usize,
    cols: usize,
    texels: Vec<f32x8>,
}

impl LaneGrid {
    /// The grid of sizes `[rows, cols]` holding `texels`; an error if the sizes do not describe
    /// the texels (each axis 2 to [`super::MAX_AXIS_TEXELS`]).
    pub fn from_texels([rows, cols]: [usize; 2], texels: Vec<f32x8>) -> Result<Self, ShapeError> {
        check_shape("lane grid", &[rows, cols], texels.len())?;
        Ok(LaneGrid { rows, cols, texels })
    }

    /// Sizes `[rows, cols]`.
    pub fn sizes(&self) -> [usize; 2] {
        [self.rows, self.cols]
    }

    /// The texels, row-major.
    pub fn texels(&self) -> &[f32x8] {
        &self.texels
    }

    /// Bilinear read at (row, col) in texel units (texel i at i, each clamped to [0, n − 1],
    /// NaN → 0), blended along the rows then the columns: the two triplets of the texel. The
    /// scalar twin of [`Self::sample_x8`].
    pub fn sample(&self, row: f64, col: f64) -> (DVec3, DVec3) {
        let r = node_axis(row, self.rows);
        let c = node_axis(col, self.cols);
        let t = |i: usize, j: usize| Pair::of(self.texels[i * self.cols + j]);
        let c0 = t(r.i0, c.i0).lerp(t(r.i1, c.i0), r.f);
        let c1 = t(r.i0, c.i1).lerp(t(r.i1, c.i1), r.f);
        c0.lerp(c1, c.f).split()
    }

    /// Bilinear read of 8 samples at (row, col) in texel units: per lane 4 texels blended along
    /// the rows then the columns, transposed into SoA lanes. The lane twin of [`Self::sample`].
    #[inline(always)]
    pub fn sample_x8(&self, row: f32x8, col: f32x8) -> (Vec3x8, Vec3x8) {
        let cols = self.cols;
        let r = node_axis_x8(row, self.rows);
        let c = node_axis_x8(col, cols);
        let base = (r.i0 * cols as i32 + c.i0).to_array();
        let (f_row, f_col) = (r.f.to_array(), c.f.to_array());
        let t = &self.texels;
        let mut per_lane = [f32x8::ZERO; 8];
        for (l, out) in per_lane.iter_mut().enumerate() {
            let b = base[l] as usize;
            // SAFETY: `node_axis_x8` clamps both first taps to at most n − 2, so
            // `b + cols + 1` is at most the last texel (`from_texels` checked
            // `texels.len() == rows·cols`).
            let texel = |i: usize| unsafe { read_unchecked(t, i) };
            let c0 = lerp_splat(texel(b), texel(b + cols), f_row[l]);
            let c1 = lerp_splat(texel(b + 1), texel(b + cols + 1), f_row[l]);
            *out = lerp_splat(c0, c1, f_col[l]);
        }
        texels_to_soa(per_lane)
    }
}

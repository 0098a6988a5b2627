//! Reduced shading rate: a tile shaded at every `k`-th pixel in both directions (its
//! shading points) and filled by bilinear interpolation between them. The frame shades only
//! tiles and cells without an edge near them this way ([`super::frame::TileClass::edge`]: the
//! horizon, the planet's or the atmosphere's edge, the sun disc; [`super::tile::EDGE_CELL`]),
//! so those stay sharp; the points include the first column and row past the tile, so that
//! its last pixels interpolate towards their true neighbours.
//!
//! The linear frame interpolates the points' radiance; the display frame interpolates the
//! points' display codes (each channel's 8-bit code, rounded to the nearest), so that only the
//! points go through the tone mapping: across a row of points in f32, then between rows in
//! fixed point, 16 pixels per 16-bit lane vector ([`crate::simd::codes`]); a display-only
//! frame fills its whole tiles by the same arithmetic in integers
//! ([`PointGrid::fill_display_tile`]). Between two points the two differ by the curvature of
//! the display transform over the step: within one code value where the radiance is smooth
//! (`tests/shading_rate.rs` measures it).
//!
//! A frame at a reduced rate shades each shading point once per group of tile rows
//! ([`PointGrid`]) and fills each tile from them.

use super::tile::{TILE_HEIGHT, TILE_WIDTH};
use crate::simd::codes::{
    blend_code, fixed_codes_x16, spread_codes_x16, write_pixels_x16, LANE_OF_PIXEL,
};
use crate::simd::Vec3x8;
use std::fmt;
use wide::{f32x8, i16x16};

/// How densely a frame is shaded: every pixel, or every second, fourth or eighth pixel in
/// both directions where no edge is near.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ShadingRate {
    #[default]
    Full,
    Half,
    Quarter,
    Eighth,
}

impl ShadingRate {
    /// Pixels from one shading point to the next: 1, 2, 4 or 8.
    pub fn step(self) -> usize {
        match self {
            ShadingRate::Full => 1,
            ShadingRate::Half => 2,
            ShadingRate::Quarter => 4,
            ShadingRate::Eighth => 8,
        }
    }
}

impl fmt::Display for ShadingRate {
    /// `full rate`, `½ rate`, `¼ rate`, `⅛ rate`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ShadingRate::Full => "full rate",
            ShadingRate::Half => "½ rate",
            ShadingRate::Quarter => "¼ rate",
            ShadingRate::Eighth => "⅛ rate",
        })
    }
}

/// Most shading points along a tile row (at step 2, and the one past the tile).
const MAX_POINT_COLUMNS: usize = TILE_WIDTH / 2 + 1;
/// [`MAX_POINT_COLUMNS`] rounded up to whole packets: room for 8 lanes at any packet's start.
const POINT_SLOTS: usize = MAX_POINT_COLUMNS.div_ceil(8) * 8;
/// Most shading points along a tile column.
const MAX_POINT_ROWS: usize = TILE_HEIGHT / 2 + 1;
/// Packets of 8 pixels along a tile row.
const TILE_PACKETS: usize = TILE_WIDTH / 8;

/// Runs of 16 pixels along a tile row.
const TILE_RUNS: usize = TILE_WIDTH / 16;

/// A row of a tile's pixels, one channel, 8 pixels per lane vector.
type TileRow = [f32x8; TILE_PACKETS];

/// A row of a tile's display codes, one channel, in fixed point 16 pixels per lane vector
/// ([`crate::simd::codes`]).
type CodeRow = [i16x16; TILE_RUNS];

/// The first shading point of a cell and the weight of the next point, per pixel (also in
/// 1/32768, `weight_q15`).
#[derive(Clone, Copy, Debug, Default)]
struct Cell {
    first: usize,
    weight: f32,
    weight_q15: i16,
}

/// The shading points of one tile and the interpolation between them (working memory a
/// band of tiles reuses).
#[derive(Clone, Debug)]
pub struct CoarseTile {
    /// Pixel columns and rows of the shading points: the tile's first, every `step`-th
    /// after it and the first past the tile, clamped into the image.
    columns: [usize; MAX_POINT_COLUMNS],
    n_columns: usize,
    rows: [usize; MAX_POINT_ROWS],
    n_rows: usize,
    /// The cell of each pixel column and row of the tile.
    column_cells: [Cell; TILE_WIDTH],
    row_cells: [Cell; TILE_HEIGHT],
    /// Radiance at the points, `[point row][channel][point column]` (slots past the row's
    /// points hold values of no point).
    points: [[[f32; POINT_SLOTS]; 3]; MAX_POINT_ROWS],
    /// Each point row interpolated to every pixel column, `[point row][channel]`.
    across: [[TileRow; 3]; MAX_POINT_ROWS],
    /// The display codes (0 to 255) of the points and of each point row across the tile, as
    /// `points` and `across`.
    codes: [[[f32; POINT_SLOTS]; 3]; MAX_POINT_ROWS],
    codes_across: [[TileRow; 3]; MAX_POINT_ROWS],
    /// `codes_across` in fixed point plus half a code, and the step from each point row to
    /// the next, `[point row][channel]`: a pixel row's codes are `(row + step·w) >> 6`.
    code_rows: [[CodeRow; 3]; MAX_POINT_ROWS],
    code_steps: [[CodeRow; 3]; MAX_POINT_ROWS],
    /// Whether the points are `x0 + i·step` up to one past a whole tile (none clamped), so
    /// that [`Self::interpolate_across`] may use the step's fixed lane pattern.
    regular: bool,
    step: usize,
    /// The rows `(y0, y1, height, step)` the row points were set for (every tile of a band
    /// has the same).
    rows_for: (usize, usize, usize, usize),
}

impl Default for CoarseTile {
    fn default() -> CoarseTile {
        CoarseTile {
            columns: [0; MAX_POINT_COLUMNS],
            n_columns: 0,
            rows: [0; MAX_POINT_ROWS],
            n_rows: 0,
            column_cells: [Cell::default(); TILE_WIDTH],
            row_cells: [Cell::default(); TILE_HEIGHT],
            points: [[[0.0; POINT_SLOTS]; 3]; MAX_POINT_ROWS],
            across: [[[f32x8::ZERO; TILE_PACKETS]; 3]; MAX_POINT_ROWS],
            codes: [[[0.0; POINT_SLOTS]; 3]; MAX_POINT_ROWS],
            codes_across: [[[f32x8::ZERO; TILE_PACKETS]; 3]; MAX_POINT_ROWS],
            code_rows: [[[i16x16::ZERO; TILE_RUNS]; 3]; MAX_POINT_ROWS],
            code_steps: [[[i16x16::ZERO; TILE_RUNS]; 3]; MAX_POINT_ROWS],
            regular: false,
            step: 2,
            rows_for: (0, 0, 0, 0),
        }
    }
}

/// The shading points of pixels `first..=last` along one axis at `step` (at most
/// `points.len()`), and each pixel's cell: points `first + j·step` up to the first at or past
/// `last + 1`, clamped to `limit` (the image's last pixel); a pixel between points `a` and `b`
/// weighs `b` by `(x − a)/(b − a)` (0 where the clamp made `a = b`).
fn axis_points(
    (first, last, limit): (usize, usize, usize),
    step: usize,
    points: &mut [usize],
    cells: &mut [Cell],
) -> usize {
    let cells_needed = (last + 1 - first).div_ceil(step);
    let n = (cells_needed + 1).min(points.len());
    for (j, p) in points[..n].iter_mut().enumerate() {
        *p = (first + j * step).min(limit);
    }
    let per_pixel = 1.0 / step as f32;
    let shift = step.trailing_zeros();
    for (x, cell) in (first..=last).zip(cells.iter_mut()) {
        let j = ((x - first) >> shift).min(n - 2);
        let (a, b) = (points[j], points[j + 1]);
        let weight = match b - a {
            0 => 0.0,
            // 1/2 and 1/4 are exact: the same weight as the division.
            d if d == step => (x - a) as f32 * per_pixel,
            d => (x - a) as f32 / d as f32,
        };
        let weight_q15 = (weight * 32768.0).round().min(32767.0) as i16;
        *cell = Cell {
            first: j,
            weight,
            weight_q15,
        };
    }
    n
}

impl CoarseTile {
    /// Sets the shading points of the tile of pixels `x0..=x1` × `y0..=y1` in an image of
    /// `width × height` at `step` (2, 4 or 8).
    ///
    /// Panics if the tile is larger than [`TILE_WIDTH`] × [`TILE_HEIGHT`] or `step` is not 2,
    /// 4 or 8.
    pub fn set_tile(
        &mut self,
        (x0, x1): (usize, usize),
        (y0, y1): (usize, usize),
        (width, height): (usize, usize),
        step: usize,
    ) {
        assert!(matches!(step, 2 | 4 | 8), "a shading step of {step}");
        assert!(x1 + 1 - x0 <= TILE_WIDTH && y1 + 1 - y0 <= TILE_HEIGHT);
        let regular = x1 + 1 - x0 == TILE_WIDTH && x0 + TILE_WIDTH < width;
        if !(regular && self.regular && self.step == step) {
            let columns = (x0, x1, width - 1);
            self.n_columns = axis_points(columns, step, &mut self.columns, &mut self.column_cells);
        } else {
            // The same cells as the last regular tile, moved to this one.
            for (i, c) in self.columns[..self.n_columns].iter_mut().enumerate() {
                *c = x0 + i * step;
            }
        }
        (self.regular, self.step) = (regular, step);
        if self.rows_for != (y0, y1, height, step) {
            let rows = (y0, y1, height - 1);
            self.n_rows = axis_points(rows, step, &mut self.rows, &mut self.row_cells);
            self.rows_for = (y0, y1, height, step);
        }
    }

    /// The pixel columns of the shading points.
    pub fn point_columns(&self) -> &[usize] {
        &self.columns[..self.n_columns]
    }

    /// The pixel rows of the shading points.
    pub fn point_rows(&self) -> &[usize] {
        &self.rows[..self.n_rows]
    }

    /// The last pixel column and row the points reach (the rectangle a tile's classification
    /// must cover).
    pub fn reach(&self) -> (usize, usize) {
        (self.columns[self.n_columns - 1], self.rows[self.n_rows - 1])
    }

    /// [`Self::reach`] of the tile [`Self::set_tile`] would set, without setting it: on each
    /// axis `min(first + ⌈(last + 1 − first)/step⌉·step, image's last pixel)`.
    pub fn reach_of(
        (x0, x1): (usize, usize),
        (y0, y1): (usize, usize),
        (width, height): (usize, usize),
        step: usize,
    ) -> (usize, usize) {
        let axis = |first: usize, last: usize, limit: usize| {
            (first + (last + 1 - first).div_ceil(step) * step).min(limit)
        };
        (axis(x0, x1, width - 1), axis(y0, y1, height - 1))
    }

    /// Sets the radiance of point `i` of point row `j`.
    pub fn set_point(&mut self, j: usize, i: usize, rgb: [f32; 3]) {
        for (c, v) in rgb.into_iter().enumerate() {
            self.points[j][c][i] = v;
        }
    }

    /// Sets the display code of point `i` of point row `j` from a 0x00RRGGBB pixel.
    pub fn set_code(&mut self, j: usize, i: usize, pixel: u32) {
        for (c, shift) in [16, 8, 0].into_iter().enumerate() {
            self.codes[j][c][i] = ((pixel >> shift) & 0xff) as f32;
        }
    }

    /// Takes the radiance (if `linear`) and the display codes (if `display`) of this tile's
    /// points from `grid`, the tile being tile `tile` of tile row `band` of the grid's group
    /// (set by [`Self::set_tile`] for that tile).
    pub fn load_points(
        &mut self,
        grid: &PointGrid,
        (band, tile): (usize, usize),
        linear: bool,
        display: bool,
    ) {
        let i0 = tile * (TILE_WIDTH / self.step);
        let j0 = band * (TILE_HEIGHT / self.step);
        let n = self.n_columns;
        for j in 0..self.n_rows {
            let first = (j0 + j) * grid.stride + i0;
            if linear {
                let rgb = &grid.linear[first..first + n];
                for (c, out) in self.points[j].iter_mut().enumerate() {
                    for (o, p) in out[..n].iter_mut().zip(rgb) {
                        *o = p[c];
                    }
                }
            }
            if display {
                let codes = &grid.codes[first..first + n];
                for (c, shift) in [16, 8, 0].into_iter().enumerate() {
                    for (o, p) in self.codes[j][c][..n].iter_mut().zip(codes) {
                        *o = ((p >> shift) & 0xff) as f32;
                    }
                }
            }
        }
    }

    /// Interpolates every point row to the tile's first `columns` pixel columns:
    /// `a + (b − a)·w` of the two points around each column, for the radiance if `linear`
    /// and for the display codes if `display` (then also in fixed point, with the steps from
    /// row to row).
    pub fn interpolate_across(&mut self, columns: usize, linear: bool, display: bool) {
        self.interpolate_across_f32(columns, linear, display);
        if display {
            self.fix_code_rows();
        }
    }

    /// The display codes across the tile in fixed point, each point row's plus half a code
    /// (`code_rows`) and its step to the next (`code_steps`).
    fn fix_code_rows(&mut self) {
        let fixed = |row: &[TileRow; 3]| -> [CodeRow; 3] {
            std::array::from_fn(|c| {
                std::array::from_fn(|q| fixed_codes_x16(row[c][2 * q], row[c][2 * q + 1]))
            })
        };
        let half = i16x16::splat(32);
        let mut upper = fixed(&self.codes_across[0]);
        for j in 0..self.n_rows - 1 {
            let lower = fixed(&self.codes_across[j + 1]);
            for c in 0..3 {
                for q in 0..TILE_RUNS {
                    self.code_rows[j][c][q] = upper[c][q] + half;
                    self.code_steps[j][c][q] = lower[c][q] - upper[c][q];
                }
            }
            upper = lower;
        }
    }

    /// [`Self::interpolate_across`] in f32.
    fn interpolate_across_f32(&mut self, columns: usize, linear: bool, display: bool) {
        let rows = self.n_rows;
        let jobs = [
            (linear, &self.points, &mut self.across),
            (display, &self.codes, &mut self.codes_across),
        ];
        for (wanted, points, out) in jobs {
            if !wanted {
                continue;
            }
            for (points, out) in points[..rows].iter().zip(&mut out[..rows]) {
                for (p, o) in points.iter().zip(out.iter_mut()) {
                    match (self.regular, self.step) {
                        (true, 2) => across_regular::<2>(p, o),
                        (true, 4) => across_regular::<4>(p, o),
                        (true, 8) => across_regular::<8>(p, o),
                        _ => across_cells(p, o, &self.column_cells[..columns]),
                    }
                }
            }
        }
    }

    /// The interpolated radiance of pixels `8·packet..8·packet + 8` of pixel row `dy` of the
    /// tile (after [`Self::interpolate_across`]; lanes past the tile's columns hold values
    /// of no pixel): `a + (b − a)·w` of the two point rows around it.
    #[inline]
    pub fn pixels_x8(&self, dy: usize, packet: usize) -> Vec3x8 {
        let cell = self.row_cells[dy];
        let w = f32x8::splat(cell.weight);
        let (upper, lower) = (&self.across[cell.first], &self.across[cell.first + 1]);
        let channel = |c: usize| {
            let (a, b) = (upper[c][packet], lower[c][packet]);
            (b - a).mul_add(w, a)
        };
        Vec3x8::new(channel(0), channel(1), channel(2))
    }

    /// Writes the interpolated display codes of pixel row `dy` into `out` (the tile's first
    /// `out.len()` pixels of that row), packed as 0x00RRGGBB: between the two point rows
    /// around it at the row's weight, in fixed point 16 pixels at a time
    /// ([`crate::simd::codes`]).
    #[inline]
    pub fn display_row(&self, dy: usize, out: &mut [u32]) {
        let cell = self.row_cells[dy];
        let w = i16x16::splat(cell.weight_q15);
        let (rows, steps) = (&self.code_rows[cell.first], &self.code_steps[cell.first]);
        for (q, chunk) in out.chunks_mut(16).enumerate() {
            let code = |c: usize| (rows[c][q] + steps[c][q].mul_scale_round(w)) >> 6;
            let (r, g, b) = (code(0), code(1), code(2));
            if let Ok(chunk) = <&mut [u32; 16]>::try_from(&mut *chunk) {
                write_pixels_x16(r, g, b, chunk);
            } else {
                let mut px = [0u32; 16];
                write_pixels_x16(r, g, b, &mut px);
                let n = chunk.len();
                chunk.copy_from_slice(&px[..n]);
            }
        }
    }

    /// The interpolated display code of pixel `(dx, dy)` (the scalar twin of
    /// [`Self::display_row`], [`blend_code`]).
    pub fn display(&self, dx: usize, dy: usize) -> u32 {
        let cell = self.row_cells[dy];
        let (q, lane) = (dx / 16, LANE_OF_PIXEL[dx % 16]);
        let code = |c: usize| {
            let row = self.code_rows[cell.first][c][q].as_array_ref()[lane];
            let step = self.code_steps[cell.first][c][q].as_array_ref()[lane];
            blend_code(row, step, cell.weight_q15) as u32
        };
        (code(0) << 16) | (code(1) << 8) | code(2)
    }

    /// The interpolated radiance of pixel `(dx, dy)` of the tile (the scalar twin of
    /// [`Self::pixels_x8`]).
    pub fn pixel(&self, dx: usize, dy: usize) -> [f32; 3] {
        let cell = self.row_cells[dy];
        let (upper, lower) = (&self.across[cell.first], &self.across[cell.first + 1]);
        std::array::from_fn(|c| {
            let (a, b) = (lane(&upper[c], dx), lane(&lower[c], dx));
            (b - a).mul_add(cell.weight, a)
        })
    }
}

/// Tile rows a frame at a reduced rate hands to one task: the shading points on the rows
/// between its tile rows are shaded once for both.
pub const GROUP_TILE_ROWS: usize = 4;

/// The shading points of a group of up to [`GROUP_TILE_ROWS`] tile rows at one step, shared
/// by its tiles: columns `min(i·step, width − 1)` for `i = 0..=⌈width/step⌉` and rows
/// `min(y0 + j·step, height − 1)` up to the first at or past the group's last row plus one —
/// the union of [`CoarseTile::set_tile`]'s points of every tile in the group (tiles start at
/// multiples of the step), each shaded once. Points go in packets of 8 columns; a packet is
/// shaded only if a tile shaded at the reduced rate reads it ([`Self::mark_tile`]).
#[derive(Clone, Debug, Default)]
pub struct PointGrid {
    step: usize,
    columns: Vec<usize>,
    rows: Vec<usize>,
    /// Points per row rounded up to whole packets.
    stride: usize,
    /// Display codes (0x00RRGGBB) and linear radiance, `[row · stride + column]`.
    codes: Vec<u32>,
    linear: Vec<[f32; 3]>,
    /// Whether packet `p` of point row `j` is read, `[j · packets + p]`.
    needed: Vec<bool>,
}

impl PointGrid {
    /// Sets the points of the group of pixel rows `y0..=y_last` in an image of
    /// `width × height` at `step` (2, 4 or 8), none of them needed yet.
    ///
    /// Panics unless `step` is 2, 4 or 8 and `y0` a multiple of [`TILE_HEIGHT`].
    pub fn set_group(
        &mut self,
        (y0, y_last): (usize, usize),
        (width, height): (usize, usize),
        step: usize,
    ) {
        assert!(matches!(step, 2 | 4 | 8), "a shading step of {step}");
        assert!(y0 % TILE_HEIGHT == 0 && y_last < height);
        self.step = step;
        self.columns.clear();
        let n_columns = width.div_ceil(step) + 1;
        self.columns
            .extend((0..n_columns).map(|i| (i * step).min(width - 1)));
        self.rows.clear();
        let n_rows = (y_last + 1 - y0).div_ceil(step) + 1;
        self.rows
            .extend((0..n_rows).map(|j| (y0 + j * step).min(height - 1)));
        self.stride = n_columns.div_ceil(8) * 8;
        let points = self.stride * n_rows;
        self.codes.resize(points, 0);
        self.linear.resize(points, [0.0; 3]);
        self.needed.clear();
        self.needed.resize(self.packets() * n_rows, false);
    }

    /// Packets of 8 points per point row.
    pub fn packets(&self) -> usize {
        self.stride / 8
    }

    /// The pixel rows of the point rows.
    pub fn rows(&self) -> &[usize] {
        &self.rows
    }

    /// The pixel columns of the points of packet `p` (the last point repeated past the row's
    /// end).
    pub fn lane_columns(&self, p: usize) -> [usize; 8] {
        let last = self.columns.len() - 1;
        std::array::from_fn(|l| self.columns[(8 * p + l).min(last)])
    }

    /// The points of packet `p` that exist (8, or fewer in a row's last packet).
    pub fn points_in_packet(&self, p: usize) -> std::ops::Range<usize> {
        8 * p..(8 * p + 8).min(self.columns.len())
    }

    /// Marks the points of tile `tile` of tile row `band` of the group (its first point
    /// column `tile · TILE_WIDTH/step`, first point row `band · TILE_HEIGHT/step`, and one
    /// past each) as needed.
    pub fn mark_tile(&mut self, band: usize, tile: usize) {
        let (per_tile, per_band) = (TILE_WIDTH / self.step, TILE_HEIGHT / self.step);
        let last_packet = (((tile + 1) * per_tile) / 8).min(self.packets() - 1);
        let last_row = ((band + 1) * per_band).min(self.rows.len() - 1);
        let packets = self.packets();
        for j in band * per_band..=last_row {
            self.needed[j * packets + tile * per_tile / 8..=j * packets + last_packet].fill(true);
        }
    }

    /// Whether packet `p` of point row `j` is read by a tile.
    pub fn needed(&self, j: usize, p: usize) -> bool {
        self.needed[j * self.packets() + p]
    }

    /// Sets the display codes and/or the radiance of packet `p` of point row `j` from 8
    /// lanes (a frame without a linear output stores no radiance).
    pub fn set_packet(
        &mut self,
        j: usize,
        p: usize,
        codes: Option<[u32; 8]>,
        radiance: Option<&Vec3x8>,
    ) {
        let i0 = j * self.stride + 8 * p;
        if let Some(codes) = codes {
            self.codes[i0..i0 + 8].copy_from_slice(&codes);
        }
        if let Some(l) = radiance {
            let lanes = l.to_array().map(|c| c.to_array());
            for (lane, rgb) in self.linear[i0..i0 + 8].iter_mut().enumerate() {
                *rgb = [lanes[0][lane], lanes[1][lane], lanes[2][lane]];
            }
        }
    }

    /// Writes the display pixels of tile `tile` of tile row `band` of the group — a whole
    /// tile, its points at every `step` pixels up to one past it in both directions (none
    /// clamped) — into `out` (its first pixel, rows `stride` apart): the pixels
    /// [`CoarseTile::display_row`] gives, bit for bit, straight from the points' codes. Each
    /// run of 16 pixels is spread between its points in integers
    /// ([`spread_codes_x16`]); down a cell, a pixel row is the previous one plus an eighth,
    /// a quarter or a half of the difference of the cell's point rows (exact: the spread
    /// codes are multiples of 64/step).
    pub fn fill_display_tile(&self, (band, tile): (usize, usize), out: &mut [u32], stride: usize) {
        match self.step {
            2 => self.fill_display_tile_at::<2>((band, tile), out, stride),
            4 => self.fill_display_tile_at::<4>((band, tile), out, stride),
            _ => self.fill_display_tile_at::<8>((band, tile), out, stride),
        }
    }

    /// [`Self::fill_display_tile`] at `STEP`.
    fn fill_display_tile_at<const STEP: usize>(
        &self,
        (band, tile): (usize, usize),
        out: &mut [u32],
        stride: usize,
    ) {
        debug_assert_eq!(self.step, STEP);
        let (i0, j0) = (tile * (TILE_WIDTH / STEP), band * (TILE_HEIGHT / STEP));
        let per_run = 16 / STEP;
        let shift = STEP.trailing_zeros() as i32;
        let half = i16x16::splat(32);
        for q in 0..TILE_RUNS {
            let spread = |j: usize| {
                let first = (j0 + j) * self.stride + i0 + q * per_run;
                let points = &self.codes[first..first + per_run + 1];
                [16, 8, 0].map(|bits| spread_codes_x16::<STEP>(points, bits))
            };
            let mut upper = spread(0);
            for j in 0..TILE_HEIGHT / STEP {
                let lower = spread(j + 1);
                let down: [i16x16; 3] = std::array::from_fn(|c| (lower[c] - upper[c]) >> shift);
                let mut row = upper.map(|v| v + half);
                for dy in j * STEP..(j + 1) * STEP {
                    let at = dy * stride + 16 * q;
                    let pixels: &mut [u32; 16] = (&mut out[at..at + 16]).try_into().unwrap();
                    write_pixels_x16(row[0] >> 6, row[1] >> 6, row[2] >> 6, pixels);
                    for (r, d) in row.iter_mut().zip(down) {
                        *r += d;
                    }
                }
                upper = lower;
            }
        }
    }

    /// Sets the display code and the radiance of point `i` of point row `j`.
    pub fn set_point(&mut self, j: usize, i: usize, code: u32, rgb: [f32; 3]) {
        self.codes[j * self.stride + i] = code;
        self.linear[j * self.stride + i] = rgb;
    }
}

/// Pixel `x` of a tile row.
#[inline]
fn lane(row: &TileRow, x: usize) -> f32 {
    row[x / 8].as_array_ref()[x % 8]
}

/// One point row `p` interpolated across a tile by each column's cell.
fn across_cells(p: &[f32; POINT_SLOTS], out: &mut TileRow, cells: &[Cell]) {
    for (chunk, lanes) in cells.chunks(8).zip(out.iter_mut()) {
        let lanes = lanes.as_array_mut();
        for (cell, o) in chunk.iter().zip(lanes.iter_mut()) {
            let (v0, v1) = (p[cell.first], p[cell.first + 1]);
            *o = (v1 - v0).mul_add(cell.weight, v0);
        }
    }
}

/// One point row `p` interpolated across a whole tile whose points are every `STEP` pixels
/// (the cells of [`axis_points`] without clamping): pixel `8·k + l` lies in cell
/// `(8·k + l)/STEP` at weight `((8·k + l) mod STEP)/STEP` — the arithmetic of
/// [`across_cells`], each packet's points broadcast and blended into its lanes.
#[inline]
fn across_regular<const STEP: usize>(p: &[f32; POINT_SLOTS], out: &mut TileRow) {
    let w = f32x8::from(std::array::from_fn(|l| (l % STEP) as f32 / STEP as f32));
    let mask = |first: usize| crate::simd::mask_from_bools(std::array::from_fn(|l| l >= first));
    let masks = [mask(STEP), mask(2 * STEP), mask(3 * STEP)];
    // Lane l of a packet whose first cell is `first` takes point `first + l / STEP`.
    let spread = |first: usize| {
        let mut v = f32x8::splat(p[first]);
        for (i, mask) in masks.iter().enumerate().take(8 / STEP - 1) {
            v = mask.blend(f32x8::splat(p[first + i + 1]), v);
        }
        v
    };
    if STEP == 8 {
        for (k, o) in out.iter_mut().enumerate() {
            let (v0, v1) = (f32x8::splat(p[k]), f32x8::splat(p[k + 1]));
            *o = (v1 - v0).mul_add(w, v0);
        }
        return;
    }
    for (k, o) in out.iter_mut().enumerate() {
        let first = k * (8 / STEP);
        let (v0, v1) = (spread(first), spread(first + 1));
        *o = (v1 - v0).mul_add(w, v0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A group's grid holds every tile's points at the indices `load_points` reads, and marks
    /// the packets and rows of the tiles that read them, for image sizes that end mid-tile.
    #[test]
    fn the_group_grid_holds_every_tiles_points() {
        for (width, height) in [(1280, 720), (150, 100), (3840, 2160), (65, 17), (200, 33)] {
            for step in [2, 4, 8] {
                let group_rows = TILE_HEIGHT * GROUP_TILE_ROWS;
                for y0 in (0..height).step_by(group_rows) {
                    let y_last = (y0 + group_rows).min(height) - 1;
                    let mut grid = PointGrid::default();
                    grid.set_group((y0, y_last), (width, height), step);
                    let mut tile = CoarseTile::default();
                    let bands = (y_last + 1 - y0).div_ceil(TILE_HEIGHT);
                    for b in 0..bands {
                        let rows = (
                            y0 + b * TILE_HEIGHT,
                            (y0 + (b + 1) * TILE_HEIGHT).min(height) - 1,
                        );
                        for t in 0..width.div_ceil(TILE_WIDTH) {
                            let columns = (t * TILE_WIDTH, ((t + 1) * TILE_WIDTH).min(width) - 1);
                            tile.set_tile(columns, rows, (width, height), step);
                            let i0 = t * (TILE_WIDTH / step);
                            let j0 = b * (TILE_HEIGHT / step);
                            let n = tile.point_columns().len();
                            assert_eq!(tile.point_columns(), &grid.columns[i0..i0 + n]);
                            let m = tile.point_rows().len();
                            assert_eq!(tile.point_rows(), &grid.rows[j0..j0 + m]);
                            assert_eq!(
                                tile.reach(),
                                CoarseTile::reach_of(columns, rows, (width, height), step)
                            );
                            grid.mark_tile(b, t);
                            for j in j0..j0 + m {
                                for i in i0..i0 + n {
                                    assert!(grid.needed(j, i / 8), "{width}x{height} {step}");
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// The display pixels of a whole tile straight from the grid's codes are those of the
    /// tile's own interpolation, bit for bit, at every step, for codes of any size and step
    /// from point to point.
    #[test]
    fn display_tiles_from_the_grid_equal_the_tiles_interpolation() {
        let (width, height) = (3 * TILE_WIDTH + 5, 2 * TILE_HEIGHT + 3);
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut random = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for step in [2, 4, 8] {
            let mut grid = PointGrid::default();
            grid.set_group((0, height - 1), (width, height), step);
            for j in 0..grid.rows().len() {
                for i in 0..grid.columns.len() {
                    // Mostly small differences to the neighbours, some jumps of any size.
                    let code = if random() % 4 == 0 {
                        random() as u32 & 0xff_ffff
                    } else {
                        let base = 100 + (i + 2 * j) as u32 % 50;
                        (base << 16) | ((base / 2) << 8) | (255 - base)
                    };
                    grid.set_point(j, i, code, [0.0; 3]);
                }
            }
            let mut tile = CoarseTile::default();
            for (band, tile_index) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let (x0, y0) = (tile_index * TILE_WIDTH, band * TILE_HEIGHT);
                let columns = (x0, x0 + TILE_WIDTH - 1);
                tile.set_tile(columns, (y0, y0 + TILE_HEIGHT - 1), (width, height), step);
                tile.load_points(&grid, (band, tile_index), false, true);
                tile.interpolate_across(TILE_WIDTH, false, true);
                let mut fast = vec![0u32; TILE_WIDTH * TILE_HEIGHT];
                grid.fill_display_tile((band, tile_index), &mut fast, TILE_WIDTH);
                for (dy, row) in fast.chunks_exact(TILE_WIDTH).enumerate() {
                    let mut want = [0u32; TILE_WIDTH];
                    tile.display_row(dy, &mut want);
                    assert_eq!(
                        row, want,
                        "step {step}, tile ({band}, {tile_index}), row {dy}"
                    );
                }
            }
        }
    }

    /// Points at the tile's first pixel, every step and one past its end (clamped to the
    /// image), and a linear ramp interpolated exactly, in lanes as in the scalar twin.
    #[test]
    fn points_span_the_tile_and_interpolate_linear_ramps_exactly() {
        let mut tile = CoarseTile::default();
        tile.set_tile((64, 127), (16, 31), (200, 100), 4);
        assert_eq!(tile.point_columns().len(), 17);
        assert_eq!(tile.point_columns()[16], 128);
        assert_eq!(tile.point_rows(), &[16, 20, 24, 28, 32]);
        // The last tile of a 150-pixel row (pixels 128..=149) clamps its last point to 149.
        let mut edge = CoarseTile::default();
        edge.set_tile((128, 149), (96, 99), (150, 100), 4);
        assert_eq!(edge.point_columns(), &[128, 132, 136, 140, 144, 148, 149]);
        assert_eq!(edge.point_rows(), &[96, 99]);
        assert_eq!(edge.reach(), (149, 99));
        let of = CoarseTile::reach_of((128, 149), (96, 99), (150, 100), 4);
        assert_eq!(of, edge.reach());
        assert_eq!(
            CoarseTile::reach_of((64, 127), (16, 31), (200, 100), 4),
            tile.reach()
        );
        // A ramp a + b·x + c·y is reproduced at every pixel of each tile.
        let ramp = |x: usize, y: usize| 0.5 + 0.25 * x as f32 + 0.125 * y as f32;
        let tiles = [
            (&mut tile, (64, 127), (16, 31)),
            (&mut edge, (128, 149), (96, 99)),
        ];
        for (t, (x0, x1), (y0, y1)) in tiles {
            let (cols, rows) = (t.point_columns().to_vec(), t.point_rows().to_vec());
            for (j, &y) in rows.iter().enumerate() {
                for (i, &x) in cols.iter().enumerate() {
                    t.set_point(j, i, [ramp(x, y), 2.0 * ramp(x, y), 0.0]);
                    let code = (ramp(x, y) * 2.0).round() as u32;
                    t.set_code(j, i, code << 16 | 7);
                }
            }
            t.interpolate_across(x1 + 1 - x0, true, true);
            for dy in 0..=y1 - y0 {
                for dx in 0..=x1 - x0 {
                    let want = ramp(x0 + dx, y0 + dy);
                    let got = t.pixel(dx, dy);
                    assert!(
                        (got[0] - want).abs() < 1e-4,
                        "({dx}, {dy}): {got:?} vs {want}"
                    );
                    assert!((got[1] - 2.0 * want).abs() < 2e-4);
                    let lanes = t.pixels_x8(dy, dx / 8).lane(dx % 8);
                    assert_eq!(lanes.to_array(), got, "({dx}, {dy})");
                    // Codes: the ramp's rounded values at the points, interpolated and
                    // rounded again (within one code of the ramp itself).
                    let code = t.display(dx, dy);
                    assert_eq!(code & 0xffff, 7);
                    let red = (code >> 16) as f32;
                    assert!(
                        (red - 2.0 * want).abs() <= 1.0,
                        "({dx}, {dy}): {red} vs {want}"
                    );
                    let mut row = [0u32; TILE_WIDTH];
                    t.display_row(dy, &mut row[..x1 + 1 - x0]);
                    assert_eq!(row[dx], code, "({dx}, {dy})");
                }
            }
        }
    }
}

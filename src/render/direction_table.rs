//! The direction table: for one camera position and one sun, everything a frame shows of a
//! spherical planet — sky, ground through the air, the limb from space — is a function of the
//! view direction alone. A small table of view directions around the camera, shaded once per
//! camera position and sun by the packet path ([`PacketScene::radiance_packets_without_mie_phase`]),
//! then holds the frame: each pixel reads it bilinearly (Hillaire 2020's "sky-view" table,
//! here for the ground and the view from space too). A camera that only turns reuses it.
//!
//! # Mapping
//!
//! Directions are taken in the frame of the camera's zenith `z` and the sun's vertical plane:
//! `x̂` the sun's horizontal direction, `ŷ = z × x̂`; a direction `d` has components
//! `(a, b, c) = (d·x̂, d·ŷ, d·z)` and horizontal length `h = √(a² + b²)`.
//!
//! * **Azimuth** from the sun's vertical plane, `φ = atan2(|b|, a) ∈ [0, π]` (the image is
//!   mirror-symmetric about that plane, so only one half is stored), as
//!   `u = sin(φ/2) = √((h − a)/(2h))` (Hillaire's non-linear longitude, texels denser towards
//!   the sun), evaluated as `|b|/√(2h(h + a))` where `a ≥ 0` so that it does not cancel.
//! * **Latitude** by the signed angle `γ` above the horizon of the camera's altitude:
//!   `sin γ = k_s·c + k_c·h`, `cos γ = k_s·h − k_c·c` with `k_s = R/r` and
//!   `k_c = √(r² − R²)/r = cos β` (β the angle from the nadir to the horizon, R the planet's
//!   radius, r the camera's). The sky half is `v = ½(1 − √(s(γ)/s(Γ)))`, the ground half
//!   `v = ½ + ½√(s(−γ)/s(β))`, each argument clamped to [0, 1], with `s(x) = sin(x/2)`:
//!   Hillaire's `½(1 − √(1 − θ/(π − β)))` and `½ + ½√((θ − (π − β))/β)` (θ the zenith angle,
//!   `γ = π − β − θ`) with each angle from the horizon measured by the sine of its half,
//!   which a lane gets from `sin γ / √(2(1 + cos γ))` without an arc tangent (the two agree to
//!   within `1 − cos(x/2)`: 0 at the horizon, 29 % of the span at 90°). The halves meet at
//!   `v = ½` exactly at the horizon and texels crowd towards it from both sides. The sky spans
//!   `Γ = π − β` from inside the atmosphere; from above it, `Γ = asin(T/r) − β`, the angle from
//!   the planet's edge to the atmosphere's (T its top radius), so that the table holds the
//!   planet's disc and the limb, not empty space.
//!
//! The table has `height/2` rows per half, on nodes: sky row `i` at `t = 2v = i/(n − 1)` (row 0
//! the zenith, or the atmosphere's edge from space; row `n − 1` the horizon seen from the sky
//! side), ground row `n + i` at `t = 2v − 1 = i/(n − 1)` (the horizon seen from the ground side
//! to the nadir); columns at `u = j/(width − 1)`. A pixel knows its side from the same geometry
//! test as the per-pixel path ([`PacketScene::ray_sides`]) and reads only that half (its row
//! clamped into it), so no read blends across the horizon or the planet's edge.
//!
//! # Texels
//!
//! Each texel holds the radiance with the Mie phase function left out, `A`, and the single
//! Mie scattering `B` it multiplies; a pixel's radiance is `A + B·P_M(ν)` at its own ν, so
//! the Mie aureole around the sun is as sharp as per pixel. The sun disc is added per pixel
//! ([`PacketScene::sun_disc_seen`], limb darkening as per pixel), not read from the table.

use super::packet::{PacketBatch, PacketCamera, PacketScene, MAX_PACKETS};
use super::reads::{DirectReads, TableReads};
use super::shade::{FrameBase, Scene};
use crate::atmosphere::cornette_shanks_phase;
use crate::mapping::Shell;
use crate::simd::lanes::LaneGrid;
use crate::simd::{clamp_cosine, clamp_unit, rsqrt_x8, Vec3x8};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::f64::consts::PI;
use wide::{f32x8, CmpGe, CmpGt};

/// The size of a direction table: `width` azimuth texels over [0, π] and `height` rows,
/// `height/2` for the sky and `height/2` for the ground.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DirectionTableSize {
    pub width: usize,
    pub height: usize,
}

impl DirectionTableSize {
    /// Most texels on one axis.
    pub const MAX_SIDE: usize = 4096;

    /// `width × height`, or an error unless `2 ≤ width ≤ MAX_SIDE` and `height` is even,
    /// `4 ≤ height ≤ MAX_SIDE`.
    pub fn new(width: usize, height: usize) -> Result<DirectionTableSize, String> {
        let max = Self::MAX_SIDE;
        if !(2..=max).contains(&width) || !(4..=max).contains(&height) || height % 2 != 0 {
            return Err(format!(
                "a direction table of {width}x{height}: the width must be 2 to {max}, the \
                 height even, 4 to {max}"
            ));
        }
        Ok(DirectionTableSize { width, height })
    }

    /// Rows per half.
    pub fn half_rows(&self) -> usize {
        self.height / 2
    }
}

/// The frame of a camera position and sun in which directions map to table coordinates (see
/// the module doc), in f64: the scalar mapping, and the constants of its lane twin
/// [`DirectionFrameX8`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionFrame {
    /// The camera's zenith `z`, the sun's horizontal direction `x̂` and `ŷ = z × x̂` (unit).
    pub zenith: DVec3,
    pub sun_axis: DVec3,
    pub side_axis: DVec3,
    /// `k_s = R/r` and `k_c = √(r² − R²)/r`: the sine and minus the cosine of the horizon's
    /// zenith angle.
    pub horizon_sin: f64,
    pub horizon_cos: f64,
    /// `Γ` (rad): the sky's span above the horizon; `β` (rad): the ground's below it.
    pub sky_span: f64,
    pub ground_span: f64,
}

/// `sin(x/2)`, the measure of an angle x from the horizon that the latitude mapping takes.
#[inline]
fn half_sine(x: f64) -> f64 {
    (0.5 * x).sin()
}

impl DirectionFrame {
    /// The frame of a camera at `position` (km, planet-centred, at least the planet's radius
    /// out: see [`Scene::clamp_camera`]) with the sun along `sun` (unit) over `shell`.
    pub fn new(shell: &Shell, position: DVec3, sun: DVec3) -> DirectionFrame {
        let (bottom, top) = (shell.bottom_radius_km, shell.top_radius_km);
        let r = position.length().max(bottom);
        let zenith = if r.is_finite() && position.length() > 0.0 {
            position / position.length()
        } else {
            DVec3::Z
        };
        let horizontal = sun - zenith * sun.dot(zenith);
        let sun_axis = if horizontal.length() > 1e-12 {
            horizontal.normalize()
        } else {
            // The sun at the zenith or the nadir (or not finite): every azimuth is alike.
            zenith.any_orthonormal_vector()
        };
        let ground_reach = ((r - bottom) * (r + bottom)).max(0.0).sqrt();
        let ground_span = bottom.atan2(ground_reach);
        let sky_span = if r <= top {
            PI - ground_span
        } else {
            let top_reach = ((r - top) * (r + top)).max(0.0).sqrt();
            top.atan2(top_reach) - ground_span
        };
        DirectionFrame {
            zenith,
            sun_axis,
            side_axis: zenith.cross(sun_axis),
            horizon_sin: bottom / r,
            horizon_cos: ground_reach / r,
            sky_span,
            ground_span,
        }
    }

    /// The signed angle γ (rad) of direction `d` (any length) above the horizon:
    /// `atan2(k_s·c + k_c·h, k_s·h − k_c·c)`.
    pub fn angle_above_horizon(&self, d: DVec3) -> f64 {
        let c = d.dot(self.zenith);
        let h = d.dot(self.sun_axis).hypot(d.dot(self.side_axis));
        let (ks, kc) = (self.horizon_sin, self.horizon_cos);
        (ks * c + kc * h).atan2(ks * h - kc * c)
    }

    /// Table coordinates (u, v) ∈ [0, 1]² of direction `d` (any length) on the sky side
    /// (`ground` false: v ∈ [0, ½]) or the ground side (v ∈ [½, 1]) of the horizon. The scalar
    /// twin of [`DirectionFrameX8::coord_x8`].
    pub fn coord(&self, d: DVec3, ground: bool) -> (f64, f64) {
        let (u, t) = self.half_coord(d, ground);
        (u, if ground { 0.5 + 0.5 * t } else { 0.5 * t })
    }

    /// `(u, t)`: the azimuth coordinate and the position within the half, `t = 2v` (sky) or
    /// `2v − 1` (ground), each in [0, 1].
    fn half_coord(&self, d: DVec3, ground: bool) -> (f64, f64) {
        let (a, b) = (d.dot(self.sun_axis), d.dot(self.side_axis));
        let h = a.hypot(b);
        let u_sq = if a >= 0.0 {
            b * b / (2.0 * h * (h + a))
        } else {
            (h - a) / (2.0 * h)
        };
        let unit = |x: f64| crate::mapping::clamp_nan_low(x, 0.0, 1.0);
        (
            unit(u_sq).sqrt(),
            self.half_position(self.angle_above_horizon(d), ground),
        )
    }

    /// The position `t` within the sky or ground half of angle `gamma` (rad) above the
    /// horizon: `1 − √(s(γ)/s(Γ))` or `√(s(−γ)/s(β))` with `s(x) = sin(x/2)`, the argument
    /// clamped to [0, 1] (NaN → 0).
    fn half_position(&self, gamma: f64, ground: bool) -> f64 {
        let unit = |x: f64| crate::mapping::clamp_nan_low(x, 0.0, 1.0);
        if ground {
            unit(half_sine(-gamma) / half_sine(self.ground_span)).sqrt()
        } else {
            1.0 - unit(half_sine(gamma) / half_sine(self.sky_span)).sqrt()
        }
    }

    /// The angle (rad) above the horizon of position `t` within a half (the inverse of
    /// [`Self::half_position`]): `2 asin(s(Γ)(1 − t)²)` on the sky side, `−2 asin(s(β)t²)` on
    /// the ground side.
    fn half_angle(&self, t: f64, ground: bool) -> f64 {
        if ground {
            -2.0 * (half_sine(self.ground_span) * t * t).asin()
        } else {
            2.0 * (half_sine(self.sky_span) * (1.0 - t) * (1.0 - t)).asin()
        }
    }

    /// The side (ground or sky) and angle above the horizon (rad) of texel row `row` of a
    /// table with `half` rows per half: sky row i at `t = i/(half − 1)`, ground row half + i
    /// at the same t ([`Self::half_angle`]).
    fn row_angle(&self, row: usize, half: usize) -> (bool, f64) {
        let ground = row >= half;
        let t = (if ground { row - half } else { row }) as f64 / (half - 1) as f64;
        (ground, self.half_angle(t, ground))
    }

    /// The texels of a table of `size`, rows shared by rayon: `shade(state, (ground, gamma),
    /// out)` writes the row whose side and angle above the horizon are given
    /// ([`Self::row_angle`]), with per-task working memory from `init`.
    fn shade_rows<S>(
        &self,
        size: DirectionTableSize,
        init: impl Fn() -> S + Sync + Send,
        shade: impl Fn(&mut S, (bool, f64), &mut [f32x8]) + Sync + Send,
    ) -> Vec<f32x8> {
        let half = size.half_rows();
        let mut texels = vec![f32x8::ZERO; size.width * size.height];
        texels
            .par_chunks_mut(size.width)
            .enumerate()
            .for_each_init(init, |state, (row, out)| {
                shade(state, self.row_angle(row, half), out)
            });
        texels
    }

    /// The unit direction of table coordinates (u, v) (each clamped to [0, 1]), on the side
    /// `b ≥ 0` of the sun's vertical plane: azimuth `φ = 2 asin(u)` and the angle γ above the
    /// horizon of `t = 2v` (sky) or `2v − 1` (ground) ([`Self::half_angle`]), at zenith angle
    /// `θ = π − β − γ`.
    pub fn direction(&self, u: f64, v: f64) -> DVec3 {
        let unit = |x: f64| crate::mapping::clamp_nan_low(x, 0.0, 1.0);
        let v = unit(v);
        let gamma = if v <= 0.5 {
            self.half_angle(2.0 * v, false)
        } else {
            self.half_angle(2.0 * v - 1.0, true)
        };
        self.direction_at(unit(u), gamma)
    }

    /// The unit direction at azimuth coordinate `u` and angle `gamma` (rad) above the horizon.
    fn direction_at(&self, u: f64, gamma: f64) -> DVec3 {
        self.direction_from(azimuth_cos_sin(u), self.zenith_sin_cos(gamma))
    }

    /// The sine and cosine of the zenith angle `θ = π − β − γ` of angle `gamma` above the
    /// horizon.
    fn zenith_sin_cos(&self, gamma: f64) -> (f64, f64) {
        (PI - self.ground_span - gamma).sin_cos()
    }

    /// The direction of azimuth `(cos φ, sin φ)` and zenith angle `(sin θ, cos θ)`:
    /// `x̂ sin θ cos φ + ŷ sin θ sin φ + z cos θ`.
    fn direction_from(&self, (cp, sp): (f64, f64), (st, ct): (f64, f64)) -> DVec3 {
        self.sun_axis * (st * cp) + self.side_axis * (st * sp) + self.zenith * ct
    }
}

/// `(cos φ, sin φ)` of the texel columns of a table `width` wide (`u = j/(width − 1)`).
fn column_azimuths(width: usize) -> Vec<(f64, f64)> {
    (0..width)
        .map(|col| azimuth_cos_sin(col as f64 / (width - 1) as f64))
        .collect()
}

/// `(cos φ, sin φ)` of azimuth coordinate `u = sin(φ/2)`: `(1 − 2u², 2u√(1 − u²))`.
fn azimuth_cos_sin(u: f64) -> (f64, f64) {
    (1.0 - 2.0 * u * u, 2.0 * u * (1.0 - u * u).max(0.0).sqrt())
}

/// [`DirectionFrame`] splatted into lanes (rounded once to f32).
#[derive(Clone, Copy, Debug)]
pub struct DirectionFrameX8 {
    zenith: Vec3x8,
    sun_axis: Vec3x8,
    side_axis: Vec3x8,
    horizon_sin: f32x8,
    horizon_cos: f32x8,
    /// `1/s(Γ)` and `1/s(β)`, `s(x) = sin(x/2)`.
    inv_sky_half_sine: f32x8,
    inv_ground_half_sine: f32x8,
}

impl DirectionFrameX8 {
    pub fn new(frame: &DirectionFrame) -> DirectionFrameX8 {
        let v = |v: DVec3| Vec3x8::splat(v.as_vec3());
        let s = |x: f64| f32x8::splat(x as f32);
        DirectionFrameX8 {
            zenith: v(frame.zenith),
            sun_axis: v(frame.sun_axis),
            side_axis: v(frame.side_axis),
            horizon_sin: s(frame.horizon_sin),
            horizon_cos: s(frame.horizon_cos),
            inv_sky_half_sine: s(1.0 / half_sine(frame.sky_span)),
            inv_ground_half_sine: s(1.0 / half_sine(frame.ground_span)),
        }
    }

    /// `(u, t)` of 8 unit directions on the sides `ground` (a mask): the lane twin of
    /// [`DirectionFrame::half_coord`], with no division, square root or arc tangent but the
    /// one square root of t. With `q = a² + b²`, `h = q/√q`; `u = n/√D` with
    /// `(n, D) = (|b|, 2h(h + a))` where `a ≥ 0` and `(h − a, 2h(h − a))` elsewhere (the two
    /// forms of `√((h − a)/(2h))` that do not cancel); `s(γ) = sin γ/√(2(1 + cos γ))` with
    /// `1 + cos γ ≥ 1 − k_c > 0` over the directions of a camera at a finite radius. Every
    /// `1/√` is [`rsqrt_x8`]; NaN (at the zenith and nadir, where any azimuth is right) → 0.
    #[inline(always)]
    fn half_coord_x8(&self, d: &Vec3x8, ground: f32x8) -> (f32x8, f32x8) {
        let (a, b, c) = (
            d.dot(self.sun_axis),
            d.dot(self.side_axis),
            d.dot(self.zenith),
        );
        let q = a.mul_add(a, b * b);
        let h = q.cmp_gt(f32x8::ZERO).blend(q * rsqrt_x8(q), f32x8::ZERO);
        let two_h = h + h;
        let front = a.cmp_ge(f32x8::ZERO);
        let n = front.blend(b.abs(), h - a);
        let u = clamp_unit(n * rsqrt_x8(two_h * front.blend(h + a, n)));
        let (ks, kc) = (self.horizon_sin, self.horizon_cos);
        let (sin_g, cos_g) = (ks.mul_add(c, kc * h), ks.mul_sub(h, kc * c));
        let half_sin = sin_g * rsqrt_x8((cos_g + f32x8::ONE) * f32x8::splat(2.0));
        let x = ground.blend(
            -half_sin * self.inv_ground_half_sine,
            half_sin * self.inv_sky_half_sine,
        );
        let root = clamp_unit(x).sqrt();
        (u, ground.blend(root, f32x8::ONE - root))
    }

    /// Table coordinates (u, v) of 8 unit directions on the sides `ground` (a mask): the lane
    /// twin of [`DirectionFrame::coord`].
    #[inline]
    pub fn coord_x8(&self, d: &Vec3x8, ground: f32x8) -> (f32x8, f32x8) {
        let (u, t) = self.half_coord_x8(d, ground);
        let half = f32x8::splat(0.5);
        (u, t.mul_add(half, ground.blend(half, f32x8::ZERO)))
    }
}

/// A direction table of one camera position and sun (see the module doc).
#[derive(Clone, Debug)]
pub struct DirectionTable {
    size: DirectionTableSize,
    frame: DirectionFrame,
    lanes: DirectionFrameX8,
    /// Rows: the sky half then the ground half; texels `[A_r, A_g, A_b, B_r, B_g, B_b, 0, 0]`.
    grid: LaneGrid,
    /// The camera position (lifted by [`Scene::clamp_camera`]) and sun it was shaded for.
    position: DVec3,
    sun: DVec3,
}

impl DirectionTable {
    /// Shades the table of `size` for a camera at `position` (km) with the sun along `sun`
    /// (unit), rows shared by rayon: every texel direction through the packet path of
    /// `packets` seen from `camera` (which must stand at `position` with that sun).
    ///
    /// A texel on a half's edge row at the horizon is shaded slightly inside its half (by the
    /// least angle, from 1e-9 rad up, that puts its f32 direction on that side for the
    /// per-pixel test), as is any texel whose f32 direction would fall on the other side.
    pub fn build(
        packets: &PacketScene,
        camera: &PacketCamera,
        position: DVec3,
        sun: DVec3,
        size: DirectionTableSize,
    ) -> DirectionTable {
        let base = packets.base;
        let position = base.clamp_camera(position);
        let frame = DirectionFrame::new(&base.shell, position, sun);
        let azimuths = column_azimuths(size.width);
        let texels = frame.shade_rows(
            size,
            RowShading::default,
            |shading, (ground, gamma), out| {
                let texel_row = TexelRow {
                    frame: &frame,
                    azimuths: &azimuths,
                    gamma,
                    ground,
                };
                shading.shade_row(packets, camera, &texel_row, out);
            },
        );
        DirectionTable::assemble(size, frame, texels, position, sun)
    }

    /// The table of `size` for a camera at `position` (km, already lifted as by
    /// [`Scene::clamp_camera`]) with the sun along `sun` (unit) over `shell`, each row's texels
    /// `[A_r, A_g, A_b, B_r, B_g, B_b, 0, 0]` written by `shade_row` from the row's directions
    /// ([`TableRowDirections`]), rows shared by rayon. Unlike [`Self::build`] the texels are
    /// shaded at their exact directions: a row shader marches each ray on the row's side.
    pub fn from_rows(
        shell: &Shell,
        position: DVec3,
        sun: DVec3,
        size: DirectionTableSize,
        shade_row: impl Fn(&TableRowDirections, &mut [f32x8]) + Sync,
    ) -> DirectionTable {
        let frame = DirectionFrame::new(shell, position, sun);
        let azimuths = column_azimuths(size.width);
        let texels = frame.shade_rows(
            size,
            Vec::new,
            |directions: &mut Vec<DVec3>, (ground, gamma), out| {
                let zenith = frame.zenith_sin_cos(gamma);
                directions.clear();
                directions.extend(azimuths.iter().map(|a| frame.direction_from(*a, zenith)));
                let row = TableRowDirections {
                    ground,
                    mu: zenith.1,
                    directions,
                };
                shade_row(&row, out);
            },
        );
        DirectionTable::assemble(size, frame, texels, position, sun)
    }

    /// The table of `size` and `frame` holding `texels`, shaded for `position` and `sun`.
    fn assemble(
        size: DirectionTableSize,
        frame: DirectionFrame,
        texels: Vec<f32x8>,
        position: DVec3,
        sun: DVec3,
    ) -> DirectionTable {
        let grid = LaneGrid::from_texels([size.height, size.width], texels)
            .expect("a direction table size makes a grid");
        DirectionTable {
            size,
            frame,
            lanes: DirectionFrameX8::new(&frame),
            grid,
            position,
            sun,
        }
    }

    /// [`Self::build`] with its own packet scene and camera.
    pub fn build_for(
        scene: &Scene,
        position: DVec3,
        sun: DVec3,
        size: DirectionTableSize,
    ) -> DirectionTable {
        let packets = PacketScene::new(scene);
        let camera = PacketCamera::new(scene, position, sun);
        DirectionTable::build(&packets, &camera, position, sun, size)
    }

    pub fn size(&self) -> DirectionTableSize {
        self.size
    }

    pub fn frame(&self) -> &DirectionFrame {
        &self.frame
    }

    /// The camera position (lifted) and the sun the table was shaded for.
    pub fn position(&self) -> DVec3 {
        self.position
    }

    pub fn sun(&self) -> DVec3 {
        self.sun
    }

    /// The texels (rows of the sky half, then of the ground half).
    pub fn grid(&self) -> &LaneGrid {
        &self.grid
    }

    /// `(A, B)` read at direction `d` on the sky or ground side: the scalar twin of
    /// [`Self::sample_x8`].
    pub fn sample(&self, d: DVec3, ground: bool) -> (DVec3, DVec3) {
        let (u, t) = self.frame.half_coord(d, ground);
        let half = self.size.half_rows();
        let row = t * (half - 1) as f64 + if ground { half as f64 } else { 0.0 };
        self.grid.sample(row, u * (self.size.width - 1) as f64)
    }

    /// `(A, B)` of 8 unit directions `d` on the sides `ground` (a mask), each lane's row
    /// clamped into its own half.
    #[inline(always)]
    pub fn sample_x8(&self, d: &Vec3x8, ground: f32x8) -> (Vec3x8, Vec3x8) {
        let (u, t) = self.lanes.half_coord_x8(d, ground);
        let half = self.size.half_rows();
        let scale = f32x8::splat((half - 1) as f32);
        let row = t.mul_add(scale, ground.blend(f32x8::splat(half as f32), f32x8::ZERO));
        let col = u * f32x8::splat((self.size.width - 1) as f32);
        self.grid.sample_x8(row, col)
    }

    /// Radiance reaching the camera along `view` (unit) from the table: `A + B·P_M(ν)`, 0 if
    /// the ray misses the atmosphere, plus the sun disc if `may_see_sun`
    /// ([`FrameBase::sun_disc_seen`]). The scalar twin of [`Self::radiance_x8`].
    pub fn radiance(&self, base: &FrameBase, view: DVec3, may_see_sun: bool) -> DVec3 {
        let disc = if may_see_sun {
            base.sun_disc_seen(self.position, view, self.sun)
        } else {
            DVec3::ZERO
        };
        let Some(ground) = base.ray_sides(self.position, view) else {
            return disc;
        };
        let (a, b) = self.sample(view, ground);
        let nu = view.dot(self.sun).clamp(-1.0, 1.0);
        a + b * cornette_shanks_phase(base.atmosphere.mie_phase_g, nu) + disc
    }

    /// Radiance along 8 rays `dir` (unit, SoA) from the table (twin of [`Self::radiance`]):
    /// each lane's side from [`PacketScene::ray_sides`] (`camera` must be the table's), the
    /// Mie phase at its own ν, the disc from [`PacketScene::sun_disc_seen`] if `may_see_sun`.
    #[inline(always)]
    pub fn radiance_x8(
        &self,
        packets: &PacketScene,
        camera: &PacketCamera,
        dir: &Vec3x8,
        may_see_sun: bool,
        _reads: &mut impl TableReads,
    ) -> Vec3x8 {
        let (inside, ground) = packets.ray_sides(camera, dir);
        let (a, b) = self.sample_x8(dir, ground);
        let nu = clamp_cosine(dir.dot(Vec3x8::splat(self.sun.as_vec3())));
        let l = b.mul_add(Vec3x8::splat_lanes(packets.mie_phase_fast(nu)), a);
        let l = Vec3x8::select(inside, l, Vec3x8::ZERO);
        if may_see_sun {
            l + packets.sun_disc_seen(camera, dir)
        } else {
            l
        }
    }
}

/// One row of a direction table as [`DirectionTable::from_rows`] hands it to a row shader:
/// its side of the horizon, the cosine `mu` of its directions' zenith angle at the camera
/// (one per row) and each column's unit direction.
pub struct TableRowDirections<'a> {
    pub ground: bool,
    pub mu: f64,
    pub directions: &'a [DVec3],
}

/// Working memory of one table row's shading (per rayon task).
#[derive(Default)]
struct RowShading {
    batch: PacketBatch,
    dirs: [Vec3x8; MAX_PACKETS],
    radiance: [Vec3x8; MAX_PACKETS],
    mie: [Vec3x8; MAX_PACKETS],
}

impl RowShading {
    /// Shades the texels `out` of one row, 8 columns per packet and up to [`MAX_PACKETS`]
    /// packets per batch (the last packet repeats the last column in its unused lanes).
    fn shade_row(
        &mut self,
        packets: &PacketScene,
        camera: &PacketCamera,
        row: &TexelRow,
        out: &mut [f32x8],
    ) {
        let last = out.len() - 1;
        for (batch_index, texels) in out.chunks_mut(8 * MAX_PACKETS).enumerate() {
            let x0 = batch_index * 8 * MAX_PACKETS;
            let packets_here = texels.len().div_ceil(8);
            for (i, dir) in self.dirs[..packets_here].iter_mut().enumerate() {
                let cols: [usize; 8] = std::array::from_fn(|lane| (x0 + 8 * i + lane).min(last));
                *dir = row.directions_on_side(packets, camera, cols);
            }
            packets.radiance_packets_without_mie_phase(
                &mut self.batch,
                camera,
                &self.dirs[..packets_here],
                row.ground,
                &mut DirectReads,
                &mut self.radiance[..packets_here],
                &mut self.mie[..packets_here],
            );
            for (i, chunk) in texels.chunks_mut(8).enumerate() {
                let a = self.radiance[i].to_array().map(|c| c.to_array());
                let b = self.mie[i].to_array().map(|c| c.to_array());
                for (lane, texel) in chunk.iter_mut().enumerate() {
                    *texel = f32x8::from([
                        a[0][lane], a[1][lane], a[2][lane], b[0][lane], b[1][lane], b[2][lane],
                        0.0, 0.0,
                    ]);
                }
            }
        }
    }
}

/// One row of texels to shade: its angle above the horizon and side, and every column's
/// azimuth `(cos φ, sin φ)`.
struct TexelRow<'a> {
    frame: &'a DirectionFrame,
    azimuths: &'a [(f64, f64)],
    gamma: f64,
    ground: bool,
}

impl TexelRow<'_> {
    /// The f32 directions of columns `cols`, each moved into the row's half (away from the
    /// horizon, by 1e-9 rad doubled until it is there, at most 64 times) where the per-pixel
    /// test ([`PacketScene::ray_sides`]) puts its f32 direction on the other side.
    fn directions_on_side(
        &self,
        packets: &PacketScene,
        camera: &PacketCamera,
        cols: [usize; 8],
    ) -> Vec3x8 {
        let frame = self.frame;
        let zenith = frame.zenith_sin_cos(self.gamma);
        let d: [Vec3; 8] = std::array::from_fn(|l| {
            frame
                .direction_from(self.azimuths[cols[l]], zenith)
                .as_vec3()
        });
        let mut dir = Vec3x8::from_lanes(d);
        let toward = if self.ground { -1.0 } else { 1.0 };
        let (mut gammas, mut step) = ([self.gamma; 8], 1e-9);
        for _ in 0..64 {
            let sides = crate::simd::mask_to_bools(packets.ray_sides(camera, &dir).1);
            if sides.iter().all(|s| *s == self.ground) {
                break;
            }
            let d: [Vec3; 8] = std::array::from_fn(|l| {
                if sides[l] != self.ground {
                    gammas[l] += toward * step;
                }
                let zenith = frame.zenith_sin_cos(gammas[l]);
                frame
                    .direction_from(self.azimuths[cols[l]], zenith)
                    .as_vec3()
            });
            dir = Vec3x8::from_lanes(d);
            step *= 2.0;
        }
        dir
    }
}

#[cfg(test)]
mod tests;

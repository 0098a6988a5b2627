//! Whole frames: the image is cut into tiles of [`TILE_WIDTH`] × [`TILE_HEIGHT`] pixels that
//! rayon shares between cores; each band of tile rows is a disjoint slice of the frame.
//! Shading is in 8-lane packets ([`super::packet`]) or, with [`FrameOptions::simd`] off, the
//! scalar oracle ([`super::shade`]) pixel by pixel.
//!
//! Before shading, each tile is classified from its corner rays so that a scene pays only
//! for what it shows ([`classify_tile`]): a tile no ray of which can meet the atmosphere is
//! black space (plus the sun disc if the sun is in it); a tile no ray of which can meet the
//! planet skips the ground and aerial perspective; a tile without the sun skips the disc.

use super::camera::{Camera, ImagePlane, Projection};
use super::coarse::{CoarseTile, PointGrid, ShadingRate, GROUP_TILE_ROWS};
use super::direction_table::DirectionTable;
use super::output::LinearImage;
use super::packet::{PacketBatch, PacketCamera, PacketScene, MAX_PACKETS};
use super::reads::{Cuts, DirectReads, Read, RecordedReads, TableReads};
use super::shade::{FrameBase, Scene};
use super::tonemap::{encode_rgb_to_u32, DisplayEncoder, ToneMapping};
use crate::simd::Vec3x8;
use glam::{DMat3, DVec3};
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};
use wide::f32x8;

pub use super::tile::{
    EDGE_CELL, EDGE_CELL_MARGIN, EDGE_CELL_MARGIN_PIXEL, TILE_HEIGHT, TILE_WIDTH,
};

/// What a tile needs to shade.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileClass {
    /// Some ray of the tile may meet the atmosphere.
    pub atmosphere: bool,
    /// Some ray of the tile may meet the planet.
    pub ground: bool,
    /// Some ray of the tile may point at the sun disc.
    pub sun: bool,
    /// Some ray of the tile may point at the sun disc or cross an edge: the horizon (the
    /// planet's edge) or, from above the atmosphere, the atmosphere's edge. A reduced
    /// shading rate shades such a tile at every pixel.
    pub edge: bool,
}

impl TileClass {
    /// Everything (classification off).
    pub const ALL: TileClass = TileClass {
        atmosphere: true,
        ground: true,
        sun: true,
        edge: true,
    };
}

/// Pixels around an [`EDGE_CELL`] within which an edge makes a reduced rate shade it at every
/// pixel: [`EDGE_CELL_MARGIN`] scaled by `min(1, k/k₀)` and rounded, `k = 2·tan(fov/2)/height`
/// the camera's pixel size on the image plane and `k₀` [`EDGE_CELL_MARGIN_PIXEL`]. The same
/// pixel distance from an edge is a smaller angle for smaller pixels, where the radiance
/// bends less between two shading points (measured in `docs/ARCHITECTURE.md`).
pub fn edge_cell_margin(camera: &Camera) -> usize {
    let pixel = 2.0 * camera.tan_half_fov / camera.height as f64;
    let scale = (pixel / EDGE_CELL_MARGIN_PIXEL).min(1.0);
    (EDGE_CELL_MARGIN as f64 * scale).round() as usize
}

/// Classifies the tile whose pixel centres span [x0, x1] × [y0, y1] (inclusive) by the cone
/// around its centre ray that holds its four corner rays: in a pinhole camera the rays through
/// a rectangle of the image plane all lie in that cone (the cone meets the plane in a convex
/// region that holds the four corners, so the rectangle). A sphere of radius R seen from the
/// camera at distance D subtends `asin(R/D)`; some ray of the cone (half-angle α, axis a) can
/// meet it iff `angle(a, centre) ≤ α + asin(R/D)`, and some ray of it may cross its edge iff
/// `|angle(a, centre) − asin(R/D)| ≤ α` — tested with a 1e-4 rad margin. Tiles of an
/// environment map go by their rows ([`classify_equirect_rows`]).
pub fn classify_tile(
    base: &FrameBase,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    rect: (usize, usize, usize, usize),
) -> TileClass {
    TileClassifier::new(*base, camera, sun, projection).classify(rect)
}

/// The per-frame part of [`classify_tile`]: the camera, the directions to the planet's centre
/// and to the sun, and the cosine and sine of the angular radii `asin(R/D)` of the planet and
/// of the atmosphere (`None` for a sphere the camera is inside) and of the sun's.
#[derive(Clone, Copy)]
struct TileClassifier<'a> {
    base: FrameBase<'a>,
    camera: &'a Camera,
    projection: Projection,
    to_centre: DVec3,
    sun: DVec3,
    sun_radius: CosSin,
    planet: Option<CosSin>,
    atmosphere: Option<CosSin>,
    /// The camera's [`edge_cell_margin`] (pixels).
    edge_margin: usize,
}

/// The margin (rad) of [`classify_tile`]'s angle tests.
const CLASSIFY_MARGIN_RAD: f64 = 1e-4;

/// An angle in [0, π] by its cosine and sine.
#[derive(Clone, Copy, Debug)]
struct CosSin {
    cos: f64,
    sin: f64,
}

impl CosSin {
    fn of(angle: f64) -> CosSin {
        let (sin, cos) = angle.sin_cos();
        CosSin { cos, sin }
    }

    /// `self + other` (both in [0, π]), `None` if the sum reaches π or more.
    fn plus(self, other: CosSin) -> Option<CosSin> {
        // a + b < π ⟺ cos a > cos(π − b) = −cos b.
        (self.cos > -other.cos).then_some(CosSin {
            cos: self.cos * other.cos - self.sin * other.sin,
            sin: self.sin * other.cos + self.cos * other.sin,
        })
    }

    /// `self − other` (both in [0, π]), `None` if it is zero or less.
    fn minus(self, other: CosSin) -> Option<CosSin> {
        (self.cos < other.cos).then_some(CosSin {
            cos: self.cos * other.cos + self.sin * other.sin,
            sin: self.sin * other.cos - self.cos * other.sin,
        })
    }
}

/// The cone around the centre ray of the pixels `[x0, x1] × [y0, y1]` that holds their four
/// corner rays: its axis (the normalised sum of the corner rays) and the cosine of its
/// half-angle (the smallest cosine of a corner ray to the axis).
fn corner_cone(camera: &Camera, (x0, y0, x1, y1): (usize, usize, usize, usize)) -> (DVec3, f64) {
    let corners = [
        camera.ray(x0, y0),
        camera.ray(x1, y0),
        camera.ray(x0, y1),
        camera.ray(x1, y1),
    ];
    let axis = (corners[0] + corners[1] + corners[2] + corners[3]).normalize();
    let min_cos = corners.iter().map(|c| c.dot(axis)).fold(1.0, f64::min);
    (axis, min_cos)
}

impl<'a> TileClassifier<'a> {
    fn new(
        base: FrameBase<'a>,
        camera: &'a Camera,
        sun: DVec3,
        projection: Projection,
    ) -> TileClassifier<'a> {
        let distance = camera.position.length();
        let shell = &base.shell;
        let radius = |r: f64| (r < distance).then(|| CosSin::of((r / distance).asin()));
        TileClassifier {
            base,
            camera,
            projection,
            to_centre: -camera.position / distance,
            sun,
            sun_radius: CosSin::of(base.atmosphere.sun_angular_radius_rad),
            planet: radius(shell.bottom_radius_km),
            atmosphere: radius(shell.top_radius_km),
            edge_margin: edge_cell_margin(camera),
        }
    }

    /// [`Self::classify`] of the rectangle `[x0, x1] × [y0, y1]` widened by the cells' margin
    /// ([`edge_cell_margin`]) on every side, clamped into the image.
    fn classify_widened(&self, (x0, y0, x1, y1): (usize, usize, usize, usize)) -> TileClass {
        let pad = self.edge_margin;
        let (last_x, last_y) = (self.camera.width - 1, self.camera.height - 1);
        self.classify((
            x0.saturating_sub(pad),
            y0.saturating_sub(pad),
            (x1 + pad).min(last_x),
            (y1 + pad).min(last_y),
        ))
    }

    /// The class of the tile whose pixel centres span `[x0, x1] × [y0, y1]`: the angle tests
    /// of [`classify_tile`] on cosines, `θ ≤ b ⟺ cos θ ≥ cos b` for angles in [0, π] (the
    /// sums and differences of angles from their cosines and sines, no arc cosine).
    fn classify(&self, (x0, y0, x1, y1): (usize, usize, usize, usize)) -> TileClass {
        if self.projection == Projection::Equirect {
            return classify_equirect_rows(&self.base, self.camera, self.sun, (y0, y1));
        }
        let (axis, min_cos) = corner_cone(self.camera, (x0, y0, x1, y1));
        // The half-angle widened by the margin.
        let cos = min_cos.clamp(-1.0, 1.0);
        let half_angle = CosSin {
            cos,
            sin: (1.0 - cos * cos).max(0.0).sqrt(),
        };
        let Some(reach) = half_angle.plus(CosSin::of(CLASSIFY_MARGIN_RAD)) else {
            return TileClass::ALL;
        };
        let cos_to_centre = axis.dot(self.to_centre);
        // θ ≤ reach + limb.
        let within = |cos_theta: f64, limb: CosSin| {
            reach.plus(limb).is_none_or(|bound| cos_theta >= bound.cos)
        };
        let may_meet = |limb: Option<CosSin>| limb.is_none_or(|l| within(cos_to_centre, l));
        // limb − reach ≤ θ ≤ limb + reach.
        let may_cross = |limb: Option<CosSin>| {
            limb.is_some_and(|l| {
                within(cos_to_centre, l)
                    && l.minus(reach)
                        .is_none_or(|bound| cos_to_centre <= bound.cos)
            })
        };
        let sun = within(axis.dot(self.sun), self.sun_radius);
        TileClass {
            atmosphere: may_meet(self.atmosphere),
            ground: may_meet(self.planet),
            sun,
            edge: sun || may_cross(self.planet) || may_cross(self.atmosphere),
        }
    }
}

/// What the tiles of rows `y0..=y1` of `camera`'s latitude–longitude map need to shade
/// ([`classify_tile`]): every row's centre lies at one elevation, so the tile
/// may meet the ground only if its lowest row looks below the geometric horizon
/// (`sin(elevation) ≤ −√(1 − R²/r²)`, `ray_intersects_ground`) and may hold the sun only if
/// its rows come within the sun's radius of the sun's elevation, each with a 1e-4 margin.
/// Every tile may meet the atmosphere.
pub fn classify_equirect_rows(
    base: &FrameBase,
    camera: &Camera,
    sun: DVec3,
    (y0, y1): (usize, usize),
) -> TileClass {
    const MARGIN: f64 = 1e-4;
    let height = camera.height as f64;
    let elevation = |y: usize| FRAC_PI_2 - PI * (y as f64 + 0.5) / height;
    let (highest, lowest) = (elevation(y0), elevation(y1));
    let r = base.clamp_camera(camera.position).length();
    let bottom = base.shell.bottom_radius_km;
    let horizon_mu = -(1.0 - (bottom / r).powi(2)).max(0.0).sqrt();
    let sun_elevation = sun.z.clamp(-1.0, 1.0).asin();
    let reach = base.atmosphere.sun_angular_radius_rad + MARGIN;
    TileClass {
        atmosphere: true,
        ground: lowest.sin() <= horizon_mu + MARGIN,
        sun: sun_elevation >= lowest - reach && sun_elevation <= highest + reach,
        // Reduced rates are for the pinhole camera's frames: a map's tiles are all shaded at
        // every pixel.
        edge: true,
    }
}

/// Radiance of one pixel ray in a tile of class `class` (equal to [`Scene::radiance`] for
/// every ray the class admits; the scalar twin of a packet's shading in
/// `Frame::shade_row_in_packets`).
#[inline]
pub fn shade_in_tile(
    scene: &Scene,
    class: TileClass,
    camera: DVec3,
    ray: DVec3,
    sun: DVec3,
) -> DVec3 {
    if !class.atmosphere {
        return space_radiance(&scene.base(), class, ray, sun);
    }
    scene.radiance_seen(camera, ray, sun, class.ground, class.sun)
}

/// Radiance of one pixel ray in a tile that cannot meet the atmosphere: only the sun disc,
/// unattenuated, if the tile may hold it.
fn space_radiance(base: &FrameBase, class: TileClass, ray: DVec3, sun: DVec3) -> DVec3 {
    if class.sun {
        base.sun_disc_radiance(ray.dot(sun))
    } else {
        DVec3::ZERO
    }
}

/// Renders linear radiance into `image` (its size sets the frame size; the camera's must
/// match), classifying tiles first.
pub fn render_linear(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    image: &mut LinearImage,
) {
    render_linear_with(
        scene,
        camera,
        sun,
        projection,
        image,
        FrameOptions::default(),
    )
}

/// How a frame is shaded (the defaults are the fast path; the tests switch parts off).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameOptions {
    /// Classify tiles before shading ([`classify_tile`]).
    pub classify: bool,
    /// Shade in 8-lane packets ([`PacketScene`]); when false every pixel takes the scalar
    /// path.
    pub simd: bool,
}

impl Default for FrameOptions {
    fn default() -> Self {
        FrameOptions {
            classify: true,
            simd: true,
        }
    }
}

/// [`render_linear`] with explicit [`FrameOptions`].
pub fn render_linear_with(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    image: &mut LinearImage,
    options: FrameOptions,
) {
    Frame::new(scene, camera, sun, projection, options).render_linear(image);
}

/// Renders a frame like [`render_linear`] (packet path) and returns, per band of tile rows,
/// every table read it made, in order, and the camera's cuts: the input of the `bench`
/// roofline ([`replay_table_reads`]).
pub fn record_table_reads(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
) -> (Vec<RecordedReads>, PacketCamera) {
    let options = FrameOptions::default();
    let frame = Frame::new(scene, camera, sun, projection, options);
    let mut image = LinearImage::new(camera.width, camera.height);
    // At every pixel, each task is one band of tile rows.
    let bands = image
        .rgb
        .par_chunks_mut(camera.width * 3 * frame.rows_per_task())
        .enumerate()
        .map(|(band, rows)| {
            let mut reads = RecordedReads::default();
            with_row_buffers(|buffers| frame.shade_task(band, rows, buffers, &mut reads));
            reads
        })
        .collect();
    (bands, frame.packet_camera)
}

/// One frame being rendered: everything a band of tile rows needs to be shaded (the packet
/// scene and camera, the ray directions, the colour matrix, where pixels get their radiance),
/// then rendered by [`Frame::render_linear`], [`Frame::render_display`] or
/// [`Frame::render_display_only`] with bands of tile rows shared by rayon.
pub struct Frame<'a> {
    /// The scene of the per-pixel path (`None`: a frame from a direction table only).
    scene: Option<&'a Scene<'a>>,
    base: FrameBase<'a>,
    camera: &'a Camera,
    sun: DVec3,
    projection: Projection,
    options: FrameOptions,
    packets: PacketScene<'a>,
    packet_camera: PacketCamera,
    rays: PacketRays<'a>,
    /// The frame's colour matrix ([`Scene::frame_colour_matrix`]) as it is (for the scalar
    /// path) and in lanes (`None`: frames as shaded).
    colour: Option<(DMat3, ColourMatrixX8)>,
    /// Where the pixels that see the atmosphere get their radiance.
    source: PixelSource<'a>,
    /// How densely tiles without an edge are shaded ([`super::coarse`]).
    rate: ShadingRate,
    classifier: TileClassifier<'a>,
}

/// Where the pixels of a frame get their radiance.
#[derive(Clone, Copy, Debug, Default)]
pub enum PixelSource<'t> {
    /// Every pixel through the per-pixel path ([`PacketScene::radiance_packets`], or the
    /// scalar [`shade_in_tile`]).
    #[default]
    PerPixel,
    /// Every pixel read from the direction table of the frame's camera position and sun
    /// ([`DirectionTable::radiance_x8`], or the scalar [`DirectionTable::radiance`]).
    Table(&'t DirectionTable),
}

/// A 3×3 colour matrix `K` splatted into lanes: `apply` is `K · L` for 8 pixels (9 FMAs).
#[derive(Clone, Copy)]
struct ColourMatrixX8([Vec3x8; 3]);

impl ColourMatrixX8 {
    fn new(k: DMat3) -> ColourMatrixX8 {
        // Row i of K.
        ColourMatrixX8(std::array::from_fn(|i| Vec3x8::splat(k.row(i).as_vec3())))
    }

    /// `K · l`: each row `(k0, k1, k2)` gives `k2·l.z + (k1·l.y + k0·l.x)`.
    #[inline(always)]
    fn apply(&self, l: Vec3x8) -> Vec3x8 {
        let row = |k: &Vec3x8| k.z.mul_add(l.z, k.y.mul_add(l.y, k.x * l.x));
        Vec3x8::new(row(&self.0[0]), row(&self.0[1]), row(&self.0[2]))
    }
}

impl<'a> Frame<'a> {
    /// The frame of `camera` with the sun along `sun` over `scene`, shaded per pixel.
    pub fn new(
        scene: &'a Scene<'a>,
        camera: &'a Camera,
        sun: DVec3,
        projection: Projection,
        options: FrameOptions,
    ) -> Frame<'a> {
        Frame {
            scene: Some(scene),
            base: scene.base(),
            camera,
            sun,
            projection,
            options,
            packets: PacketScene::new(scene),
            packet_camera: PacketCamera::new(scene, camera.position, sun),
            rays: PacketRays::new(camera, projection),
            colour: scene
                .frame_colour_matrix(camera.position, sun)
                .map(|k| (k, ColourMatrixX8::new(k))),
            source: PixelSource::PerPixel,
            rate: ShadingRate::Full,
            classifier: TileClassifier::new(scene.base(), camera, sun, projection),
        }
    }

    /// This shader with tiles without an edge shaded at `rate` (perspective frames with
    /// classification on; any other frame is shaded at every pixel).
    pub fn with_rate(mut self, rate: ShadingRate) -> Frame<'a> {
        self.rate = rate;
        self
    }

    /// The frame of `camera` read from `table` (shaded for the camera's position and the sun
    /// it holds) over `base`, with no per-pixel path: the frame of a method that has no
    /// Bruneton tables (Hillaire's, [`crate::hillaire`]).
    pub fn from_table(
        base: FrameBase<'a>,
        table: &'a DirectionTable,
        camera: &'a Camera,
        projection: Projection,
        options: FrameOptions,
    ) -> Frame<'a> {
        let sun = table.sun();
        debug_assert_eq!(
            table.position(),
            base.clamp_camera(camera.position),
            "a direction table of another camera position"
        );
        Frame {
            scene: None,
            base,
            camera,
            sun,
            projection,
            options,
            packets: PacketScene::for_base(base),
            packet_camera: PacketCamera::for_base(&base, camera.position, sun),
            rays: PacketRays::new(camera, projection),
            colour: base
                .frame_colour_matrix(camera.position, sun)
                .map(|k| (k, ColourMatrixX8::new(k))),
            source: PixelSource::Table(table),
            rate: ShadingRate::Full,
            classifier: TileClassifier::new(base, camera, sun, projection),
        }
    }

    /// This shader reading its pixels from `source`; a direction table must be the one of
    /// the frame's camera position and sun.
    pub fn with_source(mut self, source: PixelSource<'a>) -> Frame<'a> {
        if let PixelSource::Table(table) = source {
            debug_assert_eq!(
                (table.position(), table.sun()),
                (self.base.clamp_camera(self.camera.position), self.sun),
                "a direction table of another camera position or sun"
            );
        }
        self.source = source;
        self
    }

    /// The frame's packet scene and packet camera (what a direction table of this frame is
    /// shaded with).
    pub fn packets(&self) -> (&PacketScene<'a>, &PacketCamera) {
        (&self.packets, &self.packet_camera)
    }

    /// Renders linear radiance into `image` (the camera's size).
    pub fn render_linear(&self, image: &mut LinearImage) {
        let camera = self.camera;
        debug_assert_eq!((camera.width, camera.height), (image.width, image.height));
        let rows = self.rows_per_task();
        image
            .rgb
            .par_chunks_mut(camera.width * 3 * rows)
            .enumerate()
            .for_each(|(task, rows)| {
                with_row_buffers(|buffers| self.shade_task(task, rows, buffers, &mut DirectReads))
            });
    }

    /// Renders linear radiance into `scratch` and tone-mapped 0x00RRGGBB pixels into `out`
    /// (see [`render_display`]).
    pub fn render_display(&self, tone: &ToneMapping, scratch: &mut LinearImage, out: &mut [u32]) {
        let camera = self.camera;
        self.check_display_buffer(out);
        debug_assert_eq!(
            (camera.width, camera.height),
            (scratch.width, scratch.height)
        );
        let width = scratch.width;
        let display = Display::new(tone);
        let rows = self.rows_per_task();
        scratch
            .rgb
            .par_chunks_mut(width * 3 * rows)
            .zip(out.par_chunks_mut(width * rows))
            .enumerate()
            .for_each(|(task, (linear, pixels))| {
                let out = BandOut {
                    linear: Some(linear),
                    display: Some((pixels, &display)),
                };
                with_row_buffers(|buffers| {
                    self.shade_task_into(task, out, buffers, &mut DirectReads)
                });
            });
    }

    /// Renders tone-mapped pixels into `out` without a linear frame (see
    /// [`render_display_only`]).
    pub fn render_display_only(&self, tone: &ToneMapping, out: &mut [u32]) {
        self.check_display_buffer(out);
        let display = Display::new(tone);
        let rows = self.rows_per_task();
        out.par_chunks_mut(self.camera.width * rows)
            .enumerate()
            .for_each(|(task, pixels)| {
                let out = BandOut {
                    linear: None,
                    display: Some((pixels, &display)),
                };
                with_row_buffers(|buffers| {
                    self.shade_task_into(task, out, buffers, &mut DirectReads)
                });
            });
    }

    /// Panics unless `out` holds one pixel per pixel of the camera.
    fn check_display_buffer(&self, out: &[u32]) {
        let (w, h) = (self.camera.width, self.camera.height);
        assert_eq!(out.len(), w * h, "display buffer size for {w}x{h}");
    }

    /// Shades task `task` ([`Self::rows_per_task`]) into `rows` (RGB, whole image rows).
    fn shade_task(
        &self,
        task: usize,
        rows: &mut [f32],
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let out = BandOut {
            linear: Some(rows),
            display: None,
        };
        self.shade_task_into(task, out, buffers, reads)
    }

    /// Whether tiles without an edge are shaded at a reduced rate (perspective frames with
    /// classification on).
    fn coarse_tiles(&self) -> bool {
        self.rate.step() > 1 && self.options.classify && self.projection == Projection::Perspective
    }

    /// Image rows per rayon task: a band of tile rows, or a group of them at a reduced rate
    /// (whose shading points are shaded once for the group, [`PointGrid`]).
    fn rows_per_task(&self) -> usize {
        if self.coarse_tiles() {
            TILE_HEIGHT * GROUP_TILE_ROWS
        } else {
            TILE_HEIGHT
        }
    }

    /// Shades task `task` of the frame (rows `task · rows_per_task()..`) into `out`.
    fn shade_task_into(
        &self,
        task: usize,
        out: BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        if self.coarse_tiles() {
            self.shade_group_into(task, out, buffers, reads)
        } else {
            self.shade_band_into(task, out, buffers, reads)
        }
    }

    /// Shades band `band` of tile rows into `out`, tile by tile at every pixel: linear RGB
    /// and/or tone-mapped pixels, each tile row written as soon as it is shaded (in packets,
    /// the display pixels straight from the packet's lanes); empty tiles get black without
    /// either.
    fn shade_band_into(
        &self,
        band: usize,
        mut out: BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let width = self.camera.width;
        let y0 = band * TILE_HEIGHT;
        for x0 in (0..width).step_by(TILE_WIDTH) {
            let x1 = (x0 + TILE_WIDTH).min(width) - 1;
            self.shade_tile_full((x0, x1), y0, &mut out, buffers, reads);
        }
    }

    /// Shades group `group` of [`GROUP_TILE_ROWS`] tile rows into `out` at the frame's reduced
    /// rate: plans every tile by its block of [`BLOCK_TILES`] or, where that holds an edge, by
    /// the rectangle its own shading points reach ([`Self::plan_tile`]), shades the points the
    /// tiles and cells without an edge read (each once, [`PointGrid`]), then fills those from
    /// them ([`CoarseTile`]) and shades the rest at every pixel.
    fn shade_group_into(
        &self,
        group: usize,
        mut out: BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let camera = self.camera;
        let width = camera.width;
        let height = out.height(width);
        let y0 = group * TILE_HEIGHT * GROUP_TILE_ROWS;
        let step = self.rate.step();
        let tiles = width.div_ceil(TILE_WIDTH);
        let bands = height.div_ceil(TILE_HEIGHT);
        let size = (width, camera.height);
        let tile_columns = |t: usize| (t * TILE_WIDTH, ((t + 1) * TILE_WIDTH).min(width) - 1);
        let band_rows = |b: usize| {
            let first = y0 + b * TILE_HEIGHT;
            (first, (first + TILE_HEIGHT).min(y0 + height) - 1)
        };
        let RowBuffers {
            grid, tile_plans, ..
        } = buffers;
        grid.set_group((y0, y0 + height - 1), size, step);
        tile_plans.clear();
        tile_plans.resize(bands * tiles, TilePlan::Full);
        for first in (0..tiles).step_by(BLOCK_TILES) {
            let block = first..(first + BLOCK_TILES).min(tiles);
            let last_band = band_rows(bands - 1);
            let (x_end, y_end) =
                CoarseTile::reach_of(tile_columns(block.end - 1), last_band, size, step);
            // The block's tiles' points' rectangles, widened by the cells' margin.
            let block_rect = (first * TILE_WIDTH, y0, x_end, y_end);
            let class = self.classifier.classify_widened(block_rect);
            let smooth = class.atmosphere && !class.edge;
            for b in 0..bands {
                for t in block.clone() {
                    let plan = if smooth {
                        TilePlan::Reduced
                    } else {
                        self.plan_tile(tile_columns(t), band_rows(b))
                    };
                    if !matches!(plan, TilePlan::Full) {
                        grid.mark_tile(b, t);
                    }
                    tile_plans[b * tiles + t] = plan;
                }
            }
        }
        let display = out.display.as_ref().map(|(_, display)| *display);
        self.shade_grid_points(out.linear.is_some(), display, buffers, reads);
        for b in 0..bands {
            let (r0, r1) = (b * TILE_HEIGHT, (b * TILE_HEIGHT + TILE_HEIGHT).min(height));
            let mut band = BandOut {
                linear: out
                    .linear
                    .as_deref_mut()
                    .map(|rows| &mut rows[r0 * width * 3..r1 * width * 3]),
                display: out
                    .display
                    .as_mut()
                    .map(|(pixels, display)| (&mut pixels[r0 * width..r1 * width], *display)),
            };
            for t in 0..tiles {
                let columns = tile_columns(t);
                let plan = buffers.tile_plans[b * tiles + t];
                if let TilePlan::Full = plan {
                    self.shade_tile_full(columns, band_rows(b).0, &mut band, buffers, reads);
                    continue;
                }
                let whole = columns.0 + TILE_WIDTH < width && band_rows(b).0 + TILE_HEIGHT < size.1;
                match (&mut band, self.options.simd && whole) {
                    (
                        BandOut {
                            linear: None,
                            display: Some((pixels, _)),
                        },
                        true,
                    ) => buffers
                        .grid
                        .fill_display_tile((b, t), &mut pixels[columns.0..], width),
                    _ => {
                        let coarse = &mut buffers.coarse;
                        coarse.set_tile(columns, band_rows(b), size, step);
                        debug_assert_eq!(
                            coarse.reach(),
                            CoarseTile::reach_of(columns, band_rows(b), size, step)
                        );
                        self.fill_tile_coarse((b, t), columns, &mut band, buffers);
                    }
                }
                if let TilePlan::Mixed(cells) = plan {
                    self.shade_edge_cells(
                        cells,
                        columns,
                        band_rows(b).0,
                        &mut band,
                        buffers,
                        reads,
                    );
                }
            }
        }
    }

    /// The plan at the frame's reduced rate of the tile of pixels `x0..=x1` × `y0..=y1`, by the
    /// class of its points' rectangle: filled from the points without an edge, cell by cell
    /// with one ([`Self::plan_edge_tile`]), shaded (or black) if it cannot meet the
    /// atmosphere.
    fn plan_tile(&self, (x0, x1): (usize, usize), (y0, y1): (usize, usize)) -> TilePlan {
        let size = (self.camera.width, self.camera.height);
        let (x_end, y_end) = CoarseTile::reach_of((x0, x1), (y0, y1), size, self.rate.step());
        let class = self.classifier.classify((x0, y0, x_end, y_end));
        match (class.atmosphere, class.edge) {
            (true, false) => TilePlan::Reduced,
            (true, true) => self.plan_edge_tile(class, (x0, x1), (y0, y1)),
            (false, _) => TilePlan::Full,
        }
    }

    /// The plan of a tile of class `class` (from its points' rectangle) with an edge: each of
    /// its [`EDGE_CELL`]-pixel square cells classified by the rectangle of its own points
    /// (its pixels and the next column and row) widened by [`edge_cell_margin`] pixels on
    /// every side, clamped into the image. A cell that may meet the atmosphere with no edge
    /// in that rectangle is filled from the points; one that may meet neither the atmosphere
    /// nor the sun is black; the rest are shaded at every pixel.
    fn plan_edge_tile(
        &self,
        class: TileClass,
        (x0, x1): (usize, usize),
        (y0, y1): (usize, usize),
    ) -> TilePlan {
        let mut cells = EdgeCells {
            class,
            shaded: 0,
            black: 0,
        };
        for (row, cy) in (y0..=y1).step_by(EDGE_CELL).enumerate() {
            for (column, cx) in (x0..=x1).step_by(EDGE_CELL).enumerate() {
                let cell_points = (cx, cy, cx + EDGE_CELL, cy + EDGE_CELL);
                let cell = self.classifier.classify_widened(cell_points);
                let bit = 1 << (row * CELLS_PER_TILE_ROW + column);
                if !cell.atmosphere && !cell.sun {
                    cells.black |= bit;
                } else if !cell.atmosphere || cell.edge {
                    cells.shaded |= bit;
                }
            }
        }
        let all = (x1 + 1 - x0).div_ceil(EDGE_CELL) * (y1 + 1 - y0).div_ceil(EDGE_CELL);
        if cells.shaded.count_ones() + cells.black.count_ones() == all as u32 {
            TilePlan::Full
        } else {
            TilePlan::Mixed(cells)
        }
    }

    /// Over a tile filled from its points (columns `x0..=x1` of the band starting at row
    /// `y0`, `out`), shades its cells with an edge at every pixel (in runs of neighbouring
    /// cells, with the tile's class) and blackens its empty ones.
    fn shade_edge_cells(
        &self,
        cells: EdgeCells,
        (x0, x1): (usize, usize),
        y0: usize,
        out: &mut BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let width = self.camera.width;
        let band_height = out.height(width);
        for dy in 0..band_height {
            let row_bits = (dy / EDGE_CELL) * CELLS_PER_TILE_ROW;
            let kind = |column: usize| {
                let bit = 1 << (row_bits + column);
                (cells.shaded & bit != 0, cells.black & bit != 0)
            };
            let columns = (x1 + 1 - x0).div_ceil(EDGE_CELL);
            let mut column = 0;
            while column < columns {
                let (shaded, black) = kind(column);
                if !shaded && !black {
                    column += 1;
                    continue;
                }
                let first = column;
                while column < columns && kind(column) == (shaded, black) {
                    column += 1;
                }
                let run = (
                    x0 + first * EDGE_CELL,
                    (x0 + column * EDGE_CELL).min(x1 + 1) - 1,
                );
                let class = (!black).then_some(cells.class);
                self.shade_run_into(class, (y0, dy), run, out, buffers, reads);
            }
        }
    }

    /// Shades pixels `x0..=x1` of row `dy` of the band starting at image row `y0` (`out`)
    /// in a tile of class `class` ([`Self::shade_run`]), or blackens them if `class` is
    /// `None` (empty space).
    fn shade_run_into(
        &self,
        class: Option<TileClass>,
        (y0, dy): (usize, usize),
        (x0, x1): (usize, usize),
        out: &mut BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let row = dy * self.camera.width;
        let linear = out
            .linear
            .as_deref_mut()
            .map(|rows| &mut rows[(row + x0) * 3..(row + x1 + 1) * 3]);
        let display = out
            .display
            .as_mut()
            .map(|(pixels, enc)| (&mut pixels[row + x0..=row + x1], *enc));
        let Some(class) = class else {
            if let Some(pixels) = linear {
                pixels.fill(0.0);
            }
            if let Some((pixels, enc)) = display {
                pixels.fill(enc.black);
            }
            return;
        };
        self.shade_run(class, y0 + dy, (x0, x1), linear, display, buffers, reads);
    }

    /// Shades the tile of columns `x0..=x1` of the band starting at row `y0` (`out`) at every
    /// pixel, classified by its own rectangle.
    fn shade_tile_full(
        &self,
        (x0, x1): (usize, usize),
        y0: usize,
        out: &mut BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let width = self.camera.width;
        let band_height = out.height(width);
        let class = if self.options.classify {
            let rect = (x0, y0, x1, y0 + band_height - 1);
            self.classifier.classify(rect)
        } else {
            TileClass::ALL
        };
        // Empty space: black, nothing to shade.
        let class = (class.atmosphere || class.sun).then_some(class);
        for dy in 0..band_height {
            self.shade_run_into(class, (y0, dy), (x0, x1), out, buffers, reads);
        }
    }

    /// Shades pixels `x0..=x1` (at most a tile row) of image row `y` in a tile of class
    /// `class` into `linear` (RGB) and/or `display`: in packets, or pixel by pixel by the
    /// scalar path with [`FrameOptions::simd`] off.
    #[allow(clippy::too_many_arguments)] // the run, its class and its two outputs
    fn shade_run(
        &self,
        class: TileClass,
        y: usize,
        (x0, x1): (usize, usize),
        linear: Option<&mut [f32]>,
        mut display: Option<(&mut [u32], &Display)>,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        if self.options.simd {
            self.shade_row_in_packets(class, y, x0, x1, linear, display, buffers, reads);
            return;
        }
        // Scalar shading of a run without a linear output goes through this buffer.
        let mut row_buffer = [0.0f32; TILE_WIDTH * 3];
        let pixels = match linear {
            Some(pixels) => pixels,
            None => &mut row_buffer[..(x1 + 1 - x0) * 3],
        };
        for (x, px) in (x0..=x1).zip(pixels.chunks_exact_mut(3)) {
            let ray = self.camera.ray_in(self.projection, x, y);
            px.copy_from_slice(&self.scalar_radiance(class, ray));
        }
        if let Some((out, enc)) = display.as_mut() {
            encode_rgb_to_u32(pixels, out, enc.tone);
        }
    }

    /// Shades pixels x0..=x1 of image row `y` 8 at a time into `linear` (RGB) and/or `display`
    /// (tone-mapped); the last packet repeats the last pixel in its unused lanes and writes
    /// only the used ones.
    #[allow(clippy::too_many_arguments)] // the row, its class and its two outputs
    fn shade_row_in_packets(
        &self,
        class: TileClass,
        y: usize,
        x0: usize,
        x1: usize,
        linear: Option<&mut [f32]>,
        display: Option<(&mut [u32], &Display)>,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let n = x1 + 1 - x0;
        let packets = n.div_ceil(8);
        debug_assert!(packets <= MAX_PACKETS);
        let camera = &self.packet_camera;
        let RowBuffers { batch, dirs, l, .. } = buffers;
        let rays = self.rays.row(y);
        if let (PixelSource::Table(table), true) = (self.source, class.atmosphere) {
            for (i, l) in l[..packets].iter_mut().enumerate() {
                let dir = rays.directions_fast(x0 + i * 8, x1);
                *l = table.radiance_x8(&self.packets, camera, &dir, class.sun, reads);
            }
        } else if class.atmosphere {
            for (i, dir) in dirs[..packets].iter_mut().enumerate() {
                *dir = rays.directions(x0 + i * 8, x1);
            }
            self.packets.radiance_packets(
                batch,
                camera,
                &dirs[..packets],
                class.ground,
                class.sun,
                reads,
                &mut l[..packets],
            );
        } else {
            for (i, l) in l[..packets].iter_mut().enumerate() {
                let dir = rays.directions(x0 + i * 8, x1);
                *l = self.packets.space_radiance(camera, dir);
            }
        }
        if let Some((_, k)) = &self.colour {
            for l in &mut l[..packets] {
                *l = k.apply(*l);
            }
        }
        write_packets(&l[..packets], n, linear, display);
    }

    /// Fills tile `tile` of tile row `band` of the group (columns `x0..=x1` of band `out`,
    /// its points set by [`CoarseTile::set_tile`]) from the group's shading points: every
    /// pixel interpolated from them ([`CoarseTile`]).
    fn fill_tile_coarse(
        &self,
        (band, tile): (usize, usize),
        (x0, x1): (usize, usize),
        out: &mut BandOut,
        buffers: &mut RowBuffers,
    ) {
        let width = self.camera.width;
        let (linear, display) = (out.linear.is_some(), out.display.is_some());
        let coarse = &mut buffers.coarse;
        coarse.load_points(&buffers.grid, (band, tile), linear, display);
        coarse.interpolate_across(x1 + 1 - x0, linear, display);
        for dy in 0..out.height(width) {
            let row = dy * width;
            if let Some(rows) = out.linear.as_deref_mut() {
                let pixels = &mut rows[(row + x0) * 3..(row + x1 + 1) * 3];
                for (dx, px) in pixels.chunks_exact_mut(3).enumerate() {
                    px.copy_from_slice(&coarse.pixel(dx, dy));
                }
            }
            if let Some((pixels, _)) = out.display.as_mut() {
                let pixels = &mut pixels[row + x0..=row + x1];
                if self.options.simd {
                    coarse.display_row(dy, pixels);
                } else {
                    for (dx, px) in pixels.iter_mut().enumerate() {
                        *px = coarse.display(dx, dy);
                    }
                }
            }
        }
    }

    /// Shades the needed shading points of the group ([`PointGrid::needed`]), runs of needed
    /// packets of a point row up to [`MAX_PACKETS`] at a time, with their display codes if
    /// `display`. Every point may see the ground (the ground is shaded only in lanes whose
    /// ray meets it, so this equals the shading with its tile's class) and none the sun
    /// (a tile that may see the sun holds an edge).
    fn shade_grid_points(
        &self,
        linear: bool,
        display: Option<&Display>,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let RowBuffers {
            batch,
            dirs,
            l,
            grid,
            ..
        } = buffers;
        let class = TileClass {
            atmosphere: true,
            ground: true,
            sun: false,
            edge: false,
        };
        let camera = &self.packet_camera;
        let packets = grid.packets();
        for j in 0..grid.rows().len() {
            let y = grid.rows()[j];
            if !self.options.simd {
                self.shade_grid_row_scalar(display, grid, j, class);
                continue;
            }
            let rays = self.rays.row(y);
            let mut p = 0;
            while p < packets {
                if !grid.needed(j, p) {
                    p += 1;
                    continue;
                }
                // A run of needed packets, at most a batch.
                let first = p;
                while p < packets && p - first < MAX_PACKETS && grid.needed(j, p) {
                    p += 1;
                }
                let n = p - first;
                match self.source {
                    PixelSource::Table(table) => {
                        for (k, l) in l[..n].iter_mut().enumerate() {
                            let dir = rays.directions_at_fast(grid.lane_columns(first + k));
                            *l = table.radiance_x8(&self.packets, camera, &dir, false, reads);
                        }
                    }
                    PixelSource::PerPixel => {
                        for (k, dir) in dirs[..n].iter_mut().enumerate() {
                            *dir = rays.directions_at(grid.lane_columns(first + k));
                        }
                        let (dirs, l) = (&dirs[..n], &mut l[..n]);
                        self.packets
                            .radiance_packets(batch, camera, dirs, true, false, reads, l);
                    }
                }
                for (k, l) in l[..n].iter_mut().enumerate() {
                    if let Some((_, matrix)) = &self.colour {
                        *l = matrix.apply(*l);
                    }
                    let codes = display.map(|d| d.encoder.encode_x8(l));
                    grid.set_packet(j, first + k, codes, linear.then_some(&*l));
                }
            }
        }
    }

    /// The radiance of pixel ray `ray` in a tile of class `class` by the scalar path (the
    /// table's scalar read, [`shade_in_tile`], or empty space), through the frame's colour
    /// matrix.
    fn scalar_radiance(&self, class: TileClass, ray: DVec3) -> [f32; 3] {
        let (base, sun) = (&self.base, self.sun);
        let l = match (self.source, self.scene) {
            (PixelSource::Table(table), _) if class.atmosphere => {
                table.radiance(base, ray, class.sun)
            }
            (PixelSource::PerPixel, Some(scene)) => {
                shade_in_tile(scene, class, self.camera.position, ray, sun)
            }
            _ => space_radiance(base, class, ray, sun),
        };
        let l = self.colour.map_or(l, |(k, _)| k * l);
        l.as_vec3().to_array()
    }

    /// The scalar twin of [`Self::shade_grid_points`] for point row `j` of `grid`: each
    /// needed point through [`Camera::ray_in`] and [`shade_in_tile`] (or the table's scalar
    /// read) in tiles of class `class`.
    fn shade_grid_row_scalar(
        &self,
        display: Option<&Display>,
        grid: &mut PointGrid,
        j: usize,
        class: TileClass,
    ) {
        let y = grid.rows()[j];
        for p in 0..grid.packets() {
            if !grid.needed(j, p) {
                continue;
            }
            let columns = grid.lane_columns(p);
            for i in grid.points_in_packet(p) {
                let ray = self.camera.ray_in(self.projection, columns[i - 8 * p], y);
                let rgb = self.scalar_radiance(class, ray);
                let mut code = [0u32];
                if let Some(display) = display {
                    encode_rgb_to_u32(&rgb, &mut code, display.tone);
                }
                grid.set_point(j, i, code[0], rgb);
            }
        }
    }
}

/// Writes the radiance `l` of `n` pixels (8 per packet; the last packet's unused lanes are not
/// written) into `linear` (RGB) and/or `display` (tone-mapped from the lanes).
fn write_packets(
    l: &[Vec3x8],
    n: usize,
    mut linear: Option<&mut [f32]>,
    mut display: Option<(&mut [u32], &Display)>,
) {
    for (i, l) in l.iter().enumerate() {
        let used = (n - i * 8).min(8);
        if let Some(pixels) = linear.as_deref_mut() {
            let lanes = l.to_array().map(|c| c.to_array());
            let chunk = &mut pixels[i * 24..i * 24 + used * 3];
            for (lane, px) in chunk.chunks_exact_mut(3).enumerate() {
                px.copy_from_slice(&[lanes[0][lane], lanes[1][lane], lanes[2][lane]]);
            }
        }
        if let Some((pixels, enc)) = display.as_mut() {
            let encoded = enc.encoder.encode_x8(l);
            if used == 8 {
                // A fixed-size copy: one vector store rather than a call to memcpy.
                pixels[i * 8..i * 8 + 8].copy_from_slice(&encoded);
            } else {
                pixels[i * 8..i * 8 + used].copy_from_slice(&encoded[..used]);
            }
        }
    }
}

thread_local! {
    /// Each thread's [`RowBuffers`], kept from frame to frame (tens of kilobytes that would
    /// otherwise be cleared for every band).
    static ROW_BUFFERS: std::cell::RefCell<Option<Box<RowBuffers>>> =
        const { std::cell::RefCell::new(None) };
}

/// Runs `f` with this thread's [`RowBuffers`] (made on first use).
fn with_row_buffers<R>(f: impl FnOnce(&mut RowBuffers) -> R) -> R {
    ROW_BUFFERS.with(|cell| {
        let mut slot = cell.borrow_mut();
        f(slot.get_or_insert_with(Box::default))
    })
}

/// Working memory of [`Frame::shade_row_in_packets`] and [`Frame::shade_tile_coarse`],
/// reused from tile row to tile row: the packets' stages, directions and radiance, and the
/// shading points of a tile at a reduced rate.
#[derive(Default)]
struct RowBuffers {
    batch: PacketBatch,
    dirs: [Vec3x8; MAX_PACKETS],
    l: [Vec3x8; MAX_PACKETS],
    coarse: Box<CoarseTile>,
    /// The shading points of a group of tile rows at a reduced rate, and which of its tiles
    /// (`[band · tiles + tile]`) are filled from them.
    grid: PointGrid,
    tile_plans: Vec<TilePlan>,
}

/// How a frame at a reduced rate shades a tile.
#[derive(Clone, Copy, Debug)]
enum TilePlan {
    /// Every pixel shaded (or the tile is black space).
    Full,
    /// Filled from the shading points.
    Reduced,
    /// Filled from the shading points, then some cells shaded or blackened.
    Mixed(EdgeCells),
}

/// Tiles along a tile row of a group at a reduced rate classified together first: if the
/// block's points' rectangle, widened by the cells' margin, holds no edge, none of its tiles'
/// does.
const BLOCK_TILES: usize = 4;

/// Cells along a tile row.
const CELLS_PER_TILE_ROW: usize = TILE_WIDTH / EDGE_CELL;
const _: () = assert!(CELLS_PER_TILE_ROW * TILE_HEIGHT.div_ceil(EDGE_CELL) <= 16);

/// The cells of a tile with an edge (bit `row · CELLS_PER_TILE_ROW + column`) that are shaded at
/// every pixel or black, and the tile's class.
#[derive(Clone, Copy, Debug)]
struct EdgeCells {
    class: TileClass,
    shaded: u16,
    black: u16,
}

/// The display transform of a frame: the tone mapping (for the scalar path), its packet
/// encoder and the pixel value of black.
struct Display<'t> {
    tone: &'t ToneMapping,
    encoder: DisplayEncoder,
    black: u32,
}

impl<'t> Display<'t> {
    fn new(tone: &'t ToneMapping) -> Display<'t> {
        let encoder = DisplayEncoder::new(tone);
        Display {
            tone,
            encoder,
            black: encoder.black(),
        }
    }
}

/// What a band of tile rows is shaded into: linear RGB rows (`3·width` floats per row) and/or
/// display pixels (`width` per row), at least one of them.
struct BandOut<'b, 't> {
    linear: Option<&'b mut [f32]>,
    display: Option<(&'b mut [u32], &'b Display<'t>)>,
}

impl BandOut<'_, '_> {
    /// Rows in the band.
    fn height(&self, width: usize) -> usize {
        match (&self.linear, &self.display) {
            (Some(rows), _) => rows.len() / (width * 3),
            (None, Some((pixels, _))) => pixels.len() / width,
            (None, None) => 0,
        }
    }
}

/// Pixel ray directions 8 at a time: the lane form of [`Camera::ray`]. A pinhole camera's
/// unnormalised ray through pixel (x, y) is `F + R·sx + U·sy` at the camera's
/// [`ImagePlane`] point: the row part `F + U·sy` is computed once per row in f64, the column
/// part in f32 lanes (x exact in f32 below 2²⁴), then the sum is normalised. Other
/// projections take [`Camera::ray_in`] per lane.
pub struct PacketRays<'a> {
    camera: &'a Camera,
    projection: Projection,
    plane: ImagePlane,
}

impl<'a> PacketRays<'a> {
    pub fn new(camera: &'a Camera, projection: Projection) -> PacketRays<'a> {
        PacketRays {
            camera,
            projection,
            plane: camera.image_plane(),
        }
    }

    /// Unit directions of pixels `x + lane` (lane 0..8, each at most `x_last`) of row `y`.
    #[inline]
    pub fn directions(&self, x: usize, x_last: usize, y: usize) -> Vec3x8 {
        self.row(y).directions(x, x_last)
    }

    /// The constants of image row `y`.
    #[inline]
    pub fn row(&self, y: usize) -> RowRays<'_> {
        let c = self.camera;
        let row = (c.forward + c.up * self.plane.y(y as f64)).as_vec3();
        RowRays {
            rays: self,
            y,
            row: Vec3x8::splat(row),
            right: Vec3x8::splat(c.right.as_vec3()),
            kx: f32x8::splat(self.plane.kx as f32),
            minus_ax: f32x8::splat(-self.plane.ax as f32),
        }
    }
}

/// The pixel rays of one image row ([`PacketRays::row`]): the row part `F + U·sy` and the
/// column constants in lanes.
pub struct RowRays<'a> {
    rays: &'a PacketRays<'a>,
    y: usize,
    row: Vec3x8,
    right: Vec3x8,
    kx: f32x8,
    minus_ax: f32x8,
}

impl RowRays<'_> {
    /// Unit directions of pixels `x + lane` (lane 0..8, each at most `x_last`) of the row.
    #[inline]
    pub fn directions(&self, x: usize, x_last: usize) -> Vec3x8 {
        if self.rays.projection != Projection::Perspective {
            return self.projected_directions(std::array::from_fn(|l| (x + l).min(x_last)));
        }
        self.unnormalized(x, x_last).normalize()
    }

    /// [`Self::directions`] normalised by [`Vec3x8::normalize_fast`] (within ~2e-7 of unit
    /// length, no division or square root; the direction-table frame's rays).
    #[inline]
    pub fn directions_fast(&self, x: usize, x_last: usize) -> Vec3x8 {
        if self.rays.projection != Projection::Perspective {
            return self.directions(x, x_last);
        }
        self.unnormalized(x, x_last).normalize_fast()
    }

    /// Unit directions of the pixels in columns `columns` (one per lane) of the row.
    #[inline]
    pub fn directions_at(&self, columns: [usize; 8]) -> Vec3x8 {
        self.directions_at_with(columns, Vec3x8::normalize)
    }

    /// [`Self::directions_at`] normalised by [`Vec3x8::normalize_fast`].
    #[inline]
    pub fn directions_at_fast(&self, columns: [usize; 8]) -> Vec3x8 {
        self.directions_at_with(columns, Vec3x8::normalize_fast)
    }

    /// The directions of the pixels in columns `columns` of the row, a pinhole camera's
    /// normalised by `normalize`.
    #[inline(always)]
    fn directions_at_with(
        &self,
        columns: [usize; 8],
        normalize: impl Fn(Vec3x8) -> Vec3x8,
    ) -> Vec3x8 {
        if self.rays.projection != Projection::Perspective {
            return self.projected_directions(columns);
        }
        normalize(self.unnormalized_at(f32x8::from(columns.map(|x| x as f32))))
    }

    /// [`Camera::ray_in`] of the pixels in columns `columns` (one per lane) of the row, in a
    /// projection other than the pinhole (kept out of line, so that the pinhole's lanes stay
    /// inlined into the frame loop).
    #[inline(never)]
    fn projected_directions(&self, columns: [usize; 8]) -> Vec3x8 {
        let c = self.rays.camera;
        let p = self.rays.projection;
        Vec3x8::from_lanes(columns.map(|x| c.ray_in(p, x, self.y).as_vec3()))
    }

    /// `F + R·sx + U·sy` of pixels `x + lane` (each at most `x_last`) of the row (perspective).
    #[inline(always)]
    fn unnormalized(&self, x: usize, x_last: usize) -> Vec3x8 {
        const LANE: f32x8 = f32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        let column = (f32x8::splat(x as f32) + LANE).fast_min(f32x8::splat(x_last as f32));
        self.unnormalized_at(column)
    }

    /// `F + R·sx + U·sy` of the pixels in columns `column` (lanes, exact whole numbers) of the
    /// row (perspective).
    #[inline(always)]
    fn unnormalized_at(&self, column: f32x8) -> Vec3x8 {
        let sx = (column + f32x8::splat(0.5)).mul_add(self.kx, self.minus_ax);
        Vec3x8::splat_lanes(sx).mul_add(self.right, self.row)
    }
}

/// Renders a display frame: linear radiance into `scratch`, and tone-mapped 0x00RRGGBB
/// pixels into `out` (one per pixel of `scratch`), band by band in parallel. The pixels are
/// those [`encode_rgb_to_u32`] gives for `scratch`; [`render_display_only`] makes the same
/// pixels without the linear frame.
#[allow(clippy::too_many_arguments)] // the frame's inputs, settings and two output buffers
pub fn render_display(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    tone: &ToneMapping,
    options: FrameOptions,
    scratch: &mut LinearImage,
    out: &mut [u32],
) {
    Frame::new(scene, camera, sun, projection, options).render_display(tone, scratch, out);
}

/// Renders a display frame like [`render_display`] (the same pixels in `out`, `width ×
/// height` of `camera`) without writing the linear radiance anywhere: packets are
/// tone-mapped from their lanes. The viewer's frame.
pub fn render_display_only(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    tone: &ToneMapping,
    options: FrameOptions,
    out: &mut [u32],
) {
    Frame::new(scene, camera, sun, projection, options).render_display_only(tone, out);
}

/// Writes `pixel` into every pixel of `out` (`width × height`) through the frames' bands of
/// tile rows shared by rayon and their tiles, row by row as a frame writes its display pixels:
/// the memory floor of a frame (`bench --paths fill`).
///
/// Panics unless `out` holds `width × height` pixels.
pub fn render_fill(width: usize, height: usize, pixel: u32, out: &mut [u32]) {
    assert_eq!(
        out.len(),
        width * height,
        "display buffer size for {width}x{height}"
    );
    out.par_chunks_mut(width * TILE_HEIGHT).for_each(|band| {
        let rows = band.len() / width;
        for x0 in (0..width).step_by(TILE_WIDTH) {
            let x1 = (x0 + TILE_WIDTH).min(width);
            for row in band.chunks_exact_mut(width).take(rows) {
                row[x0..x1].fill(pixel);
            }
        }
    });
}

/// Replays recorded reads (one list per band of the frame, bands shared by rayon as in the
/// frame) on `scene`'s tables with the frame's camera cuts, and returns the sum of every
/// value read, so that none of the work can be optimised away.
pub fn replay_table_reads(scene: &Scene, camera: &PacketCamera, bands: &[RecordedReads]) -> f32 {
    let cuts = Cuts::new(scene, camera.slice.as_ref(), &camera.transmittance_row);
    bands
        .par_iter()
        .map(|band| {
            let mut sum = f32x8::ZERO;
            let mut reads = DirectReads;
            for read in &band.reads {
                let values = match read {
                    Read::Scattering(cut, coord) => {
                        let (s, m) = reads.scattering(&cuts, *cut, coord);
                        s + m
                    }
                    Read::Transmittance(row, u) => reads.transmittance(&cuts, *row, *u),
                    Read::OpticalDepth(row, u) => reads.optical_depth(&cuts, *row, *u),
                    Read::Irradiance(u) => reads.irradiance(&cuts, *u),
                };
                sum += values.x + values.y + values.z;
            }
            sum.reduce_add()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::Atmosphere;
    use crate::mapping::TableSizes;
    use crate::render::camera::{sun_direction, View, NAMED_VIEWS};
    use crate::tables::Precision;
    use crate::testing::{random_table_set, SplitMix64};

    /// The angle tests of [`classify_tile`]'s doc, with arc cosines (the reference).
    fn classify_by_angles(c: &TileClassifier, rect: (usize, usize, usize, usize)) -> TileClass {
        let (axis, min_cos) = corner_cone(c.camera, rect);
        let half = min_cos.clamp(-1.0, 1.0).acos() + CLASSIFY_MARGIN_RAD;
        let angle = |d: DVec3| axis.dot(d).clamp(-1.0, 1.0).acos();
        let limb = |l: Option<CosSin>| l.map(|l| l.sin.atan2(l.cos));
        let to_centre = angle(c.to_centre);
        let may_meet = |l: Option<f64>| l.is_none_or(|l| to_centre <= half + l);
        let may_cross = |l: Option<f64>| l.is_some_and(|l| (to_centre - l).abs() <= half);
        let (planet, atmosphere) = (limb(c.planet), limb(c.atmosphere));
        let sun = angle(c.sun) <= half + limb(Some(c.sun_radius)).unwrap();
        TileClass {
            atmosphere: may_meet(atmosphere),
            ground: may_meet(planet),
            sun,
            edge: sun || may_cross(planet) || may_cross(atmosphere),
        }
    }

    /// The edge cells' margin: 16 pixels down to a 1280×720 frame's pixels at 90° of field of
    /// view (and for larger pixels), then in proportion to the pixel's size.
    #[test]
    fn edge_cell_margins_scale_with_the_pixel_size() {
        let atm = Atmosphere::preset("earth").unwrap().rgb();
        let margin = |(w, h): (usize, usize), fov_deg: f64| {
            let view = View {
                fov_deg,
                ..NAMED_VIEWS[0].1
            };
            edge_cell_margin(&Camera::new(&view, atm.bottom_radius_km, w, h))
        };
        assert_eq!(margin((1280, 720), 90.0), EDGE_CELL_MARGIN);
        assert_eq!(margin((320, 180), 90.0), EDGE_CELL_MARGIN);
        assert_eq!(margin((1280, 720), 120.0), EDGE_CELL_MARGIN);
        assert_eq!(margin((2560, 1440), 90.0), 8);
        assert_eq!(margin((3840, 2160), 90.0), 5);
        // tan 15° = 0.268: 4.3 pixels; tan 5°: 1.4.
        assert_eq!(margin((1280, 720), 30.0), 4);
        assert_eq!(margin((1280, 720), 10.0), 1);
        assert_eq!(margin((1280, 720), 1e-3), 0);
    }

    /// The cosine tests decide as the angle tests on the tiles and the reduced-rate reach
    /// rectangles of every named view and of random poses, at 1280×720 and 3840×2160.
    #[test]
    fn cosine_tests_decide_as_the_angle_tests() {
        let atm = Atmosphere::preset("earth").unwrap().rgb();
        let sizes = TableSizes::default().scaled(0.25);
        let set = random_table_set(sizes, Precision::F32, 1, 0.0..1.0, 0);
        let base = FrameBase {
            shell: set.shell,
            sizes,
            transmittance: &set.transmittance,
            atmosphere: &atm,
            colour_matrices: None,
        };
        let mut rng = SplitMix64::new(7);
        let mut views: Vec<View> = NAMED_VIEWS.iter().map(|(_, v)| *v).collect();
        for _ in 0..24 {
            views.push(View {
                altitude_km: 10f64.powf(rng.range(-3.0, 6.0)),
                view_zenith_deg: rng.range(0.0, 180.0),
                view_azimuth_deg: rng.range(0.0, 360.0),
                sun_zenith_deg: rng.range(0.0, 180.0),
                sun_azimuth_deg: rng.range(0.0, 360.0),
                fov_deg: rng.range(1.0, 120.0),
            });
        }
        let (mut tiles, mut differ) = (0, 0);
        for view in &views {
            for (w, h) in [(1280, 720), (3840, 2160)] {
                let camera = Camera::new(view, set.shell.bottom_radius_km, w, h);
                let sun = sun_direction(view);
                let c = TileClassifier::new(base, &camera, sun, Projection::Perspective);
                for y0 in (0..h).step_by(TILE_HEIGHT) {
                    for x0 in (0..w).step_by(TILE_WIDTH) {
                        let (x1, y1) =
                            ((x0 + TILE_WIDTH).min(w) - 1, (y0 + TILE_HEIGHT).min(h) - 1);
                        let reach = ((x1 + 8).min(w - 1), (y1 + 8).min(h - 1));
                        for rect in [(x0, y0, x1, y1), (x0, y0, reach.0, reach.1)] {
                            tiles += 1;
                            if c.classify(rect) != classify_by_angles(&c, rect) {
                                differ += 1;
                            }
                        }
                    }
                }
            }
        }
        // Rounding may flip a test within ~1e-12 rad of its bound: never more than 1 in 10⁵.
        assert!(differ * 100_000 <= tiles, "{differ} of {tiles} rectangles");
    }
}

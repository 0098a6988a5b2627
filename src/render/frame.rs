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
use super::coarse::{CoarseTile, ShadingRate};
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

pub use super::tile::{TILE_HEIGHT, TILE_WIDTH};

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
/// and to the sun, and the angular radii `asin(R/D)` of the planet and of the atmosphere
/// (`None` for a sphere the camera is inside).
#[derive(Clone, Copy)]
struct TileClassifier<'a> {
    base: FrameBase<'a>,
    camera: &'a Camera,
    projection: Projection,
    to_centre: DVec3,
    sun: DVec3,
    sun_radius: f64,
    planet: Option<f64>,
    atmosphere: Option<f64>,
}

/// The margin (rad) of [`classify_tile`]'s angle tests.
const CLASSIFY_MARGIN_RAD: f64 = 1e-4;

impl<'a> TileClassifier<'a> {
    fn new(
        base: FrameBase<'a>,
        camera: &'a Camera,
        sun: DVec3,
        projection: Projection,
    ) -> TileClassifier<'a> {
        let distance = camera.position.length();
        let shell = &base.shell;
        let radius = |r: f64| (r < distance).then(|| (r / distance).asin());
        TileClassifier {
            base,
            camera,
            projection,
            to_centre: -camera.position / distance,
            sun,
            sun_radius: base.atmosphere.sun_angular_radius_rad,
            planet: radius(shell.bottom_radius_km),
            atmosphere: radius(shell.top_radius_km),
        }
    }

    /// The class of the tile whose pixel centres span `[x0, x1] × [y0, y1]`.
    fn classify(&self, (x0, y0, x1, y1): (usize, usize, usize, usize)) -> TileClass {
        if self.projection == Projection::Equirect {
            return classify_equirect_rows(&self.base, self.camera, self.sun, (y0, y1));
        }
        let camera = self.camera;
        let corners = [
            camera.ray(x0, y0),
            camera.ray(x1, y0),
            camera.ray(x0, y1),
            camera.ray(x1, y1),
        ];
        let axis = (corners[0] + corners[1] + corners[2] + corners[3]).normalize();
        // The largest angle to the axis is that of the smallest cosine.
        let min_cos = corners.iter().map(|c| c.dot(axis)).fold(1.0, f64::min);
        let half_angle = min_cos.clamp(-1.0, 1.0).acos();
        let angle_to_centre = axis.dot(self.to_centre).clamp(-1.0, 1.0).acos();
        let may_meet = |limb: Option<f64>| {
            limb.is_none_or(|limb| angle_to_centre <= half_angle + limb + CLASSIFY_MARGIN_RAD)
        };
        let may_cross = |limb: Option<f64>| {
            limb.is_some_and(|limb| {
                (angle_to_centre - limb).abs() <= half_angle + CLASSIFY_MARGIN_RAD
            })
        };
        let sun = axis.dot(self.sun).clamp(-1.0, 1.0).acos()
            <= half_angle + self.sun_radius + CLASSIFY_MARGIN_RAD;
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
    let bands = image
        .rgb
        .par_chunks_mut(camera.width * 3 * TILE_HEIGHT)
        .enumerate()
        .map(|(band, rows)| {
            let mut reads = RecordedReads::default();
            with_row_buffers(|buffers| frame.shade_band(band, rows, buffers, &mut reads));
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
        image
            .rgb
            .par_chunks_mut(camera.width * 3 * TILE_HEIGHT)
            .enumerate()
            .for_each(|(band, rows)| {
                with_row_buffers(|buffers| self.shade_band(band, rows, buffers, &mut DirectReads))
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
        scratch
            .rgb
            .par_chunks_mut(width * 3 * TILE_HEIGHT)
            .zip(out.par_chunks_mut(width * TILE_HEIGHT))
            .enumerate()
            .for_each(|(band, (linear, pixels))| {
                let out = BandOut {
                    linear: Some(linear),
                    display: Some((pixels, &display)),
                };
                with_row_buffers(|buffers| {
                    self.shade_band_into(band, out, buffers, &mut DirectReads)
                });
            });
    }

    /// Renders tone-mapped pixels into `out` without a linear frame (see
    /// [`render_display_only`]).
    pub fn render_display_only(&self, tone: &ToneMapping, out: &mut [u32]) {
        self.check_display_buffer(out);
        let display = Display::new(tone);
        out.par_chunks_mut(self.camera.width * TILE_HEIGHT)
            .enumerate()
            .for_each(|(band, pixels)| {
                let out = BandOut {
                    linear: None,
                    display: Some((pixels, &display)),
                };
                with_row_buffers(|buffers| {
                    self.shade_band_into(band, out, buffers, &mut DirectReads)
                });
            });
    }

    /// Panics unless `out` holds one pixel per pixel of the camera.
    fn check_display_buffer(&self, out: &[u32]) {
        let (w, h) = (self.camera.width, self.camera.height);
        assert_eq!(out.len(), w * h, "display buffer size for {w}x{h}");
    }

    /// Shades band `band` of tile rows into `rows` (RGB, whole image rows), tile by tile.
    fn shade_band(
        &self,
        band: usize,
        rows: &mut [f32],
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let out = BandOut {
            linear: Some(rows),
            display: None,
        };
        self.shade_band_into(band, out, buffers, reads)
    }

    /// Shades band `band` of tile rows into `out`, tile by tile: linear RGB and/or tone-mapped
    /// pixels, each tile row written as soon as it is shaded (in packets, the display pixels
    /// straight from the packet's lanes); empty tiles get black without either.
    fn shade_band_into(
        &self,
        band: usize,
        mut out: BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let (base, camera, sun) = (&self.base, self.camera, self.sun);
        let width = camera.width;
        let y0 = band * TILE_HEIGHT;
        let band_height = out.height(width);
        // Scalar shading of a tile row without a linear output goes through this buffer.
        let mut row_buffer = [0.0f32; TILE_WIDTH * 3];
        let step = self.rate.step();
        let coarse_tiles =
            step > 1 && self.options.classify && self.projection == Projection::Perspective;
        for x0 in (0..width).step_by(TILE_WIDTH) {
            let x1 = (x0 + TILE_WIDTH).min(width) - 1;
            if coarse_tiles {
                let coarse = &mut buffers.coarse;
                let rows = (y0, y0 + band_height - 1);
                coarse.set_tile((x0, x1), rows, (width, camera.height), step);
                let (x_end, y_end) = coarse.reach();
                let reach = (x0, y0, x_end, y_end);
                let class = self.classifier.classify(reach);
                if class.atmosphere && !class.edge {
                    self.shade_tile_coarse(class, (x0, x1), &mut out, buffers, reads);
                    continue;
                }
            }
            let class = if self.options.classify {
                let rect = (x0, y0, x1, y0 + band_height - 1);
                self.classifier.classify(rect)
            } else {
                TileClass::ALL
            };
            let empty = !class.atmosphere && !class.sun;
            for dy in 0..band_height {
                let row = dy * width;
                let linear = out
                    .linear
                    .as_deref_mut()
                    .map(|rows| &mut rows[(row + x0) * 3..(row + x1 + 1) * 3]);
                let mut display = out
                    .display
                    .as_mut()
                    .map(|(pixels, enc)| (&mut pixels[row + x0..=row + x1], *enc));
                let y = y0 + dy;
                if empty {
                    // Empty space: black, nothing to shade.
                    if let Some(pixels) = linear {
                        pixels.fill(0.0);
                    }
                    if let Some((pixels, enc)) = display {
                        pixels.fill(enc.black);
                    }
                } else if self.options.simd {
                    self.shade_row_in_packets(class, y, x0, x1, linear, display, buffers, reads);
                } else {
                    let pixels = match linear {
                        Some(pixels) => pixels,
                        None => &mut row_buffer[..(x1 + 1 - x0) * 3],
                    };
                    for (x, px) in (x0..=x1).zip(pixels.chunks_exact_mut(3)) {
                        let ray = camera.ray_in(self.projection, x, y);
                        let mut l = match (self.source, self.scene) {
                            (PixelSource::Table(table), _) if class.atmosphere => {
                                table.radiance(base, ray, class.sun)
                            }
                            (PixelSource::PerPixel, Some(scene)) => {
                                shade_in_tile(scene, class, camera.position, ray, sun)
                            }
                            _ => space_radiance(base, class, ray, sun),
                        };
                        if let Some((k, _)) = self.colour {
                            l = k * l;
                        }
                        px.copy_from_slice(&l.as_vec3().to_array());
                    }
                    if let Some((out, enc)) = display.as_mut() {
                        encode_rgb_to_u32(pixels, out, enc.tone);
                    }
                }
            }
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

    /// Shades the tile of columns `x0..=x1` of band `out` at the frame's reduced rate: its
    /// shading points (`class` is that of the rectangle they span), then every pixel
    /// interpolated from them ([`CoarseTile`]).
    fn shade_tile_coarse(
        &self,
        class: TileClass,
        (x0, x1): (usize, usize),
        out: &mut BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let width = self.camera.width;
        let n = x1 + 1 - x0;
        let mut rows = [0usize; TILE_HEIGHT + 1];
        let n_rows = buffers.coarse.point_rows().len();
        rows[..n_rows].copy_from_slice(buffers.coarse.point_rows());
        let mut columns = [0usize; TILE_WIDTH + 1];
        let n_points = buffers.coarse.point_columns().len();
        columns[..n_points].copy_from_slice(buffers.coarse.point_columns());
        let packets = n_points.div_ceil(8);
        let lane_columns: [[usize; 8]; MAX_PACKETS] = std::array::from_fn(|p| {
            std::array::from_fn(|lane| columns[(8 * p + lane).min(n_points - 1)])
        });
        for (j, &y) in rows[..n_rows].iter().enumerate() {
            self.shade_points(
                class,
                j,
                y,
                &columns[..n_points],
                &lane_columns[..packets],
                out,
                buffers,
                reads,
            );
        }
        let (linear, display) = (out.linear.is_some(), out.display.is_some());
        buffers.coarse.interpolate_across(n, linear, display);
        let band_height = out.height(width);
        let coarse = &buffers.coarse;
        for dy in 0..band_height {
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

    /// Shades the shading points of point row `j` (pixel row `y`, columns `columns`, in
    /// `lane_columns` 8 at a time) into the tile's [`CoarseTile`], with their display codes if
    /// `out` has a display.
    #[allow(clippy::too_many_arguments)] // the point row, its columns, outputs and buffers
    fn shade_points(
        &self,
        class: TileClass,
        j: usize,
        y: usize,
        columns: &[usize],
        lane_columns: &[[usize; 8]],
        out: &BandOut,
        buffers: &mut RowBuffers,
        reads: &mut impl TableReads,
    ) {
        let RowBuffers {
            batch,
            dirs,
            l,
            coarse,
        } = buffers;
        if !self.options.simd {
            for (i, &x) in columns.iter().enumerate() {
                let ray = self.camera.ray_in(self.projection, x, y);
                let mut rgb = match (self.source, self.scene) {
                    (PixelSource::Table(table), _) => table.radiance(&self.base, ray, false),
                    (PixelSource::PerPixel, Some(scene)) => {
                        shade_in_tile(scene, class, self.camera.position, ray, self.sun)
                    }
                    (PixelSource::PerPixel, None) => {
                        space_radiance(&self.base, class, ray, self.sun)
                    }
                };
                if let Some((k, _)) = self.colour {
                    rgb = k * rgb;
                }
                let rgb = rgb.as_vec3().to_array();
                coarse.set_point(j, i, rgb);
                if let Some((_, enc)) = &out.display {
                    let mut code = [0u32];
                    encode_rgb_to_u32(&rgb, &mut code, enc.tone);
                    coarse.set_code(j, i, code[0]);
                }
            }
            return;
        }
        let camera = &self.packet_camera;
        let packets = lane_columns.len();
        let rays = self.rays.row(y);
        match self.source {
            PixelSource::Table(table) => {
                for (l, cols) in l.iter_mut().zip(lane_columns) {
                    let dir = rays.directions_at_fast(*cols);
                    *l = table.radiance_x8(&self.packets, camera, &dir, false, reads);
                }
            }
            PixelSource::PerPixel => {
                for (dir, cols) in dirs.iter_mut().zip(lane_columns) {
                    *dir = rays.directions_at(*cols);
                }
                let (dirs, l) = (&dirs[..packets], &mut l[..packets]);
                let ground = class.ground;
                self.packets
                    .radiance_packets(batch, camera, dirs, ground, false, reads, l);
            }
        }
        for (p, l) in l[..packets].iter_mut().enumerate() {
            if let Some((_, k)) = &self.colour {
                *l = k.apply(*l);
            }
            coarse.set_points_x8(j, p, l);
            if let Some((_, enc)) = &out.display {
                coarse.set_codes_x8(j, p, enc.encoder.encode_x8(l));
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
                    Read::Irradiance(u) => reads.irradiance(&cuts, *u),
                };
                sum += values.x + values.y + values.z;
            }
            sum.reduce_add()
        })
        .sum()
}

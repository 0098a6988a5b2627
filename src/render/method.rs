//! How a setting renders its frames ([`FrameMethod`]: per pixel, or from a direction table
//! shaded by the per-pixel path or marched by Hillaire's method, at every pixel or at a
//! reduced rate), and the [`Renderer`] that keeps what a method carries from frame to frame:
//! the direction table of the last camera position and sun, rebuilt only when either changes
//! (a camera that only turns reuses it), and Hillaire's tables.

use super::camera::{Camera, Projection};
use super::coarse::ShadingRate;
use super::direction_table::{DirectionTable, DirectionTableSize};
use super::frame::{Frame, FrameOptions, PixelSource};
use super::shade::Scene;
use crate::hillaire::{HillaireLuts, HillaireOptions, Marcher};
use glam::DVec3;
use std::fmt;

/// How the pixels of a frame are shaded: where their radiance comes from and how densely
/// tiles without an edge are shaded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct FrameMethod {
    /// `None`: the per-pixel path (the frame of `render::frame`'s free functions); else a
    /// direction table of this size, shaded per camera position and sun ([`DirectionTable`]).
    pub table: Option<DirectionTableSize>,
    pub rate: ShadingRate,
    /// `Some`: the direction table is marched through Hillaire's tables of the scene's
    /// atmosphere ([`crate::hillaire`], built when the renderer is made) instead of shaded by
    /// the per-pixel path; nothing of the Bruneton tables is read.
    /// Without a table it is ignored.
    pub hillaire: Option<HillaireOptions>,
}

impl FrameMethod {
    /// The per-pixel path at every pixel: the frame of `render::frame`'s free functions.
    pub const PER_PIXEL: FrameMethod = FrameMethod {
        table: None,
        rate: ShadingRate::Full,
        hillaire: None,
    };

    /// A direction table of `size` read at every pixel.
    pub fn table(size: DirectionTableSize) -> FrameMethod {
        FrameMethod {
            table: Some(size),
            ..FrameMethod::PER_PIXEL
        }
    }

    /// The per-pixel path at `rate`.
    pub fn rate(rate: ShadingRate) -> FrameMethod {
        FrameMethod {
            rate,
            ..FrameMethod::PER_PIXEL
        }
    }

    /// A direction table of `size` marched by Hillaire's method with `options`, read at
    /// every pixel.
    pub fn hillaire(size: DirectionTableSize, options: HillaireOptions) -> FrameMethod {
        FrameMethod {
            table: Some(size),
            rate: ShadingRate::Full,
            hillaire: Some(options),
        }
    }

    /// Whether the frame reads nothing but a Hillaire direction table ([`Self::hillaire`]).
    pub fn is_hillaire(&self) -> bool {
        self.table.is_some() && self.hillaire.is_some()
    }
}

impl fmt::Display for FrameMethod {
    /// `per-pixel frame`, `direction table 256×128`, `per-pixel frame at ½ rate`, or
    /// Hillaire's options followed by `, direction table 256×128`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.table, self.hillaire) {
            (None, _) => write!(f, "per-pixel frame")?,
            (Some(size), None) => write!(f, "direction table {}×{}", size.width, size.height)?,
            (Some(size), Some(options)) => write!(
                f,
                "{options}, direction table {}×{}",
                size.width, size.height
            )?,
        }
        match self.rate {
            ShadingRate::Full => Ok(()),
            rate => write!(f, " at {rate}"),
        }
    }
}

/// Renders the frames of one scene by one [`FrameMethod`], keeping the direction table of
/// the last camera position and sun: `renderer.frame(camera, sun, projection,
/// options).render_display_only(tone, out)` is the viewer's frame.
pub struct Renderer<'s> {
    scene: &'s Scene<'s>,
    method: FrameMethod,
    table: Option<DirectionTable>,
    table_builds: u64,
    /// Hillaire's tables of the scene's atmosphere (the [`FrameMethod::hillaire`] method).
    luts: Option<HillaireLuts>,
}

impl<'s> Renderer<'s> {
    /// The renderer of `scene` by `method` (Hillaire's tables built now, a few milliseconds).
    pub fn new(scene: &'s Scene<'s>, method: FrameMethod) -> Renderer<'s> {
        let luts = method
            .hillaire
            .filter(|_| method.is_hillaire())
            .map(|options| HillaireLuts::build(scene.atmosphere, &options));
        Renderer {
            scene,
            method,
            table: None,
            table_builds: 0,
            luts,
        }
    }

    /// Hillaire's tables, for the [`FrameMethod::hillaire`] method.
    pub fn luts(&self) -> Option<&HillaireLuts> {
        self.luts.as_ref()
    }

    pub fn scene(&self) -> &'s Scene<'s> {
        self.scene
    }

    pub fn method(&self) -> FrameMethod {
        self.method
    }

    /// How many direction tables this renderer has shaded.
    pub fn table_builds(&self) -> u64 {
        self.table_builds
    }

    /// The direction table of the last frame, if the method has one.
    pub fn table(&self) -> Option<&DirectionTable> {
        self.table.as_ref()
    }

    /// The frame of `camera` with the sun along `sun`, its pixel source ready: for a direction
    /// table, the one of this camera position and sun (shaded now unless the last frame's
    /// table is for the same position, sun and size).
    pub fn frame<'f>(
        &'f mut self,
        camera: &'f Camera,
        sun: DVec3,
        projection: Projection,
        options: FrameOptions,
    ) -> Frame<'f> {
        if let (Some(size), Some(_)) = (self.method.table, self.method.hillaire) {
            let scene = self.scene;
            let luts = self.luts.as_ref().expect("built with the method");
            let position = crate::render::shade::clamp_camera(&luts.shell, camera.position);
            if !self.table_is_current(size, position, sun) {
                let marcher = Marcher::new(scene.atmosphere, luts);
                self.table = Some(marcher.direction_table(position, sun, size));
                self.table_builds += 1;
            }
            let table = self.table.as_ref().expect("built above");
            // Nothing of the Bruneton tables: the sun disc is seen through Hillaire's
            // transmittance.
            let base = luts.base(scene.atmosphere, scene.colour_matrices.as_ref());
            return Frame::from_table(base, table, camera, projection, options)
                .with_rate(self.method.rate);
        }
        let frame =
            Frame::new(self.scene, camera, sun, projection, options).with_rate(self.method.rate);
        let Some(size) = self.method.table else {
            return frame;
        };
        let position = self.scene.clamp_camera(camera.position);
        if !self.table_is_current(size, position, sun) {
            let (packets, packet_camera) = frame.packets();
            let table = DirectionTable::build(packets, packet_camera, position, sun, size);
            self.table = Some(table);
            self.table_builds += 1;
        }
        let table = self.table.as_ref().expect("built above");
        frame.with_source(PixelSource::Table(table))
    }

    /// Whether the last table has `size` and was shaded for `position` (lifted) and `sun`.
    fn table_is_current(&self, size: DirectionTableSize, position: DVec3, sun: DVec3) -> bool {
        self.table
            .as_ref()
            .is_some_and(|t| t.size() == size && t.position() == position && t.sun() == sun)
    }
}

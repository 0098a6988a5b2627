//! How a setting renders its frames ([`FrameMethod`]: per pixel or from a direction table, at
//! every pixel or at a reduced rate), and the [`Renderer`] that keeps what a method carries
//! from frame to frame: the direction table of the last camera position and sun, rebuilt only
//! when either changes (a camera that only turns reuses it).

use super::camera::{Camera, Projection};
use super::coarse::ShadingRate;
use super::direction_table::{DirectionTable, DirectionTableSize};
use super::frame::{Frame, FrameOptions, PixelSource};
use super::shade::Scene;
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
}

impl FrameMethod {
    /// The per-pixel path at every pixel: the frame of `render::frame`'s free functions.
    pub const PER_PIXEL: FrameMethod = FrameMethod {
        table: None,
        rate: ShadingRate::Full,
    };

    /// A direction table of `size` read at every pixel.
    pub fn table(size: DirectionTableSize) -> FrameMethod {
        FrameMethod {
            table: Some(size),
            rate: ShadingRate::Full,
        }
    }

    /// The per-pixel path at `rate`.
    pub fn rate(rate: ShadingRate) -> FrameMethod {
        FrameMethod { table: None, rate }
    }
}

impl fmt::Display for FrameMethod {
    /// `per-pixel frame`, `direction table 256×128`, `per-pixel frame at ½ rate`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.table {
            None => write!(f, "per-pixel frame")?,
            Some(size) => write!(f, "direction table {}×{}", size.width, size.height)?,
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
}

impl<'s> Renderer<'s> {
    pub fn new(scene: &'s Scene<'s>, method: FrameMethod) -> Renderer<'s> {
        Renderer {
            scene,
            method,
            table: None,
            table_builds: 0,
        }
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
        let frame =
            Frame::new(self.scene, camera, sun, projection, options).with_rate(self.method.rate);
        let Some(size) = self.method.table else {
            return frame;
        };
        let position = self.scene.clamp_camera(camera.position);
        let current = self
            .table
            .as_ref()
            .is_some_and(|t| t.size() == size && t.position() == position && t.sun() == sun);
        if !current {
            let (packets, packet_camera) = frame.packets();
            let table = DirectionTable::build(packets, packet_camera, position, sun, size);
            self.table = Some(table);
            self.table_builds += 1;
        }
        let table = self.table.as_ref().expect("built above");
        frame.with_source(PixelSource::Table(table))
    }
}

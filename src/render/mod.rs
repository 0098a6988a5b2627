//! Rendering: turning the precomputed tables into frames.
//!
//! * [`camera`]: the named views, the pinhole camera and its image plane, projections.
//! * [`shade`]: the scalar shading of one ray from the tables (sky, ground through aerial
//!   perspective, the sun disc), the oracle of the packet path.
//! * [`packet`]: the same shading for 8 rays at once in `f32x8` lanes, stage for stage.
//! * [`reads`]: the packet path's table reads behind a trait, so that they can be recorded
//!   and replayed alone (the `bench` roofline).
//! * [`direction_table`]: a table of view directions around the camera, shaded once per
//!   camera position and sun, from which a frame reads each pixel.
//! * [`frame`]: whole frames in tiles shared by rayon, classified so that a tile pays only
//!   for what it shows.
//! * [`tonemap`]: linear radiance → exposure, white balance, tone curve and sRGB OETF → 8-bit
//!   pixels (the scalar oracle and the lane encoder the frames use).
//! * [`method`]: how a setting renders its frames (per pixel, from a direction table) and the
//!   renderer that keeps a direction table from frame to frame.
//! * [`output`]: frames as tone-mapped PNG or linear HDR/EXR files.

pub mod camera;
pub mod direction_table;
pub mod environment;
pub mod frame;
pub mod method;
pub mod output;
pub mod packet;
pub mod reads;
pub mod shade;
pub mod tonemap;

//! Rendering: turning the precomputed tables into frames. The display end of the pipeline is
//! here already: [`tonemap`] maps linear radiance through exposure, white balance, a tone curve
//! and the sRGB OETF to 8-bit pixels (the scalar oracle and the `f32x8` hot path the viewer
//! uses), and [`output`] writes frames as tone-mapped PNG or linear HDR/EXR files.
//! [`camera`] holds the named views and the pinhole camera; [`shade`] the scalar shading of
//! one ray from the tables (sky, ground through aerial perspective, sun disc) — the oracle of
//! the SIMD renderer to come.

pub mod camera;
pub mod environment;
pub mod frame;
pub mod output;
pub mod packet;
pub mod reads;
pub mod shade;
pub mod tonemap;

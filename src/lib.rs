//! skyscatter: physically based planetary atmospheres on the CPU, after Bruneton & Neyret's
//! *Precomputed Atmospheric Scattering* (2008) and Bruneton's 2017 reference implementation.
//!
//! Data flow: [`atmosphere`] (parameters) → [`precompute`] (look-up tables, with rayon) →
//! [`tables`] (storage, files, cache) → rendering. [`mapping`] converts between physical
//! ray parameters and table coordinates; [`integrate`] holds the physics as plain functions.
//! [`spectral`] adds N-band tables, CIE XYZ / sRGB conversion and precomputed luminance.

pub mod atmosphere;
#[doc(hidden)]
pub mod fuzzing;
pub mod integrate;
pub mod mapping;
pub mod precompute;
pub mod reference;
pub mod render;
pub mod simd;
pub mod spectral;
pub mod tables;

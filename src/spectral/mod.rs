//! Spectral rendering on the table path: N wavelength bands precomputed as ⌈N/3⌉ ordinary
//! three-band [`TableSet`](crate::tables::TableSet)s, converted to CIE 1931 XYZ and linear
//! sRGB, and Bruneton 2017's "precomputed luminance" mode, which folds the bands into one
//! table set holding linear sRGB so that the three-channel renderer shows spectral colours.
//!
//! * [`bands`]: which wavelengths and band widths N bands use, and their triplets.
//! * [`colour`]: spectrum → XYZ → linear sRGB (the CIE integrals), for band radiances, for the
//!   three samples of the RGB mode, and for any sampled spectrum (the reference).
//! * [`tables`]: [`SpectralTables`] (the triplets' table sets) and their precomputation.
//! * [`luminance`]: folding N bands into one linear-sRGB [`TableSet`](crate::tables::TableSet).
//! * [`rgb_colour`]: the RGB mode's fitted 3×3 colour matrix (three samples → spectral colour).
//! * [`shade`]: shading one ray with every triplet and combining the bands.
//!
//! Units of every converted quantity: linear sRGB whose Y is the photometric quantity,
//! `Y = 683 lm/W · ∫ L(λ) ȳ(λ) dλ` (cd m⁻² for a radiance in W m⁻² sr⁻¹ nm⁻¹, lx for an
//! irradiance in W m⁻² nm⁻¹).

pub mod bands;
pub mod colour;
pub mod luminance;
pub mod rgb_colour;
pub mod shade;
pub mod tables;

pub use bands::{SpectralBands, SpectralMode};
pub use luminance::{fold_to_luminance, luminance_atmosphere, LuminanceTables};
pub use shade::SpectralScene;
pub use tables::SpectralTables;

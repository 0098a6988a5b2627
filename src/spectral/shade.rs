//! Scalar shading with N-band tables: every ray is shaded with each triplet's
//! [`render::shade::Scene`](crate::render::shade::Scene) and the band radiances are combined,
//! `XYZ = Σ_k W_k L_k` with `W_k = [w_{3k} w_{3k+1} w_{3k+2}]` the triplet's XYZ weights
//! (zero for padding channels), then linear sRGB `= M_sRGB · XYZ` (Y in cd m⁻²). This costs
//! ⌈N/3⌉ times the RGB path: it is the reference of the folded luminance mode and the path of
//! `skyscatter render --bands N`.

use crate::atmosphere::BandAtmosphere;
use crate::render::camera::{Camera, Projection};
use crate::render::output::LinearImage;
use crate::render::shade::Scene;
use crate::tables::MuSBlend;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

use super::colour;
use super::tables::SpectralTables;

/// N-band tables with the atmosphere of each triplet (`atmospheres[k]` shades `tables.sets[k]`).
pub struct SpectralScene<'a> {
    pub tables: &'a SpectralTables,
    pub atmospheres: &'a [BandAtmosphere],
    /// The ordinary scene of each triplet.
    scenes: Vec<Scene<'a>>,
    /// `W_k`: columns are the XYZ weights of triplet k's channels (lm W⁻¹ nm).
    xyz_matrices: Vec<DMat3>,
}

impl<'a> SpectralScene<'a> {
    /// Panics if there is not one atmosphere per table set.
    pub fn new(tables: &'a SpectralTables, atmospheres: &'a [BandAtmosphere]) -> Self {
        assert_eq!(tables.sets.len(), atmospheres.len());
        let w = tables.xyz_weights();
        let xyz_matrices = (0..tables.sets.len())
            .map(|k| {
                let col = |j: usize| w.get(3 * k + j).copied().unwrap_or(DVec3::ZERO);
                DMat3::from_cols(col(0), col(1), col(2))
            })
            .collect();
        let scenes = tables
            .sets
            .iter()
            .zip(atmospheres)
            // Linear in mu_s like the folded tables (`spectral::luminance`), which are
            // checked against this sum.
            .map(|(t, a)| Scene::with_mu_s_blend(t, a, MuSBlend::Linear))
            .collect();
        SpectralScene {
            tables,
            atmospheres,
            scenes,
            xyz_matrices,
        }
    }

    /// The ordinary scene of triplet k.
    pub fn triplet(&self, k: usize) -> &Scene<'a> {
        &self.scenes[k]
    }

    /// The N band values of `shade` evaluated on every triplet's scene.
    pub fn bands_of(&self, shade: impl Fn(&Scene) -> DVec3) -> Vec<f64> {
        let n = self.tables.band_count();
        let mut out: Vec<f64> = (0..self.tables.sets.len())
            .flat_map(|k| shade(self.triplet(k)).to_array())
            .collect();
        out.truncate(n);
        out
    }

    /// CIE XYZ of `shade` evaluated on every triplet: `Σ_k W_k shade(scene_k)`.
    pub fn xyz_of(&self, shade: impl Fn(&Scene) -> DVec3) -> DVec3 {
        (0..self.tables.sets.len())
            .map(|k| self.xyz_matrices[k] * shade(self.triplet(k)))
            .sum()
    }

    /// Per-band radiance reaching `camera` along `view` ([`Scene::radiance`]: sky or ground,
    /// plus the sun disc), W m⁻² sr⁻¹ nm⁻¹.
    pub fn radiance_bands(&self, camera: DVec3, view: DVec3, sun: DVec3) -> Vec<f64> {
        self.bands_of(|s| s.radiance(camera, view, sun))
    }

    /// CIE XYZ of [`Scene::radiance`] (Y in cd m⁻²).
    pub fn radiance_xyz(&self, camera: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        self.xyz_of(|s| s.radiance(camera, view, sun))
    }

    /// Absolute linear sRGB of [`Scene::radiance`].
    pub fn radiance_srgb(&self, camera: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        colour::xyz_to_linear_srgb(self.radiance_xyz(camera, view, sun))
    }

    /// Absolute linear sRGB of the sky along an infinite ray, without the sun disc
    /// ([`Scene::sky_radiance`]'s radiance).
    pub fn sky_radiance_srgb(&self, camera: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        colour::xyz_to_linear_srgb(self.xyz_of(|s| s.sky_radiance(camera, view, sun).0))
    }
}

/// Renders absolute linear sRGB into `image` with [`SpectralScene::radiance_srgb`] for every
/// pixel (rows in parallel; no tile classification, no packets: the slow reference path).
pub fn render_linear_spectral(
    scene: &SpectralScene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    image: &mut LinearImage,
) {
    let width = image.width;
    image
        .rgb
        .par_chunks_mut(width * 3)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.chunks_exact_mut(3).enumerate() {
                let ray = camera.ray_in(projection, x, y);
                let rgb = scene.radiance_srgb(camera.position, ray, sun);
                px.copy_from_slice(&rgb.as_vec3().to_array());
            }
        });
}

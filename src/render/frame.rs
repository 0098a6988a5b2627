//! Whole frames: the image is cut into tiles of [`TILE_WIDTH`] × [`TILE_HEIGHT`] pixels that
//! rayon shares between cores; each band of tile rows is a disjoint slice of the frame.
//! Shading is the scalar path of [`super::shade`] for now (the SIMD packets will replace it
//! per tile, with this path as their oracle).

use super::camera::{Camera, Projection};
use super::output::LinearImage;
use super::shade::Scene;
use super::tonemap::{encode_rgb_to_u32, ToneMapping};
use glam::DVec3;
use rayon::prelude::*;

/// Tile width in pixels (8 packets of 8 lanes).
pub const TILE_WIDTH: usize = 64;
/// Tile height in pixels.
pub const TILE_HEIGHT: usize = 16;

/// Renders linear radiance into `image` (its size sets the frame size; the camera's must
/// match).
pub fn render_linear(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    image: &mut LinearImage,
) {
    let width = image.width;
    debug_assert_eq!((camera.width, camera.height), (image.width, image.height));
    image
        .rgb
        .par_chunks_mut(width * 3 * TILE_HEIGHT)
        .enumerate()
        .for_each(|(band, rows)| {
            let y0 = band * TILE_HEIGHT;
            let band_height = rows.len() / (width * 3);
            for x0 in (0..width).step_by(TILE_WIDTH) {
                for dy in 0..band_height {
                    let row = &mut rows[dy * width * 3..(dy + 1) * width * 3];
                    for x in x0..(x0 + TILE_WIDTH).min(width) {
                        let ray = camera.ray_in(projection, x, y0 + dy);
                        let l = scene.radiance(camera.position, ray, sun);
                        row[x * 3..x * 3 + 3].copy_from_slice(&l.as_vec3().to_array());
                    }
                }
            }
        });
}

/// Renders a display frame: linear radiance into `scratch`, then tone-mapped 0x00RRGGBB
/// pixels into `out` (one per pixel of `scratch`), both in parallel bands.
pub fn render_display(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    tone: &ToneMapping,
    scratch: &mut LinearImage,
    out: &mut [u32],
) {
    render_linear(scene, camera, sun, projection, scratch);
    let width = scratch.width;
    scratch
        .rgb
        .par_chunks(width * 3 * TILE_HEIGHT)
        .zip(out.par_chunks_mut(width * TILE_HEIGHT))
        .for_each(|(linear, pixels)| encode_rgb_to_u32(linear, pixels, tone));
}

//! Whole frames: the image is cut into tiles of [`TILE_WIDTH`] × [`TILE_HEIGHT`] pixels that
//! rayon shares between cores; each band of tile rows is a disjoint slice of the frame.
//! Shading is the scalar path of [`super::shade`] for now (the SIMD packets will replace it
//! per tile, with this path as their oracle).
//!
//! Before shading, each tile is classified from its corner rays so that a scene pays only
//! for what it shows ([`classify_tile`]): a tile no ray of which can meet the atmosphere is
//! black space (plus the sun disc if the sun is in it); a tile no ray of which can meet the
//! planet skips the ground and aerial perspective; a tile without the sun skips the disc.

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

/// What a tile needs to shade.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileClass {
    /// Some ray of the tile may meet the atmosphere.
    pub atmosphere: bool,
    /// Some ray of the tile may meet the planet.
    pub ground: bool,
    /// Some ray of the tile may point at the sun disc.
    pub sun: bool,
}

impl TileClass {
    /// Everything (classification off).
    pub const ALL: TileClass = TileClass {
        atmosphere: true,
        ground: true,
        sun: true,
    };
}

/// Classifies the tile whose pixel centres span [x0, x1] × [y0, y1] (inclusive) by the cone
/// around its centre ray that holds its four corner rays: in a pinhole camera the rays through
/// a rectangle of the image plane all lie in that cone (the cone meets the plane in a convex
/// region that holds the four corners, so the rectangle). A sphere of radius R seen from the
/// camera at distance D subtends `asin(R/D)`; some ray of the cone (half-angle α, axis a) can
/// meet it iff `angle(a, centre) ≤ α + asin(R/D)` — tested with a 1e-4 rad margin. Any other
/// projection is not classified.
pub fn classify_tile(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    (x0, y0, x1, y1): (usize, usize, usize, usize),
) -> TileClass {
    if projection != Projection::Perspective {
        return TileClass::ALL;
    }
    let corners = [
        camera.ray(x0, y0),
        camera.ray(x1, y0),
        camera.ray(x0, y1),
        camera.ray(x1, y1),
    ];
    let axis = (corners[0] + corners[1] + corners[2] + corners[3]).normalize();
    let half_angle = corners
        .iter()
        .map(|c| c.dot(axis).clamp(-1.0, 1.0).acos())
        .fold(0.0, f64::max);
    const MARGIN_RAD: f64 = 1e-4;
    let distance = camera.position.length();
    let to_centre = -camera.position / distance;
    let angle_to_centre = axis.dot(to_centre).clamp(-1.0, 1.0).acos();
    let may_meet = |radius: f64| {
        radius >= distance
            || angle_to_centre <= half_angle + (radius / distance).asin() + MARGIN_RAD
    };
    let shell = &scene.tables.shell;
    TileClass {
        atmosphere: may_meet(shell.top_radius_km),
        ground: may_meet(shell.bottom_radius_km),
        sun: axis.dot(sun).clamp(-1.0, 1.0).acos()
            <= half_angle + scene.atmosphere.sun_angular_radius_rad + MARGIN_RAD,
    }
}

/// Radiance of one pixel ray in a tile of class `class` (equal to [`Scene::radiance`] for
/// every ray the class admits).
#[inline]
pub fn shade_in_tile(
    scene: &Scene,
    class: TileClass,
    camera: DVec3,
    ray: DVec3,
    sun: DVec3,
) -> DVec3 {
    if !class.atmosphere {
        // Outside the atmosphere and missing it: only the sun disc, unattenuated.
        return if class.sun {
            scene.sun_disc_radiance(ray.dot(sun))
        } else {
            DVec3::ZERO
        };
    }
    if class.ground {
        if let Some(l) = scene.ground_radiance(camera, ray, sun) {
            return l;
        }
    }
    scene.sky_and_sun_radiance(camera, ray, sun, class.sun)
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
    render_linear_with(scene, camera, sun, projection, image, true)
}

/// [`render_linear`] with tile classification on or off (off: every tile shades everything;
/// the tests compare the two).
pub fn render_linear_with(
    scene: &Scene,
    camera: &Camera,
    sun: DVec3,
    projection: Projection,
    image: &mut LinearImage,
    classify: bool,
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
                let x1 = (x0 + TILE_WIDTH).min(width) - 1;
                let class = if classify {
                    let rect = (x0, y0, x1, y0 + band_height - 1);
                    classify_tile(scene, camera, sun, projection, rect)
                } else {
                    TileClass::ALL
                };
                for dy in 0..band_height {
                    let row = &mut rows[dy * width * 3..(dy + 1) * width * 3];
                    for x in x0..=x1 {
                        let l = if !class.atmosphere && !class.sun {
                            DVec3::ZERO
                        } else {
                            let ray = camera.ray_in(projection, x, y0 + dy);
                            shade_in_tile(scene, class, camera.position, ray, sun)
                        };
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

//! Environment maps (HDRIs) for other renderers: the latitude–longitude map of
//! [`Projection::Equirect`] with the sun disc integrated over the pixels it covers, and the
//! lower hemisphere as rendered or replaced.
//!
//! A frame samples every pixel at its centre, so a sun disc 0.53° across is missed by a
//! 512×256 map (0.70° pixels) or caught by a single pixel whose value says nothing of the
//! disc's size. A renderer lit by the map would get no sun or one of the wrong power. The
//! baker therefore removes the point-sampled disc and deposits the disc's light, integrated
//! over [`SUN_RINGS`] × [`SUN_SECTORS`] directions of equal solid angle, into the four pixels
//! around each direction (bilinear weights, [`bilinear_taps`]), divided by each pixel's solid
//! angle ([`equirect_pixel_solid_angle`]): the map's sun delivers the irradiance
//! `Σ_i w_i T(d_i) E` (`w_i` the renderer's limb-darkened disc profile normalised to 1, `T`
//! the transmittance, `E` the solar irradiance) at any resolution, and its light-weighted
//! centre is the sun's direction to a small fraction of a pixel.

use super::camera::{equirect_point, Camera, Projection};
use super::output::LinearImage;
use super::shade::Scene;
use crate::mapping;
use crate::spectral::{colour, SpectralScene};
use glam::{DMat3, DVec3};
use std::f64::consts::PI;

/// Rings of equal area over the sun disc in [`resolve_sun_disc`].
pub const SUN_RINGS: usize = 24;

/// Directions per ring in [`resolve_sun_disc`].
pub const SUN_SECTORS: usize = 32;

/// What a map shows in the directions below the local horizontal (elevation < 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LowerHemisphere {
    /// The planet's ground (and, from high up, the sky beyond its limb) as rendered.
    Ground,
    /// Zero.
    Black,
    /// This linear RGB, in the image's units.
    Colour([f32; 3]),
}

/// How the baker shades the few rays it redoes, in the units of the image it fixes.
pub trait EnvironmentShading: Sync {
    /// Radiance along `ray` (unit) from `camera` (km) without the sun disc: the ground seen
    /// through the air if the ray meets it, else the sky.
    fn radiance_without_sun_disc(&self, camera: DVec3, ray: DVec3, sun: DVec3) -> DVec3;
    /// Sunlight reaching `camera` from the direction `ray` of the sun disc: `T(ray) ⊙ E`, the
    /// solar irradiance times the transmittance to the top (0 where the ray meets the ground).
    fn sunlight(&self, camera: DVec3, ray: DVec3, sun: DVec3) -> DVec3;
    /// Relative radiance of the sun disc (any scale) at cosine `cos_angle` from its centre,
    /// 0 outside it.
    fn sun_disc_profile(&self, cos_angle: f64) -> f64;
    /// Angular radius of the sun disc, rad.
    fn sun_angular_radius_rad(&self) -> f64;
}

/// [`EnvironmentShading`] of a three-channel scene as its frames show it: each value times the
/// frame's colour matrix ([`Scene::frame_colour_matrix`]), as [`super::frame::render_linear`]
/// applies it.
pub struct SceneShading<'a> {
    scene: &'a Scene<'a>,
    colour: Option<DMat3>,
}

impl<'a> SceneShading<'a> {
    /// The shading of `scene` for frames seen from `camera` with the sun towards `sun`.
    pub fn new(scene: &'a Scene<'a>, camera: DVec3, sun: DVec3) -> SceneShading<'a> {
        SceneShading {
            scene,
            colour: scene.frame_colour_matrix(camera, sun),
        }
    }

    fn shown(&self, l: DVec3) -> DVec3 {
        self.colour.map_or(l, |k| k * l)
    }
}

impl EnvironmentShading for SceneShading<'_> {
    fn radiance_without_sun_disc(&self, camera: DVec3, ray: DVec3, sun: DVec3) -> DVec3 {
        let s = self.scene;
        let l = s
            .ground_radiance(camera, ray, sun)
            .unwrap_or_else(|| s.sky_and_sun_radiance(s.clamp_camera(camera), ray, sun, false));
        self.shown(l)
    }

    fn sunlight(&self, camera: DVec3, ray: DVec3, _sun: DVec3) -> DVec3 {
        let s = self.scene;
        let shell = &s.tables.shell;
        let camera = s.clamp_camera(camera);
        let r = camera.length();
        // Only the transmittance of the sky lookup (`Scene::sky_radiance`), a 2D read.
        let transmittance = match mapping::enter_atmosphere(shell, r, camera.dot(ray) / r, 0.0, 0.0)
        {
            None => DVec3::ONE,
            Some((r, mu, _, _)) if !mapping::ray_intersects_ground(shell, r, mu) => {
                s.tables.transmittance_to_top(r, mu)
            }
            Some(_) => DVec3::ZERO,
        };
        self.shown(transmittance * s.atmosphere.solar_irradiance)
    }

    fn sun_disc_profile(&self, cos_angle: f64) -> f64 {
        self.scene.sun_disc_radiance(cos_angle).element_sum()
    }

    fn sun_angular_radius_rad(&self) -> f64 {
        self.scene.atmosphere.sun_angular_radius_rad
    }
}

/// [`EnvironmentShading`] of N-band tables in absolute linear sRGB, as
/// [`crate::spectral::shade::render_linear_spectral`] shades them.
impl EnvironmentShading for SpectralScene<'_> {
    fn radiance_without_sun_disc(&self, camera: DVec3, ray: DVec3, sun: DVec3) -> DVec3 {
        colour::xyz_to_linear_srgb(self.xyz_of(|s| {
            s.ground_radiance(camera, ray, sun)
                .unwrap_or_else(|| s.sky_and_sun_radiance(s.clamp_camera(camera), ray, sun, false))
        }))
    }

    fn sunlight(&self, camera: DVec3, ray: DVec3, sun: DVec3) -> DVec3 {
        colour::xyz_to_linear_srgb(
            self.xyz_of(|s| s.sky_radiance(camera, ray, sun).1 * s.atmosphere.solar_irradiance),
        )
    }

    fn sun_disc_profile(&self, cos_angle: f64) -> f64 {
        self.triplet(0).sun_disc_radiance(cos_angle).element_sum()
    }

    fn sun_angular_radius_rad(&self) -> f64 {
        self.atmospheres[0].sun_angular_radius_rad
    }
}

/// Solid angle (sr) of a pixel of row `y` of a `width` × `height` latitude–longitude map:
/// `(2π/W)(cos(π y/H) − cos(π (y + 1)/H))`.
pub fn equirect_pixel_solid_angle(width: usize, height: usize, y: usize) -> f64 {
    let polar = |v: f64| PI * v / height as f64;
    std::f64::consts::TAU / width as f64 * (polar(y as f64).cos() - polar(y as f64 + 1.0).cos())
}

/// Directions over the sun disc centred on `sun` (unit) of angular radius `alpha` (rad):
/// [`SUN_RINGS`] rings of equal area (ring i at angle `α √((i + ½)/rings)`) of [`SUN_SECTORS`]
/// directions each, every ring turned by half a sector from the last; each direction stands for
/// the same solid angle, `π α² / (rings · sectors)`.
pub fn sun_disc_directions(sun: DVec3, alpha: f64) -> Vec<DVec3> {
    let (t1, t2) = sun.any_orthonormal_pair();
    let mut out = Vec::with_capacity(SUN_RINGS * SUN_SECTORS);
    for ring in 0..SUN_RINGS {
        let angle = alpha * ((ring as f64 + 0.5) / SUN_RINGS as f64).sqrt();
        let (s, c) = angle.sin_cos();
        for sector in 0..SUN_SECTORS {
            let turn = (sector as f64 + 0.5 * (ring % 2) as f64) / SUN_SECTORS as f64;
            let (sp, cp) = (std::f64::consts::TAU * turn).sin_cos();
            out.push(sun * c + (t1 * cp + t2 * sp) * s);
        }
    }
    out
}

/// Replaces the point-sampled sun disc of the latitude–longitude map `image` (rendered for
/// `camera` with [`Projection::Equirect`] by the shading `shading` describes) by the disc
/// integrated over the pixels it covers (module doc). Pixels whose centre ray lies in the
/// disc are shaded again without it; then each of the disc's directions adds
/// `b_k w_i T(d_i) E / Ω_k` to the four pixels k around it (bilinear weights `b_k`).
pub fn resolve_sun_disc(
    shading: &impl EnvironmentShading,
    camera: &Camera,
    sun: DVec3,
    image: &mut LinearImage,
) {
    let (width, height) = (image.width, image.height);
    let alpha = shading.sun_angular_radius_rad();
    if !(alpha > 0.0 && sun.is_finite()) {
        return;
    }
    // 2 % wider than the disc: the packets test cos α in f32, which resolves the edge to
    // ~0.3 % of α, and no centre ray they found in the disc may keep its point sample.
    let cos_inside = (alpha * 1.02).cos();
    let (_, v_sun) = equirect_point(width, height, sun);
    let rows_per_radian = height as f64 / PI;
    let reach = alpha * 1.02 * rows_per_radian + 1.0;
    let first = (v_sun - reach).floor().max(0.0) as usize;
    let last = ((v_sun + reach).ceil() as usize).min(height - 1);
    for y in first..=last {
        for x in 0..width {
            let ray = camera.ray_in(Projection::Equirect, x, y);
            if ray.dot(sun) > cos_inside {
                let l = shading.radiance_without_sun_disc(camera.position, ray, sun);
                image.set(x, y, l.as_vec3().to_array());
            }
        }
    }
    let directions = sun_disc_directions(sun, alpha);
    let weights: Vec<f64> = directions
        .iter()
        .map(|d| shading.sun_disc_profile(d.dot(sun)).max(0.0))
        .collect();
    let total: f64 = weights.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return;
    }
    for (d, w) in directions.iter().zip(&weights) {
        let light = shading.sunlight(camera.position, *d, sun) * (w / total);
        for (x, y, share) in bilinear_taps(width, height, *d) {
            let value = DVec3::from_array(image.get(x, y).map(f64::from))
                + light * (share / equirect_pixel_solid_angle(width, height, y));
            image.set(x, y, value.as_vec3().to_array());
        }
    }
}

/// The four pixels around direction `d` of a `width` × `height` latitude–longitude map and
/// their bilinear weights (summing to 1) from `d`'s position between their centres: columns
/// wrap around, rows are clamped at the poles. Light split this way has its weighted centre
/// at `d` in map coordinates, so the map read bilinearly (as renderers read environment maps)
/// puts it there.
pub fn bilinear_taps(width: usize, height: usize, d: DVec3) -> [(usize, usize, f64); 4] {
    let (u, v) = equirect_point(width, height, d);
    let (fu, fv) = (u - 0.5, (v - 0.5).clamp(0.0, height as f64 - 1.0));
    let (x0, y0) = (fu.floor(), fv.floor());
    let (tx, ty) = (fu - x0, fv - y0);
    let column = |i: f64| (i as i64).rem_euclid(width as i64) as usize;
    let (xa, xb) = (column(x0), column(x0 + 1.0));
    let (ya, yb) = (y0 as usize, (y0 as usize + 1).min(height - 1));
    [
        (xa, ya, (1.0 - tx) * (1.0 - ty)),
        (xb, ya, tx * (1.0 - ty)),
        (xa, yb, (1.0 - tx) * ty),
        (xb, yb, tx * ty),
    ]
}

/// Sets every pixel of the latitude–longitude map `image` whose centre lies below the
/// horizontal (elevation < 0: the rows below the middle) to `lower`'s value; `Ground` leaves
/// the map as it is.
pub fn apply_lower_hemisphere(image: &mut LinearImage, lower: LowerHemisphere) {
    let value = match lower {
        LowerHemisphere::Ground => return,
        LowerHemisphere::Black => [0.0; 3],
        LowerHemisphere::Colour(rgb) => rgb,
    };
    // Row y's centre has elevation π/2 − π (y + ½)/H < 0 iff 2y + 1 > H.
    let first = image.height / 2;
    let first = if 2 * first + 1 > image.height {
        first
    } else {
        first + 1
    };
    let width = image.width;
    for px in image.rgb[3 * width * first..].chunks_exact_mut(3) {
        px.copy_from_slice(&value);
    }
}

/// Multiplies every pixel of `image` channel by channel by `factors`.
pub fn scale_channels(image: &mut LinearImage, factors: [f32; 3]) {
    for px in image.rgb.chunks_exact_mut(3) {
        for (v, f) in px.iter_mut().zip(factors) {
            *v *= f;
        }
    }
}

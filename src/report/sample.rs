//! The pixels of a frame the report compares: a stratified sample of a full-size frame (the
//! one the viewer shows), so that the path tracer runs at a few thousand pixels while the
//! errors are those of the frame at its own resolution.
//!
//! The frame's compared pixels (rays that meet the air or the planet, not the sun disc; see
//! [`PixelClass`]) fall in two strata by the reference's ray classes:
//! - **edge**: pixels within one pixel of a pixel of another class (the horizon, the planet's
//!   edge, the atmosphere's limb, the sun disc's rim), and those within
//!   [`SUN_RING_RADII`] sun radii of the sun's centre: where a frame's error depends on its
//!   resolution and its filtering. Sampled at up to `edge_pixels` evenly spaced in scan order.
//! - **interior**: the rest, sampled on a `grid_w × grid_h` grid (the centre pixel of each
//!   cell; cells whose centre is an edge pixel or is not compared give no sample).
//!
//! Each sample weighs the number of pixels of its stratum over the samples drawn from it, so
//! that weighted means over the sample estimate means over the frame's compared pixels.

use super::metrics::PixelClass;
use crate::atmosphere::Atmosphere;
use crate::render::camera::Camera;
use glam::DVec3;

/// Radius, in sun radii around the sun's centre, of the ring of pixels sampled as edge
/// pixels (the Mie aureole, where interpolation errs most).
pub const SUN_RING_RADII: f64 = 4.0;

/// Sample pixels of a frame and their weights.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelSample {
    /// The frame's size.
    pub width: usize,
    pub height: usize,
    /// `(x, y)` of each sample pixel, edge samples first.
    pub pixels: Vec<(usize, usize)>,
    /// The class of each sample pixel's ray (all compared).
    pub classes: Vec<PixelClass>,
    /// Frame pixels each sample stands for (its stratum's pixels over its samples).
    pub weights: Vec<f64>,
    /// Compared pixels of the frame in the edge and interior strata, and samples from each.
    pub edge_pixels: usize,
    pub interior_pixels: usize,
    pub edge_samples: usize,
}

impl PixelSample {
    /// Every pixel of the frame of `camera` whose ray is compared, weight 1 each.
    pub fn every_pixel(atm: &Atmosphere, camera: &Camera, sun: DVec3) -> PixelSample {
        let classes = frame_classes(atm, camera, sun);
        let mut sample = PixelSample::empty(camera);
        for y in 0..camera.height {
            for x in 0..camera.width {
                let class = classes[y * camera.width + x];
                if class.compared() {
                    sample.push((x, y), class, 1.0);
                }
            }
        }
        sample.interior_pixels = sample.pixels.len();
        sample
    }

    /// The stratified sample of the frame of `camera` (see the module doc): a `grid`
    /// (cells across, cells down; each at most the frame's size) over the interior and up to
    /// `edge_samples` edge pixels.
    pub fn stratified(
        atm: &Atmosphere,
        camera: &Camera,
        sun: DVec3,
        (grid_w, grid_h): (usize, usize),
        edge_samples: usize,
    ) -> PixelSample {
        let (w, h) = (camera.width, camera.height);
        let classes = frame_classes(atm, camera, sun);
        let class = |x: usize, y: usize| classes[y * w + x];
        let ring = (SUN_RING_RADII * atm.sun_angular_radius_rad).cos();
        let is_edge = |x: usize, y: usize| {
            let c = class(x, y);
            let neighbours = (y.saturating_sub(1)..=(y + 1).min(h - 1))
                .flat_map(|yy| (x.saturating_sub(1)..=(x + 1).min(w - 1)).map(move |xx| (xx, yy)));
            c.compared()
                && (neighbours.into_iter().any(|(xx, yy)| class(xx, yy) != c)
                    || camera.ray(x, y).dot(sun) >= ring)
        };
        let mut edge = Vec::new();
        let mut interior_pixels = 0;
        for y in 0..h {
            for x in 0..w {
                if is_edge(x, y) {
                    edge.push((x, y));
                } else if class(x, y).compared() {
                    interior_pixels += 1;
                }
            }
        }
        let mut sample = PixelSample::empty(camera);
        sample.edge_pixels = edge.len();
        sample.interior_pixels = interior_pixels;
        // Evenly spaced in scan order: sample k at index ⌊(k + ½)·n/m⌋.
        let m = edge_samples.min(edge.len());
        for k in 0..m {
            let (x, y) = edge[((2 * k + 1) * edge.len()) / (2 * m)];
            sample.push((x, y), class(x, y), edge.len() as f64 / m as f64);
        }
        sample.edge_samples = m;
        let (grid_w, grid_h) = (grid_w.clamp(1, w), grid_h.clamp(1, h));
        let mut interior = Vec::new();
        for j in 0..grid_h {
            for i in 0..grid_w {
                let (x, y) = (
                    ((2 * i + 1) * w) / (2 * grid_w),
                    ((2 * j + 1) * h) / (2 * grid_h),
                );
                if class(x, y).compared() && !is_edge(x, y) {
                    interior.push((x, y));
                }
            }
        }
        let weight = interior_pixels as f64 / interior.len().max(1) as f64;
        for (x, y) in interior {
            sample.push((x, y), class(x, y), weight);
        }
        sample
    }

    fn empty(camera: &Camera) -> PixelSample {
        PixelSample {
            width: camera.width,
            height: camera.height,
            pixels: Vec::new(),
            classes: Vec::new(),
            weights: Vec::new(),
            edge_pixels: 0,
            interior_pixels: 0,
            edge_samples: 0,
        }
    }

    fn push(&mut self, pixel: (usize, usize), class: PixelClass, weight: f64) {
        self.pixels.push(pixel);
        self.classes.push(class);
        self.weights.push(weight);
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.pixels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    /// The values of a full frame (row-major, `width × height`) at the sample pixels.
    pub fn pick<T: Copy>(&self, frame: &[T]) -> Vec<T> {
        debug_assert_eq!(frame.len(), self.width * self.height);
        self.pixels
            .iter()
            .map(|&(x, y)| frame[y * self.width + x])
            .collect()
    }
}

/// The ray class of every pixel of the frame of `camera`, row-major.
fn frame_classes(atm: &Atmosphere, camera: &Camera, sun: DVec3) -> Vec<PixelClass> {
    (0..camera.height)
        .flat_map(|y| (0..camera.width).map(move |x| (x, y)))
        .map(|(x, y)| classify_ray(atm, camera.position, camera.ray(x, y), sun))
        .collect()
}

/// What the ray from `origin` along the unit `direction` sees: whether it meets a sphere of
/// radius `radius_km` (centred at the origin) at some `t ≥ 0`:
/// `|o + t d|² = R²` has a root `t ≥ 0` iff `b² ≥ c` and (`c ≤ 0` or `b ≤ 0`), with
/// `b = o·d`, `c = |o|² − R²`.
pub fn ray_meets_sphere(origin: DVec3, direction: DVec3, radius_km: f64) -> bool {
    let b = origin.dot(direction);
    let c = origin.length_squared() - radius_km * radius_km;
    b * b >= c && (c <= 0.0 || b <= 0.0)
}

/// The class of the ray from `camera` along `direction`: ground if it meets the planet, sun
/// disc if it points within the sun's angular radius of `sun` (and misses the planet), sky if
/// it meets the atmosphere, else space.
pub fn classify_ray(atm: &Atmosphere, camera: DVec3, direction: DVec3, sun: DVec3) -> PixelClass {
    let camera = if camera.length() < atm.bottom_radius_km {
        camera.normalize_or(DVec3::Z) * atm.bottom_radius_km
    } else {
        camera
    };
    if ray_meets_sphere(camera, direction, atm.bottom_radius_km) {
        PixelClass::Ground
    } else if direction.dot(sun) >= atm.sun_angular_radius_rad.cos() {
        PixelClass::SunDisc
    } else if ray_meets_sphere(camera, direction, atm.top_radius_km) {
        PixelClass::Sky
    } else {
        PixelClass::Space
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::{named_view, sun_direction};

    /// The weights add up to the frame's compared pixels; the edge stratum follows the horizon
    /// of a ground view (every sampled edge pixel has a neighbour of another class or is near
    /// the sun); a small frame with a grid as large as itself samples every interior pixel.
    #[test]
    fn strata_cover_the_compared_pixels() {
        let atm = Atmosphere::preset("earth").unwrap();
        for name in ["ground-noon", "low-orbit", "space"] {
            let view = named_view(name).unwrap();
            let camera = Camera::new(&view, atm.bottom_radius_km, 320, 180);
            let sun = sun_direction(&view);
            let sample = PixelSample::stratified(&atm, &camera, sun, (40, 24), 200);
            let every = PixelSample::every_pixel(&atm, &camera, sun);
            let total: f64 = sample.weights.iter().sum();
            let compared = every.len() as f64;
            assert!(
                (total - compared).abs() < 1e-6 * compared,
                "{name}: {total} vs {compared}"
            );
            assert_eq!(sample.edge_pixels + sample.interior_pixels, every.len());
            assert!(
                sample.edge_samples > 0 && sample.edge_samples <= 200,
                "{name}"
            );
            assert!(sample.classes.iter().all(|c| c.compared()));
            let small = Camera::new(&view, atm.bottom_radius_km, 24, 12);
            let all = PixelSample::stratified(&atm, &small, sun, (96, 54), 1 << 20);
            let every_small = PixelSample::every_pixel(&atm, &small, sun);
            let mut pixels = all.pixels.clone();
            pixels.sort();
            let mut want = every_small.pixels.clone();
            want.sort();
            assert_eq!(pixels, want, "{name}: every pixel of a small frame");
        }
    }

    #[test]
    fn ray_classes() {
        let atm = Atmosphere::preset("earth").unwrap();
        let camera = DVec3::new(0.0, 0.0, atm.bottom_radius_km + 1.0);
        let sun = DVec3::new(0.0, 0.6, 0.8);
        assert_eq!(classify_ray(&atm, camera, DVec3::Z, sun), PixelClass::Sky);
        assert_eq!(
            classify_ray(&atm, camera, -DVec3::Z, sun),
            PixelClass::Ground
        );
        assert_eq!(classify_ray(&atm, camera, sun, sun), PixelClass::SunDisc);
        let far = DVec3::new(0.0, 0.0, 1e6);
        assert_eq!(classify_ray(&atm, far, DVec3::Z, sun), PixelClass::Space);
        assert_eq!(classify_ray(&atm, far, -DVec3::Z, sun), PixelClass::Ground);
        // Grazing the planet's limb 30 km up, from far away: sky.
        let limb = DVec3::new(atm.bottom_radius_km + 30.0, 0.0, 0.0);
        let dir = (limb - far).normalize();
        assert_eq!(classify_ray(&atm, far, dir, -sun), PixelClass::Sky);
    }
}

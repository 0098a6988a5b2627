//! Cameras and the named views shared by the viewer, `render`, `bench` and the tests.
//! World frame: planet centre at the origin, km; the camera stands above (0, 0, bottom);
//! local zenith +z, azimuth 0 along +x.

use glam::DVec3;

/// The lowest camera altitude (km) a camera and shading handle (1 mm); lower cameras are
/// lifted to it.
pub const MIN_CAMERA_ALTITUDE_KM: f64 = 1e-6;

/// A pose: altitude above the ground (km), view zenith/azimuth, sun zenith/azimuth (deg),
/// vertical field of view (deg).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub altitude_km: f64,
    pub view_zenith_deg: f64,
    pub view_azimuth_deg: f64,
    pub sun_zenith_deg: f64,
    pub sun_azimuth_deg: f64,
    pub fov_deg: f64,
}

/// The named views of issue 3 (altitude, view zenith/azimuth, sun zenith/azimuth, fov).
pub const NAMED_VIEWS: &[(&str, View)] = &[
    ("ground-noon", view(0.002, 85.0, 0.0, 30.0, 30.0, 90.0)),
    ("ground-sunset", view(0.002, 88.0, 0.0, 89.0, 0.0, 90.0)),
    ("twilight", view(0.002, 80.0, 0.0, 96.0, 0.0, 90.0)),
    ("airliner", view(10.0, 95.0, 0.0, 60.0, 90.0, 90.0)),
    ("low-orbit", view(400.0, 105.0, 0.0, 70.0, 0.0, 90.0)),
    ("space", view(40000.0, 180.0, 0.0, 60.0, 0.0, 30.0)),
    ("far-space", view(1e6, 180.0, 0.0, 60.0, 0.0, 10.0)),
];

const fn view(
    altitude_km: f64,
    view_zenith_deg: f64,
    view_azimuth_deg: f64,
    sun_zenith_deg: f64,
    sun_azimuth_deg: f64,
    fov_deg: f64,
) -> View {
    View {
        altitude_km,
        view_zenith_deg,
        view_azimuth_deg,
        sun_zenith_deg,
        sun_azimuth_deg,
        fov_deg,
    }
}

/// The exposure each named view is shown at (the default of `render`, `view` and `bench`
/// unless `--exposure` is given): 10 (Bruneton's demo) by day; the sky 6° after sunset is
/// about 40× darker; the lit planet from far away is brighter than any part of the sky from the
/// ground.
pub const NAMED_EXPOSURES: &[(&str, f32)] = &[
    ("ground-noon", 10.0),
    ("ground-sunset", 10.0),
    ("twilight", 400.0),
    ("airliner", 10.0),
    ("low-orbit", 10.0),
    ("space", 4.0),
    ("far-space", 4.0),
];

/// The exposure of the named view `name` ([`NAMED_EXPOSURES`]), 10 for any other name.
pub fn named_view_exposure(name: &str) -> f32 {
    NAMED_EXPOSURES
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(10.0, |(_, e)| *e)
}

/// The named view called `name`.
pub fn named_view(name: &str) -> Option<View> {
    NAMED_VIEWS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
}

/// Unit vector from a zenith angle and an azimuth (deg) in the local frame:
/// `(sin θ cos φ, sin θ sin φ, cos θ)`.
pub fn direction(zenith_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (st, ct) = zenith_deg.to_radians().sin_cos();
    let (sp, cp) = azimuth_deg.to_radians().sin_cos();
    DVec3::new(st * cp, st * sp, ct)
}

/// A pinhole camera: position (km), orthonormal basis, and the image plane scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub forward: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    /// `tan(fov/2)`, the half-height of the image plane at distance 1.
    pub tan_half_fov: f64,
    pub width: usize,
    pub height: usize,
}

impl Camera {
    /// The camera of `view` over a planet of radius `bottom_radius_km`, for a `width` ×
    /// `height` image. The "up" of the image is the local zenith projected on the image plane
    /// (or +y when looking straight up or down).
    pub fn new(view: &View, bottom_radius_km: f64, width: usize, height: usize) -> Camera {
        let position = DVec3::new(
            0.0,
            0.0,
            bottom_radius_km + view.altitude_km.max(MIN_CAMERA_ALTITUDE_KM),
        );
        let forward = direction(view.view_zenith_deg, view.view_azimuth_deg);
        let reference = if forward.z.abs() > 0.999_999 {
            direction(90.0, view.view_azimuth_deg)
        } else {
            DVec3::Z
        };
        let right = forward.cross(reference).normalize();
        let up = right.cross(forward);
        Camera {
            position,
            forward,
            right,
            up,
            tan_half_fov: (view.fov_deg.to_radians() * 0.5).tan(),
            width,
            height,
        }
    }

    /// Unit direction through the centre of pixel (x, y), y = 0 the top row:
    /// `normalize(F + R·sx + U·sy)` at the [`ImagePlane`] point of the pixel.
    pub fn ray(&self, x: usize, y: usize) -> DVec3 {
        let plane = self.image_plane();
        (self.forward + self.right * plane.x(x as f64) + self.up * plane.y(y as f64)).normalize()
    }

    /// The map from pixels to the image plane at distance 1.
    pub fn image_plane(&self) -> ImagePlane {
        let aspect = self.width as f64 / self.height as f64;
        let ax = self.tan_half_fov * aspect;
        ImagePlane {
            kx: 2.0 * ax / self.width as f64,
            ax,
            ky: 2.0 * self.tan_half_fov / self.height as f64,
            ay: self.tan_half_fov,
        }
    }
}

/// The image plane of a pinhole camera at distance 1 along its forward axis: the centre of
/// pixel column x is at `sx = (x + 0.5)·kx − ax` along the right axis and that of row y at
/// `sy = ay − (y + 0.5)·ky` along the up axis (`ax = tan(fov/2)·width/height`,
/// `ay = tan(fov/2)`, `kx = 2·ax/width`, `ky = 2·ay/height`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImagePlane {
    pub kx: f64,
    pub ax: f64,
    pub ky: f64,
    pub ay: f64,
}

impl ImagePlane {
    /// `sx` of (fractional) pixel column x.
    #[inline]
    pub fn x(&self, x: f64) -> f64 {
        (x + 0.5) * self.kx - self.ax
    }

    /// `sy` of (fractional) pixel row y.
    #[inline]
    pub fn y(&self, y: f64) -> f64 {
        self.ay - (y + 0.5) * self.ky
    }
}

/// How pixels map to directions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Projection {
    /// Pinhole camera along the view direction.
    Perspective,
    /// Latitude–longitude environment map around the camera position ([`equirect_direction`]):
    /// the image centre looks along azimuth 0 (+x), the azimuth grows to the left, the top row
    /// is the zenith (+z). This is the convention of Blender's Environment Texture (whose world
    /// is z-up like this one) and of OpenEXR's and Mitsuba's lat-long maps (which are y-up).
    Equirect,
}

/// Direction of the point (`u`, `v`) of a `width` × `height` latitude–longitude map, in pixel
/// units from the top-left corner (pixel (x, y) spans [x, x + 1) × [y, y + 1)): azimuth
/// `φ = π − 2π u/W`, elevation `θ = π/2 − π v/H`, direction `(cos θ cos φ, cos θ sin φ, sin θ)`.
/// So the centre column looks along +x, a quarter of the width left of it along +y, and the
/// azimuth grows to the left as in the perspective frames (whose "right" is `forward × z`).
pub fn equirect_direction(width: usize, height: usize, u: f64, v: f64) -> DVec3 {
    let phi = std::f64::consts::PI - std::f64::consts::TAU * u / width as f64;
    let theta = std::f64::consts::FRAC_PI_2 - std::f64::consts::PI * v / height as f64;
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    DVec3::new(ct * cp, ct * sp, st)
}

/// The point (`u`, `v`) of a `width` × `height` latitude–longitude map (pixel units, as in
/// [`equirect_direction`], `u` in [0, W), `v` in [0, H]) that direction `d` (any length > 0)
/// falls on: `u = W (π − atan2(d_y, d_x)) / 2π`, `v = H (π/2 − asin(d_z/|d|)) / π`.
pub fn equirect_point(width: usize, height: usize, d: DVec3) -> (f64, f64) {
    let phi = d.y.atan2(d.x);
    let elevation = (d.z / d.length()).clamp(-1.0, 1.0).asin();
    let w = width as f64;
    // atan2 lies in [−π, π], so u in [0, W]; W itself (φ = −π) is the left edge again.
    let u = w * (std::f64::consts::PI - phi) / std::f64::consts::TAU;
    let v = height as f64 * (std::f64::consts::FRAC_PI_2 - elevation) / std::f64::consts::PI;
    (if u >= w { u - w } else { u }, v)
}

impl Camera {
    /// Direction of pixel (x, y) in `projection` (the view direction only matters in
    /// perspective).
    pub fn ray_in(&self, projection: Projection, x: usize, y: usize) -> DVec3 {
        match projection {
            Projection::Perspective => self.ray(x, y),
            Projection::Equirect => equirect_pixel_direction(self.width, self.height, x, y),
        }
    }
}

/// The sines and cosines of the azimuths of a map's columns and the elevations of its rows
/// (pixel centres), as [`equirect_direction`] computes them.
struct EquirectAngles {
    size: (usize, usize),
    columns: Vec<(f64, f64)>,
    rows: Vec<(f64, f64)>,
}

thread_local! {
    /// The angles of the last map size a thread shaded (a frame asks for every pixel once).
    static EQUIRECT_ANGLES: std::cell::RefCell<Option<EquirectAngles>> =
        const { std::cell::RefCell::new(None) };
}

/// [`equirect_direction`] at the centre of pixel (x, y), the same values from sines and
/// cosines computed once per column and row.
fn equirect_pixel_direction(width: usize, height: usize, x: usize, y: usize) -> DVec3 {
    if x >= width || y >= height {
        return equirect_direction(width, height, x as f64 + 0.5, y as f64 + 0.5);
    }
    EQUIRECT_ANGLES.with(|cell| {
        let mut angles = cell.borrow_mut();
        if angles.as_ref().is_none_or(|a| a.size != (width, height)) {
            let phi = |x: usize| {
                std::f64::consts::PI - std::f64::consts::TAU * (x as f64 + 0.5) / width as f64
            };
            let theta = |y: usize| {
                std::f64::consts::FRAC_PI_2
                    - std::f64::consts::PI * (y as f64 + 0.5) / height as f64
            };
            *angles = Some(EquirectAngles {
                size: (width, height),
                columns: (0..width).map(|x| phi(x).sin_cos()).collect(),
                rows: (0..height).map(|y| theta(y).sin_cos()).collect(),
            });
        }
        let a = angles.as_ref().expect("just filled");
        let ((sp, cp), (st, ct)) = (a.columns[x], a.rows[y]);
        DVec3::new(ct * cp, ct * sp, st)
    })
}

/// The sun direction of a view.
pub fn sun_direction(view: &View) -> DVec3 {
    direction(view.sun_zenith_deg, view.sun_azimuth_deg)
}

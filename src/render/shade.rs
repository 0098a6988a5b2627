//! Scalar shading of one view ray from the tables (Bruneton 2017's `GetSkyRadiance`,
//! `GetSkyRadianceToPoint`, `GetSunAndSkyIrradiance`): sky, ground through aerial
//! perspective, the sun disc. This is the oracle of the packet path ([`super::packet`]),
//! whose stages have the same names and order: `ray_start`, `sky_radiance`,
//! `ground_radiance`, `sun_disc_radiance` from `limb_darkening`.

use super::camera::MIN_CAMERA_ALTITUDE_KM;
use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase, BandAtmosphere};
use crate::integrate::{self, smoothstep, transmittance_along_ray};
use crate::mapping::{self, safe_sqrt};
use crate::mapping::{Shell, TableSizes};
use crate::simd::lanes::{LaneRow, ScatteringSlab, TransmittanceRow};
use crate::spectral::rgb_colour::ColourMatrices;
use crate::tables::{MuSBlend, TableSet, TransmittanceTable};
use glam::{DMat3, DVec3};
use std::f64::consts::PI;
use std::sync::OnceLock;

/// Limb-darkening coefficient u of the sun disc: `1 − u(1 − sqrt(1 − (θ/α)²))`.
pub const SUN_LIMB_DARKENING_U: f64 = 0.6;

/// The sun zenith cosine over which single Mie scattering to a point fades in from 0 (at the
/// horizon), Bruneton's guard against single-Mie artefacts at sunset ([`mie_fade`]).
pub const MIE_FADE_MU_S: f64 = 0.01;

/// The fade of single Mie scattering to a point at sun zenith cosine `mu_s`:
/// `smoothstep(0, MIE_FADE_MU_S, mu_s)`.
#[inline]
pub fn mie_fade(mu_s: f64) -> f64 {
    smoothstep(0.0, MIE_FADE_MU_S, mu_s)
}

/// A camera position over `shell` lifted onto the lowest altitude shading handles, 1 mm:
/// `camera / r · max(r, bottom + MIN_CAMERA_ALTITUDE_KM)`, the +z axis for a camera at the
/// centre or not finite ([`Scene::clamp_camera`]).
pub fn clamp_camera(shell: &crate::mapping::Shell, camera: DVec3) -> DVec3 {
    let lowest = shell.bottom_radius_km + MIN_CAMERA_ALTITUDE_KM;
    let r = camera.length();
    if !(r.is_finite() && r > 0.0) {
        return DVec3::new(0.0, 0.0, lowest);
    }
    if r >= lowest {
        camera
    } else {
        camera * (lowest / r)
    }
}

/// What a frame needs whatever shades its pixels (the per-pixel path from the Bruneton
/// tables, or a direction table): the shell, the atmosphere's bands (the phase functions, the
/// sun, the ground), a transmittance table in the Bruneton mapping (the sun disc is seen
/// through it) and the colour matrices. A [`Scene`] has one ([`Scene::base`]); so do Hillaire's
/// tables ([`crate::hillaire::HillaireLuts::base`]), which have no 4D tables.
#[derive(Clone, Copy, Debug)]
pub struct FrameBase<'a> {
    pub shell: Shell,
    /// The transmittance fields give `transmittance`'s texel counts; the scattering fields
    /// only set how the packet path's per-frame row constants are laid out.
    pub sizes: TableSizes,
    /// `T(r, mu)` and `τ(r, mu)` to the top ([`mapping::transmittance_uv`]).
    pub transmittance: &'a TransmittanceTable,
    pub atmosphere: &'a BandAtmosphere,
    /// [`Scene::colour_matrices`].
    pub colour_matrices: Option<&'a ColourMatrices>,
}

impl FrameBase<'_> {
    /// [`clamp_camera`] over this shell.
    pub fn clamp_camera(&self, camera: DVec3) -> DVec3 {
        clamp_camera(&self.shell, camera)
    }

    /// `T(r, mu)` to the top (bilinear).
    pub fn transmittance_to_top(&self, r: f64, mu: f64) -> DVec3 {
        let (u, v) = mapping::transmittance_uv(&self.shell, &self.sizes, r, mu);
        self.transmittance.transmittance_at(u, v)
    }

    /// The colour matrix of a frame seen from `camera` (km, planet-centred) with the sun
    /// towards `sun` (unit): [`ColourMatrices::for_camera`] at the camera's altitude and sun
    /// zenith cosine; `None` without matrices, or where that matrix is the identity or not
    /// finite (the frame as shaded).
    pub fn frame_colour_matrix(&self, camera: DVec3, sun: DVec3) -> Option<DMat3> {
        let matrices = self.colour_matrices?;
        let shell = &self.shell;
        let r = camera.length();
        let mu_s = if r > 0.0 { camera.dot(sun) / r } else { 1.0 };
        let thickness = shell.top_radius_km - shell.bottom_radius_km;
        let k = matrices.for_camera(r - shell.bottom_radius_km, thickness, mu_s);
        (k != DMat3::IDENTITY && k.is_finite()).then_some(k)
    }

    /// Which side of the ray from `camera` (km) along `view` (unit) is seen: `None` if it misses
    /// the atmosphere, else whether it meets the ground (twin of the packet path's
    /// `PacketScene::ray_sides`, the test [`Self::radiance`] makes).
    pub fn ray_sides(&self, camera: DVec3, view: DVec3) -> Option<bool> {
        let camera = self.clamp_camera(camera);
        // The sun does not move where the ray starts or whether it meets the ground.
        ray_start(&self.shell, camera, view, DVec3::Z).map(|start| start.ground)
    }

    /// The sun disc seen along the ray from `camera` (km) along `view` (unit): its radiance
    /// ([`Self::sun_disc_radiance`]) times the transmittance to the top of the atmosphere, 0 if
    /// the ray meets the ground, unattenuated if it misses the atmosphere (the disc term of
    /// [`Self::radiance`]; twin of the packet path's `PacketScene::sun_disc_seen`).
    pub fn sun_disc_seen(&self, camera: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        let disc = self.sun_disc_radiance(view.dot(sun));
        if disc == DVec3::ZERO {
            return disc;
        }
        let camera = self.clamp_camera(camera);
        match ray_start(&self.shell, camera, view, sun) {
            None => disc,
            Some(start) if start.ground => DVec3::ZERO,
            Some(start) => self.transmittance_to_top(start.r, start.mu) * disc,
        }
    }

    /// Limb darkening of the sun disc for a ray at cosine `cos_angle` from its centre,
    /// `1 − u(1 − sqrt(1 − (θ/α)²))` with u = [`SUN_LIMB_DARKENING_U`]; 0 outside the disc.
    pub fn limb_darkening(&self, cos_angle: f64) -> f64 {
        let alpha = self.atmosphere.sun_angular_radius_rad;
        let theta = cos_angle.clamp(-1.0, 1.0).acos();
        if theta >= alpha {
            return 0.0;
        }
        let x = theta / alpha;
        1.0 - SUN_LIMB_DARKENING_U * (1.0 - safe_sqrt(1.0 - x * x))
    }

    /// Radiance of the sun disc outside the atmosphere for a ray at cosine `cos_angle` from its
    /// centre: `E_sun / (π α²)` times the [`Self::limb_darkening`] over `1 − u/3` (so that the
    /// disc still delivers E_sun: ∫ over the disc of `(1 − u(1 − sqrt(1 − x²))) 2x dx = 1 − u/3`),
    /// 0 outside the disc.
    pub fn sun_disc_radiance(&self, cos_angle: f64) -> DVec3 {
        let darkening = self.limb_darkening(cos_angle);
        if darkening == 0.0 {
            return DVec3::ZERO;
        }
        let alpha = self.atmosphere.sun_angular_radius_rad;
        self.atmosphere.solar_irradiance / (PI * alpha * alpha)
            * (darkening / (1.0 - SUN_LIMB_DARKENING_U / 3.0))
    }
}

/// Where the ray from `camera` (km, already lifted by [`clamp_camera`]) over `shell` along `view`
/// (unit) starts in the atmosphere, with the sun towards `sun`: the camera, or for a camera
/// above the top the point where the ray enters it; `None` if the ray misses it.
fn ray_start(shell: &Shell, camera: DVec3, view: DVec3, sun: DVec3) -> Option<RayStart> {
    let r = camera.length();
    let mu = camera.dot(view) / r;
    let mu_s = camera.dot(sun) / r;
    let nu = view.dot(sun);
    let (r, mu, mu_s, entry) = mapping::enter_atmosphere(shell, r, mu, mu_s, nu)?;
    let ground = mapping::ray_intersects_ground(shell, r, mu);
    Some(RayStart {
        r,
        mu,
        mu_s,
        nu,
        entry,
        ground,
    })
}

/// Where a view ray starts in the atmosphere (twin of the packet path's `RayStart`): the
/// camera, or for a camera above the top the point where the ray enters it.
#[derive(Clone, Copy, Debug)]
struct RayStart {
    /// Radius (km), view zenith cosine and sun zenith cosine at the start, and nu.
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
    /// Distance (km) from the camera to the start.
    entry: f64,
    /// Whether the ray meets the ground.
    ground: bool,
}

/// What shading needs: the tables, the atmosphere's band parameters, and (built on first use
/// by the packet path) the slabs of the scattering tables at the ground and at the top.
pub struct Scene<'a> {
    pub tables: &'a TableSet,
    pub atmosphere: &'a BandAtmosphere,
    /// How the scattering lookups interpolate between mu_s texels ([`MuSBlend`]).
    pub mu_s_blend: MuSBlend,
    /// The colour matrices whose `K` every rendered frame applies to each pixel's radiance,
    /// `K · L`, one `K` per frame ([`Scene::frame_colour_matrix`]; `None`: the radiance as
    /// shaded). The RGB mode's are [`crate::spectral::rgb_colour::fit_rgb_colours`]; the
    /// per-ray functions of `Scene` (`radiance`, `sky_radiance`, …) never apply them.
    pub colour_matrices: Option<ColourMatrices>,
    slabs: OnceLock<Slabs>,
}

/// The tables in the packet renderer's layout ([`crate::simd::lanes`]): the scattering
/// tables at the first (ground) and last (top) texel of the r axis, and the ground rows of
/// the transmittance and irradiance tables.
#[derive(Debug)]
pub struct Slabs {
    pub ground: ScatteringSlab,
    /// Whether any texel of the ground slab's ground half (rays from the ground into the
    /// ground: zero length) is non-zero; precomputation makes them 0.
    pub ground_rays_scatter: bool,
    pub top: ScatteringSlab,
    pub transmittance_ground: TransmittanceRow,
    pub irradiance_ground: LaneRow,
}

impl<'a> Scene<'a> {
    /// The scene of `tables` computed for `atmosphere` (mu_s blended by
    /// [`crate::tables::mu_s_blend`]).
    pub fn new(tables: &'a TableSet, atmosphere: &'a BandAtmosphere) -> Scene<'a> {
        Scene::with_mu_s_blend(tables, atmosphere, MuSBlend::PowerMean)
    }

    /// The scene of `tables` with the mu_s interpolation `mu_s_blend` ([`MuSBlend::Linear`]
    /// for folded linear-sRGB tables and their per-triplet reference).
    pub fn with_mu_s_blend(
        tables: &'a TableSet,
        atmosphere: &'a BandAtmosphere,
        mu_s_blend: MuSBlend,
    ) -> Scene<'a> {
        Scene {
            tables,
            atmosphere,
            mu_s_blend,
            colour_matrices: None,
            slabs: OnceLock::new(),
        }
    }

    /// This scene with every frame shown through the one colour matrix `k`
    /// ([`Scene::colour_matrices`]; the identity or a matrix that is not finite leaves frames
    /// as shaded).
    pub fn with_colour_matrix(self, k: DMat3) -> Scene<'a> {
        self.with_colour_matrices(ColourMatrices::constant(k))
    }

    /// This scene with frames shown through `matrices` ([`Scene::colour_matrices`]).
    pub fn with_colour_matrices(mut self, matrices: ColourMatrices) -> Scene<'a> {
        self.colour_matrices = Some(matrices);
        self
    }

    /// The colour matrix of a frame seen from `camera` (km, planet-centred) with the sun
    /// towards `sun` (unit): [`ColourMatrices::for_camera`] at the camera's altitude and sun
    /// zenith cosine; `None` without matrices, or where that matrix is the identity or not
    /// finite (the frame as shaded).
    pub fn frame_colour_matrix(&self, camera: DVec3, sun: DVec3) -> Option<DMat3> {
        self.base().frame_colour_matrix(camera, sun)
    }

    /// [`TableSet::scattering_with`] this scene's mu_s interpolation.
    fn scattering(&self, r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool) -> (DVec3, DVec3) {
        self.tables
            .scattering_with(r, mu, mu_s, nu, ground, self.mu_s_blend)
    }

    /// The tables in the packet renderer's layout (built once on first use: ~2 MiB at the
    /// default sizes, a few milliseconds).
    pub fn slabs(&self) -> &Slabs {
        let t = self.tables;
        self.slabs.get_or_init(|| {
            let ground = ScatteringSlab::at_radius_texel_with(t, 0, self.mu_s_blend);
            let ground_rays_scatter = ground.ground_half_is_nonzero();
            Slabs {
                ground,
                ground_rays_scatter,
                top: ScatteringSlab::at_radius_texel_with(
                    t,
                    t.sizes.scattering_r - 1,
                    self.mu_s_blend,
                ),
                // The ground is row 0 of both 2D tables (v = 0.5/height).
                transmittance_ground: TransmittanceRow::at(
                    &t.transmittance,
                    0.5 / t.transmittance.height() as f64,
                ),
                irradiance_ground: LaneRow::at(&t.irradiance, 0.5 / t.irradiance.height as f64),
            }
        })
    }

    /// A camera position lifted onto the lowest altitude shading handles, 1 mm (as
    /// [`super::camera::Camera::new`]): `camera / r · max(r, bottom + MIN_CAMERA_ALTITUDE_KM)`. Below or at
    /// the ground the ground hit is at distance ≤ 0 (or ~1e-12 km, where the direction to it
    /// is noise); a camera at the centre (or non-finite) stands on the +z axis.
    pub fn clamp_camera(&self, camera: DVec3) -> DVec3 {
        clamp_camera(&self.tables.shell, camera)
    }

    /// The table radiance at a ray's start, phase functions applied:
    /// `S·P_R(nu) + M·P_M(nu)`.
    fn combined_radiance(&self, start: &RayStart) -> DVec3 {
        let RayStart {
            r, mu, mu_s, nu, ..
        } = *start;
        let (scattering, mie) = self.scattering(r, mu, mu_s, nu, start.ground);
        scattering * rayleigh_phase(nu)
            + mie * cornette_shanks_phase(self.atmosphere.mie_phase_g, nu)
    }

    /// Where the ray from `camera` (km, already lifted by [`Self::clamp_camera`]) along `view`
    /// (unit) starts in the atmosphere, with the sun towards `sun` ([`ray_start`]).
    fn ray_start(&self, camera: DVec3, view: DVec3, sun: DVec3) -> Option<RayStart> {
        ray_start(&self.tables.shell, camera, view, sun)
    }

    /// Which side of the ray from `camera` (km) along `view` (unit) is seen ([`FrameBase::ray_sides`]).
    pub fn ray_sides(&self, camera: DVec3, view: DVec3) -> Option<bool> {
        self.base().ray_sides(camera, view)
    }

    /// The sun disc seen along the ray from `camera` along `view` ([`FrameBase::sun_disc_seen`]).
    pub fn sun_disc_seen(&self, camera: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        self.base().sun_disc_seen(camera, view, sun)
    }

    /// Sky radiance along an infinite ray from `camera` (km) in direction `view` (unit), and
    /// the transmittance to the top boundary (0 if the ray hits the ground). A camera above
    /// the atmosphere is moved to where the ray enters it; a ray that misses it gives 0 and 1.
    pub fn sky_radiance(&self, camera: DVec3, view: DVec3, sun: DVec3) -> (DVec3, DVec3) {
        let camera = self.clamp_camera(camera);
        let Some(start) = self.ray_start(camera, view, sun) else {
            return (DVec3::ZERO, DVec3::ONE);
        };
        let transmittance = if start.ground {
            DVec3::ZERO
        } else {
            self.tables.transmittance_to_top(start.r, start.mu)
        };
        (self.combined_radiance(&start), transmittance)
    }

    /// In-scattered radiance between `camera` and `point` (km) and the transmittance between
    /// them: the difference of two table values, `S(x) − T(x, p)·S(p)`.
    pub fn sky_radiance_to_point(&self, camera: DVec3, point: DVec3, sun: DVec3) -> (DVec3, DVec3) {
        let camera = self.clamp_camera(camera);
        let shell = &self.tables.shell;
        let view = (point - camera).normalize();
        let Some(RayStart {
            r,
            mu,
            mu_s,
            nu,
            entry,
            ground,
        }) = self.ray_start(camera, view, sun)
        else {
            return (DVec3::ZERO, DVec3::ONE);
        };
        let d = ((point - camera).length() - entry).max(0.0);
        let transmittance = transmittance_along_ray(self.tables, shell, r, mu, d, ground);
        let (s0, m0) = self.scattering(r, mu, mu_s, nu, ground);
        let r_p = mapping::clamp_radius(shell, integrate::radius_along_ray(r, mu, d));
        let mu_p = mapping::clamp_cosine((r * mu + d) / r_p);
        let mu_s_p = mapping::clamp_cosine((r * mu_s + d * nu) / r_p);
        let (s1, m1) = self.scattering(r_p, mu_p, mu_s_p, nu, ground);
        let scattering = (s0 - transmittance * s1).max(DVec3::ZERO);
        let mie = (m0 - transmittance * m1).max(DVec3::ZERO) * mie_fade(mu_s);
        (
            scattering * rayleigh_phase(nu)
                + mie * cornette_shanks_phase(self.atmosphere.mie_phase_g, nu),
            transmittance,
        )
    }

    /// Sun and sky irradiance on a surface at `point` with `normal`:
    /// `E_sun = E_0 · T_sun(r, mu_s) · max(n·s, 0)`,
    /// `E_sky = E_indirect(r, mu_s) · (1 + n·z)/2`.
    pub fn sun_and_sky_irradiance(
        &self,
        point: DVec3,
        normal: DVec3,
        sun: DVec3,
    ) -> (DVec3, DVec3) {
        let r = point.length();
        let mu_s = point.dot(sun) / r;
        let sky = self.tables.irradiance(r, mu_s) * (1.0 + normal.dot(point) / r) * 0.5;
        let sun_irradiance = self.atmosphere.solar_irradiance
            * integrate::transmittance_to_sun(self.tables, self.atmosphere, r, mu_s)
            * normal.dot(sun).max(0.0);
        (sun_irradiance, sky)
    }

    /// Radiance reaching `camera` along `view`: sky, or the Lambertian ground seen through the
    /// air, plus the sun disc (with limb darkening) where the ray points at it (twin of the
    /// packet path's `PacketScene::radiance`).
    pub fn radiance(&self, camera: DVec3, view: DVec3, sun: DVec3) -> DVec3 {
        self.radiance_seen(camera, view, sun, true, true)
    }

    /// [`Self::radiance`] of a ray known not to meet the ground unless `may_see_ground` and not
    /// to point at the sun disc unless `may_see_sun` (a tile's classification: when false,
    /// that part is skipped).
    pub fn radiance_seen(
        &self,
        camera: DVec3,
        view: DVec3,
        sun: DVec3,
        may_see_ground: bool,
        may_see_sun: bool,
    ) -> DVec3 {
        // Both parts lift the camera themselves (see `clamp_camera`).
        let ground = may_see_ground
            .then(|| self.ground_radiance(camera, view, sun))
            .flatten();
        ground.unwrap_or_else(|| self.sky_and_sun_radiance(camera, view, sun, may_see_sun))
    }

    /// The ground seen along the ray through the air, or `None` if the ray misses the planet:
    /// `L = T(x, p) · (albedo/π)(E_sun + E_sky)(p) + S(x → p)`.
    pub fn ground_radiance(&self, camera: DVec3, view: DVec3, sun: DVec3) -> Option<DVec3> {
        let camera = self.clamp_camera(camera);
        let bottom = self.tables.shell.bottom_radius_km;
        // The nearest intersection with the planet sphere, t = −b − sqrt(b² − c).
        let b = camera.dot(view);
        let c = camera.length_squared() - bottom * bottom;
        let discriminant = b * b - c;
        if discriminant < 0.0 {
            return None;
        }
        let t = -b - discriminant.sqrt();
        if t <= 0.0 {
            return None;
        }
        let normal = (camera + view * t).normalize();
        let point = normal * bottom;
        let (sun_e, sky_e) = self.sun_and_sky_irradiance(point, normal, sun);
        let ground = self.atmosphere.ground_albedo * (1.0 / PI) * (sun_e + sky_e);
        let (in_scatter, transmittance) = self.sky_radiance_to_point(camera, point, sun);
        Some(ground * transmittance + in_scatter)
    }

    /// Sky radiance along a ray that does not meet the ground, plus the attenuated sun disc if
    /// `may_see_sun`.
    pub fn sky_and_sun_radiance(
        &self,
        camera: DVec3,
        view: DVec3,
        sun: DVec3,
        may_see_sun: bool,
    ) -> DVec3 {
        let (sky, transmittance) = self.sky_radiance(camera, view, sun);
        if may_see_sun {
            sky + transmittance * self.sun_disc_radiance(view.dot(sun))
        } else {
            sky
        }
    }

    /// [`FrameBase::limb_darkening`].
    pub fn limb_darkening(&self, cos_angle: f64) -> f64 {
        self.base().limb_darkening(cos_angle)
    }

    /// [`FrameBase::sun_disc_radiance`].
    pub fn sun_disc_radiance(&self, cos_angle: f64) -> DVec3 {
        self.base().sun_disc_radiance(cos_angle)
    }

    /// What every frame of this scene needs whatever shades its pixels ([`FrameBase`]).
    pub fn base(&self) -> FrameBase<'_> {
        FrameBase {
            shell: self.tables.shell,
            sizes: self.tables.sizes,
            transmittance: &self.tables.transmittance,
            atmosphere: self.atmosphere,
            colour_matrices: self.colour_matrices.as_ref(),
        }
    }
}

//! Shading 8 pixel rays at once in `f32x8` lanes (structure of arrays): the SIMD twin of
//! [`super::shade::Scene::radiance`] — sky, the ground through aerial perspective, the sun
//! disc, and rays from outside the atmosphere. The scalar path stays the oracle
//! (`tests/render_views.rs` compares them per pixel on every named view).
//!
//! Per packet the work follows what its lanes see: a packet none of whose rays meets the
//! ground does one scattering lookup (in the camera's slice, or the top slab from space; none
//! from space if no ray of it meets the atmosphere) and,
//! in tiles that may hold the sun, one transmittance lookup for the disc; a packet with a
//! ground lane adds two transmittance lookups for the aerial perspective, one transmittance and
//! one irradiance lookup for the light on the ground (and the scattering at the ground point
//! only if the tables hold anything there, see [`crate::render::shade::Slabs`]), for all 8
//! lanes (the lanes that see the sky discard them). The tables are read in their lane layout
//! ([`crate::simd::lanes`]) through [`TableReads`], so a frame's reads can be recorded
//! and replayed alone (the `bench` roofline).
//!
//! The stages have the names and the order of the scalar [`Scene`]'s: [`PacketScene::radiance`]
//! is `ray_start`, then `sky_radiance`, then (for packets with ground lanes) `ground_radiance`;
//! the sun disc is `sun_disc_radiance` from `limb_darkening`.
//!
//! A frame shades the packets of a tile row as one batch ([`PacketScene::radiance_packets`])
//! in stages — every packet's ray start (the mappings), then every packet's sky, then every
//! ground packet's lookup coordinates, then their lookups and reflected light — rather than
//! packet after packet: each packet is a long dependency chain (square root, division,
//! gather, blend), and across a stage the chains of different packets are independent and
//! overlap (docs/ARCHITECTURE.md, § Packet stages, has the measurements).

use super::reads::{Cut, Cuts, Row, TableReads};
use super::shade::{FrameBase, Scene, MIE_FADE_MU_S, SUN_LIMB_DARKENING_U};
use crate::mapping;
use crate::simd::blend::smoothstep_x8;
use crate::simd::lanes::{CameraSlice, TransmittanceRow};
use crate::simd::mapping::{
    irradiance_uv_x8, scattering_u_mu_s_x8, scattering_u_mu_x8, scattering_u_nu_x8, AboveCameraX8,
    CameraRowX8, CutCoordX8, TransmittanceURow,
};
use crate::simd::{clamp_cosine, max_zero, safe_sqrt, RadiusX8, ShellX8, Vec3x8};
use glam::{DVec3, Vec3};
use std::f32::consts::PI;
use wide::{f32x8, CmpEq, CmpGt};

/// Per-frame constants of packet shading (atmosphere, sun disc, tables).
pub struct PacketScene<'a> {
    /// The scene of the per-pixel path (`None`: frames from a direction table only).
    pub scene: Option<&'a Scene<'a>>,
    /// What every frame needs ([`FrameBase`]).
    pub base: FrameBase<'a>,
    pub shell: ShellX8,
    /// `3/(16π)`.
    rayleigh_k: f32x8,
    /// `3/(8π)·(1 − g²)/(2 + g²)`, `1 + g²`, `−2g`.
    mie_k: f32x8,
    mie_1g2: f32x8,
    mie_m2g: f32x8,
    /// `cos α` of the sun's angular radius α, `1/α²`, α, and the disc radiance
    /// `E_sun / (π α² (1 − u/3))` per band.
    cos_sun_radius: f32x8,
    inv_alpha_sq: f32x8,
    sun_radius: f32,
    sun_radiance: Vec3x8,
    /// `1/bottom` (km⁻¹).
    inv_bottom: f32x8,
    /// The transmittance table's u mapping at the ground.
    ground_u: TransmittanceURow,
    /// Solar irradiance `E_sun` and the ground's `albedo/π` per band.
    solar_irradiance: Vec3x8,
    albedo_over_pi: Vec3x8,
}

/// Most packets [`PacketScene::radiance_packets`] shades at once (a tile row).
pub const MAX_PACKETS: usize = 8;

/// The sky part of a packet's radiance and what the ground part reuses of it.
#[derive(Clone, Copy, Debug)]
struct Sky {
    /// Sky radiance with the sun disc (the result for lanes that do not hit the ground).
    radiance: Vec3x8,
    /// Combined and single Mie scattering at the start point (phase not applied).
    scattering: Vec3x8,
    mie: Vec3x8,
    /// Rayleigh and Mie phase functions at nu.
    p_r: f32x8,
    p_m: f32x8,
}

/// Working memory of [`PacketScene::radiance_packets`] (reused from batch to batch: it is a few
/// kilobytes, too much to clear per tile row).
#[derive(Clone, Debug)]
pub struct PacketBatch {
    starts: [RayStart; MAX_PACKETS],
    sky: [Sky; MAX_PACKETS],
    ground: [GroundCoords; MAX_PACKETS],
}

/// The coordinates of a ground packet's lookups ([`PacketScene::ground_coords`]).
#[derive(Clone, Copy, Debug)]
struct GroundCoords {
    /// Sun zenith cosine at the ground point.
    mu_s_p: f32x8,
    /// Transmittance u of T(bottom, −mu_p), T(r, −mu), T(bottom, mu_s_p); irradiance u.
    u_num: f32x8,
    u_den: f32x8,
    u_sun: f32x8,
    u_irradiance: f32x8,
}

impl GroundCoords {
    const ZERO: GroundCoords = GroundCoords {
        mu_s_p: f32x8::ZERO,
        u_num: f32x8::ZERO,
        u_den: f32x8::ZERO,
        u_sun: f32x8::ZERO,
        u_irradiance: f32x8::ZERO,
    };
}

impl PacketBatch {
    pub fn new() -> PacketBatch {
        PacketBatch {
            starts: [RayStart::ZERO; MAX_PACKETS],
            sky: [Sky::ZERO; MAX_PACKETS],
            ground: [GroundCoords::ZERO; MAX_PACKETS],
        }
    }
}

impl Default for PacketBatch {
    fn default() -> PacketBatch {
        PacketBatch::new()
    }
}

impl Sky {
    const ZERO: Sky = Sky {
        radiance: Vec3x8::ZERO,
        scattering: Vec3x8::ZERO,
        mie: Vec3x8::ZERO,
        p_r: f32x8::ZERO,
        p_m: f32x8::ZERO,
    };
}

/// Where the 8 rays of a packet start in the atmosphere: the camera, or for a camera above the
/// top the point where each ray enters it (the transmittance u mapping at the start radius is
/// the camera's [`PacketCamera::start_u`]).
#[derive(Clone, Copy, Debug)]
struct RayStart {
    /// Radius (km, double-f32: see [`RadiusX8`]), view zenith cosine, sun zenith cosine at
    /// the start, and nu.
    r: RadiusX8,
    mu: f32x8,
    mu_s: f32x8,
    nu: f32x8,
    /// Lanes whose ray meets the atmosphere.
    inside: f32x8,
    /// Lanes whose ray meets the ground (a subset of `inside`).
    ground: f32x8,
    /// The scattering u_mu coordinate; for ground lanes the distance to the ground (km) and
    /// the view cosine there (computed only if some lane hits the ground).
    u_mu: f32x8,
    d_ground: f32x8,
    mu_ground: f32x8,
}

impl RayStart {
    const ZERO: RayStart = RayStart {
        r: RadiusX8 {
            hi: f32x8::ZERO,
            lo: f32x8::ZERO,
        },
        mu: f32x8::ZERO,
        mu_s: f32x8::ZERO,
        nu: f32x8::ZERO,
        inside: f32x8::ZERO,
        ground: f32x8::ZERO,
        u_mu: f32x8::ZERO,
        d_ground: f32x8::ZERO,
        mu_ground: f32x8::ZERO,
    };
}

/// The camera of a frame as packet shading needs it: its radius and unit zenith (f64 math
/// done once), the sun, and for a camera inside the atmosphere the slice of the scattering
/// tables at its radius and sun angle.
#[derive(Clone, Debug)]
pub struct PacketCamera {
    /// `|position|` (km) and `position/|position|`.
    r: f64,
    zenith: Vec3,
    /// Sun direction and the sun zenith cosine at the camera.
    sun: Vec3,
    mu_s: f32,
    /// The (mu, nu) slice at the camera (`None` above the atmosphere).
    pub slice: Option<CameraSlice>,
    /// The transmittance table's row at the radius where the rays start (the camera's,
    /// clamped to the shell), and its u mapping.
    pub transmittance_row: TransmittanceRow,
    start_u: TransmittanceURow,
    /// Where the rays start and the radial constants of the view mappings there.
    origin: Origin,
}

/// Where the rays of a [`PacketCamera`] start.
// One per frame, read by every packet: kept inline (a box would add a pointer chase per
// packet to save ~500 bytes once).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
enum Origin {
    /// At the camera, inside the atmosphere: the view mappings' constants at its radius.
    Inside(CameraRowX8),
    /// Where each ray enters the atmosphere from the camera above it, at the top: the
    /// entry-point constants and the view mappings' constants at the top.
    Above {
        entry: AboveCameraX8,
        top_row: CameraRowX8,
    },
}

impl PacketCamera {
    /// The camera at `position` (km; lifted as by [`Scene::clamp_camera`]) with the sun along
    /// `sun` (unit) over `scene`'s tables.
    pub fn new(scene: &Scene, position: DVec3, sun: DVec3) -> PacketCamera {
        let mut camera = PacketCamera::for_base(&scene.base(), position, sun);
        if camera.is_inside() {
            let (r, blend) = (camera.r, scene.mu_s_blend);
            let mu_s = scene.clamp_camera(position).dot(sun) / r;
            camera.slice = Some(CameraSlice::new_with(scene.tables, r, mu_s, blend));
        }
        camera
    }

    /// The camera of [`Self::new`] without the slice of the scattering tables: what frames
    /// from a direction table need (the rays' sides, the sun disc's transmittance), over
    /// `base`.
    pub fn for_base(base: &FrameBase, position: DVec3, sun: DVec3) -> PacketCamera {
        let position = base.clamp_camera(position);
        let r = position.length();
        let (shell, sizes) = (&base.shell, &base.sizes);
        let mu_s = position.dot(sun) / r;
        let inside = r <= shell.top_radius_km;
        let r_start = mapping::clamp_radius(shell, r);
        let (_, v) = mapping::transmittance_uv(shell, sizes, r_start, 1.0);
        PacketCamera {
            slice: None,
            transmittance_row: TransmittanceRow::at(base.transmittance, v),
            start_u: TransmittanceURow::new(shell, sizes, r_start),
            origin: if inside {
                Origin::Inside(CameraRowX8::new(shell, sizes, r))
            } else {
                Origin::Above {
                    entry: AboveCameraX8::new(shell, r, position / r, sun),
                    top_row: CameraRowX8::new(shell, sizes, shell.top_radius_km),
                }
            },
            r,
            zenith: (position / r).as_vec3(),
            sun: sun.as_vec3(),
            mu_s: mu_s as f32,
        }
    }
}

impl PacketCamera {
    /// Whether the camera is inside the atmosphere (its rays start at it).
    #[inline(always)]
    fn is_inside(&self) -> bool {
        matches!(self.origin, Origin::Inside(_))
    }
}

/// The fade-out of single Mie scattering to a point with the sun below the horizon
/// (twin of [`super::shade::mie_fade`]): `smoothstep(0, MIE_FADE_MU_S, mu_s)`.
#[inline(always)]
fn mie_fade_x8(mu_s: f32x8) -> f32x8 {
    smoothstep_x8(0.0, MIE_FADE_MU_S as f32, mu_s)
}

/// Transmittance between two points of a ray from their optical depths to the top along it,
/// `exp(−max(τ_near − τ_far, 0))`, NaN → 1 (twin of
/// [`crate::integrate::transmittance_along_ray`]).
#[inline(always)]
fn transmittance_between_x8(near: f32x8, far: f32x8) -> f32x8 {
    crate::simd::exp_nonpositive_x8(-max_zero(near - far))
}

impl<'a> PacketScene<'a> {
    /// The packet scene of the per-pixel path over `scene`.
    pub fn new(scene: &'a Scene<'a>) -> PacketScene<'a> {
        PacketScene {
            scene: Some(scene),
            ..PacketScene::for_base(scene.base())
        }
    }

    /// The packet scene of frames from a direction table over `base` (no per-pixel path).
    pub fn for_base(base: FrameBase<'a>) -> PacketScene<'a> {
        let atm = base.atmosphere;
        let g = atm.mie_phase_g as f32;
        let alpha = atm.sun_angular_radius_rad;
        let disc = atm.solar_irradiance
            / (std::f64::consts::PI * alpha * alpha)
            / (1.0 - SUN_LIMB_DARKENING_U / 3.0);
        let lanes = |v: DVec3| Vec3x8::splat(v.as_vec3());
        PacketScene {
            scene: None,
            base,
            shell: ShellX8::new(&base.shell),
            ground_u: TransmittanceURow::new(&base.shell, &base.sizes, base.shell.bottom_radius_km),
            rayleigh_k: f32x8::splat(3.0 / (16.0 * PI)),
            mie_k: f32x8::splat(3.0 / (8.0 * PI) * (1.0 - g * g) / (2.0 + g * g)),
            mie_1g2: f32x8::splat(1.0 + g * g),
            mie_m2g: f32x8::splat(-2.0 * g),
            cos_sun_radius: f32x8::splat(alpha.cos() as f32),
            inv_alpha_sq: f32x8::splat((1.0 / (alpha * alpha)) as f32),
            sun_radius: alpha as f32,
            inv_bottom: f32x8::splat((1.0 / base.shell.bottom_radius_km) as f32),
            sun_radiance: lanes(disc),
            solar_irradiance: lanes(atm.solar_irradiance),
            albedo_over_pi: lanes(atm.ground_albedo / std::f64::consts::PI),
        }
    }

    /// The scene of the per-pixel path; a packet scene made [`Self::for_base`] shades from a
    /// direction table only, and asking it for per-pixel radiance is a bug.
    #[inline(always)]
    fn per_pixel_scene(&self) -> &'a Scene<'a> {
        self.scene
            .expect("per-pixel shading of a packet scene made for a direction table")
    }

    /// Phase functions at nu: Rayleigh `3/(16π)(1 + nu²)` and Cornette–Shanks
    /// `3/(8π)(1 − g²)/(2 + g²)·(1 + nu²)/(1 + g² − 2g·nu)^{3/2}`.
    #[inline(always)]
    fn phases(&self, nu: f32x8) -> (f32x8, f32x8) {
        let one_plus_nu2 = nu.mul_add(nu, f32x8::ONE);
        let denom = self
            .mie_m2g
            .mul_add(nu, self.mie_1g2)
            .max(f32x8::splat(1e-20));
        (
            self.rayleigh_k * one_plus_nu2,
            self.mie_k * one_plus_nu2 / (denom * denom.sqrt()),
        )
    }

    /// The Cornette–Shanks phase function at nu (the Mie half of [`Self::phases`]).
    #[inline(always)]
    pub fn mie_phase(&self, nu: f32x8) -> f32x8 {
        self.phases(nu).1
    }

    /// Limb darkening of the sun disc for rays at cosine nu from its centre, 0 outside it
    /// (twin of [`Scene::limb_darkening`]): `1 − u(1 − sqrt(1 − θ²/α²))` with
    /// `θ² ≈ 2(1 − nu)` (relative error θ²/12 < 2e-6 inside the disc).
    #[inline(always)]
    fn limb_darkening(&self, nu: f32x8) -> f32x8 {
        let one = f32x8::ONE;
        let x2 = (f32x8::splat(2.0) * (one - nu) * self.inv_alpha_sq).min(one);
        let u = f32x8::splat(SUN_LIMB_DARKENING_U as f32);
        let darkening = one - u * (one - safe_sqrt(one - x2));
        nu.cmp_gt(self.cos_sun_radius).blend(darkening, f32x8::ZERO)
    }

    /// Radiance of the sun disc outside the atmosphere for rays at cosine nu from its centre
    /// (twin of [`Scene::sun_disc_radiance`]).
    #[inline(always)]
    fn sun_disc_radiance(&self, nu: f32x8) -> Vec3x8 {
        self.sun_radiance * self.limb_darkening(nu)
    }

    /// Radiance along 8 rays of a tile that cannot meet the atmosphere: the sun disc,
    /// unattenuated, where a ray points at it.
    #[inline]
    pub fn space_radiance(&self, camera: &PacketCamera, dir: Vec3x8) -> Vec3x8 {
        let nu = clamp_cosine(dir.dot(Vec3x8::splat(camera.sun)));
        self.sun_disc_radiance(nu)
    }

    /// Where the rays `dir` (unit, SoA) from `camera` start in the atmosphere. A camera above
    /// the top is moved per lane to where its ray enters it (`d = −r·mu − sqrt(r²mu² − r² +
    /// top²)`, `mu' = (r·mu + d)/top`, `mu_s' = (r·mu_s + d·nu)/top`); lanes that miss it are
    /// cleared in `inside`.
    #[inline(always)]
    fn ray_start(&self, camera: &PacketCamera, dir: &Vec3x8) -> RayStart {
        let (entry, top_row) = match &camera.origin {
            Origin::Inside(row) => {
                // Inside the atmosphere: one shared discriminant per lane (see `CameraRowX8`).
                let dot = |v: Vec3| dir.dot(Vec3x8::splat(v));
                let mu = clamp_cosine(dot(camera.zenith));
                let view = row.view(mu);
                return RayStart {
                    r: RadiusX8::splat(camera.r),
                    mu,
                    mu_s: clamp_cosine(f32x8::splat(camera.mu_s)),
                    nu: clamp_cosine(dot(camera.sun)),
                    inside: f32x8::ZERO.cmp_eq(f32x8::ZERO),
                    ground: view.ground,
                    u_mu: view.u_mu,
                    d_ground: view.d_ground,
                    mu_ground: view.mu_ground,
                };
            }
            Origin::Above { entry, top_row } => (entry.enter(dir), top_row),
        };
        let (entry, nu) = entry;
        let (mu, inside) = (entry.mu, entry.hit);
        // Every entry point is at the top: the per-frame row mappings at r = top (lanes that
        // miss have mu = 0, which does not hit the ground).
        let view = top_row.view(mu);
        RayStart {
            r: RadiusX8::from(self.shell.top),
            mu,
            mu_s: entry.mu_s,
            nu,
            inside,
            ground: view.ground & inside,
            u_mu: view.u_mu,
            d_ground: view.d_ground,
            mu_ground: view.mu_ground,
        }
    }

    /// Radiance reaching the camera along 8 rays `dir` (unit, SoA): sky, or the Lambertian
    /// ground seen through the air, plus the sun disc where a ray points at it (twin of
    /// [`Scene::radiance`]). `may_see_ground` and `may_see_sun` come from the tile's
    /// classification: when false, no lane may meet the ground / the disc. The table values
    /// come from `reads` ([`super::reads::DirectReads`] in a real frame).
    #[inline]
    pub fn radiance(
        &self,
        camera: &PacketCamera,
        dir: Vec3x8,
        may_see_ground: bool,
        may_see_sun: bool,
        reads: &mut impl TableReads,
    ) -> Vec3x8 {
        let mut out = [Vec3x8::ZERO];
        let mut batch = PacketBatch::new();
        let (ground, sun) = (may_see_ground, may_see_sun);
        self.radiance_packets(&mut batch, camera, &[dir], ground, sun, reads, &mut out);
        out[0]
    }

    /// [`Self::radiance`] of up to [`MAX_PACKETS`] packets (`dirs[i]` → `out[i]`, with `batch`
    /// as working memory), in stages
    /// over all of them (where the rays start, then the sky, then the ground), so that the
    /// packets' dependency chains overlap instead of running one after the other. The reads
    /// are those of the packets one by one, in the order: every packet's sky, then every
    /// packet's ground.
    ///
    /// Panics if `dirs` and `out` differ in length or hold more than [`MAX_PACKETS`].
    #[inline]
    #[allow(clippy::too_many_arguments)] // the packets, what they may see, reads and buffers
    pub fn radiance_packets(
        &self,
        batch: &mut PacketBatch,
        camera: &PacketCamera,
        dirs: &[Vec3x8],
        may_see_ground: bool,
        may_see_sun: bool,
        reads: &mut impl TableReads,
        out: &mut [Vec3x8],
    ) {
        let sees = (may_see_ground, may_see_sun);
        self.shade_packets::<false>(batch, camera, dirs, sees, reads, out, &mut []);
    }

    /// [`Self::radiance_packets`] without the sun disc and with the Mie phase function left
    /// out: `out[i]` gets the radiance with `P_M` taken as 0 and `mie_out[i]` the single Mie
    /// scattering it multiplies (0 in lanes that miss the atmosphere), so that the radiance
    /// is `out + mie_out·P_M(nu)` — the same stages, reads and arithmetic otherwise. The
    /// direction table ([`super::direction_table`]) stores this split and applies the phase
    /// at each pixel's own nu.
    ///
    /// Panics if `dirs`, `out` and `mie_out` differ in length or hold more than
    /// [`MAX_PACKETS`].
    #[allow(clippy::too_many_arguments)] // the packets, what they may see, reads and buffers
    pub fn radiance_packets_without_mie_phase(
        &self,
        batch: &mut PacketBatch,
        camera: &PacketCamera,
        dirs: &[Vec3x8],
        may_see_ground: bool,
        reads: &mut impl TableReads,
        out: &mut [Vec3x8],
        mie_out: &mut [Vec3x8],
    ) {
        assert_eq!(mie_out.len(), dirs.len(), "Mie outputs");
        let sees = (may_see_ground, false);
        self.shade_packets::<true>(batch, camera, dirs, sees, reads, out, mie_out);
    }

    /// The stages of [`Self::radiance_packets`]; with `SPLIT` the Mie phase is taken as 0 and
    /// the Mie scattering it would multiply goes to `mie_out`
    /// ([`Self::radiance_packets_without_mie_phase`]), else `mie_out` is not touched.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the packets, what they may see, reads and buffers
    fn shade_packets<const SPLIT: bool>(
        &self,
        batch: &mut PacketBatch,
        camera: &PacketCamera,
        dirs: &[Vec3x8],
        (may_see_ground, may_see_sun): (bool, bool),
        reads: &mut impl TableReads,
        out: &mut [Vec3x8],
        mie_out: &mut [Vec3x8],
    ) {
        let n = dirs.len();
        assert!(
            n <= MAX_PACKETS && out.len() == n,
            "{n} packets, {} outputs",
            out.len()
        );
        let starts = &mut batch.starts[..n];
        for (start, dir) in starts.iter_mut().zip(dirs) {
            *start = self.ray_start(camera, dir);
        }
        let cuts = Cuts::new(
            self.per_pixel_scene(),
            camera.slice.as_ref(),
            &camera.transmittance_row,
        );
        let sky = &mut batch.sky[..n];
        for ((sky, start), out) in sky.iter_mut().zip(starts.iter()).zip(out.iter_mut()) {
            *sky = self.sky_radiance::<SPLIT>(camera, &cuts, start, may_see_sun, reads);
            *out = sky.radiance;
        }
        if SPLIT {
            for ((mie, sky), start) in mie_out.iter_mut().zip(sky.iter()).zip(starts.iter()) {
                *mie = Vec3x8::select(start.inside, sky.mie, Vec3x8::ZERO);
            }
        }
        if may_see_ground {
            // The Mie fade at the start point's sun angle: one value per frame from inside the
            // atmosphere (the camera's, as `ray_start` sets it).
            let mie_fade = camera
                .is_inside()
                .then(|| mie_fade_x8(clamp_cosine(f32x8::splat(camera.mu_s))));
            let coords = &mut batch.ground[..n];
            for (start, coords) in starts.iter().zip(coords.iter_mut()) {
                if start.ground.any() {
                    *coords = self.ground_coords(camera, start);
                }
            }
            let coords = &batch.ground[..n];
            let packets = starts.iter().zip(sky.iter()).zip(coords);
            for (i, (((start, sky), coords), out)) in packets.zip(out.iter_mut()).enumerate() {
                if start.ground.any() {
                    let ground = (start, sky, coords);
                    let (ground, mie) = self.ground_radiance(reads, &cuts, ground, mie_fade);
                    *out = Vec3x8::select(start.ground, ground, *out);
                    if SPLIT {
                        mie_out[i] = Vec3x8::select(start.ground, mie, mie_out[i]);
                    }
                }
            }
        }
    }

    /// Which of the rays `dir` (unit, SoA) from `camera` meet the atmosphere and which meet the
    /// ground (a subset): the masks `inside` and `ground` of [`Self::radiance`]'s ray start,
    /// by the same tests (the rest of the ray start is not computed).
    #[inline(always)]
    pub fn ray_sides(&self, camera: &PacketCamera, dir: &Vec3x8) -> (f32x8, f32x8) {
        match &camera.origin {
            Origin::Inside(row) => {
                let mu = dir.dot(Vec3x8::splat(camera.zenith));
                let all = f32x8::ZERO.cmp_eq(f32x8::ZERO);
                (all, row.meets_ground(clamp_cosine(mu)))
            }
            Origin::Above { entry, top_row } => {
                let (entry, _) = entry.enter(dir);
                (entry.hit, top_row.meets_ground(entry.mu) & entry.hit)
            }
        }
    }

    /// [`Self::mie_phase`] with `(1 + g² − 2g·nu)^{−3/2}` from [`crate::simd::rsqrt_x8`]
    /// (within ~1e-6 relative; no division or square root).
    #[inline(always)]
    pub fn mie_phase_fast(&self, nu: f32x8) -> f32x8 {
        let one_plus_nu2 = nu.mul_add(nu, f32x8::ONE);
        let denom = self
            .mie_m2g
            .mul_add(nu, self.mie_1g2)
            .max(f32x8::splat(1e-20));
        let r = crate::simd::rsqrt_x8(denom);
        self.mie_k * one_plus_nu2 * (r * r * r)
    }

    /// The sun disc seen along the rays `dir` (unit, SoA) from `camera`: its radiance times
    /// the transmittance to the top of the atmosphere, 0 in lanes that meet the ground,
    /// unattenuated in lanes that miss the atmosphere (the disc term of [`Self::radiance`]).
    #[inline]
    pub fn sun_disc_seen(&self, camera: &PacketCamera, dir: &Vec3x8) -> Vec3x8 {
        let start = self.ray_start(camera, dir);
        let disc = self.limb_darkening(start.nu);
        if !disc.cmp_gt(f32x8::ZERO).any() {
            return Vec3x8::ZERO;
        }
        let unattenuated = self.sun_radiance * disc;
        if !start.inside.any() {
            return unattenuated;
        }
        // The camera's transmittance row (the cuts' `Row::Start`), read directly: a frame from
        // a direction table has no scattering cuts.
        let t_top = camera
            .transmittance_row
            .transmittance_x8(camera.start_u.u(start.mu));
        let seen = Vec3x8::select(start.ground, Vec3x8::ZERO, t_top) * unattenuated;
        if camera.is_inside() {
            seen
        } else {
            Vec3x8::select(start.inside, seen, unattenuated)
        }
    }

    /// The transmittance to the top of the atmosphere along the rays of `start`, 0 in lanes
    /// that meet the ground: what the sun disc is seen through.
    #[inline(always)]
    fn disc_transmittance(
        &self,
        camera: &PacketCamera,
        cuts: &Cuts,
        start: &RayStart,
        reads: &mut impl TableReads,
    ) -> Vec3x8 {
        let t_top = reads.transmittance(cuts, Row::Start, camera.start_u.u(start.mu));
        Vec3x8::select(start.ground, Vec3x8::ZERO, t_top)
    }

    /// The sky part of [`Self::radiance`] for the rays of `start`: the scattering at the start
    /// point with the phase functions applied, plus the sun disc (`may_see_sun`) seen through
    /// the air; lanes that miss the atmosphere see the disc unattenuated.
    #[inline(always)]
    fn sky_radiance<const SPLIT: bool>(
        &self,
        camera: &PacketCamera,
        cuts: &Cuts,
        start: &RayStart,
        may_see_sun: bool,
        reads: &mut impl TableReads,
    ) -> Sky {
        let disc = if may_see_sun {
            self.limb_darkening(start.nu)
        } else {
            f32x8::ZERO
        };
        if !start.inside.any() {
            // From above, a packet none of whose rays meets the atmosphere (beside the limb,
            // in a tile that may meet it): the disc unattenuated, as the blend below gives
            // such lanes, and nothing to read.
            return Sky {
                radiance: self.sun_radiance * disc,
                ..Sky::ZERO
            };
        }
        let sizes = &self.base.sizes;
        // Inside the atmosphere the camera's slice is at its (fixed) mu_s: no u_mu_s per lane.
        let (start_cut, u_mu_s) = if camera.slice.is_some() {
            (Cut::Camera, f32x8::ZERO)
        } else {
            (
                Cut::Top,
                scattering_u_mu_s_x8(&self.shell, sizes, start.mu_s),
            )
        };
        let coord = CutCoordX8 {
            u_mu: start.u_mu,
            u_mu_s,
            u_nu: scattering_u_nu_x8(start.nu),
        };
        let (scattering, mie) = reads.scattering(cuts, start_cut, &coord);
        let (p_r, p_m) = self.phases(start.nu);
        let p_m = if SPLIT { f32x8::ZERO } else { p_m };
        // Sky lanes: S·P_R + M·P_M + T(r, mu)·L_disc.
        let sun_in_packet = may_see_sun && disc.cmp_gt(f32x8::ZERO).any();
        let sky = scattering.mul_add(Vec3x8::splat_lanes(p_r), mie * p_m);
        let with_disc = if sun_in_packet {
            let t = self.disc_transmittance(camera, cuts, start, reads);
            (t * self.sun_radiance).mul_add(Vec3x8::splat_lanes(disc), sky)
        } else {
            sky
        };
        // Lanes that miss the atmosphere see the sun unattenuated (from inside it, every lane
        // meets it).
        let radiance = if camera.is_inside() {
            with_disc
        } else {
            Vec3x8::select(start.inside, with_disc, self.sun_radiance * disc)
        };
        Sky {
            radiance,
            scattering,
            mie,
            p_r,
            p_m,
        }
    }

    /// The sun angle at the ground point of the rays of `start` and the table coordinates of
    /// [`Self::ground_radiance`]'s lookups (computed for a whole batch first, then the lookups).
    #[inline(always)]
    fn ground_coords(&self, camera: &PacketCamera, start: &RayStart) -> GroundCoords {
        let (d, mu_p) = (start.d_ground, start.mu_ground);
        let mu_s_p = clamp_cosine(start.r.hi.mul_add(start.mu_s, d * start.nu) * self.inv_bottom);
        let sizes = &self.base.sizes;
        let (u_irradiance, _) = irradiance_uv_x8(&self.shell, sizes, self.shell.bottom, mu_s_p);
        GroundCoords {
            mu_s_p,
            u_num: self.ground_u.u(-mu_p),
            u_den: camera.start_u.u(-start.mu),
            u_sun: self.ground_u.u(mu_s_p),
            u_irradiance,
        }
    }

    /// The ground seen through the air, for the lanes of `start` that hit it (others get
    /// garbage that the caller discards), given the scattering `s0`, `m0` at the start point
    /// and the phase functions in `sky` (twin of [`Scene::ground_radiance`]):
    /// `L = T(x, p)·(albedo/π)(E_sun + E_sky)(p) + (S(x) − T(x, p)·S(p))·P_R +
    /// (M(x) − T(x, p)·M(p))·P_M·smoothstep(0, 0.01, mu_s)`, with the ground point p at
    /// distance d (radius `bottom`, `mu_p = (r·mu + d)/bottom`, `mu_s_p = (r·mu_s +
    /// d·nu)/bottom`), `T(x, p) = T(bottom, −mu_p)/T(r, −mu)`,
    /// `E_sun = E_0·T(bottom, mu_s_p)·smoothstep(−α, α, mu_s_p)·max(mu_s_p, 0)` and
    /// `E_sky = E_indirect(bottom, mu_s_p)` (a horizontal surface: `(1 + n·z)/2 = 1`). Also
    /// returns the single Mie term that `P_M` multiplies, `(M(x) − T(x, p)·M(p))·fade`.
    #[inline(always)]
    fn ground_radiance(
        &self,
        reads: &mut impl TableReads,
        cuts: &Cuts,
        (start, sky, coords): (&RayStart, &Sky, &GroundCoords),
        mie_fade: Option<f32x8>,
    ) -> (Vec3x8, Vec3x8) {
        let (s0, m0, p_r, p_m) = (&sky.scattering, &sky.mie, sky.p_r, sky.p_m);
        let sizes = &self.base.sizes;
        let shell = &self.shell;
        let bottom = shell.bottom;
        let mu_p = start.mu_ground;
        let mu_s_p = coords.mu_s_p;
        // S(p), M(p) for the ground point p along a ray that hits the ground: the ground half
        // of the ground slab, rays of zero length, which hold 0 (checked when the slab is
        // built); read only if they do not.
        let (s1, m1) = if cuts.ground_rays_scatter {
            let coord_p = CutCoordX8 {
                u_mu: scattering_u_mu_x8(shell, sizes, bottom, mu_p, start.ground),
                u_mu_s: scattering_u_mu_s_x8(shell, sizes, mu_s_p),
                u_nu: scattering_u_nu_x8(start.nu),
            };
            reads.scattering(cuts, Cut::Ground, &coord_p)
        } else {
            (Vec3x8::ZERO, Vec3x8::ZERO)
        };
        let tau_num = reads.optical_depth(cuts, Row::Ground, coords.u_num);
        let tau_den = reads.optical_depth(cuts, Row::Start, coords.u_den);
        let t_sun = reads.transmittance(cuts, Row::Ground, coords.u_sun);
        let e_sky = reads.irradiance(cuts, coords.u_irradiance);
        // The visible fraction of the sun disc above the ground's horizon (cosine 0):
        // smoothstep(−α, α, mu_s_p).
        let sun_factor =
            smoothstep_x8(-self.sun_radius, self.sun_radius, mu_s_p) * max_zero(mu_s_p);
        let mie_fade = mie_fade.unwrap_or_else(|| mie_fade_x8(start.mu_s));
        let t_view = tau_num.zip_map(tau_den, transmittance_between_x8);
        let e_sun = self.solar_irradiance * t_sun * sun_factor;
        let reflected = self.albedo_over_pi * (e_sun + e_sky);
        // With S(p) = M(p) = 0 (and t_view finite) `s0 − t_view·0` is `s0` exactly.
        let (scattering, mie) = if cuts.ground_rays_scatter {
            (*s0 - t_view * s1, *m0 - t_view * m1)
        } else {
            (*s0, *m0)
        };
        let mie = mie.map(max_zero) * mie_fade;
        let in_scatter = scattering
            .map(max_zero)
            .mul_add(Vec3x8::splat_lanes(p_r), mie * p_m);
        (reflected.mul_add(t_view, in_scatter), mie)
    }
}

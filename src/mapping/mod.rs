//! Mappings between the physical parameters of a ray — `r` (km from the planet centre),
//! `mu` (cosine of the view zenith angle), `mu_s` (cosine of the sun zenith angle), `nu`
//! (cosine of the view–sun angle) — and texture coordinates in [0, 1] (after Bruneton 2017;
//! docs/ARCHITECTURE.md, § Mappings). Texel centres sit at
//! `texcoord(x, n) = 0.5/n + x·(1 − 1/n)`.
//!
//! Every function here is total: NaN or out-of-domain inputs are clamped into the domain, so
//! outputs are always finite and coordinates always lie in [0, 1].

use crate::atmosphere::BandAtmosphere;

/// The spherical shell of an atmosphere, with the constants every mapping needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shell {
    pub bottom_radius_km: f64,
    pub top_radius_km: f64,
    /// `H = sqrt(top² − bottom²)`, km.
    pub horizon_distance_km: f64,
    pub mu_s_min: f64,
    /// `A = (D − d_min)/(d_max − d_min)` for `D` the distance to the top from the ground along
    /// `mu_s_min`: the constant of the mu_s mapping (derived from the other fields).
    pub mu_s_min_unit_distance: f64,
}

impl Shell {
    pub fn new(bottom_radius_km: f64, top_radius_km: f64, mu_s_min: f64) -> Shell {
        let mut shell = Shell {
            bottom_radius_km,
            top_radius_km,
            horizon_distance_km: safe_sqrt(
                top_radius_km * top_radius_km - bottom_radius_km * bottom_radius_km,
            ),
            mu_s_min,
            mu_s_min_unit_distance: 0.0,
        };
        let d_min = top_radius_km - bottom_radius_km;
        let d_max = shell.horizon_distance_km;
        let big_d = distance_to_top_atmosphere_boundary(&shell, bottom_radius_km, mu_s_min);
        shell.mu_s_min_unit_distance = (big_d - d_min) / (d_max - d_min);
        shell
    }

    pub fn of(atmosphere: &BandAtmosphere) -> Shell {
        Shell::new(
            atmosphere.bottom_radius_km,
            atmosphere.top_radius_km,
            atmosphere.mu_s_min,
        )
    }
}

/// Sizes of the three tables, in texels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TableSizes {
    /// Transmittance: `transmittance_mu` texels along u (mu), `transmittance_r` along v (r).
    pub transmittance_mu: usize,
    pub transmittance_r: usize,
    pub scattering_r: usize,
    /// Must be even: the lower half of the mu axis is for rays that hit the ground.
    pub scattering_mu: usize,
    pub scattering_mu_s: usize,
    /// At least 2: nu texels sit exactly at nu = −1 + 2j/(n − 1).
    pub scattering_nu: usize,
    pub irradiance_mu_s: usize,
    pub irradiance_r: usize,
}

impl Default for TableSizes {
    /// Bruneton 2017's sizes (transmittance 256×64, scattering 32×128×32×8, irradiance 64×16)
    /// except 64 mu, 64 mu_s and 12 nu texels instead of 128, 32 and 8 (1.5× the texels),
    /// because at twilight the sky changes steeply along mu_s and along nu (with the sun's
    /// azimuth), and 256 instead of 64 on the irradiance mu_s axis, for the same reason
    /// (docs/ARCHITECTURE.md, § Mappings).
    fn default() -> Self {
        TableSizes {
            transmittance_mu: 256,
            transmittance_r: 64,
            scattering_r: 32,
            scattering_mu: 64,
            scattering_mu_s: 64,
            scattering_nu: 12,
            irradiance_mu_s: 256,
            irradiance_r: 16,
        }
    }
}

impl TableSizes {
    /// Every size multiplied by `scale` (rounded, at least the minimum each axis needs).
    pub fn scaled(&self, scale: f64) -> TableSizes {
        let s = |n: usize, min: usize| ((n as f64 * scale).round() as usize).max(min);
        TableSizes {
            transmittance_mu: s(self.transmittance_mu, 2),
            transmittance_r: s(self.transmittance_r, 2),
            scattering_r: s(self.scattering_r, 2),
            // Each half of the mu axis (ground, sky) needs 2 texels: `validate` asks for 4.
            scattering_mu: s(self.scattering_mu / 2, 2) * 2,
            scattering_mu_s: s(self.scattering_mu_s, 2),
            scattering_nu: s(self.scattering_nu, 2),
            irradiance_mu_s: s(self.irradiance_mu_s, 2),
            irradiance_r: s(self.irradiance_r, 2),
        }
    }

    /// Largest size accepted on any axis (bounds memory for sizes read from files).
    pub const MAX_AXIS: usize = 4096;
    /// Largest texel count of the 4D table (1 GiB of f32 RGB).
    pub const MAX_SCATTERING_TEXELS: usize = 1 << 26;

    /// Checks the constraints the mappings rely on.
    pub fn validate(&self) -> Result<(), String> {
        let axes = [
            ("transmittance_mu", self.transmittance_mu, 2),
            ("transmittance_r", self.transmittance_r, 2),
            ("scattering_r", self.scattering_r, 2),
            ("scattering_mu", self.scattering_mu, 4),
            ("scattering_mu_s", self.scattering_mu_s, 2),
            ("scattering_nu", self.scattering_nu, 2),
            ("irradiance_mu_s", self.irradiance_mu_s, 2),
            ("irradiance_r", self.irradiance_r, 2),
        ];
        for (name, n, min) in axes {
            if n < min || n > Self::MAX_AXIS {
                return Err(format!(
                    "{name} = {n} must lie in [{min}, {}]",
                    Self::MAX_AXIS
                ));
            }
        }
        if self.scattering_mu % 2 != 0 {
            return Err(format!(
                "scattering_mu = {} must be even",
                self.scattering_mu
            ));
        }
        if self.scattering_texels() > Self::MAX_SCATTERING_TEXELS {
            return Err(format!(
                "the scattering table would have {} texels, more than {}",
                self.scattering_texels(),
                Self::MAX_SCATTERING_TEXELS
            ));
        }
        Ok(())
    }

    pub fn scattering_texels(&self) -> usize {
        self.scattering_r * self.scattering_mu * self.scattering_mu_s * self.scattering_nu
    }
}

/// `sqrt(max(x, 0))`; NaN gives 0.
#[inline]
pub fn safe_sqrt(x: f64) -> f64 {
    x.max(0.0).sqrt()
}

/// Clamps into [lo, hi]; NaN gives `lo`.
#[inline]
pub fn clamp_nan_low(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

/// Clamps a cosine into [−1, 1] (NaN → −1).
#[inline]
pub fn clamp_cosine(mu: f64) -> f64 {
    clamp_nan_low(mu, -1.0, 1.0)
}

/// Clamps a radius into [bottom, top] (NaN → bottom).
#[inline]
pub fn clamp_radius(shell: &Shell, r: f64) -> f64 {
    clamp_nan_low(r, shell.bottom_radius_km, shell.top_radius_km)
}

/// Distance (km) from radius `r` along direction `mu` to the top boundary:
/// `d = −r·mu + sqrt(r²(mu² − 1) + top²)`, clamped at 0. The discriminant is evaluated as
/// `(r·mu)² + (top − r)(top + r)`: the same value, without the cancellation of `r²` against
/// `top²` that costs all its bits near the top of a thin shell (1 m of air at 6360 km).
#[inline]
pub fn distance_to_top_atmosphere_boundary(shell: &Shell, r: f64, mu: f64) -> f64 {
    let top = shell.top_radius_km;
    let r_mu = r * mu;
    let discriminant = r_mu * r_mu + (top - r) * (top + r);
    (-r_mu + safe_sqrt(discriminant)).max(0.0)
}

/// Distance (km) from radius `r` along direction `mu` to the ground:
/// `d = −r·mu − sqrt(r²(mu² − 1) + bottom²)`, clamped at 0; the discriminant evaluated as
/// `(r·mu)² − (r − bottom)(r + bottom)` (see [`distance_to_top_atmosphere_boundary`]).
#[inline]
pub fn distance_to_bottom_atmosphere_boundary(shell: &Shell, r: f64, mu: f64) -> f64 {
    let bottom = shell.bottom_radius_km;
    let r_mu = r * mu;
    let discriminant = r_mu * r_mu - (r - bottom) * (r + bottom);
    (-r_mu - safe_sqrt(discriminant)).max(0.0)
}

/// Does the ray from radius `r` with view zenith cosine `mu` hit the ground?
/// `mu < 0 and r²(mu² − 1) + bottom² ≥ 0`.
#[inline]
pub fn ray_intersects_ground(shell: &Shell, r: f64, mu: f64) -> bool {
    mu < 0.0 && r * r * (mu * mu - 1.0) + shell.bottom_radius_km * shell.bottom_radius_km >= 0.0
}

/// Distance to the nearest boundary along the ray: the ground if the ray hits it, else the top.
#[inline]
pub fn distance_to_nearest_atmosphere_boundary(
    shell: &Shell,
    r: f64,
    mu: f64,
    ray_r_mu_intersects_ground: bool,
) -> f64 {
    if ray_r_mu_intersects_ground {
        distance_to_bottom_atmosphere_boundary(shell, r, mu)
    } else {
        distance_to_top_atmosphere_boundary(shell, r, mu)
    }
}

/// Texel-centre coordinate of a unit-range value: `0.5/n + x·(1 − 1/n)`.
#[inline]
pub fn texcoord_from_unit_range(x: f64, n: usize) -> f64 {
    let n = n as f64;
    0.5 / n + clamp_nan_low(x, 0.0, 1.0) * (1.0 - 1.0 / n)
}

/// Inverse of [`texcoord_from_unit_range`]: `(u − 0.5/n) / (1 − 1/n)`, clamped to [0, 1].
#[inline]
pub fn unit_range_from_texcoord(u: f64, n: usize) -> f64 {
    let n = n as f64;
    clamp_nan_low((u - 0.5 / n) / (1.0 - 1.0 / n), 0.0, 1.0)
}

/// `(d − d_min)/(d_max − d_min)` with a degenerate range mapped to 0, clamped to [0, 1].
#[inline]
fn normalise(d: f64, d_min: f64, d_max: f64) -> f64 {
    let range = d_max - d_min;
    if range > 0.0 {
        clamp_nan_low((d - d_min) / range, 0.0, 1.0)
    } else {
        0.0
    }
}

/// Transmittance table coordinates of (r, mu): `u` from the distance `d` to the top boundary
/// normalised into `[top − r, rho + H]`, `v = rho / H` with `rho = sqrt(r² − bottom²)`.
pub fn transmittance_uv(shell: &Shell, sizes: &TableSizes, r: f64, mu: f64) -> (f64, f64) {
    let r = clamp_radius(shell, r);
    let mu = clamp_cosine(mu);
    let h = shell.horizon_distance_km;
    let rho = safe_sqrt(r * r - shell.bottom_radius_km * shell.bottom_radius_km);
    let d = distance_to_top_atmosphere_boundary(shell, r, mu);
    let d_min = shell.top_radius_km - r;
    let d_max = rho + h;
    let x_mu = normalise(d, d_min, d_max);
    let x_r = if h > 0.0 { rho / h } else { 0.0 };
    (
        texcoord_from_unit_range(x_mu, sizes.transmittance_mu),
        texcoord_from_unit_range(x_r, sizes.transmittance_r),
    )
}

/// Inverse of [`transmittance_uv`]: `r = sqrt((H x_r)² + bottom²)`,
/// `mu = (H² − rho² − d²) / (2 r d)` (1 when d = 0).
pub fn transmittance_r_mu(shell: &Shell, sizes: &TableSizes, u: f64, v: f64) -> (f64, f64) {
    let x_mu = unit_range_from_texcoord(u, sizes.transmittance_mu);
    let x_r = unit_range_from_texcoord(v, sizes.transmittance_r);
    let h = shell.horizon_distance_km;
    let rho = h * x_r;
    let r = clamp_radius(
        shell,
        (rho * rho + shell.bottom_radius_km * shell.bottom_radius_km).sqrt(),
    );
    let d_min = shell.top_radius_km - r;
    let d_max = rho + h;
    let d = d_min + x_mu * (d_max - d_min);
    let mu = if d <= 0.0 {
        1.0
    } else {
        // H² − rho² = top² − r², evaluated without cancellation near the top.
        let top = shell.top_radius_km;
        clamp_cosine(((top - r) * (top + r) - d * d) / (2.0 * r * d))
    };
    (r, mu)
}

/// Coordinates of a 4D scattering sample, each in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScatteringCoord {
    pub u_r: f64,
    pub u_mu: f64,
    pub u_mu_s: f64,
    pub u_nu: f64,
}

/// The physical parameters of a scattering sample: radius (km), the view, sun and view–sun
/// cosines, and whether the view ray (r, mu) hits the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScatteringParams {
    pub r: f64,
    pub mu: f64,
    pub mu_s: f64,
    pub nu: f64,
    pub ray_r_mu_intersects_ground: bool,
}

impl ScatteringParams {
    pub const fn new(r: f64, mu: f64, mu_s: f64, nu: f64, ground: bool) -> ScatteringParams {
        ScatteringParams {
            r,
            mu,
            mu_s,
            nu,
            ray_r_mu_intersects_ground: ground,
        }
    }
}

/// The `u_mu_s` coordinate of the scattering table alone (see [`scattering_coord`]).
#[inline]
pub fn scattering_u_mu_s(shell: &Shell, sizes: &TableSizes, mu_s: f64) -> f64 {
    texcoord_from_unit_range(unit_mu_s(shell, clamp_cosine(mu_s)), sizes.scattering_mu_s)
}

/// `u_mu_s` from the distance to the top at the ground along mu_s, compressed so that
/// `mu_s_min` maps to 0: `a = (d − d_min)/(d_max − d_min)`, `A` the same for `mu_s_min`,
/// `x = max(1 − a/A, 0) / (1 + a)`.
#[inline]
fn unit_mu_s(shell: &Shell, mu_s: f64) -> f64 {
    let d_min = shell.top_radius_km - shell.bottom_radius_km;
    let d_max = shell.horizon_distance_km;
    let d = distance_to_top_atmosphere_boundary(shell, shell.bottom_radius_km, mu_s);
    let a = (d - d_min) / (d_max - d_min);
    let big_a = shell.mu_s_min_unit_distance;
    clamp_nan_low((1.0 - a / big_a).max(0.0) / (1.0 + a), 0.0, 1.0)
}

/// The unit-range r coordinate of the scattering tables from `rho = sqrt(r² − bottom²)` and
/// `H`: `x_r = sqrt(rho/H)` (0 for a degenerate shell, H = 0); the inverse is
/// `rho = H·x_r²`.
///
/// Bruneton 2017's `x_r = rho/H` puts the texels at the altitudes `h_i ≈ (H²/2R)·(i/(n − 1))²`,
/// too far apart near the ground for the ground-side rays of a camera there; the square root
/// puts them at `h_i ≈ (H²/2R)·(i/(n − 1))⁴` (docs/ARCHITECTURE.md, § Mappings).
#[inline]
pub fn scattering_unit_r(rho: f64, horizon_distance_km: f64) -> f64 {
    if horizon_distance_km > 0.0 {
        (rho / horizon_distance_km).sqrt()
    } else {
        0.0
    }
}

/// Scattering table coordinates (after Bruneton 2017 `GetScatteringTextureUvwzFromRMuMuSNu`):
/// `u_r = texcoord(sqrt(rho/H))` (see [`scattering_unit_r`]); `u_mu` from the distance to
/// the nearest boundary, lower half of the axis for rays hitting the ground, upper half
/// otherwise; `u_mu_s` see [`unit_mu_s`]; `u_nu = (nu + 1)/2`.
pub fn scattering_coord(
    shell: &Shell,
    sizes: &TableSizes,
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
    ray_r_mu_intersects_ground: bool,
) -> ScatteringCoord {
    let r = clamp_radius(shell, r);
    let mu = clamp_cosine(mu);
    let mu_s = clamp_cosine(mu_s);
    let nu = clamp_cosine(nu);
    let bottom = shell.bottom_radius_km;
    let h = shell.horizon_distance_km;
    let rho = safe_sqrt(r * r - bottom * bottom);
    let u_r = texcoord_from_unit_range(scattering_unit_r(rho, h), sizes.scattering_r);
    let r_mu = r * mu;
    // r_mu² − r² + bottom² = r_mu² − rho², factored to avoid cancellation at the horizon.
    let discriminant = (r_mu - rho) * (r_mu + rho);
    let half_mu = sizes.scattering_mu / 2;
    let u_mu = if ray_r_mu_intersects_ground {
        let d = -r_mu - safe_sqrt(discriminant);
        let d_min = r - bottom;
        let d_max = rho;
        0.5 - 0.5 * texcoord_from_unit_range(normalise(d, d_min, d_max), half_mu)
    } else {
        let d = -r_mu + safe_sqrt(discriminant + h * h);
        let d_min = shell.top_radius_km - r;
        let d_max = rho + h;
        0.5 + 0.5 * texcoord_from_unit_range(normalise(d, d_min, d_max), half_mu)
    };
    ScatteringCoord {
        u_r,
        u_mu,
        u_mu_s: texcoord_from_unit_range(unit_mu_s(shell, mu_s), sizes.scattering_mu_s),
        u_nu: (nu + 1.0) * 0.5,
    }
}

/// Inverse of [`scattering_coord`] (`GetRMuMuSNuFromScatteringTextureUvwz`, with
/// `rho = H·x_r²` for the r axis of [`scattering_unit_r`]). The ground bit is
/// `u_mu < 0.5`. `nu` is returned as stored; see [`scattering_texel_params`] for the clamp to
/// the range that (mu, mu_s) allow.
pub fn scattering_params(
    shell: &Shell,
    sizes: &TableSizes,
    coord: ScatteringCoord,
) -> ScatteringParams {
    let bottom = shell.bottom_radius_km;
    let top = shell.top_radius_km;
    let h = shell.horizon_distance_km;
    let x_r = unit_range_from_texcoord(coord.u_r, sizes.scattering_r);
    let rho = h * (x_r * x_r);
    let r = clamp_radius(shell, (rho * rho + bottom * bottom).sqrt());
    let half_mu = sizes.scattering_mu / 2;
    let u_mu = clamp_nan_low(coord.u_mu, 0.0, 1.0);
    let (mu, ground) = if u_mu < 0.5 {
        let d_min = r - bottom;
        let d_max = rho;
        let d = d_min + (d_max - d_min) * unit_range_from_texcoord(1.0 - 2.0 * u_mu, half_mu);
        let mu = if d <= 0.0 {
            -1.0
        } else {
            clamp_cosine(-(rho * rho + d * d) / (2.0 * r * d))
        };
        (mu, true)
    } else {
        let d_min = top - r;
        let d_max = rho + h;
        let d = d_min + (d_max - d_min) * unit_range_from_texcoord(2.0 * u_mu - 1.0, half_mu);
        let mu = if d <= 0.0 {
            1.0
        } else {
            // H² − rho² = top² − r², evaluated without cancellation near the top.
            clamp_cosine(((top - r) * (top + r) - d * d) / (2.0 * r * d))
        };
        (mu, false)
    };
    let x_mu_s = unit_range_from_texcoord(coord.u_mu_s, sizes.scattering_mu_s);
    let d_min = top - bottom;
    let d_max = h;
    let big_a = shell.mu_s_min_unit_distance;
    let a = (big_a - x_mu_s * big_a) / (1.0 + x_mu_s * big_a);
    let d = d_min + a.min(big_a) * (d_max - d_min);
    let mu_s = if d <= 0.0 {
        1.0
    } else {
        clamp_cosine((h * h - d * d) / (2.0 * bottom * d))
    };
    ScatteringParams {
        r,
        mu,
        mu_s,
        nu: clamp_cosine(coord.u_nu * 2.0 - 1.0),
        ray_r_mu_intersects_ground: ground,
    }
}

/// `[mu·mu_s − s, mu·mu_s + s]` with `s = sqrt((1 − mu²)(1 − mu_s²))`: the values nu can take
/// for a view zenith cosine mu and a sun zenith cosine mu_s.
#[inline]
pub fn nu_range(mu: f64, mu_s: f64) -> (f64, f64) {
    let s = safe_sqrt((1.0 - mu * mu) * (1.0 - mu_s * mu_s));
    (mu * mu_s - s, mu * mu_s + s)
}

/// Physical parameters at the centre of scattering texel (i_r, i_mu, i_mu_s, i_nu), with nu
/// clamped into [`nu_range`]. The nu texels sit exactly at `nu = −1 + 2 i_nu/(n_nu − 1)`.
pub fn scattering_texel_params(
    shell: &Shell,
    sizes: &TableSizes,
    i_r: usize,
    i_mu: usize,
    i_mu_s: usize,
    i_nu: usize,
) -> ScatteringParams {
    let coord = ScatteringCoord {
        u_r: (i_r as f64 + 0.5) / sizes.scattering_r as f64,
        u_mu: (i_mu as f64 + 0.5) / sizes.scattering_mu as f64,
        u_mu_s: (i_mu_s as f64 + 0.5) / sizes.scattering_mu_s as f64,
        u_nu: i_nu as f64 / (sizes.scattering_nu - 1) as f64,
    };
    let mut p = scattering_params(shell, sizes, coord);
    let (lo, hi) = nu_range(p.mu, p.mu_s);
    p.nu = p.nu.clamp(lo, hi);
    p
}

/// A view ray from a camera at radius `r` above the top boundary, moved to where it enters the
/// atmosphere: camera at `(0, 0, r)`, the ray enters at distance
/// `d = −r·mu − sqrt(r²mu² − r² + top²)`, where `r' = top`, `mu' = (r·mu + d)/top` and
/// `mu_s' = (r·mu_s + d·nu)/top` (nu is unchanged). Returns `(r', mu', mu_s', d)`, `None` if
/// the ray misses the atmosphere, and the parameters unchanged (radius clamped to the ground,
/// d = 0) for a camera inside it.
pub fn enter_atmosphere(
    shell: &Shell,
    r: f64,
    mu: f64,
    mu_s: f64,
    nu: f64,
) -> Option<(f64, f64, f64, f64)> {
    let top = shell.top_radius_km;
    if r.is_nan() || r <= top {
        return Some((
            clamp_radius(shell, r),
            clamp_cosine(mu),
            clamp_cosine(mu_s),
            0.0,
        ));
    }
    let r_mu = r * mu;
    let discriminant = r_mu * r_mu - r * r + top * top;
    if discriminant.is_nan() || discriminant < 0.0 {
        return None;
    }
    let d = -r_mu - discriminant.sqrt();
    if d.is_nan() || d <= 0.0 {
        return None;
    }
    Some((
        top,
        clamp_cosine((r_mu + d) / top),
        clamp_cosine((r * mu_s + d * nu) / top),
        d,
    ))
}

/// Irradiance table coordinates: affine, `u = texcoord((mu_s + 1)/2)`,
/// `v = texcoord((r − bottom)/(top − bottom))`.
pub fn irradiance_uv(shell: &Shell, sizes: &TableSizes, r: f64, mu_s: f64) -> (f64, f64) {
    let r = clamp_radius(shell, r);
    let x_r = (r - shell.bottom_radius_km) / (shell.top_radius_km - shell.bottom_radius_km);
    let x_mu_s = clamp_cosine(mu_s) * 0.5 + 0.5;
    (
        texcoord_from_unit_range(x_mu_s, sizes.irradiance_mu_s),
        texcoord_from_unit_range(x_r, sizes.irradiance_r),
    )
}

/// Inverse of [`irradiance_uv`].
pub fn irradiance_r_mu_s(shell: &Shell, sizes: &TableSizes, u: f64, v: f64) -> (f64, f64) {
    let x_mu_s = unit_range_from_texcoord(u, sizes.irradiance_mu_s);
    let x_r = unit_range_from_texcoord(v, sizes.irradiance_r);
    (
        shell.bottom_radius_km + x_r * (shell.top_radius_km - shell.bottom_radius_km),
        clamp_cosine(2.0 * x_mu_s - 1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn earth() -> (Shell, TableSizes) {
        (
            Shell::new(6360.0, 6420.0, 102f64.to_radians().cos()),
            TableSizes::default(),
        )
    }

    #[test]
    fn edges_map_to_texel_centres() {
        let (s, z) = earth();
        let (u, v) = transmittance_uv(&s, &z, s.bottom_radius_km, 1.0);
        assert!((u - 0.5 / 256.0).abs() < 1e-12 && (v - 0.5 / 64.0).abs() < 1e-12);
        // At the top, the horizon ray has the longest distance to the top: u = 1.
        let mu_horizon = -(1.0 - (s.bottom_radius_km / s.top_radius_km).powi(2)).sqrt();
        let (u, v) = transmittance_uv(&s, &z, s.top_radius_km, mu_horizon);
        assert!((u - (1.0 - 0.5 / 256.0)).abs() < 1e-9 && (v - (1.0 - 0.5 / 64.0)).abs() < 1e-12);
        let c = scattering_coord(&s, &z, s.bottom_radius_km, 1.0, s.mu_s_min, -1.0, false);
        // mu_s_min maps to the first texel centre of the mu_s axis.
        let (n_mu, n_mu_s) = (z.scattering_mu as f64, z.scattering_mu_s as f64);
        assert!((c.u_mu_s - 0.5 / n_mu_s).abs() < 1e-9, "{c:?}");
        assert!((c.u_mu - (0.5 + 0.5 / n_mu)).abs() < 1e-12, "{c:?}");
        assert_eq!(c.u_nu, 0.0);
    }

    #[test]
    fn scaled_sizes_are_valid_at_any_scale() {
        // Bug found by issue 5: `scaled(0.01)` gave scattering_mu = 2, which `validate`
        // rejects (each half of the axis needs 2 texels), so tiny tables could not be built.
        // (Above 2 the 4D table outgrows MAX_SCATTERING_TEXELS, which `validate` reports.)
        for scale in [1e-9, 0.01, 0.02, 0.0625, 0.125, 0.25, 0.5, 1.0, 2.0] {
            let z = TableSizes::default().scaled(scale);
            assert!(
                z.validate().is_ok(),
                "scale {scale}: {z:?} {:?}",
                z.validate()
            );
        }
        assert_eq!(TableSizes::default().scaled(0.01).scattering_mu, 4);
        assert_eq!(TableSizes::default().scaled(1.0), TableSizes::default());
    }

    #[test]
    fn texel_centres_round_trip() {
        let (s, z) = earth();
        // At i_r = 0 (r = bottom) the ground half of the mu axis is degenerate (every
        // downward ray hits the ground at distance 0), so it is left out there.
        let (n_mu, n_mu_s) = (z.scattering_mu, z.scattering_mu_s);
        for i_r in [0, 5, z.scattering_r / 2, z.scattering_r - 1] {
            for i_mu in [0, 1, n_mu / 2 - 1, n_mu / 2, n_mu * 3 / 4, n_mu - 1] {
                if i_r == 0 && i_mu < n_mu / 2 {
                    continue;
                }
                for i_mu_s in [0, 7, n_mu_s - 1] {
                    let p = scattering_texel_params(&s, &z, i_r, i_mu, i_mu_s, 3);
                    let c = scattering_coord(
                        &s,
                        &z,
                        p.r,
                        p.mu,
                        p.mu_s,
                        p.nu,
                        p.ray_r_mu_intersects_ground,
                    );
                    let n_r = z.scattering_r as f64;
                    assert!((c.u_r * n_r - (i_r as f64 + 0.5)).abs() < 1e-6);
                    assert!(
                        (c.u_mu * n_mu as f64 - (i_mu as f64 + 0.5)).abs() < 1e-6,
                        "{i_mu} {c:?}"
                    );
                    assert!((c.u_mu_s * n_mu_s as f64 - (i_mu_s as f64 + 0.5)).abs() < 1e-6);
                }
            }
        }
    }
}

//! The geometry shared by the integrators: points along a view ray, the directions of the
//! parameters (mu, mu_s, nu), and the midpoint grid of directions over the sphere.

use crate::mapping::{clamp_cosine, safe_sqrt};
use glam::DVec3;
use std::f64::consts::PI;

/// Radius at distance `d` along the ray (r, mu): `r_d = sqrt(d² + 2 r mu d + r²)`.
#[inline]
pub fn radius_along_ray(r: f64, mu: f64, d: f64) -> f64 {
    safe_sqrt(d * d + 2.0 * r * mu * d + r * r)
}

/// The sun zenith cosine at distance `d` along a view ray, where the radius is `r_d`:
/// `mu_s_d = clamp((r mu_s + d nu)/r_d, −1, 1)`.
#[inline]
pub fn sun_cosine_along_ray(r: f64, mu_s: f64, nu: f64, d: f64, r_d: f64) -> f64 {
    clamp_cosine((r * mu_s + d * nu) / r_d)
}

/// The view and sun directions of the parameters (mu, mu_s, nu) in the frame whose z axis is
/// the zenith and whose x axis is the view's azimuth: `ω = (sqrt(1 − mu²), 0, mu)`,
/// `ω_s = ((nu − mu mu_s)/ω_x, sqrt(1 − ω_s,x² − mu_s²), mu_s)`.
pub fn view_and_sun_directions(mu: f64, mu_s: f64, nu: f64) -> (DVec3, DVec3) {
    let omega = DVec3::new(safe_sqrt(1.0 - mu * mu), 0.0, mu);
    let sun_x = if omega.x == 0.0 {
        0.0
    } else {
        (nu - mu * mu_s) / omega.x
    };
    let sun_y = safe_sqrt(1.0 - sun_x * sun_x - mu_s * mu_s);
    (omega, DVec3::new(sun_x, sun_y, mu_s))
}

/// The midpoint rule over the sphere of directions: polar rows `θ_l = (l + ½)Δ` and azimuths
/// `φ_m = (m + ½)Δ` with `Δ = π/n` for `n` polar samples (2n azimuths cover the circle), each
/// direction `ω = (cos φ sin θ, sin φ sin θ, cos θ)` weighted by its solid angle
/// `dω = Δ² sin θ` (sr).
#[derive(Clone, Copy, Debug)]
pub struct SphereGrid {
    /// `Δ = π/n`, rad.
    step: f64,
}

impl SphereGrid {
    /// The grid of `polar_samples` rows over [0, π].
    pub fn new(polar_samples: usize) -> SphereGrid {
        SphereGrid {
            step: PI / polar_samples as f64,
        }
    }

    /// `(sin θ_l, cos θ_l)` of polar row `l`.
    #[inline]
    pub fn row(&self, l: usize) -> (f64, f64) {
        ((l as f64 + 0.5) * self.step).sin_cos()
    }

    /// The direction of azimuth `m` in the row `(sin θ, cos θ)`, and its solid angle (sr).
    #[inline]
    pub fn direction(&self, (sin_theta, cos_theta): (f64, f64), m: usize) -> (DVec3, f64) {
        let phi = (m as f64 + 0.5) * self.step;
        let omega = DVec3::new(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta);
        (omega, self.step * self.step * sin_theta)
    }
}

/// One polar row of a [`SphereDirections`]: `(sin θ, cos θ)` and its weight in `cos θ`
/// (the row's share of `∫ d(cos θ)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolarRow {
    pub sin_theta: f64,
    pub cos_theta: f64,
    pub weight: f64,
}

/// The rule of the scattering-density sphere integral
/// `∫_{4π} f dω = ∫_{−1}^{1} ∫_0^{2π} f dφ d(cos θ)`. Written `midpoint-N` or
/// `split-GROUND-SKY-AZIMUTHS` ([`std::str::FromStr`], [`std::fmt::Display`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DensityQuadrature {
    /// [`SphereGrid`]: midpoint rows in θ, `2n` midpoint azimuths (Bruneton's 16 × 32).
    Midpoint { polar: usize },
    /// Gauss–Legendre in `cos θ` on each side of the local horizon `mu_h = −sqrt(1 − (R/r)²)`
    /// (`ground` rows on `[−1, mu_h]`, `sky` rows on `[mu_h, 1]`), so that the rows crowd
    /// towards the horizon from both sides, and `azimuths` midpoint azimuths.
    HorizonSplit {
        ground: usize,
        sky: usize,
        azimuths: usize,
    },
}

impl DensityQuadrature {
    /// The directions of the rule at radius `r` (km) above the ground of radius
    /// `bottom_radius_km`.
    pub fn directions(&self, bottom_radius_km: f64, r: f64) -> SphereDirections {
        match *self {
            DensityQuadrature::Midpoint { polar } => {
                let grid = SphereGrid::new(polar);
                let rows = (0..polar)
                    .map(|l| {
                        let (sin_theta, cos_theta) = grid.row(l);
                        PolarRow {
                            sin_theta,
                            cos_theta,
                            weight: grid.step * sin_theta,
                        }
                    })
                    .collect();
                SphereDirections::new(rows, 2 * polar)
            }
            DensityQuadrature::HorizonSplit {
                ground,
                sky,
                azimuths,
            } => {
                let ratio = (bottom_radius_km / r.max(bottom_radius_km)).min(1.0);
                let mu_h = -safe_sqrt(1.0 - ratio * ratio);
                let mut rows = Vec::with_capacity(ground + sky);
                for (n, lo, hi) in [(ground, -1.0, mu_h), (sky, mu_h, 1.0)] {
                    let (x, w) = super::quadrature::gauss_legendre(n);
                    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                    for (x, w) in x.iter().zip(&w) {
                        let cos_theta = clamp_cosine(mid + half * x);
                        rows.push(PolarRow {
                            sin_theta: safe_sqrt(1.0 - cos_theta * cos_theta),
                            cos_theta,
                            weight: half * w,
                        });
                    }
                }
                rows.sort_by(|a, b| b.cos_theta.total_cmp(&a.cos_theta));
                SphereDirections::new(rows, azimuths)
            }
        }
    }

    /// Directions per sphere.
    pub fn len(&self) -> usize {
        match *self {
            DensityQuadrature::Midpoint { polar } => 2 * polar * polar,
            DensityQuadrature::HorizonSplit {
                ground,
                sky,
                azimuths,
            } => (ground + sky) * azimuths,
        }
    }

    /// Whether the rule has no direction.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Most rows on either side of a split, or polar rows of a midpoint grid.
    pub const MAX_ROWS: usize = 128;
    /// Most azimuths of a split.
    pub const MAX_AZIMUTHS: usize = 256;

    /// An error unless every count is at least 1 (a midpoint grid at least 2 rows) and within
    /// [`Self::MAX_ROWS`] and [`Self::MAX_AZIMUTHS`].
    pub fn validate(&self) -> Result<(), String> {
        let ok = match *self {
            DensityQuadrature::Midpoint { polar } => (2..=Self::MAX_ROWS).contains(&polar),
            DensityQuadrature::HorizonSplit {
                ground,
                sky,
                azimuths,
            } => {
                (1..=Self::MAX_ROWS).contains(&ground)
                    && (1..=Self::MAX_ROWS).contains(&sky)
                    && (1..=Self::MAX_AZIMUTHS).contains(&azimuths)
            }
        };
        if ok {
            Ok(())
        } else {
            Err(format!(
                "density rule {self} is out of range (midpoint-N: 2 to {} rows; \
                 split-G-S-A: 1 to {} rows a side, 1 to {} azimuths)",
                Self::MAX_ROWS,
                Self::MAX_ROWS,
                Self::MAX_AZIMUTHS
            ))
        }
    }
}

impl std::fmt::Display for DensityQuadrature {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            DensityQuadrature::Midpoint { polar } => write!(f, "midpoint-{polar}"),
            DensityQuadrature::HorizonSplit {
                ground,
                sky,
                azimuths,
            } => write!(f, "split-{ground}-{sky}-{azimuths}"),
        }
    }
}

impl std::str::FromStr for DensityQuadrature {
    type Err = String;
    /// `midpoint-N` or `split-G-S-A`, each count validated ([`DensityQuadrature::validate`]).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || {
            format!(
                "unknown density rule '{s}' (expected midpoint-N, e.g. midpoint-16, or \
                 split-GROUND-SKY-AZIMUTHS, e.g. split-4-12-32)"
            )
        };
        let mut parts = s.split('-');
        let kind = parts.next().ok_or_else(bad)?;
        let counts: Vec<usize> = parts
            .map(|p| p.parse::<usize>().map_err(|_| bad()))
            .collect::<Result<_, _>>()?;
        let rule = match (kind, counts.as_slice()) {
            ("midpoint", &[polar]) => DensityQuadrature::Midpoint { polar },
            ("split", &[ground, sky, azimuths]) => DensityQuadrature::HorizonSplit {
                ground,
                sky,
                azimuths,
            },
            _ => return Err(bad()),
        };
        rule.validate()?;
        Ok(rule)
    }
}

/// A product rule over the sphere: polar rows times midpoint azimuths `φ_m = (m + ½)·2π/M`,
/// direction `ω = (cos φ sin θ, sin φ sin θ, cos θ)` of solid angle `w_row · 2π/M` (sr).
#[derive(Clone, Debug, PartialEq)]
pub struct SphereDirections {
    pub rows: Vec<PolarRow>,
    /// `(cos φ_m, sin φ_m)`.
    pub azimuths: Vec<(f64, f64)>,
    /// `2π/M`, rad.
    pub azimuth_step: f64,
}

impl SphereDirections {
    fn new(rows: Vec<PolarRow>, azimuths: usize) -> SphereDirections {
        let azimuth_step = 2.0 * PI / azimuths as f64;
        let azimuths = (0..azimuths)
            .map(|m| {
                let (s, c) = ((m as f64 + 0.5) * azimuth_step).sin_cos();
                (c, s)
            })
            .collect();
        SphereDirections {
            rows,
            azimuths,
            azimuth_step,
        }
    }

    /// The direction of azimuth `m` in `row`, and its solid angle (sr).
    #[inline]
    pub fn direction(&self, row: &PolarRow, m: usize) -> (DVec3, f64) {
        let (cos_phi, sin_phi) = self.azimuths[m];
        let omega = DVec3::new(
            cos_phi * row.sin_theta,
            sin_phi * row.sin_theta,
            row.cos_theta,
        );
        (omega, row.weight * self.azimuth_step)
    }
}

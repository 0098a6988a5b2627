//! Approximate sunlight for the path tracer's proposals: the density integrals from any point
//! of the atmosphere towards the sun, out of the top, read from a small table.
//!
//! The estimator's weights always use exact transmittances (adaptive quadrature); this table
//! only shapes where distances are proposed ([`super::proposals`]: the camera segment's
//! proposal and the sunlit distance proposal), so its interpolation error changes the noise,
//! never the mean.
//! The density integrals `(∫ρ_R, ∫ρ_M, ∫ρ_O)` (km) do not depend on the wavelength: one table
//! serves every wavelength through [`super::Monochromatic::optical_depth`].

use super::medium::Profiles;
use crate::mapping::{self, Shell, TableSizes};
use crate::tables;
use glam::DVec3;
use rayon::prelude::*;

/// Texels of the table along the direction (the transmittance table's `x_mu` axis, which
/// crowds texels towards the horizon) and along the radius: 64 radii keep the test below
/// within its 8 % of optical depth with a margin (docs/ARCHITECTURE.md, § Reference path
/// tracer).
const MU_TEXELS: usize = 128;
const R_TEXELS: usize = 64;

/// Density integrals towards the top of the atmosphere as a function of `(r, μ)`, on the
/// transmittance table's mapping ([`mapping::transmittance_uv`]), bilinear.
pub struct SunDepths {
    shell: Shell,
    sizes: TableSizes,
    /// Row-major, `R_TEXELS` rows of `MU_TEXELS`.
    integrals: Vec<DVec3>,
}

impl SunDepths {
    /// The table of `profiles`, each texel by [`Profiles::density_integrals`] along its ray
    /// to the top (in parallel; ~8 000 quadratures).
    pub fn new(profiles: &Profiles) -> SunDepths {
        let shell = Shell::new(profiles.bottom_radius_km(), profiles.top_radius_km(), -1.0);
        let sizes = TableSizes {
            transmittance_mu: MU_TEXELS,
            transmittance_r: R_TEXELS,
            ..TableSizes::default()
        };
        let integrals = (0..MU_TEXELS * R_TEXELS)
            .into_par_iter()
            .map(|index| {
                let (i, j) = (index % MU_TEXELS, index / MU_TEXELS);
                let u = (i as f64 + 0.5) / MU_TEXELS as f64;
                let v = (j as f64 + 0.5) / R_TEXELS as f64;
                let (r, mu) = mapping::transmittance_r_mu(&shell, &sizes, u, v);
                let x = DVec3::new(0.0, 0.0, r);
                let w = DVec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
                profiles.density_integrals(x, w, profiles.distance_to_top(x, w))
            })
            .collect();
        SunDepths {
            shell,
            sizes,
            integrals,
        }
    }

    /// Approximate density integrals (km) from the point `y` (km, planet centre at the
    /// origin) along the unit direction `sun` out of the atmosphere; `None` if that ray meets
    /// the ground (the point is in the planet's shadow for the sun's centre).
    pub fn at(&self, y: DVec3, sun: DVec3) -> Option<DVec3> {
        let r = y.length();
        if r <= 0.0 {
            return None;
        }
        let mu = y.dot(sun) / r;
        if mapping::ray_intersects_ground(&self.shell, r.max(self.shell.bottom_radius_km), mu) {
            return None;
        }
        let (u, v) = mapping::transmittance_uv(&self.shell, &self.sizes, r, mu);
        Some(self.bilinear(u, v))
    }

    /// Bilinear interpolation between texel centres, clamped at the edges (the taps of
    /// [`tables::axis`], as the renderer's tables).
    fn bilinear(&self, u: f64, v: f64) -> DVec3 {
        let x = tables::axis(u, MU_TEXELS);
        let y = tables::axis(v, R_TEXELS);
        let at = |i: usize, j: usize| self.integrals[j * MU_TEXELS + i];
        let low = at(x.i0, y.i0).lerp(at(x.i1, y.i0), x.f);
        let high = at(x.i0, y.i1).lerp(at(x.i1, y.i1), x.f);
        low.lerp(high, y.f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::Atmosphere;
    use crate::reference::rng::Rng;
    use crate::reference::sampling;
    use std::f64::consts::PI;

    /// The table's sun transmittance at 550 nm agrees with the exact one within 8 % of
    /// optical depth at random sunlit points with τ < 20 (what a proposal needs), and reports
    /// the planet's shadow exactly.
    #[test]
    fn sun_depths_follow_the_exact_optical_depth() {
        let atmosphere = Atmosphere::preset("earth").unwrap();
        let profiles = Profiles::of(&atmosphere);
        let mono = super::super::Monochromatic::at(&atmosphere, &profiles, 550.0);
        let table = SunDepths::new(&profiles);
        let bottom = profiles.bottom_radius_km();
        let thickness = profiles.top_radius_km() - bottom;
        let mut rng = Rng::new(11);
        let (mut lit, mut worst) = (0, 0.0f64);
        for _ in 0..2000 {
            let altitude = thickness * rng.uniform().powi(3);
            let y = DVec3::Z * (bottom + altitude);
            let sun = sampling::direction_about(
                DVec3::Z,
                2.0 * rng.uniform() - 1.0,
                2.0 * PI * rng.uniform(),
            );
            let exact = profiles
                .distance_to_ground(y, sun)
                .is_none()
                .then(|| profiles.density_integrals(y, sun, profiles.distance_to_top(y, sun)));
            let read = table.at(y, sun);
            assert_eq!(exact.is_some(), read.is_some(), "y {y} sun {sun}");
            if let (Some(exact), Some(read)) = (exact, read) {
                lit += 1;
                let (tau, tau_read) = (mono.optical_depth(exact), mono.optical_depth(read));
                assert!(tau_read.is_finite() && tau_read >= 0.0);
                if tau < 20.0 {
                    worst = worst.max((tau_read - tau).abs() / tau.max(0.05));
                }
            }
        }
        assert!(lit > 800, "{lit} sunlit points");
        assert!(worst < 0.08, "worst relative optical-depth error {worst}");
    }
}

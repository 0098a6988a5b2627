//! Hillaire 2020 ("A Scalable and Production Ready Sky and Atmosphere Rendering Technique"),
//! the fast second method: two small tables built in milliseconds, then the direction table
//! of a frame ([`crate::render::direction_table`]) filled by ray marching through them.
//!
//! * [`luts`]: the **transmittance** table `T(r, mu)` to the top, by a midpoint march of the
//!   extinction (same mapping and layout as the Bruneton transmittance table, so every
//!   transmittance reader takes it), and the **multiple-scattering** table
//!   `Ψ_ms(mu_s, altitude)` of the paper's § 5.5: at each texel the second-order light
//!   `L₂ = (1/4π) ∫ L'(ω) dω` (single scattering of unit sunlight with the isotropic phase, plus
//!   the sunlit ground seen through the air, over 64 uniformly spread directions) and the
//!   transfer `f_ms = (1/4π) ∫ ∫ T σ_s dt dω` give `Ψ_ms = L₂/(1 − f_ms)` (the geometric series
//!   of all higher orders, `f_ms` held below [`MAX_TRANSFER`] for air that scatters almost
//!   everything). The same directions also give the sky irradiance on a horizontal surface,
//!   `E_sky = F_ms ∫_{ω_z > 0} L'(ω) ω_z dω`, which lights the ground.
//! * [`march`]: radiance along a view ray, `L = E_sun ∫ T(t) [σ_R P_R(ν) + σ_M P_M(ν)]
//!   T_sun(t) dt + E_sun ∫ T(t) σ_s Ψ_ms dt` (+ the Lambertian ground where the ray ends on
//!   it), each step integrated exactly for a source constant over the step,
//!   `∫ T = T_i (1 − e^{−σ_t Δ})/σ_t`; a scalar f64 oracle per ray and an 8-lane twin that
//!   shades a whole row of the direction table (one zenith angle, so one radial profile, eight
//!   azimuths per lane vector).
//!
//! Written from the paper's equations. The isotropic phase of the multiple-scattering
//! approximation is its known weakness: air whose light is scattered many times by strongly
//! forward-peaked aerosols (`dense-haze`, `mars`) comes out under-coloured, which the report
//! measures against the path tracer.

pub mod luts;
pub mod march;
pub mod ray;

#[cfg(test)]
mod tests;

pub use luts::{HillaireLuts, MAX_TRANSFER};
pub use march::{DirectionMarch, Marcher};

use std::fmt;

/// The sizes and sample counts of the method (the paper's, except the transmittance table,
/// which has the Bruneton table's 256 × 64 texels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct HillaireOptions {
    /// Transmittance table: texels along mu and along r (Bruneton's mapping).
    pub transmittance_mu: usize,
    pub transmittance_r: usize,
    /// Midpoint steps of each transmittance texel's march.
    pub transmittance_steps: usize,
    /// Multiple-scattering table: texels along mu_s and along the altitude.
    pub multiple_scattering_mu_s: usize,
    pub multiple_scattering_altitude: usize,
    /// Steps of each of the 64 directions' march of a multiple-scattering texel.
    pub multiple_scattering_steps: usize,
    /// Steps of each view ray's march (the direction table's texels).
    pub view_steps: usize,
}

impl Default for HillaireOptions {
    /// Transmittance 256 × 64 texels, 40 steps; multiple scattering 32 × 32 texels, 20 steps
    /// per direction; 32 steps per view ray.
    fn default() -> Self {
        HillaireOptions {
            transmittance_mu: 256,
            transmittance_r: 64,
            transmittance_steps: 40,
            multiple_scattering_mu_s: 32,
            multiple_scattering_altitude: 32,
            multiple_scattering_steps: 20,
            view_steps: 32,
        }
    }
}

impl HillaireOptions {
    /// Most steps of any march, and most texels on a table axis.
    pub const MAX_STEPS: usize = 4096;
    pub const MAX_SIDE: usize = 4096;

    /// An error unless every table axis has 2 to [`Self::MAX_SIDE`] texels and every march 1
    /// to [`Self::MAX_STEPS`] steps.
    pub fn validate(&self) -> Result<(), String> {
        for (what, n) in [
            ("transmittance mu texels", self.transmittance_mu),
            ("transmittance r texels", self.transmittance_r),
            (
                "multiple-scattering mu_s texels",
                self.multiple_scattering_mu_s,
            ),
            (
                "multiple-scattering altitude texels",
                self.multiple_scattering_altitude,
            ),
        ] {
            if !(2..=Self::MAX_SIDE).contains(&n) {
                return Err(format!("{what}: {n} (must be 2 to {})", Self::MAX_SIDE));
            }
        }
        for (what, n) in [
            ("transmittance steps", self.transmittance_steps),
            ("multiple-scattering steps", self.multiple_scattering_steps),
            ("view steps", self.view_steps),
        ] {
            if !(1..=Self::MAX_STEPS).contains(&n) {
                return Err(format!("{what}: {n} (must be 1 to {})", Self::MAX_STEPS));
            }
        }
        Ok(())
    }
}

impl HillaireOptions {
    /// These options with every texel count clamped into 2 to [`Self::MAX_SIDE`] and every
    /// step count into 1 to [`Self::MAX_STEPS`].
    pub fn clamped(&self) -> HillaireOptions {
        let side = |n: usize| n.clamp(2, Self::MAX_SIDE);
        let steps = |n: usize| n.clamp(1, Self::MAX_STEPS);
        HillaireOptions {
            transmittance_mu: side(self.transmittance_mu),
            transmittance_r: side(self.transmittance_r),
            transmittance_steps: steps(self.transmittance_steps),
            multiple_scattering_mu_s: side(self.multiple_scattering_mu_s),
            multiple_scattering_altitude: side(self.multiple_scattering_altitude),
            multiple_scattering_steps: steps(self.multiple_scattering_steps),
            view_steps: steps(self.view_steps),
        }
    }
}

impl fmt::Display for HillaireOptions {
    /// `Hillaire 2020, 32 steps, MS 32×32`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Hillaire 2020, {} steps, MS {}×{}",
            self.view_steps, self.multiple_scattering_mu_s, self.multiple_scattering_altitude
        )
    }
}

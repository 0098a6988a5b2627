//! [`TransmittanceTable`]: the optical depth to the top of the atmosphere τ(r, mu) as stored,
//! and the transmittance `exp(−τ)` derived from it texel by texel.

use super::Table2;
use glam::DVec3;

/// The transmittance table of a [`super::TableSet`]. It stores the optical depth τ because f32
/// holds τ for any atmosphere while it does not hold `exp(−τ)`: a grazing ray through dense
/// haze has τ ≈ 140, and `e^−140` is far below f32's smallest value.
///
/// Two kinds of lookup, both bilinear:
/// - a single transmittance (to the top, to the sun) interpolates the texels' `exp(−τ)`
///   ([`Self::transmittance`]), as a texture of T would;
/// - the transmittance between two points of a ray interpolates τ at both ends
///   ([`Self::optical_depth`]) and takes `exp(τ_b − τ_a)`, never a ratio of two values that
///   may have underflowed.
#[derive(Clone, Debug, PartialEq)]
pub struct TransmittanceTable {
    optical_depth: Table2,
    transmittance: Table2,
}

impl TransmittanceTable {
    /// The table of optical depths `optical_depth` (per band, dimensionless) and their
    /// transmittances `exp(−τ)` (computed in f64, then rounded).
    pub fn from_optical_depth(optical_depth: Table2) -> TransmittanceTable {
        let transmittance = Table2 {
            width: optical_depth.width,
            height: optical_depth.height,
            data: optical_depth
                .data
                .iter()
                .map(|&tau| (-f64::from(tau)).exp() as f32)
                .collect(),
        };
        TransmittanceTable {
            optical_depth,
            transmittance,
        }
    }

    /// The stored optical depths τ.
    pub fn optical_depth(&self) -> &Table2 {
        &self.optical_depth
    }

    /// Changes the optical depths by `edit`, then derives the transmittances afresh.
    pub fn edit_optical_depth(&mut self, edit: impl FnOnce(&mut Table2)) {
        edit(&mut self.optical_depth);
        *self = Self::from_optical_depth(std::mem::replace(
            &mut self.optical_depth,
            Table2::zeros(0, 0),
        ));
    }

    /// The texels' transmittances `exp(−τ)`.
    pub fn transmittance(&self) -> &Table2 {
        &self.transmittance
    }

    /// Texels along u (mu).
    pub fn width(&self) -> usize {
        self.optical_depth.width
    }

    /// Texels along v (r).
    pub fn height(&self) -> usize {
        self.optical_depth.height
    }

    /// The transmittance at texture coordinates (u, v): bilinear in `exp(−τ)`.
    #[inline]
    pub fn transmittance_at(&self, u: f64, v: f64) -> DVec3 {
        self.transmittance.bilinear(u, v)
    }

    /// The optical depth at texture coordinates (u, v): bilinear in τ.
    #[inline]
    pub fn optical_depth_at(&self, u: f64, v: f64) -> DVec3 {
        self.optical_depth.bilinear(u, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transmittance_is_exp_of_minus_the_optical_depth_and_never_nan_from_a_finite_depth() {
        let depths = Table2 {
            width: 2,
            height: 1,
            data: vec![0.0, 1.0, 140.0, 1e-3, 700.0, f32::MAX],
        };
        let t = TransmittanceTable::from_optical_depth(depths.clone());
        assert_eq!(t.optical_depth(), &depths);
        let want = [1.0, (-1.0f64).exp(), 0.0, (-1e-3f64).exp(), 0.0, 0.0];
        for (got, want) in t.transmittance().data.iter().zip(want) {
            assert_eq!(*got, want as f32);
        }
        // Underflowed as a transmittance, the grazing depth is still there to subtract.
        assert_eq!(t.optical_depth_at(0.75, 0.5).y, 700.0);
        assert_eq!(t.transmittance_at(0.75, 0.5).y, 0.0);
    }
}

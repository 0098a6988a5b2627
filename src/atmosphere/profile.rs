//! Density profiles of the atmosphere's constituents (Bruneton 2017, `DensityProfile`).

use serde::{Deserialize, Serialize};

/// One layer of a density profile:
/// `density(h) = exp_term·exp(exp_scale_per_km·h) + linear_term_per_km·h + constant_term`,
/// with `h` the altitude above the ground in km. The profile clamps the result to [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct DensityProfileLayer {
    /// Thickness of the layer in km (only meaningful for the lower of two layers).
    #[serde(default)]
    pub width_km: f64,
    #[serde(default)]
    pub exp_term: f64,
    #[serde(default)]
    pub exp_scale_per_km: f64,
    #[serde(default)]
    pub linear_term_per_km: f64,
    #[serde(default)]
    pub constant_term: f64,
}

impl DensityProfileLayer {
    /// Unclamped layer density at altitude `altitude_km`.
    #[inline]
    pub fn raw_density(&self, altitude_km: f64) -> f64 {
        self.exp_term * (self.exp_scale_per_km * altitude_km).exp()
            + self.linear_term_per_km * altitude_km
            + self.constant_term
    }

    fn all_finite(&self) -> bool {
        [
            self.width_km,
            self.exp_term,
            self.exp_scale_per_km,
            self.linear_term_per_km,
            self.constant_term,
        ]
        .iter()
        .all(|x| x.is_finite())
    }
}

/// A density profile made of one or two layers: below `layers[0].width_km` the first layer
/// applies, above it the second (with a single layer, that layer applies everywhere).
/// The density is dimensionless, in [0, 1]; it scales the constituent's coefficients.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityProfile {
    pub layers: Vec<DensityProfileLayer>,
}

impl DensityProfile {
    /// `exp(-h / scale_height_km)`: the usual exponential profile.
    pub fn exponential(scale_height_km: f64) -> Self {
        DensityProfile {
            layers: vec![DensityProfileLayer {
                exp_term: 1.0,
                exp_scale_per_km: -1.0 / scale_height_km,
                ..Default::default()
            }],
        }
    }

    /// A tent: 0 at `bottom_km`, 1 at `peak_km`, 0 at `top_km` (linear in between).
    pub fn tent(bottom_km: f64, peak_km: f64, top_km: f64) -> Self {
        let rise = peak_km - bottom_km;
        let fall = top_km - peak_km;
        DensityProfile {
            layers: vec![
                DensityProfileLayer {
                    width_km: peak_km,
                    linear_term_per_km: 1.0 / rise,
                    constant_term: -bottom_km / rise,
                    ..Default::default()
                },
                DensityProfileLayer {
                    linear_term_per_km: -1.0 / fall,
                    constant_term: top_km / fall,
                    ..Default::default()
                },
            ],
        }
    }

    /// A profile that is zero everywhere (the constituent is absent).
    pub fn zero() -> Self {
        DensityProfile {
            layers: vec![DensityProfileLayer::default()],
        }
    }

    /// Clamped density in [0, 1] at altitude `altitude_km` above the ground.
    #[inline]
    pub fn density(&self, altitude_km: f64) -> f64 {
        let layer = match self.layers.as_slice() {
            [only] => only,
            [lower, upper, ..] => {
                if altitude_km < lower.width_km {
                    lower
                } else {
                    upper
                }
            }
            [] => return 0.0,
        };
        let d = layer.raw_density(altitude_km);
        // `max`/`min` also turn a NaN from an overflowing exp term into a clamp bound.
        d.clamp(0.0, 1.0).max(0.0)
    }

    /// True if the profile has no density anywhere in [0, thickness_km]
    /// (checked on a fine grid; used to skip absent constituents).
    pub fn is_zero_below(&self, thickness_km: f64) -> bool {
        (0..=1024).all(|i| self.density(thickness_km * i as f64 / 1024.0) == 0.0)
    }

    /// True if the density never grows with altitude on `[0, thickness_km]` (exactly, not on
    /// a grid): in each layer the raw density's slope `a·b·exp(b·h) + c` is monotone in `h`
    /// (its own derivative `a·b²·exp(b·h)` keeps one sign), so it is ≤ 0 over the layer iff
    /// it is ≤ 0 at the layer's two ends; and at the boundary of two layers the density must
    /// not step up. Clamping to [0, 1] keeps a non-increasing function non-increasing.
    /// Conservative: a raw density that rises only where it is clamped counts as rising.
    pub fn is_non_increasing(&self, thickness_km: f64) -> bool {
        let slope = |layer: &DensityProfileLayer, h: f64| {
            layer.exp_term * layer.exp_scale_per_km * (layer.exp_scale_per_km * h).exp()
                + layer.linear_term_per_km
        };
        let falls = |layer: &DensityProfileLayer, low: f64, high: f64| {
            low >= high || (slope(layer, low) <= 0.0 && slope(layer, high) <= 0.0)
        };
        match self.layers.as_slice() {
            [only] => falls(only, 0.0, thickness_km),
            [lower, upper, ..] => {
                let boundary = lower.width_km.clamp(0.0, thickness_km);
                falls(lower, 0.0, boundary)
                    && falls(upper, boundary, thickness_km)
                    && (boundary >= thickness_km
                        || upper.raw_density(boundary).clamp(0.0, 1.0)
                            <= lower.raw_density(boundary).clamp(0.0, 1.0))
            }
            [] => true,
        }
    }

    /// Altitudes (km) where the profile may have a kink: the layer boundary, and the
    /// points where a linear layer crosses 0 or 1. Quadrature splits its intervals there.
    pub fn kink_altitudes_km(&self) -> Vec<f64> {
        let mut kinks = Vec::new();
        if self.layers.len() >= 2 {
            kinks.push(self.layers[0].width_km);
        }
        for layer in &self.layers {
            if layer.exp_term == 0.0 && layer.linear_term_per_km != 0.0 {
                for level in [0.0, 1.0] {
                    kinks.push((level - layer.constant_term) / layer.linear_term_per_km);
                }
            }
        }
        kinks.retain(|h| h.is_finite() && *h > 0.0);
        kinks
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        if self.layers.is_empty() || self.layers.len() > 2 {
            return Err(format!(
                "a density profile has 1 or 2 layers, this one has {}",
                self.layers.len()
            ));
        }
        if let Some(bad) = self.layers.iter().position(|l| !l.all_finite()) {
            return Err(format!("layer {bad} has a non-finite term"));
        }
        if self.layers.len() == 2 && self.layers[0].width_km < 0.0 {
            return Err("the lower layer's width_km is negative".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_increasing_profiles_are_told_from_the_others() {
        assert!(DensityProfile::exponential(8.0).is_non_increasing(60.0));
        assert!(DensityProfile::zero().is_non_increasing(60.0));
        assert!(!DensityProfile::tent(10.0, 25.0, 40.0).is_non_increasing(60.0));
        assert!(!DensityProfile::exponential(-8.0).is_non_increasing(60.0));
        // A constant lower layer under an exponential that starts above it: a step up at 5 km.
        let step_up = DensityProfile {
            layers: vec![
                DensityProfileLayer {
                    width_km: 5.0,
                    constant_term: 0.2,
                    ..Default::default()
                },
                DensityProfileLayer {
                    exp_term: 1.0,
                    exp_scale_per_km: -0.01,
                    ..Default::default()
                },
            ],
        };
        assert!(!step_up.is_non_increasing(60.0));
        // The same layers above the top of a 4 km atmosphere: only the constant one counts.
        assert!(step_up.is_non_increasing(4.0));
        // A slope that turns from falling to rising within a layer: e^{-h/8} + h/40 has its
        // minimum at h = 8 ln 5 ≈ 12.9 km.
        let turning = DensityProfile {
            layers: vec![DensityProfileLayer {
                exp_term: 1.0,
                exp_scale_per_km: -1.0 / 8.0,
                linear_term_per_km: 1.0 / 40.0,
                ..Default::default()
            }],
        };
        assert!(turning.is_non_increasing(12.0));
        assert!(!turning.is_non_increasing(14.0));
    }

    #[test]
    fn tent_peaks_at_one_and_vanishes_outside() {
        let tent = DensityProfile::tent(10.0, 25.0, 40.0);
        assert_eq!(tent.density(0.0), 0.0);
        assert_eq!(tent.density(10.0), 0.0);
        assert!((tent.density(25.0) - 1.0).abs() < 1e-12);
        assert!((tent.density(17.5) - 0.5).abs() < 1e-12);
        assert!((tent.density(32.5) - 0.5).abs() < 1e-12);
        assert_eq!(tent.density(40.0), 0.0);
        assert_eq!(tent.density(60.0), 0.0);
        let mut kinks = tent.kink_altitudes_km();
        kinks.sort_by(f64::total_cmp);
        kinks.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        assert_eq!(kinks.len(), 3, "{kinks:?}");
    }

    #[test]
    fn exponential_is_clamped_and_finite() {
        let p = DensityProfile::exponential(8.0);
        assert_eq!(p.density(0.0), 1.0);
        assert!((p.density(8.0) - (-1.0f64).exp()).abs() < 1e-15);
        assert_eq!(p.density(-100.0), 1.0);
        assert!(p.density(1e9) >= 0.0);
        assert_eq!(p.density(f64::NAN), 0.0);
    }
}

//! Wavelength sampling for XYZ estimates: a pdf proportional to `x̄ + ȳ + z̄` (CIE 1931,
//! linearly interpolated, [`crate::atmosphere::spectra::cie_1931`]) over 360–830 nm, held
//! constant on 1 nm bins so that its inverse CDF is exact and cheap. Every bin gets at least
//! 1e-6 of the mean mass, so `p > 0` wherever a colour matching function is.
//!
//! An estimate `L(λ) c̄(λ) / p(λ)` then has bounded weights `c̄/p` (c̄ ≤ x̄ + ȳ + z̄), unlike
//! uniform sampling, whose weight `470 nm · c̄(λ)` spends most paths where ȳ is small.

use super::XYZ_WAVELENGTH_RANGE_NM;
use crate::atmosphere::spectra;
use std::sync::OnceLock;

/// Width of the pdf's bins, nm.
const BIN_NM: f64 = 1.0;

/// A piecewise-constant wavelength pdf and its cumulative distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct WavelengthSampler {
    /// `cumulative[i]`: probability of the first i bins (0 … 1).
    cumulative: Vec<f64>,
    lo_nm: f64,
}

impl WavelengthSampler {
    /// The sampler of `x̄ + ȳ + z̄` over [`XYZ_WAVELENGTH_RANGE_NM`] (built once).
    pub fn cie() -> &'static WavelengthSampler {
        static SAMPLER: OnceLock<WavelengthSampler> = OnceLock::new();
        SAMPLER.get_or_init(|| {
            let cmf = spectra::cie_1931();
            let (lo, hi) = XYZ_WAVELENGTH_RANGE_NM;
            let bins = ((hi - lo) / BIN_NM).round() as usize;
            let mass: Vec<f64> = (0..bins)
                .map(|i| {
                    // Bin mass by Simpson's rule on the (piecewise-linear) sum.
                    let a = lo + i as f64 * BIN_NM;
                    let f = |x: f64| cmf.at(x).iter().sum::<f64>();
                    BIN_NM / 6.0 * (f(a) + 4.0 * f(a + 0.5 * BIN_NM) + f(a + BIN_NM))
                })
                .collect();
            let mean = mass.iter().sum::<f64>() / bins as f64;
            let floored: Vec<f64> = mass.iter().map(|m| m.max(1e-6 * mean)).collect();
            let total: f64 = floored.iter().sum();
            let mut cumulative = Vec::with_capacity(bins + 1);
            let mut sum = 0.0;
            cumulative.push(0.0);
            for m in floored {
                sum += m;
                cumulative.push(sum / total);
            }
            *cumulative.last_mut().expect("bins") = 1.0;
            WavelengthSampler {
                cumulative,
                lo_nm: lo,
            }
        })
    }

    /// The wavelength (nm) of the inverse CDF at `u` ∈ [0, 1], and the pdf there (nm⁻¹).
    pub fn sample(&self, u: f64) -> (f64, f64) {
        let u = u.clamp(0.0, 1.0);
        let bins = self.cumulative.len() - 1;
        let bin = self
            .cumulative
            .partition_point(|c| *c <= u)
            .saturating_sub(1)
            .min(bins - 1);
        let (a, b) = (self.cumulative[bin], self.cumulative[bin + 1]);
        let frac = if b > a {
            ((u - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let lambda = self.lo_nm + (bin as f64 + frac) * BIN_NM;
        (lambda, (b - a) / BIN_NM)
    }

    /// The pdf (nm⁻¹) at `lambda_nm`; 0 outside the range.
    pub fn pdf(&self, lambda_nm: f64) -> f64 {
        let x = (lambda_nm - self.lo_nm) / BIN_NM;
        let bins = self.cumulative.len() - 1;
        if !(0.0..=bins as f64).contains(&x) {
            return 0.0;
        }
        let bin = (x as usize).min(bins - 1);
        (self.cumulative[bin + 1] - self.cumulative[bin]) / BIN_NM
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pdf_integrates_to_one_and_matches_the_samples() {
        let s = WavelengthSampler::cie();
        let integral: f64 = (0..4700)
            .map(|i| 0.1 * s.pdf(360.05 + 0.1 * i as f64))
            .sum();
        assert!((integral - 1.0).abs() < 1e-9, "{integral}");
        for u in [0.0, 1e-9, 0.25, 0.5, 0.75, 0.999_999, 1.0] {
            let (lambda, pdf) = s.sample(u);
            assert!((360.0..=830.0).contains(&lambda), "{lambda}");
            assert!(pdf > 0.0 && (pdf - s.pdf(lambda.min(829.999))).abs() < 1e-12);
        }
        // Half the mass of x̄ + ȳ + z̄ lies below about 555 nm.
        let (median, _) = s.sample(0.5);
        assert!((530.0..580.0).contains(&median), "{median}");
        // Monotone inverse CDF.
        let lambdas: Vec<f64> = (0..=100).map(|i| s.sample(i as f64 / 100.0).0).collect();
        assert!(lambdas.windows(2).all(|w| w[1] >= w[0]));
    }
}

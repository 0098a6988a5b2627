//! Direction sampling for the path tracer: the phase functions of [`crate::atmosphere::phase`]
//! sampled exactly, the cosine-weighted hemisphere of a Lambertian surface, and a cone (the
//! sun disc). Every sampler returns unit vectors; the pdfs are stated per solid angle (sr⁻¹).

use super::rng::Rng;
use glam::DVec3;
use std::f64::consts::PI;

/// An orthonormal basis `(t, b)` completing the unit vector `n` (Duff et al. 2017,
/// "Building an orthonormal basis, revisited").
#[inline]
pub fn orthonormal_basis(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// The unit vector at cosine `cos_theta` from `axis`, at azimuth `phi` (rad) around it:
/// `ω = sinθ (cosφ t + sinφ b) + cosθ axis`.
#[inline]
pub fn direction_about(axis: DVec3, cos_theta: f64, phi: f64) -> DVec3 {
    let (t, b) = orthonormal_basis(axis);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (sin_phi, cos_phi) = phi.sin_cos();
    (t * (cos_phi * sin_theta) + b * (sin_phi * sin_theta) + axis * cos_theta).normalize()
}

/// Cosine ν of the scattering angle drawn from the Rayleigh phase function
/// `P_R(ν) = 3/(16π)(1 + ν²)`: inverting the CDF `F(ν) = (ν³ + 3ν + 4)/8` (Cardano) gives
/// `ν = u − 1/u` with `u = cbrt(A + sqrt(A² + 1))`, `A = 4ξ − 2`.
#[inline]
pub fn sample_rayleigh_cosine(xi: f64) -> f64 {
    let a = 4.0 * xi - 2.0;
    let u = (a + (a * a + 1.0).sqrt()).cbrt();
    (u - 1.0 / u).clamp(-1.0, 1.0)
}

/// Cosine drawn from the Henyey–Greenstein phase function
/// `P_HG(ν) = (1 − g²) / (4π (1 + g² − 2gν)^{3/2})`:
/// `ν = (1 + g² − ((1 − g²)/(1 − g + 2gξ))²) / (2g)`, or `2ξ − 1` for g = 0.
#[inline]
pub fn sample_henyey_greenstein_cosine(g: f64, xi: f64) -> f64 {
    if g.abs() < 1e-6 {
        return 2.0 * xi - 1.0;
    }
    let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * xi);
    ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
}

/// Cosine ν drawn exactly from the Cornette–Shanks phase function
/// `P_CS(ν) ∝ (1 + ν²) / (1 + g² − 2gν)^{3/2}` by rejection: `P_CS ∝ P_HG · (1 + ν²)`, so a
/// Henyey–Greenstein draw is accepted with probability `(1 + ν²)/2` (≥ 1/2 on average).
#[inline]
pub fn sample_cornette_shanks_cosine(g: f64, rng: &mut Rng) -> f64 {
    loop {
        let nu = sample_henyey_greenstein_cosine(g, rng.uniform());
        if rng.uniform() * 2.0 < 1.0 + nu * nu {
            return nu;
        }
    }
}

/// A direction around `axis` drawn from the cosine-weighted hemisphere,
/// pdf `cosθ / π` (sr⁻¹): `cosθ = sqrt(ξ₁)`, `φ = 2πξ₂`.
#[inline]
pub fn sample_cosine_hemisphere(axis: DVec3, rng: &mut Rng) -> DVec3 {
    let cos_theta = rng.uniform_open_low().sqrt();
    direction_about(axis, cos_theta, 2.0 * PI * rng.uniform())
}

/// A direction drawn uniformly (per solid angle) inside the cone of half-angle α around
/// `axis`: `cosθ = 1 − ξ(1 − cos α)`, pdf `1/Ω` with `Ω = 2π(1 − cos α)`. `one_minus_cos_alpha`
/// is passed as `2 sin²(α/2)` so that small cones keep their precision.
#[inline]
pub fn sample_cone(axis: DVec3, one_minus_cos_alpha: f64, rng: &mut Rng) -> DVec3 {
    let cos_theta = 1.0 - rng.uniform() * one_minus_cos_alpha;
    direction_about(axis, cos_theta, 2.0 * PI * rng.uniform())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atmosphere::{cornette_shanks_phase, rayleigh_phase};

    /// Histogram of 200 000 sampled cosines in 20 bins against the bin integrals of the phase
    /// function, `2π ∫ P dν` (midpoint rule, 200 steps per bin). Each bin's count is binomial;
    /// the tolerance is 5 standard deviations plus 1e-3 for the integration.
    fn check_cosine_sampler(phase: impl Fn(f64) -> f64, mut sample: impl FnMut() -> f64) {
        let (n, bins) = (200_000usize, 20usize);
        let mut counts = vec![0usize; bins];
        for _ in 0..n {
            let nu = sample();
            assert!((-1.0..=1.0).contains(&nu));
            counts[(((nu + 1.0) / 2.0 * bins as f64) as usize).min(bins - 1)] += 1;
        }
        for (k, &count) in counts.iter().enumerate() {
            let lo = -1.0 + 2.0 * k as f64 / bins as f64;
            let step = 2.0 / bins as f64 / 200.0;
            let p: f64 = (0..200)
                .map(|i| 2.0 * PI * phase(lo + (i as f64 + 0.5) * step) * step)
                .sum();
            let got = count as f64 / n as f64;
            let sigma = (p * (1.0 - p) / n as f64).sqrt();
            assert!(
                (got - p).abs() < 5.0 * sigma + 1e-3,
                "bin {k}: sampled {got}, expected {p}"
            );
        }
    }

    #[test]
    fn rayleigh_sampler_follows_the_rayleigh_phase_function() {
        let mut rng = Rng::new(1);
        check_cosine_sampler(rayleigh_phase, || sample_rayleigh_cosine(rng.uniform()));
        assert!((sample_rayleigh_cosine(0.5)).abs() < 1e-15);
        assert!((sample_rayleigh_cosine(1.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn cornette_shanks_sampler_follows_the_phase_function() {
        for g in [0.8, 0.0, -0.5] {
            let mut rng = Rng::new(2);
            check_cosine_sampler(
                |nu| cornette_shanks_phase(g, nu),
                || sample_cornette_shanks_cosine(g, &mut rng),
            );
        }
    }

    #[test]
    fn basis_is_orthonormal_and_cone_stays_inside() {
        let mut rng = Rng::new(3);
        for axis in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::new(0.3, -0.4, 0.866).normalize(),
        ] {
            let (t, b) = orthonormal_basis(axis);
            assert!(t.dot(axis).abs() < 1e-12 && b.dot(axis).abs() < 1e-12);
            assert!(t.dot(b).abs() < 1e-12 && (t.length() - 1.0).abs() < 1e-12);
            let alpha: f64 = 0.004675;
            let one_minus_cos = 2.0 * (alpha / 2.0).sin().powi(2);
            for _ in 0..1000 {
                let d = sample_cone(axis, one_minus_cos, &mut rng);
                assert!(d.dot(axis) >= alpha.cos() - 1e-12);
                let h = sample_cosine_hemisphere(axis, &mut rng);
                assert!(h.dot(axis) >= 0.0 && (h.length() - 1.0).abs() < 1e-12);
            }
        }
    }
}

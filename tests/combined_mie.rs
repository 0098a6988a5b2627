//! Why the renderer reads single Mie scattering from its own table instead of Bruneton's
//! "combined texture" trick (RGB of the combined scattering plus the red channel of single
//! Mie, the green and blue of Mie extrapolated from red):
//! `M_c ≈ S_c · (M_r / S_r) · (β_R,r / β_M,r) · (β_M,c / β_R,c)`
//! (Bruneton 2017, `GetExtrapolatedSingleMieScattering`).
//!
//! The trick halves the Mie storage but not the renderer's work: with the lane layout of
//! `simd::lanes`, one aligned 32-byte load per tap already carries all six values. What it
//! costs is accuracy, measured here over every texel of the Earth tables where single Mie
//! matters (≥ 1e-3 of its maximum): the extrapolation is exact only where the combined table
//! is single Rayleigh scattering with the same transmittance spectrum as Mie, so multiple
//! scattering and the spectral difference of Rayleigh and Mie extinction along the paths
//! make it err by far more than the f16 storage (2^-11 ≈ 4.9e-4).

use skyscatter::tables::{Precision, ScatteringTable};
use skyscatter::testing::TablesFixture;

#[test]
fn the_combined_texture_trick_errs_far_more_than_f16_storage() {
    let (atm, tables) = TablesFixture::earth(0.5, 4, Precision::F32).compute();
    let (ScatteringTable::F32(s), ScatteringTable::F32(m)) =
        (&tables.scattering, &tables.single_mie_scattering)
    else {
        panic!("f32 tables expected");
    };
    let beta_r = atm.rayleigh_scattering_per_km.to_array();
    let beta_m = atm.mie_scattering_per_km.to_array();
    let m_max = m.data.iter().cloned().fold(0.0f32, f32::max) as f64;
    let mut errors: Vec<f64> = Vec::new();
    // The same over the bright part only (≥ 0.1 of the maximum: the aureole by day).
    let mut bright: Vec<f64> = Vec::new();
    for (s, m) in s.data.chunks_exact(3).zip(m.data.chunks_exact(3)) {
        let f = |t: &[f32]| [t[0] as f64, t[1] as f64, t[2] as f64];
        let (s, m) = (f(s), f(m));
        if s[0] <= 0.0 {
            continue;
        }
        for c in 1..3 {
            if m[c] < 1e-3 * m_max {
                continue;
            }
            let extrapolated =
                s[c] * (m[0] / s[0]) * (beta_r[0] / beta_m[0]) * (beta_m[c] / beta_r[c]);
            let error = (extrapolated - m[c]).abs() / m[c];
            errors.push(error);
            if m[c] >= 0.1 * m_max {
                bright.push(error);
            }
        }
    }
    assert!(errors.len() > 10_000, "{} texels", errors.len());
    errors.sort_by(f64::total_cmp);
    bright.sort_by(f64::total_cmp);
    let at = |e: &[f64], p: f64| e[((e.len() - 1) as f64 * p) as usize];
    let (median, p95, max) = (at(&errors, 0.5), at(&errors, 0.95), at(&errors, 1.0));
    eprintln!(
        "combined-texture Mie (green, blue) vs its own table over {} texel channels: \
         median {median:.2e}, p95 {p95:.2e}, max {max:.2e} relative; over the {} brightest \
         (≥ 0.1 of max): median {:.2e}, max {:.2e}",
        errors.len(),
        bright.len(),
        at(&bright, 0.5),
        at(&bright, 1.0)
    );
    assert!(median.is_finite() && max.is_finite());
    // Ten times the f16 storage error at the median: keeping Mie in its own channel is the
    // accurate choice, and it costs no extra loads.
    assert!(median > 10.0 * 4.9e-4, "median {median:e}");
}

//! f16 tables against f32 tables, and a precomputed set through a file, bit for bit.

use skyscatter::mapping::{self};
use skyscatter::tables::{file, Precision, TableSet};
use skyscatter::testing::{scratch_dir, SplitMix64, TablesFixture};

/// Earth tables at half the default sizes, 3 orders, f32 (computed once for this binary).
fn f32_tables() -> &'static TableSet {
    &TablesFixture::earth(0.5, 3, Precision::F32).shared().1
}

/// f16 storage rounds each normal element to 11 significant bits (relative error ≤ 2⁻¹¹
/// ≈ 4.9e-4 just above a power of two); interpolating non-negative rounded values keeps that
/// bound (linearly, and through the mu_s blend `tables::mu_s_blend`, a power mean of inputs
/// whose ratio it limits to 16), so look-ups agree with f32 to 5e-4 relative. The table's
/// scale exponent puts its maximum in [2¹³, 2¹⁴), so values down to 2⁻²⁷ ≈ 7.5e-9 of the
/// maximum are normal f16 numbers: that covers the zenith sky with the sun down to about
/// −15°, not to the Earth's mu_s_min (−18°, ~1e-9 of the maximum). Below it (f16 subnormals,
/// spacing 2⁻²⁴ of stored units) each texel is off by at most 2⁻³⁸ ≈ 3.6e-12 of the maximum,
/// and the mu_s blend's power mean, whose slope in its smaller input is at most
/// `MU_S_BLEND_MAX_RATIO^{7/8}` = 16^{7/8} ≈ 11.3, makes that at most 4.1e-11 of a look-up.
/// So every look-up is within `4.9e-4·a + 4.2e-11·max` of the f32 one `a`; the relative
/// bound alone is checked on look-ups above 1e-7 of the maximum, which near the normal range's
/// edge (7.5e-9) can blend subnormal texels.
#[test]
fn f16_lookups_agree_with_f32_to_5e_4() {
    let f32_set = f32_tables();
    let f16_set = f32_set.with_precision(Precision::F16);
    let shell = f32_set.shell;
    let mut rng = SplitMix64::new(7);
    let mut worst: f64 = 0.0;
    let max = |t: &skyscatter::tables::ScatteringTable| match t {
        skyscatter::tables::ScatteringTable::F32(t) => {
            t.data.iter().cloned().fold(0.0f32, f32::max) as f64
        }
        _ => unreachable!("the reference set is f32"),
    };
    let maxima = [
        max(&f32_set.scattering),
        max(&f32_set.single_mie_scattering),
    ];
    for _ in 0..200_000 {
        let r =
            shell.bottom_radius_km + rng.unit() * (shell.top_radius_km - shell.bottom_radius_km);
        let mu = rng.unit() * 2.0 - 1.0;
        let mu_s = shell.mu_s_min + rng.unit() * (1.0 - shell.mu_s_min);
        let (lo, hi) = mapping::nu_range(mu, mu_s);
        let nu = lo + rng.unit() * (hi - lo);
        let ground = mapping::ray_intersects_ground(&shell, r, mu);
        let (s32, m32) = f32_set.scattering(r, mu, mu_s, nu, ground);
        let (s16, m16) = f16_set.scattering(r, mu, mu_s, nu, ground);
        for ((a, b), max) in [(s32, s16), (m32, m16)].into_iter().zip(maxima) {
            for c in 0..3 {
                let (a, b) = (a[c], b[c]);
                assert!(b.is_finite() && b >= 0.0);
                assert!(
                    (a - b).abs() <= 4.9e-4 * a + 4.2e-11 * max,
                    "{a:e} vs {b:e} (max {max:e})"
                );
                if a > max * 1e-7 {
                    worst = worst.max(((a - b) / a).abs());
                }
            }
        }
    }
    eprintln!("largest f16 vs f32 relative difference: {worst:e}");
    assert!(worst < 5e-4, "{worst:e}");
    // The file says which precision it holds and is half the 4D size.
    assert!(f16_set.bytes() < f32_set.bytes() * 6 / 10);
}

#[test]
fn a_precomputed_set_survives_a_file_bit_for_bit() {
    let dir = scratch_dir("precision");
    for precision in [Precision::F32, Precision::F16] {
        let set = f32_tables().with_precision(precision);
        let path = dir.join(format!("{precision}.sstab"));
        file::save(&set, &path).unwrap();
        let back = file::load_expecting(&path, set.parameter_hash).unwrap();
        assert_eq!(back, set);
        assert_eq!(back.scattering.scale_log2(), set.scattering.scale_log2());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

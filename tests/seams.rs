//! Twilight and seam checks of the table path's scalar shading (`render::shade::Scene`) on
//! Earth tables at the default sizes (256×64, 32×64×64×12, 256×16), 4 orders, f32, computed
//! once for this binary. The checks themselves live in
//! `skyscatter::report::seams` (the report runs them too); the figures behind every
//! tolerance are in the assertion messages.

use skyscatter::render::shade::Scene;
use skyscatter::report::seams::{altitude_check, horizon_check, twilight_check, SeamCheck};
use skyscatter::tables::Precision;
use skyscatter::testing::TablesFixture;

fn scene() -> Scene<'static> {
    let (atmosphere, tables) = TablesFixture::earth(1.0, 4, Precision::F32).shared();
    Scene::new(tables, atmosphere)
}

/// Prints the check's worst deviation and fails with every sample beyond its limit.
fn assert_passes(check: SeamCheck) {
    eprintln!(
        "{}: worst {:.3} % at {} (limit {} %)",
        check.name,
        100.0 * check.worst,
        check.worst_at,
        100.0 * check.limit
    );
    assert!(
        check.passed(),
        "{}: {}; worst {:.3} % at {}; {} failures:\n{}",
        check.name,
        check.what,
        100.0 * check.worst,
        check.worst_at,
        check.failures.len(),
        check.failures.join("\n")
    );
}

/// (i) Zenith luminance seen from 1 m above the ground while the sun sets from 0° to −18°
/// in 0.1° steps: every step a fall, each within 5 % of its neighbours' trend
/// ([`twilight_check`]). (With Bruneton's `mu_s_min` = cos 102° the zenith stopped falling
/// at −12°, and with linear interpolation between mu_s texels the worst step was 19 % off;
/// the Earth preset now goes to cos 108° and the tables blend mu_s by `tables::mu_s_blend`.)
#[test]
fn twilight_zenith_luminance_falls_smoothly_to_minus_18_degrees() {
    assert_passes(twilight_check(&scene()));
}

/// (ii) Sky radiance over table-free single scattering across ±0.1° around the horizontal and
/// the geometric horizon at 1 m, 1 and 10 km: smooth to 1 % on each side of the geometric
/// horizon ([`horizon_check`]). (With Bruneton's r axis, `x_r = rho/H`, 1 m was blended
/// between the ground texel and one at 62 m and the ground side was 7.6 % off at 1 m;
/// `x_r = sqrt(rho/H)`, see `mapping::scattering_unit_r`, puts a texel near 1 m.)
#[test]
fn horizon_has_no_seam_besides_the_ground() {
    assert_passes(horizon_check(&scene()));
}

/// (iii) The camera from 1 m to 10 000 km looking at the nadir, mu −0.5, mu −0.2 and the
/// limb: < 1 % across the top of the atmosphere and from each sample of a 400-altitude
/// log sweep to its neighbours' trend ([`altitude_check`]).
#[test]
fn altitude_sweep_is_continuous_through_the_top_of_the_atmosphere() {
    assert_passes(altitude_check(&scene()));
}

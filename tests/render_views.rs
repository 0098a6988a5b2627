//! The scalar shading path on every named view: finite, non-negative radiance everywhere, and
//! the colours physics predicts (blue noon zenith, red sunset near the sun, black space).

use glam::DVec3;
use skyscatter::atmosphere::Atmosphere;
use skyscatter::mapping::TableSizes;
use skyscatter::precompute::{precompute, Orders, PrecomputeOptions};
use skyscatter::render::camera::{direction, sun_direction, Camera, NAMED_VIEWS};
use skyscatter::render::shade::Scene;
use skyscatter::tables::Precision;

#[test]
fn every_named_view_shades_to_finite_physical_radiance() {
    let atm = Atmosphere::preset("earth").unwrap().rgb();
    let options = PrecomputeOptions {
        sizes: TableSizes::default().scaled(0.5),
        orders: Orders::Fixed(4),
        precision: Precision::F16,
    };
    let (tables, _) = precompute(&atm, &options, &|_| {}).unwrap();
    let scene = Scene {
        tables: &tables,
        atmosphere: &atm,
    };
    for (name, view) in NAMED_VIEWS {
        let camera = Camera::new(view, atm.bottom_radius_km, 64, 36);
        let sun = sun_direction(view);
        for y in 0..36 {
            for x in 0..64 {
                let l = scene.radiance(camera.position, camera.ray(x, y), sun);
                assert!(
                    l.is_finite() && l.min_element() >= 0.0,
                    "{name} ({x}, {y}): {l}"
                );
            }
        }
    }
    let ground = DVec3::new(0.0, 0.0, atm.bottom_radius_km + 0.002);
    // Noon zenith: blue over red by well over 2 (Rayleigh's λ⁻⁴).
    let zenith = scene.radiance(ground, DVec3::Z, direction(30.0, 0.0));
    assert!(zenith.z > 2.0 * zenith.x, "{zenith}");
    // Sunset, 2° from the sun at the horizon: red over blue.
    let near_sun = scene.radiance(ground, direction(88.0, 2.0), direction(89.0, 0.0));
    assert!(near_sun.x > near_sun.z, "{near_sun}");
    // Deep space away from the planet: black.
    let far = DVec3::new(0.0, 0.0, 1e6);
    assert_eq!(
        scene.radiance(far, DVec3::Z, direction(60.0, 0.0)),
        DVec3::ZERO
    );
}

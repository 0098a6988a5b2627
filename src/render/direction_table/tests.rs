//! The direction ↔ table coordinate mapping: round trips, the horizon seam at v = ½, finite
//! coordinates for every pose, and the lane twin against the scalar mapping.

use super::*;
use crate::simd::mask_from_bools;
use proptest::prelude::*;

/// Earth's shell (km).
fn shell() -> Shell {
    Shell::new(6360.0, 6420.0, (102f64).to_radians().cos())
}

/// A camera `altitude_km` above the ground along the unit `up`.
fn position(altitude_km: f64, up: DVec3) -> DVec3 {
    up * (6360.0 + altitude_km)
}

/// A unit vector from two numbers in [0, 1).
fn unit(p: f64, q: f64) -> DVec3 {
    let z = 2.0 * p - 1.0;
    let s = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * q;
    DVec3::new(s * phi.cos(), s * phi.sin(), z)
}

/// Altitudes from the ground itself to deep space, the top of the atmosphere exactly among
/// them.
fn altitude() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(1e-6),
        Just(60.0),
        Just(1e9),
        (-6.0f64..9.0).prop_map(|e| 10f64.powf(e)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// (u, v) → direction → (u, v) on the side the direction lies on, for any pose.
    #[test]
    fn coordinates_round_trip(
        altitude in altitude(),
        (p, q, sp, sq) in (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0),
        (u, v) in (0.0f64..=1.0, 0.0f64..=1.0),
    ) {
        let frame = DirectionFrame::new(&shell(), position(altitude, unit(p, q)), unit(sp, sq));
        let d = frame.direction(u, v);
        prop_assert!(d.is_finite() && (d.length() - 1.0).abs() < 1e-12, "{d}");
        let (u2, v2) = frame.coord(d, v > 0.5);
        // The rounding of the direction and of the frame's angles, δγ up to ~1e-13 rad, through
        // dv/dγ = 1/(4·span·|1 − 2v|) (at most √(δγ/span) at the seam): from far away the
        // spans are micro-radians.
        let span = if v > 0.5 { frame.ground_span } else { frame.sky_span };
        let d_gamma = 1e-13;
        let tolerance = 1e-7
            + (d_gamma / (4.0 * span * (1.0 - 2.0 * v).abs())).min((d_gamma / span).sqrt());
        prop_assert!((v2 - v).abs() < tolerance, "v {v} -> {v2} ({frame:?})");
        // At the zenith and the nadir every azimuth is the same direction.
        let pole = d.dot(frame.zenith).abs() > 1.0 - 1e-9;
        prop_assert!(pole || (u2 - u).abs() < 1e-6, "u {u} -> {u2} ({frame:?})");
    }

    /// No pose and no direction gives a NaN: the camera on the ground, at the top, in deep
    /// space; the sun above, below, at the zenith and the nadir; any direction, also the
    /// zero vector and the poles.
    #[test]
    fn coordinates_are_finite_and_in_their_half(
        altitude in altitude(),
        (p, q, sp, sq, dp, dq) in (
            0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0
        ),
        sun_pole in prop_oneof![Just(0), Just(1), Just(2)],
        direction_kind in 0usize..4,
    ) {
        let up = unit(p, q);
        let sun = match sun_pole {
            0 => unit(sp, sq),
            1 => up,
            _ => -up,
        };
        let frame = DirectionFrame::new(&shell(), position(altitude, up), sun);
        let d = match direction_kind {
            0 => unit(dp, dq),
            1 => up,
            2 => -up,
            _ => DVec3::ZERO,
        };
        let lanes = DirectionFrameX8::new(&frame);
        for ground in [false, true] {
            let (u, v) = frame.coord(d, ground);
            prop_assert!(u.is_finite() && (0.0..=1.0).contains(&u), "u {u}");
            let half = if ground { 0.5..=1.0 } else { 0.0..=0.5 };
            prop_assert!(half.contains(&v), "v {v} (ground {ground})");
            let (ux, vx) = lanes.coord_x8(&Vec3x8::splat(d.as_vec3()), mask_from_bools([ground; 8]));
            let (ux, vx) = (ux.to_array()[0], vx.to_array()[0]);
            prop_assert!(ux.is_finite() && (0.0..=1.0).contains(&ux), "lanes u {ux}");
            prop_assert!(half.contains(&(vx as f64)), "lanes v {vx}");
        }
        prop_assert!(frame.sky_span > 0.0 && frame.ground_span > 0.0, "{frame:?}");
    }

    /// The lane mapping agrees with the scalar one on f32 directions: within 2e-5 in u and v
    /// (the f32 angle's error of ~1e-7 rad through the square roots; in v times 1 mrad over
    /// the half's span where that is smaller), except within 1e-6 rad of the horizon or a
    /// pole, where the square roots amplify it.
    #[test]
    fn lanes_agree_with_the_scalar_mapping(
        altitude in altitude(),
        (p, q, sp, sq) in (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0),
        dirs in prop::array::uniform8((0.0f64..1.0, 0.0f64..1.0)),
    ) {
        let frame = DirectionFrame::new(&shell(), position(altitude, unit(p, q)), unit(sp, sq));
        let lanes = DirectionFrameX8::new(&frame);
        let d: [Vec3; 8] = std::array::from_fn(|i| unit(dirs[i].0, dirs[i].1).as_vec3());
        let sides: [bool; 8] = std::array::from_fn(|i| frame.angle_above_horizon(d[i].as_dvec3()) < 0.0);
        let (ux, vx) = lanes.coord_x8(&Vec3x8::from_lanes(d), mask_from_bools(sides));
        for lane in 0..8 {
            let dd = d[lane].as_dvec3();
            let gamma = frame.angle_above_horizon(dd);
            let near_seam = gamma.abs() < 1e-6
                || (gamma - frame.sky_span).abs() < 1e-6
                || dd.dot(frame.zenith).abs() > 1.0 - 1e-9;
            let (u, v) = frame.coord(dd, sides[lane]);
            let (gu, gv) = (ux.to_array()[lane] as f64, vx.to_array()[lane] as f64);
            if near_seam || frame.sky_span < 1e-4 {
                continue;
            }
            prop_assert!((gu - u).abs() < 2e-5, "u {gu} vs {u} at {dd} ({frame:?})");
            // A half spanning less than a milliradian (the limb from far away) magnifies the
            // f32 angle's error in v by the inverse of its span.
            let span = if sides[lane] { frame.ground_span } else { frame.sky_span };
            let v_tolerance = 2e-5 * (1e-3 / span).max(1.0);
            prop_assert!((gv - v).abs() < v_tolerance, "v {gv} vs {v} at {dd} ({frame:?})");
        }
    }
}

/// The horizon is at v = ½ exactly from both sides: the mapping gives ½ at γ = 0 and
/// approaches it monotonically from above and below; `direction(u, ½)` lies on the horizon.
#[test]
fn the_horizon_seam_is_at_one_half() {
    for altitude in [0.0, 1e-6, 1e-3, 10.0, 60.0, 400.0, 40000.0, 1e6] {
        let frame = DirectionFrame::new(&shell(), position(altitude, DVec3::Z), unit(0.8, 0.1));
        for u in [0.0, 0.3, 1.0] {
            let on = frame.direction(u, 0.5);
            assert!(
                frame.angle_above_horizon(on).abs() < 1e-12,
                "{altitude} km: {on}"
            );
            let mut last = 0.0;
            for k in (-12..=12).map(|k| k as f64) {
                // From 1e-1 rad above the horizon to 1e-1 rad below, through 0.
                let gamma = if k == 0.0 {
                    0.0
                } else {
                    -k.signum() * 10f64.powf(-13.0 + k.abs())
                };
                let gamma = gamma.clamp(-frame.ground_span, frame.sky_span);
                let d = frame.direction_at(u, gamma);
                let ground = gamma < 0.0;
                let (_, v) = frame.coord(d, ground);
                assert!(v >= last, "{altitude} km, γ {gamma}: v {v} after {last}");
                if gamma == 0.0 {
                    // Exactly ½ at γ = 0 from both sides; the direction rebuilt from it is
                    // within its rounding (γ ~ 1e-17 rad) of the horizon.
                    assert_eq!(frame.half_position(0.0, false), 1.0);
                    assert_eq!(frame.half_position(0.0, true), 0.0);
                    for ground in [false, true] {
                        let v = frame.coord(d, ground).1;
                        let span = if ground {
                            frame.ground_span
                        } else {
                            frame.sky_span
                        };
                        let tolerance = (1e-15 / span).sqrt();
                        assert!(
                            (v - 0.5).abs() < tolerance,
                            "{altitude} km, ground {ground}: {v}"
                        );
                    }
                }
                last = v;
            }
        }
    }
    // The lanes at γ = 0 exactly: a direction along the horizon's tangent (h = k_s, c = −k_c).
    let frame = DirectionFrame::new(&shell(), position(0.0, DVec3::Z), DVec3::X);
    let lanes = DirectionFrameX8::new(&frame);
    let d = Vec3x8::splat(Vec3::new(
        frame.horizon_sin as f32,
        0.0,
        -frame.horizon_cos as f32,
    ));
    for ground in [false, true] {
        let (_, v) = lanes.coord_x8(&d, mask_from_bools([ground; 8]));
        let v = v.to_array()[0];
        assert!((v - 0.5).abs() < 1e-3, "ground {ground}: {v}");
    }
}

/// From space the table covers the disc and the limb only: the sky half ends at the
/// atmosphere's edge, and the ground half starts at the planet's edge.
#[test]
fn from_space_the_table_spans_the_disc_and_the_limb() {
    let shell = shell();
    for altitude in [400.0, 40000.0, 1e6] {
        let r = 6360.0 + altitude;
        let frame = DirectionFrame::new(&shell, position(altitude, DVec3::Z), DVec3::X);
        let nadir_to_edge = |radius: f64| (radius / r).asin();
        assert!((frame.ground_span - nadir_to_edge(6360.0)).abs() < 1e-12);
        assert!(
            (frame.sky_span - (nadir_to_edge(6420.0) - nadir_to_edge(6360.0))).abs() < 1e-12,
            "{altitude}: {frame:?}"
        );
        // Row 0 of the sky half is the atmosphere's edge: the ray grazes the top sphere.
        let edge = frame.direction(0.5, 0.0);
        let grazing = (position(altitude, DVec3::Z).cross(edge)).length();
        assert!((grazing - 6420.0).abs() < 1e-6 * r, "{altitude}: {grazing}");
    }
    // Inside the atmosphere the sky half reaches the zenith.
    let frame = DirectionFrame::new(&shell, position(10.0, DVec3::Z), DVec3::X);
    assert!((frame.direction(0.2, 0.0) - DVec3::Z).length() < 1e-12);
    assert!((frame.direction(0.2, 1.0) + DVec3::Z).length() < 1e-12);
}

/// Directions on either side of the sun's vertical plane get the same coordinates, and the
/// sun's side is u = 0.
#[test]
fn the_mapping_is_mirror_symmetric_about_the_suns_plane() {
    let frame = DirectionFrame::new(&shell(), position(2.0, DVec3::Z), unit(0.9, 0.2));
    for (p, q) in [(0.3, 0.1), (0.6, 0.7), (0.52, 0.33)] {
        let d = unit(p, q);
        let b = d.dot(frame.side_axis);
        let mirrored = d - frame.side_axis * (2.0 * b);
        for ground in [false, true] {
            let (a, m) = (frame.coord(d, ground), frame.coord(mirrored, ground));
            assert!((a.0 - m.0).abs() < 1e-12 && (a.1 - m.1).abs() < 1e-12);
        }
    }
    let towards_sun = (frame.sun_axis + frame.zenith * 0.1).normalize();
    assert_eq!(frame.coord(towards_sun, false).0, 0.0);
    let away = (-frame.sun_axis + frame.zenith * 0.1).normalize();
    assert!((frame.coord(away, false).0 - 1.0).abs() < 1e-12);
}

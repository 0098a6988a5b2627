//! The renderer's table cuts (`simd::lanes`) against the full tables they are cut from, and
//! their 8-lane lookups against their scalar twins: a quadrilinear lookup at
//! the ground or the top radius equals a trilinear lookup in that slab, at the camera's radius
//! and sun angle a bilinear lookup in its slice, and a bilinear 2D lookup at a fixed v a linear
//! lookup in that row — each up to f32 rounding (tolerance 1e-5 relative + 1e-6 of the
//! table's maximum: the cuts hold f32 values interpolated in f64 from the same texels).

use skyscatter::mapping::{self, ScatteringCoord};
use skyscatter::simd::lanes::{CameraSlice, LaneRow, ScatteringSlab, TransmittanceRow};
use skyscatter::simd::mapping::CutCoordX8;
use skyscatter::simd::Vec3x8;
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::{SplitMix64, TablesFixture};
use wide::f32x8;

/// Earth tables at half the default sizes, 2 orders, f16 (computed once for this binary).
fn tables() -> &'static TableSet {
    &TablesFixture::earth(0.5, 2, Precision::F16).shared().1
}

fn max_of(v: &[glam::DVec3]) -> f64 {
    v.iter().map(|x| x.max_element()).fold(0.0, f64::max)
}

fn assert_close(what: &str, got: glam::DVec3, want: glam::DVec3, max: f64) {
    for c in 0..3 {
        let tol = 1e-5 * want[c].abs() + 1e-6 * max;
        assert!(
            (got[c] - want[c]).abs() <= tol,
            "{what} channel {c}: {} vs {}",
            got[c],
            want[c]
        );
    }
}

#[test]
fn cuts_equal_the_full_lookups_and_their_lanes_equal_the_scalar_cuts() {
    let tables = tables();
    let sizes = tables.sizes;
    let mut rng = SplitMix64::new(0x5eed);
    // Scattering slabs at the ground (r texel 0, u_r = 0.5/n) and the top (u_r = 1 − 0.5/n).
    let n_r = sizes.scattering_r as f64;
    for (i_r, u_r) in [(0, 0.5 / n_r), (sizes.scattering_r - 1, 1.0 - 0.5 / n_r)] {
        let slab = ScatteringSlab::at_radius_texel(tables, i_r);
        let mut full = Vec::new();
        let mut cut = Vec::new();
        let mut lanes = Vec::new();
        for _ in 0..1024 {
            let c: [f64; 3] = std::array::from_fn(|_| rng.unit());
            let coord = ScatteringCoord {
                u_r,
                u_mu: c[0],
                u_mu_s: c[1],
                u_nu: c[2],
            };
            full.push(tables.scattering.sample(coord));
            full.push(tables.single_mie_scattering.sample(coord));
            let (s, m) = slab.sample(c[0], c[1], c[2]);
            cut.push(s);
            cut.push(m);
            lanes.push(c.map(|x| x as f32));
        }
        let max = max_of(&full);
        for (i, (got, want)) in cut.iter().zip(&full).enumerate() {
            assert_close(&format!("slab {i_r}, sample {i}"), *got, *want, max);
        }
        for (k, chunk) in lanes.chunks_exact(8).enumerate() {
            let coord = CutCoordX8 {
                u_mu: f32x8::from(std::array::from_fn::<f32, 8, _>(|l| chunk[l][0])),
                u_mu_s: f32x8::from(std::array::from_fn::<f32, 8, _>(|l| chunk[l][1])),
                u_nu: f32x8::from(std::array::from_fn::<f32, 8, _>(|l| chunk[l][2])),
            };
            let (s, m) = slab.sample_x8(&coord);
            for (l, c) in chunk.iter().enumerate() {
                let c = c.map(f64::from);
                let (ws, wm) = slab.sample(c[0], c[1], c[2]);
                let lane = |v: &skyscatter::simd::Vec3x8| v.lane(l).as_dvec3();
                assert_close(&format!("slab x8 {k}.{l}"), lane(&s), ws, max);
                assert_close(&format!("slab x8 {k}.{l} Mie"), lane(&m), wm, max);
            }
        }
    }

    // The camera slice at 2 m and at 30 km, sun at 60° and −5°: against the full lookup at the
    // same (r, mu, mu_s, nu), and its lanes against it.
    for (altitude_km, mu_s) in [(0.002, 0.5), (30.0, -0.087)] {
        let r = tables.shell.bottom_radius_km + altitude_km;
        let slice = CameraSlice::new(tables, r, mu_s);
        let mut full = Vec::new();
        let mut cut = Vec::new();
        let mut coords = Vec::new();
        for _ in 0..1024 {
            let mu = 2.0 * rng.unit() - 1.0;
            let nu = 2.0 * rng.unit() - 1.0;
            let ground = mapping::ray_intersects_ground(&tables.shell, r, mu);
            let (s, m) = tables.scattering(r, mu, mu_s, nu, ground);
            full.push(s);
            full.push(m);
            let c = mapping::scattering_coord(&tables.shell, &sizes, r, mu, mu_s, nu, ground);
            let (cs, cm) = slice.sample(c.u_mu, c.u_nu);
            cut.push(cs);
            cut.push(cm);
            coords.push([c.u_mu as f32, c.u_nu as f32]);
        }
        let max = max_of(&full);
        for (i, (got, want)) in cut.iter().zip(&full).enumerate() {
            assert_close(
                &format!("slice {altitude_km} km, sample {i}"),
                *got,
                *want,
                max,
            );
        }
        for (k, chunk) in coords.chunks_exact(8).enumerate() {
            let coord = CutCoordX8 {
                u_mu: f32x8::from(std::array::from_fn::<f32, 8, _>(|l| chunk[l][0])),
                u_mu_s: f32x8::ZERO,
                u_nu: f32x8::from(std::array::from_fn::<f32, 8, _>(|l| chunk[l][1])),
            };
            let (s, _) = slice.sample_x8(&coord);
            for (l, c) in chunk.iter().enumerate() {
                let (ws, _) = slice.sample(c[0] as f64, c[1] as f64);
                let got = glam::DVec3::new(
                    s.x.to_array()[l] as f64,
                    s.y.to_array()[l] as f64,
                    s.z.to_array()[l] as f64,
                );
                assert_close(&format!("slice x8 {k}.{l}"), got, ws, max);
            }
        }
    }

    // Rows of the transmittance table at the ground and at 10 km: T and τ.
    let t = &tables.transmittance;
    for r in [
        tables.shell.bottom_radius_km,
        tables.shell.bottom_radius_km + 10.0,
    ] {
        let (_, v) = mapping::transmittance_uv(&tables.shell, &sizes, r, 1.0);
        let plain = LaneRow::at(t.transmittance(), v);
        let row = TransmittanceRow::at(t, v);
        let us: Vec<f32> = (0..1024).map(|_| rng.unit() as f32).collect();
        for (k, chunk) in us.chunks_exact(8).enumerate() {
            let u8 = f32x8::from(<[f32; 8]>::try_from(chunk).unwrap());
            let lane = |x8: Vec3x8, l: usize| {
                glam::DVec3::new(
                    x8.x.to_array()[l] as f64,
                    x8.y.to_array()[l] as f64,
                    x8.z.to_array()[l] as f64,
                )
            };
            let (t8, tau8, p8) = (
                row.transmittance_x8(u8),
                row.optical_depth_x8(u8),
                plain.sample_x8(u8),
            );
            for (l, &u) in chunk.iter().enumerate() {
                let u = u as f64;
                let (want_t, want_tau) = (t.transmittance_at(u, v), t.optical_depth_at(u, v));
                let at = |what: &str| format!("{what} {r} km {k}.{l}");
                assert_close(&at("row T"), row.transmittance(u), want_t, 1.0);
                assert_close(&at("row τ"), row.optical_depth(u), want_tau, 1.0);
                assert_close(&at("plain row"), plain.sample(u), want_t, 1.0);
                assert_close(&at("row x8 T"), lane(t8, l), want_t, 1.0);
                assert_close(&at("row x8 τ"), lane(tau8, l), want_tau, 1.0);
                assert_close(&at("plain row x8"), lane(p8, l), want_t, 1.0);
            }
        }
    }
}

/// The per-frame twins of the lane mappings (`CameraRowX8`, `TransmittanceURow`: constants of
/// a fixed radius computed once, in f64) against the general ones (`ray_intersects_ground_x8`,
/// `scattering_u_mu_x8`, `ground_hit_x8`, `transmittance_uv_x8`) on the same f32 cosines:
/// the same ground test away from the horizon (±1e-6 in mu, where f32 rounding of the two
/// forms may differ), ground distances and cosines within 1e-5 relative (each side rounds its
/// own reciprocals and square roots in f32); the coordinates against the f64 scalar mappings
/// on the same cosines within 2e-6.
#[test]
fn per_frame_row_mappings_equal_the_general_lane_mappings() {
    use skyscatter::simd::mapping::{
        ground_hit_x8, ray_intersects_ground_x8, scattering_u_mu_x8, transmittance_uv_x8,
        CameraRowX8, TransmittanceURow,
    };
    use skyscatter::simd::{RadiusX8, ShellX8};
    let tables = tables();
    let (shell, sizes) = (&tables.shell, &tables.sizes);
    let lanes = ShellX8::new(shell);
    let mut rng = SplitMix64::new(0xab1e);
    for altitude_km in [0.002, 1.0, 10.0, 59.9] {
        let r = shell.bottom_radius_km + altitude_km;
        let row = CameraRowX8::new(shell, sizes, r);
        let t_row = TransmittanceURow::new(shell, sizes, r);
        let horizon = -(1.0 - (shell.bottom_radius_km / r).powi(2)).sqrt();
        for _ in 0..512 {
            let mu: [f32; 8] = std::array::from_fn(|_| (2.0 * rng.unit() - 1.0) as f32);
            let mu8 = f32x8::from(mu);
            let view = row.view(mu8);
            let r8 = RadiusX8::splat(r);
            let ground = ray_intersects_ground_x8(&lanes, r8, mu8);
            let u_mu = scattering_u_mu_x8(&lanes, sizes, r8, mu8, ground);
            let (d, mu_g) = ground_hit_x8(&lanes, r8, mu8);
            let (t_u, _) = transmittance_uv_x8(&lanes, sizes, r8, mu8);
            let t_u_row = t_row.u(mu8);
            let (gm, g) = (view.ground.move_mask(), ground.move_mask());
            for (l, &m) in mu.iter().enumerate() {
                let at = format!("{altitude_km} km, mu {m}");
                if (m as f64 - horizon).abs() < 1e-6 {
                    continue;
                }
                let hits = g & (1 << l) != 0;
                assert_eq!(gm & (1 << l) != 0, hits, "ground test at {at}");
                let lane = |x: f32x8| x.to_array()[l] as f64;
                let want = mapping::scattering_coord(shell, sizes, r, m as f64, 0.0, 0.0, hits);
                assert!((lane(view.u_mu) - want.u_mu).abs() <= 2e-6, "u_mu at {at}");
                assert!(
                    (lane(u_mu) - want.u_mu).abs() <= 2e-6,
                    "general u_mu at {at}"
                );
                let (want_t, _) = mapping::transmittance_uv(shell, sizes, r, m as f64);
                assert!(
                    (lane(t_u_row) - want_t).abs() <= 2e-6,
                    "transmittance u at {at}"
                );
                assert!(
                    (lane(t_u) - want_t).abs() <= 2e-6,
                    "general transmittance u at {at}"
                );
                if hits {
                    let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * b.abs().max(1e-3);
                    assert!(
                        close(lane(view.d_ground), lane(d)),
                        "ground distance at {at}"
                    );
                    assert!(
                        close(lane(view.mu_ground), lane(mu_g)),
                        "ground cosine at {at}"
                    );
                }
            }
        }
    }
}

/// The cuts' sizes are private and checked when a cut is built, so a safe caller cannot make
/// a lookup read outside its texels: shapes with an axis too short or too long for f32 tap
/// positions (the `1 << 63` of a slice with no texels), whose product overflows, does not
/// match the texels or exceeds i32 lane indices, are errors.
#[test]
fn hostile_cut_shapes_are_errors_not_reads() {
    use skyscatter::simd::lanes::MAX_AXIS_TEXELS;
    use skyscatter::tables::MuSBlend;
    let t = f32x8::ZERO;
    let reason = |e: skyscatter::simd::lanes::ShapeError| e.reason;
    let slice = |n: [usize; 2], len: usize| CameraSlice::from_texels(n, vec![t; len]);
    assert!(reason(slice([1 << 63, 2], 0).unwrap_err()).contains("axis"));
    assert!(reason(slice([usize::MAX, usize::MAX], 0).unwrap_err()).contains("axis"));
    assert!(reason(slice([4, 2], 7).unwrap_err()).contains("need 8"));
    assert!(reason(slice([1, 2], 2).unwrap_err()).contains("axis"));
    assert!(reason(slice([MAX_AXIS_TEXELS + 1, 2], 0).unwrap_err()).contains("axis"));
    assert!(reason(slice([1 << 16, 1 << 16], 0).unwrap_err()).contains("i32"));
    assert!(slice([4, 2], 8).is_ok());
    for blend in [MuSBlend::PowerMean, MuSBlend::Linear] {
        let slab = |n: [usize; 3], len: usize| ScatteringSlab::from_texels(n, vec![t; len], blend);
        let n = MAX_AXIS_TEXELS;
        assert!(reason(slab([n, n, n], 0).unwrap_err()).contains("overflow"));
        assert!(reason(slab([2, 2, 2], 7).unwrap_err()).contains("need 8"));
        assert!(reason(slab([2, 0, 2], 0).unwrap_err()).contains("axis"));
        assert!(slab([2, 2, 2], 8).is_ok());
    }
    assert!(LaneRow::from_texels(vec![t; 1]).is_err());
    assert!(LaneRow::from_texels(vec![]).is_err());
    assert!(LaneRow::from_texels(vec![t; 2]).is_ok());
    // A valid cut answers any coordinate, NaN and infinities included, with finite lanes.
    let slice = slice([4, 2], 8).unwrap();
    let wild = f32x8::from([
        f32::NAN,
        f32::INFINITY,
        -f32::INFINITY,
        -1e30,
        1e30,
        0.5,
        1.0,
        0.0,
    ]);
    let coord = CutCoordX8 {
        u_mu: wild,
        u_mu_s: wild,
        u_nu: wild,
    };
    let (s, m) = slice.sample_x8(&coord);
    assert!(s
        .to_array()
        .iter()
        .chain(&m.to_array())
        .all(|c| c.to_array().iter().all(|x| x.is_finite())));
}

//! The renderer's table cuts (`tables::lanes`) against the full tables they are cut from, and
//! their 8-lane lookups (`simd::gather`) against their scalar twins: a quadrilinear lookup at
//! the ground or the top radius equals a trilinear lookup in that slab, at the camera's radius
//! and sun angle a bilinear lookup in its slice, and a bilinear 2D lookup at a fixed v a linear
//! lookup in that row — each up to f32 rounding (tolerance 1e-5 relative + 1e-6 of the
//! table's maximum: the cuts hold f32 values interpolated in f64 from the same texels).

use skyscatter::mapping::{self, ScatteringCoord};
use skyscatter::simd::gather::{linear_lanes_x8, sample_slab_x8, sample_slice_x8};
use skyscatter::simd::mapping::CutCoordX8;
use skyscatter::tables::lanes::{CameraSlice, LaneRow, ScatteringSlab};
use skyscatter::tables::{Precision, TableSet};
use skyscatter::testing::TablesFixture;
use wide::f32x8;

/// xorshift64*, deterministic.
struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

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
    let mut rng = Rng(0x5eed);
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
            let (s, m) = sample_slab_x8(&slab, &coord);
            for (l, c) in chunk.iter().enumerate() {
                let c = c.map(f64::from);
                let (ws, wm) = slab.sample(c[0], c[1], c[2]);
                let lane = |v: &[f32x8; 3]| {
                    glam::DVec3::new(
                        v[0].to_array()[l] as f64,
                        v[1].to_array()[l] as f64,
                        v[2].to_array()[l] as f64,
                    )
                };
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
            let (s, _) = sample_slice_x8(&slice, &coord);
            for (l, c) in chunk.iter().enumerate() {
                let (ws, _) = slice.sample(c[0] as f64, c[1] as f64);
                let got = glam::DVec3::new(
                    s[0].to_array()[l] as f64,
                    s[1].to_array()[l] as f64,
                    s[2].to_array()[l] as f64,
                );
                assert_close(&format!("slice x8 {k}.{l}"), got, ws, max);
            }
        }
    }

    // Rows of the transmittance table at the ground and at 10 km.
    let t = &tables.transmittance;
    for r in [
        tables.shell.bottom_radius_km,
        tables.shell.bottom_radius_km + 10.0,
    ] {
        let (_, v) = mapping::transmittance_uv(&tables.shell, &sizes, r, 1.0);
        let row = LaneRow::at(t, v);
        let us: Vec<f32> = (0..1024).map(|_| rng.unit() as f32).collect();
        for (k, chunk) in us.chunks_exact(8).enumerate() {
            let x8 = linear_lanes_x8(&row, f32x8::from(<[f32; 8]>::try_from(chunk).unwrap()));
            for (l, &u) in chunk.iter().enumerate() {
                let want = t.bilinear(u as f64, v);
                assert_close(
                    &format!("row {r} km {k}.{l}"),
                    row.sample(u as f64),
                    want,
                    1.0,
                );
                let got = glam::DVec3::new(
                    x8[0].to_array()[l] as f64,
                    x8[1].to_array()[l] as f64,
                    x8[2].to_array()[l] as f64,
                );
                assert_close(&format!("row x8 {r} km {k}.{l}"), got, want, 1.0);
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
    let mut rng = Rng(0xab1e);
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

/// The slab lookup's shortcut for texel pairs that blend linearly (`linear_pairs`: lerp the
/// texels instead of evaluating the stored power-mean coefficients) changes no bit: lookups at
/// random coordinates, and at texel nodes and cell edges (weights exactly 0 and 1), equal
/// those of the same slab with every pair marked non-linear, on both slabs, where both kinds of
/// pair occur.
#[test]
fn linear_pair_shortcut_changes_no_bit() {
    let tables = tables();
    let sizes = tables.sizes;
    let mut rng = Rng(0x11ea);
    for i_r in [0, sizes.scattering_r - 1] {
        let slab = ScatteringSlab::at_radius_texel(tables, i_r);
        let linear = slab.linear_pairs.iter().filter(|l| **l).count();
        let rows = slab.n_mu * slab.n_nu;
        // Every pair but the last of each mu_s row has a neighbour; both kinds occur.
        assert!(
            linear > 0 && linear < slab.texels.len() - rows,
            "{linear} linear pairs"
        );
        let mut never = slab.clone();
        never.linear_pairs.fill(false);
        let node = |rng: &mut Rng, n: usize| {
            let i = (rng.unit() * n as f64) as usize;
            ((i as f64 + 0.5) / n as f64) as f32
        };
        for k in 0..4096 {
            let u: [[f32; 8]; 3] = std::array::from_fn(|axis| {
                let n = [slab.n_mu, slab.n_mu_s, slab.n_nu][axis];
                std::array::from_fn(|_| match k % 3 {
                    0 => rng.unit() as f32,
                    1 => node(&mut rng, n),
                    _ => [0.0, 1.0][(rng.unit() * 2.0) as usize],
                })
            });
            let coord = CutCoordX8 {
                u_mu: f32x8::from(u[0]),
                u_mu_s: f32x8::from(u[1]),
                u_nu: f32x8::from(u[2]),
            };
            let bits = |(s, m): ([f32x8; 3], [f32x8; 3])| {
                [s, m].map(|v| v.map(|c| c.to_array().map(f32::to_bits)))
            };
            assert_eq!(
                bits(sample_slab_x8(&slab, &coord)),
                bits(sample_slab_x8(&never, &coord)),
                "r texel {i_r}, coordinates {u:?}"
            );
        }
    }
}

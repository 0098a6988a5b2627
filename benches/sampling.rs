//! Table sampling throughput (per element = one 8-lane lane or one scalar lookup), on tables
//! at half the default sizes with 2 scattering orders, computed once per run:
//!
//! * `quadrilinear`: the full 4D lookup, scalar `Table4::sample` (f64) against
//!   `simd::lanes::full::sample_scattering_x8`, and the pair (combined + single Mie at the same
//!   coordinates: two scalar lookups against `sample_scattering_pair_x8`), for f32 and f16
//!   tables, at `random` coordinates (uniform in the table) and at `coherent` ones (the
//!   camera's coordinates of consecutive pixels of the rows of a `ground-noon` frame, which
//!   is the order a frame reads in);
//! * `cuts`: the renderer's lookups in the cuts of `simd::lanes` — the camera's (mu, nu)
//!   slice (`CameraSlice::sample_x8`), the ground slab (`ScatteringSlab::sample_x8`) and a
//!   transmittance row (`LaneRow::sample_x8`) — at the same coordinates.
//!
//! `cargo bench --bench sampling -- --quick --noplot`

use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, Throughput};
use skyscatter::mapping::{self, ScatteringCoord};
use skyscatter::render::camera::{named_view, sun_direction, Camera};
use skyscatter::simd::lanes::full::{sample_scattering_pair_x8, sample_scattering_x8, GatherTexel};
use skyscatter::simd::lanes::{CameraSlice, LaneRow, ScatteringSlab};
use skyscatter::simd::mapping::{CutCoordX8, ScatteringCoordX8};
use skyscatter::tables::{Precision, ScatteringTable, Table4, TableSet};
use skyscatter::testing::{SplitMix64, TablesFixture};
use std::hint::black_box;
use std::time::Duration;
use wide::f32x8;

/// Lookups per iteration (a multiple of 8).
const N: usize = 4096;

/// The same coordinates as scalar values and as packets of 8 (rounded to f32 first, so
/// both paths read the same texels).
struct Coords {
    scalar: Vec<ScatteringCoord>,
    packets: Vec<ScatteringCoordX8>,
    cut_packets: Vec<CutCoordX8>,
}

impl Coords {
    fn new(coords: Vec<ScatteringCoord>) -> Coords {
        let round = |x: f64| x as f32 as f64;
        let scalar: Vec<ScatteringCoord> = coords
            .iter()
            .map(|c| ScatteringCoord {
                u_r: round(c.u_r),
                u_mu: round(c.u_mu),
                u_mu_s: round(c.u_mu_s),
                u_nu: round(c.u_nu),
            })
            .collect();
        let packets: Vec<ScatteringCoordX8> = scalar
            .chunks_exact(8)
            .map(|c| ScatteringCoordX8::from_lanes(&std::array::from_fn(|i| c[i])))
            .collect();
        let cut_packets = packets
            .iter()
            .map(|p| CutCoordX8 {
                u_mu: p.u_mu,
                u_mu_s: p.u_mu_s,
                u_nu: p.u_nu,
            })
            .collect();
        Coords {
            scalar,
            packets,
            cut_packets,
        }
    }
}

/// Uniform coordinates in [0, 1]⁴.
fn random_coords() -> Vec<ScatteringCoord> {
    let mut rng = SplitMix64::new(11);
    (0..N)
        .map(|_| ScatteringCoord {
            u_r: rng.unit(),
            u_mu: rng.unit(),
            u_mu_s: rng.unit(),
            u_nu: rng.unit(),
        })
        .collect()
}

/// The camera's scattering coordinates of N consecutive pixels of a 640×360 `ground-noon`
/// frame (row by row from the row above the image centre), as a frame computes them.
fn coherent_coords(tables: &TableSet, bottom_radius_km: f64) -> Vec<ScatteringCoord> {
    let view = named_view("ground-noon").unwrap();
    let (w, h) = (640, 360);
    let camera = Camera::new(&view, bottom_radius_km, w, h);
    let sun = sun_direction(&view);
    let p = camera.position;
    let r = p.length();
    let mu_s = p.dot(sun) / r;
    (0..N)
        .map(|i| {
            let (x, y) = (i % w, h / 2 - 8 + i / w);
            let ray = camera.ray(x, y);
            let mu = p.dot(ray) / r;
            let ground = mapping::ray_intersects_ground(&tables.shell, r, mu);
            let nu = ray.dot(sun);
            mapping::scattering_coord(&tables.shell, &tables.sizes, r, mu, mu_s, nu, ground)
        })
        .collect()
}

fn table4_scalar<T: GatherTexel>(
    g: &mut BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: &str,
    table: &Table4<T>,
    coords: &Coords,
) {
    g.bench_function(format!("scalar/{id}"), |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for c in black_box(&coords.scalar) {
                acc += table.sample(*c).x;
            }
            acc
        })
    });
}

fn table4_x8<T: GatherTexel>(
    g: &mut BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: &str,
    table: &Table4<T>,
    coords: &Coords,
) {
    g.bench_function(format!("x8/{id}"), |b| {
        b.iter(|| {
            let mut acc = f32x8::ZERO;
            for c in black_box(&coords.packets) {
                acc += sample_scattering_x8(table, c).x;
            }
            acc
        })
    });
}

fn sampling(c: &mut Criterion) {
    let (atm, f32_tables) = TablesFixture::earth(0.5, 2, Precision::F32).compute();
    let f16_tables = f32_tables.with_precision(Precision::F16);
    let coord_sets = [
        ("random", Coords::new(random_coords())),
        (
            "coherent",
            Coords::new(coherent_coords(&f32_tables, atm.bottom_radius_km)),
        ),
    ];

    let mut g = c.benchmark_group("quadrilinear");
    g.throughput(Throughput::Elements(N as u64));
    g.warm_up_time(Duration::from_millis(300));
    g.measurement_time(Duration::from_secs(1));
    for (order, coords) in &coord_sets {
        for (precision, tables) in [("f32", &f32_tables), ("f16", &f16_tables)] {
            let id = format!("{precision}/{order}");
            match &tables.scattering {
                ScatteringTable::F32(t) => {
                    table4_scalar(&mut g, &id, t, coords);
                    table4_x8(&mut g, &id, t, coords);
                }
                ScatteringTable::F16(t) => {
                    table4_scalar(&mut g, &id, t, coords);
                    table4_x8(&mut g, &id, t, coords);
                }
            }
            let (s, m) = (&tables.scattering, &tables.single_mie_scattering);
            g.bench_function(format!("pair_scalar/{id}"), |b| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for c in black_box(&coords.scalar) {
                        acc += s.sample(*c).x + m.sample(*c).x;
                    }
                    acc
                })
            });
            g.bench_function(format!("pair_x8/{id}"), |b| {
                b.iter(|| {
                    let mut acc = f32x8::ZERO;
                    for c in black_box(&coords.packets) {
                        let (s, m) = sample_scattering_pair_x8(s, m, c);
                        acc += s.x + m.x;
                    }
                    acc
                })
            });
        }
    }
    g.finish();

    // The cuts the packet renderer reads (f32x8 texels whatever the table precision).
    let view = named_view("ground-noon").unwrap();
    let camera = Camera::new(&view, atm.bottom_radius_km, 640, 360);
    let p = camera.position;
    let mu_s = p.dot(sun_direction(&view)) / p.length();
    let slice = CameraSlice::new(&f32_tables, p.length(), mu_s);
    let slab = ScatteringSlab::at_radius_texel(&f32_tables, 0);
    let t = f32_tables.transmittance.transmittance();
    let row = LaneRow::at(t, 0.5 / t.height as f64);

    let mut g = c.benchmark_group("cuts");
    g.throughput(Throughput::Elements(N as u64));
    g.warm_up_time(Duration::from_millis(300));
    g.measurement_time(Duration::from_secs(1));
    for (order, coords) in &coord_sets {
        g.bench_function(format!("slice_x8/{order}"), |b| {
            b.iter(|| {
                let mut acc = f32x8::ZERO;
                for c in black_box(&coords.cut_packets) {
                    let (s, m) = slice.sample_x8(c);
                    acc += s.x + m.x;
                }
                acc
            })
        });
        g.bench_function(format!("slab_x8/{order}"), |b| {
            b.iter(|| {
                let mut acc = f32x8::ZERO;
                for c in black_box(&coords.cut_packets) {
                    let (s, m) = slab.sample_x8(c);
                    acc += s.x + m.x;
                }
                acc
            })
        });
        g.bench_function(format!("linear_lanes_x8/{order}"), |b| {
            b.iter(|| {
                let mut acc = f32x8::ZERO;
                for c in black_box(&coords.cut_packets) {
                    acc += row.sample_x8(c.u_mu).x;
                }
                acc
            })
        });
    }
    g.finish();
}

criterion_group!(benches, sampling);
criterion_main!(benches);

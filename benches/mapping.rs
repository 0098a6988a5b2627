//! Mapping throughput: physical ray parameters (r, mu, mu_s, nu) → table coordinates, the
//! scalar f64 functions of `mapping` against their 8-lane f32 twins in `simd::mapping`, over
//! the same 4096 random samples inside the Earth's shell (per-element throughput).
//!
//! `cargo bench --bench mapping -- --quick --noplot`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use skyscatter::atmosphere::Atmosphere;
use skyscatter::mapping::{self, Shell, TableSizes};
use skyscatter::simd::{self, ShellX8};
use skyscatter::testing::SplitMix64;
use std::hint::black_box;
use std::time::Duration;
use wide::f32x8;

/// Samples per iteration (a multiple of 8).
const N: usize = 4096;

/// One sample: (r, mu, mu_s, nu) rounded to f32 (so both paths see the same values) and
/// whether its ray hits the ground.
#[derive(Clone, Copy)]
struct Sample {
    p: [f32; 4],
    ground: bool,
}

/// The samples of one packet of 8, as SoA lanes and a ground mask.
struct Packet {
    r: f32x8,
    mu: f32x8,
    mu_s: f32x8,
    nu: f32x8,
    ground: f32x8,
}

fn samples(shell: &Shell) -> Vec<Sample> {
    let mut rng = SplitMix64::new(7);
    (0..N)
        .map(|_| {
            let r = rng.range(shell.bottom_radius_km, shell.top_radius_km) as f32;
            let mu = rng.range(-1.0, 1.0) as f32;
            let mu_s = rng.range(-0.3, 1.0) as f32;
            let nu = rng.range(-1.0, 1.0) as f32;
            Sample {
                p: [r, mu, mu_s, nu],
                ground: mapping::ray_intersects_ground(shell, r as f64, mu as f64),
            }
        })
        .collect()
}

fn packets(samples: &[Sample]) -> Vec<Packet> {
    samples
        .chunks_exact(8)
        .map(|s| {
            let col = |k: usize| f32x8::from(std::array::from_fn::<f32, 8, _>(|i| s[i].p[k]));
            Packet {
                r: col(0),
                mu: col(1),
                mu_s: col(2),
                nu: col(3),
                ground: simd::mask_from_bools(std::array::from_fn(|i| s[i].ground)),
            }
        })
        .collect()
}

fn mapping_throughput(c: &mut Criterion) {
    let atm = Atmosphere::preset("earth").unwrap().rgb();
    let shell = Shell::of(&atm);
    let sizes = TableSizes::default();
    let shell_x8 = ShellX8::new(&shell);
    let samples = samples(&shell);
    let packets = packets(&samples);

    let mut g = c.benchmark_group("mapping");
    g.throughput(Throughput::Elements(N as u64));
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));

    g.bench_function("scattering_coord/scalar", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for s in black_box(&samples) {
                let [r, mu, mu_s, nu] = s.p.map(f64::from);
                let c = mapping::scattering_coord(&shell, &sizes, r, mu, mu_s, nu, s.ground);
                acc += c.u_r + c.u_mu + c.u_mu_s + c.u_nu;
            }
            acc
        })
    });
    g.bench_function("scattering_coord/x8", |b| {
        b.iter(|| {
            let mut acc = f32x8::ZERO;
            for p in black_box(&packets) {
                let c =
                    simd::scattering_coord_x8(&shell_x8, &sizes, p.r, p.mu, p.mu_s, p.nu, p.ground);
                acc += c.u_r + c.u_mu + c.u_mu_s + c.u_nu;
            }
            acc
        })
    });
    g.bench_function("transmittance_uv/scalar", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for s in black_box(&samples) {
                let (u, v) =
                    mapping::transmittance_uv(&shell, &sizes, s.p[0] as f64, s.p[1] as f64);
                acc += u + v;
            }
            acc
        })
    });
    g.bench_function("transmittance_uv/x8", |b| {
        b.iter(|| {
            let mut acc = f32x8::ZERO;
            for p in black_box(&packets) {
                let (u, v) = simd::transmittance_uv_x8(&shell_x8, &sizes, p.r, p.mu);
                acc += u + v;
            }
            acc
        })
    });
    g.finish();
}

criterion_group!(benches, mapping_throughput);
criterion_main!(benches);

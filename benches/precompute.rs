//! Precomputation per stage at reduced table sizes (¼ of the default on every axis), so that
//! `cargo bench --bench precompute` stays within a minute. Stages of order 2.

use criterion::{criterion_group, criterion_main, Criterion};
use skyscatter::atmosphere::Atmosphere;
use skyscatter::integrate::{TransmittanceLookup, DENSITY_QUADRATURE};
use skyscatter::mapping::{Shell, TableSizes};
use skyscatter::precompute::{
    compute_direct_irradiance, compute_indirect_irradiance, compute_multiple_scattering,
    compute_scattering_density, compute_single_scattering, compute_transmittance,
};
use skyscatter::tables::Table4;
use std::hint::black_box;

fn stages(c: &mut Criterion) {
    let atm = Atmosphere::preset("earth").unwrap().rgb();
    let shell = Shell::of(&atm);
    let sizes = TableSizes::default().scaled(0.25);
    let transmittance = compute_transmittance(&atm, &shell, &sizes);
    let lut = TransmittanceLookup {
        shell,
        sizes,
        table: &transmittance,
    };
    let direct = compute_direct_irradiance(&atm, &lut);
    let (rayleigh, mie) = compute_single_scattering(&atm, &lut);
    let zero: Table4<f32> = Table4::zeros(&sizes);
    let order_2_density = || {
        compute_scattering_density(
            &atm,
            &lut,
            DENSITY_QUADRATURE,
            2,
            &rayleigh,
            &mie,
            &zero,
            &direct,
        )
    };
    let density = order_2_density();

    let mut g = c.benchmark_group("precompute_quarter_size");
    g.sample_size(10);
    g.bench_function("transmittance", |b| {
        b.iter(|| black_box(compute_transmittance(&atm, &shell, &sizes)))
    });
    g.bench_function("direct_irradiance", |b| {
        b.iter(|| black_box(compute_direct_irradiance(&atm, &lut)))
    });
    g.bench_function("single_scattering", |b| {
        b.iter(|| black_box(compute_single_scattering(&atm, &lut)))
    });
    g.bench_function("scattering_density", |b| {
        b.iter(|| black_box(order_2_density()))
    });
    g.bench_function("indirect_irradiance", |b| {
        b.iter(|| {
            black_box(compute_indirect_irradiance(
                &atm, &lut, 1, &rayleigh, &mie, &zero,
            ))
        })
    });
    g.bench_function("multiple_scattering", |b| {
        b.iter(|| black_box(compute_multiple_scattering(&atm, &lut, &density)))
    });
    g.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);

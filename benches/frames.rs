//! Whole frames: one 640×360 display frame (shading and tone mapping, all cores) per named
//! view through `render::frame::render_display_only` (the viewer's frame) with
//! `FrameOptions::default()` (tile classification, 8-lane packets), and the scalar path
//! (`simd: false`) for `ground-noon`.
//! Tables at the default sizes with 2 scattering orders, f16, computed once per run.
//!
//! `cargo bench --bench frames -- --quick --noplot`

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode, Throughput};
use skyscatter::render::camera::{sun_direction, Camera, Projection, View, NAMED_VIEWS};
use skyscatter::render::frame::{render_display_only, FrameOptions};
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::ToneMapping;
use skyscatter::tables::Precision;
use skyscatter::testing::TablesFixture;
use std::hint::black_box;
use std::time::Duration;

const WIDTH: usize = 640;
const HEIGHT: usize = 360;

fn frames(c: &mut Criterion) {
    let (atm, tables) = TablesFixture::earth(1.0, 2, Precision::F16).compute();
    let scene = Scene::new(&tables, &atm);
    let tone = ToneMapping::default();
    let mut out = vec![0u32; WIDTH * HEIGHT];
    let mut frame = |view: &View, options: FrameOptions| {
        let camera = Camera::new(view, atm.bottom_radius_km, WIDTH, HEIGHT);
        let sun = sun_direction(view);
        render_display_only(
            &scene,
            black_box(&camera),
            sun,
            Projection::Perspective,
            &tone,
            options,
            &mut out,
        );
        black_box(out[WIDTH * HEIGHT / 2])
    };

    let mut g = c.benchmark_group("frame_640x360");
    g.throughput(Throughput::Elements((WIDTH * HEIGHT) as u64));
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    for (name, view) in NAMED_VIEWS {
        g.bench_function(*name, |b| b.iter(|| frame(view, FrameOptions::default())));
    }
    // The scalar oracle is an order of magnitude slower: one frame per sample.
    g.sampling_mode(SamplingMode::Flat);
    let noon = NAMED_VIEWS
        .iter()
        .find(|(n, _)| *n == "ground-noon")
        .unwrap();
    let scalar = FrameOptions {
        simd: false,
        ..FrameOptions::default()
    };
    g.bench_function("ground-noon/scalar", |b| b.iter(|| frame(&noon.1, scalar)));
    g.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);

//! `skyscatter render`: one named view to a PNG (tone-mapped), HDR or EXR (linear) file.
//! Uses the scalar shading path (the oracle of the coming SIMD renderer).

use super::{tables_arg, Failure, TableArgs};
use rayon::prelude::*;
use skyscatter::render::camera::{named_view, sun_direction, Camera, NAMED_VIEWS};
use skyscatter::render::output::{write_image, ImageFormat, LinearImage, MAX_IMAGE_SIDE};
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::{white_balance_from_white_point, ToneCurve, ToneMapping};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub tables: TableArgs,
    /// Named view: ground-noon, ground-sunset, twilight, airliner, low-orbit, space, far-space.
    #[arg(long, default_value = "ground-noon")]
    pub view: String,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    pub size: String,
    /// Output file: .png (8-bit sRGB, tone-mapped), .hdr or .exr (linear radiance).
    #[arg(long)]
    pub out: PathBuf,
    /// Exposure (multiplies radiance before the tone curve).
    #[arg(long, default_value_t = 10.0)]
    pub exposure: f32,
    /// Tone curve: exponential, aces, clamp.
    #[arg(long, default_value = "exponential")]
    pub tone: ToneCurve,
}

fn parse_size(s: &str) -> Result<(usize, usize), Failure> {
    let bad = || {
        Failure::input(format!(
            "--size must be WIDTHxHEIGHT (e.g. 1280x720), got '{s}'"
        ))
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (usize, usize) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(Failure::input(format!(
            "--size {w}x{h}: each side must be 1 to {MAX_IMAGE_SIDE} pixels"
        )));
    }
    Ok((w, h))
}

pub fn run(args: &RenderArgs) -> Result<(), Failure> {
    let view = named_view(&args.view).ok_or_else(|| {
        let names: Vec<&str> = NAMED_VIEWS.iter().map(|(n, _)| *n).collect();
        Failure::input(format!(
            "unknown view '{}' (known: {})",
            args.view,
            names.join(", ")
        ))
    })?;
    let (width, height) = parse_size(&args.size)?;
    ImageFormat::from_path(&args.out).map_err(Failure::input)?;
    if !(args.exposure.is_finite() && args.exposure > 0.0) {
        return Err(Failure::input(format!(
            "--exposure must be positive, got {}",
            args.exposure
        )));
    }
    let atm = tables_arg::atmosphere(&args.tables)?.rgb();
    let tables = tables_arg::load(&args.tables, &atm)?;
    let scene = Scene {
        tables: &tables,
        atmosphere: &atm,
    };
    let camera = Camera::new(&view, atm.bottom_radius_km, width, height);
    let sun = sun_direction(&view);
    let mut image = LinearImage::new(width, height);
    image
        .rgb
        .par_chunks_mut(width * 3)
        .enumerate()
        .for_each(|(y, row)| {
            for x in 0..width {
                let l = scene.radiance(camera.position, camera.ray(x, y), sun);
                row[x * 3..x * 3 + 3].copy_from_slice(&l.as_vec3().to_array());
            }
        });
    let tone = ToneMapping {
        exposure: args.exposure,
        // The sun's own colour is white.
        white_balance: white_balance_from_white_point(atm.solar_irradiance.as_vec3().to_array()),
        curve: args.tone,
    };
    write_image(&args.out, &image, &tone).map_err(Failure::other)
}

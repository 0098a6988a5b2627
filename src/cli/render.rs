//! `skyscatter render`: one named view to a PNG (tone-mapped), HDR or EXR (linear) file.
//! Uses the scalar shading path (the oracle of the coming SIMD renderer); `--bands N > 3`
//! shades every pixel with each triplet's tables and writes absolute linear sRGB.

use super::setting_arg::{self, SettingArgs};
use super::view_arg::ViewSizeArgs;
use super::{tables_arg, Failure, TableArgs};
use skyscatter::render::camera::{sun_direction, Camera, Projection, View};
use skyscatter::render::frame::FrameOptions;
use skyscatter::render::method::Renderer;
use skyscatter::render::output::{write_image, ImageFormat, LinearImage};
use skyscatter::spectral::shade::render_linear_spectral;
use skyscatter::spectral::{luminance_atmosphere, SpectralMode, SpectralScene};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub tables: TableArgs,
    #[command(flatten)]
    pub setting: SettingArgs,
    #[command(flatten)]
    pub view_size: ViewSizeArgs,
    /// Output file: .png (8-bit sRGB, tone-mapped), .hdr or .exr (linear radiance).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub tone: super::ToneArgs,
    /// `equirect` bakes a latitude-longitude environment map around the camera position.
    #[arg(long, value_enum, default_value = "perspective")]
    pub projection: Projection,
    /// Override the view's altitude above the ground, km (below 1 mm is clamped to 1 mm).
    #[arg(long, allow_negative_numbers = true)]
    pub altitude_km: Option<f64>,
    /// Override the view zenith angle, degrees.
    #[arg(long, allow_negative_numbers = true)]
    pub view_zenith: Option<f64>,
    /// Override the view azimuth, degrees.
    #[arg(long, allow_negative_numbers = true)]
    pub view_azimuth: Option<f64>,
    /// Override the sun zenith angle, degrees (> 90: below the horizon).
    #[arg(long, allow_negative_numbers = true)]
    pub sun_zenith: Option<f64>,
    /// Override the sun azimuth, degrees.
    #[arg(long, allow_negative_numbers = true)]
    pub sun_azimuth: Option<f64>,
    /// Override the vertical field of view, degrees, in (0, 179].
    #[arg(long, allow_negative_numbers = true)]
    pub fov: Option<f64>,
}

/// The named view with the command line's overrides, checked.
fn view_with_overrides(args: &RenderArgs, mut view: View) -> Result<View, Failure> {
    let finite = |name: &str, v: Option<f64>| match v {
        Some(x) if !x.is_finite() => Err(Failure::input(format!(
            "--{name} must be a finite number, got {x}"
        ))),
        _ => Ok(v),
    };
    if let Some(a) = finite("altitude-km", args.altitude_km)? {
        if a > 1e9 {
            return Err(Failure::input(format!(
                "--altitude-km {a} is beyond 1e9 km"
            )));
        }
        view.altitude_km = a.max(1e-6);
    }
    if let Some(v) = finite("view-zenith", args.view_zenith)? {
        view.view_zenith_deg = v;
    }
    if let Some(v) = finite("view-azimuth", args.view_azimuth)? {
        view.view_azimuth_deg = v;
    }
    if let Some(v) = finite("sun-zenith", args.sun_zenith)? {
        view.sun_zenith_deg = v;
    }
    if let Some(v) = finite("sun-azimuth", args.sun_azimuth)? {
        view.sun_azimuth_deg = v;
    }
    if let Some(f) = finite("fov", args.fov)? {
        if !(f > 0.0 && f <= 179.0) {
            return Err(Failure::input(format!(
                "--fov must lie in (0, 179] degrees, got {f}"
            )));
        }
        view.fov_deg = f;
    }
    Ok(view)
}

pub fn run(args: &RenderArgs) -> Result<(), Failure> {
    let view = view_with_overrides(args, args.view_size.named_view()?)?;
    let (width, height) = args.view_size.size()?;
    ImageFormat::from_path(&args.out).map_err(Failure::input)?;
    super::out_path::check_writable(&args.out)?;
    let (targs, setting) = setting_arg::resolve(&args.tables, &args.setting.setting)?;
    let mode = tables_arg::mode(&targs)?;
    if let SpectralMode::Bands(_) = mode {
        return render_spectral(args, &view, (width, height), mode);
    }
    let atm = tables_arg::shading_atmosphere(&targs)?;
    let tone = args
        .tone
        .tone_mapping(&atm, mode, args.view_size.view_exposure())?;
    let tables = tables_arg::load(&targs, &atm)?;
    let scene = setting_arg::setting_scene(&targs, &tables, &atm, &setting)?;
    let camera = Camera::new(&view, atm.bottom_radius_km, width, height);
    let sun = sun_direction(&view);
    let mut image = LinearImage::new(width, height);
    Renderer::new(&scene, setting.frame)
        .frame(&camera, sun, args.projection, FrameOptions::default())
        .render_linear(&mut image);
    write_image(&args.out, &image, &tone).map_err(Failure::other)
}

/// `render --bands N` (N > 3, no `--luminance`): every pixel shaded with each triplet's tables
/// ([`SpectralScene::radiance_srgb`]), absolute linear sRGB; the tone mapping white-balances
/// to the sun's sRGB in the same band quadrature.
fn render_spectral(
    args: &RenderArgs,
    view: &View,
    (width, height): (usize, usize),
    mode: SpectralMode,
) -> Result<(), Failure> {
    let spectral = tables_arg::atmosphere(&args.tables)?;
    let sun_atm = luminance_atmosphere(&spectral, &mode.bands());
    let tone = args
        .tone
        .tone_mapping(&sun_atm, mode, args.view_size.view_exposure())?;
    let (tables, atmospheres) = tables_arg::load_spectral(&args.tables)?;
    let scene = SpectralScene::new(&tables, &atmospheres);
    let camera = Camera::new(view, spectral.bottom_radius_km, width, height);
    let sun = sun_direction(view);
    let mut image = LinearImage::new(width, height);
    render_linear_spectral(&scene, &camera, sun, args.projection, &mut image);
    write_image(&args.out, &image, &tone).map_err(Failure::other)
}

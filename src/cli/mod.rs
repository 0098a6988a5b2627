//! Subcommands of the `skyscatter` binary. Errors are reported plainly on stderr; exit code 2
//! for bad input, 1 for other failures (never Rust's panic code 101).

mod bench;
mod bench_edit;
mod exposure;
mod live;
mod malloc_tuning;
mod out_path;
mod overlay;
mod probe;
mod render;
mod report;
mod setting_arg;
mod tables_arg;
mod view_arg;
mod viewer;

use clap::{Parser, Subcommand};
use skyscatter::atmosphere::{scene::atmosphere_from_arg, Scene};
use skyscatter::precompute::Orders;
use skyscatter::tables::Precision;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "skyscatter",
    version,
    about = "Physically based planetary atmospheres on the CPU (Bruneton & Neyret precomputed scattering)"
)]
struct Cli {
    /// Without a subcommand, the interactive viewer starts with its defaults.
    #[command(subcommand)]
    command: Option<Command>,
}

/// Options shared by every command that needs tables.
#[derive(clap::Args, Clone, Debug)]
pub struct TableArgs {
    /// Atmosphere: a preset name (earth, mars, dense-haze) or a scene file ending in .toml.
    #[arg(long, default_value = "earth")]
    pub atmosphere: String,
    /// Scattering orders: a number, or `auto` (until an order adds < 0.1 %).
    #[arg(long, default_value = "4")]
    pub orders: Orders,
    /// Precision of the 4D scattering tables (f16 halves their memory; the renderer reads
    /// them into f32 lanes either way, so frames cost the same).
    #[arg(long, default_value = "f16")]
    pub precision: Precision,
    /// Multiply every table size by this factor (1 = 256×64, 32×64×64×12, 256×16).
    #[arg(long, default_value_t = 1.0)]
    pub size_scale: f64,
    /// The scattering-density sphere rule: `midpoint-N` (N rows of equal angle, 2N
    /// azimuths; Bruneton's midpoint-16) or `split-G-S-A` (Gauss–Legendre rows in cos θ, G
    /// below and S above the local horizon, A azimuths; split-4-12-32 costs what midpoint-16
    /// does).
    #[arg(long, default_value = "split-4-12-32")]
    pub density_rule: skyscatter::integrate::DensityQuadrature,
    /// Load the tables from this file instead of the cache.
    #[arg(long)]
    pub tables: Option<PathBuf>,
    /// Wavelength bands: 3 = the RGB mode (680, 550, 440 nm; frames shown through a colour
    /// matrix fitted to the atmosphere's spectra, probe prints the samples); N > 3 = N equal-width bands
    /// over 360-830 nm, precomputed 3 at a time (render's slow spectral path, unless
    /// --luminance folds them).
    #[arg(long)]
    pub bands: Option<usize>,
    /// Precomputed luminance: fold the bands (15 unless --bands says otherwise) into one
    /// table set holding linear sRGB (transmittance at 680, 550, 440 nm).
    #[arg(long)]
    pub luminance: bool,
}

/// Options of everything that shows radiance to a person: exposure and tone curve. White
/// balance is fixed: the sun's own colour is white.
#[derive(clap::Args, Clone, Debug)]
pub struct ToneArgs {
    /// Exposure (multiplies radiance before the tone curve); default: the view's own (10 by
    /// day, 400 at twilight, 4 from space).
    #[arg(long, allow_negative_numbers = true)]
    pub exposure: Option<f32>,
    /// Tone curve: exponential, aces, clamp.
    #[arg(long, default_value = "exponential")]
    pub tone: skyscatter::render::tonemap::ToneCurve,
}

impl ToneArgs {
    /// `--exposure`, or `view_exposure` if it is not given; an error unless positive.
    pub fn exposure_or(&self, view_exposure: f32) -> Result<f32, Failure> {
        let exposure = self.exposure.unwrap_or(view_exposure);
        if !(exposure.is_finite() && exposure > 0.0) {
            return Err(Failure::input(format!(
                "--exposure must be positive, got {exposure}"
            )));
        }
        Ok(exposure)
    }

    /// The tone mapping for `atmosphere` shaded in `mode` at `--exposure` (or `view_exposure`
    /// if it is not given), after checking the exposure is a positive number. The white point is the atmosphere's `solar_irradiance` (the sun at the
    /// three bands, or the sun's linear sRGB in the sRGB modes); the exposure is scaled by
    /// [`SpectralMode::exposure_scale`](skyscatter::spectral::SpectralMode::exposure_scale).
    pub fn tone_mapping(
        &self,
        atmosphere: &skyscatter::atmosphere::BandAtmosphere,
        mode: skyscatter::spectral::SpectralMode,
        view_exposure: f32,
    ) -> Result<skyscatter::render::tonemap::ToneMapping, Failure> {
        use skyscatter::render::tonemap::{white_balance_from_white_point, ToneMapping};
        let exposure = self.exposure_or(view_exposure)?;
        Ok(ToneMapping {
            exposure: (f64::from(exposure) * mode.exposure_scale()) as f32,
            white_balance: white_balance_from_white_point(
                atmosphere.solar_irradiance.as_vec3().to_array(),
            ),
            curve: self.tone,
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Print a preset atmosphere as a TOML scene file (a starting point for your own).
    Atmosphere {
        /// Preset name: earth, mars, dense-haze.
        name: String,
        /// Print all 48 spectral samples (360–830 nm) instead of the three RGB bands.
        #[arg(long)]
        spectral: bool,
    },
    /// Precompute the tables, write them to a file and print the time of each stage.
    Precompute {
        #[command(flatten)]
        tables: TableArgs,
        /// Output table file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Evaluate the physics for rays read as CSV (`r_km,mu,mu_s,nu`) on stdin; CSV on stdout.
    Probe {
        #[command(flatten)]
        tables: TableArgs,
        /// `direct` integrates transmittance and single scattering without tables;
        /// `reference` adds the path-traced sky radiance and its standard error.
        #[arg(long, default_value = "tables")]
        method: probe::Method,
        #[command(flatten)]
        reference: probe::ReferenceArgs,
    },
    /// Render a named view to a PNG, HDR or EXR file (scalar path).
    Render(render::RenderArgs),
    /// Frame times of the named views, one JSON object per line.
    Bench(bench::BenchArgs),
    /// The interactive viewer (the default when no subcommand is given).
    View(viewer::ViewArgs),
    /// Error against run time of the real-time settings, measured against the path tracer:
    /// DIR/report.md, report.csv, reference.csv, error_vs_time.png.
    Report(report::ReportArgs),
}

/// A failure with the exit code it deserves.
pub struct Failure {
    pub code: i32,
    pub message: String,
}

impl Failure {
    pub fn input(message: impl std::fmt::Display) -> Failure {
        Failure {
            code: 2,
            message: message.to_string(),
        }
    }
    pub fn other(message: impl std::fmt::Display) -> Failure {
        Failure {
            code: 1,
            message: message.to_string(),
        }
    }
}

pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    if matches!(cli.command, None | Some(Command::View(_))) {
        malloc_tuning::fix_mmap_threshold();
    }
    let result = match cli.command {
        None => viewer::run(&viewer::ViewArgs::defaults()),
        Some(Command::View(args)) => viewer::run(&args),
        Some(Command::Atmosphere { name, spectral }) => print_atmosphere(&name, spectral),
        Some(Command::Precompute { tables, out }) => tables_arg::precompute_command(&tables, &out),
        Some(Command::Probe {
            tables,
            method,
            reference,
        }) => probe::run(&tables, method, reference),
        Some(Command::Render(args)) => render::run(&args),
        Some(Command::Bench(args)) => bench::run(&args),
        Some(Command::Report(args)) => report::run(&args),
    };
    match result {
        Ok(()) => 0,
        Err(f) => {
            eprintln!("skyscatter: {}", f.message);
            f.code
        }
    }
}

fn print_atmosphere(name: &str, spectral: bool) -> Result<(), Failure> {
    let mut atmosphere = atmosphere_from_arg(name).map_err(Failure::input)?;
    if !spectral {
        atmosphere = rgb_only(&atmosphere);
    }
    print!("{}", Scene { atmosphere }.to_toml());
    Ok(())
}

/// The atmosphere reduced to its three RGB-mode samples (680, 550, 440 nm), listed in
/// increasing wavelength as the file format requires.
fn rgb_only(a: &skyscatter::atmosphere::Atmosphere) -> skyscatter::atmosphere::Atmosphere {
    use skyscatter::atmosphere::spectra::interpolate;
    let wavelengths = [440.0, 550.0, 680.0];
    let s = &a.spectrum;
    let at = |v: &[f64]| -> Vec<f64> {
        wavelengths
            .iter()
            .map(|w| interpolate(&s.wavelengths_nm, v, *w))
            .collect()
    };
    let mut out = a.clone();
    out.spectrum = skyscatter::atmosphere::SpectralCoefficients {
        wavelengths_nm: wavelengths.to_vec(),
        solar_irradiance_w_m2_nm: at(&s.solar_irradiance_w_m2_nm),
        rayleigh_scattering_per_m: at(&s.rayleigh_scattering_per_m),
        mie_scattering_per_m: at(&s.mie_scattering_per_m),
        mie_extinction_per_m: at(&s.mie_extinction_per_m),
        absorption_extinction_per_m: at(&s.absorption_extinction_per_m),
        ground_albedo: at(&s.ground_albedo),
    };
    out
}

//! `skyscatter render`: a named view to a PNG (tone-mapped), HDR or EXR file (absolute linear
//! Rec. 709 in cd/m², described in the file's header), or one file per sun position of a
//! sequence (`--sun-zenith START:END:STEP`, `--sun-azimuth` likewise) with the tables loaded
//! once. `--projection equirect` bakes environment maps ([`skyscatter::render::environment`]:
//! the sun disc integrated over its pixels, the lower hemisphere as asked). `--bands N > 3`
//! shades every pixel with each triplet's tables.

use super::view_arg::ViewSizeArgs;
use super::{tables_arg, Failure, TableArgs};
use indicatif::{ProgressBar, ProgressStyle};
use skyscatter::render::camera::{sun_direction, Camera, Projection, View};
use skyscatter::render::environment::{
    apply_lower_hemisphere, resolve_sun_disc, scale_channels, LowerHemisphere, SceneShading,
};
use skyscatter::render::frame::render_linear;
use skyscatter::render::output::{
    write_image_with, Durability, ImageFormat, ImageMetadata, LinearImage,
};
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::ToneMapping;
use skyscatter::spectral::shade::render_linear_spectral;
use skyscatter::spectral::{luminance_atmosphere, SpectralMode, SpectralScene};
use std::path::{Path, PathBuf};

/// Most images one `render` writes (a sequence's sun positions).
const MAX_SEQUENCE: usize = 100_000;

#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub tables: TableArgs,
    #[command(flatten)]
    pub view_size: ViewSizeArgs,
    /// Output file: .png (8-bit sRGB, tone-mapped), .hdr or .exr (absolute linear Rec. 709,
    /// cd/m²). A sequence writes OUT_0000.exr, OUT_0001.exr, … for --out OUT.exr.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub tone: super::ToneArgs,
    /// `equirect` bakes a latitude-longitude environment map around the camera position
    /// (centre column azimuth 0, azimuth growing to the left, zenith at the top).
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
    /// Override the sun zenith angle, degrees (> 90: below the horizon); START:END:STEP
    /// renders one image per value START, START+STEP, … up to END.
    #[arg(long, allow_hyphen_values = true)]
    pub sun_zenith: Option<String>,
    /// Override the sun azimuth, degrees (0 along +x, 90 along +y); START:END:STEP as for
    /// --sun-zenith (with both, every pair, the azimuth varying fastest).
    #[arg(long, allow_hyphen_values = true)]
    pub sun_azimuth: Option<String>,
    /// Override the vertical field of view, degrees, in (0, 179].
    #[arg(long, allow_negative_numbers = true)]
    pub fov: Option<f64>,
    /// With --projection equirect, what the map shows below the horizontal: `ground` (the
    /// planet as rendered), `black`, or R,G,B (linear Rec. 709 in cd/m², the unit of .exr and
    /// .hdr files).
    #[arg(long, default_value = "ground")]
    pub lower_hemisphere: String,
}

/// `--name` as a finite number, if given.
fn finite(name: &str, v: Option<f64>) -> Result<Option<f64>, Failure> {
    match v {
        Some(x) if !x.is_finite() => Err(Failure::input(format!(
            "--{name} must be a finite number, got {x}"
        ))),
        _ => Ok(v),
    }
}

/// The named view with the command line's overrides but the sun's, checked.
fn view_with_overrides(args: &RenderArgs, mut view: View) -> Result<View, Failure> {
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

/// The angles of `--name VALUE`: one finite number, or `START:END:STEP` for START + i·STEP,
/// i = 0, 1, … while it does not pass END (STEP ≠ 0, pointing from START to END; END itself
/// is included when it lies within 1e-9 steps of a value); `default` without the option.
pub fn parse_angles(name: &str, value: Option<&str>, default: f64) -> Result<Vec<f64>, Failure> {
    let Some(text) = value else {
        return Ok(vec![default]);
    };
    let malformed = || {
        Failure::input(format!(
            "--{name} must be a number of degrees or START:END:STEP, got '{text}'"
        ))
    };
    let number = |s: &str| -> Result<f64, Failure> {
        let x: f64 = s.trim().parse().map_err(|_| malformed())?;
        finite(name, Some(x)).map(|_| x)
    };
    let parts: Vec<&str> = text.split(':').collect();
    let (start, end, step) = match parts[..] {
        [one] => return Ok(vec![number(one)?]),
        [a, b, c] => (number(a)?, number(b)?, number(c)?),
        _ => return Err(malformed()),
    };
    let steps = (end - start) / step;
    if step == 0.0 || steps < 0.0 || !steps.is_finite() {
        return Err(Failure::input(format!(
            "--{name} {text}: STEP must be non-zero and lead from START to END"
        )));
    }
    let count = (steps + 1e-9).floor() + 1.0;
    if count > MAX_SEQUENCE as f64 {
        return Err(Failure::input(format!(
            "--{name} {text} has {count} values, more than {MAX_SEQUENCE}"
        )));
    }
    Ok((0..count as usize)
        .map(|i| start + i as f64 * step)
        .collect())
}

/// `--lower-hemisphere`: `ground`, `black` or `R,G,B` (finite, ≥ 0).
fn parse_lower_hemisphere(text: &str) -> Result<LowerHemisphere, Failure> {
    match text.trim() {
        "ground" => return Ok(LowerHemisphere::Ground),
        "black" => return Ok(LowerHemisphere::Black),
        _ => {}
    }
    let bad = || {
        Failure::input(format!(
            "--lower-hemisphere must be ground, black or R,G,B (linear Rec. 709, cd/m², each \
             ≥ 0), got '{text}'"
        ))
    };
    let values: Vec<f32> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    match values[..] {
        [r, g, b] if [r, g, b].iter().all(|v| v.is_finite() && *v >= 0.0) => {
            Ok(LowerHemisphere::Colour([r, g, b]))
        }
        _ => Err(bad()),
    }
}

/// `OUT` with `_NNNN` (`digits` wide) before its extension: the file of image `index` of a
/// sequence.
fn sequence_path(out: &Path, index: usize, digits: usize) -> PathBuf {
    super::out_path::with_stem_suffix(out, &format!("_{index:0digits$}"))
}

/// One image to write: the view (with its sun) and the file.
struct Job {
    view: View,
    path: PathBuf,
}

/// The shading of a command: the three-channel tables' scene, or the N-band triplets'.
enum Shader<'a> {
    Tables(&'a Scene<'a>),
    Bands(&'a SpectralScene<'a>),
}

impl Shader<'_> {
    /// The image of `camera` with the sun towards `sun` in `projection`, its sun disc
    /// integrated over its pixels for an environment map.
    fn render(&self, camera: &Camera, sun: glam::DVec3, projection: Projection) -> LinearImage {
        let mut image = LinearImage::new(camera.width, camera.height);
        match self {
            Shader::Tables(scene) => {
                render_linear(scene, camera, sun, projection, &mut image);
                if projection == Projection::Equirect {
                    let shading = SceneShading::new(scene, camera.position, sun);
                    resolve_sun_disc(&shading, camera, sun, &mut image);
                }
            }
            Shader::Bands(scene) => {
                render_linear_spectral(scene, camera, sun, projection, &mut image);
                if projection == Projection::Equirect {
                    resolve_sun_disc(*scene, camera, sun, &mut image);
                }
            }
        }
        image
    }
}

/// How images become files: the tone mapping (PNG), the factors from the shaded values to
/// absolute linear Rec. 709 in cd/m² (HDR, EXR) and what the files say about themselves.
struct Output {
    format: ImageFormat,
    tone: ToneMapping,
    to_rec709: [f32; 3],
    lower: LowerHemisphere,
    mode_text: String,
}

impl Output {
    /// Writes `image` (as shaded) for `job`.
    fn write(
        &self,
        args: &RenderArgs,
        job: &Job,
        mut image: LinearImage,
        durability: Durability,
    ) -> Result<(), Failure> {
        let linear = self.format != ImageFormat::Png;
        let lower = match self.lower {
            // PNG files are tone-mapped from the shaded values, so the colour goes back to them.
            LowerHemisphere::Colour(c) if !linear => {
                LowerHemisphere::Colour(std::array::from_fn(|i| c[i] / self.to_rec709[i]))
            }
            other => other,
        };
        if linear {
            scale_channels(&mut image, self.to_rec709);
        }
        apply_lower_hemisphere(&mut image, lower);
        let metadata = ImageMetadata {
            rec709_cd_per_m2: linear,
            lat_long: args.projection == Projection::Equirect,
            comments: Some(self.comments(args, &job.view)),
        };
        write_image_with(&job.path, &image, &self.tone, &metadata, durability)
            .map_err(Failure::other)
    }

    /// What the file holds, in words (the EXR `comments`, the HDR header).
    fn comments(&self, args: &RenderArgs, view: &View) -> String {
        let geometry = match args.projection {
            Projection::Equirect => "latitude-longitude map: the centre column looks along \
                azimuth 0 (+x), the azimuth grows to the left (counter-clockwise seen from \
                above, +y a quarter of the width left of the centre), the top row is the \
                zenith (+z up)"
                .to_string(),
            Projection::Perspective => format!(
                "perspective frame: view zenith {} deg, azimuth {} deg, vertical fov {} deg",
                view.view_zenith_deg, view.view_azimuth_deg, view.fov_deg
            ),
        };
        format!(
            "skyscatter render --view {} ({}): absolute linear Rec. 709 (sRGB primaries, D65 \
             white); Y = 0.2126 R + 0.7152 G + 0.0722 B is the luminance in cd/m^2.\n{geometry}; \
             sun at zenith {} deg, azimuth {} deg (azimuth 0 along +x, 90 along +y); camera \
             {} km above the ground.",
            args.view_size.view,
            self.mode_text,
            view.sun_zenith_deg,
            view.sun_azimuth_deg,
            view.altitude_km
        )
    }
}

pub fn run(args: &RenderArgs) -> Result<(), Failure> {
    let view = view_with_overrides(args, args.view_size.named_view()?)?;
    let zeniths = parse_angles(
        "sun-zenith",
        args.sun_zenith.as_deref(),
        view.sun_zenith_deg,
    )?;
    let azimuths = parse_angles(
        "sun-azimuth",
        args.sun_azimuth.as_deref(),
        view.sun_azimuth_deg,
    )?;
    let count = zeniths.len() * azimuths.len();
    if count > MAX_SEQUENCE {
        return Err(Failure::input(format!(
            "--sun-zenith and --sun-azimuth make {count} images, more than {MAX_SEQUENCE}"
        )));
    }
    let (width, height) = args.view_size.size()?;
    let format = ImageFormat::from_path(&args.out).map_err(Failure::input)?;
    let lower = parse_lower_hemisphere(&args.lower_hemisphere)?;
    if lower != LowerHemisphere::Ground && args.projection != Projection::Equirect {
        return Err(Failure::input(
            "--lower-hemisphere applies to --projection equirect only",
        ));
    }
    let digits = (count - 1).max(1).to_string().len().max(4);
    let jobs: Vec<Job> = zeniths
        .iter()
        .flat_map(|z| azimuths.iter().map(move |a| (*z, *a)))
        .enumerate()
        .map(|(i, (z, a))| Job {
            view: View {
                sun_zenith_deg: z,
                sun_azimuth_deg: a,
                ..view
            },
            path: if count == 1 {
                args.out.clone()
            } else {
                sequence_path(&args.out, i, digits)
            },
        })
        .collect();
    super::out_path::check_writable(&jobs[0].path)?;

    let mode = tables_arg::mode(&args.tables)?;
    let exposure = args.view_size.view_exposure();
    let mut output = Output {
        format,
        tone: ToneMapping::default(),
        to_rec709: [1.0; 3],
        lower,
        mode_text: match mode {
            SpectralMode::Rgb => {
                "RGB tables at 680, 550, 440 nm through the colour matrices".to_string()
            }
            SpectralMode::Luminance(n) => format!("precomputed luminance of {n} bands"),
            SpectralMode::Bands(n) => format!("{n} bands"),
        },
    };
    if let SpectralMode::Bands(_) = mode {
        let spectral = tables_arg::atmosphere(&args.tables)?;
        let sun_atm = luminance_atmosphere(&spectral, &mode.bands());
        output.tone = args.tone.tone_mapping(&sun_atm, mode, exposure)?;
        let (tables, atmospheres) = tables_arg::load_spectral(&args.tables)?;
        let scene = SpectralScene::new(&tables, &atmospheres);
        return render_jobs(
            args,
            &jobs,
            (width, height),
            &Shader::Bands(&scene),
            &output,
        );
    }
    let atm = tables_arg::shading_atmosphere(&args.tables)?;
    output.tone = args.tone.tone_mapping(&atm, mode, exposure)?;
    if mode == SpectralMode::Rgb {
        // The viewer's colour (`report::rgb_mode_display_factors`): sRGB_c = (K·L)_c · sun_c / E_c.
        let factors =
            skyscatter::report::rgb_mode_display_factors(&tables_arg::atmosphere(&args.tables)?);
        output.to_rec709 = factors.as_vec3().to_array();
    }
    let tables = tables_arg::load(&args.tables, &atm)?;
    let scene = tables_arg::display_scene(&args.tables, &tables, &atm)?;
    render_jobs(
        args,
        &jobs,
        (width, height),
        &Shader::Tables(&scene),
        &output,
    )
}

/// Renders and writes every job. A sequence has a progress bar and one CSV line per file on
/// stdout; its files are written on a second thread while the next image renders and are not
/// synced to disk one by one ([`Durability::Buffered`]: a 512×256 map's sync took as long as
/// its rendering).
fn render_jobs(
    args: &RenderArgs,
    jobs: &[Job],
    (width, height): (usize, usize),
    shader: &Shader,
    output: &Output,
) -> Result<(), Failure> {
    let bottom_radius_km = tables_arg::atmosphere(&args.tables)?.bottom_radius_km;
    let render = |job: &Job| {
        let camera = Camera::new(&job.view, bottom_radius_km, width, height);
        shader.render(&camera, sun_direction(&job.view), args.projection)
    };
    if let [job] = jobs {
        return output.write(args, job, render(job), Durability::Synced);
    }
    let bar = ProgressBar::new(jobs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} rendering [{bar:30}] {pos}/{len} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    println!("file,sun_zenith_deg,sun_azimuth_deg");
    let result = std::thread::scope(|s| {
        // A rendezvous channel: at most one image waits while the next renders.
        let (images, received) = std::sync::mpsc::sync_channel::<(&Job, LinearImage)>(0);
        let writer = s.spawn(|| {
            for (job, image) in received {
                output.write(args, job, image, Durability::Buffered)?;
                bar.suspend(|| {
                    println!(
                        "{},{},{}",
                        job.path.display(),
                        job.view.sun_zenith_deg,
                        job.view.sun_azimuth_deg
                    )
                });
                bar.inc(1);
            }
            Ok(())
        });
        for job in jobs {
            // A closed channel means the writer failed; its error is returned below.
            if images.send((job, render(job))).is_err() {
                break;
            }
        }
        drop(images);
        writer
            .join()
            .unwrap_or_else(|_| Err(Failure::other("the file writer stopped unexpectedly")))
    });
    bar.finish_and_clear();
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angles(text: &str) -> Vec<f64> {
        parse_angles("sun-zenith", Some(text), 7.0)
            .ok()
            .unwrap_or_else(|| panic!("{text} is rejected"))
    }

    #[test]
    fn angle_ranges() {
        assert_eq!(parse_angles("x", None, 7.0).ok(), Some(vec![7.0]));
        assert_eq!(angles("-12.5"), vec![-12.5]);
        assert_eq!(angles("0:10:2.5"), vec![0.0, 2.5, 5.0, 7.5, 10.0]);
        assert_eq!(angles("0:9:2.5"), vec![0.0, 2.5, 5.0, 7.5]);
        assert_eq!(angles("10:0:-5"), vec![10.0, 5.0, 0.0]);
        assert_eq!(angles("3:3:1"), vec![3.0]);
        // END is reached despite 0.1 not being exact in binary.
        assert_eq!(angles("0:0.3:0.1").len(), 4);
        assert_eq!(angles("80:100:0.2").len(), 101);
        for bad in [
            "0:10:0", "0:10:-1", "10:0:1", "1:2", "a:b:c", "1::2", "", "nan",
        ] {
            assert!(parse_angles("sun-zenith", Some(bad), 0.0).is_err(), "{bad}");
        }
    }

    #[test]
    fn sequence_paths() {
        let out = Path::new("/x/sky.exr");
        assert_eq!(sequence_path(out, 7, 4), PathBuf::from("/x/sky_0007.exr"));
        assert_eq!(
            sequence_path(out, 12345, 5),
            PathBuf::from("/x/sky_12345.exr")
        );
        assert_eq!(
            sequence_path(Path::new("sky"), 1, 4),
            PathBuf::from("sky_0001")
        );
    }

    #[test]
    fn lower_hemispheres() {
        assert_eq!(
            parse_lower_hemisphere("ground").ok(),
            Some(LowerHemisphere::Ground)
        );
        assert_eq!(
            parse_lower_hemisphere("black").ok(),
            Some(LowerHemisphere::Black)
        );
        assert_eq!(
            parse_lower_hemisphere("1, 2.5,0").ok(),
            Some(LowerHemisphere::Colour([1.0, 2.5, 0.0]))
        );
        for bad in ["1,2", "1,2,3,4", "-1,0,0", "inf,0,0", "grey"] {
            assert!(parse_lower_hemisphere(bad).is_err(), "{bad}");
        }
    }
}

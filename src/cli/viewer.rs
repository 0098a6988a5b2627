//! `skyscatter view` (and `skyscatter` with no arguments): the interactive minifb viewer.
//!
//! The camera always stands above `(0, 0, R + altitude)` (see [`camera`](skyscatter::render::camera));
//! moving it is done by displacing that point and rotating the world so that the new position
//! is back on the +z axis: the view and sun directions are expressed again in the new local
//! frame. So W/S (along the view direction), A/D (sideways) and Q/E (along the local vertical)
//! change the altitude, and travelling far over the ground also changes the local sun
//! elevation, exactly as walking over a real sphere would.
//!
//! Nothing is rendered while neither the camera, the sun nor the settings change: the window
//! keeps showing the last frame. The frame loop allocates nothing after the first frame
//! (buffers are reallocated only on resize).
//!
//! Tab cycles the settings of the report's quick grid ([`skyscatter::report::settings_grid`]),
//! Shift+Tab backwards. A setting with other tables is loaded in the background while the
//! current one goes on being shown; the title names the setting of the frame on screen, and
//! changes with the first frame of the next one (stderr says from which frame).
//!
//! The air can be edited live ([`live`]): R/M/G/O/B/P/Backspace change it (Shift reverses)
//! and it is shown at once through Hillaire's method (the fast frame) while its Bruneton
//! tables are refined in the background at the table arguments of the setting on screen;
//! the refined tables replace the fast frame when they come. Once the air is edited, every
//! table shown is refined from the edited air: Tab to a setting with the same tables shows
//! it at once, Tab to a setting with other tables shows the fast frame until the edited air
//! is refined at that setting's table arguments, and Tab skips the luminance settings (a
//! refinement computes RGB tables). Edits are off with `--tables FILE` and on a luminance
//! setting. X turns the automatic exposure on and off, F1 shows the help over the frame.
//!
//! Test helpers: `--frames N` exits after N presented frames, `--script` tours all named views,
//! `--cycle-settings N` presses Tab every N presented frames, `--screenshot-after N FILE`
//! (repeatable) writes the window's pixels to a PNG after N presented frames, `--edit-soak N`
//! makes N random edits.

use super::exposure::AutoExposure;
use super::live;
use super::overlay::{help_columns, text_px, TextOverlay};
use super::setting_arg::{self, SettingArgs};
use super::view_arg::ViewSizeArgs;
use super::{tables_arg, Failure, TableArgs};
use glam::{DQuat, DVec3};
use minifb::{Key, KeyRepeat, MouseButton, MouseMode, Window, WindowOptions};
use skyscatter::atmosphere::{Atmosphere, BandAtmosphere};
use skyscatter::render::camera::{
    direction, named_view_exposure, sun_direction, Camera, Projection, View, NAMED_VIEWS,
};
use skyscatter::render::frame::FrameOptions;
use skyscatter::render::method::Renderer;
use skyscatter::render::output::{write_image, LinearImage};
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::ToneMapping;
use skyscatter::report::{settings_grid, Setting};
use skyscatter::spectral::rgb_colour::ColourMatrices;
use skyscatter::spectral::SpectralMode;
use skyscatter::tables::TableSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Lowest altitude the controls reach, km (1 m).
const MIN_ALTITUDE_KM: f64 = 1e-3;
/// Highest altitude the controls reach, km.
const MAX_ALTITUDE_KM: f64 = 1e6;
/// Factor of one altitude or exposure step.
const STEP: f64 = 1.25;
/// Frames between view switches in `--script` mode.
const SCRIPT_FRAMES_PER_VIEW: u64 = 10;
/// `--edit-soak` lets every this many edits refine to the end before the next.
const SOAK_SETTLE_EDITS: u64 = 100;

#[derive(clap::Args, Clone, Debug)]
pub struct ViewArgs {
    #[command(flatten)]
    pub tables: TableArgs,
    #[command(flatten)]
    pub setting: SettingArgs,
    #[command(flatten)]
    pub view_size: ViewSizeArgs,
    #[command(flatten)]
    pub tone: super::ToneArgs,
    /// Exit (code 0) after this many presented frames (for tests and soak runs).
    #[arg(long)]
    pub frames: Option<u64>,
    /// Tour the named views: switch view every 10 frames and turn a little on every frame,
    /// so that each frame is rendered.
    #[arg(long)]
    pub script: bool,
    /// After N presented frames, write the window's pixels to FILE (PNG); may be given more
    /// than once.
    #[arg(long, num_args = 2, value_names = ["N", "FILE"], action = clap::ArgAction::Append)]
    pub screenshot_after: Option<Vec<String>>,
    /// Press Tab (the next setting) every N presented frames (for tests).
    #[arg(long, value_name = "N")]
    pub cycle_settings: Option<u64>,
    /// Print the process's peak and current resident memory (VmHWM and VmRSS from
    /// /proc/self/status) on stderr after 1 000 presented frames and every 10 000 (for soak
    /// runs: memory must stay flat).
    #[arg(long)]
    pub report_memory: bool,
    /// Soak the live editing: N random edits and preset changes, one every other frame
    /// (with --script the views change too), every 100th refined to the end before the next;
    /// checks that every fast frame's values are finite, prints the memory after 100 edits,
    /// every 1 000 and after the last (each once its refinement is shown), and how many
    /// refinement jobs ran at once; exits when done.
    #[arg(long, value_name = "N")]
    pub edit_soak: Option<u64>,
}

impl ViewArgs {
    /// The arguments of `skyscatter` run without any.
    pub fn defaults() -> ViewArgs {
        #[derive(clap::Parser)]
        struct Defaults {
            #[command(flatten)]
            args: ViewArgs,
        }
        <Defaults as clap::Parser>::parse_from(["skyscatter"]).args
    }
}

const HELP: &str = "\
skyscatter viewer controls
  left drag             look around
  shift + left drag     move the sun (also: arrow keys)
  W / S                 move forward / back along the view direction
  A / D                 move left / right
  Q / E                 move down / up
  PageUp / PageDown     altitude x / / 1.25 (also: mouse wheel up / down)
  + / -                 exposure x / / 1.25 (keypad too; automatic: its compensation)
  X                     automatic exposure on / off (follows the frame's log-average)
  1 .. 7                ground-noon, ground-sunset, twilight, airliner, low-orbit, space, far-space
  Tab / Shift+Tab       next / previous setting (the report's quick grid; the title names it)
  R / M / O             Rayleigh / aerosol / ozone x 1.25 (shift: / 1.25)
  G / B                 Mie asymmetry g / ground albedo + 0.05 (shift: - 0.05)
  P                     next preset: earth, mars, dense-haze (shift: previous)
  Backspace             back to the preset's values
  Ctrl+S                save the air as a scene file (skyscatter-NAME-N.toml)
  F1                    this help on / off
  F12                   save the frame as skyscatter-<unix-time>.png
  Escape                quit
Moving is done by rotating the world under the camera: travelling far over the ground changes
the local sun elevation as on a real planet.";

/// The `(N, FILE)` pairs of `--screenshot-after`, checked.
fn parse_screenshots(v: &Option<Vec<String>>) -> Result<Vec<(u64, PathBuf)>, Failure> {
    let Some(v) = v else { return Ok(Vec::new()) };
    if v.len() % 2 != 0 {
        return Err(Failure::input("--screenshot-after takes N and FILE"));
    }
    v.chunks_exact(2)
        .map(|pair| {
            let (n, file) = (&pair[0], &pair[1]);
            let n: u64 = n.parse().map_err(|_| {
                Failure::input(format!(
                    "--screenshot-after: N must be a frame count, got '{n}'"
                ))
            })?;
            if n == 0 {
                return Err(Failure::input("--screenshot-after: N must be at least 1"));
            }
            let file = PathBuf::from(file);
            if !file
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("png"))
            {
                return Err(Failure::input(format!(
                    "--screenshot-after: FILE must end in .png, got '{}'",
                    file.display()
                )));
            }
            super::out_path::check_writable(&file)?;
            Ok((n, file))
        })
        .collect()
}

/// Message for a machine without a display.
fn no_display(reason: &str) -> Failure {
    Failure::other(format!(
        "cannot open the viewer window: {reason}.\n\
         The viewer needs an X11 display. Without one, render still images instead, e.g.\n  \
         skyscatter render --view ground-noon --out FILE.png"
    ))
}

/// The viewer's pose and settings; `View` angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
struct State {
    view: View,
    /// Named view the pose still equals, if any.
    name: Option<&'static str>,
    exposure: f32,
}

impl State {
    fn jump(&mut self, index: usize) {
        if let Some((name, v)) = NAMED_VIEWS.get(index) {
            self.view = *v;
            self.name = Some(name);
            self.exposure = named_view_exposure(name);
        }
    }

    /// Moves the camera by `d` (km, local frame) and rotates the world so the camera is
    /// above (0, 0, R) again.
    fn translate(&mut self, d: DVec3, bottom_radius_km: f64) {
        let v = &mut self.view;
        let p = DVec3::new(0.0, 0.0, bottom_radius_km + v.altitude_km) + d;
        let len = p.length();
        if !(len.is_finite() && len > 0.0) {
            return;
        }
        let q = DQuat::from_rotation_arc(p / len, DVec3::Z);
        let forward = q * direction(v.view_zenith_deg, v.view_azimuth_deg);
        let sun = q * sun_direction(v);
        v.altitude_km = (len - bottom_radius_km).clamp(MIN_ALTITUDE_KM, MAX_ALTITUDE_KM);
        let (zf, af) = angles(forward, v.view_azimuth_deg);
        v.view_zenith_deg = zf;
        v.view_azimuth_deg = af;
        let (zs, az) = angles(sun, v.sun_azimuth_deg);
        v.sun_zenith_deg = zs;
        v.sun_azimuth_deg = az;
    }

    fn scale_altitude(&mut self, factor: f64) {
        let a = &mut self.view.altitude_km;
        *a = (*a * factor).clamp(MIN_ALTITUDE_KM, MAX_ALTITUDE_KM);
    }
}

/// Zenith and azimuth (deg) of a unit vector; the azimuth is kept when it is undefined.
fn angles(d: DVec3, previous_azimuth: f64) -> (f64, f64) {
    let zenith = d.z.clamp(-1.0, 1.0).acos().to_degrees();
    let azimuth = if d.x.hypot(d.y) > 1e-9 {
        d.y.atan2(d.x).to_degrees()
    } else {
        previous_azimuth
    };
    (zenith, azimuth)
}

fn wrap_degrees(a: f64) -> f64 {
    (a + 180.0).rem_euclid(360.0) - 180.0
}

/// Formats an altitude in km with a readable unit.
fn write_altitude(out: &mut String, km: f64) {
    let _ = if km < 0.1 {
        write!(out, "{:.1} m", km * 1000.0)
    } else if km < 1.0 {
        write!(out, "{:.0} m", km * 1000.0)
    } else if km < 100.0 {
        write!(out, "{km:.1} km")
    } else {
        write!(out, "{km:.0} km")
    };
}

fn unix_time() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// Writes 0x00RRGGBB pixels to a PNG.
fn save_pixels(path: &Path, pixels: &[u32], width: usize, height: usize) -> Result<(), String> {
    let mut bytes = Vec::with_capacity(pixels.len() * 3);
    for p in pixels {
        bytes.extend_from_slice(&[(p >> 16) as u8, (p >> 8) as u8, *p as u8]);
    }
    let img = image::RgbImage::from_raw(width as u32, height as u32, bytes)
        .ok_or_else(|| "frame buffer of the wrong size".to_string())?;
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// A setting ready to be shown: its tables (shared by the settings that have the same) and
/// the colour matrices fitted for them.
struct Loaded {
    setting: Setting,
    targs: TableArgs,
    atm: Arc<BandAtmosphere>,
    tables: Arc<TableSet>,
    colours: Option<ColourMatrices>,
    mode: SpectralMode,
}

impl Loaded {
    /// Loads (or computes) the tables of `setting` and fits their colour matrices.
    fn load(targs: TableArgs, setting: Setting) -> Result<Loaded, Failure> {
        let atm = tables_arg::shading_atmosphere(&targs)?;
        let tables = tables_arg::load(&targs, &atm)?;
        Loaded::with_tables(targs, setting, Arc::new(atm), Arc::new(tables))
    }

    /// `setting` with tables already loaded.
    fn with_tables(
        targs: TableArgs,
        setting: Setting,
        atm: Arc<BandAtmosphere>,
        tables: Arc<TableSet>,
    ) -> Result<Loaded, Failure> {
        Ok(Loaded {
            colours: tables_arg::display_colours(&targs)?,
            mode: tables_arg::mode(&targs)?,
            setting,
            targs,
            atm,
            tables,
        })
    }

    /// `setting` over these tables (which must be the ones of its table arguments `targs`,
    /// or, while an edited air refines, whatever tables were shown last).
    fn with_setting(&self, setting: Setting, targs: TableArgs) -> Loaded {
        Loaded {
            setting,
            targs,
            atm: Arc::clone(&self.atm),
            tables: Arc::clone(&self.tables),
            colours: self.colours.clone(),
            mode: self.mode,
        }
    }

    /// The next setting to show: at once from these tables if it has the same, else loaded
    /// in the background.
    fn next(&self, setting: Setting, args: &ViewArgs) -> Result<Pending, Failure> {
        let targs = setting_arg::table_args(&args.tables.atmosphere, &setting, setting.precision);
        if setting_arg::same_tables(&setting, &self.setting) {
            let targs = self.targs.clone();
            return Ok(Pending::Ready(Box::new(self.with_setting(setting, targs))));
        }
        let name = setting.name.clone();
        Ok(Pending::Loading(
            name,
            std::thread::spawn(move || Loaded::load(targs, setting)),
        ))
    }

    /// This setting over the tables refined from the edited air `atmosphere` (RGB).
    fn refined(&self, refined: live::Refined, atmosphere: &Atmosphere) -> Loaded {
        Loaded {
            setting: self.setting.clone(),
            targs: self.targs.clone(),
            atm: Arc::new(atmosphere.rgb()),
            tables: Arc::new(refined.tables),
            colours: Some(refined.matrices),
            mode: SpectralMode::Rgb,
        }
    }

    /// The scene of this setting.
    fn scene(&self) -> Scene<'_> {
        let scene = tables_arg::scene_with_colours(
            &self.tables,
            &self.atm,
            self.mode,
            self.colours.clone(),
        );
        setting_arg::with_setting_colour(scene, &self.setting)
    }
}

/// The next setting: ready, or its tables loading in the background.
enum Pending {
    Ready(Box<Loaded>),
    Loading(String, JoinHandle<Result<Loaded, Failure>>),
}

/// What the frame loop of one setting ended with.
enum Next {
    Quit,
    Show(Box<Loaded>),
    /// An edit: the air's fast frame until its tables, refined at the setting's table
    /// arguments, come.
    Edited,
    /// The refinement of the edited air is done.
    Refined(Box<live::Refined>),
    /// Tab while the air is edited: this setting, shown through the fast frame until the
    /// edited air is refined at its table arguments.
    Retable(Box<Setting>),
}

/// The viewer's state that outlives a setting: the window, the pose, the air being edited,
/// the frame buffer and the loop's bookkeeping.
struct Ui {
    window: Window,
    state: State,
    width: usize,
    height: usize,
    pixels: Vec<u32>,
    title: String,
    last_mouse: Option<(f32, f32)>,
    last_tick: Instant,
    frame_ms: f64,
    presented: u64,
    script_index: usize,
    screenshots: Vec<(u64, PathBuf)>,
    /// The setting the last presented frame showed.
    shown: Option<String>,
    /// The air being edited and its refinement.
    session: live::Session,
    /// Whether the air was edited: every table shown since is refined from the edited air.
    edited: bool,
    /// The edited air's fast frame (its `air` is `None` while the setting's tables are shown).
    fast: live::FastView,
    auto_exposure: AutoExposure,
    show_help: bool,
    overlay: Option<TextOverlay>,
    overlay_failed: bool,
    soak_rng: skyscatter::testing::SplitMix64,
    /// The presented frame of the soak's last edit.
    soak_frame: u64,
    /// The edits after which the soak last printed the memory.
    soak_reported: u64,
}

pub fn run(args: &ViewArgs) -> Result<(), Failure> {
    // Check every input before touching the display or the tables.
    let start = args.view_size.named_view()?;
    let start_name = NAMED_VIEWS
        .iter()
        .find(|(n, _)| *n == args.view_size.view)
        .map(|(n, _)| *n);
    let (width, height) = args.view_size.size()?;
    let screenshots = parse_screenshots(&args.screenshot_after)?;
    if args.cycle_settings == Some(0) {
        return Err(Failure::input("--cycle-settings: N must be at least 1"));
    }
    let (targs, setting) = setting_arg::resolve(&args.tables, &args.setting.setting)?;
    let atm = tables_arg::shading_atmosphere(&targs)?;
    args.tone.tone_mapping(
        &atm,
        tables_arg::mode(&targs)?,
        args.view_size.view_exposure(),
    )?;
    tables_arg::options(&targs)?;
    // A table file given with --tables is read now, so that a missing, corrupt or mismatched
    // one is reported as such (exit 2) and not after a window opened; computing tables (or
    // reading the cache) runs in the background below.
    let preloaded = match &targs.tables {
        Some(_) => Some(tables_arg::load(&targs, &atm)?),
        None => None,
    };

    match std::env::var_os("DISPLAY") {
        Some(d) if !d.is_empty() => {}
        _ => return Err(no_display("the DISPLAY environment variable is not set")),
    }
    let mut window = Window::new(
        "skyscatter - loading tables...",
        width,
        height,
        WindowOptions {
            resize: true,
            ..WindowOptions::default()
        },
    )
    .map_err(|e| no_display(&e.to_string()))?;
    window.set_target_fps(60);
    let session = edit_session(args, &targs)?;

    // Load (or compute) the tables in the background so the window stays responsive.
    let loader = std::thread::spawn(move || match preloaded {
        Some(tables) => Loaded::with_tables(targs, setting, Arc::new(atm), Arc::new(tables)),
        None => Loaded::load(targs, setting),
    });
    let mut ui = Ui {
        window,
        state: State {
            view: start,
            name: start_name,
            exposure: args.tone.exposure_or(args.view_size.view_exposure())?,
        },
        width,
        height,
        pixels: vec![0u32; width * height],
        title: String::with_capacity(256),
        last_mouse: None,
        last_tick: Instant::now(),
        frame_ms: 0.0,
        presented: 0,
        script_index: NAMED_VIEWS
            .iter()
            .position(|(n, _)| Some(*n) == start_name)
            .unwrap_or(0),
        screenshots,
        shown: None,
        session,
        edited: false,
        fast: live::FastView::default(),
        auto_exposure: AutoExposure::default(),
        show_help: false,
        overlay: None,
        overlay_failed: false,
        soak_rng: skyscatter::testing::SplitMix64::new(16),
        soak_frame: 0,
        soak_reported: 0,
    };
    while !loader.is_finished() {
        if !ui.window.is_open() || ui.window.is_key_down(Key::Escape) {
            return Ok(());
        }
        ui.resize();
        ui.window
            .update_with_buffer(&ui.pixels, ui.width, ui.height)
            .map_err(|e| Failure::other(format!("window update failed: {e}")))?;
    }
    let mut loaded = loader
        .join()
        .map_err(|_| Failure::other("loading the tables failed"))??;
    if args.script {
        ui.state.jump(ui.script_index);
    }
    loop {
        match show(&mut ui, &loaded, args)? {
            Next::Quit => break,
            Next::Show(next) => loaded = *next,
            Next::Edited => {
                ui.edited = true;
                ui.fast = live::FastView::of(&ui.session.air.atmosphere);
            }
            Next::Refined(refined) => {
                eprintln!(
                    "skyscatter: {} refined in {:.0} ms",
                    ui.session.air.label(),
                    refined.ms
                );
                loaded = loaded.refined(*refined, &ui.session.air.atmosphere);
                ui.fast = live::FastView::default();
            }
            Next::Retable(setting) => {
                let targs =
                    setting_arg::table_args(&args.tables.atmosphere, &setting, setting.precision);
                if !setting_arg::same_tables(&setting, &loaded.setting) {
                    ui.session.refine(tables_arg::options(&targs)?);
                }
                if ui.fast.air.is_none() {
                    ui.fast = live::FastView::of(&ui.session.air.atmosphere);
                }
                loaded = loaded.with_setting(*setting, targs);
            }
        }
    }
    let most = ui.session.most_running;
    ui.session.refiner.cancel_all();
    if args.edit_soak.is_some() {
        eprintln!(
            "skyscatter: edit soak: {} edits, at most {most} refinement jobs at once, {} left \
             running",
            ui.session.edits,
            ui.session.refiner.running()
        );
    }
    Ok(())
}

impl Ui {
    /// Follows the window's size (the frame buffer reallocated when it changes).
    fn resize(&mut self) {
        let (w, h) = self.window.get_size();
        if w > 0 && h > 0 && (w, h) != (self.width, self.height) {
            (self.width, self.height) = (w, h);
            self.pixels = vec![0u32; w * h];
        }
    }

    /// Whether the edited air's fast frame is shown (its tables refining).
    fn is_fast(&self) -> bool {
        self.fast.air.is_some()
    }
}

/// Why edits are off for `loaded` (`--tables FILE`: its tables are of one air; a spectral
/// mode: refinement computes RGB tables), if they are.
fn edit_lock(args: &ViewArgs, loaded: &Loaded) -> Option<&'static str> {
    if args.tables.tables.is_some() {
        Some("the tables come from --tables FILE")
    } else if loaded.mode != SpectralMode::Rgb {
        Some("edits refine RGB tables (not --bands, --luminance or a luminance setting)")
    } else {
        None
    }
}

/// The setting `step` places after `position` in `cycle` (Shift+Tab: `step` is one less than
/// the cycle's length); while the air is edited, only RGB settings (its refinement computes
/// RGB tables).
fn next_setting(cycle: &[Setting], position: Option<usize>, step: usize, edited: bool) -> Setting {
    let mut next = position.map_or(0, |i| (i + step) % cycle.len());
    for _ in 0..cycle.len() {
        if !edited || cycle[next].mode == SpectralMode::Rgb {
            break;
        }
        next = (next + step) % cycle.len();
    }
    cycle[next].clone()
}

/// The frame loop of one setting: until Escape (or `--frames`), until the next setting is
/// ready to be shown (Tab), or until the air is edited or its refinement is done.
fn show(ui: &mut Ui, loaded: &Loaded, args: &ViewArgs) -> Result<Next, Failure> {
    let scene = loaded.scene();
    let mut renderer = Renderer::new(&scene, loaded.setting.frame);
    let (bottom, base_tone) = match &ui.fast.air {
        Some(fast) => (
            fast.band.bottom_radius_km,
            args.tone.tone_mapping(
                &fast.band,
                SpectralMode::Rgb,
                args.view_size.view_exposure(),
            )?,
        ),
        None => (
            loaded.atm.bottom_radius_km,
            args.tone
                .tone_mapping(&loaded.atm, loaded.mode, args.view_size.view_exposure())?,
        ),
    };
    let exposure_scale = loaded.mode.exposure_scale() as f32;
    let cycle = settings_grid(true);
    let position = cycle.iter().position(|s| s.name == loaded.setting.name);
    ui.session.locked = edit_lock(args, loaded);
    // An edit refines the air at the table arguments of the setting on screen.
    ui.session.options = tables_arg::options(&loaded.targs)?;
    let mut pending: Option<Pending> = None;
    let mut rendered: Option<(State, usize, usize)> = None;

    while ui.window.is_open() && !ui.window.is_key_down(Key::Escape) {
        if let Some(refined) = ui.session.poll() {
            return Ok(Next::Refined(Box::new(refined)));
        }
        let now = Instant::now();
        let dt = now
            .duration_since(ui.last_tick)
            .min(Duration::from_millis(250));
        let dt = dt.as_secs_f64();
        ui.last_tick = now;
        let before = ui.state;

        handle_input(
            &ui.window,
            &mut ui.state,
            &mut ui.last_mouse,
            dt,
            bottom,
            ui.height,
        );
        if let Some(next) = air_input(ui, args, &mut rendered, before, dt) {
            return Ok(next);
        }
        if args.script && ui.presented > 0 {
            if ui.presented % SCRIPT_FRAMES_PER_VIEW == 0 {
                ui.script_index = (ui.script_index + 1) % NAMED_VIEWS.len();
                ui.state.jump(ui.script_index);
            } else {
                let v = &mut ui.state.view;
                v.view_azimuth_deg = wrap_degrees(v.view_azimuth_deg + 1.0);
            }
        }
        if ui.state.view != before.view {
            // A pose that differs from every named view is "free".
            ui.state.name = NAMED_VIEWS
                .iter()
                .find(|(_, v)| *v == ui.state.view)
                .map(|(n, _)| *n);
        }

        // Tab: the next setting (one at a time).
        let shift = ui.window.is_key_down(Key::LeftShift) || ui.window.is_key_down(Key::RightShift);
        let tab = ui.window.is_key_pressed(Key::Tab, KeyRepeat::No);
        let cycled = args
            .cycle_settings
            .is_some_and(|n| ui.presented > 0 && ui.presented % n == 0 && rendered.is_some());
        if pending.is_none() && (tab || cycled) {
            let step = if tab && shift { cycle.len() - 1 } else { 1 };
            if tab {
                // Takes the press in, so that the next setting's first frame does not see it.
                ui.window.update();
            }
            let next = next_setting(&cycle, position, step, ui.edited);
            let same = setting_arg::same_tables(&next, &loaded.setting);
            if ui.edited && (ui.is_fast() || !same) {
                return Ok(Next::Retable(Box::new(next)));
            }
            pending = Some(loaded.next(next, args)?);
        }
        match pending.take() {
            Some(Pending::Ready(next)) => return Ok(Next::Show(next)),
            Some(Pending::Loading(name, handle)) if handle.is_finished() => {
                let next = handle.join().map_err(|_| {
                    Failure::other(format!("loading the tables of {name} failed"))
                })??;
                return Ok(Next::Show(Box::new(next)));
            }
            other => pending = other,
        }

        ui.resize();
        let (width, height) = (ui.width, ui.height);
        let tone = ToneMapping {
            exposure: ui.state.exposure * exposure_scale,
            ..base_tone
        };
        let loading = match &pending {
            Some(Pending::Loading(name, _)) => Some(name.as_str()),
            _ => None,
        };
        let fresh_note = ui.session.fresh_note().is_some();
        if rendered != Some((ui.state, width, height)) || fresh_note {
            let t0 = Instant::now();
            let camera = Camera::new(&ui.state.view, bottom, width, height);
            let sun = sun_direction(&ui.state.view);
            if ui.is_fast() {
                let matrices = scene.colour_matrices.as_ref();
                ui.fast
                    .render(&camera, sun, matrices, &tone, &mut ui.pixels);
                if args.edit_soak.is_some() && !ui.fast.is_finite() {
                    return Err(Failure::other(format!(
                        "a fast frame of {} read a value that is not finite",
                        ui.session.air.label()
                    )));
                }
            } else {
                viewer_frame(&mut renderer, &camera, sun)
                    .render_display_only(&tone, &mut ui.pixels);
            }
            ui.frame_ms = t0.elapsed().as_secs_f64() * 1e3;
            rendered = Some((ui.state, width, height));
            // Measured before any text is drawn over the frame.
            ui.auto_exposure.measure(&ui.pixels, width, height, &tone);
            let note = ui.session.fresh_note().map(str::to_string);
            if ui.show_help || note.is_some() {
                draw_text(
                    (&mut ui.overlay, &mut ui.overlay_failed),
                    (&mut ui.pixels, width, height),
                    ui.show_help,
                    note.as_deref(),
                );
            }
            write_title(ui, &loaded.setting.name, loading);
            ui.window
                .update_with_buffer(&ui.pixels, width, height)
                .map_err(|e| Failure::other(format!("window update failed: {e}")))?;
        } else {
            if loading.is_some() && !ui.title.contains("loading") {
                write_title(ui, &loaded.setting.name, loading);
            }
            ui.window.update();
        }
        ui.presented += 1;
        if ui.shown.as_deref() != Some(loaded.setting.name.as_str()) {
            eprintln!(
                "skyscatter: setting {} from frame {}",
                loaded.setting.name, ui.presented
            );
            ui.shown = Some(loaded.setting.name.clone());
        }
        if args.report_memory && (ui.presented == 1000 || ui.presented % 10_000 == 0) {
            report_memory(ui.presented);
        }

        if ui.window.is_key_pressed(Key::F12, KeyRepeat::No) {
            save_frame(ui, &mut renderer, bottom, &tone);
        }
        for (n, file) in &ui.screenshots {
            if ui.presented == *n {
                save_pixels(file, &ui.pixels, width, height).map_err(Failure::other)?;
                eprintln!(
                    "skyscatter: wrote {} (last frame {:.1} ms)",
                    file.display(),
                    ui.frame_ms
                );
            }
        }
        if args.frames.is_some_and(|n| ui.presented >= n) {
            return Ok(Next::Quit);
        }
    }
    Ok(Next::Quit)
}

/// One frame's keys for the air and the display: X (automatic exposure), F1 (help), the edit
/// keys, Ctrl+S and `--edit-soak`'s edits; `Some` when the frame loop must hand back (an edit,
/// or the soak's end).
fn air_input(
    ui: &mut Ui,
    args: &ViewArgs,
    rendered: &mut Option<(State, usize, usize)>,
    before: State,
    dt: f64,
) -> Option<Next> {
    if ui.auto_exposure.enabled
        && ui.state.exposure != before.exposure
        && ui.state.view == before.view
    {
        // + and - set the automatic exposure's compensation.
        let factor = f64::from(ui.state.exposure / before.exposure);
        ui.auto_exposure.compensate(factor);
        ui.state.exposure = before.exposure;
    }
    if ui.window.is_key_pressed(Key::X, KeyRepeat::No) {
        ui.auto_exposure.toggle();
        *rendered = None;
    }
    ui.state.exposure = ui.auto_exposure.adapt(ui.state.exposure, dt);
    if ui.window.is_key_pressed(Key::F1, KeyRepeat::No) {
        ui.show_help = !ui.show_help;
        if ui.show_help {
            println!("{HELP}");
        }
        *rendered = None;
    }
    if let Some(n) = args.edit_soak {
        let edits = ui.session.edits;
        // Every SOAK_SETTLE_EDITS-th edit is refined to the end before the next one, so that
        // each memory figure holds a whole refinement's working set and its tables shown.
        let settled = edits % SOAK_SETTLE_EDITS != 0 || !ui.session.refining;
        if settled && (edits == 100 || edits % 1000 == 0) && edits > 0 && ui.soak_reported != edits
        {
            report_memory_after_edits(edits);
            ui.soak_reported = edits;
        }
        if edits >= n && settled {
            if ui.soak_reported != edits {
                report_memory_after_edits(edits);
            }
            return Some(Next::Quit);
        }
        if settled
            && ui.presented >= ui.soak_frame + 2
            && ui.session.edit(live::random_edit(&mut ui.soak_rng))
        {
            ui.soak_frame = ui.presented;
            return Some(Next::Edited);
        }
    }
    if let Some(edit) = edit_key(&ui.window) {
        if ui.session.edit(edit) {
            // Takes the press in, so that the next frame does not see it again.
            ui.window.update();
            return Some(Next::Edited);
        }
        *rendered = None;
    }
    if ctrl_down(&ui.window) && ui.window.is_key_pressed(Key::S, KeyRepeat::No) {
        ui.session.save();
        *rendered = None;
    }
    None
}

/// The viewer's frame of `camera` with the sun along `sun` by `renderer`: perspective, the
/// default frame options.
fn viewer_frame<'f>(
    renderer: &'f mut Renderer<'_>,
    camera: &'f Camera,
    sun: DVec3,
) -> skyscatter::render::frame::Frame<'f> {
    renderer.frame(
        camera,
        sun,
        Projection::Perspective,
        FrameOptions::default(),
    )
}

/// Saves the frame on screen as `skyscatter-<unix-time>.png` (F12) from its linear radiance,
/// rendered again (the frame itself keeps none) by `renderer` at the same state; the fast
/// frame of an edited air is not saved.
fn save_frame(ui: &Ui, renderer: &mut Renderer<'_>, bottom: f64, tone: &ToneMapping) {
    if ui.is_fast() {
        eprintln!("skyscatter: F12 saves frames of the refined tables only");
        return;
    }
    let path = PathBuf::from(format!("skyscatter-{}.png", unix_time()));
    let camera = Camera::new(&ui.state.view, bottom, ui.width, ui.height);
    let mut linear = LinearImage::new(ui.width, ui.height);
    let sun = sun_direction(&ui.state.view);
    viewer_frame(renderer, &camera, sun).render_linear(&mut linear);
    match write_image(&path, &linear, tone) {
        Ok(()) => println!("saved {}", path.display()),
        Err(e) => eprintln!("skyscatter: screenshot failed: {e}"),
    }
}

/// The window's title: the air (`earth (edited) | Hillaire 2020 | refining`), the setting on
/// screen (and the one loading), frame time, pose, size, exposure and the last edit's note.
fn write_title(ui: &mut Ui, setting: &str, loading: Option<&str>) {
    let state = ui.state;
    let title = &mut ui.title;
    title.clear();
    let _ = write!(
        title,
        "skyscatter - {} | setting {setting}",
        ui.session.title(ui.fast.air.is_some())
    );
    if let Some(next) = loading {
        let _ = write!(title, " (loading {next})");
    }
    let _ = write!(title, " | {:.1} ms | altitude ", ui.frame_ms);
    write_altitude(title, state.view.altitude_km);
    let _ = write!(
        title,
        " | sun elevation {:.1} deg | {} | {}x{} | {} | F1 help",
        90.0 - state.view.sun_zenith_deg,
        state.name.unwrap_or("free"),
        ui.width,
        ui.height,
        ui.auto_exposure.label(state.exposure)
    );
    if let Some(note) = ui.session.fresh_note() {
        let _ = write!(title, " | {note}");
    }
    ui.window.set_title(title);
}

/// Draws the help panel (top left) and the last edit's note (bottom left) into the frame,
/// making the overlay at the frame's text size first; a font that does not load is reported
/// once and the frame is left without text.
fn draw_text(
    (overlay, failed): (&mut Option<TextOverlay>, &mut bool),
    (pixels, width, height): (&mut [u32], usize, usize),
    help: bool,
    note: Option<&str>,
) {
    let px = text_px(height);
    if overlay.as_ref().is_none_or(|o| o.px() != px) && !*failed {
        match TextOverlay::new(px) {
            Ok(o) => *overlay = Some(o),
            Err(e) => {
                eprintln!("skyscatter: no on-screen text: {e}");
                *failed = true;
            }
        }
    }
    let Some(overlay) = overlay.as_mut() else {
        return;
    };
    let margin = (px * 0.75) as usize;
    if help {
        overlay.draw_panel(pixels, width, (margin, margin), &help_columns(HELP));
    }
    if let Some(note) = note {
        let line = overlay.line_height().ceil() as usize + px as usize;
        let y = height.saturating_sub(line + margin);
        overlay.draw_panel(pixels, width, (margin, y), &[(note, None)]);
    }
}

/// One line on stderr for `.ci/run`'s edit soak:
/// `skyscatter: memory after N edits: peak RSS X kB, RSS Y kB`.
fn report_memory_after_edits(edits: u64) {
    if let Some((peak, now)) = memory_kb() {
        eprintln!("skyscatter: memory after {edits} edits: peak RSS {peak} kB, RSS {now} kB");
    }
}

/// The editing session of the viewer's air (`--atmosphere`), refined at `targs`'s options;
/// [`show`] says for each setting whether edits are off ([`edit_lock`]).
fn edit_session(args: &ViewArgs, targs: &TableArgs) -> Result<live::Session, Failure> {
    let air = live::Air {
        preset: args.tables.atmosphere.clone(),
        atmosphere: tables_arg::atmosphere(targs)?,
    };
    let options = tables_arg::options(targs)?;
    live::Session::new(air, options, None).map_err(Failure::other)
}

/// Whether either Ctrl key is down.
fn ctrl_down(window: &Window) -> bool {
    window.is_key_down(Key::LeftCtrl) || window.is_key_down(Key::RightCtrl)
}

/// The edit of a key pressed this frame (one step per press; Shift reverses): R Rayleigh,
/// M aerosol, G Mie g, O ozone, B ground albedo, P preset, Backspace the preset's values.
fn edit_key(window: &Window) -> Option<live::Edit> {
    use live::Edit;
    if ctrl_down(window) {
        return None;
    }
    let shift = window.is_key_down(Key::LeftShift) || window.is_key_down(Key::RightShift);
    let (factor, step, turn) = if shift {
        (1.0 / STEP, -0.05, -1)
    } else {
        (STEP, 0.05, 1)
    };
    let pressed = |k: Key| window.is_key_pressed(k, KeyRepeat::No);
    [
        (Key::R, Edit::Rayleigh(factor)),
        (Key::M, Edit::Aerosol(factor)),
        (Key::G, Edit::MieG(step)),
        (Key::O, Edit::Ozone(factor)),
        (Key::B, Edit::Albedo(step)),
        (Key::P, Edit::Preset(turn)),
        (Key::Backspace, Edit::Reset),
    ]
    .into_iter()
    .find(|(k, _)| pressed(*k))
    .map(|(_, e)| e)
}

/// `(VmHWM, VmRSS)` of this process in kB, from `/proc/self/status` (Linux); `None` elsewhere.
fn memory_kb() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| -> Option<u64> {
        let line = status.lines().find(|l| l.starts_with(name))?;
        line[name.len()..]
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()
    };
    Some((field("VmHWM:")?, field("VmRSS:")?))
}

/// One line on stderr, parsed by `.ci/run`'s soak step:
/// `skyscatter: memory at frame N: peak RSS X kB, RSS Y kB`.
fn report_memory(frame: u64) {
    match memory_kb() {
        Some((peak, now)) => {
            eprintln!("skyscatter: memory at frame {frame}: peak RSS {peak} kB, RSS {now} kB")
        }
        None => eprintln!("skyscatter: memory at frame {frame}: unknown (no /proc/self/status)"),
    }
}

/// Applies one frame of mouse and keyboard input to `state`.
fn handle_input(
    window: &Window,
    state: &mut State,
    last_mouse: &mut Option<(f32, f32)>,
    dt: f64,
    bottom: f64,
    height: usize,
) {
    let shift = window.is_key_down(Key::LeftShift) || window.is_key_down(Key::RightShift);
    let v = &mut state.view;

    // Mouse drag: grab the sky (or, with shift, the sun).
    let mouse = window.get_mouse_pos(MouseMode::Pass);
    if window.get_mouse_down(MouseButton::Left) {
        if let (Some((x0, y0)), Some((x1, y1))) = (*last_mouse, mouse) {
            let (dx, dy) = ((x1 - x0) as f64, (y1 - y0) as f64);
            if dx != 0.0 || dy != 0.0 {
                let deg_per_px = v.fov_deg / height.max(1) as f64;
                if shift {
                    v.sun_azimuth_deg = wrap_degrees(v.sun_azimuth_deg - dx * deg_per_px);
                    v.sun_zenith_deg = (v.sun_zenith_deg + dy * deg_per_px).clamp(0.0, 180.0);
                } else {
                    v.view_azimuth_deg = wrap_degrees(v.view_azimuth_deg + dx * deg_per_px);
                    v.view_zenith_deg = (v.view_zenith_deg - dy * deg_per_px).clamp(0.0, 180.0);
                }
            }
        }
        *last_mouse = mouse;
    } else {
        *last_mouse = None;
    }

    // Arrow keys move the sun, 30°/s.
    let sun_rate = 30.0 * dt;
    if window.is_key_down(Key::Left) {
        v.sun_azimuth_deg = wrap_degrees(v.sun_azimuth_deg + sun_rate);
    }
    if window.is_key_down(Key::Right) {
        v.sun_azimuth_deg = wrap_degrees(v.sun_azimuth_deg - sun_rate);
    }
    if window.is_key_down(Key::Up) {
        v.sun_zenith_deg = (v.sun_zenith_deg - sun_rate).clamp(0.0, 180.0);
    }
    if window.is_key_down(Key::Down) {
        v.sun_zenith_deg = (v.sun_zenith_deg + sun_rate).clamp(0.0, 180.0);
    }

    // WASD/QE: speed grows with altitude (one altitude per second, at least 20 m/s).
    let speed = v.altitude_km.max(0.02) * dt;
    let forward = direction(v.view_zenith_deg, v.view_azimuth_deg);
    let right = Camera::new(v, bottom, 1, 1).right;
    let mut d = DVec3::ZERO;
    let pairs = [
        (Key::W, forward),
        (Key::S, -forward),
        (Key::D, right),
        (Key::A, -right),
        (Key::E, DVec3::Z),
        (Key::Q, -DVec3::Z),
    ];
    let ctrl = ctrl_down(window);
    for (key, dir) in pairs {
        if window.is_key_down(key) && !ctrl {
            d += dir;
        }
    }
    if d != DVec3::ZERO {
        state.translate(d * speed, bottom);
    }

    // Altitude steps.
    let mut steps = 0.0;
    if window.is_key_pressed(Key::PageUp, KeyRepeat::Yes) {
        steps += 1.0;
    }
    if window.is_key_pressed(Key::PageDown, KeyRepeat::Yes) {
        steps -= 1.0;
    }
    if let Some((_, wheel)) = window.get_scroll_wheel() {
        steps += wheel.signum() as f64;
    }
    if steps != 0.0 {
        state.scale_altitude(STEP.powf(steps));
    }

    // Exposure.
    let up = [Key::Equal, Key::NumPadPlus];
    let down = [Key::Minus, Key::NumPadMinus];
    if up.iter().any(|k| window.is_key_pressed(*k, KeyRepeat::Yes)) {
        state.exposure *= STEP as f32;
    }
    if down
        .iter()
        .any(|k| window.is_key_pressed(*k, KeyRepeat::Yes))
    {
        state.exposure /= STEP as f32;
    }
    state.exposure = state.exposure.clamp(1e-6, 1e9);

    // Named views.
    let digits = [
        (Key::Key1, Key::NumPad1),
        (Key::Key2, Key::NumPad2),
        (Key::Key3, Key::NumPad3),
        (Key::Key4, Key::NumPad4),
        (Key::Key5, Key::NumPad5),
        (Key::Key6, Key::NumPad6),
        (Key::Key7, Key::NumPad7),
    ];
    for (i, (a, b)) in digits.into_iter().enumerate() {
        if window.is_key_pressed(a, KeyRepeat::No) || window.is_key_pressed(b, KeyRepeat::No) {
            state.jump(i);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyscatter::render::camera::named_view;

    fn state() -> State {
        State {
            view: named_view("ground-noon").unwrap(),
            name: Some("ground-noon"),
            exposure: 10.0,
        }
    }

    #[test]
    fn moving_up_raises_the_camera_and_keeps_angles() {
        let mut s = state();
        let before = s.view;
        s.translate(DVec3::Z * 1.0, 6360.0);
        assert!((s.view.altitude_km - (before.altitude_km + 1.0)).abs() < 1e-9);
        assert!((s.view.view_zenith_deg - before.view_zenith_deg).abs() < 1e-6);
        assert!((s.view.sun_zenith_deg - before.sun_zenith_deg).abs() < 1e-6);
    }

    #[test]
    fn travelling_over_the_ground_changes_the_local_sun() {
        let mut s = state();
        // Travel a tenth of a radian over the ground towards the sun's azimuth.
        let sun_az = s.view.sun_azimuth_deg;
        let d = direction(90.0, sun_az) * 6360.0 * 0.1;
        s.translate(d, 6360.0);
        assert!(s.view.sun_zenith_deg < 30.0 - 1.0, "{:?}", s.view);
    }

    #[test]
    fn altitude_steps_are_clamped() {
        let mut s = state();
        for _ in 0..200 {
            s.scale_altitude(STEP);
        }
        assert_eq!(s.view.altitude_km, MAX_ALTITUDE_KM);
        for _ in 0..400 {
            s.scale_altitude(1.0 / STEP);
        }
        assert_eq!(s.view.altitude_km, MIN_ALTITUDE_KM);
    }

    #[test]
    fn memory_is_read_from_proc() {
        // On Linux the peak is at least the current resident size, and a test process holds
        // more than 100 kB and less than 100 GB.
        if let Some((peak, now)) = memory_kb() {
            assert!(peak >= now && now > 100 && peak < 100 << 20, "{peak} {now}");
        } else {
            assert!(!std::path::Path::new("/proc/self/status").exists());
        }
    }

    /// Tab steps through the quick grid, Shift+Tab back; once the air is edited the luminance
    /// setting is skipped both ways (a refinement computes RGB tables).
    #[test]
    fn an_edited_air_skips_the_luminance_settings() {
        let cycle = settings_grid(true);
        let lum = cycle
            .iter()
            .position(|s| s.mode != SpectralMode::Rgb)
            .expect("a luminance setting");
        assert!(lum > 0 && lum + 1 < cycle.len());
        let back = cycle.len() - 1;
        let name = |at: Option<usize>, step: usize, edited: bool| {
            next_setting(&cycle, at, step, edited).name
        };
        assert_eq!(name(Some(lum - 1), 1, false), cycle[lum].name);
        assert_eq!(name(Some(lum + 1), back, false), cycle[lum].name);
        assert_eq!(name(Some(lum - 1), 1, true), cycle[lum + 1].name);
        assert_eq!(name(Some(lum + 1), back, true), cycle[lum - 1].name);
        assert_eq!(name(Some(back), 1, true), cycle[0].name);
        assert_eq!(name(None, 1, true), cycle[0].name);
    }

    #[test]
    fn screenshot_args_parse() {
        let ok = Some(["3", "a.png", "5", "b.png"].map(String::from).to_vec());
        let shots = parse_screenshots(&ok).ok().unwrap_or_default();
        assert_eq!(
            shots,
            [(3, PathBuf::from("a.png")), (5, PathBuf::from("b.png"))]
        );
        let bad = Some(vec!["3".to_string(), "a.jpg".to_string()]);
        assert!(parse_screenshots(&bad).is_err());
        assert!(parse_screenshots(&Some(vec!["3".to_string()])).is_err());
    }
}

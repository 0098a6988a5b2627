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
//! Test helpers: `--frames N` exits after N presented frames, `--script` tours all named views,
//! `--screenshot-after N FILE` writes the window's pixels to a PNG after N presented frames.

use super::exposure::AutoExposure;
use super::live;
use super::overlay::{help_columns, text_px, TextOverlay};
use super::view_arg::ViewSizeArgs;
use super::{tables_arg, Failure, TableArgs};
use glam::{DQuat, DVec3};
use minifb::{Key, KeyRepeat, MouseButton, MouseMode, Window, WindowOptions};
use skyscatter::render::camera::{
    direction, named_view_exposure, sun_direction, Camera, Projection, View, NAMED_VIEWS,
};
use skyscatter::render::frame::{render_display_only, render_linear, FrameOptions};
use skyscatter::render::output::{write_image, LinearImage};
use skyscatter::render::shade::Scene;
use skyscatter::render::tonemap::ToneMapping;
use skyscatter::spectral::rgb_colour::fit_rgb_colours;
use skyscatter::spectral::SpectralMode;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Lowest altitude the controls reach, km (1 m).
const MIN_ALTITUDE_KM: f64 = 1e-3;
/// Highest altitude the controls reach, km.
const MAX_ALTITUDE_KM: f64 = 1e6;
/// Factor of one altitude or exposure step.
const STEP: f64 = 1.25;
/// Frames between view switches in `--script` mode.
const SCRIPT_FRAMES_PER_VIEW: u64 = 10;

#[derive(clap::Args, Clone, Debug)]
pub struct ViewArgs {
    #[command(flatten)]
    pub tables: TableArgs,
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
    /// After N presented frames, write the window's pixels to FILE (PNG).
    #[arg(long, num_args = 2, value_names = ["N", "FILE"])]
    pub screenshot_after: Option<Vec<String>>,
    /// Print the process's peak and current resident memory (VmHWM and VmRSS from
    /// /proc/self/status) on stderr after 1 000 presented frames and every 10 000 (for soak
    /// runs: memory must stay flat).
    #[arg(long)]
    pub report_memory: bool,
    /// Soak the live editing: N random edits and preset changes, one every other frame
    /// (with --script the views change too); checks that every fast frame's values are
    /// finite, prints the memory after 100 edits and after the last, and how many refinement
    /// jobs ran at once; exits when done.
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

fn parse_screenshot(v: &Option<Vec<String>>) -> Result<Option<(u64, PathBuf)>, Failure> {
    let Some(v) = v else { return Ok(None) };
    let (n, file) = match v.as_slice() {
        [n, file] => (n, file),
        _ => return Err(Failure::input("--screenshot-after takes N and FILE")),
    };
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
    Ok(Some((n, file)))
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

pub fn run(args: &ViewArgs) -> Result<(), Failure> {
    // Check every input before touching the display or the tables.
    let start = args.view_size.named_view()?;
    let start_name = NAMED_VIEWS
        .iter()
        .find(|(n, _)| *n == args.view_size.view)
        .map(|(n, _)| *n);
    let (mut width, mut height) = args.view_size.size()?;
    let screenshot = parse_screenshot(&args.screenshot_after)?;
    let mode = tables_arg::mode(&args.tables)?;
    let atm = tables_arg::shading_atmosphere(&args.tables)?;
    let base_tone = args
        .tone
        .tone_mapping(&atm, mode, args.view_size.view_exposure())?;
    let exposure_scale = mode.exposure_scale() as f32;
    tables_arg::options(&args.tables)?;
    // A table file given with --tables is read now, so that a missing, corrupt or mismatched
    // one is reported as such (exit 2) and not after a window opened; computing tables (or
    // reading the cache) runs in the background below.
    let preloaded = match &args.tables.tables {
        Some(_) => Some(tables_arg::load(&args.tables, &atm)?),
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

    // Load (or compute) the tables in the background so the window stays responsive.
    let loader = {
        let table_args = args.tables.clone();
        let atm = atm.clone();
        std::thread::spawn(move || match preloaded {
            Some(tables) => Ok(tables),
            None => tables_arg::load(&table_args, &atm),
        })
    };
    let mut pixels = vec![0u32; width * height];
    while !loader.is_finished() {
        if !window.is_open() || window.is_key_down(Key::Escape) {
            return Ok(());
        }
        let (w, h) = window.get_size();
        if w > 0 && h > 0 && (w, h) != (width, height) {
            (width, height) = (w, h);
            pixels = vec![0u32; width * height];
        }
        window
            .update_with_buffer(&pixels, width, height)
            .map_err(|e| Failure::other(format!("window update failed: {e}")))?;
    }
    let tables = loader
        .join()
        .map_err(|_| Failure::other("loading the tables failed"))??;
    let mut session = edit_session(args, mode)?;
    let mut shown = live::Shown::refined(
        tables,
        atm.clone(),
        match mode {
            SpectralMode::Rgb => Some(fit_rgb_colours(&session.air.atmosphere)),
            _ => None,
        },
    );
    let blend = tables_arg::mu_s_blend(mode);
    let mut air_generation = 0u64;
    let mut soak_rng = skyscatter::testing::SplitMix64::new(16);
    let mut soak_frame = 0u64;

    let mut state = State {
        view: start,
        name: start_name,
        exposure: args.tone.exposure_or(args.view_size.view_exposure())?,
    };
    let mut rendered: Option<(State, usize, usize, u64)> = None;
    let mut title = String::with_capacity(256);
    let mut auto_exposure = AutoExposure::default();
    let mut show_help = false;
    let mut overlay: Option<TextOverlay> = None;
    let mut overlay_failed = false;
    let mut last_mouse: Option<(f32, f32)> = None;
    let mut last_tick = Instant::now();
    let mut frame_ms = 0.0f64;
    let mut presented: u64 = 0;
    let mut script_index = NAMED_VIEWS
        .iter()
        .position(|(n, _)| Some(*n) == start_name)
        .unwrap_or(0);
    if args.script {
        state.jump(script_index);
    }

    'air: loop {
        let scene = shown.tables.as_ref().map(|tables| {
            let scene = Scene::with_mu_s_blend(tables, &shown.band, blend);
            match &shown.matrices {
                Some(m) => scene.with_colour_matrices(m.clone()),
                None => scene,
            }
        });
        let bottom = shown.band.bottom_radius_km;
        let mut change: Option<AirChange> = None;
        while window.is_open() && !window.is_key_down(Key::Escape) {
            if let Some(refined) = session.poll() {
                change = Some(AirChange::Refined(Box::new(refined)));
                break;
            }
            let now = Instant::now();
            let dt = now
                .duration_since(last_tick)
                .min(Duration::from_millis(250));
            let dt = dt.as_secs_f64();
            last_tick = now;
            let before = state;

            handle_input(&window, &mut state, &mut last_mouse, dt, bottom, height);
            if auto_exposure.enabled
                && state.exposure != before.exposure
                && state.view == before.view
            {
                // + and - set the automatic exposure's compensation.
                auto_exposure.compensate(f64::from(state.exposure / before.exposure));
                state.exposure = before.exposure;
            }
            if window.is_key_pressed(Key::X, KeyRepeat::No) {
                auto_exposure.toggle();
                rendered = None;
            }
            state.exposure = auto_exposure.adapt(state.exposure, dt);
            if window.is_key_pressed(Key::F1, KeyRepeat::No) {
                show_help = !show_help;
                if show_help {
                    println!("{HELP}");
                }
                rendered = None;
            }
            if let Some(n) = args.edit_soak {
                if session.edits >= n {
                    report_memory_after_edits(session.edits);
                    break 'air;
                }
                if presented >= soak_frame + 2 && session.edit(live::random_edit(&mut soak_rng)) {
                    soak_frame = presented;
                    if session.edits == 100 {
                        report_memory_after_edits(session.edits);
                    }
                    change = Some(AirChange::Edited);
                    break;
                }
            }
            if let Some(edit) = edit_key(&window) {
                if session.edit(edit) {
                    // Takes the press in, so that the next frame does not see it again.
                    window.update();
                    change = Some(AirChange::Edited);
                    break;
                }
                rendered = None;
            }
            if ctrl_down(&window) && window.is_key_pressed(Key::S, KeyRepeat::No) {
                session.save();
                rendered = None;
            }
            if args.script && presented > 0 {
                if presented % SCRIPT_FRAMES_PER_VIEW == 0 {
                    script_index = (script_index + 1) % NAMED_VIEWS.len();
                    state.jump(script_index);
                } else {
                    state.view.view_azimuth_deg = wrap_degrees(state.view.view_azimuth_deg + 1.0);
                }
            }
            if state.view != before.view {
                // A pose that differs from every named view is "free".
                state.name = NAMED_VIEWS
                    .iter()
                    .find(|(_, v)| *v == state.view)
                    .map(|(n, _)| *n);
            }

            let (w, h) = window.get_size();
            if w > 0 && h > 0 && (w, h) != (width, height) {
                (width, height) = (w, h);
                pixels = vec![0u32; width * height];
            }

            let tone = ToneMapping {
                exposure: state.exposure * exposure_scale,
                ..base_tone
            };
            let key = Some((state, width, height, air_generation));
            let fresh_note = session.fresh_note().is_some();
            if rendered != key || fresh_note {
                let t0 = Instant::now();
                let camera = Camera::new(&state.view, bottom, width, height);
                let sun = sun_direction(&state.view);
                match &scene {
                    Some(scene) => render_display_only(
                        scene,
                        &camera,
                        sun,
                        Projection::Perspective,
                        &tone,
                        FrameOptions::default(),
                        &mut pixels,
                    ),
                    None => {
                        let matrices = shown.matrices.as_ref();
                        shown
                            .fast
                            .render(&camera, sun, matrices, &tone, &mut pixels);
                        if args.edit_soak.is_some() && !shown.fast.is_finite() {
                            return Err(Failure::other(format!(
                                "a fast frame of {} read a value that is not finite",
                                session.air.label()
                            )));
                        }
                    }
                }
                frame_ms = t0.elapsed().as_secs_f64() * 1e3;
                rendered = key;
                // Measured before any text is drawn over the frame.
                auto_exposure.measure(&pixels, width, height, &tone);
                let note = session.fresh_note().map(str::to_string);
                if show_help || note.is_some() {
                    draw_text(
                        (&mut overlay, &mut overlay_failed),
                        (&mut pixels, width, height),
                        show_help,
                        note.as_deref(),
                    );
                }
                title.clear();
                let _ = write!(
                    title,
                    "skyscatter - {} | {frame_ms:.1} ms | altitude ",
                    session.title(scene.is_none())
                );
                write_altitude(&mut title, state.view.altitude_km);
                let _ = write!(
                    title,
                    " | sun elevation {:.1} deg | {} | {width}x{height} | {} | F1 help",
                    90.0 - state.view.sun_zenith_deg,
                    state.name.unwrap_or("free"),
                    auto_exposure.label(state.exposure)
                );
                if let Some(note) = session.fresh_note() {
                    let _ = write!(title, " | {note}");
                }
                window.set_title(&title);
                window
                    .update_with_buffer(&pixels, width, height)
                    .map_err(|e| Failure::other(format!("window update failed: {e}")))?;
            } else {
                window.update();
            }
            presented += 1;
            if args.report_memory && (presented == 1000 || presented % 10_000 == 0) {
                report_memory(presented);
            }

            if window.is_key_pressed(Key::F12, KeyRepeat::No) {
                let path = PathBuf::from(format!("skyscatter-{}.png", unix_time()));
                // The frame's linear radiance, rendered again (the frame itself keeps none): the
                // same state as the pixels on screen.
                let camera = Camera::new(&state.view, bottom, width, height);
                let mut linear = LinearImage::new(width, height);
                let sun = sun_direction(&state.view);
                match &scene {
                    Some(scene) => {
                        render_linear(scene, &camera, sun, Projection::Perspective, &mut linear);
                        match write_image(&path, &linear, &tone) {
                            Ok(()) => println!("saved {}", path.display()),
                            Err(e) => eprintln!("skyscatter: screenshot failed: {e}"),
                        }
                    }
                    None => eprintln!("skyscatter: F12 saves frames of the refined tables only"),
                }
            }
            if let Some((n, file)) = &screenshot {
                if presented == *n {
                    save_pixels(file, &pixels, width, height).map_err(Failure::other)?;
                    eprintln!(
                        "skyscatter: wrote {} (last frame {frame_ms:.1} ms)",
                        file.display()
                    );
                }
            }
            if args.frames.is_some_and(|n| presented >= n) {
                break;
            }
        }
        drop(scene);
        match change {
            None => break 'air,
            Some(AirChange::Edited) => shown.show_fast(&session.air.atmosphere),
            Some(AirChange::Refined(refined)) => {
                eprintln!(
                    "skyscatter: {} refined in {:.0} ms",
                    session.air.label(),
                    refined.ms
                );
                shown.show_refined(*refined);
            }
        }
        air_generation += 1;
    }
    let most = session.most_running;
    session.refiner.cancel_all();
    if args.edit_soak.is_some() {
        eprintln!(
            "skyscatter: edit soak: {} edits, at most {most} refinement jobs at once, {} left \
             running",
            session.edits,
            session.refiner.running()
        );
    }
    Ok(())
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

/// Why the viewer's frame loop hands back to the air loop.
enum AirChange {
    /// An edit: show the new air through the fast method.
    Edited,
    /// The refinement of the current air is done.
    Refined(Box<live::Refined>),
}

/// The editing session of the viewer's air: edits are off with `--tables FILE` (its tables
/// are of one air) and in the spectral modes (refinement computes RGB tables).
fn edit_session(args: &ViewArgs, mode: SpectralMode) -> Result<live::Session, Failure> {
    let atmosphere = tables_arg::atmosphere(&args.tables)?;
    let air = live::Air {
        preset: args.tables.atmosphere.clone(),
        atmosphere,
    };
    let locked = if args.tables.tables.is_some() {
        Some("the tables come from --tables FILE")
    } else if mode != SpectralMode::Rgb {
        Some("edits refine RGB tables (no --bands or --luminance)")
    } else {
        None
    };
    let options = tables_arg::options(&args.tables)?;
    live::Session::new(air, options, locked).map_err(Failure::other)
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
    let ctrl = window.is_key_down(Key::LeftCtrl) || window.is_key_down(Key::RightCtrl);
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

    #[test]
    fn screenshot_args_parse() {
        let ok = Some(vec!["3".to_string(), "a.png".to_string()]);
        assert_eq!(
            parse_screenshot(&ok).ok().flatten(),
            Some((3, PathBuf::from("a.png")))
        );
        let bad = Some(vec!["3".to_string(), "a.jpg".to_string()]);
        assert!(parse_screenshot(&bad).is_err());
    }
}

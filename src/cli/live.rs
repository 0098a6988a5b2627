//! Live atmosphere editing (issue 16): the edits the viewer's keys make ([`Edit`], [`apply`]),
//! the fast air an edit shows at once (Hillaire's tables, [`FastAir`]), and the background
//! refinement to the Bruneton tables ([`Refiner`]): a worker on its own rayon pool whose
//! threads run at the lowest priority (nice 19), so it cannot starve the frames, cancelled at
//! its next stage by a newer edit.

use skyscatter::atmosphere::{Atmosphere, BandAtmosphere};
use skyscatter::hillaire::{HillaireLuts, HillaireOptions, Marcher};
use skyscatter::precompute::{self, PrecomputeError, PrecomputeOptions};
use skyscatter::render::camera::{Camera, Projection};
use skyscatter::render::coarse::ShadingRate;
use skyscatter::render::direction_table::{DirectionTable, DirectionTableSize};
use skyscatter::render::frame::{Frame, FrameOptions};
use skyscatter::render::tonemap::ToneMapping;
use skyscatter::report::{self, LIVE_FAST_SETTING};
use skyscatter::spectral::rgb_colour::{fit_rgb_colours, ColourMatrices};
use skyscatter::tables::{cache, TableSet};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

/// The presets `P` cycles through, in order.
pub const PRESET_CYCLE: [&str; 3] = ["earth", "mars", "dense-haze"];

/// One step of the viewer's editing keys (Shift reverses each).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Edit {
    /// Rayleigh scattering × factor.
    Rayleigh(f64),
    /// Aerosol (Mie scattering and extinction) × factor.
    Aerosol(f64),
    /// Mie asymmetry g + step, kept within ±0.99.
    MieG(f64),
    /// Ozone (absorption) × factor.
    Ozone(f64),
    /// Ground albedo + step, kept within [0, 1].
    Albedo(f64),
    /// The next (or with −1 the previous) preset of [`PRESET_CYCLE`].
    Preset(i32),
    /// Back to the preset's values.
    Reset,
}

/// The edited air: a preset's name and the atmosphere the edits made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Air {
    pub preset: String,
    pub atmosphere: Atmosphere,
}

impl Air {
    /// The preset `name` unedited.
    pub fn preset(name: &str) -> Result<Air, String> {
        let atmosphere = Atmosphere::preset(name).map_err(|e| e.to_string())?;
        Ok(Air {
            preset: name.to_string(),
            atmosphere,
        })
    }

    /// `earth`, `earth (edited)`; a scene file's own name when it is no preset.
    pub fn label(&self) -> String {
        match Atmosphere::preset(&self.preset) {
            Ok(p) if p == self.atmosphere => self.preset.clone(),
            Ok(_) => format!("{} (edited)", self.preset),
            Err(_) => self.atmosphere.name.clone(),
        }
    }
}

/// `values × factor`.
fn scale(values: &mut [f64], factor: f64) {
    values.iter_mut().for_each(|v| *v *= factor);
}

/// The mean of `values` (0 for none).
fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

/// `air` after `edit`, validated, and what changed as the overlay shows it (`aerosol ×1.25 →
/// 5.55e-6 /m`); an error naming the limit when the edit would leave what the tables accept
/// (the air is then left as it was).
pub fn apply(air: &Air, edit: Edit) -> Result<(Air, String), String> {
    let mut next = air.clone();
    let a = &mut next.atmosphere;
    let s = &mut a.spectrum;
    let w = s.wavelengths_nm.clone();
    let what = match edit {
        Edit::Rayleigh(f) => scaled("Rayleigh", f, &w, &mut s.rayleigh_scattering_per_m),
        Edit::Aerosol(f) => {
            scale(&mut s.mie_scattering_per_m, f);
            scale(&mut s.mie_extinction_per_m, f);
            format!(
                "aerosol x{f:.2}: extinction {:.3e} /m at 550 nm",
                at_550(&s.wavelengths_nm, &s.mie_extinction_per_m)
            )
        }
        Edit::MieG(step) => {
            a.mie_phase_g = (a.mie_phase_g + step).clamp(-0.99, 0.99);
            format!("Mie g {:+.2}", a.mie_phase_g)
        }
        Edit::Ozone(f) => scaled("ozone", f, &w, &mut s.absorption_extinction_per_m),
        Edit::Albedo(step) => {
            s.ground_albedo
                .iter_mut()
                .for_each(|x| *x = (*x + step).clamp(0.0, 1.0));
            format!("ground albedo {:.2}", mean(&s.ground_albedo))
        }
        Edit::Preset(direction) => {
            let i = PRESET_CYCLE.iter().position(|p| *p == air.preset);
            let n = PRESET_CYCLE.len() as i32;
            let j = match i {
                Some(i) => (i as i32 + direction).rem_euclid(n),
                None => 0,
            };
            next = Air::preset(PRESET_CYCLE[j as usize])?;
            format!("preset {}", next.preset)
        }
        Edit::Reset => match Air::preset(&air.preset) {
            Ok(preset) => {
                next = preset;
                format!("{} as preset", next.preset)
            }
            Err(_) => return Err(format!("{} is no preset to go back to", air.preset)),
        },
    };
    next.atmosphere
        .validate()
        .map_err(|e| format!("edit refused: {e}"))?;
    Ok((next, what))
}

/// Scales `values` (a spectrum over `wavelengths_nm`) by `factor`; the note says what, by
/// what, and its value now (`ozone x1.25: 2.166e-6 /m at 550 nm`).
fn scaled(what: &str, factor: f64, wavelengths_nm: &[f64], values: &mut [f64]) -> String {
    scale(values, factor);
    format!(
        "{what} x{factor:.2}: {:.3e} /m at 550 nm",
        at_550(wavelengths_nm, values)
    )
}

/// A spectral coefficient at 550 nm (linear between samples).
fn at_550(wavelengths_nm: &[f64], values: &[f64]) -> f64 {
    skyscatter::atmosphere::spectra::interpolate(wavelengths_nm, values, 550.0)
}

/// What the viewer shows of an air before its Bruneton tables exist: the air's bands and
/// Hillaire's tables of them.
pub struct FastAir {
    pub band: BandAtmosphere,
    pub luts: HillaireLuts,
}

impl FastAir {
    /// Hillaire's tables of `atmosphere` (validated), built now (milliseconds).
    pub fn new(atmosphere: &Atmosphere) -> FastAir {
        let band = atmosphere.rgb();
        let luts = HillaireLuts::build(&band, &fast_method().options);
        FastAir { band, luts }
    }

    /// The direction table of a camera at `position` with the sun along `sun`, marched.
    pub fn table(&self, position: glam::DVec3, sun: glam::DVec3) -> DirectionTable {
        Marcher::new(&self.band, &self.luts).direction_table(position, sun, fast_method().size)
    }

    /// Renders `camera`'s frame from `table` (this air's, for the camera's position) into
    /// `pixels`, through `matrices`, at the fast method's rate.
    pub fn render(
        &self,
        table: &DirectionTable,
        camera: &Camera,
        matrices: Option<&ColourMatrices>,
        tone: &ToneMapping,
        pixels: &mut [u32],
    ) {
        let base = self.luts.base(&self.band, matrices);
        let options = FrameOptions::default();
        Frame::from_table(base, table, camera, Projection::Perspective, options)
            .with_rate(fast_method().rate)
            .render_display_only(tone, pixels);
    }
}

/// The fast method, as the report's [`LIVE_FAST_SETTING`] defines it.
#[derive(Clone, Copy)]
pub struct FastMethod {
    /// The direction table's size.
    pub size: DirectionTableSize,
    /// Hillaire's options of the march.
    pub options: HillaireOptions,
    /// The rate the frame reads the table at.
    pub rate: ShadingRate,
}

/// The fast method of the report's [`LIVE_FAST_SETTING`] (read once).
pub fn fast_method() -> FastMethod {
    static METHOD: std::sync::OnceLock<FastMethod> = std::sync::OnceLock::new();
    *METHOD.get_or_init(|| {
        let method = report::setting_named(LIVE_FAST_SETTING)
            .expect("the report has the live fast setting")
            .frame;
        match (method.table, method.hillaire) {
            (Some(size), Some(options)) => FastMethod {
                size,
                options,
                rate: method.rate,
            },
            _ => unreachable!("{LIVE_FAST_SETTING} is a Hillaire setting"),
        }
    })
}

/// What a refinement delivers: the Bruneton tables of an air and its colour matrices.
pub struct Refined {
    pub tables: TableSet,
    pub matrices: ColourMatrices,
    /// Wall time (ms) from the start of the job (the viewer prints it).
    pub ms: f64,
}

/// A refinement asked for: its generation, the air, the options and whether to use the
/// table cache.
type Request = (u64, Atmosphere, PrecomputeOptions, bool);

/// What the viewer and the refinement worker share.
struct Shared {
    /// The newest request not yet taken by the worker.
    request: Mutex<Option<Request>>,
    wake: Condvar,
    /// The newest generation asked for: a job of an older one stops at its next stage.
    latest: AtomicU64,
    /// Whether the worker is computing a job.
    busy: AtomicBool,
    quit: AtomicBool,
}

/// The background refinement: one worker thread that computes the newest request on a pool
/// of low-priority threads; a newer request cancels the job running (at its next stage) and
/// replaces any request still waiting, so at most one job computes at a time.
pub struct Refiner {
    shared: Arc<Shared>,
    results: Receiver<(u64, Result<Refined, String>)>,
    worker: Option<JoinHandle<()>>,
    generation: u64,
    /// Read and write the table cache.
    pub use_cache: bool,
}

/// Lowers the calling thread to nice 19 (Linux: `renice` of its thread id, read from
/// `/proc/thread-self`); elsewhere, or if that fails, the thread keeps its priority.
fn lower_this_thread() {
    let Ok(link) = std::fs::read_link("/proc/thread-self") else {
        return;
    };
    let Some(tid) = link
        .file_name()
        .and_then(|t| t.to_str())
        .map(str::to_string)
    else {
        return;
    };
    let _ = std::process::Command::new("renice")
        .args(["-n", "19", "-p", &tid])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status();
}

impl Refiner {
    /// A refiner with `threads` low-priority threads.
    pub fn new(threads: usize) -> Result<Refiner, String> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|i| format!("skyscatter-refine-{i}"))
            .start_handler(|_| lower_this_thread())
            .build()
            .map_err(|e| format!("cannot start the refinement threads: {e}"))?;
        let shared = Arc::new(Shared {
            request: Mutex::new(None),
            wake: Condvar::new(),
            latest: AtomicU64::new(0),
            busy: AtomicBool::new(false),
            quit: AtomicBool::new(false),
        });
        let (sender, results) = channel();
        let worker_shared = shared.clone();
        let worker = std::thread::Builder::new()
            .name("skyscatter-refine".to_string())
            .spawn(move || work(&worker_shared, &pool, &sender))
            .map_err(|e| format!("cannot start the refinement thread: {e}"))?;
        Ok(Refiner {
            shared,
            results,
            worker: Some(worker),
            generation: 0,
            use_cache: true,
        })
    }

    /// Asks for the refinement of `atmosphere` (validated) with `options`, superseding every
    /// older request; returns its generation.
    pub fn start(&mut self, atmosphere: &Atmosphere, options: PrecomputeOptions) -> u64 {
        self.generation += 1;
        let shared = &self.shared;
        shared.latest.store(self.generation, Ordering::SeqCst);
        let mut request = shared.request.lock().unwrap_or_else(|e| e.into_inner());
        *request = Some((self.generation, atmosphere.clone(), options, self.use_cache));
        shared.wake.notify_one();
        self.generation
    }

    /// The newest request's result once it is there (`None` while it runs); results of
    /// superseded requests are dropped.
    pub fn poll(&mut self) -> Option<Result<Refined, String>> {
        let mut delivered = None;
        while let Ok((generation, outcome)) = self.results.try_recv() {
            if generation == self.generation {
                delivered = Some(outcome);
            }
        }
        delivered
    }

    /// Jobs computing or waiting (0, 1 or 2: the one running and the newest request).
    pub fn running(&self) -> usize {
        let waiting = self
            .shared
            .request
            .lock()
            .map(|r| r.is_some())
            .unwrap_or(false);
        usize::from(self.shared.busy.load(Ordering::SeqCst)) + usize::from(waiting)
    }

    /// Cancels every job and stops the worker.
    pub fn cancel_all(&mut self) {
        self.shared.quit.store(true, Ordering::SeqCst);
        self.shared.latest.store(u64::MAX, Ordering::SeqCst);
        {
            let mut request = self
                .shared
                .request
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            *request = None;
        }
        self.shared.wake.notify_one();
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

impl Drop for Refiner {
    fn drop(&mut self) {
        self.cancel_all();
    }
}

/// The worker: waits for a request, computes it on `pool` unless superseded, sends the
/// outcome with its generation; until asked to quit.
fn work(
    shared: &Shared,
    pool: &rayon::ThreadPool,
    results: &std::sync::mpsc::Sender<(u64, Result<Refined, String>)>,
) {
    loop {
        let (generation, atmosphere, options, use_cache) = {
            let mut request = shared.request.lock().unwrap_or_else(|e| e.into_inner());
            loop {
                if shared.quit.load(Ordering::SeqCst) {
                    return;
                }
                if let Some(r) = request.take() {
                    break r;
                }
                request = shared.wake.wait(request).unwrap_or_else(|e| e.into_inner());
            }
        };
        shared.busy.store(true, Ordering::SeqCst);
        let start = Instant::now();
        let cancelled = || shared.latest.load(Ordering::SeqCst) != generation;
        let outcome = pool.install(|| refine(&atmosphere, &options, &cancelled, use_cache));
        shared.busy.store(false, Ordering::SeqCst);
        let outcome = outcome.map(|(tables, matrices)| Refined {
            tables,
            matrices,
            ms: start.elapsed().as_secs_f64() * 1e3,
        });
        if results.send((generation, outcome)).is_err() {
            return;
        }
    }
}

/// The colour matrices and Bruneton tables of `atmosphere` (from the cache if `use_cache` and
/// there), unless `cancel` is raised first: `Err("cancelled")`, or why they cannot be made.
fn refine(
    atmosphere: &Atmosphere,
    options: &PrecomputeOptions,
    cancelled: &(dyn Fn() -> bool + Sync),
    use_cache: bool,
) -> Result<(TableSet, ColourMatrices), String> {
    if cancelled() {
        return Err("cancelled".to_string());
    }
    let matrices = fit_rgb_colours(atmosphere);
    let band = atmosphere.rgb();
    let compute = || {
        precompute::precompute_unless_cancelled(&band, options, &|_| {}, cancelled)
            .map(|(t, _)| t)
            .map_err(|e| match e {
                PrecomputeError::Cancelled => "cancelled".to_string(),
                e => e.to_string(),
            })
    };
    let tables = if use_cache {
        cache::load_or_compute(precompute::parameter_hash(&band, options), compute)?.0
    } else {
        compute()?
    };
    Ok((tables, matrices))
}

/// The name of the air as a scene file in the working directory: `skyscatter-LABEL-N.toml`
/// with the first N not yet taken.
pub fn scene_file_name(air: &Air) -> std::path::PathBuf {
    let stem: String = air
        .label()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    let stem = stem.trim_matches('-').replace("--", "-");
    (1..)
        .map(|n| std::path::PathBuf::from(format!("skyscatter-{stem}-{n}.toml")))
        .find(|p| !p.exists())
        .expect("some file name is free")
}

/// Writes `air` as a TOML scene file ([`skyscatter::atmosphere::Scene`]) in the working
/// directory; returns its name.
pub fn save_scene(air: &Air) -> Result<std::path::PathBuf, String> {
    let path = scene_file_name(air);
    let mut atmosphere = air.atmosphere.clone();
    atmosphere.name = air.label();
    let text = skyscatter::atmosphere::Scene { atmosphere }.to_toml();
    std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

/// What the viewer shows of an edited air until its Bruneton tables come: Hillaire's tables
/// of the air and the direction table of the last camera position and sun.
#[derive(Default)]
pub struct FastView {
    pub air: Option<FastAir>,
    table: Option<DirectionTable>,
}

impl FastView {
    /// The fast frame of `atmosphere` (validated): its Hillaire tables, no direction table yet.
    pub fn of(atmosphere: &Atmosphere) -> FastView {
        FastView {
            air: Some(FastAir::new(atmosphere)),
            table: None,
        }
    }

    /// Renders `camera`'s fast frame into `pixels` through `matrices` (the direction table
    /// rebuilt if the camera moved or the sun did); false when there is no fast air.
    pub fn render(
        &mut self,
        camera: &Camera,
        sun: glam::DVec3,
        matrices: Option<&ColourMatrices>,
        tone: &ToneMapping,
        pixels: &mut [u32],
    ) -> bool {
        let Some(fast) = &self.air else {
            return false;
        };
        let position = skyscatter::render::shade::clamp_camera(&fast.luts.shell, camera.position);
        let current = self
            .table
            .as_ref()
            .is_some_and(|t| t.position() == position && t.sun() == sun);
        if !current {
            self.table = Some(fast.table(camera.position, sun));
        }
        let table = self.table.as_ref().expect("built above");
        fast.render(table, camera, matrices, tone, pixels);
        true
    }

    /// Whether every value the fast frame reads (Hillaire's tables and the direction table)
    /// is finite and non-negative.
    pub fn is_finite(&self) -> bool {
        let ok = |data: &[f32]| data.iter().all(|x| x.is_finite() && *x >= 0.0);
        let Some(fast) = &self.air else {
            return true;
        };
        let l = &fast.luts;
        ok(&l.transmittance.optical_depth().data)
            && ok(&l.multiple_scattering.data)
            && ok(&l.sky_irradiance.data)
            && self
                .table
                .as_ref()
                .is_none_or(|t| t.grid().texels().iter().all(|x| ok(&x.to_array())))
    }
}

/// The viewer's editing session: the air, why it cannot be edited (if so), the refinement and
/// the last message for the title and the overlay.
pub struct Session {
    pub air: Air,
    /// `Some(reason)` where edits are off (`--tables FILE`, a spectral mode other than RGB).
    pub locked: Option<&'static str>,
    pub options: PrecomputeOptions,
    pub refiner: Refiner,
    pub refining: bool,
    /// Why the newest refinement failed (shown in the title).
    pub failure: Option<String>,
    /// The last edit's or save's message and when it was made.
    pub note: Option<(String, Instant)>,
    /// Edits applied, and the most refinement jobs ever running at once.
    pub edits: u64,
    pub most_running: usize,
}

impl Session {
    /// The session of `air` refined with `options`.
    pub fn new(
        air: Air,
        options: PrecomputeOptions,
        locked: Option<&'static str>,
    ) -> Result<Session, String> {
        Ok(Session {
            air,
            locked,
            options,
            refiner: Refiner::new(2)?,
            refining: false,
            failure: None,
            note: None,
            edits: 0,
            most_running: 0,
        })
    }

    fn say(&mut self, note: String) {
        self.note = Some((note, Instant::now()));
    }

    /// Applies `edit`: true if the air changed (the caller then shows it through the fast
    /// method and this session starts its refinement); a refused edit leaves a note.
    pub fn edit(&mut self, edit: Edit) -> bool {
        if let Some(reason) = self.locked {
            self.say(format!("editing is off: {reason}"));
            return false;
        }
        match apply(&self.air, edit) {
            Ok((next, what)) => {
                self.air = next;
                self.say(what);
                self.edits += 1;
                self.refine(self.options);
                true
            }
            Err(e) => {
                self.say(e);
                false
            }
        }
    }

    /// Starts the refinement of the air with `options` (superseding any running).
    pub fn refine(&mut self, options: PrecomputeOptions) {
        self.options = options;
        self.failure = None;
        self.refiner.start(&self.air.atmosphere, self.options);
        self.refining = true;
        self.most_running = self.most_running.max(self.refiner.running());
    }

    /// The newest refinement's tables once they are there; a failure is kept for the title.
    pub fn poll(&mut self) -> Option<Refined> {
        if !self.refining {
            return None;
        }
        match self.refiner.poll()? {
            Ok(refined) => {
                self.refining = false;
                Some(refined)
            }
            Err(e) => {
                self.refining = false;
                self.failure = Some(e);
                None
            }
        }
    }

    /// Writes the air as a scene file (Ctrl+S) and notes its name.
    pub fn save(&mut self) {
        let note = match save_scene(&self.air) {
            Ok(path) => {
                println!("saved {}", path.display());
                format!("saved {}", path.display())
            }
            Err(e) => e,
        };
        self.say(note);
    }

    /// The message of the last edit while it is fresh (3 s).
    pub fn fresh_note(&self) -> Option<&str> {
        self.note
            .as_ref()
            .filter(|(_, at)| at.elapsed().as_secs_f64() < 3.0)
            .map(|(n, _)| n.as_str())
    }

    /// The title's part about the air: `earth (edited) | Hillaire 2020 | refining`.
    pub fn title(&self, fast: bool) -> String {
        let method = if fast {
            "Hillaire 2020"
        } else {
            "Bruneton tables"
        };
        let mut t = format!("{} | {method}", self.air.label());
        if self.refining {
            t.push_str(" | refining");
        }
        if let Some(e) = &self.failure {
            t.push_str(&format!(" | no tables: {e}"));
        }
        t
    }
}

/// A random edit of the soak (`view --edit-soak`): any key's step, either direction.
pub fn random_edit(rng: &mut skyscatter::testing::SplitMix64) -> Edit {
    let up = rng.below(2) == 0;
    let (factor, step, turn) = if up {
        (1.25, 0.05, 1)
    } else {
        (0.8, -0.05, -1)
    };
    match rng.below(15) {
        0..=2 => Edit::Aerosol(factor),
        3..=4 => Edit::Rayleigh(factor),
        5..=6 => Edit::MieG(step),
        7..=8 => Edit::Ozone(factor),
        9..=10 => Edit::Albedo(step),
        11..=13 => Edit::Preset(turn),
        _ => Edit::Reset,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edits_change_what_they_name_and_shift_reverses_them() {
        let air = Air::preset("earth").unwrap();
        let (up, _) = apply(&air, Edit::Aerosol(1.25)).unwrap();
        let (back, _) = apply(&up, Edit::Aerosol(1.0 / 1.25)).unwrap();
        let e = &air.atmosphere.spectrum.mie_extinction_per_m;
        let b = &back.atmosphere.spectrum.mie_extinction_per_m;
        assert!(e
            .iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-15 * x.abs()));
        assert_eq!(up.label(), "earth (edited)");
        let (g, _) = apply(&air, Edit::MieG(0.5)).unwrap();
        assert_eq!(g.atmosphere.mie_phase_g, 0.99);
        let (white, _) = apply(&air, Edit::Albedo(2.0)).unwrap();
        assert!(white
            .atmosphere
            .spectrum
            .ground_albedo
            .iter()
            .all(|a| *a == 1.0));
        let (mars, what) = apply(&up, Edit::Preset(1)).unwrap();
        assert_eq!(
            (mars.label().as_str(), what.as_str()),
            ("mars", "preset mars")
        );
        let (haze, _) = apply(&air, Edit::Preset(-1)).unwrap();
        assert_eq!(haze.preset, "dense-haze");
        let (reset, _) = apply(&up, Edit::Reset).unwrap();
        assert_eq!(reset, air);
    }

    #[test]
    fn an_edit_past_the_limits_is_refused_with_the_reason() {
        let mut air = Air::preset("earth").unwrap();
        let mut refused = None;
        for _ in 0..200 {
            match apply(&air, Edit::Aerosol(1.25)) {
                Ok((next, _)) => air = next,
                Err(e) => {
                    refused = Some(e);
                    break;
                }
            }
        }
        let e = refused.expect("aerosols cannot grow for ever");
        assert!(e.contains("mie_extinction_per_m"), "{e}");
        air.atmosphere.validate().unwrap();
    }

    /// The air after pressing one key `presses` times from the Earth (a refused press is
    /// skipped, as the viewer skips it).
    fn pressed(edit: Edit, presses: usize) -> Air {
        let mut air = Air::preset("earth").unwrap();
        for _ in 0..presses {
            if let Ok((next, _)) = apply(&air, edit) {
                air = next;
            }
        }
        air
    }

    /// The bad edits of issue 16 made with the keys (G to +0.99 and -0.99, O down to almost
    /// no ozone, B to a white ground, M 31 times: aerosols x1009): every value the fast frame
    /// reads is finite and non-negative on every named view, and so are its pixels' inputs.
    #[test]
    fn bad_edits_keep_the_fast_frame_finite_and_non_negative() {
        let airs = [
            ("g +0.99", pressed(Edit::MieG(0.05), 40)),
            ("g -0.99", pressed(Edit::MieG(-0.05), 40)),
            ("ozone / 1.25^100", pressed(Edit::Ozone(0.8), 100)),
            ("albedo 1", pressed(Edit::Albedo(0.05), 30)),
            ("aerosol x1.25^31", pressed(Edit::Aerosol(1.25), 31)),
        ];
        assert_eq!(airs[0].1.atmosphere.mie_phase_g, 0.99);
        assert_eq!(airs[1].1.atmosphere.mie_phase_g, -0.99);
        assert!(airs[3]
            .1
            .atmosphere
            .spectrum
            .ground_albedo
            .iter()
            .all(|&a| a == 1.0));
        let earth = Air::preset("earth").unwrap().atmosphere;
        let fog = at_550(
            &airs[4].1.atmosphere.spectrum.wavelengths_nm,
            &airs[4].1.atmosphere.spectrum.mie_extinction_per_m,
        ) / at_550(
            &earth.spectrum.wavelengths_nm,
            &earth.spectrum.mie_extinction_per_m,
        );
        assert!(fog > 1000.0, "aerosols x{fog}");
        let (w, h) = (48, 27);
        let tone = ToneMapping::default();
        for (name, air) in &airs {
            let mut fast = FastView {
                air: Some(FastAir::new(&air.atmosphere)),
                table: None,
            };
            let matrices = fit_rgb_colours(&air.atmosphere);
            for (view_name, view) in skyscatter::render::camera::NAMED_VIEWS {
                let camera = Camera::new(view, air.atmosphere.bottom_radius_km, w, h);
                let sun = skyscatter::render::camera::sun_direction(view);
                let mut pixels = vec![0u32; w * h];
                assert!(fast.render(&camera, sun, Some(&matrices), &tone, &mut pixels));
                assert!(fast.is_finite(), "{name}, {view_name}");
            }
        }
    }

    /// The fast frame at its reduced rate shows what the same direction table read at every
    /// pixel shows, on every named view of Earth and Mars: display codes within 0.25 on
    /// average and 2 at any pixel (the sky between shading points is smooth, and tiles with
    /// an edge are read at every pixel).
    #[test]
    fn the_fast_frame_at_its_rate_matches_the_table_read_at_every_pixel() {
        let rate = fast_method().rate;
        assert_ne!(
            rate,
            ShadingRate::Full,
            "the fast frame is at a reduced rate"
        );
        let (w, h) = (320, 180);
        let tone = ToneMapping::default();
        for preset in ["earth", "mars"] {
            let air = Air::preset(preset).unwrap();
            let fast = FastAir::new(&air.atmosphere);
            let matrices = fit_rgb_colours(&air.atmosphere);
            for (view_name, view) in skyscatter::render::camera::NAMED_VIEWS {
                let camera = Camera::new(view, fast.band.bottom_radius_km, w, h);
                let sun = skyscatter::render::camera::sun_direction(view);
                let table = fast.table(camera.position, sun);
                let mut reduced = vec![0u32; w * h];
                fast.render(&table, &camera, Some(&matrices), &tone, &mut reduced);
                let base = fast.luts.base(&fast.band, Some(&matrices));
                let options = FrameOptions::default();
                let mut every = vec![0u32; w * h];
                Frame::from_table(base, &table, &camera, Projection::Perspective, options)
                    .render_display_only(&tone, &mut every);
                let channels = |p: u32| [(p >> 16) & 255, (p >> 8) & 255, p & 255];
                let diffs: Vec<u32> = reduced
                    .iter()
                    .zip(&every)
                    .flat_map(|(a, b)| {
                        let (a, b) = (channels(*a), channels(*b));
                        [0, 1, 2].map(|c| a[c].abs_diff(b[c]))
                    })
                    .collect();
                let worst = diffs.iter().max().copied().unwrap_or(0);
                let mean = diffs.iter().sum::<u32>() as f64 / diffs.len() as f64;
                let what = format!("{preset} {view_name}: mean {mean:.3}, worst {worst} codes");
                assert!(mean <= 0.25 && worst <= 2, "{what}");
            }
        }
    }

    /// A refinement that cannot be computed says why in the title, and the session goes on
    /// (the fast frame stays); dense fog at small tables either refines to finite tables or
    /// says why too.
    #[test]
    fn a_refinement_that_fails_says_why_in_the_title() {
        let impossible = PrecomputeOptions {
            orders: precompute::Orders::Fixed(0),
            ..PrecomputeOptions::default()
        };
        let mut session = Session::new(Air::preset("earth").unwrap(), impossible, None).unwrap();
        session.refiner.use_cache = false;
        assert!(session.edit(Edit::Aerosol(1.25)));
        let start = Instant::now();
        while session.refining {
            assert!(session.poll().is_none(), "no tables can come");
            assert!(start.elapsed().as_secs() < 60, "the refinement never ended");
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let title = session.title(true);
        assert!(
            title.contains("no tables: orders must be at least 1"),
            "{title}"
        );

        let small = PrecomputeOptions {
            sizes: skyscatter::mapping::TableSizes::default().scaled(0.25),
            ..PrecomputeOptions::default()
        };
        let mut session = Session::new(pressed(Edit::Aerosol(1.25), 30), small, None).unwrap();
        session.refiner.use_cache = false;
        assert!(session.edit(Edit::Aerosol(1.25)));
        let start = Instant::now();
        let refined = loop {
            if let Some(r) = session.poll() {
                break Some(r);
            }
            if !session.refining {
                break None;
            }
            assert!(
                start.elapsed().as_secs() < 300,
                "the refinement never ended"
            );
            std::thread::sleep(std::time::Duration::from_millis(10));
        };
        match refined {
            Some(r) => {
                let t = &r.tables;
                let ok = |d: &[f32]| d.iter().all(|x| x.is_finite() && *x >= 0.0);
                assert!(ok(&t.transmittance.optical_depth().data) && ok(&t.irradiance.data));
            }
            None => {
                let title = session.title(true);
                assert!(title.contains("no tables: "), "{title}");
            }
        }
    }

    #[test]
    fn a_saved_scene_reads_back_as_the_same_air() {
        let dir = skyscatter::testing::scratch_dir("live-save");
        let air = apply(&Air::preset("mars").unwrap(), Edit::Ozone(1.25))
            .unwrap()
            .0;
        let text = {
            let mut a = air.atmosphere.clone();
            a.name = air.label();
            skyscatter::atmosphere::Scene { atmosphere: a }.to_toml()
        };
        let path = dir.join("x.toml");
        std::fs::write(&path, text).unwrap();
        let back = skyscatter::atmosphere::Scene::load(&path)
            .unwrap()
            .atmosphere;
        let hash = |a: &Atmosphere| {
            let mut h = skyscatter::hash::Fnv64::default();
            a.rgb().hash_into(&mut h);
            h.finish()
        };
        assert_eq!(hash(&back), hash(&air.atmosphere));
    }

    #[test]
    fn a_newer_job_cancels_the_older_and_nothing_is_left_running() {
        let mut refiner = Refiner::new(1).unwrap();
        refiner.use_cache = false;
        let options = PrecomputeOptions {
            sizes: skyscatter::mapping::TableSizes::default().scaled(0.25),
            ..PrecomputeOptions::default()
        };
        let earth = Atmosphere::preset("earth").unwrap();
        let mars = Atmosphere::preset("mars").unwrap();
        for _ in 0..5 {
            refiner.start(&earth, options);
        }
        refiner.start(&mars, options);
        let start = Instant::now();
        let result = loop {
            if let Some(r) = refiner.poll() {
                break r;
            }
            assert!(
                start.elapsed().as_secs() < 120,
                "the refinement never finished"
            );
            std::thread::sleep(std::time::Duration::from_millis(10));
        };
        let refined = result.unwrap();
        assert_eq!(refined.tables.shell.bottom_radius_km, mars.bottom_radius_km);
        refiner.cancel_all();
        assert_eq!(refiner.running(), 0);
    }
}

//! Support for the crate's tests and benches (unit tests, `tests/*.rs`, `benches/*.rs`): what
//! they would otherwise each carry a copy of. Not part of the library's interface.
//!
//! * [`SplitMix64`]: a seeded stream of pseudo-random numbers (a test's seed fixes its draws).
//! * [`TablesFixture`]: precomputed tables of one atmosphere, computed afresh or once per
//!   process; [`random_table_set`]: a small table set of random values for table-file tests.
//! * [`Cli`]: runs the `skyscatter` binary as a user would (own cache directory, stdin, no
//!   display), with [`text`], [`assert_fails_with`] and [`parse_csv`] / [`column`] to read
//!   what it printed.
//! * [`scratch_dir`] / [`scratch_path`]: per-process temporary directories.

use crate::atmosphere::{stress, Atmosphere, BandAtmosphere};
use crate::mapping::{Shell, TableSizes};
use crate::precompute::{precompute, Orders, PrecomputeOptions};
use crate::reference::rng::splitmix64;
use crate::tables::{
    Precision, ScatteringTable, Table2, Table4, TableSet, TransmittanceTable, CHANNELS,
};
use glam::DVec3;
use std::ffi::{OsStr, OsString};
use std::fmt::Debug;
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::{Mutex, OnceLock};

/// SplitMix64 ([`splitmix64`]) as a stream of test inputs: the same seed gives the same
/// draws on every machine.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The stream whose first draw is `splitmix64` of `seed`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        splitmix64(&mut self.state)
    }

    /// Uniform in [0, 1) from the top 53 bits of one draw.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [0, 1) as an f32, from the top 24 bits of one draw.
    pub fn unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi): `lo + (hi − lo)·unit`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// An integer in [0, n) (one draw modulo `n`; `n` > 0).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    /// One element of `xs` (non-empty), chosen by [`below`](Self::below).
    pub fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len() as u64) as usize]
    }

    /// Uniform on the unit sphere: z = 2u₁ − 1, φ = 2π u₂.
    pub fn direction(&mut self) -> DVec3 {
        let z = 2.0 * self.unit() - 1.0;
        let phi = std::f64::consts::TAU * self.unit();
        let s = (1.0 - z * z).max(0.0).sqrt();
        DVec3::new(s * phi.cos(), s * phi.sin(), z)
    }
}

/// Precomputed RGB tables of one atmosphere, as the tests and benches use them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TablesFixture {
    /// A preset (`earth`, `mars`, `dense-haze`) or a stress atmosphere (`atmosphere::stress`).
    pub atmosphere: &'static str,
    /// Factor on every default table size ([`TableSizes::scaled`]).
    pub size_scale: f64,
    /// Scattering orders summed (fixed).
    pub orders: u32,
    /// Precision of the 4D tables.
    pub precision: Precision,
}

impl TablesFixture {
    /// Earth tables at `size_scale` × the default sizes.
    pub const fn earth(size_scale: f64, orders: u32, precision: Precision) -> TablesFixture {
        TablesFixture {
            atmosphere: "earth",
            size_scale,
            orders,
            precision,
        }
    }

    /// The atmosphere, in its three RGB bands.
    pub fn band_atmosphere(&self) -> BandAtmosphere {
        Atmosphere::preset(self.atmosphere)
            .or_else(|_| stress::by_name(self.atmosphere))
            .unwrap_or_else(|e| panic!("fixture atmosphere {}: {e}", self.atmosphere))
            .rgb()
    }

    /// The precomputation options of these tables.
    pub fn options(&self) -> PrecomputeOptions {
        PrecomputeOptions {
            sizes: TableSizes::default().scaled(self.size_scale),
            orders: Orders::Fixed(self.orders),
            precision: self.precision,
            ..PrecomputeOptions::default()
        }
    }

    /// The atmosphere and its tables, computed now.
    pub fn compute(&self) -> (BandAtmosphere, TableSet) {
        let atm = self.band_atmosphere();
        let (tables, _) = precompute(&atm, &self.options(), &|_| {})
            .unwrap_or_else(|e| panic!("fixture {self:?}: {e}"));
        (atm, tables)
    }

    /// The same, computed once per process (test binary) and shared by all its tests.
    pub fn shared(&self) -> &'static (BandAtmosphere, TableSet) {
        self.shared_as(self.precision)
    }

    /// The shared tables converted to `precision` with [`TableSet::with_precision`] (once per
    /// process; the shared tables themselves when `precision` is the fixture's).
    pub fn shared_as(&self, precision: Precision) -> &'static (BandAtmosphere, TableSet) {
        type Slot = OnceLock<(BandAtmosphere, TableSet)>;
        // One slot per (fixture, precision), leaked: fixtures live as long as the process.
        static SLOTS: Mutex<Vec<(TablesFixture, Precision, &'static Slot)>> =
            Mutex::new(Vec::new());
        let slot = {
            let mut slots = SLOTS.lock().unwrap_or_else(|e| e.into_inner());
            match slots.iter().find(|(f, p, _)| f == self && *p == precision) {
                Some(&(_, _, slot)) => slot,
                None => {
                    let slot: &'static Slot = Box::leak(Box::default());
                    slots.push((*self, precision, slot));
                    slot
                }
            }
        };
        slot.get_or_init(|| {
            if precision == self.precision {
                self.compute()
            } else {
                let (atm, tables) = self.shared();
                (atm.clone(), tables.with_precision(precision))
            }
        })
    }
}

/// A table set of `sizes` (valid) whose values are pseudo-random and finite, for table-file
/// tests: every element is `values.start + (values.end − values.start)·u` with
/// `u = SplitMix64::new(seed).unit_f32()`, drawn through transmittance, irradiance,
/// scattering and single Mie scattering in that order; the 4D tables are converted to
/// `precision`. Shell 6360–6420 km with `mu_s_min` −0.2, 4 orders.
pub fn random_table_set(
    sizes: TableSizes,
    precision: Precision,
    seed: u64,
    values: Range<f32>,
    parameter_hash: u64,
) -> TableSet {
    sizes
        .validate()
        .unwrap_or_else(|e| panic!("random_table_set: {e}"));
    let mut rng = SplitMix64::new(seed);
    let span = values.end - values.start;
    let mut draw = |n: usize| {
        (0..n)
            .map(|_| values.start + span * rng.unit_f32())
            .collect::<Vec<f32>>()
    };
    let transmittance = draw(sizes.transmittance_mu * sizes.transmittance_r * CHANNELS);
    let irradiance = draw(sizes.irradiance_mu_s * sizes.irradiance_r * CHANNELS);
    let scattering = draw(sizes.scattering_texels() * CHANNELS);
    let mie = draw(sizes.scattering_texels() * CHANNELS);
    let table4 = |data| Table4 {
        n_r: sizes.scattering_r,
        n_mu: sizes.scattering_mu,
        n_mu_s: sizes.scattering_mu_s,
        n_nu: sizes.scattering_nu,
        scale_log2: 0,
        data,
    };
    TableSet {
        shell: Shell::new(6360.0, 6420.0, -0.2),
        sizes,
        parameter_hash,
        orders: 4,
        transmittance: TransmittanceTable::from_optical_depth(Table2 {
            width: sizes.transmittance_mu,
            height: sizes.transmittance_r,
            data: transmittance,
        }),
        irradiance: Table2 {
            width: sizes.irradiance_mu_s,
            height: sizes.irradiance_r,
            data: irradiance,
        },
        scattering: ScatteringTable::from_f32(table4(scattering), precision),
        single_mie_scattering: ScatteringTable::from_f32(table4(mie), precision),
    }
}

/// `skyscatter-NAME-PID` in the system's temporary directory, with nothing there (a leftover
/// of an earlier process with the same id is removed); for a directory the test expects
/// the binary or the library to create.
pub fn scratch_path(name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("skyscatter-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&path);
    path
}

/// [`scratch_path`], created empty.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = scratch_path(name);
    std::fs::create_dir_all(&dir)
        .unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    dir
}

/// Runs the `skyscatter` binary as a user would, for the command-line tests.
///
/// The binary's path comes from the test (`env!("CARGO_BIN_EXE_skyscatter")` exists only in
/// integration tests). Every run gets the table cache directory given here
/// (`SKYSCATTER_CACHE_DIR`), piped stdout and stderr, and no `DISPLAY`, so that no run opens
/// a window on the developer's screen (a [`wrapped`](Cli::wrapped) run under `xvfb-run`
/// gets that server's display).
#[derive(Clone, Debug)]
pub struct Cli {
    /// The program started: the binary, or the wrapper that starts it.
    program: PathBuf,
    /// Arguments before the command line of the binary (the wrapper's, then the binary).
    prefix: Vec<OsString>,
    cache_dir: PathBuf,
}

impl Cli {
    /// The binary at `binary`, with its table cache in `cache_dir`.
    pub fn new(binary: impl Into<PathBuf>, cache_dir: impl Into<PathBuf>) -> Cli {
        Cli {
            program: binary.into(),
            prefix: Vec::new(),
            cache_dir: cache_dir.into(),
        }
    }

    /// The same binary started as `wrapper WRAPPER_ARGS… BINARY ARGS…` (e.g. `xvfb-run -a`).
    pub fn wrapped(&self, wrapper: &Path, wrapper_args: &[&str]) -> Cli {
        let mut prefix: Vec<OsString> = wrapper_args.iter().map(OsString::from).collect();
        prefix.push(self.program.clone().into_os_string());
        prefix.extend(self.prefix.iter().cloned());
        Cli {
            program: wrapper.to_path_buf(),
            prefix,
            cache_dir: self.cache_dir.clone(),
        }
    }

    /// Runs the binary with `args` and an empty stdin; waits for it to exit.
    pub fn run<I, S>(&self, args: I) -> Output
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        self.run_with_input(args, "")
    }

    /// Runs the binary with `args`, writes `stdin` to its standard input and closes it; waits
    /// for it to exit.
    pub fn run_with_input<I, S>(&self, args: I, stdin: &str) -> Output
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        let mut child = Command::new(&self.program)
            .args(&self.prefix)
            .args(args)
            .env("SKYSCATTER_CACHE_DIR", &self.cache_dir)
            .env_remove("DISPLAY")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", self.program.display()));
        // The command may exit (on a bad option) before reading its input: ignore a broken pipe.
        if let Some(mut input) = child.stdin.take() {
            let _ = input.write_all(stdin.as_bytes());
        }
        child
            .wait_with_output()
            .unwrap_or_else(|e| panic!("waiting for {}: {e}", self.program.display()))
    }
}

/// Bytes a command printed, as text (invalid UTF-8 replaced).
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Asserts that the run exited with `code` and that its stderr contains `needle`; `case`
/// names the run in the failure message.
pub fn assert_fails_with(out: &Output, code: i32, needle: &str, case: impl Debug) {
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{case:?}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{case:?}: no '{needle}' in: {stderr}"
    );
}

/// The header and the rows of numbers of a CSV text such as `skyscatter probe` prints.
pub fn parse_csv(csv: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = csv.lines();
    let header = lines
        .next()
        .unwrap_or_else(|| panic!("no CSV header in {csv:?}"))
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|line| {
            line.split(',')
                .map(|x| {
                    x.parse::<f64>()
                        .unwrap_or_else(|e| panic!("{x:?} in line {line:?}: {e}"))
                })
                .collect()
        })
        .collect();
    (header, rows)
}

/// Index of the column called `name`.
pub fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_draws_the_published_sequence() {
        // Vigna's splitmix64.c from state 0: e220a8397b1dcdaf, 6e789e6aa1b965f4, ...
        let mut rng = SplitMix64::new(0);
        assert_eq!(rng.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(rng.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        let x = b.next_u64();
        assert_eq!(a.unit(), (x >> 11) as f64 / (1u64 << 53) as f64);
        let u = a.range(2.0, 3.0);
        assert!((2.0..3.0).contains(&u), "{u}");
        assert!(a.below(5) < 5);
        assert!([3, 4].contains(&a.pick(&[3, 4])));
        assert!((a.direction().length() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn random_table_sets_follow_their_seed_and_range() {
        let sizes = TableSizes::default().scaled(0.125);
        let a = random_table_set(sizes, Precision::F32, 3, -1.0..3.0, 9);
        let b = random_table_set(sizes, Precision::F32, 3, -1.0..3.0, 9);
        assert_eq!(a, b);
        assert_eq!(a.parameter_hash, 9);
        assert!(a
            .transmittance
            .optical_depth()
            .data
            .iter()
            .all(|x| (-1.0..3.0).contains(x)));
        assert_ne!(a, random_table_set(sizes, Precision::F32, 4, -1.0..3.0, 9));
        let half = random_table_set(sizes, Precision::F16, 3, -1.0..3.0, 9);
        assert_eq!(half.precision(), Precision::F16);
    }

    #[test]
    fn csv_columns_are_found_by_name() {
        let (header, rows) = parse_csv("a,b\n1,2.5\n-3,4\n");
        assert_eq!(column(&header, "b"), 1);
        assert_eq!(rows, vec![vec![1.0, 2.5], vec![-3.0, 4.0]]);
    }
}

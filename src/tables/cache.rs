//! A directory of table files keyed by parameter hash, so tables computed once are reused.
//!
//! The file for hash `h` is `{h:016x}.sstab` in [`cache_dir`]. [`load_or_compute`] loads it
//! if it is valid and was computed for `h`; otherwise it computes the tables and (re)writes
//! the file atomically (see [`file::save`]). The cache is an optimisation only: an unreadable
//! or unwritable cache never makes the call fail, it is reported in the [`CacheOutcome`].

use super::file::{self, TableFileError};
use super::TableSet;
use std::ffi::OsString;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

/// Environment variable that overrides the cache directory.
pub const CACHE_DIR_ENV: &str = "SKYSCATTER_CACHE_DIR";

/// File name extension of cached table files.
pub const FILE_EXTENSION: &str = "sstab";

/// The cache directory: `$SKYSCATTER_CACHE_DIR` if set, else `$XDG_CACHE_HOME/skyscatter`,
/// else `$HOME/.cache/skyscatter`, else `skyscatter-cache` in [`std::env::temp_dir`].
///
/// Empty variables count as unset; `XDG_CACHE_HOME` and `HOME` must be absolute paths (as
/// the XDG base directory specification requires) or they are ignored. The directory is not
/// created here.
pub fn cache_dir() -> PathBuf {
    cache_dir_from(|name| std::env::var_os(name))
}

/// [`cache_dir`] with the environment given by `var`.
fn cache_dir_from(var: impl Fn(&str) -> Option<OsString>) -> PathBuf {
    let get = |name: &str| var(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(dir) = get(CACHE_DIR_ENV) {
        return dir;
    }
    if let Some(xdg) = get("XDG_CACHE_HOME").filter(|p| p.is_absolute()) {
        return xdg.join("skyscatter");
    }
    if let Some(home) = get("HOME").filter(|p| p.is_absolute()) {
        return home.join(".cache").join("skyscatter");
    }
    std::env::temp_dir().join("skyscatter-cache")
}

/// File name of the cached tables for `hash`: 16 lower-case hex digits and `.sstab`.
pub fn cache_file_name(hash: u64) -> String {
    format!("{hash:016x}.{FILE_EXTENSION}")
}

/// Path of the cached tables for `hash` in [`cache_dir`].
pub fn cache_path(hash: u64) -> PathBuf {
    cache_dir().join(cache_file_name(hash))
}

/// How [`load_or_compute`] obtained the tables.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CacheOutcome {
    /// Loaded from a valid cache file; nothing was computed.
    Hit,
    /// There was no cache file: computed and saved.
    Miss,
    /// The cache file was unusable (the reason is given: corrupt, truncated, another format
    /// version, computed for other parameters, …): recomputed and overwritten.
    Replaced(String),
    /// Computed, but the cache could not be written (the reason is given, including why an
    /// existing file was unusable, if there was one). The returned tables are still valid.
    NotSaved(String),
}

impl CacheOutcome {
    /// Whether the tables were loaded from the cache rather than computed.
    pub fn is_hit(&self) -> bool {
        matches!(self, CacheOutcome::Hit)
    }
}

impl fmt::Display for CacheOutcome {
    /// A one-line description for logs.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CacheOutcome::Hit => f.write_str("loaded from the table cache"),
            CacheOutcome::Miss => f.write_str("computed and saved to the table cache"),
            CacheOutcome::Replaced(reason) => write!(
                f,
                "recomputed and replaced the cached tables, which were unusable: {reason}"
            ),
            CacheOutcome::NotSaved(reason) => {
                write!(f, "computed, but not saved to the table cache: {reason}")
            }
        }
    }
}

/// Loads the tables for `hash` from [`cache_dir`], or computes and caches them.
///
/// See [`load_or_compute_in`].
pub fn load_or_compute<E>(
    hash: u64,
    compute: impl FnOnce() -> Result<TableSet, E>,
) -> Result<(TableSet, CacheOutcome), E> {
    load_or_compute_in(&cache_dir(), hash, compute)
}

/// Loads the tables for `hash` from the cache directory `dir`, or computes and caches them.
///
/// * A valid file for `hash` exists: it is loaded and `compute` is not called
///   ([`CacheOutcome::Hit`]).
/// * There is no file: `compute` runs and its tables are saved ([`CacheOutcome::Miss`]),
///   creating `dir` if needed.
/// * The file is unusable (corrupt, truncated, other version, other parameter hash,
///   unreadable): `compute` runs and the file is overwritten ([`CacheOutcome::Replaced`]).
/// * Saving fails (read-only directory, disk full, or `compute` returned tables whose
///   `parameter_hash` is not `hash`, which would never load back): the computed tables are
///   still returned, with [`CacheOutcome::NotSaved`].
///
/// The only error is the one `compute` returns; the cache itself never fails the call.
pub fn load_or_compute_in<E>(
    dir: &Path,
    hash: u64,
    compute: impl FnOnce() -> Result<TableSet, E>,
) -> Result<(TableSet, CacheOutcome), E> {
    let path = dir.join(cache_file_name(hash));
    let unusable = match file::load_expecting(&path, hash) {
        Ok(set) => return Ok((set, CacheOutcome::Hit)),
        Err(TableFileError::Io { source, .. }) if source.kind() == io::ErrorKind::NotFound => None,
        Err(e) => Some(e.to_string()),
    };
    let set = compute()?;
    let outcome = match (store(dir, &path, hash, &set), unusable) {
        (Ok(()), None) => CacheOutcome::Miss,
        (Ok(()), Some(reason)) => CacheOutcome::Replaced(reason),
        (Err(error), None) => CacheOutcome::NotSaved(error),
        (Err(error), Some(reason)) => CacheOutcome::NotSaved(format!(
            "{error} (the existing cache file was unusable: {reason})"
        )),
    };
    Ok((set, outcome))
}

/// Saves `set` as the cache file `path` for `hash` in `dir`; the error is a plain sentence.
fn store(dir: &Path, path: &Path, hash: u64, set: &TableSet) -> Result<(), String> {
    if set.parameter_hash != hash {
        return Err(format!(
            "the computed tables carry parameter hash {:016x}, not the requested {hash:016x}",
            set.parameter_hash
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| {
        format!(
            "could not create the cache directory {}: {e}",
            dir.display()
        )
    })?;
    file::save(set, path).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::super::Precision;
    use super::*;
    use crate::mapping::TableSizes;
    use crate::testing::{random_table_set, scratch_path};
    use std::cell::Cell;
    use std::collections::HashMap;
    use std::fs;

    /// A path in the temporary directory with nothing there yet.
    fn temp_dir(name: &str) -> PathBuf {
        scratch_path(&format!("cache-test-{name}"))
    }

    /// A small set of random values (seeded by `hash`) whose parameter hash is `hash`.
    fn set_for(hash: u64, precision: Precision) -> TableSet {
        let sizes = TableSizes::default().scaled(0.125);
        random_table_set(sizes, precision, hash, -1.0..3.0, hash)
    }

    #[test]
    fn file_names_are_sixteen_hex_digits() {
        assert_eq!(cache_file_name(0xab), "00000000000000ab.sstab");
        assert_eq!(cache_file_name(u64::MAX), "ffffffffffffffff.sstab");
        assert_eq!(cache_path(1).file_name().unwrap(), "0000000000000001.sstab");
    }

    #[test]
    fn cache_dir_precedence() {
        let env = |pairs: &[(&str, &str)]| {
            let map: HashMap<String, OsString> = pairs
                .iter()
                .map(|(k, v)| (k.to_string(), OsString::from(v)))
                .collect();
            cache_dir_from(move |k| map.get(k).cloned())
        };
        let all = [
            (CACHE_DIR_ENV, "/explicit"),
            ("XDG_CACHE_HOME", "/xdg"),
            ("HOME", "/home/u"),
        ];
        assert_eq!(env(&all), PathBuf::from("/explicit"));
        assert_eq!(env(&all[1..]), PathBuf::from("/xdg/skyscatter"));
        assert_eq!(env(&all[2..]), PathBuf::from("/home/u/.cache/skyscatter"));
        assert_eq!(env(&[]), std::env::temp_dir().join("skyscatter-cache"));
        // Empty values are unset; relative XDG/HOME values are ignored.
        assert_eq!(
            env(&[
                (CACHE_DIR_ENV, ""),
                ("XDG_CACHE_HOME", "rel"),
                ("HOME", "/h")
            ]),
            PathBuf::from("/h/.cache/skyscatter")
        );
        assert_eq!(
            env(&[("HOME", "")]),
            std::env::temp_dir().join("skyscatter-cache")
        );
    }

    #[test]
    fn miss_then_hit() {
        let dir = temp_dir("miss-hit");
        let hash = 0x5eed;
        let calls = Cell::new(0);
        let compute = || {
            calls.set(calls.get() + 1);
            Ok::<_, String>(set_for(hash, Precision::F32))
        };
        let (a, outcome) = load_or_compute_in(&dir, hash, compute).unwrap();
        assert_eq!(outcome, CacheOutcome::Miss);
        assert!(dir.join(cache_file_name(hash)).is_file());
        let (b, outcome) = load_or_compute_in(&dir, hash, compute).unwrap();
        assert_eq!(outcome, CacheOutcome::Hit);
        assert!(outcome.is_hit());
        assert_eq!(a, b);
        assert_eq!(calls.get(), 1, "a hit must not compute");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn corrupt_file_is_replaced() {
        let dir = temp_dir("corrupt");
        let hash = 0xc0;
        let path = dir.join(cache_file_name(hash));
        let compute = || Ok::<_, String>(set_for(hash, Precision::F16));
        load_or_compute_in(&dir, hash, compute).unwrap();
        let mut bytes = fs::read(&path).unwrap();
        let last = bytes.len() - 10;
        bytes[last] ^= 0x40;
        fs::write(&path, &bytes).unwrap();
        let (set, outcome) = load_or_compute_in(&dir, hash, compute).unwrap();
        match &outcome {
            CacheOutcome::Replaced(reason) => assert!(reason.contains("corrupt"), "{reason}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(set, compute().unwrap());
        let (_, outcome) = load_or_compute_in(&dir, hash, compute).unwrap();
        assert_eq!(outcome, CacheOutcome::Hit);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn file_for_other_parameters_is_replaced() {
        let dir = temp_dir("mismatch");
        fs::create_dir_all(&dir).unwrap();
        // A valid file for hash 1 sitting under the name of hash 2.
        file::save(&set_for(1, Precision::F32), dir.join(cache_file_name(2))).unwrap();
        let (set, outcome) =
            load_or_compute_in(&dir, 2, || Ok::<_, String>(set_for(2, Precision::F32))).unwrap();
        assert_eq!(set.parameter_hash, 2);
        match &outcome {
            CacheOutcome::Replaced(reason) => {
                assert!(reason.contains("parameter hash"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            file::load_expecting(dir.join(cache_file_name(2)), 2).unwrap(),
            set
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unwritable_cache_still_returns_the_tables() {
        let dir = temp_dir("unwritable");
        fs::create_dir_all(&dir).unwrap();
        // A directory below a regular file can never be created, even by root.
        let blocker = dir.join("not-a-dir");
        fs::write(&blocker, b"x").unwrap();
        let cache = blocker.join("cache");
        let (set, outcome) =
            load_or_compute_in(&cache, 7, || Ok::<_, String>(set_for(7, Precision::F32))).unwrap();
        assert_eq!(set.parameter_hash, 7);
        match &outcome {
            CacheOutcome::NotSaved(reason) => assert!(reason.contains("cache directory")),
            other => panic!("{other:?}"),
        }
        assert!(outcome.to_string().starts_with("computed, but not saved"));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn tables_with_the_wrong_hash_are_not_saved() {
        let dir = temp_dir("wrong-hash");
        let (set, outcome) =
            load_or_compute_in(&dir, 3, || Ok::<_, String>(set_for(4, Precision::F32))).unwrap();
        assert_eq!(set.parameter_hash, 4);
        assert!(matches!(outcome, CacheOutcome::NotSaved(_)), "{outcome:?}");
        assert!(!dir.join(cache_file_name(3)).exists());
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn compute_errors_propagate_and_write_nothing() {
        let dir = temp_dir("compute-error");
        let result = load_or_compute_in(&dir, 9, || Err::<TableSet, _>("no convergence"));
        assert_eq!(result.unwrap_err(), "no convergence");
        assert!(!dir.join(cache_file_name(9)).exists());
        let _ = fs::remove_dir_all(&dir);
    }
}

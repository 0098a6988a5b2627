//! Output paths: checked before the work that fills them (precomputing tables, rendering,
//! opening a window), so that a mistyped directory costs nothing and is named plainly; and the
//! names of the several files one `--out` stands for ([`with_stem_suffix`]).

use super::Failure;
use std::path::{Path, PathBuf};

/// Fails with "cannot write PATH: reason" (exit code 1) unless a file could be written at
/// `path`: it is not a directory, and its directory exists and accepts a new file. The only
/// reliable test of the latter (permissions, read-only mounts, ACLs all decide) is to create
/// a file, so an empty probe file is created next to `path` and removed at once.
pub fn check_writable(path: &Path) -> Result<(), Failure> {
    let fail =
        |reason: String| Failure::other(format!("cannot write {}: {reason}", path.display()));
    if path.is_dir() {
        return Err(fail("it is a directory".into()));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(fail(format!(
            "{} does not exist or is not a directory",
            dir.display()
        )));
    }
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let probe = dir.join(format!(
        ".skyscatter-write-probe-{}-{nanos}",
        std::process::id()
    ));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(file) => {
            drop(file);
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(fail(e.to_string())),
    }
}

/// `path` with `suffix` appended to its file stem, before the extension
/// (`/x/sky.exr` + `_0007` → `/x/sky_0007.exr`; `sky` + `.t1` → `sky.t1`).
pub fn with_stem_suffix(path: &Path, suffix: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}{suffix}.{}", ext.to_string_lossy()),
        None => format!("{stem}{suffix}"),
    };
    path.with_file_name(name)
}

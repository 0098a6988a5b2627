//! The viewer runs with glibc malloc's mmap threshold fixed (`MALLOC_MMAP_THRESHOLD_`, set by
//! re-executing itself once): by default glibc raises the threshold to the largest block freed
//! (up to 32 MiB), after which the tables of every live edit's refinement are carved from
//! per-thread arenas that keep the memory once the tables are dropped.

/// The environment variable glibc reads at start-up.
const VARIABLE: &str = "MALLOC_MMAP_THRESHOLD_";
/// Blocks of at least this many bytes are mapped on their own and unmapped when freed.
const THRESHOLD_BYTES: &str = "1048576";

/// Re-executes this program with [`VARIABLE`] set, unless it is set already (by the user, or
/// by an earlier pass) or the platform's allocator is not glibc's; returns only if it does
/// not re-execute (a failure is reported and the program goes on as it is).
pub fn fix_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::os::unix::process::CommandExt;
        if std::env::var_os(VARIABLE).is_some() {
            return;
        }
        let Ok(program) = std::env::current_exe() else {
            return;
        };
        let error = std::process::Command::new(program)
            .args(std::env::args_os().skip(1))
            .env(VARIABLE, THRESHOLD_BYTES)
            .exec();
        eprintln!("skyscatter: could not re-execute with {VARIABLE} set ({error}); going on");
    }
}

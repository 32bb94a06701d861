//! Scratch directories and run options for the tests that write files.

use std::path::{Path, PathBuf};
use swimfsi::run::RunOptions;

/// An empty directory `swimfsi-SUITE-PID-NAME` in the system's temporary directory, emptied first if a
/// previous run of the same process id left it; the process id keeps concurrent test runs apart.
pub fn scratch_dir(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swimfsi-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Options of a test run into `out`: no progress bar, and an earlier run's files there are not overwritten.
pub fn run_options(out: &Path) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        force: false,
        progress: None,
    }
}

//! What every CLI test file needs: run the `quasar` binary, and a fresh
//! scratch folder per test.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `quasar ARGS` in `dir` and returns what it did.
pub fn quasar(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quasar"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run quasar")
}

/// An empty folder `quasar-<prefix>-<pid>-<name>` under the system's temp
/// folder (the pid keeps parallel runs of the suite apart).
pub fn temp_dir(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quasar-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

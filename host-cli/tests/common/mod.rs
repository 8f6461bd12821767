//! What the CLI's integration tests share: the binary and its runs, the repository's data
//! files, and scratch folders per test file.
// Each test file is its own crate and uses its own share of these.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `soapfilm` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_soapfilm"))
}

/// Runs `soapfilm args`.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

/// Runs `soapfilm args`, which must succeed.
pub fn ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "soapfilm {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The stdout of `soapfilm args`, which must succeed.
pub fn stdout_of(args: &[&str]) -> String {
    text(&ok(args).stdout)
}

/// A file of the repository's `data/` folder.
pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(name)
}

/// The scratch folder `soapfilm-TAG-PID` in the temporary folder, created if missing.
pub fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("soapfilm-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The scratch folder `soapfilm-TAG-PID`, emptied first.
pub fn fresh_scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("soapfilm-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    scratch(tag)
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Bytes that must be UTF-8 text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

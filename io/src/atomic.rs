//! All-or-nothing writes: every output goes to a temporary file in its folder and is
//! renamed into place once complete, so a failure leaves neither a partial file nor a stray.
//!
//! The files being written are registered, so that a signal handler can call
//! [`abandon_pending`] and leave nothing behind either: no temporary, and no file of a
//! set (a `.gltf` and its `.bin`) whose other files were not yet in place.

use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The files the writes under way have made and would leave if cut short: their
/// temporaries, and the files of a set already renamed into place before the others.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes what the writes under way have made (their temporaries and the files of an
/// incomplete set) and keeps any write from going on: for a signal handler that then
/// exits. Returns whether a write was under way.
pub fn abandon_pending() -> bool {
    let guard = pending();
    for f in guard.iter() {
        let _ = std::fs::remove_file(f);
    }
    let under_way = !guard.is_empty();
    // The lock stays held: a writer blocks at its next step until the process exits.
    std::mem::forget(guard);
    under_way
}

/// Fails unless `path` is absent or a regular file: an output never replaces a device
/// (`/dev/full`, `/dev/null`), a folder or a socket.
pub fn check_target(path: &Path) -> Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => {
            bail!("{}: exists and is not a regular file", path.display())
        }
        _ => Ok(()),
    }
}

/// The temporary file beside `path` that becomes `path` once complete:
/// `.<name>.<pid>.tmp` in the same folder (a rename within one file system).
pub fn temp_of(path: &Path) -> Result<PathBuf> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    Ok(dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    )))
}

/// Writes `bytes` to the temporary file `tmp`, synced to disk.
fn write_temp(tmp: &Path, bytes: &[u8]) -> Result<()> {
    let mut f =
        std::fs::File::create(tmp).with_context(|| format!("{}: cannot create", tmp.display()))?;
    f.write_all(bytes)
        .with_context(|| format!("{}: cannot write", tmp.display()))?;
    f.sync_all()
        .with_context(|| format!("{}: cannot write", tmp.display()))?;
    Ok(())
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    write_all(&[(path, bytes)])
}

/// Writes two files so that either both appear (complete) or neither changes.
pub fn write_pair(first: &Path, a: &[u8], second: &Path, b: &[u8]) -> Result<()> {
    write_all(&[(first, a), (second, b)])
}

/// Writes every `(path, bytes)`: all temporaries first, then the renames in order. On
/// any failure (or a signal, see [`abandon_pending`]) the temporaries are removed, and
/// so are the files already renamed into place: a set of files that belong together
/// appears whole or not at all.
fn write_all(files: &[(&Path, &[u8])]) -> Result<()> {
    for (p, _) in files {
        check_target(p)?;
    }
    let temps = files
        .iter()
        .map(|(p, _)| temp_of(p))
        .collect::<Result<Vec<_>>>()?;
    pending().extend(temps.iter().cloned());
    let mut renamed: Vec<PathBuf> = vec![];
    let result = (|| -> Result<()> {
        for (tmp, (_, bytes)) in temps.iter().zip(files) {
            write_temp(tmp, bytes)?;
        }
        for (tmp, (path, _)) in temps.iter().zip(files) {
            let mut p = pending();
            std::fs::rename(tmp, path)
                .with_context(|| format!("{}: cannot write", path.display()))?;
            // The file stays to be removed if cut short until the whole set is in place.
            if let Some(slot) = p.iter_mut().find(|t| *t == tmp) {
                *slot = path.to_path_buf();
            }
            renamed.push(path.to_path_buf());
        }
        Ok(())
    })();
    if result.is_err() {
        for f in temps.iter().chain(&renamed) {
            let _ = std::fs::remove_file(f);
        }
    }
    pending().retain(|f| !temps.contains(f) && !renamed.contains(f));
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::FileTypeExt;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("soapfilm-io-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_write_leaves_the_file_and_no_temporary() {
        let d = dir("ok");
        write_pair(&d.join("a.gltf"), b"doc", &d.join("a.bin"), b"bin").unwrap();
        assert_eq!(names(&d), ["a.bin", "a.gltf"]);
        assert_eq!(std::fs::read(d.join("a.bin")).unwrap(), b"bin");
    }

    #[test]
    fn a_failed_write_leaves_nothing() {
        let d = dir("fail");
        // The second file cannot be created (its folder is missing) after the first
        // temporary is written: that temporary goes too.
        let e = write_pair(
            &d.join("b.gltf"),
            b"doc",
            &d.join("no").join("b.bin"),
            b"bin",
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("cannot create"), "{e:#}");
        assert!(names(&d).is_empty(), "{:?}", names(&d));
        // A folder in the way of the second file: refused before anything is written.
        std::fs::create_dir_all(d.join("c.bin").join("x")).unwrap();
        let e = write_pair(&d.join("c.gltf"), b"doc", &d.join("c.bin"), b"bin").unwrap_err();
        assert!(
            format!("{e:#}").contains("c.bin: exists and is not a regular file"),
            "{e:#}"
        );
        assert_eq!(names(&d), ["c.bin"]);
        // A device is never replaced (as root, a rename onto /dev/full would).
        let e = write_atomically(Path::new("/dev/null"), b"x").unwrap_err();
        assert!(format!("{e:#}").contains("is not a regular file"), "{e:#}");
        assert!(std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device());
        // An unwritable folder: nothing is created.
        let e = write_atomically(&d.join("missing").join("c.obj"), b"x").unwrap_err();
        assert!(format!("{e:#}").contains("cannot create"), "{e:#}");
    }
}

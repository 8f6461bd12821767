//! All-or-nothing writes: every output goes to a temporary file in its folder and is
//! renamed into place once complete, so a failure leaves neither a partial file nor a stray.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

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
/// any failure the temporaries are removed, and so are the files already renamed into
/// place: a set of files that belong together appears whole or not at all.
fn write_all(files: &[(&Path, &[u8])]) -> Result<()> {
    let temps = files
        .iter()
        .map(|(p, _)| temp_of(p))
        .collect::<Result<Vec<_>>>()?;
    let mut renamed = 0;
    let result = (|| -> Result<()> {
        for (tmp, (_, bytes)) in temps.iter().zip(files) {
            write_temp(tmp, bytes)?;
        }
        for (tmp, (path, _)) in temps.iter().zip(files) {
            std::fs::rename(tmp, path)
                .with_context(|| format!("{}: cannot write", path.display()))?;
            renamed += 1;
        }
        Ok(())
    })();
    if result.is_err() {
        for tmp in &temps {
            let _ = std::fs::remove_file(tmp);
        }
        for (path, _) in &files[..renamed] {
            let _ = std::fs::remove_file(path);
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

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
        // The second rename fails: its target is a non-empty directory.
        std::fs::create_dir_all(d.join("b.bin").join("x")).unwrap();
        let e = write_pair(&d.join("b.gltf"), b"doc", &d.join("b.bin"), b"bin").unwrap_err();
        assert!(format!("{e:#}").contains("b.bin: cannot write"), "{e:#}");
        // Neither the temporaries nor the first file, renamed before the failure, stay.
        assert_eq!(names(&d), ["b.bin"]);
        assert!(d.join("b.bin").is_dir());
        // An unwritable folder: nothing is created.
        let e = write_atomically(&d.join("missing").join("c.obj"), b"x").unwrap_err();
        assert!(format!("{e:#}").contains("cannot create"), "{e:#}");
    }
}

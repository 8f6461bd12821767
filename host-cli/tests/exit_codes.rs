//! Exit codes from outside: 0 success, 2 usage, 3 input, 4 solver failure (see
//! `host-cli/src/exit.rs` and `docs/formats.md`, Exit codes); every failure is one `soapfilm: error:` line
//! (clap's usage messages aside), nothing on stdout, and no output file.

mod common;

use common::{scratch, write_file};
use std::f64::consts::PI;
use std::path::PathBuf;
use std::process::Command;

fn dir() -> PathBuf {
    scratch("exit")
}

fn file(name: &str, text: &str) -> PathBuf {
    write_file(&dir(), name, text)
}

/// Two boundary loops of `n` control points, radius 1, at `z = +-h`.
fn rings(h: f64, n: usize) -> String {
    let mut s = String::new();
    for z in [-h, h] {
        for i in 0..n {
            let a = 2.0 * PI * i as f64 / n as f64;
            s += &format!("v {} {} {z}\n", a.cos(), a.sin());
        }
    }
    for l in 0..2 {
        let ids: Vec<String> = (0..=n).map(|i| (l * n + i % n + 1).to_string()).collect();
        s += &format!("l {}\n", ids.join(" "));
    }
    s + "# points: control\n"
}

/// One planar boundary loop of `n` control points on the unit circle.
fn big_loop(n: usize) -> String {
    let mut s = String::with_capacity(40 * n);
    for i in 0..n {
        let a = 2.0 * PI * i as f64 / n as f64;
        s += &format!("v {} {} 0\n", a.cos(), a.sin());
    }
    s += "l";
    for i in 0..=n {
        s += &format!(" {}", i % n + 1);
    }
    s + "\n# points: control\n"
}

/// Runs `soapfilm args`, with `-o OUT.obj` added; checks the code, that stdout is empty
/// and stderr one error line on failure, and that no output was written on failure.
fn check(args: &[&str], want: i32, what: &str) {
    let out_path = dir().join(format!("out-{}.obj", what.replace(' ', "-")));
    let _ = std::fs::remove_file(&out_path);
    let out = Command::new(env!("CARGO_BIN_EXE_soapfilm"))
        .args(args)
        .arg("-q")
        .arg("-o")
        .arg(&out_path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(want), "{what}: {stderr}");
    if want != 0 {
        assert!(out.stdout.is_empty(), "{what}: stdout not empty");
        assert!(!out_path.exists(), "{what}: an output file was written");
        if want != 2 || stderr.starts_with("soapfilm: error:") {
            assert_eq!(stderr.lines().count(), 1, "{what}: {stderr}");
            assert!(stderr.starts_with("soapfilm: error: "), "{what}: {stderr}");
        }
    } else {
        assert!(out_path.exists(), "{what}: no output");
    }
}

#[test]
fn success_usage_input_and_solver_failures_have_their_codes() {
    let near = file("near.obj", &rings(0.5, 24));
    let far = file("far.obj", &rings(1.0, 32));
    let closed = file(
        "closed.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n",
    );
    let nan = file("nan.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nl 1 2 3 1\n");
    let p = |p: &PathBuf| p.to_str().unwrap().to_string();
    let (near, far, closed, nan) = (p(&near), p(&far), p(&closed), p(&nan));
    check(&["solve", &near], 0, "catenoid rings");
    // Usage: the command line is wrong.
    check(&["example", "no-such-model"], 2, "unknown model");
    check(&["solve", &near, "--tol", "-1"], 2, "negative tol");
    check(&["solve", &near, "--tau", "zero"], 2, "bad tau");
    check(&["solve"], 2, "missing input");
    // Input: the file or its mesh is wrong.
    check(&["solve", "/no/such/file.obj"], 3, "missing file");
    check(&["solve", &closed], 3, "no boundary");
    check(&["solve", &nan], 3, "nan coordinate");
    // Input too large for the limits: refused before anything is built (a loop of
    // 100,000 points used to ask for 24 GB and abort; a level that multiplies the
    // vertices past the limit).
    let huge = file("huge.obj", &big_loop(100_000));
    check(&["solve", &p(&huge)], 3, "loop of 100000 points");
    check(
        &["solve", &near, "--level", "9"],
        3,
        "level past the vertex limit",
    );
    check(
        &["solve", &near, "--max-vertices", "100"],
        3,
        "explicit vertex limit",
    );
    // Solver: a valid boundary whose film breaks (rings too far apart for a catenoid).
    check(&["solve", &far], 4, "film breaks");
}

/// A run cut short by SIGTERM (or SIGINT): exit 130, one line saying so, no output and
/// no temporary left.
#[test]
fn an_interrupted_run_says_so_and_leaves_nothing() {
    let d = scratch("exit-interrupt");
    let out = d.join("cut.glb");
    for signal in ["-TERM", "-INT"] {
        let _ = std::fs::remove_file(&out);
        let child = Command::new(env!("CARGO_BIN_EXE_soapfilm"))
            .args(["example", "umbrella", "--level", "2", "-q", "-o"])
            .arg(&out)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // The umbrella at level 2 takes seconds; the signal comes during the flow.
        std::thread::sleep(std::time::Duration::from_millis(700));
        let sent = Command::new("kill")
            .arg(signal)
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(sent.success());
        let o = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "{signal}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{signal}: {stderr}");
        assert!(
            stderr.starts_with("soapfilm: error: interrupted"),
            "{stderr}"
        );
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert!(left.is_empty(), "{signal}: left {left:?}");
    }
}

/// A full disk: one error line, exit 1, neither the output nor a temporary left. Needs
/// a small tmpfs (root, as in CI); elsewhere `/dev/full` shows the refusal of
/// non-regular outputs only.
#[test]
fn a_full_disk_or_a_device_leaves_nothing() {
    // `/dev/full` under an output's name: refused, and the device stays a device (as
    // root, the rename of a temporary onto it would have replaced it).
    let dev = scratch("exit-dev").join("full.glb");
    let _ = std::fs::remove_file(&dev);
    std::os::unix::fs::symlink("/dev/full", &dev).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_soapfilm"))
        .args(["example", "catenoid", "-q", "-o"])
        .arg(&dev)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("full.glb: exists and is not a regular file"),
        "{stderr}"
    );
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata("/dev/full")
        .unwrap()
        .file_type()
        .is_char_device());
    let d = scratch("exit-full");
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=32k", "tmpfs"])
        .arg(&d)
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("no tmpfs could be mounted: the full-disk case is not run here");
        return;
    }
    let out = d.join("big.glb");
    let o = Command::new(env!("CARGO_BIN_EXE_soapfilm"))
        .args(["example", "catenoid", "--tessellate", "12", "-q", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let _ = Command::new("umount").arg(&d).status();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("No space left on device"), "{stderr}");
    assert!(left.is_empty(), "left {left:?}");
}

//! Writes `memory.x` from `memory.template.x` (RAM cut to `SOAPFILM_RAM_KIB` if set; the
//! template is not named memory.x because the linker would find it in the package root
//! first), the largest grid the firmware's static storage holds (`SOAPFILM_GRID`,
//! default 6) into `$OUT_DIR/grid.rs`, and the stencil classes of the panels' corners
//! into `$OUT_DIR/classes.rs`: `static` data, so they stay in flash. They are computed by
//! the core on the host for right-angled corners, which makes them the same for every
//! grid (square grids 2, 3 and 4 give them all; the core's tests check grids up to 40).
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap());
    // RAM as memory.x says, or cut to SOAPFILM_RAM_KIB (to prove a job fits a budget).
    println!("cargo:rerun-if-env-changed=SOAPFILM_RAM_KIB");
    let memory = fs::read_to_string("memory.template.x").unwrap();
    let memory = match env::var("SOAPFILM_RAM_KIB") {
        Ok(k) => {
            let kib: usize = k
                .trim()
                .parse()
                .ok()
                .filter(|&k| (16..=4096).contains(&k))
                .unwrap_or_else(|| panic!("SOAPFILM_RAM_KIB must be in 16..=4096, not {k:?}"));
            memory.replace("LENGTH = 4M\n}", &format!("LENGTH = {kib}K\n}}"))
        }
        Err(_) => memory,
    };
    fs::write(out.join("memory.x"), memory).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.template.x");
    println!("cargo:rerun-if-changed=../core/src");
    println!("cargo:rerun-if-env-changed=SOAPFILM_GRID");
    let max = match env::var("SOAPFILM_GRID") {
        Ok(g) => match g.trim().parse::<usize>() {
            Ok(n) if (2..=64).contains(&n) => n,
            _ => panic!("SOAPFILM_GRID must be a whole number in 2..=64, not {g:?}"),
        },
        Err(_) => 6,
    };
    fs::write(
        out.join("grid.rs"),
        format!("/// Largest grid the static storage holds (`SOAPFILM_GRID`).\nconst GRID: usize = {max};\n"),
    )
    .unwrap();

    // The corners' stencil classes, in f32 (what the device computes in).
    fs::write(
        out.join("classes.rs"),
        panel_classes_source::<f32>("PANEL_CLASSES", "f32"),
    )
    .unwrap();
    println!("cargo:rerun-if-changed=../core/build/panel_classes.rs");
}

include!("../core/build/panel_classes.rs");

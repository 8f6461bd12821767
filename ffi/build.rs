//! Writes the stencil classes of a panel's right-angled corners, in f32 and in f64, into
//! `$OUT_DIR/classes_f32.rs` and `classes_f64.rs`: `static` data, so on a device they
//! stay in flash (and the linker drops the table of the scalar type a firmware does not
//! use).
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap());
    println!("cargo:rerun-if-changed=../core/src");
    println!("cargo:rerun-if-changed=../core/build/panel_classes.rs");
    fs::write(
        out.join("classes_f32.rs"),
        panel_classes_source::<f32>("CLASSES_F32", "f32"),
    )
    .unwrap();
    fs::write(
        out.join("classes_f64.rs"),
        panel_classes_source::<f64>("CLASSES_F64", "f64"),
    )
    .unwrap();
}

include!("../core/build/panel_classes.rs");

//! `include/soapfilm.h` is what cbindgen makes of the crate now: this test regenerates
//! it and fails when the checked-in header differs (run with `SOAPFILM_BLESS=1` to write
//! it).
use std::path::Path;

#[test]
fn the_checked_in_header_is_current() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen")
        .write(&mut generated);
    let path = crate_dir.join("../include/soapfilm.h");
    if std::env::var_os("SOAPFILM_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
        return;
    }
    let current = std::fs::read(&path).unwrap_or_default();
    assert!(
        current == generated,
        "include/soapfilm.h is stale: regenerate it with \
         `SOAPFILM_BLESS=1 cargo test -p soapfilm-ffi --test header`"
    );
}

//! OBJ input as `soapfilm solve` reads it: face files (the checked, welded pass) and
//! boundary-loop files (the strict pass), with `# corners:`, `# corner-angles:` and
//! `# concave-flatness:` tags. Contract: `Ok` with every index in range, or an error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let Ok(input) = soapfilm_io::input::obj_from_text(&text, "fuzz") else {
        return;
    };
    soapfilm_fuzz::check_input(&input);
});

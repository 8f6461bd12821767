//! glTF input as `soapfilm solve` reads it: the GLB container or glTF JSON with `data:`
//! URI buffers (files beside the document are refused: there is no folder), then the
//! control mesh and its `extras.soapfilm` tags. Contract: `Ok` with every index in range,
//! or an error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use soapfilm_io::gltf_in::Document;

fuzz_target!(|data: &[u8]| {
    let mut sources = vec![];
    let Ok(doc) = Document::from_bytes(data, None, &mut sources) else {
        return;
    };
    assert!(
        sources.is_empty(),
        "a document without a folder read a file"
    );
    let Ok(input) = soapfilm_io::input::gltf_document(&doc, "fuzz") else {
        return;
    };
    assert!(!input.file.faces.is_empty());
    soapfilm_fuzz::check_input(&input);
});

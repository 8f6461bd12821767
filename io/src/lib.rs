//! # soapfilm-io
//!
//! soapfilm's files, on the host: what comes in (control meshes and boundary loops) and
//! what goes out (limit surfaces and solved control meshes), every failure one error
//! naming the file and the element at fault, every write all or nothing.
//!
//! ## In
//!
//! | module | reads |
//! |---|---|
//! | [`obj`] | the strict OBJ pass: boundary loops (`l`), the models' files, and the tag lines (`# corners:`, `# corner-angles:`, `# concave-flatness:`) |
//! | [`input`] | a `solve` input by extension: OBJ face files (parsed once, welded, checked) and glTF 2.0 (`.gltf`, `.glb`) with tags in `extras` |
//! | [`points`] | the `eval` points file: `face u v` lines |
//! | [`gltf_in`] | the glTF document and GLB container, every reference, type, stride and length checked before a byte is read |
//!
//! ## Out
//!
//! | module | writes |
//! |---|---|
//! | [`surface`] | the tessellated limit surface in `f64`: samples, normals, mean curvature, its colour map |
//! | [`output`] | files by extension (`.obj`, `.glb`, `.gltf`), and the check that no output overwrites an input |
//! | [`gltf_out`] | glTF 2.0 documents: surface and control mesh, tags in `extras` |
//! | [`atomic`] | writes through a temporary file and a rename, so a failure leaves nothing |

pub mod atomic;
pub mod gltf_in;
pub mod gltf_out;
pub mod input;
pub mod obj;
pub mod output;
pub mod points;
pub mod surface;

use std::path::Path;

/// The lower-case extension of `path`, which chooses its format.
pub fn extension(path: &Path) -> Option<String> {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
}

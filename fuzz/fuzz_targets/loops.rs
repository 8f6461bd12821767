//! Boundary loops to an initial control mesh, as `soapfilm solve` does for an OBJ file
//! of `l` records: the strict OBJ pass, then the disk or annulus spanning the loops with
//! corners from `# corners:` and kinks; for `--points on-curve` the loops are fitted
//! first. The first byte: bit 0 on-curve, the rest the kink angle (0: none, else
//! 1..=180 degrees). Contract: `Ok` with a mesh whose indices are in range, or an error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use soapfilm_io::obj::ObjFile;

fn check(file: &ObjFile, kink: f64) {
    let Ok(init) = soapfilm_models::initial::build(file, kink, "fuzz") else {
        return;
    };
    let nv = init.mesh.positions.len();
    assert!(!init.mesh.faces.is_empty());
    assert!(init.mesh.faces.iter().flatten().all(|&v| (v as usize) < nv));
    assert!(init.corners.iter().all(|&v| (v as usize) < nv));
    assert!(init.corner_angles.iter().all(|&(v, _)| (v as usize) < nv));
}

fuzz_target!(|data: &[u8]| {
    let Some((&head, rest)) = data.split_first() else {
        return;
    };
    let on_curve = head & 1 == 1;
    let kink = match head >> 1 {
        0 => 0.0,
        k => f64::from(k) * 180.0 / 127.0,
    };
    let text = String::from_utf8_lossy(rest);
    let Ok(file) = soapfilm_io::obj::parse_any(&text) else {
        return;
    };
    if on_curve {
        // As the binary: corners decided on the points, none looked for afterwards.
        if let Ok(fitted) = soapfilm_models::on_curve::fit_file(&file, kink, "fuzz") {
            assert_eq!(fitted.loops.len(), file.loops.len());
            check(&fitted, 0.0);
        }
    } else {
        check(&file, kink);
    }
});

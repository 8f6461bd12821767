//! The `eval` points file (`face u v` lines) in f64 and f32. The first two bytes: the
//! mesh's face count (little-endian u16). Contract: `Ok` with every point inside its face,
//! or an error naming the line.
#![no_main]

use libfuzzer_sys::fuzz_target;
use soapfilm_io::points::parse_points;

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let faces = usize::from(u16::from_le_bytes([data[0], data[1]]));
    let text = String::from_utf8_lossy(&data[2..]);
    if let Ok(p) = parse_points::<f64>(&text, "fuzz", faces) {
        assert!(p
            .iter()
            .all(|q| q.face < faces && q.u >= 0.0 && q.v >= 0.0 && q.u + q.v <= 1.0));
    }
    if let Ok(p) = parse_points::<f32>(&text, "fuzz", faces) {
        assert!(p
            .iter()
            .all(|q| q.face < faces && q.u >= 0.0 && q.v >= 0.0 && q.u + q.v <= 1.0));
    }
});

// The results of the job compiled into the firmware (grid 6), as both sides must find
// them: asserted on the Cortex-M4F by `tests/on_target.rs` and on the host by the host
// workspace's `tests/tests/firmware_job.rs` (this file is included by both). After a
// change that moves the bits, the host prints the new values:
// `cargo run --release -p soapfilm-tests --example firmware_job` (its summary line).

/// `positions_hash` of the solved control points of `RoofJob::builtin(6)`.
pub const BUILTIN_6_HASH: u64 = 0xf5bd_4751_1414_b44f;
/// `pins_hash` of its 8x8 pin bed.
pub const BUILTIN_6_PINS_HASH: u64 = 0xdfb6_963f_238a_626b;
/// Steps it takes.
pub const BUILTIN_6_STEPS: u32 = 3;

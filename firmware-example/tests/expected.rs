// The results of the job compiled into the firmware (grid 6), as both sides must find
// them: asserted on the Cortex-M4F by `tests/on_target.rs` and on the host by the host
// workspace's `tests/tests/firmware_job.rs` (this file is included by both).

/// `positions_hash` of the solved control points of `RoofJob::builtin(6)`.
pub const BUILTIN_6_HASH: u64 = 0xbeff_3b62_64bd_e6a3;
/// `pins_hash` of its 8x8 pin bed.
pub const BUILTIN_6_PINS_HASH: u64 = 0x95bb_8ec6_047f_14a0;
/// Steps it takes.
pub const BUILTIN_6_STEPS: u32 = 32;

//! The board around the job on QEMU's `mps2-an386`: the instruction clock (SysTick), the
//! job over UART0, RAM and flash from the link map, the stack's high-water mark, exit.
//!
//! Shared by the firmware (`src/main.rs`) and the on-target tests (`tests/on_target.rs`).
//! This is the only place with `unsafe`: volatile access to the UART's registers and
//! reads of the painted stack below the stack pointer (see each block's `SAFETY`).

use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::{SCB, SYST};
use cortex_m_rt::exception;

/// SysTick counts the core clock, which QEMU's `mps2-an386` runs at 25 MHz of virtual
/// time; with `-icount shift=0` one instruction takes 1 ns of virtual time, so one tick is
/// 40 instructions (checked by the on-target test `systick_counts_instructions`).
pub const INSTRUCTIONS_PER_TICK: u64 = 40;

const RELOAD: u32 = 0x00FF_FFFF;
static WRAPS: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// Starts SysTick on the core clock, counting down from 2^24 - 1 and interrupting at
/// each wrap (the count is extended in software).
pub fn start_clock(mut syst: SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();
}

/// Ticks since [`start_clock`] (extended past the 24-bit counter).
pub fn ticks() -> u64 {
    loop {
        let before = WRAPS.load(Ordering::Relaxed);
        let val = SYST::get_current();
        let after = WRAPS.load(Ordering::Relaxed);
        // A wrap whose exception is still pending would count twice the same period.
        if before == after && !SCB::is_pendst_pending() {
            return u64::from(before) * u64::from(RELOAD + 1) + u64::from(RELOAD - val);
        }
    }
}

/// Instructions executed since [`start_clock`], to 40 instructions.
pub fn instructions() -> u64 {
    ticks() * INSTRUCTIONS_PER_TICK
}

/// Ends the run with `code` as QEMU's exit status (semihosting `SYS_EXIT`).
pub fn exit(code: i32) -> ! {
    semihosting::process::exit(code)
}

/// Whether the program was started with `arg` (semihosting `SYS_GET_CMDLINE`; QEMU's
/// `-semihosting-config arg=...`).
pub fn has_arg(arg: &str) -> bool {
    match semihosting::experimental::env::args::<128>() {
        Ok(args) => (&args).any(|a| a == Ok(arg)),
        Err(_) => false,
    }
}

/// The CMSDK APB UART0 of `mps2-an386`.
const UART0: usize = 0x4000_4000;
const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
const BAUDDIV: usize = 0x10;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_RX_ENABLE: u32 = 1 << 1;

fn uart_write(reg: usize, value: u32) {
    // SAFETY: UART0's registers are memory-mapped at this fixed address on mps2-an386;
    // nothing else in the program touches them.
    unsafe { core::ptr::write_volatile((UART0 + reg) as *mut u32, value) }
}

fn uart_read(reg: usize) -> u32 {
    // SAFETY: as in `uart_write`.
    unsafe { core::ptr::read_volatile((UART0 + reg) as *const u32) }
}

/// Why no job text came over the UART.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UartError {
    /// The line went quiet before an `end` line (after this many bytes).
    Timeout {
        /// Bytes received.
        received: usize,
    },
    /// More bytes than the buffer holds before an `end` line.
    TooLong {
        /// The buffer's size.
        capacity: usize,
    },
    /// The bytes are not UTF-8.
    NotText,
}

impl core::fmt::Display for UartError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            UartError::Timeout { received } => write!(
                f,
                "job over UART: the line went quiet after {received} bytes, before an `end` line"
            ),
            UartError::TooLong { capacity } => write!(
                f,
                "job over UART: longer than {capacity} bytes without an `end` line"
            ),
            UartError::NotText => write!(f, "job over UART: not UTF-8 text"),
        }
    }
}

/// Instructions of silence after which the UART job is given up (0.2 s of virtual time:
/// QEMU delivers a file's bytes one main-loop pass apart, far more often than that).
const QUIET_INSTRUCTIONS: u64 = 200_000_000;

/// Receives a job's text over UART0 into `buf`, up to and including its `end` line.
pub fn receive_job(buf: &mut [u8]) -> Result<&str, UartError> {
    uart_write(BAUDDIV, 16);
    uart_write(CTRL, CTRL_RX_ENABLE);
    let mut n = 0;
    let mut line_start = 0;
    let mut last = instructions();
    loop {
        if uart_read(STATE) & STATE_RX_FULL == 0 {
            if instructions() - last > QUIET_INSTRUCTIONS {
                return Err(UartError::Timeout { received: n });
            }
            continue;
        }
        let byte = uart_read(DATA) as u8;
        last = instructions();
        if n == buf.len() {
            return Err(UartError::TooLong {
                capacity: buf.len(),
            });
        }
        buf[n] = byte;
        n += 1;
        if byte == b'\n' {
            let line = &buf[line_start..n];
            let content = line.split(|&b| b == b'#').next().unwrap_or(&[]);
            if content.trim_ascii() == b"end" {
                return core::str::from_utf8(&buf[..n]).map_err(|_| UartError::NotText);
            }
            line_start = n;
        }
    }
}

extern "C" {
    static _stack_start: u32;
    static _stack_end: u32;
    static __sdata: u32;
    static __edata: u32;
    static __erodata: u32;
}

/// Start of RAM on `mps2-an386` (`memory.x`).
pub const RAM_ORIGIN: usize = 0x2000_0000;

/// Bytes of statically allocated RAM (`.data`, `.bss`, `.uninit`): up to the stack's
/// lowest address.
pub fn static_ram() -> usize {
    core::ptr::addr_of!(_stack_end) as usize - RAM_ORIGIN
}

/// Bytes of flash: code and read-only data, plus the initial image of `.data`.
pub fn flash_used() -> usize {
    let data = core::ptr::addr_of!(__edata) as usize - core::ptr::addr_of!(__sdata) as usize;
    core::ptr::addr_of!(__erodata) as usize + data
}

/// Bytes of RAM left for the stack (`_stack_end` to `_stack_start`).
pub fn stack_size() -> usize {
    core::ptr::addr_of!(_stack_start) as usize - core::ptr::addr_of!(_stack_end) as usize
}

/// The stack's depth at the caller (bytes below `_stack_start`).
pub fn stack_depth() -> usize {
    core::ptr::addr_of!(_stack_start) as usize - cortex_m::register::msp::read() as usize
}

/// The deepest the stack has reached since reset, in bytes: cortex-m-rt's `paint-stack`
/// filled it with [`cortex_m_rt::STACK_PAINT_VALUE`] before `main`; the first word from
/// the bottom that differs is the high-water mark.
pub fn stack_high_water() -> usize {
    let bottom = core::ptr::addr_of!(_stack_end) as usize;
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut at = bottom;
    while at < top {
        // SAFETY: every word between `_stack_end` and `_stack_start` is RAM of the stack
        // region, aligned to 4 (asserted by cortex-m-rt's linker script); the words below
        // the stack pointer are read only, never through a reference.
        let word = unsafe { core::ptr::read_volatile(at as *const u32) };
        if word != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        at += 4;
    }
    top - at
}

/// Bytes just below the stack pointer left alone by [`StackWindow::paint`]: room for
/// the SysTick exception's frame while painting.
const PAINT_GAP: usize = 256;

/// A window of the stack below the current stack pointer, painted again so the next
/// phase's peak can be read (the reset-time paint gives only the peak since boot).
pub struct StackWindow {
    bottom: usize,
}

impl StackWindow {
    /// Paints `bytes` of stack below the current stack pointer (less [`PAINT_GAP`]).
    pub fn paint(bytes: usize) -> StackWindow {
        let sp = cortex_m::register::msp::read() as usize;
        let floor = core::ptr::addr_of!(_stack_end) as usize;
        let top = (sp - PAINT_GAP) & !3;
        let bottom = top.saturating_sub(bytes).max(floor);
        let mut at = bottom;
        while at < top {
            // SAFETY: the words between `_stack_end` and the stack pointer (less a gap for
            // an exception frame) are stack RAM that no live frame uses; they are written
            // through raw pointers only.
            unsafe { core::ptr::write_volatile(at as *mut u32, cortex_m_rt::STACK_PAINT_VALUE) };
            at += 4;
        }
        StackWindow { bottom }
    }

    /// The deepest the stack reached since [`Self::paint`], in bytes below `_stack_start`
    /// (the window's size if the paint is gone all the way down: "at least").
    pub fn peak(&self) -> usize {
        let top = core::ptr::addr_of!(_stack_start) as usize;
        let mut at = self.bottom;
        while at < top {
            // SAFETY: as in `stack_high_water`.
            let word = unsafe { core::ptr::read_volatile(at as *const u32) };
            if word != cortex_m_rt::STACK_PAINT_VALUE {
                break;
            }
            at += 4;
        }
        top - at
    }
}

/// A line formatted on the device for the summary and pin output (the host prints the
/// same `Display` output, so CI compares text and bits).
pub type Line = heapless::String<512>;

/// Formats `value` into a [`Line`] (truncated to the line's capacity, which every line of
/// this program fits).
pub fn line(value: impl core::fmt::Display) -> Line {
    use core::fmt::Write;
    let mut l = Line::new();
    let _ = write!(l, "{value}");
    l
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    defmt::println!("panic: {=str}", line(info).as_str());
    exit(101)
}

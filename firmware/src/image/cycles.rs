//! A free-running SysTick counter to time a piece of work in core clock ticks.
//!
//! Under `qemu-system-arm -icount shift=0` every instruction advances virtual time by 1 ns and
//! SysTick counts the core clock: 25 MHz on the mps2-an386, so one tick is 40 instructions;
//! 168 MHz on the netduinoplus2, so one tick is 5.95 instructions (both calibrated at boot by the
//! `diag` image, see [`calibrate`]). On a real board a tick is one core cycle.

use cortex_m::peripheral::{syst::SystClkSource, SYST};

const RELOAD: u32 = 0x00FF_FFFF;

/// Starts SysTick counting down from 2^24 - 1, wrapping, without its exception.
pub fn start(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.disable_interrupt();
    syst.enable_counter();
}

/// The counter now (counts down).
#[inline(always)]
pub fn now() -> u32 {
    SYST::get_current()
}

/// Ticks from `earlier` to `later` (both from [`now`]), correct across one wrap.
#[inline(always)]
pub fn elapsed(earlier: u32, later: u32) -> u32 {
    earlier.wrapping_sub(later) & RELOAD
}

/// Times a loop of exactly `2 * iterations + 1` instructions (`subs`/`bne` pairs and one `mov`),
/// for turning ticks into instructions under QEMU's icount.
pub fn calibrate(iterations: u32) -> u32 {
    let t0 = now();
    // SAFETY: a register-only loop.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) iterations.max(1) => _,
            options(nomem, nostack),
        );
    }
    elapsed(t0, now())
}

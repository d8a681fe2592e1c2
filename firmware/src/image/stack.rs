//! The stack's high-water mark. cortex-m-rt (feature `paint-stack`) fills everything between
//! `_stack_end` (the end of `.bss`/`.uninit`) and `_stack_start` (the top of RAM) with
//! `0xCCCC_CCCC` at reset; the deepest word no longer holding the paint marks the peak.

extern "C" {
    static _stack_start: u32;
    static _stack_end: u32;
}

/// Deepest stack use since reset, in bytes. Scans up from the bottom of the painted region; the
/// result can only over-estimate by the few words the stack happened to overwrite with the paint
/// value itself.
pub fn peak_bytes() -> usize {
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = core::ptr::addr_of!(_stack_end) as usize;
    while p < top {
        // SAFETY: `[_stack_end, _stack_start)` is RAM owned by the stack; reading it is harmless.
        if unsafe { core::ptr::read_volatile(p as *const u32) } != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        p += 4;
    }
    top - p
}

/// Paints the unused stack again (everything from `_stack_end` to just below the caller's
/// frame), so that [`peak_bytes`] from now on measures only what runs afterwards: the `diag`
/// image calls it after its boot benchmarks, so the per-request peaks are the serving path's.
#[inline(never)]
pub fn repaint() {
    let bottom = core::ptr::addr_of!(_stack_end) as usize;
    // Everything below this function's own stack pointer is free (interrupts are masked and
    // the loop below calls nothing); keep a few words of margin.
    let sp = cortex_m::register::msp::read() as usize - 16;
    let mut p = bottom;
    while p < sp {
        // SAFETY: `[_stack_end, sp)` is unused stack memory below every live frame.
        unsafe { core::ptr::write_volatile(p as *mut u32, cortex_m_rt::STACK_PAINT_VALUE) };
        p += 4;
    }
}

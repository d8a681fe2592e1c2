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

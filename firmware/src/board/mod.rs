//! Board support for the image: everything that differs between boards sits behind this module.
//!
//! Layers, bottom up:
//! - [`uart`]: the byte link to the host, a CMSDK APB UART implementing `embedded-io` 0.7
//!   `Read`/`Write` (a real board swaps this driver for its HAL's UART, which implements the same
//!   traits, and `memory.x` for its memory map; nothing else changes);
//! - [`stack`]: the stack's high-water mark (cortex-m-rt paints the stack at reset);
//! - [`cycles`]: a free-running SysTick counter that times a piece of work.
//!
//! The board here is QEMU's `mps2-an386` (Cortex-M4 with single-precision FPU, 25 MHz system
//! clock, UART0 at 0x4000_4000 on IRQ 0).

#[cfg(feature = "diag")]
pub mod cycles;
#[cfg(feature = "diag")]
pub mod stack;
pub mod uart;

/// Base address of the mps2-an386's UART0 (CMSDK APB UART).
pub const UART0_BASE: usize = 0x4000_4000;

/// UART0 clock divider: 25 MHz / 217 ≈ 115 200 baud. QEMU ignores the rate (it only requires
/// BAUDDIV >= 16); a real board sets its own.
pub const UART0_BAUDDIV: u32 = 217;

/// The board's interrupt lines this image uses (the NVIC numbers of the mps2-an386).
#[derive(Clone, Copy, Debug)]
#[repr(u16)]
pub enum Irq {
    /// UART0 receive.
    Uart0Rx = 0,
}

// SAFETY: the numbers are the board's NVIC interrupt numbers (mps2-an386: UART0 RX is 0).
unsafe impl cortex_m::interrupt::InterruptNumber for Irq {
    fn number(self) -> u16 {
        self as u16
    }
}

/// The board's host link, as the rest of the image sees it.
pub type Link = uart::CmsdkUart;

/// Brings the link up. Call once, at boot.
pub fn link() -> Link {
    // SAFETY: UART0 exists at this address on the mps2-an386, and `link` is called once, so this
    // is its only driver.
    unsafe { uart::CmsdkUart::new(UART0_BASE, UART0_BAUDDIV, Irq::Uart0Rx) }
}

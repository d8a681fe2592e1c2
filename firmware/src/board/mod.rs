//! Board support of the mps2-an386 image: everything that differs from the netduinoplus2 image
//! sits behind this module.
//!
//! [`uart`]: the byte link to the host, a CMSDK APB UART implementing `embedded-io` 0.7
//! `Read`/`Write` (a real board swaps this driver for its HAL's UART, as the netduinoplus2
//! image does, and `memory.x` for its memory map; nothing else changes).
//!
//! The board here is QEMU's `mps2-an386` (Cortex-M4 with single-precision FPU, 25 MHz system
//! clock, UART0 at 0x4000_4000 on IRQ 0).

pub mod uart;

/// Number of the mps2-an386's external interrupt lines this image gives vectors (UART0 RX is 0).
const VECTORS: usize = 32;

extern "C" {
    /// cortex-m-rt's default exception handler.
    fn DefaultHandler();
}

/// The interrupt vectors of the mps2-an386, all the default handler: the image runs no interrupt
/// handler (it only wakes from `wfi` on a pending line, with PRIMASK set). cortex-m-rt expects a
/// device crate to provide this table once any crate of the build enables its `device` feature,
/// and the netduinoplus2 image's PAC (`stm32f4`, through `stm32f4xx-hal`) does: both images are
/// binaries of one package, so they share cortex-m-rt's features.
#[used]
#[no_mangle]
#[link_section = ".vector_table.interrupts"]
static __INTERRUPTS: [unsafe extern "C" fn(); VECTORS] = [DefaultHandler; VECTORS];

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

/// The host link for an image that runs interrupt handlers (the real-time image): the same UART
/// without its RX interrupt ([`uart::CmsdkUart::new_polled`]). Call once, at boot.
#[allow(dead_code)] // only the real-time image calls it
pub fn link_polled() -> Link {
    // SAFETY: as in `link`; an image calls one of the two, once.
    unsafe { uart::CmsdkUart::new_polled(UART0_BASE, UART0_BAUDDIV, Irq::Uart0Rx) }
}

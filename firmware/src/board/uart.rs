//! Driver for the ARM CMSDK APB UART (UART0 of the mps2 boards), as an `embedded-io` 0.7 byte
//! transport.
//!
//! Registers (offsets): DATA 0x00, STATE 0x04 (bit 0 TX full, bit 1 RX full), CTRL 0x08 (bit 0
//! TX enable, bit 1 RX enable, bit 3 RX interrupt enable), INTSTATUS 0x0C (write 1 to clear; bit 1
//! RX), BAUDDIV 0x10 (>= 16).
//!
//! Waiting for input sleeps: the RX interrupt is enabled in the UART and the NVIC while interrupts
//! stay masked (PRIMASK), so `wfi` wakes on a received byte and no handler ever runs. Under QEMU
//! this costs the host far less CPU than polling.

use core::convert::Infallible;
use core::ptr::{read_volatile, write_volatile};

use cortex_m::peripheral::NVIC;

use super::Irq;

const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
const INTSTATUS: usize = 0x0C;
const BAUDDIV: usize = 0x10;

const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;
const CTRL_RX_INT_EN: u32 = 1 << 3;
const INT_RX: u32 = 1 << 1;

/// A CMSDK APB UART, owned. Reads block (asleep) until at least one byte is there; writes block
/// until each byte is in the transmit holding register.
pub struct CmsdkUart {
    base: usize,
    irq: Irq,
}

impl CmsdkUart {
    /// Initialises the UART at `base`: BAUDDIV, then CTRL (TX, RX, RX interrupt), then one dummy
    /// read of DATA (without it QEMU 7.2 sometimes holds the first received byte back for about a
    /// second). Masks interrupts globally and enables `irq` in the NVIC, so `wfi` wakes on RX.
    ///
    /// # Safety
    /// `base` must be a CMSDK APB UART whose RX interrupt is `irq`, and no other code may drive it.
    pub unsafe fn new(base: usize, bauddiv: u32, irq: Irq) -> Self {
        let uart = Self { base, irq };
        uart.write(BAUDDIV, bauddiv.max(16));
        uart.write(CTRL, CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INT_EN);
        let _ = uart.read(DATA);
        uart.write(INTSTATUS, INT_RX);
        cortex_m::interrupt::disable();
        NVIC::unpend(irq);
        // SAFETY: PRIMASK is set, so unmasking only lets the line wake `wfi`; no handler runs.
        unsafe { NVIC::unmask(irq) };
        uart
    }

    /// As [`CmsdkUart::new`] but without the RX interrupt, and leaving PRIMASK and the NVIC
    /// alone: for an image whose interrupts run handlers (the real-time image). Waiting for
    /// input sleeps until the next interrupt of any kind (its control timer), then looks again.
    /// Under QEMU run it with `-icount shift=0,sleep=off`, so that a sleeping CPU jumps to the
    /// timer's next release instead of letting the host's clock into virtual time.
    ///
    /// # Safety
    /// As [`CmsdkUart::new`].
    pub unsafe fn new_polled(base: usize, bauddiv: u32, irq: Irq) -> Self {
        let uart = Self { base, irq };
        uart.write(BAUDDIV, bauddiv.max(16));
        uart.write(CTRL, CTRL_TX_EN | CTRL_RX_EN);
        let _ = uart.read(DATA);
        uart.write(INTSTATUS, INT_RX);
        uart
    }

    #[inline(always)]
    fn read(&self, reg: usize) -> u32 {
        // SAFETY: `new`'s contract: `base` is this UART's register block.
        unsafe { read_volatile((self.base + reg) as *const u32) }
    }

    #[inline(always)]
    fn write(&self, reg: usize, value: u32) {
        // SAFETY: as in `read`.
        unsafe { write_volatile((self.base + reg) as *mut u32, value) }
    }

    /// A received byte, if one is waiting.
    #[inline]
    pub fn try_read_byte(&mut self) -> Option<u8> {
        if self.read(STATE) & STATE_RX_FULL != 0 {
            Some(self.read(DATA) as u8)
        } else {
            None
        }
    }

    /// Sleeps until a byte has been received.
    fn wait_rx(&mut self) {
        loop {
            // Clear the latched event first, then look: a byte arriving after the look sets the
            // interrupt again, so `wfi` cannot miss it.
            self.write(INTSTATUS, INT_RX);
            NVIC::unpend(self.irq);
            if self.read(STATE) & STATE_RX_FULL != 0 {
                return;
            }
            cortex_m::asm::wfi();
        }
    }

    /// Sends one byte, waiting while the transmit register is full.
    #[inline]
    pub fn write_byte(&mut self, byte: u8) {
        while self.read(STATE) & STATE_TX_FULL != 0 {}
        self.write(DATA, u32::from(byte));
    }
}

impl embedded_io::ErrorType for CmsdkUart {
    type Error = Infallible;
}

impl embedded_io::Read for CmsdkUart {
    /// Waits (asleep) for the first byte, then takes whatever else is already there.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        if buf.is_empty() {
            return Ok(0);
        }
        let mut n = 0;
        while n == 0 {
            match self.try_read_byte() {
                Some(b) => {
                    buf[0] = b;
                    n = 1;
                }
                None => self.wait_rx(),
            }
        }
        while n < buf.len() {
            match self.try_read_byte() {
                Some(b) => {
                    buf[n] = b;
                    n += 1;
                }
                None => break,
            }
        }
        Ok(n)
    }
}

impl embedded_io::ReadReady for CmsdkUart {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(self.read(STATE) & STATE_RX_FULL != 0)
    }
}

impl embedded_io::Write for CmsdkUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        for &b in buf {
            self.write_byte(b);
        }
        Ok(buf.len())
    }

    /// The CMSDK UART has no "transmitter empty" flag; a byte in the holding register leaves on
    /// its own, so flushing only waits until the register has room.
    fn flush(&mut self) -> Result<(), Self::Error> {
        while self.read(STATE) & STATE_TX_FULL != 0 {}
        Ok(())
    }
}

impl embedded_io::WriteReady for CmsdkUart {
    fn write_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(self.read(STATE) & STATE_TX_FULL == 0)
    }
}

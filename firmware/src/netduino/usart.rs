//! USART1 of the STM32F405 through `stm32f4xx-hal`, as an `embedded-io` 0.7 byte transport.
//!
//! Waiting for input sleeps, as on the mps2 image: the RXNE interrupt is enabled in the USART and
//! the NVIC while interrupts stay masked (PRIMASK), so `wfi` wakes on a received byte and no
//! handler runs. The HAL's receive errors (overrun, framing, parity, noise) are returned as
//! [`UartError`], which the board loop counts before it resynchronises.

use embedded_io::ErrorKind;
use stm32f4xx_hal::nb;
use stm32f4xx_hal::pac::{self, Interrupt, NVIC, USART1};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config;
use stm32f4xx_hal::serial::{self, Event, Rx, Serial, Tx};

/// Brings up the clocks (HAL default: HSI, see the crate docs), PA9/PA10 and USART1 at
/// 115 200 baud 8N1 with its RXNE interrupt as a wake-up source. `None` if the device
/// peripherals were taken already or the HAL refuses the configuration.
pub fn link() -> Option<HalUart> {
    let dp = pac::Peripherals::take()?;
    let mut rcc = dp.RCC.freeze(Config::hsi());
    let gpioa = dp.GPIOA.split(&mut rcc);
    let mut serial: Serial<USART1, u8> =
        Serial::new(dp.USART1, (gpioa.pa9, gpioa.pa10), 115_200.bps(), &mut rcc).ok()?;
    serial.listen(Event::RxNotEmpty);
    let (tx, rx) = serial.split();
    cortex_m::interrupt::disable();
    NVIC::unpend(Interrupt::USART1);
    // SAFETY: PRIMASK is set, so unmasking only lets the line wake `wfi`; no handler runs.
    unsafe { NVIC::unmask(Interrupt::USART1) };
    Some(HalUart {
        tx,
        rx,
        pending: None,
    })
}

/// The HAL's USART1 halves behind `embedded-io` 0.7 `Read`/`Write`.
pub struct HalUart {
    tx: Tx<USART1, u8>,
    rx: Rx<USART1, u8>,
    /// An error met after some good bytes of a read (the HAL clears the flag as it reports it):
    /// the next read returns it.
    pending: Option<serial::Error>,
}

/// A receive or transmit error of the HAL's USART.
#[derive(Debug)]
pub struct UartError(pub serial::Error);

impl core::fmt::Display for UartError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "USART error: {:?}", self.0)
    }
}

impl core::error::Error for UartError {}

impl embedded_io::Error for UartError {
    fn kind(&self) -> ErrorKind {
        match self.0 {
            serial::Error::Overrun
            | serial::Error::FrameFormat
            | serial::Error::Parity
            | serial::Error::Noise => ErrorKind::InvalidData,
            _ => ErrorKind::Other,
        }
    }
}

impl embedded_io::ErrorType for HalUart {
    type Error = UartError;
}

impl HalUart {
    /// A received byte if one is waiting; `Ok(None)` if none.
    fn try_read_byte(&mut self) -> Result<Option<u8>, UartError> {
        match self.rx.read() {
            Ok(b) => Ok(Some(b)),
            Err(nb::Error::WouldBlock) => Ok(None),
            Err(nb::Error::Other(e)) => Err(UartError(e)),
        }
    }

    /// Sleeps until the USART has a byte (or an error) for us.
    fn wait_rx(&mut self) {
        // Clear the latched event first, then look: a byte arriving after the look pends the
        // interrupt again, so `wfi` cannot miss it.
        NVIC::unpend(Interrupt::USART1);
        if !self.rx.is_rx_not_empty() {
            cortex_m::asm::wfi();
        }
    }
}

impl embedded_io::Read for HalUart {
    /// Waits (asleep) for the first byte, then takes whatever else is already there.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        if buf.is_empty() {
            return Ok(0);
        }
        if let Some(e) = self.pending.take() {
            return Err(UartError(e));
        }
        let first = loop {
            match self.try_read_byte()? {
                Some(b) => break b,
                None => self.wait_rx(),
            }
        };
        buf[0] = first;
        let mut n = 1;
        while n < buf.len() {
            match self.try_read_byte() {
                Ok(Some(b)) => {
                    buf[n] = b;
                    n += 1;
                }
                Ok(None) => break,
                // An error after some good bytes: hand those over; the next read reports it.
                Err(UartError(e)) => {
                    self.pending = Some(e);
                    break;
                }
            }
        }
        Ok(n)
    }
}

impl embedded_io::Write for HalUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        for &b in buf {
            nb::block!(self.tx.write(b)).map_err(UartError)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        nb::block!(self.tx.flush()).map_err(UartError)
    }
}

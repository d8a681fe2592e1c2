//! A serial-port transport (`serialport`, default features off: no libudev). Any baud rate the
//! port accepts; 8N1, no flow control.

use std::io::{Error, ErrorKind, Read, Write};
use std::time::Duration;

/// An open serial port.
pub struct SerialLink {
    port: Box<dyn serialport::SerialPort>,
}

impl SerialLink {
    /// Opens `path` at `baud`; `read` returns `TimedOut` after `poll` without data.
    pub fn open(path: &str, baud: u32, poll: Duration) -> Result<Self, serialport::Error> {
        let port = serialport::new(path, baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(poll.max(Duration::from_millis(1)))
            .open()?;
        Ok(Self { port })
    }
}

impl embedded_io::ErrorType for SerialLink {
    type Error = Error;
}

impl embedded_io::Read for SerialLink {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Error> {
        match self.port.read(buf) {
            Err(e) if e.kind() == ErrorKind::WouldBlock => Err(Error::from(ErrorKind::TimedOut)),
            r => r,
        }
    }
}

impl embedded_io::Write for SerialLink {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Error> {
        self.port.write(buf)
    }

    fn flush(&mut self) -> Result<(), Error> {
        self.port.flush()
    }
}

//! A TCP transport (`std::net`, `TCP_NODELAY` on: without it a request/reply round trip waits for
//! Nagle's delayed ACK, ~40 ms). Used for QEMU's emulated UART (`-serial tcp:...`) and for
//! `metaprim link serve`.

use std::io::{Error, ErrorKind, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

/// A connected socket.
pub struct TcpLink {
    stream: TcpStream,
}

impl TcpLink {
    /// Connects to `addr` (`HOST:PORT`); `read` returns `TimedOut` after `poll` without data.
    pub fn connect(addr: impl ToSocketAddrs, poll: Duration) -> std::io::Result<Self> {
        let stream = TcpStream::connect(addr)?;
        Self::from_stream(stream, poll)
    }

    /// Wraps an accepted or connected stream.
    pub fn from_stream(stream: TcpStream, poll: Duration) -> std::io::Result<Self> {
        stream.set_nodelay(true)?;
        stream.set_read_timeout(Some(poll.max(Duration::from_millis(1))))?;
        Ok(Self { stream })
    }
}

impl embedded_io::ErrorType for TcpLink {
    type Error = Error;
}

impl embedded_io::Read for TcpLink {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Error> {
        match self.stream.read(buf) {
            Err(e) if e.kind() == ErrorKind::WouldBlock => Err(Error::from(ErrorKind::TimedOut)),
            r => r,
        }
    }
}

impl embedded_io::Write for TcpLink {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Error> {
        self.stream.write(buf)
    }

    fn flush(&mut self) -> Result<(), Error> {
        self.stream.flush()
    }
}

//! The in-process loopback: the firmware's request handler linked into the host, behind the same
//! byte transport as a real board. Bytes written go straight into
//! [`Handler::receive`](metaprim_firmware::Handler::receive); its reply frames queue up for
//! `read`.

use std::collections::VecDeque;
use std::io::{Error, ErrorKind};

use metaprim_firmware::{Handler, HandlerError};

/// A board in-process.
pub struct Loopback<'a> {
    handler: Handler<'a>,
    rx: VecDeque<u8>,
}

impl<'a> Loopback<'a> {
    /// Wraps a handler; its announcement frame is queued first, as a booting board sends it.
    pub fn with_handler(mut handler: Handler<'a>) -> Self {
        let mut rx = VecDeque::new();
        handler.announce(&mut |b: &[u8]| rx.extend(b.iter().copied()));
        Self { handler, rx }
    }

    /// The handler (for tests: statistics, or to feed it directly).
    pub fn handler(&mut self) -> &mut Handler<'a> {
        &mut self.handler
    }
}

impl Loopback<'static> {
    /// A board with its own storage (leaked: a loopback board lives as long as the process, as
    /// a real board's static storage does). Sizes as in [`Handler::new`].
    pub fn board(
        capacity: usize,
        max_state_dim: usize,
        max_meta_dim: usize,
        seed: u64,
    ) -> Result<Self, HandlerError> {
        let n = Handler::storage_len(capacity, max_state_dim, max_meta_dim);
        let storage: &'static mut [f32] = Box::leak(vec![0.0f32; n].into_boxed_slice());
        Ok(Self::with_handler(Handler::new(
            storage,
            capacity,
            max_state_dim,
            max_meta_dim,
            seed,
        )?))
    }
}

impl embedded_io::ErrorType for Loopback<'_> {
    type Error = Error;
}

impl embedded_io::Read for Loopback<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Error> {
        if buf.is_empty() {
            return Ok(0);
        }
        if self.rx.is_empty() {
            return Err(Error::from(ErrorKind::TimedOut));
        }
        let n = buf.len().min(self.rx.len());
        for (d, s) in buf.iter_mut().zip(self.rx.drain(..n)) {
            *d = s;
        }
        Ok(n)
    }
}

impl embedded_io::Write for Loopback<'_> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Error> {
        let rx = &mut self.rx;
        self.handler
            .receive(buf, &mut |b: &[u8]| rx.extend(b.iter().copied()));
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Error> {
        Ok(())
    }
}

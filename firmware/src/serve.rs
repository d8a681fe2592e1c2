//! The board loop: a [`Handler`] served over any byte link, the same on every board.
//!
//! [`serve`] takes anything that implements `embedded-io` 0.7 [`Read`] and [`Write`] (a HAL's
//! UART, a USB CDC class, a socket on the host) and a handler; it announces the board, then reads
//! whatever bytes arrive, feeds them to the handler and writes its replies, until the link ends.
//! [`serve_async`] (feature `async`) is the same loop over `embedded-io-async` for embassy and
//! other executors. A board's `main` is only glue: bring the clocks and the UART up, build the
//! handler over static storage, call `serve`.
//!
//! # Link errors
//! A UART reports overruns, framing, parity and noise errors; nothing here assumes its error type
//! is uninhabited. A read error means bytes were lost or damaged somewhere around it, so the loop
//! (1) counts it (the handler's `Stats.errors.link`, which the host reads with a `Stats` request;
//! the per-loop [`LinkStats`] too), (2) drops the frame the handler was collecting, (3) discards
//! what arrives up to and including the next frame delimiter (`0x00`: COBS never puts one inside
//! a frame, so it is where the next frame starts), and (4) answers there with the reply a
//! damaged frame gets ([`WireError::Undecodable`] with sequence number [`SEQ_NONE`]), which makes
//! the host resend at once instead of waiting for its timeout. The host's resend is applied once
//! (the handler's sequence numbers), so nothing is lost or done twice.
//!
//! A write error (or a write that takes no byte, which `embedded-io`'s own `write_all` would
//! panic on) is counted the same way; the reply is lost, and the loop sends a lone delimiter so
//! that the host's decoder drops the partial frame at once. The host resends after its timeout and
//! gets the cached reply.
//!
//! # End of the link
//! A UART never ends, so on a board `serve` runs forever. `Read::read` returning `Ok(0)` for a
//! non-empty buffer is end of stream (a closed socket, a mock in a test): `serve` returns the
//! [`LinkStats`] then.

use embedded_io::{Read, Write};
use metaprim_core::protocol::{encode, Reply, WireError, MAX_FRAME, SEQ_NONE};

use crate::Handler;

/// Bytes asked of the link per read: a UART holds a byte or a few at a time, so a small chunk
/// loses nothing and keeps the loop's stack small.
pub const CHUNK: usize = 64;

/// Counters of one [`serve`] loop (the link errors also go to the handler's `Stats`, where the
/// host sees them; these are for the board's own code and the tests).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Bytes read from the link.
    pub bytes_in: u64,
    /// Frames written (the announcement, replies, and resync replies).
    pub frames_out: u32,
    /// Reads that failed.
    pub read_errors: u32,
    /// Writes that failed or took no byte.
    pub write_errors: u32,
    /// Bytes dropped while resynchronising after a read error (the delimiter not counted).
    pub discarded: u64,
    /// Resynchronisations: delimiters found after a read error (each answered as a lost frame).
    pub resyncs: u32,
}

/// Hooks into the loop for measurement (the `diag` images time each request with them). Both
/// methods default to nothing.
pub trait Observer {
    /// A read returned `bytes` bytes (called before they are handled).
    fn received(&mut self, _bytes: usize) {}
    /// The `bytes` of the last read are handled; `frames` reply frames were written for them.
    fn handled(&mut self, _bytes: usize, _frames: u32) {}
}

/// The observer that observes nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Unobserved;

impl Observer for Unobserved {}

/// What the loop knows between reads: whether it is skipping to a delimiter, and its counters.
#[derive(Debug, Default)]
struct Session {
    stats: LinkStats,
    resync: bool,
}

impl Session {
    /// A read failed: count it, drop the handler's partial frame, skip to the next delimiter.
    fn read_error(&mut self, handler: &mut Handler<'_>) {
        self.stats.read_errors = self.stats.read_errors.wrapping_add(1);
        handler.link_error();
        self.resync = true;
    }

    /// A write failed.
    fn write_error(&mut self, handler: &mut Handler<'_>) {
        self.stats.write_errors = self.stats.write_errors.wrapping_add(1);
        handler.link_error();
    }

    /// While resynchronising, drops bytes up to the next delimiter. Returns the bytes after it
    /// (all of `bytes` when not resynchronising) and whether a delimiter ended a resync here.
    fn skip<'b>(&mut self, bytes: &'b [u8]) -> (&'b [u8], bool) {
        if !self.resync {
            return (bytes, false);
        }
        match bytes.iter().position(|&b| b == 0) {
            Some(i) => {
                self.resync = false;
                self.stats.discarded += i as u64;
                self.stats.resyncs = self.stats.resyncs.wrapping_add(1);
                (bytes.get(i + 1..).unwrap_or_default(), true)
            }
            None => {
                self.stats.discarded += bytes.len() as u64;
                (&[], false)
            }
        }
    }
}

/// The reply to a frame lost to a link error: what the handler answers a damaged frame.
fn lost_frame(buf: &mut [u8; MAX_FRAME]) -> usize {
    let reply = Reply {
        seq: SEQ_NONE,
        result: Err(WireError::Undecodable),
    };
    encode(&reply, buf).unwrap_or(0)
}

/// Runs `f` with a `tx` that copies the (one) frame it is given into `frame`; returns its length.
fn capture(frame: &mut [u8; MAX_FRAME], f: impl FnOnce(&mut dyn FnMut(&[u8]))) -> usize {
    let mut n = 0;
    f(&mut |b: &[u8]| {
        frame.iter_mut().zip(b).for_each(|(o, &x)| *o = x);
        n = b.len().min(MAX_FRAME);
    });
    n
}

/// The first `n` bytes of `frame` (all of it if `n` is larger: checked, no panic path).
fn head(frame: &[u8; MAX_FRAME], n: usize) -> &[u8] {
    frame.get(..n).unwrap_or(frame)
}

/// Writes all of `bytes`; `false` on an error or a write that took nothing.
fn write_all<W: Write>(w: &mut W, mut bytes: &[u8]) -> bool {
    while !bytes.is_empty() {
        match w.write(bytes) {
            Ok(0) | Err(_) => return false,
            Ok(n) => bytes = bytes.get(n..).unwrap_or(&[]),
        }
    }
    true
}

/// Sends one frame; on failure counts it and closes the partial frame with a delimiter.
fn send<W: Write>(w: &mut W, s: &mut Session, handler: &mut Handler<'_>, frame: &[u8]) {
    if write_all(w, frame) {
        s.stats.frames_out = s.stats.frames_out.wrapping_add(1);
    } else {
        s.write_error(handler);
        let _ = write_all(w, &[0]);
    }
}

/// Serves `handler` over `uart` (see the module docs): announces the board, then answers every
/// frame, counting link errors and resynchronising on the next delimiter after one. Returns only
/// when the link ends (`read` gives `Ok(0)`), which a UART never does.
pub fn serve<U: Read + Write>(uart: U, handler: &mut Handler<'_>) -> LinkStats {
    serve_observed(uart, handler, &mut Unobserved)
}

/// [`serve`] with measurement hooks.
pub fn serve_observed<U: Read + Write, O: Observer>(
    mut uart: U,
    handler: &mut Handler<'_>,
    observer: &mut O,
) -> LinkStats {
    let mut s = Session::default();
    let mut frame = [0u8; MAX_FRAME];
    let n = capture(&mut frame, |tx| handler.announce(&mut |b: &[u8]| tx(b)));
    send(&mut uart, &mut s, handler, head(&frame, n));
    let _ = uart.flush();
    let mut buf = [0u8; CHUNK];
    loop {
        let got = match uart.read(&mut buf) {
            Ok(0) => return s.stats,
            Ok(got) => got,
            Err(_) => {
                s.read_error(handler);
                continue;
            }
        };
        // `read` never returns more than the buffer holds (embedded-io's contract); the `min`
        // lets the compiler see it, so no panic path is linked for a driver that broke it.
        let got = got.min(CHUNK);
        s.stats.bytes_in += got as u64;
        observer.received(got);
        let before = s.stats.frames_out;
        let (rest, resynced) = s.skip(&buf[..got]);
        if resynced {
            let k = lost_frame(&mut frame);
            send(&mut uart, &mut s, handler, head(&frame, k));
        }
        // The handler writes through a closure; failures are collected and counted after it.
        let (mut sent, mut failed) = (0u32, 0u32);
        handler.receive(rest, &mut |b| {
            if write_all(&mut uart, b) {
                sent += 1;
            } else {
                failed += 1;
                let _ = write_all(&mut uart, &[0]);
            }
        });
        s.stats.frames_out = s.stats.frames_out.wrapping_add(sent);
        for _ in 0..failed {
            s.write_error(handler);
        }
        observer.handled(got, s.stats.frames_out.wrapping_sub(before));
    }
}

/// The async twin of [`serve`] over `embedded-io-async` (feature `async`), for embassy and other
/// executors: the same announcement, replies, error counting and resynchronisation. Bytes are
/// handed to the handler one at a time, so that each reply (at most one per byte, at a
/// delimiter) is copied out and awaited on the link before the next byte is handled.
#[cfg(feature = "async")]
pub async fn serve_async<U>(mut uart: U, handler: &mut Handler<'_>) -> LinkStats
where
    U: embedded_io_async::Read + embedded_io_async::Write,
{
    async fn write_all<W: embedded_io_async::Write>(w: &mut W, mut bytes: &[u8]) -> bool {
        while !bytes.is_empty() {
            match w.write(bytes).await {
                Ok(0) | Err(_) => return false,
                Ok(n) => bytes = bytes.get(n..).unwrap_or(&[]),
            }
        }
        true
    }
    async fn send<W: embedded_io_async::Write>(
        w: &mut W,
        s: &mut Session,
        handler: &mut Handler<'_>,
        frame: &[u8],
    ) {
        if write_all(w, frame).await {
            s.stats.frames_out = s.stats.frames_out.wrapping_add(1);
        } else {
            s.write_error(handler);
            let _ = write_all(w, &[0]).await;
        }
    }

    let mut s = Session::default();
    let mut frame = [0u8; MAX_FRAME];
    let n = capture(&mut frame, |tx| handler.announce(&mut |b: &[u8]| tx(b)));
    send(&mut uart, &mut s, handler, head(&frame, n)).await;
    let _ = uart.flush().await;
    let mut buf = [0u8; CHUNK];
    loop {
        let got = match uart.read(&mut buf).await {
            Ok(0) => return s.stats,
            Ok(got) => got,
            Err(_) => {
                s.read_error(handler);
                continue;
            }
        };
        let got = got.min(CHUNK);
        s.stats.bytes_in += got as u64;
        let (rest, resynced) = s.skip(&buf[..got]);
        if resynced {
            let k = lost_frame(&mut frame);
            send(&mut uart, &mut s, handler, head(&frame, k)).await;
        }
        for &b in rest {
            let n = capture(&mut frame, |tx| {
                handler.receive(&[b], &mut |r: &[u8]| tx(r))
            });
            if n > 0 {
                send(&mut uart, &mut s, handler, head(&frame, n)).await;
            }
        }
    }
}

//! Fault injection: a transport wrapper that damages whole frames in both directions.
//!
//! Each frame (bytes up to and including a `0x00` delimiter) is hit with probability `rate`; a
//! hit frame is, with equal odds, dropped, duplicated, truncated (a random prefix of its body
//! followed by the delimiter) or bit-flipped (one random bit anywhere, the delimiter included, so
//! frames can also merge or split). Seeded: the same seed and traffic give the same faults.

use std::collections::VecDeque;
use std::io::{Error, ErrorKind};

use embedded_io::{Read, Write};
use metaprim_core::Rng;

/// What the wrapper did, per direction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FaultCounts {
    /// Frames that passed through (hit or not).
    pub frames: u64,
    /// Frames dropped.
    pub dropped: u64,
    /// Frames sent twice.
    pub duplicated: u64,
    /// Frames cut short.
    pub truncated: u64,
    /// Frames with one bit flipped.
    pub flipped: u64,
}

impl FaultCounts {
    /// Frames hit by any fault.
    pub fn faults(&self) -> u64 {
        self.dropped + self.duplicated + self.truncated + self.flipped
    }
}

struct Injector {
    rng: Rng,
    rate: f64,
    partial: Vec<u8>,
    counts: FaultCounts,
}

impl Injector {
    fn new(seed: u64, rate: f64) -> Self {
        Self {
            rng: Rng::new(seed),
            rate,
            partial: Vec::new(),
            counts: FaultCounts::default(),
        }
    }

    /// Feeds bytes; every completed frame, faulted or not, is appended to `out`.
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<u8>) {
        for &b in bytes {
            self.partial.push(b);
            if b == 0 {
                let frame = std::mem::take(&mut self.partial);
                self.frame(frame, out);
            }
        }
    }

    fn frame(&mut self, mut frame: Vec<u8>, out: &mut Vec<u8>) {
        self.counts.frames += 1;
        if self.rate <= 0.0 || self.rng.uniform_f64() >= self.rate {
            out.extend_from_slice(&frame);
            return;
        }
        match self.rng.below(4) {
            0 => self.counts.dropped += 1,
            1 => {
                self.counts.duplicated += 1;
                out.extend_from_slice(&frame);
                out.extend_from_slice(&frame);
            }
            2 => {
                self.counts.truncated += 1;
                let keep = self.rng.below(frame.len().max(1));
                frame.truncate(keep.min(frame.len().saturating_sub(1)));
                frame.push(0);
                out.extend_from_slice(&frame);
            }
            _ => {
                self.counts.flipped += 1;
                let i = self.rng.below(frame.len());
                frame[i] ^= 1 << self.rng.below(8);
                out.extend_from_slice(&frame);
            }
        }
    }
}

/// A transport that damages frames at `rate` in both directions (see the module docs).
pub struct Faulty<T> {
    inner: T,
    tx: Injector,
    rx: Injector,
    rx_ready: VecDeque<u8>,
}

impl<T> Faulty<T> {
    /// Wraps `inner`; `rate` in [0, 1] is the probability that a frame is hit, per direction.
    /// The two directions draw from separate streams derived from `seed`.
    pub fn new(inner: T, rate: f64, seed: u64) -> Self {
        let rate = if rate.is_finite() {
            rate.clamp(0.0, 1.0)
        } else {
            0.0
        };
        Self {
            inner,
            tx: Injector::new(seed ^ 0x7478_6661_756c_7473, rate),
            rx: Injector::new(seed ^ 0x7278_6661_756c_7473, rate),
            rx_ready: VecDeque::new(),
        }
    }

    /// Faults on frames sent (host to board) and received (board to host).
    pub fn counts(&self) -> (FaultCounts, FaultCounts) {
        (self.tx.counts, self.rx.counts)
    }

    /// The wrapped transport.
    pub fn inner_mut(&mut self) -> &mut T {
        &mut self.inner
    }
}

impl<T> embedded_io::ErrorType for Faulty<T> {
    type Error = Error;
}

impl<T: Read<Error = Error>> Read for Faulty<T> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Error> {
        if buf.is_empty() {
            return Ok(0);
        }
        while self.rx_ready.is_empty() {
            let mut tmp = [0u8; 512];
            let n = self.inner.read(&mut tmp)?;
            if n == 0 {
                return Ok(0);
            }
            let mut out = Vec::new();
            self.rx.feed(&tmp[..n], &mut out);
            self.rx_ready.extend(out);
            if self.rx_ready.is_empty() {
                // A partial frame (or a dropped one): nothing to hand out yet.
                return Err(Error::from(ErrorKind::TimedOut));
            }
        }
        let n = buf.len().min(self.rx_ready.len());
        for (d, s) in buf.iter_mut().zip(self.rx_ready.drain(..n)) {
            *d = s;
        }
        Ok(n)
    }
}

impl<T: Write<Error = Error>> Write for Faulty<T> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Error> {
        let mut out = Vec::new();
        self.tx.feed(buf, &mut out);
        if !out.is_empty() {
            self.inner.write_all(&out)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Error> {
        self.inner.flush()
    }
}

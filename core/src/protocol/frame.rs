//! Framing: `COBS(postcard(message) ++ CRC-32 LE) ++ 0x00`.
//!
//! - [`encode`] writes one whole frame (delimiter included) into a caller's buffer.
//! - [`FrameDecoder`] collects bytes from a stream and yields each frame's body at a delimiter;
//!   [`decode`] turns a body back into a message, checking COBS, the length, and the CRC.
//!
//! Nothing here panics on any input (fuzzed by `fuzz/` and by the proptests in
//! `core/tests/protocol_fuzz.rs`).

use serde::{de::DeserializeOwned, Serialize};

use super::{MAX_FRAME, MAX_MESSAGE};

/// The CRC of every frame: CRC-32/ISO-HDLC (zlib, Ethernet).
pub const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Why a frame could not be built or read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameError {
    /// An empty frame (two delimiters in a row): a receiver ignores it silently.
    Empty,
    /// More than [`MAX_FRAME`] bytes before a delimiter.
    TooLong,
    /// Not valid COBS, or shorter than a CRC.
    Cobs,
    /// The CRC-32 does not match.
    Crc,
    /// The body is not a valid message of the expected type.
    Undecodable,
    /// The message does not fit [`MAX_MESSAGE`] or the output buffer.
    BufferTooSmall,
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            FrameError::Empty => "empty frame",
            FrameError::TooLong => "frame too long",
            FrameError::Cobs => "invalid COBS encoding",
            FrameError::Crc => "CRC mismatch",
            FrameError::Undecodable => "undecodable message",
            FrameError::BufferTooSmall => "message too large for the frame buffer",
        })
    }
}

impl core::error::Error for FrameError {}

/// COBS-encodes `data` into `out` (no delimiter). Returns the encoded length, or `None` if `out`
/// is too small. The encoded length is at most `data.len() + data.len() / 254 + 1`.
pub fn cobs_encode(data: &[u8], out: &mut [u8]) -> Option<usize> {
    let mut code_at = 0usize;
    let mut w = 1usize;
    let mut code = 1u8;
    if out.is_empty() {
        return None;
    }
    for &b in data {
        if b == 0 {
            *out.get_mut(code_at)? = code;
            code_at = w;
            w += 1;
            code = 1;
            if w > out.len() {
                return None;
            }
        } else {
            *out.get_mut(w)? = b;
            w += 1;
            code += 1;
            if code == 0xFF {
                *out.get_mut(code_at)? = code;
                code_at = w;
                w += 1;
                code = 1;
                if w > out.len() {
                    return None;
                }
            }
        }
    }
    *out.get_mut(code_at)? = code;
    Some(w)
}

/// Decodes COBS `data` (no delimiter) in place; returns the decoded length, or `None` if `data` is
/// not valid COBS (a zero byte, or a code running past the end).
pub fn cobs_decode_in_place(data: &mut [u8]) -> Option<usize> {
    let mut r = 0usize;
    let mut w = 0usize;
    while r < data.len() {
        let code = *data.get(r)?;
        if code == 0 {
            return None;
        }
        let run = code as usize - 1;
        let end = r.checked_add(1 + run)?;
        if end > data.len() {
            return None;
        }
        // Checked accesses (no panic path): w ≤ r always, so they never fail on valid input.
        for i in 0..run {
            let b = *data.get(r + 1 + i)?;
            if b == 0 {
                return None;
            }
            *data.get_mut(w)? = b;
            w += 1;
        }
        r = end;
        if code != 0xFF && r < data.len() {
            *data.get_mut(w)? = 0;
            w += 1;
        }
    }
    Some(w)
}

/// Encodes `msg` as one whole frame into `out`, delimiter included; returns the frame length
/// (at most [`MAX_FRAME`]).
pub fn encode<M: Serialize>(msg: &M, out: &mut [u8]) -> Result<usize, FrameError> {
    let mut raw = [0u8; MAX_MESSAGE + 4];
    let used = postcard::to_slice(msg, &mut raw[..MAX_MESSAGE])
        .map_err(|_| FrameError::BufferTooSmall)?
        .len();
    // Checked slicing throughout (no panic path in the board image): postcard wrote at most
    // MAX_MESSAGE bytes, so the CRC always fits.
    let small = FrameError::BufferTooSmall;
    let crc = CRC32.checksum(raw.get(..used).ok_or(small)?);
    let tail = raw.get_mut(used..used + 4).ok_or(small)?;
    tail.iter_mut()
        .zip(crc.to_le_bytes())
        .for_each(|(o, b)| *o = b);
    let limit = out.len().min(MAX_FRAME);
    let out = out.get_mut(..limit).ok_or(small)?;
    let n = cobs_encode(raw.get(..used + 4).ok_or(small)?, out).ok_or(small)?;
    *out.get_mut(n).ok_or(small)? = 0;
    Ok(n + 1)
}

/// Decodes one frame body (the bytes between delimiters, COBS-encoded) in place into a message.
/// Checks, in order: empty, COBS, length, CRC, postcard.
pub fn decode<M: DeserializeOwned>(body: &mut [u8]) -> Result<M, FrameError> {
    decode_with_crc(body).map(|(m, _)| m)
}

/// As [`decode`], also returning the frame's CRC-32 (a cheap identity of the message, which the
/// board uses to tell a retransmission from a new request that reuses a sequence number).
pub fn decode_with_crc<M: DeserializeOwned>(body: &mut [u8]) -> Result<(M, u32), FrameError> {
    if body.is_empty() {
        return Err(FrameError::Empty);
    }
    if body.len() > MAX_FRAME {
        return Err(FrameError::TooLong);
    }
    let n = cobs_decode_in_place(body).ok_or(FrameError::Cobs)?;
    if n < 4 {
        return Err(FrameError::Cobs);
    }
    let (payload, crc) = body
        .get(..n)
        .and_then(|b| b.split_at_checked(n - 4))
        .ok_or(FrameError::Cobs)?;
    let &[c0, c1, c2, c3] = crc else {
        return Err(FrameError::Cobs);
    };
    let want = u32::from_le_bytes([c0, c1, c2, c3]);
    if CRC32.checksum(payload) != want {
        return Err(FrameError::Crc);
    }
    let (msg, rest) =
        postcard::take_from_bytes::<M>(payload).map_err(|_| FrameError::Undecodable)?;
    if !rest.is_empty() {
        return Err(FrameError::Undecodable);
    }
    Ok((msg, want))
}

/// Collects a byte stream into frame bodies. Never blocks, never allocates; a frame longer than
/// [`MAX_FRAME`] is dropped whole and reported once at its delimiter.
#[derive(Clone, Debug)]
pub struct FrameDecoder {
    buf: [u8; MAX_FRAME],
    len: usize,
    overflow: bool,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_FRAME],
            len: 0,
            overflow: false,
        }
    }

    /// Feeds one byte. At a delimiter returns the frame body collected since the last one
    /// (`Ok`, COBS-encoded, to hand to [`decode`]), `Err(TooLong)` if it overflowed, or
    /// `Err(Empty)` for an empty frame; otherwise `None`.
    pub fn push(&mut self, byte: u8) -> Option<Result<&mut [u8], FrameError>> {
        if byte == 0 {
            let len = core::mem::replace(&mut self.len, 0);
            if core::mem::replace(&mut self.overflow, false) {
                return Some(Err(FrameError::TooLong));
            }
            if len == 0 {
                return Some(Err(FrameError::Empty));
            }
            return Some(self.buf.get_mut(..len).ok_or(FrameError::TooLong));
        }
        if self.overflow {
            return None;
        }
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = byte;
                self.len += 1;
            }
            None => {
                self.overflow = true;
                self.len = 0;
            }
        }
        None
    }

    /// Bytes collected toward the current frame.
    pub fn pending(&self) -> usize {
        self.len
    }

    /// Forgets a partial frame.
    pub fn clear(&mut self) {
        self.len = 0;
        self.overflow = false;
    }
}

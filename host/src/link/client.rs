//! The host's client: numbered requests over any transport, with a timeout and retries.
//!
//! Stop-and-wait: one request in flight. A request is resent when no reply with its sequence
//! number arrives within the timeout, or at once when the board says it could not read a frame
//! (an error reply with `SEQ_NONE`). Resending is safe because the board applies a sequence
//! number once and answers repeats from its cache; replies with another sequence number (late
//! duplicates) are ignored.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use embedded_io::{Read, Write};
use metaprim_core::protocol::endpoints::{self, Endpoint};
use metaprim_core::protocol::frame::CRC32;
use metaprim_core::protocol::{
    decode, encode, snapshot_format, Capabilities, Chunk, FrameDecoder, FrameError, Reply, Request,
    RequestBody, Response, WireError, CHUNK_BYTES, MAX_FRAME, SEQ_NONE, SNAPSHOT_FORMAT, VERSION,
};

/// Client settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClientConfig {
    /// How long to wait for a reply before resending (0: resend as soon as the transport has
    /// nothing, right for the synchronous loopback).
    pub timeout: Duration,
    /// Resends per request before giving up.
    pub retries: u32,
}

impl Default for ClientConfig {
    fn default() -> Self {
        Self {
            timeout: Duration::from_millis(200),
            retries: 50,
        }
    }
}

/// Why a call failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum ClientError {
    /// The transport failed (other than a timeout).
    Io(std::io::Error),
    /// No valid reply after all retries.
    Timeout {
        /// Attempts made.
        attempts: u32,
    },
    /// The board answered with an error.
    Board(WireError),
    /// The board answered with a response of another kind than the request's
    /// ([`Endpoint::reply`] refused it).
    UnexpectedReply(Box<Response>),
    /// A request too large to frame (a bug in the caller).
    Encode(FrameError),
    /// A snapshot to restore was written in another snapshot format or protocol version
    /// (the snapshot's numbers; this host writes and reads [`SNAPSHOT_FORMAT`] of [`VERSION`]).
    /// Nothing was sent.
    IncompatibleSnapshot {
        /// The snapshot's format.
        format: u16,
        /// The protocol version that wrote it.
        version: u16,
    },
}

impl std::fmt::Display for ClientError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ClientError::Io(e) => write!(f, "link I/O error: {e}"),
            ClientError::Timeout { attempts } => {
                write!(f, "no valid reply from the board after {attempts} attempts")
            }
            ClientError::Board(e) => write!(f, "board error: {e}"),
            ClientError::UnexpectedReply(r) => write!(f, "unexpected reply from the board: {r:?}"),
            ClientError::Encode(e) => write!(f, "cannot encode request: {e}"),
            ClientError::IncompatibleSnapshot { format, version } => write!(
                f,
                "the snapshot has format {format} of protocol {version}; this host reads \
                 format {SNAPSHOT_FORMAT} of protocol {VERSION} (take a new snapshot)"
            ),
        }
    }
}

impl std::error::Error for ClientError {}

/// Traffic counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Requests completed.
    pub requests: u64,
    /// Resends.
    pub resends: u64,
    /// Bytes written.
    pub bytes_tx: u64,
    /// Bytes read.
    pub bytes_rx: u64,
    /// Frames read that failed to decode.
    pub bad_frames: u64,
    /// Valid replies ignored (another sequence number).
    pub ignored: u64,
}

/// A client over transport `T`.
pub struct Client<T> {
    link: T,
    config: ClientConfig,
    decoder: FrameDecoder,
    pending: VecDeque<Reply>,
    seq: u32,
    stats: LinkStats,
}

impl<T: Read<Error = std::io::Error> + Write<Error = std::io::Error>> Client<T> {
    /// A client; call [`Client::hello`] before anything else.
    pub fn new(link: T, config: ClientConfig) -> Self {
        Self {
            link,
            config,
            decoder: FrameDecoder::new(),
            pending: VecDeque::new(),
            seq: 0,
            stats: LinkStats::default(),
        }
    }

    /// Traffic counters so far.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The transport.
    pub fn link_mut(&mut self) -> &mut T {
        &mut self.link
    }

    /// Gives the transport back.
    pub fn into_inner(self) -> T {
        self.link
    }

    /// Waits up to `timeout` for the board's unprompted announcement after boot and returns its
    /// capabilities (`None` if none came; the host may then just say hello).
    pub fn wait_announce(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<Capabilities>, ClientError> {
        let deadline = Instant::now() + timeout;
        loop {
            match self.next_reply(deadline)? {
                Some(Reply {
                    seq: SEQ_NONE,
                    result: Ok(Response::Hello(c)),
                }) => return Ok(Some(c)),
                Some(_) => continue,
                None => return Ok(None),
            }
        }
    }

    /// The handshake: checks the version and returns the board's capabilities.
    pub fn hello(&mut self) -> Result<Capabilities, ClientError> {
        self.request(endpoints::Hello { version: VERSION })
    }

    /// Sends a typed request and returns its typed reply (see
    /// [`metaprim_core::protocol::endpoints`]); a response of another kind is
    /// [`ClientError::UnexpectedReply`]. Retries as [`Client::call`].
    pub fn request<E: Endpoint>(&mut self, req: E) -> Result<E::Reply, ClientError> {
        let r = self.call(req.into_body())?;
        E::reply(r).map_err(|r| ClientError::UnexpectedReply(Box::new(r)))
    }

    /// Sends a request and returns the board's response, resending on timeouts and link errors.
    pub fn call(&mut self, body: RequestBody) -> Result<Response, ClientError> {
        self.seq = match self.seq.wrapping_add(1) {
            SEQ_NONE => 1,
            s => s,
        };
        let req = Request {
            seq: self.seq,
            body,
        };
        let mut frame = [0u8; MAX_FRAME];
        let n = encode(&req, &mut frame).map_err(ClientError::Encode)?;
        let attempts = self.config.retries.saturating_add(1);
        for attempt in 0..attempts {
            if attempt > 0 {
                self.stats.resends += 1;
            }
            self.link.write_all(&frame[..n]).map_err(ClientError::Io)?;
            self.link.flush().map_err(ClientError::Io)?;
            self.stats.bytes_tx += n as u64;
            let deadline = Instant::now() + self.config.timeout;
            while let Some(reply) = self.next_reply(deadline)? {
                if reply.seq == self.seq {
                    self.stats.requests += 1;
                    return reply.result.map_err(ClientError::Board);
                }
                if reply.seq == SEQ_NONE
                    && matches!(
                        reply.result,
                        Err(WireError::Undecodable
                            | WireError::CrcMismatch
                            | WireError::FrameTooLong)
                    )
                {
                    break; // the board could not read a frame: resend now
                }
                self.stats.ignored += 1;
            }
        }
        Err(ClientError::Timeout { attempts })
    }

    /// Downloads a snapshot of the board's learner (in `CHUNK_BYTES` chunks) and checks its
    /// CRC-32. Returns the board's bytes followed by that CRC-32 (LE), so a snapshot damaged
    /// while kept is refused by [`Client::restore`]. Keep it to restore after a board reset.
    pub fn snapshot(&mut self) -> Result<Vec<u8>, ClientError> {
        let (total, crc) = self.request(endpoints::SnapshotBegin)?;
        let mut out = Vec::with_capacity(total as usize);
        while (out.len() as u32) < total {
            let offset = out.len() as u32;
            match self.request(endpoints::SnapshotChunk { offset })? {
                (o, bytes) if o == offset && !bytes.is_empty() => out.extend_from_slice(&bytes),
                (offset, bytes) => {
                    return Err(ClientError::UnexpectedReply(Box::new(Response::Chunk {
                        offset,
                        bytes,
                    })))
                }
            }
        }
        out.truncate(total as usize);
        if CRC32.checksum(&out) != crc {
            return Err(ClientError::Board(WireError::CrcMismatch));
        }
        out.extend_from_slice(&crc.to_le_bytes());
        Ok(out)
    }

    /// Uploads a snapshot taken by [`Client::snapshot`]; returns the samples restored. A
    /// snapshot of another format or protocol version is refused before anything is sent
    /// ([`ClientError::IncompatibleSnapshot`]; the board would refuse it too, with
    /// `WireError::IncompatibleSnapshot`). The board checks the CRC-32 it wrote and refuses a
    /// damaged snapshot (`Board(CrcMismatch)`), keeping no learner.
    pub fn restore(&mut self, snapshot: &[u8]) -> Result<u16, ClientError> {
        let Some((snapshot, crc)) = snapshot.split_last_chunk::<4>() else {
            return Err(ClientError::Board(WireError::BadRequest));
        };
        match snapshot_format(snapshot) {
            Some((SNAPSHOT_FORMAT, VERSION)) | None => {} // None: the board names the damage
            Some((format, version)) => {
                return Err(ClientError::IncompatibleSnapshot { format, version })
            }
        }
        let crc = u32::from_le_bytes(*crc);
        let total =
            u32::try_from(snapshot.len()).map_err(|_| ClientError::Board(WireError::BadRequest))?;
        self.request(endpoints::RestoreBegin { total_bytes: total })?;
        for (k, chunk) in snapshot.chunks(CHUNK_BYTES).enumerate() {
            let bytes =
                Chunk::from_slice(chunk).map_err(|_| ClientError::Board(WireError::BadRequest))?;
            self.request(endpoints::RestoreChunk {
                offset: (k * CHUNK_BYTES) as u32,
                bytes,
            })?;
        }
        self.request(endpoints::RestoreCommit { crc })
    }

    /// Reads until one reply decodes or the deadline passes (`None`).
    fn next_reply(&mut self, deadline: Instant) -> Result<Option<Reply>, ClientError> {
        let mut buf = [0u8; 256];
        loop {
            if let Some(r) = self.pending.pop_front() {
                return Ok(Some(r));
            }
            match self.link.read(&mut buf) {
                Ok(0) => {
                    return Err(ClientError::Io(std::io::Error::from(
                        std::io::ErrorKind::UnexpectedEof,
                    )))
                }
                Ok(n) => {
                    self.stats.bytes_rx += n as u64;
                    for &b in &buf[..n] {
                        match self.decoder.push(b) {
                            None | Some(Err(FrameError::Empty)) => {}
                            Some(Err(_)) => self.stats.bad_frames += 1,
                            Some(Ok(body)) => match decode::<Reply>(body) {
                                Ok(r) => self.pending.push_back(r),
                                Err(_) => self.stats.bad_frames += 1,
                            },
                        }
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {
                    if Instant::now() >= deadline {
                        return Ok(None);
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(ClientError::Io(e)),
            }
        }
    }
}

//! The host's client: numbered requests over any transport, with a timeout and retries.
//!
//! Stop-and-wait: one request in flight. A request is resent when no reply with its sequence
//! number arrives within the timeout, or at once when the board says it could not read a frame
//! (an error reply with `SEQ_NONE`). Resending is safe because the board applies a sequence
//! number once and answers repeats from its cache; replies with another sequence number (late
//! duplicates) are ignored.
//!
//! The timeout adapts to the link as TCP's retransmission timeout does (RFC 6298, [`Rto`]): a
//! smoothed round trip plus four times its mean deviation, measured only on requests answered
//! at the first attempt (Karn's rule), kept between [`ClientConfig::min_timeout`] and
//! [`ClientConfig::max_timeout`], and doubled after each timeout. A fixed timeout (the 50 ms a
//! study used) makes every lost frame over a sub-millisecond TCP link cost 50 ms; the adapted one
//! costs a few round trips (issue 16, BENCHMARKS).
//!
//! A networked board (`metaprim link serve`) may refuse a session: [`WireError::Busy`] (another
//! session holds it) and [`WireError::Unauthorized`] (missing or wrong token) end a call at
//! once as [`ClientError::Board`], never after the retries.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use embedded_io::{Read, Write};
use metaprim_core::protocol::endpoints::{self, Endpoint};
use metaprim_core::protocol::frame::CRC32;
use metaprim_core::protocol::{
    decode, encode, snapshot_format, Capabilities, Chunk, FrameDecoder, FrameError, Reply, Request,
    RequestBody, Response, Token, WireError, CHUNK_BYTES, MAX_FRAME, MAX_TOKEN, SEQ_NONE,
    SNAPSHOT_FORMAT, VERSION,
};

/// The environment variable holding a networked board's session token (`metaprim link serve`
/// and every client: `link check`, `--via tcp:...`). Preferred to `--token`, which other users
/// of the machine can read in the process list.
pub const TOKEN_ENV: &str = "METAPRIM_TOKEN";

/// A token from text: its UTF-8 bytes; empty is none.
pub fn parse_token(text: &str) -> Result<Option<Token>, ClientError> {
    if text.is_empty() {
        return Ok(None);
    }
    Token::from_slice(text.as_bytes())
        .map(Some)
        .map_err(|_| ClientError::TokenTooLong)
}

/// The token in [`TOKEN_ENV`], if set and not empty.
pub fn env_token() -> Result<Option<Token>, ClientError> {
    match std::env::var(TOKEN_ENV) {
        Ok(t) => parse_token(&t),
        Err(_) => Ok(None),
    }
}

/// The default of [`ClientConfig::handshake`].
pub const DEFAULT_HANDSHAKE: Duration = Duration::from_secs(3);

/// Client settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClientConfig {
    /// How long to wait for the first reply before resending, until round trips are measured
    /// (RFC 6298's initial RTO). 0: resend as soon as the transport has nothing, with no
    /// adaptation (right for the synchronous loopback).
    pub timeout: Duration,
    /// Resends per request before giving up.
    pub retries: u32,
    /// The adapted timeout's floor (RFC 6298 says 1 s for the Internet; a board link answers in
    /// well under a millisecond, and a spurious resend only costs a cached reply).
    pub min_timeout: Duration,
    /// The adapted timeout's ceiling, after backoff too (at least `timeout`).
    pub max_timeout: Duration,
    /// How long [`Client::hello`] may take in all, resends included, before it gives up with
    /// [`ClientError::HandshakeTimeout`] (default 3 s): a dead or garbage-sending board is
    /// known dead in seconds, whatever `retries` allows later in a session.
    pub handshake: Duration,
}

impl Default for ClientConfig {
    fn default() -> Self {
        Self {
            timeout: Duration::from_millis(200),
            retries: 50,
            min_timeout: Duration::from_millis(1),
            max_timeout: Duration::from_secs(1),
            handshake: DEFAULT_HANDSHAKE,
        }
    }
}

/// The retransmission timeout estimator of RFC 6298 (sec. 2): after the first measured round
/// trip R, SRTT = R and RTTVAR = R/2; after each later one, RTTVAR = 3/4 RTTVAR + 1/4 |SRTT − R|
/// and SRTT = 7/8 SRTT + 1/8 R; RTO = SRTT + 4 RTTVAR, clamped to [floor, ceiling]. Each timeout
/// doubles RTO (up to the ceiling) until the next measurement (sec. 5.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rto {
    srtt: Option<f64>,
    rttvar: f64,
    rto: f64,
    floor: f64,
    ceiling: f64,
}

impl Rto {
    /// An estimator starting at `initial`, kept in `[floor, ceiling]` once it adapts.
    pub fn new(initial: Duration, floor: Duration, ceiling: Duration) -> Self {
        let ceiling = ceiling.max(initial).max(floor).as_secs_f64();
        Self {
            srtt: None,
            rttvar: 0.0,
            rto: initial.as_secs_f64(),
            floor: floor.as_secs_f64(),
            ceiling,
        }
    }

    /// The current timeout.
    pub fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.rto)
    }

    /// The smoothed round trip, once one was measured.
    pub fn srtt(&self) -> Option<Duration> {
        self.srtt.map(Duration::from_secs_f64)
    }

    /// Takes a round trip measured on a request answered at its first attempt.
    pub fn measured(&mut self, rtt: Duration) {
        let r = rtt.as_secs_f64();
        let srtt = match self.srtt {
            None => {
                self.rttvar = r / 2.0;
                r
            }
            Some(s) => {
                self.rttvar = 0.75 * self.rttvar + 0.25 * (s - r).abs();
                0.875 * s + 0.125 * r
            }
        };
        self.srtt = Some(srtt);
        self.rto = (srtt + 4.0 * self.rttvar).clamp(self.floor, self.ceiling);
    }

    /// A timeout expired: back off.
    pub fn backoff(&mut self) {
        self.rto = (self.rto * 2.0).clamp(self.floor, self.ceiling);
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
    /// No valid reply to the handshake within [`ClientConfig::handshake`].
    HandshakeTimeout {
        /// The time allowed.
        limit: Duration,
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
    /// The board closed the connection (a networked board ends an idle session, refuses a
    /// second one or a wrong token, or was stopped).
    Closed,
    /// The session token (`METAPRIM_TOKEN` or `--token`) is longer than
    /// [`MAX_TOKEN`] bytes.
    TokenTooLong,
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
            ClientError::HandshakeTimeout { limit, attempts } => write!(
                f,
                "no valid reply to the handshake within {:.1} s ({attempts} attempts): is a \
                 board running metaprim's firmware there?",
                limit.as_secs_f64()
            ),
            ClientError::Board(e) => write!(f, "board error: {e}"),
            ClientError::UnexpectedReply(r) => write!(f, "unexpected reply from the board: {r:?}"),
            ClientError::Encode(e) => write!(f, "cannot encode request: {e}"),
            ClientError::Closed => f.write_str(
                "the board closed the connection (idle too long, busy, refused, or stopped)",
            ),
            ClientError::TokenTooLong => {
                write!(f, "the session token is longer than {MAX_TOKEN} bytes")
            }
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
    /// Resends after a timeout expired (the rest were at once, after the board said it could not
    /// read a frame).
    pub timeouts: u64,
}

/// A client over transport `T`.
pub struct Client<T> {
    link: T,
    config: ClientConfig,
    decoder: FrameDecoder,
    pending: VecDeque<Reply>,
    seq: u32,
    stats: LinkStats,
    rto: Rto,
    token: Option<Token>,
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
            rto: Rto::new(config.timeout, config.min_timeout, config.max_timeout),
            token: None,
        }
    }

    /// Sets the token the handshake sends (see [`Client::hello`]).
    pub fn set_token(&mut self, token: Option<Token>) {
        self.token = token;
    }

    /// The retransmission timeout estimator (its current timeout and smoothed round trip).
    pub fn rto(&self) -> Rto {
        self.rto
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

    /// The handshake: checks the version and returns the board's capabilities. Sends the token
    /// set with [`Client::set_token`], or else the one in the environment variable
    /// [`TOKEN_ENV`] (`METAPRIM_TOKEN`), or none. A networked board with a token refuses a
    /// missing or wrong one ([`WireError::Unauthorized`]); other boards ignore it.
    pub fn hello(&mut self) -> Result<Capabilities, ClientError> {
        let token = match &self.token {
            Some(t) => Some(t.clone()),
            None => env_token()?,
        };
        let limit = self.config.handshake;
        let body = endpoints::Hello {
            version: VERSION,
            token,
        }
        .into_body();
        match self.call_until(body, Some(Instant::now() + limit)) {
            Err(ClientError::Timeout { attempts }) => {
                Err(ClientError::HandshakeTimeout { limit, attempts })
            }
            r => <endpoints::Hello as Endpoint>::reply(r?)
                .map_err(|r| ClientError::UnexpectedReply(Box::new(r))),
        }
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
        self.call_until(body, None)
    }

    /// [`Client::call`], giving up at `deadline` if one is given (each wait ends there too).
    fn call_until(
        &mut self,
        body: RequestBody,
        deadline: Option<Instant>,
    ) -> Result<Response, ClientError> {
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
        let adaptive = !self.config.timeout.is_zero();
        let mut timed_out = false;
        let mut made = 0;
        for attempt in 0..attempts {
            let left = deadline.map(|d| d.saturating_duration_since(Instant::now()));
            if left.is_some_and(|l| l.is_zero()) {
                break;
            }
            made += 1;
            if attempt > 0 {
                self.stats.resends += 1;
            }
            if timed_out {
                self.stats.timeouts += 1;
                if adaptive {
                    self.rto.backoff();
                }
            }
            timed_out = true;
            self.link.write_all(&frame[..n]).map_err(ClientError::Io)?;
            self.link.flush().map_err(ClientError::Io)?;
            self.stats.bytes_tx += n as u64;
            let sent = Instant::now();
            let wait = if adaptive {
                self.rto.timeout()
            } else {
                Duration::ZERO
            };
            let wait = left.map_or(wait, |l| wait.min(l));
            let until = sent + wait;
            while let Some(reply) = self.next_reply(until)? {
                if reply.seq == self.seq {
                    self.stats.requests += 1;
                    if adaptive && attempt == 0 {
                        self.rto.measured(sent.elapsed());
                    }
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
                    timed_out = false;
                    break; // the board could not read a frame: resend now
                }
                self.stats.ignored += 1;
            }
        }
        Err(ClientError::Timeout { attempts: made })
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
                if r.seq == SEQ_NONE && r.result == Err(WireError::Busy) {
                    return Err(ClientError::Board(WireError::Busy));
                }
                return Ok(Some(r));
            }
            match self.link.read(&mut buf) {
                Ok(0) => return Err(ClientError::Closed),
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
                    // A link that never stops sending (garbage, or another client's replies)
                    // must not hold the wait past its deadline.
                    if self.pending.is_empty() && Instant::now() >= deadline {
                        return Ok(None);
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

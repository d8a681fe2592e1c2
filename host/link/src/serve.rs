//! A simulated board over a byte stream: reads bytes, feeds the firmware's target-independent
//! [`Handler`], writes its replies.
//!
//! - [`serve`]: one stream until it ends (the serial and pseudo-terminal tests).
//! - [`serve_tcp`]: `metaprim link serve`, a board on a TCP port that holds up against careless
//!   and hostile clients (issue 16):
//!   - **One session at a time, explicitly.** The session owns the board until it ends; a client
//!     that connects meanwhile gets one [`WireError::Busy`] reply (sequence number
//!     [`SEQ_NONE`]) at once and is disconnected, never queued.
//!   - **Timeouts in the session.** A session that completes no valid request frame for
//!     [`ServeConfig::idle`] is dropped (an idle client, or one dribbling a byte per 100 ms); a
//!     reply the client does not read within [`ServeConfig::io_timeout`] drops it too (a client
//!     that sends without reading fills the socket buffers and would block the board's writes).
//!   - **A fresh decoder per connection.** Frames are collected per session, and the handler's
//!     own decoder is cleared ([`Handler::reset_link`]) when one begins, so a client that
//!     disconnects mid-frame cannot corrupt the next client's first frame.
//!   - **A shared token.** With [`ServeConfig::token`] set, a session's first valid request must
//!     be a `Hello` carrying that token; anything else is answered [`WireError::Unauthorized`]
//!     and the connection closed, and no byte of it reaches the handler (which ignores the token:
//!     on a serial line the board has no network to guard). Without a token the CLI binds only
//!     to loopback addresses ([`check_listen`]).

use std::io::{ErrorKind, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use metaprim_core::protocol::{
    decode, encode, FrameDecoder, FrameError, Reply, Request, RequestBody, Token, WireError,
    MAX_FRAME, SEQ_NONE,
};
use metaprim_firmware::Handler;

/// Serves `handler` until the stream ends, an I/O error other than a timeout occurs, or `stop`
/// is set (checked whenever a read times out). Announces itself first, as a booting board does,
/// after forgetting any partial frame of an earlier stream. Returns the number of bytes
/// received.
pub fn serve<R: Read, W: Write>(
    handler: &mut Handler<'_>,
    mut rx: R,
    mut tx: W,
    stop: &AtomicBool,
) -> std::io::Result<u64> {
    handler.reset_link();
    let mut out = Vec::new();
    handler.announce(&mut |b: &[u8]| out.extend_from_slice(b));
    tx.write_all(&out)?;
    tx.flush()?;
    let mut total = 0u64;
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::Relaxed) {
        let n = match rx.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if is_timeout(&e) => continue,
            Err(e) => return Err(e),
        };
        total += n as u64;
        out.clear();
        handler.receive(&buf[..n], &mut |b: &[u8]| out.extend_from_slice(b));
        if !out.is_empty() {
            tx.write_all(&out)?;
            tx.flush()?;
        }
    }
    Ok(total)
}

fn is_timeout(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
    )
}

/// Settings of [`serve_tcp`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServeConfig {
    /// A session that completes no valid request frame for this long is dropped (default 5 s:
    /// a study sends a request every few milliseconds; a person typing does not hold a board).
    pub idle: Duration,
    /// How long one write of replies may block before the session is dropped (default 2 s).
    pub io_timeout: Duration,
    /// How often a session wakes without data to check the idle time and the stop flag (the
    /// socket's read timeout; default 50 ms).
    pub poll: Duration,
    /// The shared token a session's first Hello must carry; `None`: any Hello (loopback only).
    pub token: Option<Token>,
}

impl Default for ServeConfig {
    fn default() -> Self {
        Self {
            idle: Duration::from_secs(5),
            io_timeout: Duration::from_secs(2),
            poll: Duration::from_millis(50),
            token: None,
        }
    }
}

/// How a session ended.
#[derive(Debug)]
#[non_exhaustive]
pub enum SessionEnd {
    /// The client closed the connection.
    Closed,
    /// No valid request for [`ServeConfig::idle`].
    Idle,
    /// The first request was not a Hello with the server's token.
    Unauthorized,
    /// The stop flag was set.
    Stopped,
    /// A read or write failed (a write timeout: the client does not read its replies).
    Io(std::io::Error),
}

impl std::fmt::Display for SessionEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SessionEnd::Closed => f.write_str("closed by the client"),
            SessionEnd::Idle => f.write_str("dropped: idle"),
            SessionEnd::Unauthorized => f.write_str("refused: missing or wrong token"),
            SessionEnd::Stopped => f.write_str("stopped"),
            SessionEnd::Io(e) if is_timeout(e) => {
                f.write_str("dropped: the client does not read its replies")
            }
            SessionEnd::Io(e) => write!(f, "dropped: {e}"),
        }
    }
}

/// What [`serve_tcp`] reports about each connection.
#[derive(Debug)]
#[non_exhaustive]
pub enum Event {
    /// A session ended: its peer, bytes received and why.
    Session(Option<SocketAddr>, u64, SessionEnd),
    /// A connection was refused with [`WireError::Busy`].
    Busy(Option<SocketAddr>),
    /// `accept` failed (e.g. out of file descriptors); the server goes on.
    Accept(std::io::Error),
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let peer = |p: &Option<SocketAddr>| p.map_or("?".to_string(), |a| a.to_string());
        match self {
            Event::Session(p, bytes, end) => {
                write!(f, "{}: session of {bytes} bytes {end}", peer(p))
            }
            Event::Busy(p) => write!(f, "{}: refused, busy", peer(p)),
            Event::Accept(e) => write!(f, "accept failed: {e}"),
        }
    }
}

/// Why a `--listen` address is refused.
#[derive(Debug, PartialEq, Eq)]
pub enum ListenError {
    /// It does not resolve.
    Resolve(String),
    /// It is not a loopback address and no token was given.
    NeedsToken(SocketAddr),
}

impl std::fmt::Display for ListenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ListenError::Resolve(e) => f.write_str(e),
            ListenError::NeedsToken(a) => write!(
                f,
                "--listen {a} is not a loopback address: anyone who can reach it could \
                 configure, reset or restore the board. Give a shared token (--token or \
                 METAPRIM_TOKEN) or listen on 127.0.0.1 / [::1]"
            ),
        }
    }
}

/// Resolves `listen` and checks it may be served: every address it resolves to must be a
/// loopback address unless there is a token.
pub fn check_listen(listen: &str, has_token: bool) -> Result<Vec<SocketAddr>, ListenError> {
    let addrs: Vec<SocketAddr> = listen
        .to_socket_addrs()
        .map_err(|e| ListenError::Resolve(format!("--listen {listen}: {e}")))?
        .collect();
    if addrs.is_empty() {
        return Err(ListenError::Resolve(format!(
            "--listen {listen} resolves to no address"
        )));
    }
    if !has_token {
        if let Some(a) = addrs.iter().find(|a| !a.ip().is_loopback()) {
            return Err(ListenError::NeedsToken(*a));
        }
    }
    Ok(addrs)
}

/// Serves `handler` on `listener`, one session at a time (see the module docs), until `stop`
/// is set (checked after each accepted connection and in the session). Reports every
/// connection to `log`.
pub fn serve_tcp(
    listener: &TcpListener,
    handler: &mut Handler<'_>,
    config: &ServeConfig,
    stop: &AtomicBool,
    log: &(dyn Fn(Event) + Sync),
) {
    let board = Mutex::new(handler);
    let active = AtomicBool::new(false);
    std::thread::scope(|scope| {
        for conn in listener.incoming() {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let stream = match conn {
                Ok(s) => s,
                Err(e) => {
                    log(Event::Accept(e));
                    std::thread::sleep(config.poll);
                    continue;
                }
            };
            let peer = stream.peer_addr().ok();
            if active.swap(true, Ordering::SeqCst) {
                refuse_busy(stream, config);
                log(Event::Busy(peer));
                continue;
            }
            let (board, active) = (&board, &active);
            scope.spawn(move || {
                let mut guard = board.lock().unwrap_or_else(|p| p.into_inner());
                let (bytes, end) = session(&mut guard, stream, config, stop);
                drop(guard);
                active.store(false, Ordering::SeqCst);
                log(Event::Session(peer, bytes, end));
            });
        }
    });
}

/// Sends one `Busy` reply and closes, after reading what the client sent meanwhile for at most
/// one poll interval (closing a socket with unread input resets it, and the reset could
/// discard the reply before the client reads it).
fn refuse_busy(mut stream: TcpStream, config: &ServeConfig) {
    let _ = stream.set_nodelay(true);
    let _ = stream.set_write_timeout(Some(config.poll));
    let _ = write_reply(&mut stream, SEQ_NONE, WireError::Busy);
    let _ = stream.shutdown(Shutdown::Write);
    let _ = stream.set_read_timeout(Some(config.poll.min(Duration::from_millis(50))));
    let mut sink = [0u8; 512];
    let until = Instant::now() + config.poll.min(Duration::from_millis(50));
    while Instant::now() < until {
        match stream.read(&mut sink) {
            Ok(0) | Err(_) => break,
            Ok(_) => {}
        }
    }
}

fn write_reply(stream: &mut TcpStream, seq: u32, e: WireError) -> std::io::Result<()> {
    let mut frame = [0u8; MAX_FRAME];
    let n = encode(
        &Reply {
            seq,
            result: Err(e),
        },
        &mut frame,
    )
    .unwrap_or(0);
    stream.write_all(&frame[..n])?;
    stream.flush()
}

/// Compares tokens in time independent of where they differ.
fn token_matches(want: &Token, got: Option<&Token>) -> bool {
    let Some(got) = got else { return false };
    want.len() == got.len() && want.iter().zip(got).fold(0u8, |d, (a, b)| d | (a ^ b)) == 0
}

fn wire_error(e: FrameError) -> WireError {
    match e {
        FrameError::TooLong => WireError::FrameTooLong,
        FrameError::Crc => WireError::CrcMismatch,
        _ => WireError::Undecodable,
    }
}

/// One session: returns the bytes received and how it ended.
fn session(
    handler: &mut Handler<'_>,
    mut stream: TcpStream,
    config: &ServeConfig,
    stop: &AtomicBool,
) -> (u64, SessionEnd) {
    let mut total = 0u64;
    let setup = stream
        .set_nodelay(true)
        .and_then(|()| stream.set_read_timeout(Some(config.poll.max(Duration::from_millis(1)))))
        .and_then(|()| stream.set_write_timeout(Some(config.io_timeout)));
    if let Err(e) = setup {
        return (0, SessionEnd::Io(e));
    }
    handler.reset_link();
    let mut out = Vec::new();
    handler.announce(&mut |b: &[u8]| out.extend_from_slice(b));
    if let Err(e) = stream.write_all(&out) {
        return (0, SessionEnd::Io(e));
    }
    let mut authorised = config.token.is_none();
    let mut frames = FrameDecoder::new();
    let mut last_request = Instant::now();
    let mut buf = [0u8; 512];
    loop {
        if stop.load(Ordering::Relaxed) {
            return (total, SessionEnd::Stopped);
        }
        if last_request.elapsed() >= config.idle {
            return (total, SessionEnd::Idle);
        }
        let n = match stream.read(&mut buf) {
            Ok(0) => return (total, SessionEnd::Closed),
            Ok(n) => n,
            Err(e) if is_timeout(&e) => continue,
            Err(e) => return (total, SessionEnd::Io(e)),
        };
        total += n as u64;
        out.clear();
        let mut tx = |b: &[u8]| out.extend_from_slice(b);
        // Bytes from `handed` on go to the handler (all of them once the session is authorised).
        let mut handed = if authorised { 0 } else { n };
        let mut refused = false;
        for (i, &b) in buf[..n].iter().enumerate() {
            let request = match frames.push(b) {
                None | Some(Err(FrameError::Empty)) => continue,
                Some(Err(e)) => Err(e),
                Some(Ok(body)) => decode::<Request>(body),
            };
            match request {
                Ok(req) => {
                    last_request = Instant::now();
                    if authorised {
                        continue;
                    }
                    let ok = match (&req.body, &config.token) {
                        (RequestBody::Hello { token, .. }, Some(want)) => {
                            token_matches(want, token.as_ref())
                        }
                        _ => false,
                    };
                    if ok {
                        authorised = true;
                        let mut frame = [0u8; MAX_FRAME];
                        let m = encode(&req, &mut frame).unwrap_or(0);
                        handler.receive(&frame[..m], &mut tx);
                        handed = i + 1;
                    } else {
                        let mut frame = [0u8; MAX_FRAME];
                        let reply = Reply {
                            seq: req.seq,
                            result: Err(WireError::Unauthorized),
                        };
                        let m = encode(&reply, &mut frame).unwrap_or(0);
                        tx(&frame[..m]);
                        refused = true;
                        break;
                    }
                }
                Err(e) if !authorised => {
                    let mut frame = [0u8; MAX_FRAME];
                    let reply = Reply {
                        seq: SEQ_NONE,
                        result: Err(wire_error(e)),
                    };
                    let m = encode(&reply, &mut frame).unwrap_or(0);
                    tx(&frame[..m]);
                }
                Err(_) => {}
            }
        }
        if authorised && !refused && handed < n {
            handler.receive(&buf[handed..n], &mut tx);
        }
        if !out.is_empty() {
            if let Err(e) = stream.write_all(&out).and_then(|()| stream.flush()) {
                return (total, SessionEnd::Io(e));
            }
        }
        if refused {
            let _ = stream.shutdown(Shutdown::Both);
            return (total, SessionEnd::Unauthorized);
        }
    }
}

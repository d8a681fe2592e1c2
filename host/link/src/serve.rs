//! A simulated board over a byte stream: reads bytes, feeds the firmware's target-independent
//! [`Handler`], writes its replies.
//!
//! - [`serve`]: one stream until it ends (the serial and pseudo-terminal tests).
//! - [`serve_tcp`]: `metaprim link serve`, a board on a TCP port that holds up against careless
//!   and hostile clients (issue 16):
//!   - **A session only after a valid Hello.** Every connection gets its own thread and the
//!     board's announce; it holds the board only once it has sent a valid `Hello` (with the
//!     token where one is set) within [`ServeConfig::auth`] (500 ms), and is closed when that
//!     runs out. A client that connects and sends nothing therefore never blocks one that
//!     authenticates. At most [`MAX_CONNECTIONS`] connections at once; one more is sent `Busy`
//!     without blocking and closed.
//!   - **One session at a time, explicitly.** The session owns the board until it ends; a
//!     client whose valid Hello comes meanwhile gets one [`WireError::Busy`] reply (sequence
//!     number [`SEQ_NONE`]) and is disconnected, never queued; busy refusals run concurrently.
//!   - **Timeouts in the session.** A session that completes no valid request frame for
//!     [`ServeConfig::idle`] is dropped (an idle client, or one dribbling a byte per 100 ms); a
//!     batch of replies the client does not read within [`ServeConfig::io_timeout`] in all drops
//!     it too (a client that sends without reading fills the socket buffers and would block the
//!     board's writes).
//!   - **A fresh decoder per connection.** Frames are collected per session, and the handler's
//!     own decoder is cleared ([`Handler::reset_link`]) when one begins, so a client that
//!     disconnects mid-frame cannot corrupt the next client's first frame.
//!   - **A shared token.** With [`ServeConfig::token`] set, a connection's first valid request
//!     must be a `Hello` carrying that token (compared in constant time); anything else is
//!     answered [`WireError::Unauthorized`] and the connection closed, and no byte of it
//!     reaches the handler (which ignores the token: on a serial line the board has no network
//!     to guard). Failed checks are rate-limited per peer address: after the n-th failure in a
//!     row the next check from that address waits [`token_delay`]`(n)` (10 ms doubling, at most
//!     [`MAX_TOKEN_DELAY`]), and checks over parallel connections are spaced by it too; a valid
//!     token clears it. Without a token the CLI binds only to loopback addresses
//!     ([`check_listen`]), and the first request must still be a `Hello`.

use std::collections::HashMap;
use std::io::{ErrorKind, Read, Write};
use std::net::{IpAddr, Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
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
    /// How long writing one batch of replies may take in all before the session is dropped
    /// (default 2 s; a deadline for the whole batch, not per `write` call).
    pub io_timeout: Duration,
    /// How often a session wakes without data to check the idle time and the stop flag (the
    /// socket's read timeout; default 50 ms).
    pub poll: Duration,
    /// The shared token a session's first Hello must carry; `None`: any Hello (loopback only).
    pub token: Option<Token>,
    /// How long a new connection has to send a valid Hello (default 500 ms). Until it has, it
    /// does not hold the board, and it is closed when this runs out.
    pub auth: Duration,
}

impl Default for ServeConfig {
    fn default() -> Self {
        Self {
            idle: Duration::from_secs(5),
            io_timeout: Duration::from_secs(2),
            poll: Duration::from_millis(50),
            token: None,
            auth: Duration::from_millis(500),
        }
    }
}

/// Most connections [`serve_tcp`] handles at once (one session and the rest waiting for their
/// Hello); a connection beyond it is sent `Busy` without blocking and closed at once.
pub const MAX_CONNECTIONS: usize = 64;

/// The delay before the token check that follows the first failed one from a peer address;
/// each further failure doubles it, up to [`MAX_TOKEN_DELAY`]. A valid token clears it.
pub const FIRST_TOKEN_DELAY: Duration = Duration::from_millis(10);

/// The longest delay before a token check. A Hello that would have to wait longer (a peer
/// trying tokens over many connections at once) is refused without a check.
pub const MAX_TOKEN_DELAY: Duration = Duration::from_secs(1);

/// The send buffer of a connection (bytes; the kernel doubles it for its bookkeeping): a few
/// hundred replies.
const SEND_BUFFER: usize = 32 << 10;

/// Peer addresses remembered for the token delay; beyond this the oldest-expired are forgotten.
const MAX_PENALISED_PEERS: usize = 4096;

/// How a session ended.
#[derive(Debug)]
#[non_exhaustive]
pub enum SessionEnd {
    /// The client closed the connection.
    Closed,
    /// No valid request for [`ServeConfig::idle`].
    Idle,
    /// The first request was not a Hello with the server's token (or, without a token, not a
    /// Hello), or the peer's token delay was too long ([`MAX_TOKEN_DELAY`]).
    Unauthorized,
    /// No valid Hello within [`ServeConfig::auth`]: the connection never held the board.
    NoHello,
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
            SessionEnd::NoHello => f.write_str("dropped: no Hello in time"),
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
    /// A connection ended: its peer, bytes received and why (a session if it said a valid
    /// Hello while the board was free).
    Session(Option<SocketAddr>, u64, SessionEnd),
    /// A connection was refused with [`WireError::Busy`] (after a valid Hello, or at once when
    /// [`MAX_CONNECTIONS`] were open).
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
/// is set (checked after each accepted connection and in every connection). Each connection
/// has its own thread, so a slow or hostile one never delays the others; at most
/// [`MAX_CONNECTIONS`] at once. Reports every connection to `log`.
pub fn serve_tcp(
    listener: &TcpListener,
    handler: &mut Handler<'_>,
    config: &ServeConfig,
    stop: &AtomicBool,
    log: &(dyn Fn(Event) + Sync),
) {
    // The announce is the board's capabilities, the same for every connection: sent before
    // the Hello without touching the board.
    let mut announce = Vec::new();
    handler.announce(&mut |b: &[u8]| announce.extend_from_slice(b));
    let shared = Shared {
        board: Mutex::new(handler),
        active: AtomicBool::new(false),
        open: AtomicUsize::new(0),
        penalties: Mutex::new(HashMap::new()),
        announce,
    };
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
            if shared.open.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
                shared.open.fetch_sub(1, Ordering::SeqCst);
                shed(stream);
                log(Event::Busy(peer));
                continue;
            }
            let shared = &shared;
            scope.spawn(move || {
                let event = connection(shared, stream, peer, config, stop);
                shared.open.fetch_sub(1, Ordering::SeqCst);
                log(event);
            });
        }
    });
}

/// What the connections of one [`serve_tcp`] share.
struct Shared<'h, 'b> {
    board: Mutex<&'h mut Handler<'b>>,
    /// A session holds the board.
    active: AtomicBool,
    /// Connections open.
    open: AtomicUsize,
    /// Per peer address: failed token checks in a row, and when its next check may happen.
    penalties: Mutex<HashMap<IpAddr, (u32, Instant)>>,
    announce: Vec<u8>,
}

impl Shared<'_, '_> {
    /// The moment the token check of a Hello from `ip` may happen (reserved, so Hellos from one
    /// peer over several connections are checked one delay apart), or `None` if that is more
    /// than [`MAX_TOKEN_DELAY`] away.
    fn token_slot(&self, ip: IpAddr) -> Option<Instant> {
        let now = Instant::now();
        let mut p = self.penalties.lock().unwrap_or_else(|e| e.into_inner());
        let Some((fails, next)) = p.get_mut(&ip) else {
            return Some(now);
        };
        let slot = (*next).max(now);
        if slot > now + MAX_TOKEN_DELAY {
            return None;
        }
        *next = slot + token_delay(*fails);
        Some(slot)
    }

    /// Notes a token check's outcome for `ip`: a failure lengthens its delay, a success clears it.
    fn token_checked(&self, ip: IpAddr, ok: bool) {
        let now = Instant::now();
        let mut p = self.penalties.lock().unwrap_or_else(|e| e.into_inner());
        if ok {
            p.remove(&ip);
            return;
        }
        if p.len() >= MAX_PENALISED_PEERS && !p.contains_key(&ip) {
            p.retain(|_, (_, next)| *next + MAX_TOKEN_DELAY > now);
            if p.len() >= MAX_PENALISED_PEERS {
                p.clear();
            }
        }
        let e = p.entry(ip).or_insert((0, now));
        e.0 = e.0.saturating_add(1);
        e.1 = e.1.max(now + token_delay(e.0));
    }
}

/// The delay after `fails` failed token checks in a row: 0, then [`FIRST_TOKEN_DELAY`]
/// doubling per failure, at most [`MAX_TOKEN_DELAY`].
pub fn token_delay(fails: u32) -> Duration {
    match fails {
        0 => Duration::ZERO,
        n => FIRST_TOKEN_DELAY
            .saturating_mul(1u32 << (n - 1).min(20))
            .min(MAX_TOKEN_DELAY),
    }
}

/// Refuses a connection beyond [`MAX_CONNECTIONS`] without blocking the accept loop: one
/// `Busy` reply if the socket takes it at once, then close.
fn shed(mut stream: TcpStream) {
    let _ = stream.set_nonblocking(true);
    let _ = write_reply(&mut stream, SEQ_NONE, WireError::Busy);
    let _ = stream.shutdown(Shutdown::Both);
}

/// Sends one `Busy` reply and closes, after reading what the client sent meanwhile for at most
/// one poll interval (closing a socket with unread input resets it, and the reset could
/// discard the reply before the client reads it).
fn refuse_busy(mut stream: TcpStream, config: &ServeConfig) {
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

fn reply_frame(seq: u32, e: WireError) -> Vec<u8> {
    let mut frame = [0u8; MAX_FRAME];
    let n = encode(
        &Reply {
            seq,
            result: Err(e),
        },
        &mut frame,
    )
    .unwrap_or(0);
    frame[..n].to_vec()
}

fn write_reply(stream: &mut TcpStream, seq: u32, e: WireError) -> std::io::Result<()> {
    stream.write_all(&reply_frame(seq, e))?;
    stream.flush()
}

/// Writes all of `bytes` within `limit` in all (a socket's write timeout applies per `write`
/// call, and a client that reads a little at a time would restart it on every partial write).
fn write_within(stream: &mut TcpStream, mut bytes: &[u8], limit: Duration) -> std::io::Result<()> {
    let deadline = Instant::now() + limit;
    while !bytes.is_empty() {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(std::io::Error::new(
                ErrorKind::TimedOut,
                "the replies could not be written in time",
            ));
        }
        stream.set_write_timeout(Some(left))?;
        match stream.write(bytes) {
            Ok(0) => return Err(ErrorKind::WriteZero.into()),
            Ok(n) => bytes = &bytes[n..],
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Compares tokens in time independent of their bytes (only the length shows: a token's
/// length is not secret, and [`MAX_TOKEN`](metaprim_core::protocol::MAX_TOKEN) bounds it).
fn token_matches(want: &Token, got: Option<&Token>) -> bool {
    let Some(got) = got else { return false };
    let mut d = u8::from(want.len() != got.len());
    for (i, &a) in want.iter().enumerate() {
        d |= a ^ got.get(i).copied().unwrap_or(!a);
    }
    std::hint::black_box(d) == 0
}

fn wire_error(e: FrameError) -> WireError {
    match e {
        FrameError::TooLong => WireError::FrameTooLong,
        FrameError::Crc => WireError::CrcMismatch,
        _ => WireError::Undecodable,
    }
}

/// One connection: the announce, then up to [`ServeConfig::auth`] for a valid Hello (with the
/// token, checked after the peer's delay); then the board if it is free (a session), else
/// `Busy`. Returns what to log.
fn connection(
    shared: &Shared<'_, '_>,
    mut stream: TcpStream,
    peer: Option<SocketAddr>,
    config: &ServeConfig,
    stop: &AtomicBool,
) -> Event {
    let end = |total, e| Event::Session(peer, total, e);
    // A small, fixed send buffer: the kernel would otherwise grow it to megabytes, and a
    // client that never reads would be written to for seconds before a write even blocks
    // and the write timeout starts.
    let setup = socket2::SockRef::from(&stream)
        .set_send_buffer_size(SEND_BUFFER)
        .and_then(|()| stream.set_nodelay(true))
        .and_then(|()| stream.set_read_timeout(Some(config.poll.max(Duration::from_millis(1)))));
    if let Err(e) = setup {
        return end(0, SessionEnd::Io(e));
    }
    if let Err(e) = write_within(&mut stream, &shared.announce, config.io_timeout) {
        return end(0, SessionEnd::Io(e));
    }
    let deadline = Instant::now() + config.auth;
    let mut frames = FrameDecoder::new();
    let mut total = 0u64;
    let mut buf = [0u8; 512];
    loop {
        if stop.load(Ordering::Relaxed) {
            return end(total, SessionEnd::Stopped);
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return end(total, SessionEnd::NoHello);
        }
        let _ = stream.set_read_timeout(Some(left.min(config.poll).max(Duration::from_millis(1))));
        let n = match stream.read(&mut buf) {
            Ok(0) => return end(total, SessionEnd::Closed),
            Ok(n) => n,
            Err(e) if is_timeout(&e) => continue,
            Err(e) => return end(total, SessionEnd::Io(e)),
        };
        total += n as u64;
        let mut errors = Vec::new();
        for (i, &b) in buf[..n].iter().enumerate() {
            let req = match frames.push(b) {
                None | Some(Err(FrameError::Empty)) => continue,
                Some(Err(e)) => Err(e),
                Some(Ok(body)) => decode::<Request>(body),
            };
            let req = match req {
                Ok(r) => r,
                Err(e) => {
                    errors.extend(reply_frame(SEQ_NONE, wire_error(e)));
                    continue;
                }
            };
            let _ = write_within(&mut stream, &errors, config.io_timeout);
            if !authorised(shared, &req, peer, config) {
                let _ = write_within(
                    &mut stream,
                    &reply_frame(req.seq, WireError::Unauthorized),
                    config.io_timeout,
                );
                let _ = stream.shutdown(Shutdown::Both);
                return end(total, SessionEnd::Unauthorized);
            }
            if shared.active.swap(true, Ordering::SeqCst) {
                refuse_busy(stream, config);
                return Event::Busy(peer);
            }
            let mut first = [0u8; MAX_FRAME];
            let m = encode(&req, &mut first).unwrap_or(0);
            let mut guard = shared.board.lock().unwrap_or_else(|p| p.into_inner());
            let (bytes, why) = session(
                &mut guard,
                stream,
                &first[..m],
                &buf[i + 1..n],
                config,
                stop,
            );
            drop(guard);
            shared.active.store(false, Ordering::SeqCst);
            return end(total - (n - i - 1) as u64 + bytes, why);
        }
        if let Err(e) = write_within(&mut stream, &errors, config.io_timeout) {
            return end(total, SessionEnd::Io(e));
        }
    }
}

/// Whether `req`, a connection's first valid request, may open a session: a Hello, with the
/// server's token if it has one (checked at the peer's reserved slot, [`Shared::token_slot`]).
fn authorised(
    shared: &Shared<'_, '_>,
    req: &Request,
    peer: Option<SocketAddr>,
    config: &ServeConfig,
) -> bool {
    let RequestBody::Hello { token, .. } = &req.body else {
        return false;
    };
    let Some(want) = &config.token else {
        return true;
    };
    let ip = peer.map_or(IpAddr::from([0, 0, 0, 0]), |p| p.ip());
    let Some(slot) = shared.token_slot(ip) else {
        return false;
    };
    std::thread::sleep(slot.saturating_duration_since(Instant::now()));
    let ok = token_matches(want, token.as_ref());
    shared.token_checked(ip, ok);
    ok
}

/// One session, once its Hello (`hello`, a whole frame) was accepted and the board taken:
/// `rest` is what the client sent after the Hello in the same read. Returns the bytes received
/// after the Hello's read and how it ended.
fn session(
    handler: &mut Handler<'_>,
    mut stream: TcpStream,
    hello: &[u8],
    rest: &[u8],
    config: &ServeConfig,
    stop: &AtomicBool,
) -> (u64, SessionEnd) {
    handler.reset_link();
    let mut frames = FrameDecoder::new();
    let mut last_request = Instant::now();
    let mut out = Vec::new();
    let mut total = rest.len() as u64;
    let _ = stream.set_read_timeout(Some(config.poll.max(Duration::from_millis(1))));
    handler.receive(hello, &mut |b: &[u8]| out.extend_from_slice(b));
    let mut buf = [0u8; 512];
    let mut pending = rest.len();
    buf[..pending].copy_from_slice(&rest[..pending.min(512)]);
    loop {
        if pending > 0 {
            let bytes = &buf[..pending];
            if completes_request(&mut frames, bytes) {
                last_request = Instant::now();
            }
            handler.receive(bytes, &mut |b: &[u8]| out.extend_from_slice(b));
            pending = 0;
        }
        if !out.is_empty() {
            if let Err(e) = write_within(&mut stream, &out, config.io_timeout) {
                return (total, SessionEnd::Io(e));
            }
            out.clear();
        }
        if stop.load(Ordering::Relaxed) {
            return (total, SessionEnd::Stopped);
        }
        if last_request.elapsed() >= config.idle {
            return (total, SessionEnd::Idle);
        }
        pending = match stream.read(&mut buf) {
            Ok(0) => return (total, SessionEnd::Closed),
            Ok(n) => n,
            Err(e) if is_timeout(&e) => continue,
            Err(e) => return (total, SessionEnd::Io(e)),
        };
        total += pending as u64;
    }
}

/// Feeds `bytes` to the session's own frame decoder (the idle clock's): whether a valid
/// request frame completed among them.
fn completes_request(frames: &mut FrameDecoder, bytes: &[u8]) -> bool {
    let mut any = false;
    for &b in bytes {
        if let Some(Ok(body)) = frames.push(b) {
            any |= decode::<Request>(body).is_ok();
        }
    }
    any
}

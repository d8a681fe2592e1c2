//! `metaprim link serve` holds up (issue 16, part 4): one test per defect found. Each
//! misbehaving client is started first; a well-behaved client must then be served (it retries
//! while told "busy", up to a bound far above the short timeouts the tests configure). Before
//! the change each of these hung or failed: the server served one connection at a time with
//! blocking reads, shared one frame decoder between connections, and took no token.
//!
//! No assertion is on a duration: the bounds only turn a hang into a failure.

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use common::metaprim;
use metaprim_core::protocol::{encode, Request, RequestBody, Token, WireError, MAX_FRAME, VERSION};
use metaprim_firmware::Handler;
use metaprim_link::{self as link, Client, ClientConfig, ClientError, ServeConfig, TcpLink};

/// Far above every timeout below: reaching it means a client was blocked for good.
const BOUND: Duration = Duration::from_secs(60);

/// Starts a server (a detached thread) and returns its address.
fn start(config: ServeConfig) -> SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        let n = Handler::storage_len(
            link::BOARD_CAPACITY,
            link::BOARD_STATE_DIM,
            link::BOARD_META_DIM,
        );
        let mut storage = vec![0.0f32; n];
        let mut handler = Handler::new(
            &mut storage,
            link::BOARD_CAPACITY,
            link::BOARD_STATE_DIM,
            link::BOARD_META_DIM,
            0,
        )
        .unwrap();
        let stop = AtomicBool::new(false);
        link::serve_tcp(&listener, &mut handler, &config, &stop, &|_| {});
    });
    addr
}

fn config(idle_ms: u64, io_ms: u64, token: Option<&[u8]>) -> ServeConfig {
    ServeConfig {
        idle: Duration::from_millis(idle_ms),
        io_timeout: Duration::from_millis(io_ms),
        poll: Duration::from_millis(5),
        token: token.map(|t| Token::from_slice(t).unwrap()),
        auth: Duration::from_millis(500),
    }
}

/// A handshake with `token` (never from the environment: an empty token is sent as "none").
fn hello(addr: SocketAddr, token: &[u8]) -> Result<Client<TcpLink>, ClientError> {
    let t = TcpLink::connect(addr, Duration::from_millis(1)).map_err(ClientError::Io)?;
    let mut c = Client::new(
        t,
        ClientConfig {
            // Long enough never to expire on a loaded machine; retries 0: the first frame must
            // be read as sent.
            timeout: Duration::from_secs(20),
            retries: 0,
            ..ClientConfig::default()
        },
    );
    // Set even when empty, so the environment's METAPRIM_TOKEN is never used.
    c.set_token(Some(Token::from_slice(token).unwrap()));
    c.hello().map(|_| c)
}

/// Says hello until the board is free (busy or closed: try again), within [`BOUND`].
fn served(addr: SocketAddr, token: &[u8]) -> Client<TcpLink> {
    let t0 = Instant::now();
    let mut busy = 0;
    loop {
        match hello(addr, token) {
            Ok(c) => return c,
            Err(ClientError::Board(WireError::Busy) | ClientError::Closed) => busy += 1,
            Err(e) => panic!("not served: {e}"),
        }
        assert!(
            t0.elapsed() < BOUND,
            "still not served after {busy} busy replies"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn frame(seq: u32, body: RequestBody) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(&Request { seq, body }, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn hello_frame(token: &[u8]) -> Vec<u8> {
    frame(
        1,
        RequestBody::Hello {
            version: VERSION,
            token: (!token.is_empty()).then(|| Token::from_slice(token).unwrap()),
        },
    )
}

/// Reads until the server closes the connection (within [`BOUND`]).
fn closed_by_server(mut s: TcpStream) {
    s.set_read_timeout(Some(BOUND)).unwrap();
    let mut buf = [0u8; 4096];
    loop {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => return, // closed (or reset)
            Ok(_) => {}
        }
    }
}

#[test]
fn second_client_gets_busy_at_once_then_the_board_when_free() {
    let addr = start(config(60_000, 60_000, None));
    let first = served(addr, b"");
    // The first session is live: the second is refused at once (a reply, not a 20 s timeout).
    match hello(addr, b"") {
        Err(ClientError::Board(WireError::Busy)) => {}
        Err(e) => panic!("second client: {e}"),
        Ok(_) => panic!("second client served during the first session"),
    }
    drop(first);
    let mut second = served(addr, b"");
    second
        .request(metaprim_core::protocol::endpoints::Stats)
        .unwrap();
}

#[test]
fn idle_client_is_dropped() {
    let addr = start(config(200, 60_000, None));
    // The idle client holds the session: it said Hello, then nothing.
    let idle = served(addr, b"");
    let _ = served(addr, b"");
    drop(idle);
}

/// Issue 24: a connection that sends nothing never holds the board. Before, one such client
/// (reconnecting when dropped) kept every `link check` out.
#[test]
fn silent_connections_do_not_hold_the_board() {
    let addr = start(config(60_000, 60_000, None));
    let silent: Vec<TcpStream> = (0..3).map(|_| TcpStream::connect(addr).unwrap()).collect();
    // Each silent connection got the announce: they are all in.
    for s in &silent {
        let mut s = s.try_clone().unwrap();
        s.set_read_timeout(Some(BOUND)).unwrap();
        let mut b = [0u8; 1];
        s.read_exact(&mut b).unwrap();
    }
    // Served at the first Hello (no "busy"), while the three are connected.
    let mut c = hello(addr, b"").expect("served beside silent connections");
    c.request(metaprim_core::protocol::endpoints::Stats)
        .unwrap();
    drop(c);
    // And each silent connection is closed once its time to say Hello has passed.
    for s in silent {
        closed_by_server(s);
    }
}

/// Issue 24: wrong tokens from one address are checked ever more slowly (10 ms, doubling);
/// the right token is still served afterwards.
#[test]
fn wrong_tokens_are_delayed() {
    let addr = start(config(60_000, 60_000, Some(b"s3cret")));
    let t0 = Instant::now();
    let tries = 6;
    for _ in 0..tries {
        match hello(addr, b"wrong") {
            Err(ClientError::Board(WireError::Unauthorized)) => {}
            other => panic!("wrong token: {:?}", other.err()),
        }
    }
    // The checks after the first waited token_delay(1) + ... + token_delay(5) at least: a
    // lower bound the server's sleeps guarantee, not a speed target.
    let waited: Duration = (1..tries).map(link::serve::token_delay).sum();
    assert!(t0.elapsed() >= waited, "{:?} < {waited:?}", t0.elapsed());
    assert_eq!(link::serve::token_delay(30), link::serve::MAX_TOKEN_DELAY);
    let mut c = served(addr, b"s3cret");
    c.request(metaprim_core::protocol::endpoints::Stats)
        .unwrap();
}

/// Issue 24: while a session holds the board, a crowd of clients is refused concurrently,
/// each with a `Busy` reply (or, past the connection limit, at once).
#[test]
fn a_crowd_is_refused_while_the_board_is_held() {
    let addr = start(config(60_000, 60_000, None));
    let _held = served(addr, b"");
    let mut crowd = Vec::new();
    for _ in 0..150 {
        let mut s = TcpStream::connect(addr).unwrap();
        s.write_all(&hello_frame(b"")).unwrap();
        crowd.push(s);
    }
    for s in crowd {
        closed_by_server(s);
    }
    // The session still holds the board.
    let second = hello(addr, b"");
    assert!(
        matches!(second, Err(ClientError::Board(WireError::Busy))),
        "{:?}",
        second.err()
    );
}

/// Issue 24: a board that never answers, or sends only garbage, fails the handshake within
/// its bound (`ClientConfig::handshake`), not after every retry of a session.
#[test]
fn handshake_gives_up_on_a_dead_or_garbage_board() {
    for garbage in [false, true] {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        std::thread::spawn(move || {
            let (mut s, _) = listener.accept().unwrap();
            let t0 = Instant::now();
            while t0.elapsed() < BOUND {
                if garbage && s.write_all(&[0x5a; 64]).is_err() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        let t = TcpLink::connect(addr, Duration::from_millis(1)).unwrap();
        let mut c = Client::new(
            t,
            ClientConfig {
                handshake: Duration::from_millis(300),
                ..ClientConfig::default()
            },
        );
        c.set_token(Some(Token::from_slice(b"").unwrap()));
        match c.hello() {
            Err(ClientError::HandshakeTimeout { limit, .. }) => {
                assert_eq!(limit, Duration::from_millis(300))
            }
            other => panic!("garbage {garbage}: {:?}", other.err()),
        }
    }
}

#[test]
fn slow_sender_is_dropped() {
    let addr = start(config(300, 60_000, None));
    let mut slow = TcpStream::connect(addr).unwrap();
    let dribbler = std::thread::spawn(move || {
        // A byte every 20 ms, never a delimiter: no request is ever completed.
        let t0 = Instant::now();
        while t0.elapsed() < BOUND {
            if slow.write_all(&[0x11]).is_err() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    });
    let _ = served(addr, b"");
    assert!(
        dribbler.join().unwrap(),
        "the slow sender was never cut off"
    );
}

#[test]
fn sender_that_does_not_read_is_dropped() {
    let addr = start(config(60_000, 200, None));
    let mut flood = TcpStream::connect(addr).unwrap();
    flood
        .set_write_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    flood.write_all(&hello_frame(b"")).unwrap();
    let flooder = std::thread::spawn(move || {
        // Stats requests (a 30-byte reply each), never reading a reply, until the server stops
        // taking them; at most 64 MiB.
        let mut sent = 0usize;
        let mut seq = 2u32;
        let mut batch = Vec::new();
        while sent < 64 << 20 {
            batch.clear();
            for _ in 0..256 {
                batch.extend_from_slice(&frame(seq, RequestBody::Stats));
                seq += 1;
            }
            match flood.write_all(&batch) {
                Ok(()) => sent += batch.len(),
                Err(_) => return (true, flood),
            }
        }
        (false, flood)
    });
    let mut c = served(addr, b"");
    c.request(metaprim_core::protocol::endpoints::Stats)
        .unwrap();
    let (blocked, flood) = flooder.join().unwrap();
    assert!(blocked, "the flood was never refused");
    closed_by_server(flood);
}

#[test]
fn disconnect_mid_frame_does_not_corrupt_the_next_client() {
    let addr = start(config(60_000, 60_000, None));
    for cut in [1, 3, 5] {
        let mut s = TcpStream::connect(addr).unwrap();
        let f = hello_frame(b"");
        s.write_all(&f[..cut.min(f.len() - 1)]).unwrap();
        drop(s);
        // The next client's first frame is read as sent (retries 0: no resend allowed).
        let c = served(addr, b"");
        assert_eq!(c.stats().resends, 0);
        assert_eq!(c.stats().bad_frames, 0);
    }
}

#[test]
fn token_is_required_when_set() {
    let addr = start(config(60_000, 60_000, Some(b"s3cret")));
    for token in [&b""[..], b"wrong", b"s3cre", b"s3crett"] {
        match hello(addr, token) {
            Err(ClientError::Board(WireError::Unauthorized)) => {}
            Err(ClientError::Board(WireError::Busy) | ClientError::Closed) => {
                // The refused session may not have ended yet: ask again once it has.
                let t0 = Instant::now();
                loop {
                    match hello(addr, token) {
                        Err(ClientError::Board(WireError::Unauthorized)) => break,
                        Err(ClientError::Board(WireError::Busy) | ClientError::Closed) => {}
                        other => panic!("token {token:?}: {:?}", other.err()),
                    }
                    assert!(t0.elapsed() < BOUND);
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
            Err(e) => panic!("token {token:?}: {e}"),
            Ok(_) => panic!("token {token:?} accepted"),
        }
    }
    // A request before any Hello is refused as well, and nothing reaches the board.
    let mut s = TcpStream::connect(addr).unwrap();
    s.write_all(&frame(1, RequestBody::Reset)).unwrap();
    closed_by_server(s);
    let mut c = served(addr, b"s3cret");
    let stats = c
        .request(metaprim_core::protocol::endpoints::Stats)
        .unwrap();
    assert_eq!(stats.errors.rejected, 0);
}

#[test]
fn non_loopback_listen_needs_a_token() {
    assert!(matches!(
        link::check_listen("0.0.0.0:0", false),
        Err(link::serve::ListenError::NeedsToken(_))
    ));
    assert!(link::check_listen("0.0.0.0:0", true).is_ok());
    assert!(link::check_listen("127.0.0.1:0", false).is_ok());
    assert!(link::check_listen("[::1]:0", false).is_ok());
    let o = metaprim(&["link", "serve", "--listen", "0.0.0.0:0"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("not a loopback address") && err.contains("--token"),
        "{err}"
    );
}

#[test]
fn link_check_reports_busy_and_unauthorized() {
    let addr = start(config(60_000, 60_000, Some(b"s3cret")));
    let via = format!("tcp:{addr}");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_metaprim"))
        .args(["link", "check", "--via", &via, "--count", "1"])
        .env_remove(link::TOKEN_ENV)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("unauthorized"), "{err}");
    let o = metaprim(&[
        "link", "check", "--via", &via, "--count", "3", "--token", "s3cret",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let _held = served(addr, b"s3cret");
    let o = metaprim(&[
        "link", "check", "--via", &via, "--count", "1", "--token", "s3cret",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("busy"), "{err}");
}

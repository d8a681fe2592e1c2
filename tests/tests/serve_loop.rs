//! The firmware's board loop (`metaprim_firmware::serve` and its async twin `serve_async`) on the
//! host, over a mock UART: bytes in, frames out, read and write errors injected, resync on the
//! next frame delimiter. Every script runs through both loops, which must write the same bytes.

#[path = "protocol_common.rs"]
mod common;

use std::collections::VecDeque;
use std::future::Future;
use std::pin::pin;
use std::task::{Context, Poll, Waker};

use common::*;
use metaprim_core::protocol::*;
use metaprim_firmware::{serve, serve_async, Handler, LinkStats};

/// What the mock UART's next read gives.
#[derive(Clone, Debug)]
enum Rx {
    /// These bytes (over as many reads as the buffer needs).
    Bytes(Vec<u8>),
    /// One read fails (an overrun, framing or noise error).
    Error,
}

/// How the mock's `n`-th write call (counted from 0) goes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Tx {
    Fail,
    Zero,
}

#[derive(Debug)]
struct UartError;

impl std::fmt::Display for UartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("injected UART error")
    }
}

impl std::error::Error for UartError {}

impl embedded_io::Error for UartError {
    fn kind(&self) -> embedded_io::ErrorKind {
        embedded_io::ErrorKind::Other
    }
}

/// A scripted UART: reads follow `rx`, then end of stream; writes go to `out`, at most
/// `MAX_WRITE` bytes per call, and the calls listed in `faults` fail.
struct MockUart {
    rx: VecDeque<Rx>,
    out: Vec<u8>,
    writes: usize,
    faults: Vec<(usize, Tx)>,
}

const MAX_WRITE: usize = 7;

impl MockUart {
    fn new(rx: Vec<Rx>, faults: Vec<(usize, Tx)>) -> Self {
        Self {
            rx: rx.into(),
            out: Vec::new(),
            writes: 0,
            faults,
        }
    }

    fn read_(&mut self, buf: &mut [u8]) -> Result<usize, UartError> {
        match self.rx.pop_front() {
            None => Ok(0),
            Some(Rx::Error) => Err(UartError),
            Some(Rx::Bytes(mut b)) => {
                let n = b.len().min(buf.len());
                buf[..n].copy_from_slice(&b[..n]);
                if n < b.len() {
                    self.rx.push_front(Rx::Bytes(b.split_off(n)));
                }
                Ok(n)
            }
        }
    }

    fn write_(&mut self, buf: &[u8]) -> Result<usize, UartError> {
        let call = self.writes;
        self.writes += 1;
        match self.faults.iter().find(|f| f.0 == call).map(|f| f.1) {
            Some(Tx::Fail) => Err(UartError),
            Some(Tx::Zero) => Ok(0),
            None => {
                let n = buf.len().min(MAX_WRITE);
                self.out.extend_from_slice(&buf[..n]);
                Ok(n)
            }
        }
    }
}

impl embedded_io::ErrorType for MockUart {
    type Error = UartError;
}

impl embedded_io::Read for MockUart {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, UartError> {
        self.read_(buf)
    }
}

impl embedded_io::Write for MockUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, UartError> {
        self.write_(buf)
    }
    fn flush(&mut self) -> Result<(), UartError> {
        Ok(())
    }
}

/// The async view of the same mock (every call is ready at once).
struct AsyncUart<'m>(&'m mut MockUart);

impl embedded_io::ErrorType for AsyncUart<'_> {
    type Error = UartError;
}

impl embedded_io_async::Read for AsyncUart<'_> {
    async fn read(&mut self, buf: &mut [u8]) -> Result<usize, UartError> {
        self.0.read_(buf)
    }
}

impl embedded_io_async::Write for AsyncUart<'_> {
    async fn write(&mut self, buf: &[u8]) -> Result<usize, UartError> {
        self.0.write_(buf)
    }
    async fn flush(&mut self) -> Result<(), UartError> {
        Ok(())
    }
}

/// A minimal executor: polls until ready (the mock never makes a future wait).
fn block_on<F: Future>(f: F) -> F::Output {
    let mut f = pin!(f);
    let mut cx = Context::from_waker(Waker::noop());
    loop {
        if let Poll::Ready(v) = f.as_mut().poll(&mut cx) {
            return v;
        }
    }
}

/// Runs a script through `serve` and through `serve_async`, each with a fresh handler; checks
/// that both wrote the same bytes and counted the same, and returns the replies and counters.
fn run(rx: Vec<Rx>, faults: Vec<(usize, Tx)>) -> (Vec<Result<Reply, FrameError>>, LinkStats) {
    let mut outs = Vec::new();
    for asynchronous in [false, true] {
        let mut storage = vec![0.0f32; Handler::storage_len(16, 6, 15)];
        let mut h = Handler::new(&mut storage, 16, 6, 15, 3).unwrap();
        let mut uart = MockUart::new(rx.clone(), faults.clone());
        let stats = if asynchronous {
            block_on(serve_async(AsyncUart(&mut uart), &mut h))
        } else {
            serve(&mut uart, &mut h)
        };
        outs.push((uart.out, stats));
    }
    assert_eq!(outs[0], outs[1], "serve and serve_async wrote the same");
    let (out, stats) = outs.swap_remove(0);
    (replies(&out), stats)
}

fn hello(seq: u32) -> Vec<u8> {
    frame(
        seq,
        RequestBody::Hello {
            version: VERSION,
            token: None,
        },
    )
}

fn stats_of(r: &Result<Reply, FrameError>) -> Stats {
    match r {
        Ok(Reply {
            result: Ok(Response::Stats(s)),
            ..
        }) => *s,
        other => panic!("not a Stats reply: {other:?}"),
    }
}

fn seq_of(r: &Result<Reply, FrameError>) -> u32 {
    r.as_ref().expect("a decodable reply").seq
}

#[test]
fn serve_announces_then_answers_every_frame_in_any_chunking() {
    let mut bytes = hello(1);
    bytes.extend(frame(2, RequestBody::Seed { seed: 9 }));
    bytes.extend(frame(3, RequestBody::Stats));
    // One byte at a time, odd chunks, and everything at once (longer than a read's chunk).
    for split in [1usize, 5, 13, bytes.len()] {
        let rx = bytes.chunks(split).map(|c| Rx::Bytes(c.to_vec())).collect();
        let (r, link) = run(rx, vec![]);
        assert_eq!(r.len(), 4, "announce + three replies");
        assert!(matches!(
            r[0],
            Ok(Reply {
                seq: SEQ_NONE,
                result: Ok(Response::Hello(_))
            })
        ));
        assert_eq!(r[1..].iter().map(seq_of).collect::<Vec<_>>(), [1, 2, 3]);
        assert_eq!(stats_of(&r[3]).errors, ErrorCounts::default());
        assert_eq!(
            link,
            LinkStats {
                bytes_in: bytes.len() as u64,
                frames_out: 4,
                ..LinkStats::default()
            }
        );
    }
}

#[test]
fn a_read_error_drops_the_damaged_frame_and_resyncs_on_the_next_delimiter() {
    let seed = frame(2, RequestBody::Seed { seed: 9 });
    let (head, tail) = seed.split_at(4);
    let mut after = tail.to_vec(); // the damaged frame's tail, its delimiter, and a whole frame
    after.extend(frame(3, RequestBody::Stats));
    let (r, link) = run(
        vec![
            Rx::Bytes(hello(1)),
            Rx::Bytes(head.to_vec()),
            Rx::Error,
            Rx::Bytes(after),
            // The host resends request 2 (it was told the frame was lost): applied now, once.
            Rx::Bytes(seed.clone()),
            Rx::Bytes(frame(4, RequestBody::Stats)),
        ],
        vec![],
    );
    assert_eq!(r.len(), 6, "{r:?}");
    assert_eq!(seq_of(&r[1]), 1);
    assert_eq!(
        r[2],
        Ok(Reply {
            seq: SEQ_NONE,
            result: Err(WireError::Undecodable)
        }),
        "the lost frame is answered at the delimiter, so the host resends at once"
    );
    // Request 3 followed the resync delimiter in the same read: served.
    assert_eq!(seq_of(&r[3]), 3);
    let s3 = stats_of(&r[3]);
    assert_eq!(s3.errors.link, 1, "the UART error is reported in Stats");
    assert_eq!(
        (s3.errors.crc, s3.errors.undecodable),
        (0, 0),
        "the damaged tail never reached the frame decoder"
    );
    // The resent request 2 is older than 3: refused as stale, not applied twice or lost.
    assert_eq!(
        r[4],
        Ok(Reply {
            seq: 2,
            result: Err(WireError::Stale)
        })
    );
    assert_eq!(seq_of(&r[5]), 4);
    assert_eq!(
        link,
        LinkStats {
            bytes_in: (hello(1).len() + seed.len() * 2 + frame(3, RequestBody::Stats).len() * 2)
                as u64,
            frames_out: 6,
            read_errors: 1,
            write_errors: 0,
            discarded: (tail.len() - 1) as u64,
            resyncs: 1,
        }
    );
}

#[test]
fn errors_in_a_row_and_a_resync_spanning_reads_are_counted_once_each() {
    let seed = frame(2, RequestBody::Seed { seed: 9 });
    let (head, tail) = seed.split_at(3);
    let (t1, t2) = tail.split_at(2);
    let (r, link) = run(
        vec![
            Rx::Bytes(head.to_vec()),
            Rx::Error,
            Rx::Error,
            Rx::Bytes(t1.to_vec()),
            Rx::Error,
            Rx::Bytes(t2.to_vec()),
            Rx::Bytes(seed.clone()),
            Rx::Bytes(frame(3, RequestBody::Stats)),
        ],
        vec![],
    );
    // announce, one lost-frame reply (one delimiter), the resent 2, then Stats.
    assert_eq!(r.len(), 4, "{r:?}");
    assert_eq!(seq_of(&r[1]), SEQ_NONE);
    assert_eq!(seq_of(&r[2]), 2);
    assert_eq!(stats_of(&r[3]).errors.link, 3);
    assert_eq!((link.read_errors, link.resyncs), (3, 1));
    assert_eq!(link.discarded, (tail.len() - 1) as u64);
}

#[test]
fn a_failed_write_is_counted_and_the_partial_frame_closed() {
    // Write calls: the announcement takes the first ones (MAX_WRITE bytes each), then the
    // replies. Fail the second call of the hello reply.
    let fail_at = announce_len().div_ceil(MAX_WRITE) + 1;
    let (r, link) = run(
        vec![
            Rx::Bytes(hello(1)),
            Rx::Bytes(hello(1)), // the host's resend after its timeout: a Hello is answered afresh
            Rx::Bytes(frame(2, RequestBody::Stats)),
        ],
        vec![(fail_at, Tx::Fail)],
    );
    // announce, the hello reply cut short and closed by a delimiter, the resent hello's reply
    // (a Hello restarts the numbering, so it is not a duplicate), Stats.
    assert_eq!(r.len(), 4, "{r:?}");
    assert!(
        r[1].is_err(),
        "the cut reply is dropped by the host's decoder: {r:?}"
    );
    assert!(matches!(
        r[2],
        Ok(Reply {
            seq: 1,
            result: Ok(Response::Hello(_))
        })
    ));
    let s = stats_of(&r[3]);
    assert_eq!((s.errors.link, s.errors.duplicates), (1, 0));
    assert_eq!((link.write_errors, link.frames_out), (1, 3));

    // A write that takes nothing (embedded-io's own write_all would panic): counted, and the
    // loop goes on.
    let (r, link) = run(vec![Rx::Bytes(hello(1))], vec![(0, Tx::Zero)]);
    assert_eq!(link.write_errors, 1);
    assert_eq!(
        r.len(),
        1,
        "the announcement is lost, the hello reply arrives: {r:?}"
    );
    assert_eq!(seq_of(&r[0]), 1);
}

/// Length of the board's announcement frame (delimiter included).
fn announce_len() -> usize {
    let mut storage = vec![0.0f32; Handler::storage_len(16, 6, 15)];
    let mut h = Handler::new(&mut storage, 16, 6, 15, 3).unwrap();
    let mut n = 0;
    h.announce(&mut |b: &[u8]| n = b.len());
    n
}

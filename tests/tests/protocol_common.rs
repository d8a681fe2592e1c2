//! Not a test: helpers shared by the `protocol_*` and `loopback_*` tests (included with
//! `#[path]`), so every test builds its boards and learners the same way.
#![allow(dead_code)]

use metaprim_core::protocol::*;
use metaprim_core::Rng;
use metaprim_link::{Client, ClientConfig, ClientError, LinkStats, Loopback, Transport};

/// A vector from a slice (dimension <= MAX_DIM).
pub fn v(xs: &[f32]) -> Vector {
    Vector::from_slice(xs).unwrap()
}

/// A learner configuration for 2-D states and 2-D meta-parameters.
pub fn config(capacity: u16, eviction: Eviction) -> LearnerConfig {
    LearnerConfig {
        capacity,
        bandwidths: v(&[0.4, 0.3]),
        lambda: 0.5,
        variance: Variance::Text,
        prior_mean: Some(v(&[1.0, 10.0])),
        exploration_scale: v(&[1.0, 1.0]),
        eviction,
        max_age: None,
        widths: None,
    }
}

/// A loopback board with capacity 128 and the issue-5 board's dimensions.
pub fn board(seed: u64) -> Loopback<'static> {
    Loopback::board(128, 6, 15, seed).unwrap()
}

/// A client over a loopback board, handshake done, learner configured, wide limits loaded.
pub fn ready_client(capacity: u16, eviction: Eviction) -> Client<Loopback<'static>> {
    let mut c = Client::new(
        board(1),
        ClientConfig {
            timeout: std::time::Duration::ZERO,
            retries: 10,
            ..ClientConfig::default()
        },
    );
    c.hello().unwrap();
    c.call(RequestBody::Configure(config(capacity, eviction)))
        .unwrap();
    c.call(RequestBody::LoadLimits {
        lo: v(&[-100.0, -100.0]),
        hi: v(&[100.0, 100.0]),
    })
    .unwrap();
    c
}

/// One encoded request frame.
pub fn frame(seq: u32, body: RequestBody) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(&Request { seq, body }, &mut buf).unwrap();
    buf[..n].to_vec()
}

/// Decodes every reply frame in a byte stream.
pub fn replies(bytes: &[u8]) -> Vec<Result<Reply, FrameError>> {
    let mut dec = FrameDecoder::new();
    let mut out = Vec::new();
    for &b in bytes {
        match dec.push(b) {
            None | Some(Err(FrameError::Empty)) => {}
            Some(Err(e)) => out.push(Err(e)),
            Some(Ok(body)) => out.push(decode::<Reply>(body)),
        }
    }
    out
}

/// A toy task: the best meta-parameters for state s are (2 s0 + 1, 5 - s1) (cost > 0 always).
pub fn toy_cost(s: &[f32], g: &[f32]) -> f32 {
    let a = g[0] - (2.0 * s[0] + 1.0);
    let b = g[1] - (5.0 - s[1]);
    a * a + b * b + 0.01
}

/// What a learning run through a link ended with.
pub struct Outcome {
    /// The host-side snapshot of the final learner.
    pub snapshot: Vec<u8>,
    /// The board's counters at the end.
    pub stats: Stats,
    /// Every episode's cost.
    pub costs: Vec<f32>,
}

/// Runs the learning loop through any transport; the host's random stream drives both the
/// states and (through `Sample { rng }`) the board's exploration draws.
pub fn learn<T: Transport>(
    link: T,
    seed: u64,
    episodes: usize,
    capacity: u16,
    timeout: std::time::Duration,
) -> (Outcome, LinkStats) {
    let mut c = Client::new(
        link,
        ClientConfig {
            timeout,
            retries: 200,
            ..ClientConfig::default()
        },
    );
    c.hello().unwrap();
    c.call(RequestBody::Configure(config(
        capacity,
        Eviction::LocalWorst { k: 4 },
    )))
    .unwrap();
    c.call(RequestBody::LoadLimits {
        lo: v(&[-100.0, -100.0]),
        hi: v(&[100.0, 100.0]),
    })
    .unwrap();
    let mut rng = Rng::new(seed);
    let mut costs = Vec::new();
    for _ in 0..episodes {
        let s = [rng.uniform(1.0f32, 3.0), rng.uniform(0.0f32, 1.0)];
        let meta = match c
            .call(RequestBody::Sample {
                state: v(&s),
                rng: Some(rng.clone()),
            })
            .unwrap()
        {
            Response::Sampled {
                meta,
                rng: Some(r),
                clamped: false,
                ..
            } => {
                rng = r;
                meta
            }
            other => panic!("{other:?}"),
        };
        let cost = toy_cost(&s, &meta);
        costs.push(cost);
        match c.call(RequestBody::Report {
            state: v(&s),
            meta,
            cost,
        }) {
            Ok(Response::Reported { .. }) | Err(ClientError::Board(WireError::Refused)) => {}
            other => panic!("{other:?}"),
        }
    }
    let stats = match c.call(RequestBody::Stats).unwrap() {
        Response::Stats(s) => s,
        other => panic!("{other:?}"),
    };
    let snapshot = c.snapshot().unwrap();
    (
        Outcome {
            snapshot,
            stats,
            costs,
        },
        c.stats(),
    )
}

//! Fuzzing the board's request handler in the normal test suite (the cargo-fuzz targets in
//! `fuzz/` do the same, unbounded): random bytes, and valid request streams with random
//! mutations, into a configured handler. Zero panics; every reply it emits is a valid frame;
//! afterwards it still answers a clean request.

#[path = "protocol_common.rs"]
mod common;

use common::*;
use metaprim_core::protocol::*;
use metaprim_firmware::Handler;
use proptest::prelude::*;

fn configured(storage: &mut [f32]) -> Handler<'_> {
    let mut h = Handler::new(storage, 8, 6, 15, 1).unwrap();
    let mut sink = |_: &[u8]| {};
    h.receive(
        &frame(
            1,
            RequestBody::Configure(config(8, Eviction::LocalWorst { k: 2 })),
        ),
        &mut sink,
    );
    h.receive(
        &frame(
            2,
            RequestBody::LoadLimits {
                lo: v(&[-9.0, -9.0]),
                hi: v(&[9.0, 9.0]),
            },
        ),
        &mut sink,
    );
    for dof in 0..MAX_DOFS as u8 {
        h.receive(
            &frame(
                3 + u32::from(dof),
                RequestBody::LoadDmp(DmpShape {
                    dof,
                    weights: (0..MAX_BASES).map(|n| n as f32 - 12.0).collect(),
                    start: 0.0,
                    goal: 1.0,
                }),
            ),
            &mut sink,
        );
    }
    h
}

fn check_alive(h: &mut Handler<'_>, out: &[u8]) {
    for r in replies(out) {
        assert!(r.is_ok(), "the handler emitted an invalid frame: {r:?}");
    }
    let mut more = Vec::new();
    h.receive(&[0], &mut |b: &[u8]| more.extend_from_slice(b)); // end any partial frame
    more.clear();
    h.receive(
        &frame(0x7fff_fff0, RequestBody::Stats),
        &mut |b: &[u8]| more.extend_from_slice(b),
    );
    let r = replies(&more);
    assert!(
        matches!(
            r.last(),
            Some(Ok(Reply {
                result: Ok(Response::Stats(_)),
                ..
            }))
        ),
        "{r:?}"
    );
}

fn arb_body() -> impl Strategy<Value = RequestBody> {
    let f = prop_oneof![any::<f32>(), -5.0f32..5.0];
    let vec =
        proptest::collection::vec(f.clone(), 0..4).prop_map(|x| Vector::from_slice(&x).unwrap());
    prop_oneof![
        (vec.clone(), any::<Option<u64>>()).prop_map(|(state, r)| RequestBody::Sample {
            state,
            rng: r.map(metaprim_core::Rng::new)
        }),
        (vec.clone(), vec.clone(), f.clone()).prop_map(|(state, meta, cost)| RequestBody::Report {
            state,
            meta,
            cost
        }),
        vec.clone().prop_map(|state| RequestBody::Predict { state }),
        (vec.clone(), vec.clone()).prop_map(|(lo, hi)| RequestBody::LoadLimits { lo, hi }),
        Just(RequestBody::SnapshotBegin),
        any::<u32>().prop_map(|offset| RequestBody::SnapshotChunk {
            offset: offset % 1200
        }),
        any::<u32>().prop_map(|t| RequestBody::RestoreBegin {
            total_bytes: t % 1200
        }),
        (
            any::<u32>(),
            proptest::collection::vec(any::<u8>(), 0..CHUNK_BYTES)
        )
            .prop_map(|(o, b)| {
                RequestBody::RestoreChunk {
                    offset: o % 1200,
                    bytes: Chunk::from_slice(&b).unwrap(),
                }
            }),
        any::<u32>().prop_map(|crc| RequestBody::RestoreCommit { crc }),
        (1u16..12, 1u8..4, 1u8..4, f.clone(), any::<bool>()).prop_map(
            |(cap, ds, dg, lambda, b)| {
                let mut c = config(
                    cap,
                    if b {
                        Eviction::Oldest
                    } else {
                        Eviction::Cell { width: lambda }
                    },
                );
                c.bandwidths = (0..ds).map(|d| 0.2 + 0.1 * f32::from(d)).collect();
                c.exploration_scale = (0..dg).map(|_| 1.0).collect();
                c.max_age = (ds == 1).then_some(u32::from(dg));
                c.lambda = lambda;
                RequestBody::Configure(c)
            }
        ),
        (
            any::<u8>(),
            proptest::collection::vec(f.clone(), 0..MAX_BASES + 1),
            f.clone()
        )
            .prop_map(|(dof, w, start)| RequestBody::LoadDmp(DmpShape {
                dof: dof % 9,
                weights: heapless::Vec::from_slice(&w).unwrap(),
                start,
                goal: -start,
            })),
        (vec.clone(), prop_oneof![any::<f32>(), 1e-4f32..0.5])
            .prop_map(|(meta, dt_s)| { RequestBody::RunDmp { meta, dt_s } }),
        any::<u32>().prop_map(|step| RequestBody::StepDmp { step: step % 8 }),
        Just(RequestBody::Stats),
        Just(RequestBody::Reset),
        (
            any::<u16>(),
            proptest::option::of(proptest::collection::vec(any::<u8>(), 0..=MAX_TOKEN))
        )
            .prop_map(|(version, token)| RequestBody::Hello {
                version,
                token: token.map(|t| Token::from_slice(&t).unwrap_or_default()),
            }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_into_handler(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let mut storage = vec![0.0f32; Handler::storage_len(8, 6, 15)];
        let mut h = configured(&mut storage);
        let mut out = Vec::new();
        h.receive(&bytes, &mut |b: &[u8]| out.extend_from_slice(b));
        check_alive(&mut h, &out);
    }

    #[test]
    fn request_streams_with_mutations(
        bodies in proptest::collection::vec((arb_body(), 0u32..4), 1..40),
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), 0u8..4), 0..8),
    ) {
        let mut storage = vec![0.0f32; Handler::storage_len(8, 6, 15)];
        let mut h = configured(&mut storage);
        let mut stream = Vec::new();
        let mut seq = 10u32;
        for (body, step) in bodies {
            seq = seq.wrapping_add(step); // step 0 repeats a sequence number
            stream.extend(frame(seq, body));
        }
        for (pos, val, op) in edits {
            if stream.is_empty() { break; }
            let i = pos % stream.len();
            match op {
                0 => stream[i] ^= val | 1,
                1 => { stream.remove(i); }
                2 => stream.insert(i, val),
                _ => stream.truncate(i),
            }
        }
        let mut out = Vec::new();
        h.receive(&stream, &mut |b: &[u8]| out.extend_from_slice(b));
        check_alive(&mut h, &out);
    }
}

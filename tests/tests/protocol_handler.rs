//! The firmware request handler through its byte interface: typed errors, exactly-once
//! application of repeated requests, clamping, and snapshot/restore.

#[path = "protocol_common.rs"]
mod common;

use common::*;
use metaprim_core::protocol::*;
use metaprim_core::Rng;
use metaprim_firmware::Handler;
use metaprim_host::link::ClientError;

/// Feeds bytes to a handler, returns the decoded replies.
fn talk(h: &mut Handler<'_>, bytes: &[u8]) -> Vec<Reply> {
    let mut out = Vec::new();
    h.receive(bytes, &mut |b: &[u8]| out.extend_from_slice(b));
    replies(&out).into_iter().map(|r| r.unwrap()).collect()
}

fn one(h: &mut Handler<'_>, seq: u32, body: RequestBody) -> Result<Response, WireError> {
    let r = talk(h, &frame(seq, body));
    assert_eq!(r.len(), 1, "one reply per frame");
    assert_eq!(r[0].seq, seq);
    r[0].result.clone()
}

fn with_handler(f: impl FnOnce(&mut Handler<'_>)) {
    let mut storage = vec![0.0f32; Handler::storage_len(16, 6, 15)];
    let mut h = Handler::new(&mut storage, 16, 6, 15, 3).unwrap();
    f(&mut h);
}

#[test]
fn handler_construction_is_checked() {
    let mut small = vec![0.0f32; 10];
    assert!(Handler::new(&mut small, 16, 6, 15, 0).is_err());
    let mut s = vec![0.0f32; Handler::storage_len(16, 6, 15)];
    assert!(Handler::new(&mut s, 0, 6, 15, 0).is_err());
    assert!(Handler::new(&mut s, 16, 0, 15, 0).is_err());
    assert!(Handler::new(&mut s, 16, 6, 17, 0).is_err());
}

#[test]
fn typed_errors_for_bad_requests() {
    with_handler(|h| {
        let mut seq = 0;
        let mut next = || {
            seq += 1;
            seq
        };
        assert_eq!(
            one(
                h,
                next(),
                RequestBody::Hello {
                    version: VERSION + 1
                }
            ),
            Err(WireError::UnknownVersion { board: VERSION })
        );
        assert!(matches!(
            one(h, next(), RequestBody::Hello { version: VERSION }),
            Ok(Response::Hello(_))
        ));
        // Before configuration.
        let s = v(&[1.0, 0.5]);
        assert_eq!(
            one(h, next(), RequestBody::Predict { state: s.clone() }),
            Err(WireError::NotConfigured)
        );
        // Bad configurations.
        let mut c = config(8, Eviction::Oldest);
        c.capacity = 17;
        assert_eq!(
            one(h, next(), RequestBody::Configure(c)),
            Err(WireError::BadConfig)
        );
        let mut c = config(8, Eviction::Oldest);
        c.state_dim = 7;
        assert_eq!(
            one(h, next(), RequestBody::Configure(c)),
            Err(WireError::WrongDims)
        );
        let mut c = config(8, Eviction::Oldest);
        c.bandwidths = v(&[0.4]);
        assert_eq!(
            one(h, next(), RequestBody::Configure(c)),
            Err(WireError::WrongDims)
        );
        let mut c = config(8, Eviction::Oldest);
        c.lambda = f32::NAN;
        assert_eq!(
            one(h, next(), RequestBody::Configure(c)),
            Err(WireError::NotFinite)
        );
        let mut c = config(8, Eviction::Oldest);
        c.lambda = -1.0;
        assert_eq!(
            one(h, next(), RequestBody::Configure(c)),
            Err(WireError::BadConfig)
        );
        let c = config(8, Eviction::LocalWorst { k: 0 });
        assert_eq!(
            one(h, next(), RequestBody::Configure(c)),
            Err(WireError::BadConfig)
        );
        // A failed configuration leaves the handler usable.
        assert_eq!(
            one(
                h,
                next(),
                RequestBody::Configure(config(2, Eviction::WorstCost))
            ),
            Ok(Response::Ok)
        );
        // Sampling needs limits.
        assert_eq!(
            one(
                h,
                next(),
                RequestBody::Sample {
                    state: s.clone(),
                    rng: None
                }
            ),
            Err(WireError::NotConfigured)
        );
        assert_eq!(
            one(
                h,
                next(),
                RequestBody::LoadLimits {
                    lo: v(&[0.0]),
                    hi: v(&[1.0])
                }
            ),
            Err(WireError::WrongDims)
        );
        assert_eq!(
            one(
                h,
                next(),
                RequestBody::LoadLimits {
                    lo: v(&[1.0, 0.0]),
                    hi: v(&[0.0, 1.0])
                }
            ),
            Err(WireError::BadConfig)
        );
        assert_eq!(
            one(
                h,
                next(),
                RequestBody::LoadLimits {
                    lo: v(&[0.0, f32::NEG_INFINITY]),
                    hi: v(&[1.0, 1.0])
                }
            ),
            Err(WireError::NotFinite)
        );
        // Reports.
        let g = v(&[1.0, 2.0]);
        let rep =
            |state: Vector, meta: Vector, cost: f32| RequestBody::Report { state, meta, cost };
        assert_eq!(
            one(h, next(), rep(v(&[1.0]), g.clone(), 1.0)),
            Err(WireError::WrongDims)
        );
        assert_eq!(
            one(h, next(), rep(s.clone(), v(&[1.0, 2.0, 3.0]), 1.0)),
            Err(WireError::WrongDims)
        );
        assert_eq!(
            one(h, next(), rep(v(&[f32::NAN, 0.0]), g.clone(), 1.0)),
            Err(WireError::NotFinite)
        );
        assert_eq!(
            one(h, next(), rep(s.clone(), g.clone(), f32::INFINITY)),
            Err(WireError::NotFinite)
        );
        assert_eq!(
            one(h, next(), rep(s.clone(), g.clone(), 0.0)),
            Err(WireError::NonPositiveCost)
        );
        assert_eq!(
            one(h, next(), rep(s.clone(), g.clone(), -2.0)),
            Err(WireError::NonPositiveCost)
        );
        // Buffer policy: capacity 2, WorstCost refuses a sample worse than all held.
        assert!(one(h, next(), rep(s.clone(), g.clone(), 1.0)).is_ok());
        assert!(one(h, next(), rep(v(&[2.0, 0.5]), g.clone(), 1.0)).is_ok());
        assert_eq!(
            one(h, next(), rep(v(&[2.5, 0.5]), g.clone(), 5.0)),
            Err(WireError::Refused)
        );
        assert!(matches!(
            one(h, next(), rep(v(&[2.5, 0.5]), g.clone(), 0.5)),
            Ok(Response::Reported {
                insertion: Insertion::Replaced { .. },
                len: 2
            })
        ));
        // DMP requests are not supported until the DMP lands.
        assert_eq!(
            one(h, next(), RequestBody::RunDmp { meta: g.clone() }),
            Err(WireError::NotSupported)
        );
        assert_eq!(
            one(h, next(), RequestBody::SnapshotChunk { offset: 0 }),
            Err(WireError::BadRequest)
        );
        assert_eq!(
            one(h, next(), RequestBody::RestoreCommit { crc: 0 }),
            Err(WireError::BadRequest)
        );
        match one(h, next(), RequestBody::Stats) {
            Ok(Response::Stats(st)) => {
                // Four reports reached the learner (one refused); the invalid ones did not.
                assert_eq!(
                    (st.len, st.capacity, st.reports, st.rejections),
                    (2, 2, 4, 1)
                );
                assert!(st.errors.rejected >= 20, "{st:?}");
            }
            other => panic!("{other:?}"),
        }
    });
}

#[test]
fn link_level_errors_are_typed() {
    with_handler(|h| {
        let good = frame(1, RequestBody::Stats);
        // CRC mismatch: change a payload byte and re-COBS it.
        let mut body = good[..good.len() - 1].to_vec();
        let n = metaprim_core::protocol::frame::cobs_decode_in_place(&mut body).unwrap();
        body.truncate(n);
        body[0] ^= 0x40;
        let mut enc = vec![0u8; MAX_FRAME];
        let m = metaprim_core::protocol::frame::cobs_encode(&body, &mut enc).unwrap();
        enc.truncate(m);
        enc.push(0);
        let r = talk(h, &enc);
        assert_eq!(
            r,
            vec![Reply {
                seq: SEQ_NONE,
                result: Err(WireError::CrcMismatch)
            }]
        );
        // Undecodable: invalid COBS.
        let r = talk(h, &[5, 1, 0]);
        assert_eq!(
            r,
            vec![Reply {
                seq: SEQ_NONE,
                result: Err(WireError::Undecodable)
            }]
        );
        // Valid frame, CRC fine, but not a request.
        let mut raw = vec![1u8, 200]; // seq 1, no such variant
        raw.extend_from_slice(&frame::CRC32.checksum(&raw).to_le_bytes());
        let mut buf = [0u8; MAX_FRAME];
        let k = frame::cobs_encode(&raw, &mut buf).unwrap();
        let r = talk(h, &[&buf[..k], &[0u8][..]].concat());
        assert_eq!(r[0].result, Err(WireError::Undecodable));
        // Too long.
        let mut long = vec![9u8; MAX_FRAME + 50];
        long.push(0);
        assert_eq!(
            talk(h, &long),
            vec![Reply {
                seq: SEQ_NONE,
                result: Err(WireError::FrameTooLong)
            }]
        );
        // Empty frames get no reply; the handler still answers afterwards.
        assert!(talk(h, &[0, 0, 0]).is_empty());
        assert!(matches!(talk(h, &good)[0].result, Ok(Response::Stats(_))));
    });
}

#[test]
fn repeated_requests_are_applied_once() {
    with_handler(|h| {
        assert!(one(h, 1, RequestBody::Configure(config(8, Eviction::Oldest))).is_ok());
        let rep = frame(
            2,
            RequestBody::Report {
                state: v(&[1.0, 0.5]),
                meta: v(&[1.0, 2.0]),
                cost: 1.0,
            },
        );
        let mut first = Vec::new();
        h.receive(&rep, &mut |b: &[u8]| first.extend_from_slice(b));
        for _ in 0..3 {
            let mut again = Vec::new();
            h.receive(&rep, &mut |b: &[u8]| again.extend_from_slice(b));
            assert_eq!(again, first, "a repeat gets the identical cached bytes");
        }
        // A request split across calls, byte by byte, is still one request.
        let rep3 = frame(
            3,
            RequestBody::Report {
                state: v(&[2.0, 0.5]),
                meta: v(&[1.0, 2.0]),
                cost: 1.0,
            },
        );
        let mut out = Vec::new();
        for b in &rep3 {
            h.receive(std::slice::from_ref(b), &mut |x: &[u8]| {
                out.extend_from_slice(x)
            });
        }
        assert_eq!(replies(&out).len(), 1);
        // A late duplicate of an older request is refused, not applied.
        assert_eq!(talk(h, &rep)[0].result, Err(WireError::Stale));
        match one(h, 4, RequestBody::Stats) {
            Ok(Response::Stats(st)) => {
                assert_eq!((st.len, st.reports), (2, 2));
                assert_eq!((st.errors.duplicates, st.errors.stale), (3, 1));
            }
            other => panic!("{other:?}"),
        }
        // Hello restarts the numbering (a host that restarted).
        assert!(one(h, 1, RequestBody::Hello { version: VERSION }).is_ok());
        assert!(one(h, 2, RequestBody::Stats).is_ok());
    });
}

#[test]
fn handed_out_meta_parameters_are_clamped() {
    with_handler(|h| {
        assert!(one(h, 1, RequestBody::Configure(config(8, Eviction::Oldest))).is_ok());
        // The prior mean is (1, 10); limits cut the second dimension to [0, 4].
        assert!(one(
            h,
            2,
            RequestBody::LoadLimits {
                lo: v(&[-5.0, 0.0]),
                hi: v(&[5.0, 4.0])
            }
        )
        .is_ok());
        match one(
            h,
            3,
            RequestBody::Predict {
                state: v(&[1.0, 0.5]),
            },
        ) {
            Ok(Response::Prediction { mean, clamped, .. }) => {
                assert!(clamped);
                assert_eq!(mean[1], 4.0);
                assert_eq!(mean[0], 1.0);
            }
            other => panic!("{other:?}"),
        }
        let mut rng = Rng::new(5);
        for seq in 4..200 {
            match one(
                h,
                seq,
                RequestBody::Sample {
                    state: v(&[1.0, 0.5]),
                    rng: Some(rng.clone()),
                },
            ) {
                Ok(Response::Sampled {
                    meta,
                    clamped,
                    rng: Some(r),
                    ..
                }) => {
                    assert!(meta[0] >= -5.0 && meta[0] <= 5.0 && meta[1] >= 0.0 && meta[1] <= 4.0);
                    assert!(clamped, "the prior mean 10 is far above 4 at sigma ~1");
                    assert_ne!(r, rng, "the stream advanced");
                    rng = r;
                }
                other => panic!("{other:?}"),
            }
        }
        // Wide limits: nothing clamped at the prior.
        assert!(one(
            h,
            300,
            RequestBody::LoadLimits {
                lo: v(&[-50.0, -50.0]),
                hi: v(&[50.0, 50.0])
            }
        )
        .is_ok());
        match one(
            h,
            301,
            RequestBody::Predict {
                state: v(&[1.0, 0.5]),
            },
        ) {
            Ok(Response::Prediction { mean, clamped, .. }) => {
                assert!(!clamped);
                assert_eq!(&mean[..], &[1.0, 10.0]);
            }
            other => panic!("{other:?}"),
        }
    });
}

#[test]
fn snapshot_restore_predicts_bit_identically() {
    let mut a = ready_client(24, Eviction::LocalWorst { k: 4 });
    let mut rng = Rng::new(11);
    for _ in 0..60 {
        let s = [rng.uniform(1.0f32, 3.0), rng.uniform(0.0f32, 1.0)];
        let meta = match a
            .call(RequestBody::Sample {
                state: v(&s),
                rng: Some(rng.clone()),
            })
            .unwrap()
        {
            Response::Sampled {
                meta, rng: Some(r), ..
            } => {
                rng = r;
                meta
            }
            other => panic!("{other:?}"),
        };
        match a.call(RequestBody::Report {
            state: v(&s),
            meta: meta.clone(),
            cost: toy_cost(&s, &meta),
        }) {
            Ok(_) | Err(ClientError::Board(WireError::Refused)) => {}
            Err(e) => panic!("{e}"),
        }
    }
    let snap = a.snapshot().unwrap();
    let mut b = ready_client(8, Eviction::Oldest);
    assert_eq!(b.restore(&snap).unwrap(), 24);
    assert_eq!(
        b.snapshot().unwrap(),
        snap,
        "restored board snapshots to the same bytes"
    );
    let mut probe = Rng::new(99);
    for _ in 0..200 {
        let s = v(&[probe.uniform(0.5f32, 3.5), probe.uniform(-0.5f32, 1.5)]);
        let pa = a.call(RequestBody::Predict { state: s.clone() }).unwrap();
        let pb = b.call(RequestBody::Predict { state: s.clone() }).unwrap();
        match (&pa, &pb) {
            (
                Response::Prediction {
                    mean: ma,
                    variance: va,
                    ..
                },
                Response::Prediction {
                    mean: mb,
                    variance: vb,
                    ..
                },
            ) => {
                let bits = |m: &Vector| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(ma), bits(mb));
                assert_eq!(va.to_bits(), vb.to_bits());
            }
            _ => panic!("{pa:?} {pb:?}"),
        }
        // The board's own random stream is part of the snapshot too.
        assert_eq!(
            a.call(RequestBody::Sample {
                state: s.clone(),
                rng: None
            })
            .unwrap(),
            b.call(RequestBody::Sample {
                state: s,
                rng: None
            })
            .unwrap()
        );
    }
    // A corrupted snapshot is refused (CRC), and the board stays usable.
    let mut bad = snap.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 1;
    let mut c = ready_client(8, Eviction::Oldest);
    let r = c.restore(&bad);
    assert!(
        matches!(r, Err(ClientError::Board(WireError::CrcMismatch))),
        "{r:?}"
    );
    assert!(c
        .call(RequestBody::Configure(config(8, Eviction::Oldest)))
        .is_ok());
}

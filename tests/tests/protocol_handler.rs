//! The firmware request handler through its byte interface: typed errors, exactly-once
//! application of repeated requests, clamping, and snapshot/restore.

#[path = "protocol_common.rs"]
mod common;

use common::*;
use metaprim_core::protocol::*;
use metaprim_core::Rng;
use metaprim_firmware::Handler;
use metaprim_link::ClientError;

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
                    version: VERSION + 1,
                    token: None,
                }
            ),
            Err(WireError::UnknownVersion { board: VERSION })
        );
        assert!(matches!(
            one(
                h,
                next(),
                RequestBody::Hello {
                    version: VERSION,
                    token: None
                }
            ),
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
        c.bandwidths = v(&[0.4; 7]);
        assert_eq!(
            one(h, next(), RequestBody::Configure(c)),
            Err(WireError::WrongDims)
        );
        // The dimensions are the vectors' lengths (protocol 3); a prior of another length than
        // the exploration scale, or no bandwidth at all, is refused.
        let mut c = config(8, Eviction::Oldest);
        c.prior_mean = Some(v(&[1.0]));
        assert_eq!(
            one(h, next(), RequestBody::Configure(c)),
            Err(WireError::WrongDims)
        );
        let mut c = config(8, Eviction::Oldest);
        c.bandwidths = v(&[]);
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
                len: 2,
                forgotten: 0
            })
        ));
        // A DMP run before any DMP shape was loaded.
        assert_eq!(
            one(
                h,
                next(),
                RequestBody::RunDmp {
                    meta: g.clone(),
                    dt_s: 0.01
                }
            ),
            Err(WireError::NotConfigured)
        );
        assert_eq!(
            one(h, next(), RequestBody::StepDmp { step: 0 }),
            Err(WireError::NotConfigured)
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
        assert!(one(
            h,
            1,
            RequestBody::Hello {
                version: VERSION,
                token: None
            }
        )
        .is_ok());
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
    run_episodes(&mut a, &mut rng, 60);
    let snap = a.snapshot().unwrap();
    let mut b = ready_client(8, Eviction::Oldest);
    assert_eq!(b.restore(&snap).unwrap(), 24);
    assert_eq!(
        b.snapshot().unwrap(),
        snap,
        "restored board snapshots to the same bytes"
    );
    same_predictions(&mut a, &mut b, 200);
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

/// `n` sample-and-report episodes on the toy task, the host's stream `rng` driving the states
/// and the board's draws.
fn run_episodes<T: metaprim_host::link::Transport>(
    a: &mut metaprim_host::link::Client<T>,
    rng: &mut Rng,
    n: usize,
) {
    for _ in 0..n {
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
                *rng = r;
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
}

/// Two boards predict bit-identically at `n` probe states, and their own random streams agree.
fn same_predictions<T: metaprim_host::link::Transport>(
    a: &mut metaprim_host::link::Client<T>,
    b: &mut metaprim_host::link::Client<T>,
    n: usize,
) {
    let mut probe = Rng::new(99);
    for _ in 0..n {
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
}

/// The samples schedule on the board (protocol 4): refused above the board's schedule
/// capacity; its position and chosen widths survive a snapshot and restore, so both boards
/// then choose alike at the next due episode.
#[test]
fn the_samples_schedule_survives_a_snapshot() {
    let mut a = ready_client(8, Eviction::Oldest);
    let caps = a.hello().unwrap();
    assert_eq!(
        usize::from(caps.schedule_capacity),
        metaprim_firmware::SCHEDULE_CAPACITY
    );
    let scheduled = |capacity: u16| LearnerConfig {
        widths: Some(WidthSchedule {
            first: 20,
            skip: 0,
            ranges: v(&[2.0, 1.0]),
        }),
        ..config(capacity, Eviction::LocalWorst { k: 4 })
    };
    let over = caps.schedule_capacity + 1;
    assert!(matches!(
        a.call(RequestBody::Configure(scheduled(over))),
        Err(ClientError::Board(WireError::BadConfig))
    ));
    let mut bad = scheduled(24);
    bad.widths.as_mut().unwrap().ranges = v(&[2.0]);
    assert!(matches!(
        a.call(RequestBody::Configure(bad)),
        Err(ClientError::Board(WireError::WrongDims))
    ));
    a.call(RequestBody::Configure(scheduled(24))).unwrap();
    a.call(RequestBody::LoadLimits {
        lo: v(&[-100.0, -100.0]),
        hi: v(&[100.0, 100.0]),
    })
    .unwrap();
    let mut rng = Rng::new(11);
    // Choices at 20 and 40 episodes; the snapshot at 50.
    run_episodes(&mut a, &mut rng, 50);
    let snap = a.snapshot().unwrap();
    let mut b = ready_client(8, Eviction::Oldest);
    assert_eq!(b.restore(&snap).unwrap(), 24);
    assert_eq!(b.snapshot().unwrap(), snap);
    same_predictions(&mut a, &mut b, 20);
    // Both take the choice at 80 episodes.
    let mut rb = rng.clone();
    run_episodes(&mut a, &mut rng, 35);
    run_episodes(&mut b, &mut rb, 35);
    same_predictions(&mut a, &mut b, 20);
    assert_eq!(a.snapshot().unwrap(), b.snapshot().unwrap());
}

#[test]
fn dmp_runs_stream_the_same_trajectory_as_the_core() {
    use metaprim_core::dmp::{Dmp, DmpConfig, Formulation, Integrator, MetaParams};
    const D: usize = 7;
    let mut c = ready_client(8, Eviction::Oldest);
    // Learner with meta = (goal per DoF, duration): 8 dims, state 2.
    let mut cfg = config(8, Eviction::Oldest);
    cfg.prior_mean = None;
    cfg.exploration_scale = (0..D + 1).map(|_| 1.0).collect();
    c.call(RequestBody::Configure(cfg)).unwrap();
    let mut lo: Vector = (0..D).map(|_| -1.0).collect();
    let mut hi: Vector = (0..D).map(|_| 1.0).collect();
    lo.push(0.2).unwrap();
    hi.push(0.5).unwrap();
    c.call(RequestBody::LoadLimits { lo, hi }).unwrap();
    let weights = |d: usize| -> heapless::Vec<f32, MAX_BASES> {
        (0..MAX_BASES)
            .map(|n| ((n * 7 + d * 3) % 11) as f32 - 5.0)
            .collect()
    };
    assert_eq!(
        c.call(RequestBody::RunDmp {
            meta: (0..D + 1).map(|_| 0.3).collect(),
            dt_s: 0.01
        })
        .err()
        .map(|e| e.to_string()),
        Some("board error: not configured".to_string()),
        "no DMP loaded yet"
    );
    for d in 0..D {
        c.call(RequestBody::LoadDmp(DmpShape {
            dof: d as u8,
            weights: weights(d),
            start: 0.1 * d as f32,
            goal: 0.0,
        }))
        .unwrap();
    }
    // Goal 0.9 for DoF 0 is fine, 3.0 for DoF 1 is clamped to 1.0; duration 2 s is clamped to 0.5 s.
    let mut meta: Vector = (0..D).map(|d| 0.05 * d as f32).collect();
    meta[0] = 0.9;
    meta[1] = 3.0;
    meta.push(2.0).unwrap();
    let dt = 0.002f32;
    let steps = match c.call(RequestBody::RunDmp { meta, dt_s: dt }).unwrap() {
        Response::DmpStarted { steps, clamped } => {
            assert!(clamped);
            steps
        }
        other => panic!("{other:?}"),
    };
    assert_eq!(steps, 251, "0.5 s at 2 ms, start included");
    let mut got = Vec::new();
    loop {
        match c
            .call(RequestBody::StepDmp {
                step: got.len() as u32,
            })
            .unwrap()
        {
            Response::Trajectory { step, points, done } => {
                assert_eq!(step as usize, got.len());
                got.extend(points);
                if done {
                    break;
                }
            }
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(got.len(), steps as usize);
    // The same rollout in-process.
    let mut w = [[0.0f32; D]; MAX_BASES];
    for d in 0..D {
        for (n, x) in weights(d).iter().enumerate() {
            w[n][d] = *x;
        }
    }
    let dmp =
        Dmp::<f32, D, MAX_BASES>::from_weights(DmpConfig::new(Formulation::FixedGoal), w).unwrap();
    let mut goal: [f32; D] = std::array::from_fn(|d| 0.05 * d as f32);
    goal[0] = 0.9;
    goal[1] = 1.0;
    let start: [f32; D] = std::array::from_fn(|d| 0.1 * d as f32);
    let mut st = dmp.begin(&MetaParams::new(start, goal, 0.5)).unwrap();
    for (i, p) in got.iter().enumerate() {
        if i > 0 {
            dmp.step(&mut st, dt, Integrator::Euler).unwrap();
        }
        assert_eq!(p.pos, *st.position(), "point {i}");
        assert_eq!(p.vel, *st.velocity(), "point {i}");
    }
    // It ends near the (clamped) goal.
    let end = got.last().unwrap().pos;
    assert!((end[1] - 1.0).abs() < 0.05, "{end:?}");
    // Out of order pulls are refused.
    assert!(c.call(RequestBody::StepDmp { step: 0 }).is_err());
}

/// A client whose learner has `meta_dim` meta-parameters, limits `[lo, hi]` on each, and the
/// 7-DoF DMP loaded with simple shapes.
fn dmp_client(
    meta_dim: usize,
    lo: f32,
    hi: f32,
) -> metaprim_link::Client<metaprim_link::Loopback<'static>> {
    let mut c = ready_client(8, Eviction::Oldest);
    let mut cfg = config(8, Eviction::Oldest);
    cfg.prior_mean = None;
    cfg.exploration_scale = (0..meta_dim).map(|_| 1.0).collect();
    c.call(RequestBody::Configure(cfg)).unwrap();
    c.call(RequestBody::LoadLimits {
        lo: (0..meta_dim).map(|_| lo).collect(),
        hi: (0..meta_dim).map(|_| hi).collect(),
    })
    .unwrap();
    for d in 0..MAX_DOFS {
        let weights = (0..MAX_BASES).map(|n| (n as f32 - 12.0) * 0.5).collect();
        c.call(RequestBody::LoadDmp(DmpShape {
            dof: d as u8,
            weights,
            start: -0.2,
            goal: 0.4,
        }))
        .unwrap();
    }
    c
}

fn pull_all(c: &mut metaprim_link::Client<metaprim_link::Loopback<'static>>) -> Vec<TrajPoint> {
    let mut got = Vec::new();
    loop {
        match c
            .call(RequestBody::StepDmp {
                step: got.len() as u32,
            })
            .unwrap()
        {
            Response::Trajectory { points, done, .. } => {
                got.extend(points);
                if done {
                    return got;
                }
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn dmp_requests_have_typed_errors() {
    let mut c = dmp_client(1, 0.1, 1.0);
    let shape = |dof: u8, n: usize, x: f32| {
        RequestBody::LoadDmp(DmpShape {
            dof,
            weights: (0..n).map(|_| x).collect(),
            start: 0.0,
            goal: 0.0,
        })
    };
    let err = |c: &mut metaprim_link::Client<_>, b| match c.call(b) {
        Err(ClientError::Board(e)) => e,
        other => panic!("{other:?}"),
    };
    assert_eq!(err(&mut c, shape(7, MAX_BASES, 0.0)), WireError::WrongDims);
    assert_eq!(
        err(&mut c, shape(0, MAX_BASES - 1, 0.0)),
        WireError::WrongDims
    );
    assert_eq!(
        err(&mut c, shape(0, MAX_BASES, f32::NAN)),
        WireError::NotFinite
    );
    let run = |meta: &[f32], dt_s| RequestBody::RunDmp {
        meta: v(meta),
        dt_s,
    };
    assert_eq!(err(&mut c, run(&[0.5, 0.5], 0.01)), WireError::WrongDims);
    assert_eq!(
        err(&mut c, run(&[f32::INFINITY], 0.01)),
        WireError::NotFinite
    );
    assert_eq!(err(&mut c, run(&[f32::NAN], 0.01)), WireError::NotFinite);
    assert_eq!(err(&mut c, run(&[0.5], 0.0)), WireError::BadRequest);
    assert_eq!(err(&mut c, run(&[0.5], -0.01)), WireError::BadRequest);
    assert_eq!(err(&mut c, run(&[0.5], f32::NAN)), WireError::NotFinite);
    assert_eq!(
        err(&mut c, run(&[0.5], 1e-9)),
        WireError::BadRequest,
        "too many steps"
    );
    // A good run, then out-of-range pulls.
    match c.call(run(&[0.5], 0.1)).unwrap() {
        Response::DmpStarted { steps, clamped } => assert_eq!((steps, clamped), (6, false)),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        err(&mut c, RequestBody::StepDmp { step: 3 }),
        WireError::BadRequest
    );
    assert_eq!(pull_all(&mut c).len(), 6);
    assert_eq!(
        err(&mut c, RequestBody::StepDmp { step: 6 }),
        WireError::BadRequest
    );
    // A duration below the lower limit is clamped up to it: 0.1 s at 0.1 s = 2 points.
    match c.call(run(&[0.01], 0.1)).unwrap() {
        Response::DmpStarted { steps, clamped } => assert_eq!((steps, clamped), (2, true)),
        other => panic!("{other:?}"),
    }
    // Loading a shape cancels the rollout; a reset forgets the shapes.
    c.call(shape(0, MAX_BASES, 0.0)).unwrap();
    assert_eq!(
        err(&mut c, RequestBody::StepDmp { step: 0 }),
        WireError::NotConfigured
    );
    c.call(RequestBody::Reset).unwrap();
    c.call(RequestBody::Configure({
        let mut cfg = config(8, Eviction::Oldest);
        cfg.prior_mean = None;
        cfg.exploration_scale = v(&[1.0]);
        cfg
    }))
    .unwrap();
    c.call(RequestBody::LoadLimits {
        lo: v(&[0.1]),
        hi: v(&[1.0]),
    })
    .unwrap();
    assert_eq!(err(&mut c, run(&[0.5], 0.1)), WireError::NotConfigured);
}

#[test]
fn dmp_duration_only_and_moving_goal_layouts() {
    use metaprim_core::dmp::{Dmp, DmpConfig, Formulation, Integrator, MetaParams};
    const D: usize = MAX_DOFS;
    let w = [[0.0f32; D]; MAX_BASES].map(|_| std::array::from_fn(|_| 0.0));
    let mut w: [[f32; D]; MAX_BASES] = w;
    for (n, row) in w.iter_mut().enumerate() {
        for x in row.iter_mut() {
            *x = (n as f32 - 12.0) * 0.5;
        }
    }
    let reference = |formulation, params: MetaParams<f32, D>, dt: f32| {
        let dmp = Dmp::<f32, D, MAX_BASES>::from_weights(DmpConfig::new(formulation), w).unwrap();
        let mut st = dmp.begin(&params).unwrap();
        let mut out = vec![(*st.position(), *st.velocity())];
        while out.len() < (params.duration_s / dt).ceil() as usize + 1 {
            dmp.step(&mut st, dt, Integrator::Euler).unwrap();
            out.push((*st.position(), *st.velocity()));
        }
        out
    };
    // Duration only: goals as loaded.
    let mut c = dmp_client(1, 0.1, 1.0);
    c.call(RequestBody::RunDmp {
        meta: v(&[0.3]),
        dt_s: 0.01,
    })
    .unwrap();
    let got = pull_all(&mut c);
    let want = reference(
        Formulation::FixedGoal,
        MetaParams::new([-0.2; D], [0.4; D], 0.3),
        0.01,
    );
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert_eq!((g.pos, g.vel), *w);
    }
    // Goal, goal velocity (clamped to +-0.5) and duration.
    let mut c = dmp_client(2 * D + 1, -0.5, 0.5);
    let mut meta: Vec<f32> = (0..D).map(|d| 0.1 * d as f32 - 0.3).collect();
    meta.extend((0..D).map(|d| if d == 2 { 4.0 } else { 0.05 }));
    meta.push(0.25);
    match c
        .call(RequestBody::RunDmp {
            meta: v(&meta),
            dt_s: 0.005,
        })
        .unwrap()
    {
        Response::DmpStarted { clamped, .. } => assert!(clamped),
        other => panic!("{other:?}"),
    }
    let got = pull_all(&mut c);
    let mut params = MetaParams::new([-0.2; D], std::array::from_fn(|d| meta[d]), 0.25);
    params.goal_velocity = std::array::from_fn(|d| meta[D + d].min(0.5));
    let want = reference(Formulation::MovingGoal, params, 0.005);
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert_eq!((g.pos, g.vel), *w);
    }
}

/// A snapshot written by protocol 2 (its header began with the version and had no format field;
/// hand-made here byte by byte, with a valid CRC) is refused with a clear error on the host and
/// on the board, never misread; the board stays usable.
#[test]
fn an_old_format_snapshot_is_refused_clearly() {
    use metaprim_core::protocol::frame::CRC32;
    // Protocol 2's header: version 2, LearnerConfig { capacity 8, state_dim 2, meta_dim 2,
    // bandwidths [0.4, 0.3], λ 0.5, Text, no prior, scale [1, 1], Oldest }, len 0, rng.
    let mut header = vec![2u8, 8, 2, 2, 2];
    for x in [0.4f32, 0.3] {
        header.extend_from_slice(&x.to_le_bytes());
    }
    header.extend_from_slice(&0.5f32.to_le_bytes());
    header.extend_from_slice(&[0, 0, 2]);
    for x in [1.0f32, 1.0] {
        header.extend_from_slice(&x.to_le_bytes());
    }
    header.extend_from_slice(&[0, 0, 1, 2, 3, 4]);
    let mut old = (header.len() as u16).to_le_bytes().to_vec();
    old.extend_from_slice(&header);
    // The protocol-2 storage of capacity 8, ds = dg = 2: 8·9/2 + 8·(2 + 4 + 4) = 116 words.
    old.extend(std::iter::repeat_n(0u8, 4 * 116));
    let crc = CRC32.checksum(&old);
    let mut kept = old.clone();
    kept.extend_from_slice(&crc.to_le_bytes());

    let mut c = ready_client(8, Eviction::Oldest);
    let e = c.restore(&kept).unwrap_err();
    assert!(
        matches!(
            e,
            ClientError::IncompatibleSnapshot {
                format: 2,
                version: 2
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("format 2 of protocol 2"), "{e}");

    // Straight to the board, past the host's check.
    let total = old.len() as u32;
    c.call(RequestBody::RestoreBegin { total_bytes: total })
        .unwrap();
    for (k, chunk) in old.chunks(CHUNK_BYTES).enumerate() {
        c.call(RequestBody::RestoreChunk {
            offset: (k * CHUNK_BYTES) as u32,
            bytes: Chunk::from_slice(chunk).unwrap(),
        })
        .unwrap();
    }
    let r = c.call(RequestBody::RestoreCommit { crc });
    assert!(
        matches!(
            r,
            Err(ClientError::Board(WireError::IncompatibleSnapshot {
                format: 2,
                version: 2
            }))
        ),
        "{r:?}"
    );
    // No learner was made from it; a new configuration works.
    assert_eq!(
        c.call(RequestBody::Stats)
            .map(|r| match r {
                Response::Stats(s) => s.capacity,
                _ => u16::MAX,
            })
            .unwrap(),
        0
    );
    assert!(c
        .call(RequestBody::Configure(config(8, Eviction::Oldest)))
        .is_ok());
}

//! Round trips of every protocol message through the full frame (postcard + CRC + COBS), the
//! size limits, and the frame decoder's resynchronisation.

use metaprim_core::protocol::*;
use metaprim_core::Rng;

fn v(xs: &[f32]) -> Vector {
    Vector::from_slice(xs).unwrap()
}

fn full_vector(base: f32) -> Vector {
    (0..MAX_DIM).map(|i| base + i as f32 * -1.0e7).collect()
}

/// Every request variant, each with its fields at their largest (to check the size limit).
pub fn all_requests() -> Vec<RequestBody> {
    let big = full_vector(-3.402_823e38);
    vec![
        RequestBody::Hello {
            version: VERSION,
            token: Some(Token::from_slice(&[0xff; MAX_TOKEN]).unwrap()),
        },
        RequestBody::Configure(LearnerConfig {
            capacity: u16::MAX,
            bandwidths: big.clone(),
            lambda: 0.5,
            variance: Variance::Box,
            prior_mean: Some(big.clone()),
            exploration_scale: big.clone(),
            eviction: Eviction::Cell { width: 1.5 },
            max_age: Some(u32::MAX),
            widths: Some(WidthSchedule {
                first: 1000,
                skip: u16::MAX,
                ranges: v(&[2.0; MAX_DIM]),
            }),
        }),
        RequestBody::Configure(LearnerConfig {
            capacity: 128,
            bandwidths: v(&[0.3, 0.2]),
            lambda: 0.5,
            variance: Variance::Text,
            prior_mean: None,
            exploration_scale: v(&[1.0, 1.0]),
            eviction: Eviction::LocalWorst { k: 8 },
            max_age: None,
            widths: None,
        }),
        RequestBody::LoadLimits {
            lo: big.clone(),
            hi: big.clone(),
        },
        RequestBody::LoadDmp(DmpShape {
            dof: 6,
            weights: (0..MAX_BASES).map(|i| -1.0e30 * i as f32).collect(),
            start: f32::MIN,
            goal: f32::MAX,
        }),
        RequestBody::Seed { seed: u64::MAX },
        RequestBody::Sample {
            state: big.clone(),
            rng: Some(Rng::new(u64::MAX)),
        },
        RequestBody::Sample {
            state: v(&[1.5, 0.5]),
            rng: None,
        },
        RequestBody::Report {
            state: big.clone(),
            meta: big.clone(),
            cost: 1.0e-3,
        },
        RequestBody::Predict { state: big.clone() },
        RequestBody::RunDmp {
            meta: big.clone(),
            dt_s: f32::MAX,
        },
        RequestBody::StepDmp { step: u32::MAX },
        RequestBody::Stats,
        RequestBody::SnapshotBegin,
        RequestBody::SnapshotChunk { offset: u32::MAX },
        RequestBody::RestoreBegin {
            total_bytes: u32::MAX,
        },
        RequestBody::RestoreChunk {
            offset: u32::MAX,
            bytes: (0..CHUNK_BYTES).map(|i| (i * 37 % 256) as u8).collect(),
        },
        RequestBody::RestoreCommit { crc: u32::MAX },
        RequestBody::Reset,
        RequestBody::Tick,
    ]
}

/// Every response variant (and every error) at its largest.
pub fn all_results() -> Vec<Result<Response, WireError>> {
    let big = full_vector(3.402_823e38);
    let p = TrajPoint {
        pos: [f32::MIN; MAX_DOFS],
        vel: [f32::MAX; MAX_DOFS],
    };
    let mut out = vec![
        Ok(Response::Hello(Capabilities {
            version: VERSION,
            scalar: Scalar::F32,
            capacity: u16::MAX,
            max_state_dim: 6,
            max_meta_dim: 15,
            dmp_dofs: 7,
            dmp_bases: 25,
            max_frame: MAX_FRAME as u16,
            schedule_capacity: u16::MAX,
        })),
        Ok(Response::Ok),
        Ok(Response::Sampled {
            meta: big.clone(),
            variance: f32::MAX,
            clamped: true,
            rng: Some(Rng::new(7)),
        }),
        Ok(Response::Reported {
            insertion: Insertion::Appended,
            len: u16::MAX,
            forgotten: u16::MAX,
        }),
        Ok(Response::Reported {
            insertion: Insertion::Replaced { evicted: u16::MAX },
            len: 1,
            forgotten: 0,
        }),
        Ok(Response::Prediction {
            mean: big.clone(),
            variance: 1.0,
            clamped: false,
        }),
        Ok(Response::DmpStarted {
            steps: u32::MAX,
            clamped: true,
        }),
        Ok(Response::Trajectory {
            step: u32::MAX,
            points: (0..TRAJ_POINTS).map(|_| p).collect(),
            done: true,
        }),
        Ok(Response::Stats(Stats {
            len: u16::MAX,
            capacity: u16::MAX,
            evictions: u64::MAX,
            rejections: u64::MAX,
            reports: u32::MAX,
            samples: u32::MAX,
            errors: ErrorCounts {
                undecodable: u32::MAX,
                crc: u32::MAX,
                too_long: u32::MAX,
                duplicates: u32::MAX,
                stale: u32::MAX,
                rejected: u32::MAX,
                link: u32::MAX,
            },
        })),
        Ok(Response::SnapshotInfo {
            total_bytes: u32::MAX,
            crc: u32::MAX,
        }),
        Ok(Response::Chunk {
            offset: u32::MAX,
            bytes: (0..CHUNK_BYTES).map(|i| i as u8).collect(),
        }),
        Ok(Response::Restored { len: u16::MAX }),
        Ok(Response::Ticked {
            forgotten: u16::MAX,
            len: u16::MAX,
        }),
    ];
    for e in [
        WireError::Undecodable,
        WireError::CrcMismatch,
        WireError::FrameTooLong,
        WireError::UnknownVersion { board: u16::MAX },
        WireError::WrongDims,
        WireError::NotFinite,
        WireError::NonPositiveCost,
        WireError::Refused,
        WireError::NumericFailure,
        WireError::NotConfigured,
        WireError::NotSupported,
        WireError::BadConfig,
        WireError::BadRequest,
        WireError::Stale,
        WireError::Internal,
        WireError::IncompatibleSnapshot {
            format: u16::MAX,
            version: u16::MAX,
        },
        WireError::Busy,
        WireError::Unauthorized,
    ] {
        assert!(!e.to_string().is_empty());
        out.push(Err(e));
    }
    out
}

fn round_trip<M>(msg: &M) -> usize
where
    M: serde::Serialize + serde::de::DeserializeOwned + PartialEq + core::fmt::Debug,
{
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(msg, &mut buf).unwrap_or_else(|e| panic!("{msg:?} does not encode: {e}"));
    assert!(n <= MAX_FRAME);
    assert_eq!(buf[n - 1], 0, "frame ends with the delimiter");
    assert!(!buf[..n - 1].contains(&0), "COBS removes every zero");
    // Through the stream decoder, byte by byte.
    let mut dec = FrameDecoder::new();
    let mut got = None;
    for &b in &buf[..n] {
        if let Some(frame) = dec.push(b) {
            got = Some(decode::<M>(frame.unwrap()).unwrap());
        }
    }
    assert_eq!(got.as_ref(), Some(msg));
    n
}

#[test]
fn every_request_round_trips_and_fits() {
    for (i, body) in all_requests().into_iter().enumerate() {
        let n = round_trip(&Request {
            seq: u32::MAX - i as u32,
            body,
        });
        assert!(n <= MAX_FRAME);
    }
}

#[test]
fn every_reply_round_trips_and_fits() {
    for result in all_results() {
        round_trip(&Reply {
            seq: u32::MAX,
            result,
        });
    }
}

#[test]
fn decoder_resynchronises_after_garbage() {
    let mut buf = [0u8; MAX_FRAME];
    let req = Request {
        seq: 3,
        body: RequestBody::Stats,
    };
    let n = encode(&req, &mut buf).unwrap();
    let mut stream: Vec<u8> = vec![1, 2, 3, 0xFF];
    stream.extend_from_slice(&buf[..n - 1]); // garbage glued to the front of a frame
    stream.push(0);
    stream.extend_from_slice(&[0, 0]); // empty frames
    stream.extend(std::iter::repeat_n(7u8, 2 * MAX_FRAME)); // an over-long frame
    stream.push(0);
    stream.extend_from_slice(&buf[..n]);
    let mut dec = FrameDecoder::new();
    let mut results = Vec::new();
    for b in stream {
        if let Some(f) = dec.push(b) {
            results.push(f.and_then(decode::<Request>));
        }
    }
    assert_eq!(results.len(), 5);
    assert!(
        results[0].is_err(),
        "garbage + frame must fail: {:?}",
        results[0]
    );
    assert_eq!(results[1], Err(FrameError::Empty));
    assert_eq!(results[2], Err(FrameError::Empty));
    assert_eq!(results[3], Err(FrameError::TooLong));
    assert_eq!(results[4], Ok(req));
}

#[test]
fn corrupted_frames_are_detected() {
    let mut buf = [0u8; MAX_FRAME];
    let req = Request {
        seq: 9,
        body: RequestBody::Predict {
            state: v(&[1.0, 0.25]),
        },
    };
    let n = encode(&req, &mut buf).unwrap();
    let mut detected = 0;
    let mut total = 0;
    for byte in 0..n - 1 {
        for bit in 0..8 {
            let mut f = buf[..n - 1].to_vec();
            f[byte] ^= 1 << bit;
            if f.contains(&0) {
                continue; // splits into two frames: each fails on its own (checked above)
            }
            total += 1;
            if decode::<Request>(&mut f).is_err() {
                detected += 1;
            }
        }
    }
    assert_eq!(
        detected, total,
        "every single-bit error is caught by COBS or the CRC"
    );
    let mut short = buf[..n / 2].to_vec();
    assert!(
        decode::<Request>(&mut short).is_err(),
        "a truncated frame is rejected"
    );
}

#[test]
fn cobs_handles_long_runs() {
    for len in [0usize, 1, 253, 254, 255, 300, 508, 509] {
        for fill in [0u8, 1, 0xFF] {
            let data: Vec<u8> = (0..len)
                .map(|i| if fill == 1 { (i % 255 + 1) as u8 } else { fill })
                .collect();
            let mut enc = vec![0u8; len + len / 254 + 2];
            let n = frame::cobs_encode(&data, &mut enc).unwrap();
            assert!(n <= len + len / 254 + 1);
            assert!(!enc[..n].contains(&0));
            let m = frame::cobs_decode_in_place(&mut enc[..n]).unwrap();
            assert_eq!(&enc[..m], &data[..], "len {len} fill {fill}");
        }
    }
}

/// The snapshot header starts with the format and the version, which `snapshot_format` reads;
/// a protocol-2 header (it began with the version, no format field) reads as format 2.
#[test]
fn snapshot_format_is_read_from_any_header() {
    let h = SnapshotHeader {
        format: SNAPSHOT_FORMAT,
        version: VERSION,
        config: LearnerConfig {
            capacity: 8,
            bandwidths: v(&[0.5]),
            lambda: 0.5,
            variance: Variance::Text,
            prior_mean: None,
            exploration_scale: v(&[1.0]),
            eviction: Eviction::Oldest,
            max_age: Some(3),
            widths: Some(WidthSchedule {
                first: 200,
                skip: 1,
                ranges: v(&[2.0]),
            }),
        },
        len: 2,
        rng: Rng::new(1),
        widths: Some(WidthPosition {
            skip: 0,
            seen: 5,
            next: 200,
            chosen: None,
        }),
    };
    let mut buf = [0u8; 256];
    let body = postcard::to_slice(&h, &mut buf).unwrap();
    let mut snap = (body.len() as u16).to_le_bytes().to_vec();
    snap.extend_from_slice(body);
    snap.extend_from_slice(&[0; 8]);
    assert_eq!(snapshot_format(&snap), Some((SNAPSHOT_FORMAT, VERSION)));
    // Protocol 2: header length 3, then version 2 and a capacity of 8 (varints).
    assert_eq!(snapshot_format(&[3, 0, 2, 8, 1]), Some((2, 2)));
    assert_eq!(snapshot_format(&[9, 0, 2]), None);
    assert_eq!(snapshot_format(&[1]), None);
}

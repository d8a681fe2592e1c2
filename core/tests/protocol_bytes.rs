//! Pins the exact bytes of a few frames: a silent change of the encoding (field order, variant
//! order, integer encoding, CRC, COBS) fails here. Change these only with a new `VERSION`.
//!
//! Protocol 3 changed the hello and unknown-version frames (they carry the version, now 3: one
//! byte of the message and so the CRC) and added the configure, tick, reported, ticked and
//! incompatible-snapshot frames below (new or changed layouts: `LearnerConfig` without
//! `state_dim`/`meta_dim` and with `max_age`, `Reported` with `forgotten`). The report, sampled,
//! DMP frames are as in protocol 2: their layout did not change.

use metaprim_core::protocol::*;

fn frame<M: serde::Serialize>(msg: &M) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Hand check of the hello frame: postcard gives `01` (seq 1, varint) `00` (variant Hello) `05`
/// (version 5) `00` (no token), then the CRC-32 LE `3c 4c 8f e4`; COBS turns the zeros into code
/// bytes; `00` ends the frame. (Protocol 2's frame was `0201060209d28d1000`: version byte `02`;
/// protocol 3 before the token `020106039fe28a6700`, with it `0201020305baebd5b200`; protocol 4
/// `02010204057d7d94fd00`.) The expected frames of this file were
/// computed independently of the Rust code (a 30-line Python encoder: LEB128 varints, f32 LE,
/// zlib's CRC-32, COBS).
#[test]
fn hello_request_bytes() {
    let req = Request {
        seq: 1,
        body: RequestBody::Hello {
            version: VERSION,
            token: None,
        },
    };
    assert_eq!(hex(&frame(&req)), "02010205053c4c8fe400");
}

/// A hello with a token (issue 16): `01` Some, `06` its length, then the bytes of `s3cret`.
#[test]
fn hello_with_token_bytes() {
    let req = Request {
        seq: 1,
        body: RequestBody::Hello {
            version: VERSION,
            token: Some(Token::from_slice(b"s3cret").unwrap()),
        },
    };
    assert_eq!(hex(&frame(&req)), "02010e050106733363726574ea6dd71500");
}

/// The server's refusals (issue 16): `Busy` is variant 16 and `Unauthorized` 17 of
/// `WireError`, after `Err` (`01`).
#[test]
fn busy_and_unauthorized_reply_bytes() {
    let busy = Reply {
        seq: SEQ_NONE,
        result: Err(WireError::Busy),
    };
    assert_eq!(hex(&frame(&busy)), "0107011037f8edfb00");
    let unauthorized = Reply {
        seq: 5,
        result: Err(WireError::Unauthorized),
    };
    assert_eq!(hex(&frame(&unauthorized)), "080501114a0a218a00");
}

#[test]
fn report_request_bytes() {
    let req = Request {
        seq: 300,
        body: RequestBody::Report {
            state: Vector::from_slice(&[1.5, 0.25]).unwrap(),
            meta: Vector::from_slice(&[2.0, -4.0]).unwrap(),
            cost: 0.5,
        },
    };
    assert_eq!(
        hex(&frame(&req)),
        "05ac0206020103c03f0104803e0201010240010380c00101063f9c2d98ba00"
    );
}

#[test]
fn sampled_reply_bytes() {
    let reply = Reply {
        seq: 7,
        result: Ok(Response::Sampled {
            meta: Vector::from_slice(&[1.0, 10.0]).unwrap(),
            variance: 0.125,
            clamped: true,
            rng: None,
        }),
    };
    assert_eq!(
        hex(&frame(&reply)),
        "02070302020103803f010320410101033e0105a164a25e00"
    );
}

#[test]
fn error_reply_bytes() {
    let reply = Reply {
        seq: SEQ_NONE,
        result: Err(WireError::UnknownVersion { board: VERSION }),
    };
    // Protocol 2: "0108010302c487a5e500" (the board's version byte was 02); 3:
    // "010801030352b7a29200"; 4: "0108010304f122c60c00".
    assert_eq!(hex(&frame(&reply)), "01080103056712c17b00");
}

/// New in protocol 3: the configuration has no `state_dim`/`meta_dim` (postcard: capacity
/// `40`, then the bandwidths vector directly) and ends with `max_age` (`01 3c`: Some(60));
/// protocol 4 adds the samples schedule after it (`00`: None).
#[test]
fn configure_request_bytes() {
    let req = Request {
        seq: 12,
        body: RequestBody::Configure(LearnerConfig {
            capacity: 64,
            bandwidths: Vector::from_slice(&[0.5, 1.25]).unwrap(),
            lambda: 0.5,
            variance: Variance::Text,
            prior_mean: Some(Vector::from_slice(&[1.0, 10.0]).unwrap()),
            exploration_scale: Vector::from_slice(&[3.0, 3.0]).unwrap(),
            eviction: Eviction::Cell { width: 0.5 },
            max_age: Some(60),
            widths: None,
        }),
    };
    assert_eq!(
        hex(&frame(&req)),
        "050c0140020101023f0103a03f0101023f0301020103803f01042041020103404001044040030101043f\
         013c05c5dff6c100"
    );
}

/// New in protocol 4: the samples schedule at the end of the configuration (`01`: Some,
/// first `c8 01` = 200 as a varint, skip `01`, then the ranges vector `02` + two f32).
#[test]
fn configure_with_a_schedule_bytes() {
    let req = Request {
        seq: 12,
        body: RequestBody::Configure(LearnerConfig {
            capacity: 100,
            bandwidths: Vector::from_slice(&[0.3, 0.3]).unwrap(),
            lambda: 0.5,
            variance: Variance::Text,
            prior_mean: None,
            exploration_scale: Vector::from_slice(&[3.0, 3.0]).unwrap(),
            eviction: Eviction::Cell { width: 0.5 },
            max_age: None,
            widths: Some(WidthSchedule {
                first: 200,
                skip: 1,
                ranges: Vector::from_slice(&[2.0, 1.0]).unwrap(),
            }),
        }),
    };
    assert_eq!(
        hex(&frame(&req)),
        "0d0c0164029a99993e9a99993e0101023f0102020103404001044040030101023f0601c8010102010102400107\
         803f286d5d0f00"
    );
}

/// New in protocol 3: the forgetting window's messages.
#[test]
fn window_message_bytes() {
    let tick = Request {
        seq: 13,
        body: RequestBody::Tick,
    };
    assert_eq!(hex(&frame(&tick)), "070d11404cc79e00");
    let reported = Reply {
        seq: 14,
        result: Ok(Response::Reported {
            insertion: Insertion::Replaced { evicted: 5 },
            len: 64,
            forgotten: 2,
        }),
    };
    assert_eq!(hex(&frame(&reported)), "020e0a03010540025455f32a00");
    let ticked = Reply {
        seq: 13,
        result: Ok(Response::Ticked {
            forgotten: 1,
            len: 63,
        }),
    };
    assert_eq!(hex(&frame(&ticked)), "020d080b013f31c09a9d00");
    let refused = Reply {
        seq: 20,
        result: Err(WireError::IncompatibleSnapshot {
            format: 2,
            version: 2,
        }),
    };
    assert_eq!(hex(&frame(&refused)), "0a14010f0202a9e59a3c00");
}

#[test]
fn crc_is_crc32_iso_hdlc() {
    // The standard check value of CRC-32/ISO-HDLC.
    assert_eq!(frame::CRC32.checksum(b"123456789"), 0xCBF4_3926);
}

#[test]
fn load_dmp_request_bytes() {
    let req = Request {
        seq: 9,
        body: RequestBody::LoadDmp(DmpShape {
            dof: 2,
            weights: (0..MAX_BASES).map(|n| n as f32 * 0.5 - 6.0).collect(),
            start: 0.25,
            goal: -1.5,
        }),
    };
    assert_eq!(
        hex(&frame(&req)),
        "05090302190103c0c00103b0c00103a0c0010390c0010380c0010360c0010340c0010320c0010102c0\
         0103c0bf010380bf010102bf010101010101023f0103803f0103c03f01010240010320400103404001\
         03604001038040010390400103a0400103b0400103c0400103803e0107c0bfd319815300"
    );
}

#[test]
fn run_and_step_dmp_request_bytes() {
    let run = Request {
        seq: 10,
        body: RequestBody::RunDmp {
            meta: Vector::from_slice(&[0.5, 1.0]).unwrap(),
            dt_s: 0.002,
        },
    };
    assert_eq!(
        hex(&frame(&run)),
        "040a08020101023f010b803f6f12033baccb51c900"
    );
    let step = Request {
        seq: 11,
        body: RequestBody::StepDmp { step: 300 },
    };
    assert_eq!(hex(&frame(&step)), "090b09ac025bf1281500");
}

#[test]
fn dmp_reply_bytes() {
    let started = Reply {
        seq: 10,
        result: Ok(Response::DmpStarted {
            steps: 251,
            clamped: true,
        }),
    };
    assert_eq!(hex(&frame(&started)), "020a0905fb010111ef0af000");
    let mut points = heapless::Vec::new();
    points
        .push(TrajPoint {
            pos: core::array::from_fn(|d| d as f32 * 0.25),
            vel: core::array::from_fn(|d| -(d as f32 + 1.0)),
        })
        .unwrap();
    let traj = Reply {
        seq: 11,
        result: Ok(Response::Trajectory {
            step: 300,
            points,
            done: true,
        }),
    };
    assert_eq!(
        hex(&frame(&traj)),
        "020b0506ac0201010101010103803e0101023f0103403f0103803f0103a03f0103c03f010380bf0101\
         02c0010340c0010380c00103a0c00103c0c00108e0c001a70a7e7000"
    );
}

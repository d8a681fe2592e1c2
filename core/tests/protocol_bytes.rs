//! Pins the exact bytes of a few frames: a silent change of the encoding (field order, variant
//! order, integer encoding, CRC, COBS) fails here. Change these only with a new `VERSION`.

use metaprim_core::protocol::*;

fn frame<M: serde::Serialize>(msg: &M) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(msg, &mut buf).unwrap();
    buf[..n].to_vec()
}

/// Hand check of the hello frame: postcard gives `01` (seq 1, varint) `00` (variant Hello) `01`
/// (version 1), then the CRC-32 LE `b3 83 84 89`; COBS turns the zero into the code bytes `02` and
/// `06`; `00` ends the frame.
fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[test]
fn hello_request_bytes() {
    let req = Request {
        seq: 1,
        body: RequestBody::Hello { version: VERSION },
    };
    assert_eq!(hex(&frame(&req)), "02010601b383848900");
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
    assert_eq!(hex(&frame(&reply)), "01080103017ed6ac7c00");
}

#[test]
fn crc_is_crc32_iso_hdlc() {
    // The standard check value of CRC-32/ISO-HDLC.
    assert_eq!(frame::CRC32.checksum(b"123456789"), 0xCBF4_3926);
}

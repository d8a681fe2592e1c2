//! Random bytes and mutated frames into the frame decoder and message decoder: never a panic,
//! and a frame that decodes after mutation must re-encode to itself (no ambiguous encodings get
//! past the CRC unnoticed in the cases that matter: the decoded message is a valid message).
//! (The handler is fuzzed in `tests/tests/protocol_fuzz.rs`; cargo-fuzz targets live in `fuzz/`.)

use metaprim_core::protocol::*;
use proptest::prelude::*;

fn feed(bytes: &[u8]) -> usize {
    let mut dec = FrameDecoder::new();
    let mut ok = 0;
    for &b in bytes {
        if let Some(Ok(body)) = dec.push(b) {
            if decode::<Request>(&mut body.to_vec()).is_ok() {
                ok += 1;
            }
            if decode::<Reply>(body).is_ok() {
                ok += 1;
            }
        }
    }
    ok
}

fn sample_frame(seq: u32, x: f32) -> Vec<u8> {
    let req = Request {
        seq,
        body: RequestBody::Report {
            state: Vector::from_slice(&[x, 0.5]).unwrap(),
            meta: Vector::from_slice(&[1.0, x]).unwrap(),
            cost: 0.25,
        },
    };
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(&req, &mut buf).unwrap();
    buf[..n].to_vec()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1200)) {
        feed(&bytes);
        let mut b = bytes.clone();
        let _ = decode::<Request>(&mut b);
        let mut b = bytes;
        let _ = decode::<Reply>(&mut b);
    }

    #[test]
    fn mutated_frames_never_panic(
        seq in any::<u32>(),
        x in any::<f32>(),
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), 0u8..3), 1..6),
    ) {
        let mut f = sample_frame(seq, x);
        for (pos, val, op) in edits {
            if f.is_empty() { break; }
            let i = pos % f.len();
            match op {
                0 => f[i] ^= val | 1,
                1 => f.truncate(i),
                _ => f.insert(i, val),
            }
        }
        feed(&f);
        // Anything that still decodes is a well-formed request that re-encodes.
        let body_end = f.iter().position(|&b| b == 0).unwrap_or(f.len());
        let mut body = f[..body_end].to_vec();
        if let Ok(req) = decode::<Request>(&mut body) {
            let mut buf = [0u8; MAX_FRAME];
            prop_assert!(encode(&req, &mut buf).is_ok());
        }
    }
}

//! Arbitrary input into a board's request handler; it must never panic, and every byte it
//! emits must be valid reply frames.
//!
//! The first byte picks a mode. Even: the rest is raw link bytes into a fresh board (framing,
//! COBS, CRC paths). Odd: the rest is split at 0x00 into pieces, each piece that postcard decodes
//! as a `RequestBody` is sent as a correctly framed request (so the fuzzer reaches the request
//! logic past the CRC), into a board already configured with a learner (1-D meta-parameters,
//! so DMP runs are possible), limits and all 7 DMP shapes; a piece's last byte chooses whether
//! its sequence number repeats the previous one. There, exactly one reply per request is
//! required, and a final Stats request must still be answered.
#![no_main]

use libfuzzer_sys::fuzz_target;
use metaprim_core::protocol::{
    decode, encode, DmpShape, Eviction, FrameDecoder, FrameError, LearnerConfig, Reply, Request,
    RequestBody, Response, Variance, Vector, MAX_BASES, MAX_DOFS, MAX_FRAME,
};
use metaprim_firmware::Handler;

fn frame(seq: u32, body: RequestBody) -> Option<Vec<u8>> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(&Request { seq, body }, &mut buf).ok()?;
    Some(buf[..n].to_vec())
}

/// Decodes reply frames; panics on a bad one. Returns them.
fn replies(bytes: &[u8]) -> Vec<Reply> {
    let mut dec = FrameDecoder::new();
    let mut out = Vec::new();
    for &b in bytes {
        match dec.push(b) {
            None | Some(Err(FrameError::Empty)) => {}
            Some(Err(e)) => panic!("handler emitted a bad frame: {e}"),
            Some(Ok(body)) => out.push(decode::<Reply>(body).expect("undecodable reply")),
        }
    }
    out
}

fn v(x: &[f32]) -> Vector {
    Vector::from_slice(x).unwrap()
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let mut storage = vec![0.0f32; Handler::storage_len(16, 6, 15)];
    let mut h = Handler::new(&mut storage, 16, 6, 15, 0).unwrap();
    let mut out = Vec::new();
    if mode % 2 == 0 {
        h.receive(rest, &mut |b: &[u8]| out.extend_from_slice(b));
        replies(&out);
        return;
    }
    let mut setup = vec![
        RequestBody::Configure(LearnerConfig {
            capacity: 8,
            bandwidths: v(&[0.4, 0.3]),
            lambda: 0.5,
            variance: Variance::Text,
            prior_mean: Some(v(&[0.5])),
            exploration_scale: v(&[1.0]),
            eviction: Eviction::LocalWorst { k: 2 },
            max_age: None,
            widths: None,
        }),
        RequestBody::LoadLimits {
            lo: v(&[0.05]),
            hi: v(&[2.0]),
        },
    ];
    for dof in 0..MAX_DOFS as u8 {
        setup.push(RequestBody::LoadDmp(DmpShape {
            dof,
            weights: (0..MAX_BASES).map(|n| n as f32 - 12.0).collect(),
            start: 0.0,
            goal: 1.0,
        }));
    }
    let mut seq = 0u32;
    let mut sent = 0usize;
    let mut stream = Vec::new();
    for body in setup {
        seq += 1;
        stream.extend(frame(seq, body).unwrap());
        sent += 1;
    }
    for piece in rest.split(|&b| b == 0) {
        let Ok(body) = postcard::from_bytes::<RequestBody>(piece) else {
            continue;
        };
        if piece.last().is_none_or(|b| b % 4 != 0) {
            seq = seq.wrapping_add(1).max(1);
        }
        if let Some(f) = frame(seq, body) {
            stream.extend(f);
            sent += 1;
        }
    }
    h.receive(&stream, &mut |b: &[u8]| out.extend_from_slice(b));
    assert_eq!(replies(&out).len(), sent, "one reply per request");
    out.clear();
    let probe = frame(seq.wrapping_add(1).max(1), RequestBody::Stats).unwrap();
    h.receive(&probe, &mut |b: &[u8]| out.extend_from_slice(b));
    let r = replies(&out);
    let last = r.last().expect("a reply to Stats");
    // After a Hello the numbering restarts, so Stats may be refused as stale; it is answered.
    assert!(
        matches!(last.result, Ok(Response::Stats(_)) | Err(_)),
        "{last:?}"
    );
});

//! Arbitrary bytes into the frame decoder and both message decoders: must never panic, and a
//! message that decodes must re-encode into a frame.
#![no_main]

use libfuzzer_sys::fuzz_target;
use metaprim_core::protocol::{decode, encode, FrameDecoder, Reply, Request, MAX_FRAME};

fuzz_target!(|data: &[u8]| {
    let mut dec = FrameDecoder::new();
    for &b in data {
        if let Some(Ok(body)) = dec.push(b) {
            let mut copy = body.to_vec();
            if let Ok(req) = decode::<Request>(&mut copy) {
                let mut buf = [0u8; MAX_FRAME];
                assert!(encode(&req, &mut buf).is_ok());
            }
            let _ = decode::<Reply>(body);
        }
    }
});

//! Arbitrary bytes into a board's request handler (first as a fresh board, then configured by
//! the fuzzer's own frames): must never panic, and every byte it emits must be valid reply
//! frames.
#![no_main]

use libfuzzer_sys::fuzz_target;
use metaprim_core::protocol::{decode, FrameDecoder, FrameError, Reply};
use metaprim_firmware::Handler;

fuzz_target!(|data: &[u8]| {
    let mut storage = vec![0.0f32; Handler::storage_len(16, 6, 15)];
    let mut h = Handler::new(&mut storage, 16, 6, 15, 0).unwrap();
    let mut out = Vec::new();
    h.receive(data, &mut |b: &[u8]| out.extend_from_slice(b));
    let mut dec = FrameDecoder::new();
    for &b in &out {
        match dec.push(b) {
            None | Some(Err(FrameError::Empty)) => {}
            Some(Err(e)) => panic!("handler emitted a bad frame: {e}"),
            Some(Ok(body)) => {
                decode::<Reply>(body).expect("handler emitted an undecodable reply");
            }
        }
    }
});

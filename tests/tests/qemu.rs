//! The firmware image under QEMU (mps2-an386): build it, boot it, talk to it over the emulated
//! UART. Every wait has a timeout, so a hung board fails the test instead of blocking the suite.
//!
//! Skipped (with a message) only when `qemu-system-arm` is missing and `CI` is not set; in CI
//! `.ci/test` installs QEMU, and a missing QEMU fails.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

use metaprim_host::link::qemu::{self, BuildOptions, QemuBoard, QemuOptions};

/// The image, built once per test binary; `None`: skip.
fn image() -> Option<PathBuf> {
    static IMAGE: OnceLock<Option<PathBuf>> = OnceLock::new();
    IMAGE
        .get_or_init(|| {
            if !qemu::qemu_available() {
                if std::env::var_os("CI").is_some() {
                    panic!("qemu-system-arm is missing in CI (.ci/test installs it)");
                }
                eprintln!(
                    "SKIPPED: qemu-system-arm is not installed (apt-get install qemu-system-arm)"
                );
                return None;
            }
            Some(qemu::build_image(&BuildOptions::default()).unwrap_or_else(|e| panic!("{e}")))
        })
        .clone()
}

fn boot() -> Option<QemuBoard> {
    let mut opts = QemuOptions::new(image()?);
    opts.boot_timeout = Duration::from_secs(30);
    opts.read_timeout = Some(Duration::from_secs(10));
    Some(QemuBoard::boot(&opts).unwrap_or_else(|e| panic!("boot: {e}")))
}

/// Reads up to and including the next 0x00 delimiter (the socket's read timeout bounds it).
fn read_frame(board: &mut QemuBoard) -> Vec<u8> {
    let mut frame = Vec::new();
    let mut byte = [0u8; 1];
    while frame.last() != Some(&0) {
        let n = board
            .read(&mut byte)
            .unwrap_or_else(|e| panic!("read: {e}; frame so far {frame:02x?}"));
        assert!(n == 1, "the board closed the link");
        frame.push(byte[0]);
        assert!(frame.len() <= 4096, "no frame delimiter in 4096 bytes");
    }
    frame
}

#[test]
fn boots_announces_and_answers_hello() {
    use metaprim_core::protocol::{self, Reply, Request, RequestBody, Response, VERSION};
    let Some(mut board) = boot() else { return };
    let mut announce = board.announce().to_vec();
    assert_eq!(
        announce.last(),
        Some(&0),
        "announce ends with the frame delimiter"
    );
    announce.pop();
    let reply: Reply = protocol::decode(&mut announce).expect("announce decodes");
    let Ok(Response::Hello(caps)) = reply.result else {
        panic!("announce is a Hello: {reply:?}")
    };
    assert_eq!(
        (caps.capacity, caps.max_state_dim, caps.max_meta_dim),
        (128, 6, 15)
    );
    // A garbage frame first (the board must survive it), then a hello.
    board.write_all(b"\x01\x02\x03\0").unwrap();
    let _ = read_frame(&mut board);
    let mut buf = [0u8; protocol::MAX_FRAME];
    let req = Request {
        seq: 1,
        body: RequestBody::Hello { version: VERSION },
    };
    let n = protocol::encode(&req, &mut buf).unwrap();
    board.write_all(&buf[..n]).unwrap();
    let mut frame = read_frame(&mut board);
    frame.pop();
    let reply: Reply = protocol::decode(&mut frame).expect("reply decodes");
    assert_eq!(reply.seq, 1);
    assert_eq!(reply.result, Ok(Response::Hello(caps)));
    assert!(
        board.try_exit_status().unwrap().is_none(),
        "the board is still running"
    );
}

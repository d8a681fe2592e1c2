//! The serial and TCP transports for real: a simulated board (the firmware handler behind
//! `metaprim_link::serve`) on the master side of a pseudo-terminal pair (openpty), the
//! host's `SerialLink` on the slave device; and the same over a loopback TCP socket. A learning
//! run through each, clean and with faults, must equal the in-process loopback run.

#[path = "protocol_common.rs"]
mod common;

use std::fs::File;
use std::net::TcpListener;
use std::os::fd::{FromRawFd, OwnedFd};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use common::*;
use metaprim_firmware::Handler;
use metaprim_link::{serve, Faulty, SerialLink, TcpLink};

const EPISODES: usize = 40;
const CAPACITY: u16 = 16;

/// Opens a pty pair in raw mode; returns (master, slave fd kept open, slave path).
fn pty() -> (File, OwnedFd, String) {
    let (mut m, mut s) = (0, 0);
    let mut name = [0 as libc::c_char; 128];
    // SAFETY: openpty writes two fds and a NUL-terminated name of at most 128 bytes into our
    // buffers; termios and winsize pointers may be null.
    let rc = unsafe {
        libc::openpty(
            &mut m,
            &mut s,
            name.as_mut_ptr(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty failed");
    // SAFETY: fresh fds owned by nobody else.
    let (master, slave) = unsafe { (File::from_raw_fd(m), OwnedFd::from_raw_fd(s)) };
    // Raw mode before anything is written, so the line discipline never echoes a frame.
    // SAFETY: termios is plain data; the fd is valid.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        assert_eq!(libc::tcgetattr(s, &mut t), 0);
        libc::cfmakeraw(&mut t);
        assert_eq!(libc::tcsetattr(s, libc::TCSANOW, &t), 0);
    }
    // SAFETY: openpty NUL-terminated the name.
    let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    (master, slave, path)
}

fn board_thread<R, W>(rx: R, tx: W) -> std::thread::JoinHandle<()>
where
    R: std::io::Read + Send + 'static,
    W: std::io::Write + Send + 'static,
{
    std::thread::spawn(move || {
        let mut storage = vec![0.0f32; Handler::storage_len(128, 6, 15)];
        let mut h = Handler::new(&mut storage, 128, 6, 15, 1).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let _ = serve(&mut h, rx, tx, &stop); // ends when the host side closes
    })
}

#[test]
fn learning_over_a_pseudo_terminal_serial_port() {
    let reference = learn(board(1), 77, EPISODES, CAPACITY, Duration::ZERO).0;
    for (baud, rate) in [(9_600u32, 0.0), (921_600, 0.1)] {
        let (master, slave, path) = pty();
        let board = board_thread(master.try_clone().unwrap(), master);
        let link = SerialLink::open(&path, baud, Duration::from_millis(5)).unwrap();
        let (out, stats) = learn(
            Faulty::new(link, rate, 5),
            77,
            EPISODES,
            CAPACITY,
            Duration::from_millis(60),
        );
        assert_eq!(
            out.snapshot, reference.snapshot,
            "serial at {baud} baud, fault rate {rate}"
        );
        assert_eq!(out.stats.reports as usize, EPISODES);
        if rate > 0.0 {
            assert!(stats.resends > 0);
        }
        drop(slave); // the host side closes: the board's read fails and its thread ends
        board.join().unwrap();
    }
}

#[test]
fn learning_over_tcp() {
    let reference = learn(board(1), 78, EPISODES, CAPACITY, Duration::ZERO).0;
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let server = std::thread::spawn(move || {
        let (s, _) = listener.accept().unwrap();
        s.set_nodelay(true).unwrap();
        let mut storage = vec![0.0f32; Handler::storage_len(128, 6, 15)];
        let mut h = Handler::new(&mut storage, 128, 6, 15, 1).unwrap();
        let _ = serve(&mut h, s.try_clone().unwrap(), s, &AtomicBool::new(false));
    });
    let link = TcpLink::connect(addr, Duration::from_millis(5)).unwrap();
    let (out, stats) = learn(
        Faulty::new(link, 0.1, 6),
        78,
        EPISODES,
        CAPACITY,
        Duration::from_millis(60),
    );
    assert_eq!(out.snapshot, reference.snapshot);
    assert!(stats.resends > 0);
    server.join().unwrap();
}

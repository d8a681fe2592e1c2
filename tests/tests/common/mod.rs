//! What the QEMU measurement tests share (`qemu`, `qemu_bounds`, `qemu_realtime`): booting an
//! image under `-icount` with a patient client, the `diag` image, and reading the images'
//! `key=value` semihosting lines. Each test file uses a part of it.
#![allow(dead_code)]

use std::path::PathBuf;
use std::time::Duration;

use metaprim_core::protocol::{RequestBody, Response, Vector};
use metaprim_core::Rng;
use metaprim_host::link::qemu::{self, BuildOptions, Machine, QemuBoard, QemuOptions};
use metaprim_host::link::{Client, ClientConfig};

/// `machine`'s `diag` image (built in `target/fw-diag`, so that it does not overwrite the plain
/// images).
pub fn diag_image(machine: Machine) -> PathBuf {
    assert!(qemu::qemu_available(), "qemu-system-arm is not installed");
    let opts = BuildOptions {
        features: vec!["diag".into()],
        target_dir: Some(qemu::workspace_root().join("target").join("fw-diag")),
        machine,
    };
    qemu::build_image(&opts).unwrap_or_else(|e| panic!("{e}"))
}

/// Boots `image` on `machine` with `-icount ICOUNT` (e.g. `shift=0`) and returns a client with
/// a 10 s timeout and no retries (a resend would print a second measurement line).
pub fn boot_counted(machine: Machine, image: PathBuf, icount: &str) -> Client<QemuBoard> {
    boot_counted_with(machine, image, icount, Duration::from_secs(10))
}

/// [`boot_counted`] with a request timeout of `timeout`.
pub fn boot_counted_with(
    machine: Machine,
    image: PathBuf,
    icount: &str,
    timeout: Duration,
) -> Client<QemuBoard> {
    let mut q = QemuOptions::for_machine(machine, image);
    q.extra_args = vec!["-icount".into(), icount.into()];
    q.boot_timeout = Duration::from_secs(120);
    let board = QemuBoard::boot(&q).unwrap_or_else(|e| panic!("boot: {e}"));
    board
        .set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    Client::new(
        board,
        ClientConfig {
            timeout,
            retries: 0,
            min_timeout: timeout,
            ..ClientConfig::default()
        },
    )
}

/// The number after `key=` in a semihosting line.
pub fn field(line: &str, key: &str) -> u64 {
    line.split_whitespace()
        .find_map(|f| f.strip_prefix(key)?.strip_prefix('='))
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no {key}= in {line:?}"))
}

/// Instructions per SysTick tick from an image's calibration line `PREFIX iterations=N
/// ticks=T` (a loop of 2N + 1 instructions took T ticks).
pub fn per_tick(out: &str, prefix: &str) -> f64 {
    let calib = out
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no calibration line {prefix:?} in {out:?}"));
    (2.0 * field(calib, "iterations") as f64 + 1.0) / field(calib, "ticks") as f64
}

/// A vector of `n` uniform draws in [lo, hi).
pub fn draw(rng: &mut Rng, n: usize, lo: f32, hi: f32) -> Vector {
    Vector::from_slice(&(0..n).map(|_| rng.uniform(lo, hi)).collect::<Vec<_>>()).unwrap()
}

/// One episode at `state`: a `Sample` from the host's stream `rng` (advanced), then a `Report`
/// of the draw with `cost`. `call` sends one request (so a caller can label it).
pub fn sample_and_report(
    mut call: impl FnMut(&'static str, RequestBody) -> Response,
    rng: &mut Rng,
    state: Vector,
    cost: f32,
) {
    let sampled = call(
        "sample",
        RequestBody::Sample {
            state: state.clone(),
            rng: Some(rng.clone()),
        },
    );
    let Response::Sampled {
        meta, rng: Some(r), ..
    } = sampled
    else {
        panic!("a sample answers Sampled with the host's stream: {sampled:?}")
    };
    *rng = r;
    call("report", RequestBody::Report { state, meta, cost });
}

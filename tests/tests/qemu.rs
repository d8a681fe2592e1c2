//! The firmware images under QEMU, both boards (mps2-an386 and netduinoplus2) through the same
//! tests: build them, boot one, talk to it over the emulated UART, learn the cannon through it
//! (equal to the loopback bit for bit), and survive a reset. Every wait has a timeout, so a hung
//! board fails the test instead of blocking the suite.
//!
//! The tests build the image themselves (`cargo build --release -p metaprim-firmware --target
//! thumbv7em-none-eabihf`, a no-op when it is up to date) and fail with a clear message when
//! `qemu-system-arm` or the target is missing (`.ci/test` installs both).

mod common;

use std::io::{Read, Write};
use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

use metaprim_core::protocol::{
    endpoints, Eviction, LearnerConfig, RequestBody, Response, Variance, Vector, WidthSchedule,
    WireError,
};
use metaprim_core::Rng;
use metaprim_link::qemu::{self, BuildOptions, Machine, QemuBoard, QemuOptions};
use metaprim_link::{Client, ClientConfig, ClientError, Loopback, Transport};
use metaprim_tasks::{cannon::Cannon, Task};

/// Runs a test body on each board: `$mps2` on the mps2-an386, `$netduino` on the netduinoplus2.
macro_rules! on_both_boards {
    ($(#[$attr:meta])* $body:ident => $mps2:ident, $netduino:ident) => {
        #[test]
        $(#[$attr])*
        fn $mps2() {
            $body(Machine::Mps2An386)
        }
        #[test]
        $(#[$attr])*
        fn $netduino() {
            $body(Machine::NetduinoPlus2)
        }
    };
}

/// `machine`'s image (one build makes both, once per test binary).
fn image(machine: Machine) -> PathBuf {
    mps2_image().with_file_name(machine.binary())
}

fn mps2_image() -> PathBuf {
    static IMAGE: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    IMAGE
        .get_or_init(|| {
            if !qemu::qemu_available() {
                return Err(
                    "qemu-system-arm is not installed: the firmware tests boot the image \
                     under it (apt-get install -y --no-install-recommends qemu-system-arm; \
                     .ci/test does this)"
                        .into(),
                );
            }
            qemu::build_image(&BuildOptions::default()).map_err(|e| e.to_string())
        })
        .clone()
        .unwrap_or_else(|e| panic!("{e}"))
}

fn boot(machine: Machine) -> QemuBoard {
    let mut opts = QemuOptions::for_machine(machine, image(machine));
    opts.boot_timeout = Duration::from_secs(30);
    opts.read_timeout = Some(Duration::from_secs(10));
    QemuBoard::boot(&opts).unwrap_or_else(|e| panic!("boot: {e}"))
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

on_both_boards!(boots_announces_and_answers_hello => boots_announces_and_answers_hello_mps2,
    boots_announces_and_answers_hello_netduino);

fn boots_announces_and_answers_hello(machine: Machine) {
    use metaprim_core::protocol::{self, Reply, Request, RequestBody, Response, VERSION};
    let mut board = boot(machine);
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
        body: RequestBody::Hello {
            version: VERSION,
            token: None,
        },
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

// ---------------------------------------------------------------------------------------------
// A cannon learning session through the link (Algorithm 1 with the policy on the board).

/// Episodes of a session, and the buffer capacity it configures (small, so it fills and evicts).
const EPISODES: usize = 60;
const CAPACITY: u16 = 24;
/// The host keeps a snapshot of the board's learner every this many episodes.
const SNAPSHOT_EVERY: usize = 10;

fn v(xs: &[f32]) -> Vector {
    Vector::from_slice(xs).unwrap()
}

/// The cannon's CrKR setup (host defaults of `CrkrOptions`: bandwidths 0.3, λ 0.5, prior γ⁰,
/// LocalWorst 8), as a wire configuration.
fn config() -> LearnerConfig {
    LearnerConfig {
        capacity: CAPACITY,
        bandwidths: v(&[0.3, 0.3]),
        lambda: 0.5,
        variance: Variance::Text,
        prior_mean: Some(v(&[1.0, 10.0])),
        exploration_scale: v(&[1.0, 1.0]),
        eviction: Eviction::LocalWorst { k: 8 },
        max_age: None,
        widths: None,
    }
}

/// Where a session stands on the host: enough to continue it from a kept snapshot.
#[derive(Clone)]
struct HostState {
    episode: usize,
    rng: Rng,
    costs: Vec<f32>,
}

/// A client over any transport, handshake done; the board's own seed fixed so that snapshots
/// (which hold the board's generator) compare across boards.
fn connect<T: Transport>(link: T, timeout: Duration) -> Client<T> {
    let mut c = Client::new(
        link,
        ClientConfig {
            timeout,
            retries: 5,
            // A fixed timeout: few retries, and an emulated episode can be slow.
            min_timeout: timeout,
            ..ClientConfig::default()
        },
    );
    c.hello().expect("hello");
    c.call(RequestBody::Seed { seed: 5 }).expect("seed");
    c
}

fn load_limits<T: Transport>(c: &mut Client<T>) {
    c.call(RequestBody::LoadLimits {
        lo: v(&[-20.0, -20.0]),
        hi: v(&[20.0, 20.0]),
    })
    .expect("limits");
}

/// A fresh learner holding the cannon's initial example (paper sec. 3.1).
fn start_learner<T: Transport>(c: &mut Client<T>) {
    c.call(RequestBody::Configure(config())).expect("configure");
    load_limits(c);
    let (s, g, cost) = metaprim_tasks::cannon::initial_example();
    let f = |x: &[f64]| v(&x.iter().map(|&y| y as f32).collect::<Vec<_>>());
    c.call(RequestBody::Report {
        state: f(&s),
        meta: f(&g),
        cost: cost as f32,
    })
    .expect("initial example");
}

/// One episode: draw a state, sample γ on the board (from the host's stream), shoot, report the
/// in-range shots. Returns the cost.
fn episode<T: Transport>(c: &mut Client<T>, h: &mut HostState) -> Result<f32, ClientError> {
    let mut task = Cannon::new();
    let mut s = [0.0f64; 2];
    task.draw_state(&mut h.rng, &mut s);
    let s32 = [s[0] as f32, s[1] as f32];
    let sampled = c.request(endpoints::Sample {
        state: v(&s32),
        rng: Some(h.rng.clone()),
    })?;
    h.rng = sampled
        .rng
        .expect("the board returns the host's random source");
    let meta = sampled.meta;
    let out = task
        .run(&s, &[f64::from(meta[0]), f64::from(meta[1])])
        .unwrap();
    let cost = out.cost as f32;
    if out.accepted {
        match c.request(endpoints::Report {
            state: v(&s32),
            meta,
            cost,
        }) {
            Ok(_) | Err(ClientError::Board(WireError::Refused)) => {}
            Err(e) => return Err(e),
        }
    }
    h.costs.push(cost);
    h.episode += 1;
    Ok(cost)
}

/// Mean cannon cost of the board's mean policy (Predict, no exploration) on a fixed test set.
fn test_cost<T: Transport>(c: &mut Client<T>) -> f64 {
    let mut rng = Rng::new(99);
    let mut task = Cannon::new();
    let mut total = 0.0;
    const N: usize = 12;
    for _ in 0..N {
        let mut s = [0.0f64; 2];
        task.draw_state(&mut rng, &mut s);
        let mean = c
            .request(endpoints::Predict {
                state: v(&[s[0] as f32, s[1] as f32]),
            })
            .expect("predict")
            .mean;
        total += metaprim_tasks::cannon::shot_cost(s, [f64::from(mean[0]), f64::from(mean[1])]);
    }
    total / N as f64
}

/// What a session ended with.
#[derive(Debug, PartialEq)]
struct End {
    snapshot: Vec<u8>,
    costs: Vec<f32>,
    test_cost_bits: u64,
}

fn finish<T: Transport>(c: &mut Client<T>, h: HostState) -> End {
    let test_cost_bits = test_cost(c).to_bits();
    End {
        snapshot: c.snapshot().expect("snapshot"),
        costs: h.costs,
        test_cost_bits,
    }
}

/// A QEMU board ready for a client: a short socket poll, so the client's timeout governs.
fn qemu_link(machine: Machine) -> QemuBoard {
    let board = boot(machine);
    board
        .set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    board
}

const QEMU_TIMEOUT: Duration = Duration::from_secs(2);

on_both_boards!(cannon_learns => cannon_learns_on_the_board_and_equals_the_loopback_bit_for_bit,
    cannon_learns_on_the_netduino_and_equals_the_loopback_bit_for_bit);

fn cannon_learns(machine: Machine) {
    let seed = 31;
    let mut c = connect(qemu_link(machine), QEMU_TIMEOUT);
    start_learner(&mut c);
    let before = test_cost(&mut c);
    let mut h = HostState {
        episode: 0,
        rng: Rng::new(seed),
        costs: Vec::new(),
    };
    while h.episode < EPISODES {
        episode(&mut c, &mut h).expect("episode");
    }
    let board = finish(&mut c, h);
    let after = f64::from_bits(board.test_cost_bits);
    eprintln!(
        "cannon on the {machine}: test cost {before:.4} -> {after:.4} after {EPISODES} episodes"
    );
    assert!(
        after < 0.5 * before,
        "test cost of the mean policy fell: {before} -> {after}"
    );
    let stats = match c.call(RequestBody::Stats).unwrap() {
        Response::Stats(s) => s,
        other => panic!("{other:?}"),
    };
    assert_eq!(stats.samples as usize, EPISODES);
    assert!(stats.len > 1);

    // The in-process firmware handler (host f32) over the loopback, same seed: identical.
    let mut l = connect(Loopback::board(128, 6, 15, 0).unwrap(), Duration::ZERO);
    start_learner(&mut l);
    assert_eq!(test_cost(&mut l).to_bits(), before.to_bits());
    let mut h = HostState {
        episode: 0,
        rng: Rng::new(seed),
        costs: Vec::new(),
    };
    while h.episode < EPISODES {
        episode(&mut l, &mut h).unwrap();
    }
    let host = finish(&mut l, h);
    assert_eq!(board.costs, host.costs, "every episode's cost, bit for bit");
    assert_eq!(board.test_cost_bits, host.test_cost_bits);
    assert_eq!(
        board.snapshot, host.snapshot,
        "the final learner, bit for bit"
    );
}

on_both_boards!(survive_a_reset =>
    killing_the_board_mid_run_and_restoring_the_kept_snapshot_loses_nothing,
    killing_the_netduino_mid_run_and_restoring_the_kept_snapshot_loses_nothing);

fn survive_a_reset(machine: Machine) {
    let seed = 32;
    // Uninterrupted, on the emulated board.
    let mut c = connect(qemu_link(machine), QEMU_TIMEOUT);
    start_learner(&mut c);
    let mut h = HostState {
        episode: 0,
        rng: Rng::new(seed),
        costs: Vec::new(),
    };
    while h.episode < EPISODES {
        episode(&mut c, &mut h).expect("episode");
    }
    let clean = finish(&mut c, h);
    drop(c);

    // Interrupted: the host keeps a snapshot (and its own position) every SNAPSHOT_EVERY
    // episodes; QEMU is killed in the middle of episode 25, between the board's sample and the
    // host's report, then booted again and given the kept snapshot.
    let mut c = connect(qemu_link(machine), QEMU_TIMEOUT);
    start_learner(&mut c);
    let mut h = HostState {
        episode: 0,
        rng: Rng::new(seed),
        costs: Vec::new(),
    };
    let mut kept = (c.snapshot().unwrap(), h.clone());
    while h.episode < 25 {
        episode(&mut c, &mut h).expect("episode");
        if h.episode % SNAPSHOT_EVERY == 0 {
            kept = (c.snapshot().expect("snapshot"), h.clone());
        }
    }
    let mut s = [0.0f64; 2];
    Cannon::new().draw_state(&mut h.rng, &mut s);
    c.call(RequestBody::Sample {
        state: v(&[s[0] as f32, s[1] as f32]),
        rng: Some(h.rng.clone()),
    })
    .expect("sample before the reset");
    c.link_mut().kill();
    let dead = c.call(RequestBody::Stats);
    assert!(dead.is_err(), "the killed board cannot answer: {dead:?}");
    drop(c);

    let (snapshot, mut h) = kept;
    assert_eq!(h.episode, 20);
    let mut c = connect(qemu_link(machine), QEMU_TIMEOUT);
    assert_eq!(
        c.call(RequestBody::Stats)
            .map(|r| match r {
                Response::Stats(s) => s.len,
                _ => u16::MAX,
            })
            .unwrap(),
        0,
        "the rebooted board has forgotten everything"
    );
    let restored = c.restore(&snapshot).expect("restore");
    assert!(restored > 1);
    load_limits(&mut c); // limits are not part of a snapshot
    while h.episode < EPISODES {
        episode(&mut c, &mut h).expect("episode after the reset");
    }
    let resumed = finish(&mut c, h);
    assert_eq!(resumed.costs, clean.costs);
    assert_eq!(resumed.test_cost_bits, clean.test_cost_bits);
    assert_eq!(
        resumed.snapshot, clean.snapshot,
        "the learner after a reset equals the uninterrupted one, bit for bit"
    );
}

// ---------------------------------------------------------------------------------------------
// Measurement (not a check; run on demand, numbers go to BENCHMARKS.md "Firmware"):
// `cargo test -p metaprim-tests --test qemu -- --ignored --nocapture measure`.

/// Boots the `diag` image with `-icount shift=0` and drives the board configuration through the
/// handler: fill a 128-sample buffer (ds 6, dg 15), then sample-and-report episodes at the full
/// buffer, a prediction, a snapshot and a restore. Prints the instructions (SysTick ticks times
/// the image's calibration: 40 per tick on the mps2-an386, 5.95 on the netduinoplus2) of every
/// kind of request and the serving path's stack peak.
fn measure_requests(machine: Machine) {
    measure_board(machine, Eviction::LocalWorst { k: 8 }, 5, true);
}

on_both_boards!(
    #[ignore = "measurement: prints board instruction counts and the stack peak"]
    measure_requests => measure_board_requests_under_icount,
        measure_board_requests_under_icount_netduino
);

/// The sample-and-report episode at the full buffer for every eviction policy, 40 episodes each,
/// each with a cost below all earlier ones (so every policy evicts and appends: the expensive
/// path). Prints min / mean / max instructions per policy.
fn measure_policies(machine: Machine) {
    for policy in [
        Eviction::Oldest,
        Eviction::WorstCost,
        Eviction::LocalWorst { k: 8 },
        Eviction::Cell { width: 1.0 },
    ] {
        measure_board(machine, policy, 40, false);
    }
}

on_both_boards!(
    #[ignore = "measurement: prints board episode instruction counts per eviction policy"]
    measure_policies => measure_board_episodes_per_policy,
        measure_board_episodes_per_policy_netduino
);

/// Drives `machine`'s `diag` image: configure with `eviction`, fill 128 samples, `episodes`
/// sample-and-report episodes; with `extras` also predict, stats, snapshot and restore.
fn measure_board(machine: Machine, eviction: Eviction, episodes: usize, extras: bool) {
    let mut c = diag_client(machine, Duration::from_secs(10));
    let mut labels: Vec<&'static str> = Vec::new();
    let mut call = |c: &mut Client<QemuBoard>, label: &'static str, body: RequestBody| {
        labels.push(label);
        c.call(body).unwrap_or_else(|e| panic!("{label}: {e}"))
    };
    let (ds, dg) = (6usize, 15usize);
    call(
        &mut c,
        "hello",
        RequestBody::Hello {
            version: metaprim_core::protocol::VERSION,
            token: None,
        },
    );
    call(
        &mut c,
        "configure",
        RequestBody::Configure(LearnerConfig {
            capacity: 128,
            bandwidths: v(&[0.5; 6]),
            lambda: 0.5,
            variance: Variance::Text,
            prior_mean: None,
            exploration_scale: v(&[1.0; 15]),
            eviction,
            max_age: None,
            widths: None,
        }),
    );
    call(
        &mut c,
        "limits",
        RequestBody::LoadLimits {
            lo: v(&[-10.0; 15]),
            hi: v(&[10.0; 15]),
        },
    );
    let mut rng = Rng::new(7);
    let draw = common::draw;
    for _ in 0..128 {
        let (state, meta) = (draw(&mut rng, ds, 0.0, 1.0), draw(&mut rng, dg, -1.0, 1.0));
        let cost = rng.uniform(0.1f32, 1.1);
        call(
            &mut c,
            "report_append",
            RequestBody::Report { state, meta, cost },
        );
    }
    let mut cost = 0.05f32;
    for _ in 0..episodes {
        let state = draw(&mut rng, ds, 0.0, 1.0);
        let meta = match call(
            &mut c,
            "sample_full",
            RequestBody::Sample {
                state: state.clone(),
                rng: Some(rng.clone()),
            },
        ) {
            Response::Sampled {
                meta, rng: Some(r), ..
            } => {
                rng = r;
                meta
            }
            other => panic!("{other:?}"),
        };
        call(
            &mut c,
            "report_full",
            RequestBody::Report { state, meta, cost },
        );
        cost *= 0.98;
    }
    if extras {
        let state = draw(&mut rng, ds, 0.0, 1.0);
        call(&mut c, "predict_full", RequestBody::Predict { state });
        call(&mut c, "stats", RequestBody::Stats);
        let snapshot = c.snapshot().expect("snapshot");
        // Begin + chunks (the client appends a 4-byte CRC to what it downloaded).
        let chunks = (snapshot.len() - 4).div_ceil(metaprim_core::protocol::CHUNK_BYTES);
        let snap_requests = chunks + 1;
        labels.extend(std::iter::repeat_n("snapshot", snap_requests));
        c.restore(&snapshot).expect("restore");
        labels.extend(std::iter::repeat_n("restore", snap_requests + 1));
    }
    assert_eq!(
        c.stats().resends,
        0,
        "no resends, so lines and requests pair up"
    );
    println!("board {machine}");
    let (per_tick, reqs) = diag_requests(c);
    let instr = |ticks: u32| (f64::from(ticks) * per_tick).round() as u64;
    assert_eq!(reqs.len(), labels.len(), "one diag line per request");
    let mut kinds: Vec<&str> = Vec::new();
    for l in &labels {
        if !kinds.contains(l) {
            kinds.push(l);
        }
    }
    for kind in kinds {
        let t: Vec<u32> = labels
            .iter()
            .zip(&reqs)
            .filter(|(l, _)| **l == kind)
            .map(|(_, r)| r.0)
            .collect();
        let (min, max) = (t.iter().min().unwrap(), t.iter().max().unwrap());
        println!(
            "request {kind:14} n={:4} ticks min {min:6} max {max:6} = instructions {:7} .. {:7}",
            t.len(),
            instr(*min),
            instr(*max)
        );
    }
    let episodes: Vec<u32> = labels
        .iter()
        .zip(&reqs)
        .filter(|(l, _)| l.ends_with("_full") && !l.starts_with("predict"))
        .map(|(_, r)| r.0)
        .collect::<Vec<_>>()
        .chunks(2)
        .map(|p| p[0] + p[1])
        .collect();
    let mean = episodes.iter().map(|&t| f64::from(t)).sum::<f64>() / episodes.len() as f64;
    println!(
        "episode {eviction:?} (Sample + Report request at the full buffer) n={} instructions min {} mean {:.0} max {}{}",
        episodes.len(),
        instr(*episodes.iter().min().unwrap()),
        mean * per_tick,
        instr(*episodes.iter().max().unwrap()),
        if episodes.len() <= 10 { format!(" (ticks {episodes:?})") } else { String::new() }
    );
    println!(
        "serving stack peak (after the boot benchmarks, incl. diag formatting) {} bytes",
        reqs.iter().map(|r| r.1).max().unwrap()
    );
}

/// A client over `machine`'s `diag` image booted with `-icount shift=0`, no resends, each
/// request given `timeout` (a schedule step takes far longer than [`common::boot_counted`]'s).
fn diag_client(machine: Machine, timeout: Duration) -> Client<QemuBoard> {
    common::boot_counted_with(machine, common::diag_image(machine), "shift=0", timeout)
}

/// Shuts the `diag` board down and reads its printout: the instructions per SysTick tick and,
/// per request, its ticks and the stack peak. Other lines are printed.
fn diag_requests(c: Client<QemuBoard>) -> (f64, Vec<(u32, usize)>) {
    // The board prints a request's line after sending its reply: give the last one time.
    std::thread::sleep(Duration::from_millis(500));
    let out = c.into_inner().shutdown();
    let per_tick = common::per_tick(&out, "diag calib");
    let mut reqs: Vec<(u32, usize)> = Vec::new();
    for line in out.lines() {
        if line.starts_with("diag req=") {
            reqs.push((
                common::field(line, "ticks") as u32,
                common::field(line, "stack_peak") as usize,
            ));
        } else {
            println!("{line}");
        }
    }
    (per_tick, reqs)
}

/// The samples schedule's step on the board (protocol 4) at the largest capacity it allows
/// (`SCHEDULE_CAPACITY`, 112), the cannon's dimensions (ds 2: 36 candidates) and ds 3 (216
/// candidates, the most): 111 reports fill the buffer, the 112th takes the choice. Prints the
/// instructions of that report (the LOO over every candidate and over the widths in use, and
/// the refactorization when the choice is taken) against an ordinary append. mps2-an386 only: its SysTick (25 MHz, 40 instructions a tick) wraps
/// after 671 M instructions, the netduinoplus2's (168 MHz) after 100 M.
#[test]
#[ignore = "measurement: prints the instructions of a samples-schedule step on the board"]
fn measure_board_schedule_step_under_icount() {
    let cap = metaprim_firmware::SCHEDULE_CAPACITY;
    for ds in [2usize, 3] {
        let mut c = diag_client(Machine::Mps2An386, Duration::from_secs(600));
        c.hello().unwrap();
        c.call(RequestBody::Configure(LearnerConfig {
            capacity: cap as u16,
            bandwidths: v(&vec![0.3; ds]),
            widths: Some(WidthSchedule {
                first: cap as u32,
                skip: 0,
                ranges: v(&vec![2.0; ds]),
            }),
            ..config()
        }))
        .unwrap();
        let mut rng = Rng::new(7);
        let mut chose = None;
        for _ in 0..cap {
            let state: Vec<f32> = (0..ds).map(|_| rng.uniform(0.0f32, 2.0)).collect();
            let meta = [state[0].sin() + 5.0, state[1] + 0.8];
            let cost = rng.uniform(0.1f32, 1.1);
            let r = c.call(RequestBody::Report {
                state: v(&state),
                meta: v(&meta),
                cost,
            });
            assert!(r.is_ok(), "{r:?}");
            chose = Some(r);
        }
        assert!(chose.is_some());
        let (per_tick, reqs) = diag_requests(c);
        assert_eq!(reqs.len(), cap + 2, "hello, configure, the reports");
        let instr = |t: u32| (f64::from(t) * per_tick).round() as u64;
        let append = reqs[cap].0;
        let step = reqs[cap + 1].0;
        println!(
            "schedule step mps2-an386 cap {cap} ds {ds} dg 2: the choosing Report {} instructions ({step} ticks); the append before it {} ({append} ticks); serving stack peak {} bytes",
            instr(step),
            instr(append),
            reqs.iter().map(|r| r.1).max().unwrap_or(0)
        );
    }
}

/// Round-trip latency over the emulated UART (plain image, no icount): 1000 `Stats` requests
/// through the client; prints the median and the 99th percentile.
#[test]
#[ignore = "measurement: prints the round-trip latency"]
fn measure_round_trip_latency() {
    let mut c = connect(qemu_link(Machine::Mps2An386), QEMU_TIMEOUT);
    let mut t: Vec<f64> = (0..1000)
        .map(|_| {
            let t0 = std::time::Instant::now();
            c.call(RequestBody::Stats).expect("stats");
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    println!(
        "round trip (Stats, client over the emulated UART): median {:.3} ms, p99 {:.3} ms, n {}",
        t[t.len() / 2],
        t[t.len() * 99 / 100],
        t.len()
    );
}

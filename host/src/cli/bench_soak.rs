//! `metaprim bench link --seconds N`: a soak of a networked board (issue 16, part 6).
//!
//! `--clients K` threads talk to one `metaprim link serve` at once for `N` seconds, each over its
//! own connection damaged by `--link-faults` (both directions, seeded per session). The server
//! serves one session at a time, so "several clients at once" means contention: while one
//! client holds a session the others are refused with `Busy` (or find the connection closed
//! when the fault injector ate that reply) and try again after a short pause. Every session is
//! bounded: a `Reset`, the cannon's learner configured, `--episodes` learning episodes (a
//! `Sample` and a `Report` each), then a `Stats`, whose report count must equal the reports sent
//! (the board applied none twice, none lost), and the connection is closed for the next client.
//!
//! Reported as JSON: sessions, busy refusals, round trips, resends, faults injected, replies
//! lost (a call that failed after all retries, or a session the server dropped; must be 0),
//! reports applied twice or never (must be 0), and, with `--server-pid`, the server's resident
//! memory (`VmRSS` of `/proc/PID/status`) at the start, the end and its largest sample (once a
//! second).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use metaprim_core::protocol::{endpoints, RequestBody, WireError};
use metaprim_core::Rng;

use super::bench_link::{cannon_config, v, BenchLinkArgs};
use metaprim_link::{self as link, Client, ClientError, Faulty, Transport};
use metaprim_tasks::cannon::{self as cannon, Cannon};
use metaprim_tasks::Task;

/// Longest soak (`--seconds`): a day.
pub const MAX_SOAK_SECONDS: u64 = 86_400;
/// Most soak clients (`--clients`).
pub const MAX_SOAK_CLIENTS: u32 = 64;
/// Most episodes per soak session (`--episodes` with `--seconds`).
pub const MAX_SOAK_EPISODES: u32 = 100_000;

#[derive(Default)]
struct Tally {
    sessions: u64,
    refused: u64,
    handshake_errors: u64,
    round_trips: u64,
    resends: u64,
    timeouts: u64,
    faults_tx: u64,
    faults_rx: u64,
    frames: u64,
    lost: u64,
    miscounted: u64,
    first_error: Option<String>,
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.sessions += o.sessions;
        self.refused += o.refused;
        self.handshake_errors += o.handshake_errors;
        self.round_trips += o.round_trips;
        self.resends += o.resends;
        self.timeouts += o.timeouts;
        self.faults_tx += o.faults_tx;
        self.faults_rx += o.faults_rx;
        self.frames += o.frames;
        self.lost += o.lost;
        self.miscounted += o.miscounted;
        if self.first_error.is_none() {
            self.first_error.clone_from(&o.first_error);
        }
    }
}

/// Resident memory of process `pid` in KiB, from `/proc/PID/status`.
fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
}

type SoakClient = Client<Faulty<Box<dyn Transport>>>;

/// One bounded session; returns the reports the board must have applied.
fn session(c: &mut SoakClient, episodes: u32, rng: &mut Rng) -> Result<u32, ClientError> {
    c.call(RequestBody::Reset)?;
    c.request(endpoints::Configure {
        config: cannon_config(),
    })?;
    c.request(endpoints::LoadLimits {
        lo: v(&[-30.0, -30.0]),
        hi: v(&[30.0, 30.0]),
    })?;
    let (s0, g0, c0) = cannon::initial_example();
    let f = |x: [f64; 2]| v(&[x[0] as f32, x[1] as f32]);
    c.call(RequestBody::Report {
        state: f(s0),
        meta: f(g0),
        cost: c0 as f32,
    })?;
    let mut task = Cannon::new();
    for _ in 0..episodes {
        let mut s = [0.0; 2];
        task.draw_state(rng, &mut s);
        let sampled = c.request(endpoints::Sample {
            state: f(s),
            rng: Some(rng.clone()),
        })?;
        if let Some(r) = sampled.rng {
            *rng = r;
        }
        let g = [f64::from(sampled.meta[0]), f64::from(sampled.meta[1])];
        let cost = task.run(&s, &g).map(|o| o.cost).unwrap_or(1e3);
        match c.call(RequestBody::Report {
            state: f(s),
            meta: sampled.meta,
            cost: cost as f32,
        }) {
            Ok(_) | Err(ClientError::Board(WireError::Refused)) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(episodes + 1)
}

fn client_loop(a: &BenchLinkArgs, id: u32, deadline: Instant) -> Tally {
    let mut t = Tally::default();
    let mut pause = Rng::new(a.seed ^ (u64::from(id) << 40));
    let mut states = Rng::new(a.seed.wrapping_add(u64::from(id)));
    let mut k = 0u64;
    while Instant::now() < deadline {
        k += 1;
        let transport = match link::open(&a.via, link::BOARD_CAPACITY, 0) {
            Ok(tr) => tr,
            Err(e) => {
                t.refused += 1;
                t.first_error.get_or_insert(e);
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
        };
        let seed = a.seed ^ (u64::from(id) << 32) ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        let faulty = Faulty::new(transport, a.link_faults, seed);
        let mut c = Client::new(
            faulty,
            link::client_config(&a.via, Duration::from_millis(50)),
        );
        let served = match c.hello() {
            Ok(_) => true,
            Err(ClientError::Board(WireError::Busy) | ClientError::Closed) => false,
            Err(_) => {
                // A refusal whose reply the faults damaged can end in a timeout or a reset; a
                // handshake changes nothing on the board.
                t.handshake_errors += 1;
                false
            }
        };
        if served {
            t.sessions += 1;
            match session(&mut c, a.episodes, &mut states) {
                Ok(want) => match c.request(endpoints::Stats) {
                    Ok(s) if s.reports == want => {}
                    Ok(s) => {
                        t.miscounted += 1;
                        t.first_error.get_or_insert(format!(
                            "the board applied {} reports, {want} were sent",
                            s.reports
                        ));
                    }
                    Err(e) => {
                        t.lost += 1;
                        t.first_error.get_or_insert(e.to_string());
                    }
                },
                Err(e) => {
                    t.lost += 1;
                    t.first_error.get_or_insert(e.to_string());
                }
            }
        } else {
            t.refused += 1;
        }
        let s = c.stats();
        t.round_trips += s.requests;
        t.resends += s.resends;
        t.timeouts += s.timeouts;
        let (tx, rx) = c.link_mut().counts();
        t.faults_tx += tx.faults();
        t.faults_rx += rx.faults();
        t.frames += tx.frames + rx.frames;
        drop(c);
        if !served {
            std::thread::sleep(Duration::from_millis(2 + pause.below(10) as u64));
        }
    }
    t
}

/// Runs the soak (see the module docs) and prints its JSON.
pub fn run(a: &BenchLinkArgs, seconds: u64) -> Result<(), String> {
    if seconds == 0 || seconds > MAX_SOAK_SECONDS {
        return Err(format!(
            "--seconds must be in 1..={MAX_SOAK_SECONDS}, got {seconds}"
        ));
    }
    if a.clients == 0 || a.clients > MAX_SOAK_CLIENTS {
        return Err(format!(
            "--clients must be in 1..={MAX_SOAK_CLIENTS}, got {}",
            a.clients
        ));
    }
    if a.episodes > MAX_SOAK_EPISODES {
        return Err(format!(
            "--episodes must be at most {MAX_SOAK_EPISODES} with --seconds, got {}",
            a.episodes
        ));
    }
    let max_rate = metaprim_learners::remote::MAX_FAULT_RATE;
    if !(0.0..=max_rate).contains(&a.link_faults) {
        return Err(format!(
            "--link-faults must be in [0, {max_rate}], got {}",
            a.link_faults
        ));
    }
    if let Some(pid) = a.server_pid {
        if rss_kib(pid).is_none() {
            return Err(format!("--server-pid {pid}: no /proc/{pid}/status to read"));
        }
    }
    let rss = |pid: Option<u32>| pid.and_then(rss_kib);
    let rss_start = rss(a.server_pid);
    let t0 = Instant::now();
    let deadline = t0 + Duration::from_secs(seconds);
    let total = Mutex::new(Tally::default());
    let done = AtomicBool::new(false);
    let mut rss_max = rss_start;
    std::thread::scope(|scope| {
        let workers: Vec<_> = (0..a.clients)
            .map(|id| {
                let total = &total;
                scope.spawn(move || {
                    let t = client_loop(a, id, deadline);
                    if let Ok(mut tot) = total.lock() {
                        tot.add(&t);
                    }
                })
            })
            .collect();
        let watcher = scope.spawn(|| {
            let mut max = rss_start;
            while !done.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_secs(1));
                if let Some(r) = rss(a.server_pid) {
                    max = Some(max.map_or(r, |m: u64| m.max(r)));
                }
            }
            max
        });
        for w in workers {
            let _ = w.join();
        }
        done.store(true, Ordering::Relaxed);
        rss_max = watcher.join().unwrap_or(rss_max);
    });
    let wall = t0.elapsed().as_secs_f64();
    let rss_end = rss(a.server_pid);
    let t = total.into_inner().map_err(|_| "a soak client panicked")?;
    let out = serde_json::json!({
        "bench": "link-soak",
        "via": format!("{:?}", a.via),
        "seconds": seconds,
        "wall_s": wall,
        "clients": a.clients,
        "episodes_per_session": a.episodes,
        "link_faults": a.link_faults,
        "sessions": t.sessions,
        "busy_refusals": t.refused,
        "handshakes_failed": t.handshake_errors,
        "round_trips": t.round_trips,
        "round_trips_per_s": t.round_trips as f64 / wall,
        "resends": t.resends,
        "timeouts": t.timeouts,
        "frames": t.frames,
        "faults_injected": {"host_to_board": t.faults_tx, "board_to_host": t.faults_rx,
                            "total": t.faults_tx + t.faults_rx},
        "replies_lost": t.lost,
        "reports_miscounted": t.miscounted,
        "first_error": t.first_error,
        "server_rss_kib": {"pid": a.server_pid, "start": rss_start, "end": rss_end,
                           "max": rss_max},
    });
    println!(
        "{}",
        serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
    );
    if t.lost > 0 || t.miscounted > 0 {
        return Err(format!(
            "soak: {} replies lost, {} sessions with miscounted reports (first: {})",
            t.lost,
            t.miscounted,
            t.first_error.unwrap_or_default()
        ));
    }
    Ok(())
}

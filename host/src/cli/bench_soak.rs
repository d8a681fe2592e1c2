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
//! `--attackers N` threads attack the server meanwhile (issue 24), from another loopback
//! address (`--attack-from`, 127.0.0.2: the server's token delay is per peer address), each
//! repeating one [`Attack`] or a mix of all: a connection that sends nothing and reconnects
//! when dropped, a Hello with a wrong token, garbage bytes, an authenticated client that never
//! reads its replies, and a crowd of [`CROWD`] connections at once.
//!
//! Reported as JSON: sessions, busy refusals, the clients' handshake success rate, round trips,
//! resends, faults injected, replies lost (a call that failed after all retries, or a session
//! the server dropped; must be 0), reports applied twice or never (must be 0), what each attack
//! met (how long a silent connection was kept, wrong tokens tried per second and any accepted:
//! must be 0, how long a non-reader held the board, how long the last of a crowd waited), and,
//! with `--server-pid`, the server's resident memory (`VmRSS` of `/proc/PID/status`) sampled
//! every `--rss-every-s`: start, end, largest, and the least-squares slope in KiB per hour over
//! all samples and over the second half (a leak is a slope, not two numbers); `--rss-csv` and
//! `--rss-png` keep the samples and their plot.

use std::io::{Read as _, Write as _};
use std::net::{IpAddr, SocketAddr, TcpStream, ToSocketAddrs};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use clap::ValueEnum;
use metaprim_core::protocol::{
    decode, encode, endpoints, FrameDecoder, Reply, Request, RequestBody, Response, Token,
    WireError, MAX_FRAME, SEQ_NONE, VERSION,
};
use metaprim_core::Rng;

use super::bench_link::{cannon_config, v, BenchLinkArgs};
use metaprim_link::{self as link, Client, ClientError, Faulty, Transport, Via};
use metaprim_tasks::cannon::{self as cannon, Cannon};
use metaprim_tasks::Task;

/// Longest soak (`--seconds`): a day.
pub const MAX_SOAK_SECONDS: u64 = 86_400;
/// Most soak clients (`--clients`).
pub const MAX_SOAK_CLIENTS: u32 = 64;
/// Most episodes per soak session (`--episodes` with `--seconds`).
pub const MAX_SOAK_EPISODES: u32 = 100_000;
/// Most attacker threads (`--attackers`); each crowd opens [`CROWD`] sockets.
pub const MAX_ATTACKERS: u32 = 8;
/// Connections a crowd attack opens at once.
pub const CROWD: usize = 200;
/// Longest `--rss-every-s`.
pub const MAX_RSS_EVERY_S: u64 = 3600;

/// What a soak attacker does, over and over.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Attack {
    /// Connect, send nothing, reconnect when dropped.
    Silent,
    /// A Hello with a wrong token.
    WrongToken,
    /// 4 KiB of random bytes.
    Garbage,
    /// A valid Hello (the token of METAPRIM_TOKEN), then requests without reading a reply.
    Flood,
    /// [`CROWD`] connections at once, each saying Hello.
    Crowd,
    /// All of the above in turn (wrong tokens five times as often).
    Mix,
}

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
    attacks: AttackTally,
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
        self.attacks.add(&o.attacks);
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

/// What the attackers met.
#[derive(Default)]
struct AttackTally {
    silent: u64,
    silent_kept_max_s: f64,
    wrong_tokens: u64,
    wrong_tokens_accepted: u64,
    wrong_tokens_other: u64,
    garbage: u64,
    floods: u64,
    flood_held_max_s: f64,
    crowds: u64,
    crowd_last_s_max: f64,
    crowd_busy: u64,
    connect_errors: u64,
}

impl AttackTally {
    fn add(&mut self, o: &AttackTally) {
        self.silent += o.silent;
        self.silent_kept_max_s = self.silent_kept_max_s.max(o.silent_kept_max_s);
        self.wrong_tokens += o.wrong_tokens;
        self.wrong_tokens_accepted += o.wrong_tokens_accepted;
        self.wrong_tokens_other += o.wrong_tokens_other;
        self.garbage += o.garbage;
        self.floods += o.floods;
        self.flood_held_max_s = self.flood_held_max_s.max(o.flood_held_max_s);
        self.crowds += o.crowds;
        self.crowd_last_s_max = self.crowd_last_s_max.max(o.crowd_last_s_max);
        self.crowd_busy += o.crowd_busy;
        self.connect_errors += o.connect_errors;
    }
}

/// A TCP connection to `to` from the address `from` (port chosen by the system).
fn connect_from(from: IpAddr, to: SocketAddr) -> std::io::Result<TcpStream> {
    use socket2::{Domain, Socket, Type};
    let s = Socket::new(Domain::for_address(to), Type::STREAM, None)?;
    s.bind(&SocketAddr::new(from, 0).into())?;
    s.connect_timeout(&to.into(), Duration::from_secs(2))?;
    let s: TcpStream = s.into();
    s.set_nodelay(true)?;
    s.set_read_timeout(Some(Duration::from_millis(20)))?;
    Ok(s)
}

fn request_frame(seq: u32, body: RequestBody) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(&Request { seq, body }, &mut buf).unwrap_or(0);
    buf[..n].to_vec()
}

fn hello_frame(token: Option<Token>) -> Vec<u8> {
    request_frame(
        1,
        RequestBody::Hello {
            version: VERSION,
            token,
        },
    )
}

/// The first reply other than the board's announce, within `limit` (`None`: closed or none).
fn first_reply(s: &mut TcpStream, limit: Duration) -> Option<Reply> {
    let until = Instant::now() + limit;
    let mut frames = FrameDecoder::new();
    let mut buf = [0u8; 512];
    while Instant::now() < until {
        match s.read(&mut buf) {
            Ok(0) => return None,
            Ok(n) => {
                for &b in &buf[..n] {
                    if let Some(Ok(body)) = frames.push(b) {
                        match decode::<Reply>(body) {
                            Ok(Reply {
                                seq: SEQ_NONE,
                                result: Ok(Response::Hello(_)),
                            }) => {}
                            Ok(r) => return Some(r),
                            Err(_) => {}
                        }
                    }
                }
            }
            Err(e) if is_wait(&e) => {}
            Err(_) => return None,
        }
    }
    None
}

fn is_wait(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::WouldBlock
            | std::io::ErrorKind::TimedOut
            | std::io::ErrorKind::Interrupted
    )
}

/// Seconds until the server closes `s` (reading and discarding), at most `limit`.
fn until_closed(s: &mut TcpStream, limit: Duration) -> f64 {
    let t0 = Instant::now();
    let mut buf = [0u8; 512];
    while t0.elapsed() < limit {
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(_) => {}
            Err(e) if is_wait(&e) => {}
            Err(_) => break,
        }
    }
    t0.elapsed().as_secs_f64()
}

/// Longest an attack waits for the server (a hang shows as this bound).
const ATTACK_LIMIT: Duration = Duration::from_secs(30);

fn attack_once(
    kind: Attack,
    from: IpAddr,
    to: SocketAddr,
    token: Option<&Token>,
    rng: &mut Rng,
    t: &mut AttackTally,
) {
    if kind == Attack::Crowd {
        return crowd(from, to, token, t);
    }
    let mut s = match connect_from(from, to) {
        Ok(s) => s,
        Err(_) => {
            t.connect_errors += 1;
            std::thread::sleep(Duration::from_millis(20));
            return;
        }
    };
    match kind {
        Attack::Silent => {
            let kept = until_closed(&mut s, ATTACK_LIMIT);
            t.silent += 1;
            t.silent_kept_max_s = t.silent_kept_max_s.max(kept);
        }
        Attack::WrongToken => {
            let mut wrong = token.map_or_else(|| b"wrong".to_vec(), |t| t.to_vec());
            match wrong.last_mut() {
                Some(b) => *b ^= 1,
                None => wrong.push(b'x'),
            }
            let wrong = Token::from_slice(&wrong).ok();
            let _ = s.write_all(&hello_frame(wrong));
            match first_reply(&mut s, ATTACK_LIMIT) {
                Some(Reply {
                    result: Err(WireError::Unauthorized),
                    ..
                }) => t.wrong_tokens += 1,
                Some(Reply { result: Ok(_), .. }) if token.is_some() => {
                    t.wrong_tokens_accepted += 1
                }
                _ => t.wrong_tokens_other += 1,
            }
        }
        Attack::Garbage => {
            let mut chunk = [0u8; 64];
            for _ in 0..64 {
                for b in chunk.iter_mut() {
                    *b = rng.below(256) as u8;
                }
                if s.write_all(&chunk).is_err() {
                    break;
                }
            }
            t.garbage += 1;
        }
        Attack::Flood => {
            let _ = s.write_all(&hello_frame(token.cloned()));
            match first_reply(&mut s, ATTACK_LIMIT) {
                Some(Reply {
                    result: Ok(Response::Hello(_)),
                    ..
                }) => {}
                _ => return, // busy or refused: nothing held
            }
            let _ = s.set_write_timeout(Some(Duration::from_millis(50)));
            let mut batch = Vec::new();
            for k in 0..256u32 {
                batch.extend(request_frame(2 + k, RequestBody::Stats));
            }
            let t0 = Instant::now();
            while t0.elapsed() < ATTACK_LIMIT {
                match s.write(&batch) {
                    Ok(_) => {}
                    Err(e) if is_wait(&e) => {}
                    Err(_) => break,
                }
            }
            t.floods += 1;
            t.flood_held_max_s = t.flood_held_max_s.max(t0.elapsed().as_secs_f64());
        }
        Attack::Crowd | Attack::Mix => {}
    }
}

/// [`CROWD`] connections at once, each saying Hello; how long until the last is answered.
fn crowd(from: IpAddr, to: SocketAddr, token: Option<&Token>, t: &mut AttackTally) {
    let t0 = Instant::now();
    let hello = hello_frame(token.cloned());
    let mut socks: Vec<TcpStream> = Vec::with_capacity(CROWD);
    for _ in 0..CROWD {
        match connect_from(from, to) {
            Ok(mut s) => {
                let _ = s.write_all(&hello);
                socks.push(s);
            }
            Err(_) => t.connect_errors += 1,
        }
    }
    for mut s in socks {
        let left = ATTACK_LIMIT.saturating_sub(t0.elapsed());
        if let Some(Reply {
            result: Err(WireError::Busy),
            ..
        }) = first_reply(&mut s, left)
        {
            t.crowd_busy += 1;
        }
    }
    t.crowds += 1;
    t.crowd_last_s_max = t.crowd_last_s_max.max(t0.elapsed().as_secs_f64());
}

/// The mix's turn `k`: wrong tokens half the time, each other attack once in ten.
fn mix_turn(k: u64) -> Attack {
    match k % 10 {
        0 => Attack::Silent,
        1 => Attack::Garbage,
        2 => Attack::Flood,
        3 => Attack::Crowd,
        4 => Attack::Silent,
        _ => Attack::WrongToken,
    }
}

fn attack_loop(a: &BenchLinkArgs, id: u32, to: SocketAddr, deadline: Instant) -> AttackTally {
    let mut t = AttackTally::default();
    let token = link::env_token().ok().flatten();
    let mut rng = Rng::new(a.seed ^ 0xa77a_c4e5 ^ (u64::from(id) << 48));
    let mut k = u64::from(id);
    while Instant::now() < deadline {
        let kind = match a.attack {
            Attack::Mix => mix_turn(k),
            other => other,
        };
        attack_once(kind, a.attack_from, to, token.as_ref(), &mut rng, &mut t);
        k += 1;
    }
    t
}

/// The TCP address of a `--via tcp:HOST:PORT`, for the attackers.
fn attack_target(a: &BenchLinkArgs) -> Result<SocketAddr, String> {
    let Via::Tcp { addr } = &a.via else {
        return Err("--attackers needs --via tcp:HOST:PORT (a `metaprim link serve`)".into());
    };
    let to = addr
        .to_socket_addrs()
        .map_err(|e| format!("--via tcp:{addr}: {e}"))?
        .next()
        .ok_or_else(|| format!("--via tcp:{addr} resolves to no address"))?;
    if !to.ip().is_loopback() || !a.attack_from.is_loopback() {
        return Err(format!(
            "--attackers only attack a server on this machine: --via and --attack-from must be loopback addresses (got {} and {})",
            to.ip(),
            a.attack_from
        ));
    }
    if to.is_ipv4() != a.attack_from.is_ipv4() {
        return Err(format!(
            "--attack-from {} is not of the family of {}",
            a.attack_from,
            to.ip()
        ));
    }
    Ok(to)
}

/// Least-squares slope of `(t_s, kib)` samples in KiB per hour (`None` for fewer than two).
fn slope_kib_per_hour(samples: &[(f64, u64)]) -> Option<f64> {
    if samples.len() < 2 {
        return None;
    }
    let n = samples.len() as f64;
    let mt = samples.iter().map(|s| s.0).sum::<f64>() / n;
    let mr = samples.iter().map(|s| s.1 as f64).sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(t, r) in samples {
        sxy += (t - mt) * (r as f64 - mr);
        sxx += (t - mt) * (t - mt);
    }
    (sxx > 0.0).then(|| sxy / sxx * 3600.0)
}

/// Writes the memory samples as CSV.
fn write_rss_csv(path: &Path, samples: &[(f64, u64)]) -> Result<(), String> {
    let mut text = String::from("t_s,rss_kib\n");
    for (t, r) in samples {
        text.push_str(&format!("{t:.1},{r}\n"));
    }
    metaprim_study::files::write_atomic(path, &text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Plots the memory samples (MiB against minutes) with their least-squares line.
fn plot_rss(path: &Path, samples: &[(f64, u64)], title: &str) -> Result<(), String> {
    use plotters::prelude::*;
    metaprim_study::files::write_png_atomic(path, |out| {
        let draw = || -> Result<(), Box<dyn std::error::Error>> {
            crate::report::plot::register_bundled_font();
            let pts: Vec<(f64, f64)> = samples
                .iter()
                .map(|&(t, r)| (t / 60.0, r as f64 / 1024.0))
                .collect();
            let xmax = pts.iter().map(|p| p.0).fold(1.0f64, f64::max);
            let ymax = pts.iter().map(|p| p.1).fold(1.0f64, f64::max) * 1.2;
            let root = BitMapBackend::new(out, (1000, 600)).into_drawing_area();
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 20))
                .margin(20)
                .margin_right(35)
                .x_label_area_size(50)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0f64..xmax, 0.0f64..ymax)?;
            chart
                .configure_mesh()
                .x_desc("minutes into the soak")
                .y_desc("server resident memory (MiB)")
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 16))
                .draw()?;
            let blue = RGBColor(30, 60, 220);
            chart.draw_series(LineSeries::new(pts.iter().copied(), blue.stroke_width(2)))?;
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, blue.filled())))?;
            if let (Some(k), Some(first)) = (slope_kib_per_hour(samples), pts.first()) {
                let n = samples.len() as f64;
                let mt = samples.iter().map(|s| s.0 / 60.0).sum::<f64>() / n;
                let mr = pts.iter().map(|p| p.1).sum::<f64>() / n;
                let per_min = k / 60.0 / 1024.0;
                let line = [first.0, xmax].map(|x| (x, mr + per_min * (x - mt)));
                chart.draw_series(LineSeries::new(line, RGBColor(220, 30, 30).stroke_width(1)))?;
            }
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| e.to_string())
    })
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
    if a.attackers > MAX_ATTACKERS {
        return Err(format!(
            "--attackers must be at most {MAX_ATTACKERS}, got {}",
            a.attackers
        ));
    }
    let target = match a.attackers {
        0 => None,
        _ => Some(attack_target(a)?),
    };
    if !(1..=MAX_RSS_EVERY_S).contains(&a.rss_every_s) {
        return Err(format!(
            "--rss-every-s must be in 1..={MAX_RSS_EVERY_S}, got {}",
            a.rss_every_s
        ));
    }
    if (a.rss_csv.is_some() || a.rss_png.is_some()) && a.server_pid.is_none() {
        return Err("--rss-csv and --rss-png need --server-pid (whose memory to sample)".into());
    }
    for (flag, path, ext) in [
        ("--rss-csv", &a.rss_csv, "csv"),
        ("--rss-png", &a.rss_png, "png"),
    ] {
        if let Some(p) = path {
            crate::report::check_extension(flag, p, &[ext])?;
        }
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
    let mut samples: Vec<(f64, u64)> = rss_start.map(|r| vec![(0.0, r)]).unwrap_or_default();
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
        let attackers: Vec<_> = target
            .iter()
            .flat_map(|&to| (0..a.attackers).map(move |id| (to, id)))
            .map(|(to, id)| {
                let total = &total;
                scope.spawn(move || {
                    let t = attack_loop(a, id, to, deadline);
                    if let Ok(mut tot) = total.lock() {
                        tot.attacks.add(&t);
                    }
                })
            })
            .collect();
        let watcher = scope.spawn(|| {
            let mut got = Vec::new();
            let every = Duration::from_secs(a.rss_every_s);
            let mut next = t0 + every;
            while !done.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(100));
                if Instant::now() >= next {
                    next += every;
                    if let Some(r) = rss(a.server_pid) {
                        got.push((t0.elapsed().as_secs_f64(), r));
                    }
                }
            }
            got
        });
        for w in workers.into_iter().chain(attackers) {
            let _ = w.join();
        }
        done.store(true, Ordering::Relaxed);
        samples.extend(watcher.join().unwrap_or_default());
    });
    let wall = t0.elapsed().as_secs_f64();
    let rss_end = rss(a.server_pid);
    if let Some(r) = rss_end {
        samples.push((wall, r));
    }
    let rss_max = samples.iter().map(|s| s.1).max();
    let half = &samples[samples.len() / 2..];
    let t = total.into_inner().map_err(|_| "a soak client panicked")?;
    let tries = t.sessions + t.refused + t.handshake_errors;
    let at = &t.attacks;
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
        "handshake_success_rate": t.sessions as f64 / tries.max(1) as f64,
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
        "attackers": a.attackers,
        "attack": format!("{:?}", a.attack),
        "attacks": {
            "silent": at.silent, "silent_kept_max_s": at.silent_kept_max_s,
            "wrong_tokens": at.wrong_tokens,
            "wrong_tokens_per_s": at.wrong_tokens as f64 / wall,
            "wrong_tokens_accepted": at.wrong_tokens_accepted,
            "wrong_tokens_otherwise_refused": at.wrong_tokens_other,
            "garbage": at.garbage,
            "floods": at.floods, "flood_held_max_s": at.flood_held_max_s,
            "crowds": at.crowds, "crowd_size": CROWD, "crowd_busy": at.crowd_busy,
            "crowd_last_answer_max_s": at.crowd_last_s_max,
            "connect_errors": at.connect_errors,
        },
        "server_rss_kib": {"pid": a.server_pid, "start": rss_start, "end": rss_end,
                           "max": rss_max, "samples": samples.len(),
                           "every_s": a.rss_every_s,
                           "slope_kib_per_hour": slope_kib_per_hour(&samples),
                           "slope_kib_per_hour_second_half": slope_kib_per_hour(half)},
    });
    if let Some(p) = &a.rss_csv {
        write_rss_csv(p, &samples)?;
    }
    if let Some(p) = &a.rss_png {
        let title = format!(
            "metaprim link serve: resident memory over a {seconds} s soak ({} clients, {} attackers, faults {})",
            a.clients, a.attackers, a.link_faults
        );
        plot_rss(p, &samples, &title)?;
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
    );
    if t.attacks.wrong_tokens_accepted > 0 {
        return Err(format!(
            "soak: {} wrong tokens were accepted",
            t.attacks.wrong_tokens_accepted
        ));
    }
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

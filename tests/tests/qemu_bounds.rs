//! Worst-case bounds per request on both boards: every request type of the protocol at the
//! largest configuration that fits the boards (128 samples, 6-D states, 15-D meta-parameters,
//! the 7-DoF DMP with 25 bases), over adversarial but valid inputs: a full buffer, every
//! eviction policy (Oldest always evicts sample 0, whose removal rotates the whole factor;
//! WorstCost over costs that make sample 0 the worst; LocalWorst with k = 8 and with k = 127,
//! the k-pass neighbour search; Cell with a width that leaves the new state alone, falling back
//! to the neighbours), the forgetting window removing the oldest sample, a full trajectory frame
//! of the moving-goal DMP, and a snapshot and restore of the whole storage.
//!
//! The `diag` image (`qemu -icount shift=0`) prints each request's SysTick ticks and its own
//! stack peak (it repaints the stack after each request); ticks become instructions with the
//! image's boot calibration. The test fails when a request kind's worst case exceeds its budget
//! in [`BUDGETS`] (BENCHMARKS.md, "Bounds per request", has the measured table and the command).

mod common;

use std::collections::BTreeMap;
use std::time::Duration;

use common::{boot_counted, diag_image, draw, field, per_tick, sample_and_report};
use metaprim_core::protocol::{
    DmpShape, Eviction, LearnerConfig, RequestBody, Response, Variance, Vector, CHUNK_BYTES,
    MAX_BASES, MAX_DOFS, VERSION,
};
use metaprim_core::Rng;
use metaprim_host::link::qemu::{Machine, QemuBoard};
use metaprim_host::link::Client;

/// Budget per request kind: (kind, instructions, stack bytes), the same on both boards (the
/// instruction counts agree to the calibration's resolution: 40 instructions a tick on the
/// mps2, 5.95 on the netduino; the stack is the same code's). A request's count includes the
/// UART writes of its reply, whose busy-wait on QEMU's transmit register depends on the host
/// (up to 7 % seen on a large request), so each budget is 1.25 × the worst case measured on
/// either board + 2 000 instructions (BENCHMARKS.md, "Bounds per request").
const BUDGETS: &[(&str, u64, u64)] = &[
    ("configure", 30_000, STACK),
    ("hello", 5_000, STACK),
    ("load_dmp", 13_000, STACK),
    ("load_limits", 17_000, STACK),
    ("predict", 98_000, STACK),
    ("report_append", 102_000, STACK),
    ("report_evict_cell", 244_000, STACK),
    ("report_evict_local_worst_127", 570_000, STACK),
    ("report_evict_local_worst_8", 226_000, STACK),
    ("report_evict_oldest", 218_000, STACK),
    ("report_evict_worst_cost", 219_000, STACK),
    ("report_forget", 277_000, STACK),
    ("reset", 4_000, STACK),
    ("restore_begin", 5_000, STACK),
    ("restore_chunk", 24_000, STACK),
    ("restore_commit", 1_311_000, STACK),
    ("run_dmp", 31_000, STACK),
    ("sample", 107_000, STACK),
    ("seed", 5_000, STACK),
    ("snapshot_begin", 324_000, STACK),
    ("snapshot_chunk", 17_000, STACK),
    ("stats", 6_000, STACK),
    ("step_dmp", 23_000, STACK),
    ("tick", 5_000, STACK),
    ("tick_forget", 186_000, STACK),
];

/// Stack budget of every request: 8 KiB (measured worst 7 412 B, `restore_commit` and
/// `configure` on the netduinoplus2, with the `diag` printout's formatting).
const STACK: u64 = 8192;

fn v(xs: &[f32]) -> Vector {
    Vector::from_slice(xs).unwrap()
}

/// Largest configuration of the boards.
const CAP: u16 = 128;
const DS: usize = 6;
const DG: usize = 15;

fn config(eviction: Eviction, max_age: Option<u32>) -> LearnerConfig {
    LearnerConfig {
        capacity: CAP,
        bandwidths: v(&[0.5; DS]),
        lambda: 0.5,
        variance: Variance::Text,
        prior_mean: Some(v(&[0.1; DG])),
        exploration_scale: v(&[1.0; DG]),
        eviction,
        max_age,
        widths: None,
    }
}

/// A board client that remembers which kind each request was, in order.
struct Session {
    c: Client<QemuBoard>,
    labels: Vec<&'static str>,
    rng: Rng,
}

impl Session {
    fn call(&mut self, label: &'static str, body: RequestBody) -> Response {
        self.labels.push(label);
        self.c.call(body).unwrap_or_else(|e| panic!("{label}: {e}"))
    }

    fn draw(&mut self, n: usize, lo: f32, hi: f32) -> Vector {
        draw(&mut self.rng, n, lo, hi)
    }

    /// A fresh learner of `eviction` with limits, filled to the capacity with costs that fall
    /// with the index (so that sample 0 is the worst).
    fn fill(&mut self, eviction: Eviction, max_age: Option<u32>) {
        self.call(
            "configure",
            RequestBody::Configure(config(eviction, max_age)),
        );
        self.call(
            "load_limits",
            RequestBody::LoadLimits {
                lo: v(&[-10.0; DG]),
                hi: v(&[10.0; DG]),
            },
        );
        for j in 0..CAP {
            let (state, meta) = (self.draw(DS, 0.0, 1.0), self.draw(DG, -1.0, 1.0));
            let cost = 1.1 - 0.005 * f32::from(j);
            self.call("report_append", RequestBody::Report { state, meta, cost });
        }
    }

    /// `n` sample-and-report episodes at the full buffer, each report cheaper than all before.
    fn episodes(&mut self, report: &'static str, n: usize) {
        let mut cost = 0.05f32;
        let mut rng = self.rng.clone();
        for _ in 0..n {
            let state = draw(&mut rng, DS, 0.0, 1.0);
            let call = |label: &'static str, body| {
                let label = if label == "report" { report } else { label };
                self.call(label, body)
            };
            sample_and_report(call, &mut rng, state, cost);
            cost *= 0.9;
        }
        self.rng = rng;
    }
}

/// Runs every scenario on `machine`'s `diag` image; returns (kind → (worst instructions, worst
/// stack bytes, count)).
fn measure(machine: Machine) -> BTreeMap<&'static str, (u64, u64, usize)> {
    // sleep=off: while the board waits for a byte, virtual time does not follow the host's
    // clock (the counts are the same; the run is faster).
    let c = boot_counted(machine, diag_image(machine), "shift=0,sleep=off");
    let mut s = Session {
        c,
        labels: Vec::new(),
        rng: Rng::new(7),
    };
    s.call(
        "hello",
        RequestBody::Hello {
            version: VERSION,
            token: None,
        },
    );
    s.call("seed", RequestBody::Seed { seed: 5 });

    s.fill(Eviction::Oldest, None);
    s.episodes("report_evict_oldest", 3);
    for _ in 0..3 {
        let state = s.draw(DS, 0.0, 1.0);
        s.call("predict", RequestBody::Predict { state });
    }
    s.call("tick", RequestBody::Tick);
    s.call("stats", RequestBody::Stats);
    // Snapshot and restore of the whole storage (begin + chunks; begin + chunks + commit).
    let snapshot = s.c.snapshot().expect("snapshot");
    let chunks = (snapshot.len() - 4).div_ceil(CHUNK_BYTES);
    s.labels.push("snapshot_begin");
    s.labels
        .extend(std::iter::repeat_n("snapshot_chunk", chunks));
    s.c.restore(&snapshot).expect("restore");
    s.labels.push("restore_begin");
    s.labels
        .extend(std::iter::repeat_n("restore_chunk", chunks));
    s.labels.push("restore_commit");

    s.fill(Eviction::WorstCost, None);
    s.episodes("report_evict_worst_cost", 3);
    s.fill(Eviction::LocalWorst { k: 8 }, None);
    s.episodes("report_evict_local_worst_8", 3);
    s.fill(Eviction::LocalWorst { k: CAP - 1 }, None);
    s.episodes("report_evict_local_worst_127", 3);
    s.fill(Eviction::Cell { width: 1e-3 }, None);
    s.episodes("report_evict_cell", 3);
    // The window: 128 samples born at observations 1..128 with max_age 127 are all kept; each
    // observation after that removes the oldest (sample 0: the whole factor rotates).
    s.fill(Eviction::Oldest, Some(u32::from(CAP) - 1));
    s.call("tick_forget", RequestBody::Tick);
    s.episodes("report_forget", 2);
    s.call("tick_forget", RequestBody::Tick);

    // The DMP: a 15-D learner's draws are the moving-goal layout (7 goals, 7 goal velocities,
    // the duration); a 1 s movement at 1 ms in full frames.
    let mut rng = Rng::new(11);
    for dof in 0..MAX_DOFS as u8 {
        let weights = (0..MAX_BASES)
            .map(|_| rng.uniform(-50.0f32, 50.0))
            .collect();
        s.call(
            "load_dmp",
            RequestBody::LoadDmp(DmpShape {
                dof,
                weights,
                start: 0.1 * f32::from(dof),
                goal: 1.0 - 0.2 * f32::from(dof),
            }),
        );
    }
    let mut meta = vec![0.5f32; 7];
    meta.extend([0.3f32; 7]);
    meta.push(1.0);
    let total = match s.call(
        "run_dmp",
        RequestBody::RunDmp {
            meta: v(&meta),
            dt_s: 1e-3,
        },
    ) {
        Response::DmpStarted { steps, .. } => steps,
        other => panic!("{other:?}"),
    };
    let mut step = 0u32;
    for _ in 0..3 {
        match s.call("step_dmp", RequestBody::StepDmp { step }) {
            Response::Trajectory { points, .. } => step += points.len() as u32,
            other => panic!("{other:?}"),
        }
    }
    assert!(step < total, "the frames measured were full ones");
    s.call("reset", RequestBody::Reset);

    assert_eq!(
        s.c.stats().resends,
        0,
        "no resends: lines and requests pair up"
    );
    std::thread::sleep(Duration::from_millis(500));
    let labels = std::mem::take(&mut s.labels);
    let out = s.c.into_inner().shutdown();
    let per_tick = per_tick(&out, "diag calib");
    // The boot benchmarks' lines (core-level episode costs, the DMP step), for BENCHMARKS.md.
    for line in out
        .lines()
        .filter(|l| l.starts_with("diag ") && !l.starts_with("diag req="))
    {
        println!("{machine}: {line}");
    }
    let reqs: Vec<(u64, u64)> = out
        .lines()
        .filter(|l| l.starts_with("diag req="))
        .map(|l| (field(l, "ticks"), field(l, "stack_peak")))
        .collect();
    assert_eq!(reqs.len(), labels.len(), "one diag line per request");
    let mut worst: BTreeMap<&'static str, (u64, u64, usize)> = BTreeMap::new();
    for (label, (ticks, stack)) in labels.iter().zip(reqs) {
        let instr = (ticks as f64 * per_tick).round() as u64;
        let e = worst.entry(label).or_default();
        *e = (e.0.max(instr), e.1.max(stack), e.2 + 1);
    }
    worst
}

fn check(machine: Machine) {
    let worst = measure(machine);
    println!(
        "bounds on the {machine}: request | n | worst instructions | worst stack bytes | budget"
    );
    let mut over = Vec::new();
    for (kind, (instr, stack, n)) in &worst {
        let budget = BUDGETS.iter().find(|b| b.0 == *kind);
        println!(
            "| {kind} | {n} | {instr} | {stack} | {} |",
            budget.map_or("none".into(), |b| format!("{} / {}", b.1, b.2))
        );
        match budget {
            Some(&(_, bi, bs)) if *instr <= bi && *stack <= bs => {}
            _ => over.push(*kind),
        }
    }
    assert!(
        over.is_empty(),
        "over budget (or without one) on the {machine}: {over:?}"
    );
}

#[test]
fn every_request_stays_within_its_budget_on_the_mps2() {
    check(Machine::Mps2An386);
}

#[test]
fn every_request_stays_within_its_budget_on_the_netduino() {
    check(Machine::NetduinoPlus2);
}

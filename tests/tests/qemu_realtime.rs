//! The real-time image (`metaprim-firmware-rt`, RTIC on QEMU's mps2-an386) under
//! `-icount shift=0`: a SysTick task steps the 7-DoF DMP every 168 000 instructions (1 ms at an
//! assumed 168 MHz) while thread mode serves CrKR at its largest board configuration (128
//! samples, 6-D states, 15-D meta-parameters: the moving-goal DMP's goals, goal velocities and
//! duration). The host fills the buffer, then runs sample-and-report episodes at the full buffer
//! (every report evicts and appends, the expensive update); each sample becomes the DMP's next
//! episode. The test asserts that no control step missed its deadline, that episodes were
//! swapped in, and prints the step's worst case and the slack (BENCHMARKS.md, "Real-time loop").

mod common;

use std::time::Duration;

use common::{boot_counted, draw, field, per_tick, sample_and_report};
use metaprim_core::protocol::{Eviction, LearnerConfig, RequestBody, Variance, Vector};
use metaprim_core::Rng;
use metaprim_host::link::qemu::{self, BuildOptions, Machine};

fn v(xs: &[f32]) -> Vector {
    Vector::from_slice(xs).unwrap()
}

#[test]
fn control_steps_meet_every_deadline_while_crkr_updates_the_largest_buffer() {
    assert!(
        qemu::qemu_available(),
        "qemu-system-arm is not installed (.ci/test installs it)"
    );
    let mps2 = qemu::build_image(&BuildOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let image = mps2.with_file_name("metaprim-firmware-rt");
    // sleep=off: a sleeping CPU (thread mode waiting for a byte) jumps to the next timer
    // release, so virtual time stays the instruction count (with sleep=on the host's clock
    // leaks into it and releases look late).
    let mut c = boot_counted(Machine::Mps2An386, image, "shift=0,sleep=off");
    c.hello().expect("hello");
    let (ds, dg, cap) = (6usize, 15usize, 128u16);
    c.call(RequestBody::Configure(LearnerConfig {
        capacity: cap,
        bandwidths: v(&[0.5; 6]),
        lambda: 0.5,
        variance: Variance::Text,
        prior_mean: None,
        exploration_scale: v(&[1.0; 15]),
        eviction: Eviction::LocalWorst { k: 8 },
        max_age: None,
        widths: None,
    }))
    .expect("configure");
    // Goals in [-1, 1] rad, goal velocities in [-0.5, 0.5] rad/s, durations 50-150 ms (short
    // episodes, so that many are swapped in during the test).
    let mut lo = vec![-1.0f32; 7];
    lo.extend([-0.5f32; 7]);
    lo.push(0.05);
    let mut hi = vec![1.0f32; 7];
    hi.extend([0.5f32; 7]);
    hi.push(0.15);
    c.call(RequestBody::LoadLimits {
        lo: v(&lo),
        hi: v(&hi),
    })
    .expect("limits");
    let mut rng = Rng::new(3);
    for _ in 0..cap {
        let (state, meta) = (draw(&mut rng, ds, 0.0, 1.0), draw(&mut rng, dg, -0.5, 0.5));
        let cost = rng.uniform(0.1f32, 1.1);
        c.call(RequestBody::Report { state, meta, cost })
            .expect("fill");
    }
    // Each cost below every earlier one: the update evicts and appends (the expensive path).
    let mut cost = 0.05f32;
    const EPISODES: usize = 60;
    for _ in 0..EPISODES {
        let state = draw(&mut rng, ds, 0.0, 1.0);
        sample_and_report(
            |label, body| c.call(body).unwrap_or_else(|e| panic!("{label}: {e}")),
            &mut rng,
            state,
            cost,
        );
        cost *= 0.98;
    }
    c.call(RequestBody::Stats).expect("stats");
    std::thread::sleep(Duration::from_millis(500));
    let out = c.into_inner().shutdown();
    let per_tick = per_tick(&out, "rt calib");
    let rt = out
        .lines()
        .rfind(|l| l.starts_with("rt steps"))
        .unwrap_or_else(|| panic!("no rt line in {out:?}"));
    let (steps, missed, swaps) = (field(rt, "steps"), field(rt, "missed"), field(rt, "swaps"));
    let period = field(rt, "period_ticks");
    let worst_end = field(rt, "worst_end_ticks");
    let worst_start = field(rt, "worst_start_ticks");
    let instr = |t: u64| (t as f64 * per_tick).round() as u64;
    println!("{rt}");
    println!(
        "real-time loop: {steps} steps, {swaps} episodes swapped in, {missed} missed; \
         worst step (release to end) {} instructions, worst release latency {} instructions, \
         period {} instructions: slack {} instructions ({:.1} %); {per_tick:.2} instructions/tick",
        instr(worst_end),
        instr(worst_start),
        instr(period),
        instr(period - worst_end.min(period)),
        100.0 * (period - worst_end.min(period)) as f64 / period as f64
    );
    assert_eq!(missed, 0, "no control step missed its deadline");
    assert_eq!(field(rt, "errors"), 0, "no DMP step failed");
    assert!(steps > 1000, "the control task ran ({steps} steps)");
    assert!(
        swaps >= 10,
        "CrKR draws were swapped in as episodes ({swaps})"
    );
    assert_eq!(
        field(rt, "refused"),
        0,
        "every clamped draw is a valid episode"
    );
    assert!(worst_end < period, "every step ended within its period");
}

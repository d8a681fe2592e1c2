//! Measurement printouts over semihosting (feature `diag`; QEMU or a debugger only), the same on
//! every board: tick calibration, the FPU square root check, CrKR and request timings, the stack peak.

use cortex_m_semihosting::hprintln;

use metaprim_core::crkr::{storage_len, Config, Crkr, Dims, Eviction};

use super::{cycles, stack};

/// SysTick and the counters of the measurement run. As the board loop's observer it times each
/// request's handling (decoding its bytes over all the reads that brought them, apply, encode,
/// UART writes; not the waits between reads) and prints a line for each that replied,
/// with the stack peak since the previous such line (it repaints the stack after each).
pub struct Diag {
    requests: u32,
    t0: u32,
    /// Ticks spent on the reads of the frame being collected (a frame longer than one read
    /// arrives in several; the waits between them are not counted).
    busy: u32,
    /// Bytes of those reads.
    bytes: usize,
}

impl metaprim_firmware::serve::Observer for Diag {
    fn received(&mut self, _bytes: usize) {
        self.t0 = cycles::now();
    }

    fn handled(&mut self, bytes: usize, frames: u32) {
        self.busy = self
            .busy
            .wrapping_add(cycles::elapsed(self.t0, cycles::now()));
        self.bytes += bytes;
        if frames > 0 {
            let (busy, bytes) = (self.busy, self.bytes);
            (self.busy, self.bytes) = (0, 0);
            self.report(bytes, busy);
            // Each request's line then gives its own stack peak (with the loop's read and the
            // previous line's formatting below it, an upper bound), not the peak since boot.
            stack::repaint();
        }
    }
}

impl Diag {
    /// Starts SysTick and prints the tick calibration: `diag calib iterations=N ticks=T`
    /// for a loop of `2N + 1` instructions.
    pub fn new(storage: &mut [f32]) -> Self {
        let mut p = cortex_m::Peripherals::take().unwrap_or_else(|| unreachable());
        cycles::start(&mut p.SYST);
        const N: u32 = 1_000_000;
        let ticks = cycles::calibrate(N);
        hprintln!("diag calib iterations={} ticks={}", N, ticks);
        sqrt_check();
        gaussian_check();
        crkr_episode(storage);
        dmp_steps();
        strategy_cost();
        hprintln!(
            "diag boot_benchmarks_done stack_peak={}",
            stack::peak_bytes()
        );
        // From here on the peak is the serving path's (the request handler's, plus this
        // module's semihosting formatting, so an upper bound).
        stack::repaint();
        hprintln!("diag repainted stack_peak={}", stack::peak_bytes());
        Self {
            requests: 0,
            t0: 0,
            busy: 0,
            bytes: 0,
        }
    }

    /// Prints one request's work, `ticks` over the reads of its `bytes`:
    /// `diag req=K bytes=B ticks=T stack_peak=S`.
    pub fn report(&mut self, bytes: usize, ticks: u32) {
        self.requests += 1;
        hprintln!(
            "diag req={} bytes={} ticks={} stack_peak={}",
            self.requests,
            bytes,
            ticks,
            stack::peak_bytes()
        );
    }
}

/// Checks the core's `f32` square root (`vsqrt.f32`) against libm's software `sqrtf`
/// bit for bit over edge cases and 2^20 pseudo-random bit patterns, and times both:
/// `diag sqrt n=N mismatches=M nan_payload_diffs=P vsqrt_ticks=T libm_ticks=U`.
fn sqrt_check() {
    use metaprim_core::Real;
    let edge = [
        0.0f32,
        -0.0,
        1.0,
        4.0,
        2.0,
        f32::MIN_POSITIVE,
        1e-45,
        f32::MAX,
        f32::INFINITY,
        -1.0,
    ];
    let mut x: u32 = 0x1234_5678;
    let (mut n, mut bad, mut nan_diff) = (0u32, 0u32, 0u32);
    let mut check = |v: f32| {
        let (a, b) = (Real::sqrt(v), libm::sqrtf(v));
        n += 1;
        if a.to_bits() != b.to_bits() {
            if a.is_nan() && b.is_nan() {
                nan_diff += 1;
            } else {
                bad += 1;
            }
        }
    };
    for v in edge {
        check(v);
    }
    for _ in 0..(1u32 << 20) {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        check(f32::from_bits(x));
    }
    let mut acc = 0.0f32;
    let t0 = cycles::now();
    for i in 0..1000u32 {
        acc += Real::sqrt(core::hint::black_box(i as f32));
    }
    let t1 = cycles::now();
    for i in 0..1000u32 {
        acc += libm::sqrtf(core::hint::black_box(i as f32));
    }
    let t2 = cycles::now();
    core::hint::black_box(acc);
    hprintln!(
        "diag sqrt n={} mismatches={} nan_payload_diffs={} vsqrt_ticks_per_1000={} libm_ticks_per_1000={}",
        n,
        bad,
        nan_diff,
        cycles::elapsed(t0, t1),
        cycles::elapsed(t1, t2)
    );
}

/// Board configuration of the episode benchmark (issue 5): capacity, state and meta dims.
const CAP: usize = 128;
const DS: usize = 6;
const DG: usize = 15;
const DIMS: Dims = Dims {
    capacity: CAP,
    state_dim: DS,
    meta_dim: DG,
};

/// One sample-and-report episode of the CrKR learner at a full buffer (CAP samples, DS-dim
/// states, DG-dim meta-parameters), timed in SysTick ticks, for each eviction policy:
/// `diag episode policy=P cap=C ds=S dg=G sample_ticks=A insert_ticks=B`. The learner is the
/// core's `Crkr<f32>` itself; the request handler adds decoding and encoding on top. It runs
/// over `storage`, the image's own learner storage lent before the handler takes it (no second
/// storage: the netduinoplus2's RAM holds one beside the samples schedule's scratch).
fn crkr_episode(storage: &mut [f32]) {
    use metaprim_core::rng::Rng;
    if storage.len() < storage_len(DIMS) {
        hprintln!("diag episode error=storage");
        return;
    }
    let policies: [(&str, Eviction<f32>); 4] = [
        ("oldest", Eviction::Oldest),
        ("worst_cost", Eviction::WorstCost),
        ("local_worst8", Eviction::LocalWorst { k: 8 }),
        ("cell1", Eviction::Cell { width: 1.0 }),
    ];
    let mut storage = Some(storage);
    for (name, eviction) in policies {
        let Some(st) = storage.take() else { return };
        let Ok(config) = Config::new(&[0.5f32; DS], 0.5) else {
            return;
        };
        let Ok(mut learner) = Crkr::new(st, DIMS, config.with_eviction(eviction)) else {
            return;
        };
        let mut rng = Rng::new(7);
        let mut s = [0.0f32; DS];
        let mut g = [0.0f32; DG];
        while learner.len() < CAP {
            s.iter_mut().for_each(|v| *v = rng.uniform(0.0, 1.0));
            g.iter_mut().for_each(|v| *v = rng.uniform(-1.0, 1.0));
            let cost = rng.uniform(0.1f32, 1.1);
            if learner.insert(&s, &g, cost).is_err() {
                hprintln!("diag episode policy={} error=fill", name);
                return;
            }
        }
        s.iter_mut().for_each(|v| *v = rng.uniform(0.0, 1.0));
        let t0 = cycles::now();
        let sampled = learner.sample(&s, &mut rng, &mut g);
        let t1 = cycles::now();
        // A cheap cost, so that every policy accepts it (the worst case: evict and append).
        let inserted = learner.insert(&s, &g, 0.05);
        let t2 = cycles::now();
        let mut z = 0.0f32;
        for _ in 0..DG {
            z += rng.gaussian::<f32>();
        }
        let t3 = cycles::now();
        core::hint::black_box(z);
        // The insert again, in its parts (a copy of the learner state is not needed: undo by
        // re-inserting is not exact, so measure on the state after the insert above).
        s.iter_mut().for_each(|v| *v = rng.uniform(0.0, 1.0));
        let t4 = cycles::now();
        let choice = learner.eviction_choice(&s, 0.05);
        let t5 = cycles::now();
        let index = choice.map(|c| c.index).unwrap_or(0);
        let removed = learner.remove(index);
        let t6 = cycles::now();
        let pushed = learner.push(&s, &g, 0.05);
        let t7 = cycles::now();
        let mut mean = [0.0f32; DG];
        let predicted = learner.predict(&s, &mut mean);
        let t8 = cycles::now();
        hprintln!(
            "diag episode_parts policy={} choose_ticks={} remove_ticks={} index={} push_ticks={} predict_ticks={} ok={}",
            name,
            cycles::elapsed(t4, t5),
            cycles::elapsed(t5, t6),
            index,
            cycles::elapsed(t6, t7),
            cycles::elapsed(t7, t8),
            removed.is_ok() && pushed.is_ok() && predicted.is_ok()
        );
        hprintln!(
            "diag episode policy={} cap={} ds={} dg={} sample_ticks={} insert_ticks={} gaussian_x{}_ticks={} ok={}",
            name,
            CAP,
            DS,
            DG,
            cycles::elapsed(t0, t1),
            cycles::elapsed(t1, t2),
            DG,
            cycles::elapsed(t2, t3),
            sampled.is_ok() && inserted.is_ok()
        );
        storage = Some(learner.into_storage());
    }
}

/// The board's f32 Gaussian stream for seed 42, to compare with the host's
/// (`core/src/rng.rs`, test `f32_stream_is_pinned`): `diag gaussian_f32 seed=42 bits=...`.
fn gaussian_check() {
    let mut rng = metaprim_core::Rng::new(42);
    let b: [u32; 4] = core::array::from_fn(|_| rng.gaussian_f32().to_bits());
    hprintln!(
        "diag gaussian_f32 seed=42 bits={:#010x},{:#010x},{:#010x},{:#010x}",
        b[0],
        b[1],
        b[2],
        b[3]
    );
}

/// DMP stepping cost at the board configuration: a `Dmp<f32, 7, 25>` (fixed goal, weights from
/// a seeded stream), 1 s movement, dt = 1 ms, 1000 steps per integrator:
/// `diag dmp dof=7 bases=25 integrator=I steps=N total_ticks=T max_step_ticks=M ok=B`.
fn dmp_steps() {
    use metaprim_core::dmp::{Dmp, DmpConfig, Formulation, Integrator, MetaParams};
    use metaprim_core::rng::Rng;
    const DOF: usize = 7;
    const NB: usize = 25;
    const STEPS: u32 = 1000;
    let mut rng = Rng::new(11);
    let weights: [[f32; DOF]; NB] =
        core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(-50.0, 50.0)));
    let Ok(dmp) =
        Dmp::<f32, DOF, NB>::from_weights(DmpConfig::new(Formulation::FixedGoal), weights)
    else {
        hprintln!("diag dmp error=config");
        return;
    };
    let start: [f32; DOF] = core::array::from_fn(|d| 0.1 * d as f32);
    let goal: [f32; DOF] = core::array::from_fn(|d| 1.0 - 0.2 * d as f32);
    for (name, integrator) in [("euler", Integrator::Euler), ("rk4", Integrator::Rk4)] {
        let Ok(mut st) = dmp.begin(&MetaParams::new(start, goal, 1.0)) else {
            hprintln!("diag dmp error=begin");
            return;
        };
        let (mut total, mut max, mut ok) = (0u32, 0u32, true);
        for _ in 0..STEPS {
            let t0 = cycles::now();
            let r = dmp.step(&mut st, 1e-3, integrator);
            let dt = cycles::elapsed(t0, cycles::now());
            ok &= r.is_ok();
            total += dt;
            max = max.max(dt);
        }
        core::hint::black_box(&st);
        hprintln!(
            "diag dmp dof={} bases={} integrator={} steps={} total_ticks={} max_step_ticks={} ok={} q0={}",
            DOF,
            NB,
            name,
            STEPS,
            total,
            max,
            ok,
            st.position()[0]
        );
    }
}

/// The throw game's strategy level at f32 (paper sec. 3.4.2): building the order-16
/// Gauss–Hermite rule (f64 inside, once), one transition matrix (3 behaviours x 4 outcomes,
/// meta dimension 2, 16² points per behaviour) and one policy iteration on the score MDP:
/// `diag strategy order=16 rule_ticks=R transition_ticks=T policy_ticks=P p00=.. first=B ok=B`.
fn strategy_cost() {
    use metaprim_core::strategy::{mdp, quadrature::GaussRule, transition};
    let t0 = cycles::now();
    let rule = GaussRule::<f32>::hermite(16);
    let rule_ticks = cycles::elapsed(t0, cycles::now());
    let Ok(rule) = rule else {
        hprintln!("diag strategy error=rule");
        return;
    };
    // Policies like the game's mid-learning ones: (vx, vz) means in m/s, variances in (m/s)².
    let means = core::hint::black_box([3.6f32, 2.2, 4.4, 2.7, 5.0, 3.2]);
    let vars = core::hint::black_box([0.09f32, 0.12, 0.2]);
    let miss = core::hint::black_box([0.2f32, 0.3, 0.4]);
    let t0 = cycles::now();
    let p = transition::transition_matrix(&means, &vars, &miss, 2, &rule);
    let transition_ticks = cycles::elapsed(t0, cycles::now());
    let Ok(p) = p else {
        hprintln!("diag strategy error=transition");
        return;
    };
    let t0 = cycles::now();
    let pol = mdp::policy_iteration(&p, 1.0f32);
    let policy_ticks = cycles::elapsed(t0, cycles::now());
    let first = pol
        .ok()
        .and_then(|pl| pl.behaviour(0))
        .map_or(9, |b| b.index());
    hprintln!(
        "diag strategy order=16 rule_ticks={} transition_ticks={} policy_ticks={} p00={} first={} ok={}",
        rule_ticks,
        transition_ticks,
        policy_ticks,
        p.hit(0, 0),
        first,
        first < 4
    );
}

fn unreachable() -> ! {
    panic!()
}

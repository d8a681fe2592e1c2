//! The real-time image (`metaprim-firmware-rt`, QEMU's `mps2-an386`, RTIC 2): a timer interrupt
//! steps a 7-DoF DMP at the control rate while thread mode serves the learner over UART0.
//!
//! - **Control** (`control`, bound to SysTick, priority 1): one `metaprim_firmware::realtime::Episodes::tick` per period,
//!   an Euler step of the 7-DoF, 25-basis DMP (paper eq. 1-3; the moving goal of eq. 7-8 for
//!   15 meta-parameters), and between episodes the hand-over of the next meta-parameters,
//!   taken from the shared `next` slot. It times itself with SysTick: the ticks from its
//!   release (the counter's wrap) to its start and to its end, and whether the counter wrapped
//!   again before it ended (COUNTFLAG): that is a *missed deadline*.
//! - **Thread mode** (`idle`): the board loop (`metaprim_firmware::serve`) with the same handler
//!   as the serving images, over a `realtime::Tap` that turns each `Sampled` reply (a CrKR draw) into
//!   the next episode's meta-parameters, written into `next` under the RTIC lock (priority
//!   ceiling: BASEPRI masks the control interrupt for the copy of one `MetaParams`, nothing
//!   else). A CrKR update (`Report` at a full buffer) runs unlocked, so it never delays a step.
//!   On each `Stats` reply it prints the control counters over semihosting:
//!   `rt steps=.. missed=.. episodes=.. swaps=.. refused=.. errors=.. worst_start_ticks=..
//!   worst_end_ticks=.. period_ticks=..`.
//!
//! Timing: the period is `PERIOD_TICKS` (4 200) SysTick ticks of the mps2-an386's 25 MHz clock. Under
//! `qemu-system-arm -icount shift=0,sleep=off` one instruction is 1 ns of virtual time (and a
//! sleeping CPU skips to the next timer event, so the host's clock never leaks in), so a tick is 40
//! instructions and a period 168 000 instructions: 1 ms on a 168 MHz Cortex-M4 (an STM32F405)
//! at one instruction per cycle. The boot prints the calibration (`rt calib iterations=N
//! ticks=T`, a loop of 2N + 1 instructions). Semihosting output: a QEMU or debugger image only.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
#[allow(dead_code)] // the serving images' `link` is not used here
#[path = "../board/mod.rs"]
mod board;
#[cfg(target_os = "none")]
#[path = "../image/cycles.rs"]
#[allow(dead_code)]
mod cycles;
#[cfg(target_os = "none")]
#[allow(dead_code)] // `run` is the serving images' entry, not this one's
#[path = "../image/mod.rs"]
mod image;

#[cfg(target_os = "none")]
use cortex_m_rt as _; // the reset handler, vector table and default handlers (RTIC brings `main`)
#[cfg(target_os = "none")]
use metaprim_firmware::realtime::{Episodes, NextEpisode, Tap};

/// Control period in SysTick ticks: 168 µs of the 25 MHz clock = 168 000 instructions under
/// `-icount shift=0` = 1 ms at an assumed 168 MHz (see the crate docs).
#[cfg(target_os = "none")]
pub const PERIOD_TICKS: u32 = 4200;
/// The DMP's step: the control period at the assumed clock, 1 ms.
#[cfg(target_os = "none")]
pub const DT_S: f32 = 1e-3;

/// What RTIC needs of a device crate for this image: the NVIC's priority bits (the AN386's
/// Cortex-M4 implements 3) and the interrupt numbers (none is bound; SysTick is an exception).
#[cfg(target_os = "none")]
pub mod device {
    /// Priority bits of the mps2-an386's NVIC.
    pub const NVIC_PRIO_BITS: u8 = 3;
    pub use crate::board::Irq as Interrupt;
}

/// The control context's timing, written by `control` only and read by thread mode.
#[cfg(target_os = "none")]
mod timing {
    use core::sync::atomic::{AtomicU32, Ordering::Relaxed};

    pub static MISSED: AtomicU32 = AtomicU32::new(0);
    pub static ERRORS: AtomicU32 = AtomicU32::new(0);
    pub static WORST_START: AtomicU32 = AtomicU32::new(0);
    pub static WORST_END: AtomicU32 = AtomicU32::new(0);

    /// Records one step: ticks from its release to its start and to its end, whether the
    /// counter wrapped again before its end, and whether the DMP step failed.
    pub fn record(start: u32, end: u32, wrapped: bool, failed: bool) {
        if wrapped {
            MISSED.fetch_add(1, Relaxed);
        }
        if failed {
            ERRORS.fetch_add(1, Relaxed);
        }
        WORST_START.fetch_max(start, Relaxed);
        WORST_END.fetch_max(end, Relaxed);
    }
}

#[cfg(target_os = "none")]
#[rtic::app(device = crate::device, peripherals = false)]
mod app {
    use core::sync::atomic::{AtomicU32, Ordering::Relaxed};

    use cortex_m::peripheral::{syst::SystClkSource, SYST};
    use cortex_m_semihosting::hprintln;
    use metaprim_core::protocol::Response;
    use metaprim_core::Rng;
    use metaprim_firmware::handler::{DMP_BASES, DMP_DOFS};
    use metaprim_firmware::realtime::next_episode;

    use super::{board, cycles, image, timing, Episodes, NextEpisode, Tap, DT_S, PERIOD_TICKS};

    /// Counters of the control context, published for thread mode after each step.
    static STEPS: AtomicU32 = AtomicU32::new(0);
    static EPISODES: AtomicU32 = AtomicU32::new(0);
    static SWAPS: AtomicU32 = AtomicU32::new(0);
    static REFUSED: AtomicU32 = AtomicU32::new(0);

    #[shared]
    struct Shared {
        /// The next episode's meta-parameters (thread mode writes, `control` takes).
        next: Option<NextEpisode>,
    }

    #[local]
    struct Local {
        episodes: Episodes,
        start: [f32; DMP_DOFS],
        goal: [f32; DMP_DOFS],
    }

    /// The shape of the image's DMP: weights from a seeded stream (as the `diag` image's DMP
    /// benchmark), start 0.1·d and goal 1 − 0.2·d for DoF d, 0.5 s.
    fn shape() -> (
        [[f32; DMP_DOFS]; DMP_BASES],
        [f32; DMP_DOFS],
        [f32; DMP_DOFS],
    ) {
        let mut rng = Rng::new(11);
        let weights = core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform(-50.0, 50.0)));
        let start = core::array::from_fn(|d| 0.1 * d as f32);
        let goal = core::array::from_fn(|d| 1.0 - 0.2 * d as f32);
        (weights, start, goal)
    }

    #[init]
    fn init(cx: init::Context) -> (Shared, Local) {
        let mut syst: SYST = cx.core.SYST;
        // Calibration first, with SysTick free-running (interrupts are off during init).
        cycles::start(&mut syst);
        const N: u32 = 1_000_000;
        let ticks = cycles::calibrate(N);
        hprintln!("rt calib iterations={} ticks={}", N, ticks);
        let (weights, start, goal) = shape();
        // The first episode: the shape's goal, at rest, in 0.5 s (moving-goal layout).
        let mut first = [0.0f32; 2 * DMP_DOFS + 1];
        first.iter_mut().zip(&goal).for_each(|(o, &g)| *o = g);
        if let Some(t) = first.last_mut() {
            *t = 0.5;
        }
        let Some(first) = next_episode(&first, start, goal) else {
            image::halt()
        };
        let Ok(episodes) = Episodes::new(weights, first, DT_S) else {
            image::halt()
        };
        // The control period: the exception fires at every wrap.
        syst.disable_counter();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(PERIOD_TICKS - 1);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        (
            Shared { next: None },
            Local {
                episodes,
                start,
                goal,
            },
        )
    }

    /// Thread mode: serve the learner; every CrKR draw becomes the next episode.
    #[idle(shared = [next], local = [start, goal])]
    fn idle(cx: idle::Context) -> ! {
        let (start, goal) = (*cx.local.start, *cx.local.goal);
        let mut next = cx.shared.next;
        let link = Tap::new(board::link_polled(), |reply: &Response| {
            match reply {
            Response::Sampled { meta, .. } => {
                if let Some(n) = next_episode(meta, start, goal) {
                    next.lock(|slot| *slot = Some(n));
                }
            }
            Response::Stats(_) => hprintln!(
                "rt steps={} missed={} episodes={} swaps={} refused={} errors={} worst_start_ticks={} worst_end_ticks={} period_ticks={}",
                STEPS.load(Relaxed),
                timing::MISSED.load(Relaxed),
                EPISODES.load(Relaxed),
                SWAPS.load(Relaxed),
                REFUSED.load(Relaxed),
                timing::ERRORS.load(Relaxed),
                timing::WORST_START.load(Relaxed),
                timing::WORST_END.load(Relaxed),
                PERIOD_TICKS
            ),
            _ => {}
        }
        });
        let _ = metaprim_firmware::serve(link, image::handler());
        image::halt()
    }

    /// One control period (see the crate docs).
    #[task(binds = SysTick, priority = 1, shared = [next], local = [episodes])]
    fn control(mut cx: control::Context) {
        // Ticks since the release: SysTick pends its exception as the counter reaches 0 and
        // reloads PERIOD_TICKS - 1 on the next tick, so a counter value c is (PERIOD - c) mod
        // PERIOD ticks after the release.
        let since = |c: u32| (PERIOD_TICKS - c) % PERIOD_TICKS;
        let start = since(SYST::get_current());
        // Reading CSR clears COUNTFLAG, which the wrap that released this step set.
        // SAFETY: a read of SysTick's control register; nothing else reads it.
        let _ = unsafe { (*SYST::PTR).csr.read() };
        let episodes = cx.local.episodes;
        let r = episodes.tick(|| cx.shared.next.lock(|slot| slot.take()));
        let end = since(SYST::get_current());
        // SAFETY: as above. COUNTFLAG set now: the counter wrapped again before this step ended.
        let wrapped = unsafe { (*SYST::PTR).csr.read() } & (1 << 16) != 0;
        timing::record(start, end, wrapped, r.is_err());
        let c = episodes.counters();
        STEPS.store(c.steps, Relaxed);
        EPISODES.store(c.episodes, Relaxed);
        SWAPS.store(c.swaps, Relaxed);
        REFUSED.store(c.refused, Relaxed);
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    println!("metaprim-firmware-rt: build for thumbv7em-none-eabihf to get the real-time image");
}

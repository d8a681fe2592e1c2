//! The firmware image: a Cortex-M4F (`thumbv7em-none-eabihf`) program for QEMU's `mps2-an386`
//! that serves the metaprim protocol over UART0.
//!
//! Boot: cortex-m-rt's reset handler paints the stack, copies `.data`, zeroes `.bss` and turns
//! the FPU on (CPACR, done for every `-eabihf` target) before [`main`]. Then the image brings up
//! the link ([`board::link`]), announces itself (frames sent before the host listens are lost, so
//! the host waits for this one), and serves requests forever, asleep (`wfi`) between bytes.
//!
//! On a host target this file is a stub `main`, so that the firmware stays an ordinary workspace
//! member (`cargo build --workspace`, `cargo test --workspace`).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod board;
#[cfg(all(target_os = "none", feature = "diag"))]
mod diag;

#[cfg(target_os = "none")]
mod image {
    use core::mem::MaybeUninit;

    use cortex_m_semihosting::debug;
    use embedded_io::{Read, Write};

    use crate::board;

    use metaprim_core::dmp::{Dmp, DmpConfig, DmpState, Formulation, Integrator, MetaParams};
    use metaprim_firmware::Handler;

    /// Board configuration (issue 5): capacity 128 samples, states up to 6 dims, meta-parameters
    /// up to 15 (table tennis needs 15).
    const CAPACITY: usize = 128;
    const MAX_STATE_DIM: usize = 6;
    const MAX_META_DIM: usize = 15;
    /// The board's own random seed (the host usually passes its random source per request).
    const SEED: u64 = 0x6d65_7461_7072_696d;

    /// The learner's storage: 4·(cap(cap+1)/2 + cap·(ds + 2·dg + 3)) bytes = 52 992 bytes here.
    const WORDS: usize = Handler::storage_len(CAPACITY, MAX_STATE_DIM, MAX_META_DIM);
    static mut STORAGE: [f32; WORDS] = [0.0; WORDS];

    /// Read chunk: the UART holds one byte at a time, so a small chunk loses nothing.
    const CHUNK: usize = 64;

    /// The movement primitive of the board configuration (issue 5): 7 DoF, 25 bases per DoF.
    const DMP_DOFS: usize = 7;
    const DMP_BASES: usize = 25;
    type BoardDmp = Dmp<f32, DMP_DOFS, DMP_BASES>;
    type BoardDmpState = DmpState<f32, DMP_DOFS>;

    /// The DMP and one running movement, reserved here while the request handler holds none
    /// (`dmp_dofs = 0` in its capabilities), so that the image's memory budget counts them:
    /// 1 488 bytes in `.uninit` (`size -A`). Remove once the handler owns its DMP.
    #[used]
    #[link_section = ".uninit.metaprim.DMP"]
    static mut DMP: MaybeUninit<(BoardDmp, BoardDmpState)> = MaybeUninit::uninit();

    /// Boot self-test of the reserved DMP: builds it (zero shape weights), starts a movement and
    /// takes one Euler and one RK4 step of 1 ms; false if anything fails or is not finite. This
    /// also links the stepping code, so flash counts it too.
    fn dmp_self_test() -> bool {
        let Ok(dmp) = BoardDmp::from_weights(
            DmpConfig::new(Formulation::FixedGoal),
            [[0.0; DMP_DOFS]; DMP_BASES],
        ) else {
            return false;
        };
        let Ok(mut st) = dmp.begin(&MetaParams::new([0.0; DMP_DOFS], [0.5; DMP_DOFS], 1.0)) else {
            return false;
        };
        let ok = dmp.step(&mut st, 1e-3, Integrator::Euler).is_ok()
            && dmp.step(&mut st, 1e-3, Integrator::Rk4).is_ok()
            && st.position().iter().all(|q| q.is_finite());
        // SAFETY: called once from `main` before anything else names DMP.
        // A volatile write: nothing reads DMP yet, and it must not be optimised away.
        unsafe {
            core::ptr::write_volatile(
                core::ptr::addr_of_mut!(DMP).cast::<(BoardDmp, BoardDmpState)>(),
                (dmp, st),
            )
        };
        ok
    }

    #[cortex_m_rt::entry]
    fn main() -> ! {
        let mut link = board::link();
        #[cfg(feature = "diag")]
        let mut diag = crate::diag::Diag::new();
        if !dmp_self_test() {
            halt()
        }
        // SAFETY: `main` runs once and is the only code that names STORAGE.
        let storage: &'static mut [f32] = unsafe { &mut *core::ptr::addr_of_mut!(STORAGE) };
        // The handler (a few KB: frame buffers, reply cache) lives in a static too.
        let Some(handler) = cortex_m::singleton!(: Option<Handler<'static>> =
            Handler::new(storage, CAPACITY, MAX_STATE_DIM, MAX_META_DIM, SEED).ok())
        else {
            halt()
        };
        let Some(handler) = handler.as_mut() else {
            halt()
        };
        handler.announce(&mut |b| {
            let _ = link.write_all(b);
        });
        let mut buf = [0u8; CHUNK];
        loop {
            let n = match link.read(&mut buf) {
                Ok(n) => n,
                Err(e) => match e {},
            };
            #[cfg(feature = "diag")]
            let t0 = board::cycles::now();
            #[cfg(feature = "diag")]
            let mut replied = false;
            handler.receive(&buf[..n], &mut |b| {
                #[cfg(feature = "diag")]
                {
                    replied = true;
                }
                let _ = link.write_all(b);
            });
            #[cfg(feature = "diag")]
            if replied {
                diag.report(n, t0);
            }
        }
    }

    /// The configuration above is fixed and valid; should it ever not be, stop.
    fn halt() -> ! {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }

    /// A panic is a firmware bug (the request handler never panics on input): stop the emulator
    /// with a failure code so a test sees it. No message formatting, to keep the image small. On a
    /// board without a debugger the semihosting call faults and the core halts in `HardFault`.
    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    println!("metaprim-firmware: build for thumbv7em-none-eabihf to get the board image");
}

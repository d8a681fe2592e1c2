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

#[cfg(target_os = "none")]
mod image {
    use cortex_m_semihosting::debug;
    use embedded_io::{Read, Write};

    use crate::board;

    /// Sent once after boot until the protocol's announce frame replaces it: COBS-framed, so the
    /// host's frame reader sees one frame.
    const BOOT_ANNOUNCE: &[u8] = b"metaprim-fw\0";

    /// Read chunk: the UART holds one byte at a time, so a small chunk loses nothing.
    const CHUNK: usize = 64;

    #[cortex_m_rt::entry]
    fn main() -> ! {
        let mut link = board::link();
        #[cfg(feature = "diag")]
        let mut diag = diag::Diag::new();
        let _ = link.write_all(BOOT_ANNOUNCE);
        let mut buf = [0u8; CHUNK];
        loop {
            let n = match link.read(&mut buf) {
                Ok(n) => n,
                Err(e) => match e {},
            };
            #[cfg(feature = "diag")]
            let t0 = board::cycles::now();
            let _ = link.write_all(&buf[..n]);
            #[cfg(feature = "diag")]
            diag.report(n, t0);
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

    /// Measurement printouts over semihosting (feature `diag`; QEMU only).
    #[cfg(feature = "diag")]
    mod diag {
        use cortex_m_semihosting::hprintln;

        use crate::board::{cycles, stack};

        /// SysTick and the counters of the measurement run.
        pub struct Diag {
            requests: u32,
        }

        impl Diag {
            /// Starts SysTick and prints the tick calibration: `diag calib iterations=N ticks=T`
            /// for a loop of `2N + 1` instructions.
            pub fn new() -> Self {
                let mut p = cortex_m::Peripherals::take().unwrap_or_else(|| unreachable());
                cycles::start(&mut p.SYST);
                const N: u32 = 1_000_000;
                let ticks = cycles::calibrate(N);
                hprintln!("diag calib iterations={} ticks={}", N, ticks);
                sqrt_check();
                Self { requests: 0 }
            }

            /// Prints the work since `t0`: `diag req=K bytes=B ticks=T stack_peak=S`.
            pub fn report(&mut self, bytes: usize, t0: u32) {
                let ticks = cycles::elapsed(t0, cycles::now());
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

        fn unreachable() -> ! {
            panic!()
        }
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    println!("metaprim-firmware: build for thumbv7em-none-eabihf to get the board image");
}

//! The no-std guard: a `#![no_std] #![no_main]` binary for the *host* target that links
//! `metaprim-core` and calls into it. Linking fails with a duplicate `panic_impl` if any dependency
//! pulls in `std`, and with "no global memory allocator" if one needs `alloc`.
//!
//! Build it with
//! `cargo build -p metaprim-core --features nostd-guard --bin nostd-guard --profile guard`
//! (`.ci/run` does). It only has to link; it is never run.
#![no_std]
#![no_main]

use metaprim_core::guard_entry;

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// The prebuilt libcore refers to this symbol even with `panic = "abort"`.
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

/// Entry point for the linker; exercises the core so that nothing is optimised away.
#[no_mangle]
pub extern "C" fn main(argc: i32, _argv: *const *const u8) -> i32 {
    guard_entry(argc as u32) as i32
}

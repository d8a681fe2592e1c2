//! Link flags for the no-std guard binary only (see `guard/main.rs`): no C runtime start files,
//! but libc for `memcpy`/`memset`, which the prebuilt libcore calls.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if os != "none" {
        println!("cargo:rustc-link-arg-bin=nostd-guard=-nostartfiles");
        println!("cargo:rustc-link-arg-bin=nostd-guard=-lc");
    }
}

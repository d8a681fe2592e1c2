//! Adds the boards' linker scripts, only when building the bare-metal images
//! (`CARGO_CFG_TARGET_OS == "none"`), so that host builds of the crate stay ordinary. Each image
//! gets its own memory map: cortex-m-rt's `link.x` includes `memory.x` from the linker search
//! path, so each binary's `memory.x` sits in a directory of its own, passed to that binary only.
use std::{env, fs, path::PathBuf};

/// (binary, its memory map in this directory, the map of its `diag` measurement image). The
/// netduino image's map is the project's budget; its `diag` image (semihosting formatting and
/// the boot benchmarks' code) gets the chip's whole memory instead.
const IMAGES: [(&str, &str, &str); 3] = [
    ("metaprim-firmware", "memory.x", "memory.x"),
    ("metaprim-firmware-rt", "memory.x", "memory.x"),
    (
        "metaprim-firmware-netduino",
        "memory-netduino.x",
        "memory-netduino-full.x",
    ),
];

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    for (_, map, diag_map) in IMAGES {
        println!("cargo:rerun-if-changed={map}");
        println!("cargo:rerun-if-changed={diag_map}");
    }
    if env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("none") {
        return;
    }
    let diag = env::var_os("CARGO_FEATURE_DIAG").is_some();
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    for (bin, map, diag_map) in IMAGES {
        let map = if diag { diag_map } else { map };
        let dir = out.join(bin);
        fs::create_dir_all(&dir).expect("create the memory map's directory in OUT_DIR");
        fs::copy(map, dir.join("memory.x")).expect("copy the memory map into OUT_DIR");
        println!("cargo:rustc-link-arg-bin={bin}=-L{}", dir.display());
        println!("cargo:rustc-link-arg-bin={bin}=-Tlink.x");
    }
}

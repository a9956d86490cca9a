//! The shared library without debug information: an FMU's binary needs none,
//! and the release profile's line tables (`debug = 1`, for profiles of the
//! simulator) would make it 18 MB instead of a few (the `flexarm` binary embeds
//! it, and every FMU carries it). Only the cdylib's link is changed: the rlib
//! and the rest of the workspace keep their debug information.

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo::rustc-cdylib-link-arg=-Wl,--strip-debug");
    }
}

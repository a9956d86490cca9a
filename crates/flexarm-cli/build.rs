//! Embeds the FMI units' shared library in the `flexarm` binary, so that
//! `flexarm fmu` works wherever the binary is, `cargo install` included (which
//! installs the binary alone).
//!
//! flexarm-fmi is a dependency of this crate with the crate types `cdylib` and
//! `rlib`: cargo compiles both in one rustc invocation, so by the time this
//! crate is compiled `libflexarm_fmi.so` sits beside the rlib in the profile's
//! `deps/` folder, built with the same profile and sources (no second build of
//! the core: the cost is one link of the shared library). This script tells the
//! compiler where, from cargo's layout (`OUT_DIR` is
//! `<target>/<profile>/build/<pkg>-<hash>/out`); where that layout is not found
//! (a cargo that lays out its build differently, a target other than Linux), the
//! binary is built without the library and `flexarm fmu` looks for it at run
//! time instead (FLEXARM_FMI_LIBRARY, or beside the binary: src/cmd/fmu.rs).

use std::env;
use std::path::PathBuf;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(flexarm_fmi_embedded)");
    println!("cargo::rerun-if-changed=build.rs");
    let linux = env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux");
    let Some(out) = env::var_os("OUT_DIR").map(PathBuf::from) else { return };
    let Some(profile_dir) = out.ancestors().nth(3) else { return };
    let deps = profile_dir.join("deps");
    if linux && deps.is_dir() && out.ancestors().nth(2).is_some_and(|b| b.ends_with("build")) {
        println!("cargo::rustc-cfg=flexarm_fmi_embedded");
        println!("cargo::rustc-env=FLEXARM_FMI_EMBEDDED={}", deps.join("libflexarm_fmi.so").display());
    } else {
        println!("cargo::warning=flexarm fmu: the FMI library is not embedded (no cargo deps/ folder at {}); it is looked for at run time", deps.display());
    }
}

//! include/flexarm.h is what cbindgen makes of the crate's source: the test
//! regenerates it and fails when the checked-in header differs.

use std::path::Path;

#[test]
fn the_checked_in_header_is_cbindgens_output() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen parses the crate");
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    let fresh = String::from_utf8(fresh).expect("UTF-8 header");
    let path = dir.join("include/flexarm.h");
    if std::env::var_os("FLEXARM_UPDATE_HEADER").is_some() {
        std::fs::write(&path, &fresh).expect("write include/flexarm.h");
        return;
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == fresh,
        "crates/flexarm-ffi/include/flexarm.h is stale (the crate's interface changed): refresh it with\n    \
         FLEXARM_UPDATE_HEADER=1 cargo test -p flexarm-ffi --test header\nand commit it. The first differing line:\n{}",
        first_difference(&checked_in, &fresh)
    );
}

fn first_difference(a: &str, b: &str) -> String {
    let (mut la, mut lb) = (a.lines(), b.lines());
    for n in 1.. {
        match (la.next(), lb.next()) {
            (None, None) => break,
            (x, y) if x != y => return format!("line {n}: checked in {x:?}, generated {y:?}"),
            _ => {}
        }
    }
    "(none: they differ in line endings)".into()
}

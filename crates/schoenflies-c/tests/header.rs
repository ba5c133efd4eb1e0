//! The checked-in header `include/schoenflies.h` is what cbindgen generates from the crate
//! now. Stale: this test fails; `SF_BLESS=1 cargo test -p schoenflies-c --release --test
//! header` rewrites it.

use std::path::PathBuf;

#[test]
fn header_is_up_to_date() {
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let header = crate_dir.join("../../include/schoenflies.h");
    let config =
        cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(&crate_dir)
        .with_config(config)
        .with_after_include(
            "\n/* Opaque handles. */\n\
             typedef struct SfRobot SfRobot;\n\
             typedef struct SfController SfController;\n\
             typedef struct SfPlant SfPlant;",
        )
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut generated);
    let generated = String::from_utf8(generated).expect("UTF-8 header");
    if std::env::var_os("SF_BLESS").is_some() {
        std::fs::write(&header, &generated).expect("write include/schoenflies.h");
        return;
    }
    let current = std::fs::read_to_string(&header).unwrap_or_default();
    if current != generated {
        let line = current
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .map_or(
                current.lines().count().min(generated.lines().count()),
                |i| i,
            )
            + 1;
        panic!(
            "include/schoenflies.h is stale (first difference at line {line}): regenerate it with \
             `SF_BLESS=1 cargo test -p schoenflies-c --release --test header` and commit it"
        );
    }
}

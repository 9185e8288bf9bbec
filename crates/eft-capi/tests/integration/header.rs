//! `include/eft.h` is what cbindgen generates from the sources now: an ABI change without
//! the header fails here. `EFT_BLESS_HEADER=1 cargo test -p eft-capi --test header` writes
//! the generated header instead.

use std::path::Path;

#[test]
fn header_matches_the_sources() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    // The crate root, whose `mod` items cbindgen follows: no `cargo metadata` inside the
    // test run.
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/lib.rs"))
        .generate()
        .expect("cbindgen generates the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let path = dir.join("include/eft.h");
    if std::env::var_os("EFT_BLESS_HEADER").is_some() {
        std::fs::write(&path, &generated).expect("write include/eft.h");
        return;
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    if committed != generated {
        let (old, new) = (
            String::from_utf8_lossy(&committed),
            String::from_utf8_lossy(&generated),
        );
        panic!(
            "include/eft.h differs from what the sources generate; after checking the ABI \
             change, regenerate it with\n    EFT_BLESS_HEADER=1 cargo test -p eft-capi --test header\n\n{}",
            line_diff(&old, &new)
        );
    }
}

/// The lines only in `old` (`-`) and only in `new` (`+`), in order: a longest-common-
/// subsequence diff, enough for a header of a few hundred lines.
fn line_diff(old: &str, new: &str) -> String {
    let (a, b): (Vec<&str>, Vec<&str>) = (old.lines().collect(), new.lines().collect());
    let mut lcs = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for i in (0..a.len()).rev() {
        for j in (0..b.len()).rev() {
            lcs[i][j] = if a[i] == b[j] {
                lcs[i + 1][j + 1] + 1
            } else {
                lcs[i + 1][j].max(lcs[i][j + 1])
            };
        }
    }
    let (mut i, mut j, mut out) = (0, 0, String::new());
    while i < a.len() || j < b.len() {
        if i < a.len() && j < b.len() && a[i] == b[j] {
            (i, j) = (i + 1, j + 1);
        } else if j < b.len() && (i == a.len() || lcs[i][j + 1] >= lcs[i + 1][j]) {
            out.push_str(&format!("+ {}\n", b[j]));
            j += 1;
        } else {
            out.push_str(&format!("- {}\n", a[i]));
            i += 1;
        }
    }
    out
}

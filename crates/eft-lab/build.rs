//! Empty: eft-lab's `[build-dependencies]` exist only to unify syn's features between the
//! `eft` binary's build and the wheel's (Cargo.toml, memchr).

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
}

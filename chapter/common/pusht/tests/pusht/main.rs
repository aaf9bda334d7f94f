//! Integration tests of the `pusht` crate: one test binary, a module per feature.
//!
//! `cargo test -p pusht` runs them all; the 500-seed sweeps are `#[ignore]`d:
//! `cargo test -p pusht --release -- --ignored`.

mod determinism;
mod env;
mod expert;
mod svg;

//! chapterkit's integration tests: one binary, a module per feature. Every test copies a
//! fixture tree from `tests/fixtures/` into a temporary directory and runs the real
//! binaries (`check_prose_code_drift`, `xtask`) on it.

mod support;

mod cli;
mod gate;
mod page;
mod paths;
mod properties;
mod render;

//! chapterkit's integration tests: one binary, a module per feature. Every test copies a
//! fixture tree from `tests/fixtures/` (or the real chapter) into a temporary directory
//! and runs the real binaries (`check_prose_code_drift`, `xtask`) on it.

mod support;

mod authoring;
mod cli;
mod coderefs;
mod compiled;
mod course;
mod gate;
mod installed;
mod layers;
mod measure;
mod measured;
mod near_miss;
mod page;
mod parsing;
mod paths;
mod properties;
mod pymeasure;
mod quickstart;
mod render;
mod rules;
mod shard;
mod site;

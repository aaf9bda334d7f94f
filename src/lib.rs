//! chapterkit: renders course chapters from their prose and the real code regions of
//! their artifacts, measures their artifacts, and checks that shown code, prose, measured
//! numbers and lock never drift apart.
//!
//! The modules are layers in the order the data flows, from the files to the page; each
//! imports only the layers below it (`tests/testsuite/layers.rs` holds them to it):
//!
//! 1. the ground floor: [`diagnostics`] (the findings every layer reports), [`atomic`]
//!    (files written whole or not at all), [`located`] (positions in a text, and an error
//!    at a line), [`nesting`] (bounded parsing depth), [`paths`] (paths as the course
//!    writes them) and [`cores`] (work spread over the cores in input order);
//! 2. [`tree`]: the course as files (chapters, course file, regions, symbols,
//!    fingerprints);
//! 3. [`measurement`]: what a build reads, its code fingerprint, the measured records, the
//!    ledger, demos, and `measure` itself;
//! 4. [`prose`]: the prose document, its data bindings, what its templates may call, and
//!    what it types and names;
//! 5. [`model`]: one chapter read once (a snapshot of what it shows) and its lock;
//! 6. side by side, importing neither the other: [`checks`] (what the gate finds in a
//!    chapter) and [`page`] (the page built from a chapter, the course as a site);
//! 7. [`cli`]: the commands the two binaries run.

pub mod atomic;
pub mod cores;
pub mod diagnostics;
pub mod located;
pub mod nesting;
pub mod paths;

pub mod tree;

pub mod measurement;

pub mod prose;

pub mod model;

pub mod checks;
pub mod page;

pub mod cli;

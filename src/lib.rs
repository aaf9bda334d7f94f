//! chapterkit: renders course chapters from their prose and the real code regions of
//! their artifacts, measures their artifacts, and checks that shown code, prose, measured
//! numbers and lock never drift apart.
//!
//! The folders follow the data flow, from the files to the page:
//!
//! - [`tree`]: the chapters as files (meta, regions, symbols, fingerprints, lock);
//! - [`measurement`]: what a build reads, its code fingerprint, the measured records,
//!   the ledger, and `measure` itself;
//! - [`prose`]: the prose document, its data bindings and shortcodes, and the checks of
//!   its numbers and code references;
//! - [`gate`]: one snapshot per chapter, the checks, the course's rules and the findings;
//! - [`page`]: the page's data, markup, charts and rendering, the site and `serve`.
//!
//! Beside them: [`atomic`] (files written whole or not at all), [`located`] (an error at a line), [`nesting`] (bounded parsing depth),
//! [`cores`] (work spread over the cores in input order) and [`cli`] (what the two
//! binaries share).

pub mod atomic;
pub mod cli;
pub mod cores;
pub mod gate;
pub mod located;
pub mod measurement;
pub mod nesting;
pub mod page;
pub mod prose;
pub mod tree;

//! chapterkit: renders course chapters from their prose and the real code regions of
//! their artifacts, measures their artifacts, and checks that shown code, prose, measured
//! numbers and lock never drift apart.
//!
//! Modules are layered one way: [`located`] (an error at a line) → [`region`] →
//! [`fingerprint`] → [`chapter`] → [`prose`] → [`cargo`] → [`compiled`] (what a build
//! reads) → [`code`] (the code fingerprint) → [`measured`] (records) and [`ledger`]
//! (wall-clock) → [`bindings`], [`numbers`] and [`coderef`] (the prose's data, typed
//! numbers and code references) → [`snapshot`] (with [`finding`], the gate's
//! vocabulary, and [`rules`], the course's rules from [`course`], reading Python with
//! [`python`]); [`lock`], [`render`], [`check`], [`measure`] and [`shard`] (measured
//! records from many machines, merged) sit on top, and [`cli`] holds what the two
//! binaries share. Beside them: [`kept`] (files a run keeps next to its records),
//! [`demo`] (a chapter's committed WebAssembly demo and its `stale-demo` check) and
//! [`embed`] (the template functions that put a chapter's files into its page).

pub mod bindings;
pub mod cargo;
pub mod chapter;
pub mod chart;
pub mod check;
pub mod cli;
pub mod code;
pub mod coderef;
pub mod compiled;
pub mod cores;
pub mod course;
pub mod demo;
pub mod embed;
pub mod finding;
pub mod fingerprint;
pub mod kept;
pub mod ledger;
pub mod located;
pub mod lock;
pub mod markup;
pub mod measure;
pub mod measured;
pub mod nesting;
pub mod numbers;
pub mod page;
pub mod prose;
pub mod python;
pub mod region;
pub mod render;
pub mod rules;
pub mod scaffold;
pub mod serve;
pub mod shard;
pub mod shortcodes;
pub mod site;
pub mod snapshot;
pub mod toc;

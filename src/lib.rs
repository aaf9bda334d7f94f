//! chapterkit: renders course chapters from their prose and the real code regions of
//! their artifacts, and checks that shown code, prose and lock never drift apart.
//!
//! Modules are layered one way: [`region`] → [`fingerprint`] → [`chapter`] → [`prose`]
//! → [`snapshot`] (with [`finding`], the gate's vocabulary); [`lock`], [`render`] and
//! [`check`] sit on top, and [`cli`] holds what the two binaries share.

pub mod chapter;
pub mod chart;
pub mod check;
pub mod cli;
pub mod finding;
pub mod fingerprint;
pub mod lock;
pub mod page;
pub mod prose;
pub mod region;
pub mod render;
pub mod snapshot;

//! chapterkit: renders course chapters from their prose and the real code regions of
//! their artifacts, and checks that shown code, prose and lock never drift apart.
//!
//! Modules are layered one way: [`region`] → [`fingerprint`] → [`chapter`] → [`prose`]
//! → [`snapshot`]; [`lock`], [`render`] and [`check`] sit on top, and [`finding`] is
//! the gate's vocabulary.

pub mod chapter;
pub mod fingerprint;
pub mod prose;
pub mod region;

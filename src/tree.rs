//! The course as files: its chapters and course file, the named regions of their sources
//! and the symbols those define, the regions' fingerprints, the lock that records what a
//! page was rendered against, and the scaffold of a new chapter.

pub mod chapter;
pub mod course;
pub mod fingerprint;
pub mod lock;
pub mod python;
pub mod region;
pub mod scaffold;
pub mod symbols;

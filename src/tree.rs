//! The course as files: its chapters and course file, the named regions of their sources
//! and the symbols those define, the regions' fingerprints, every chapter of a tree loaded at once ([`load`]),
//! and what reading them finds wrong ([`finding`]).

pub mod chapter;
pub mod course;
pub mod finding;
pub mod fingerprint;
pub mod load;
pub mod python;
pub mod region;
pub mod symbols;

//! The drift gate: a [`snapshot`] of what each chapter shows, read once and checked as it
//! is read ([`check_records`] for the measured side, [`check_prose`] for the page's
//! side), the course's [`rules`], the [`finding`]s they report, and the walk over every
//! chapter ([`check`]).

pub mod check;
pub mod check_prose;
pub mod check_records;
pub mod finding;
pub mod rules;
pub mod snapshot;

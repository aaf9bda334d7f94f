//! One chapter, read once: a [`snapshot`] of what it shows (its files and regions, its
//! records, its prose before and after the template pass), and its [`lock`], what its page
//! was last rendered against. The checks and the page both start from here.

pub mod lock;
pub mod snapshot;

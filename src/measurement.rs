//! What was measured, and from which code: the files a build reads ([`compiled`], from the
//! cargo files [`cargo`] reads) and their fingerprint ([`code`]), the records
//! ([`measured`]) and files ([`kept`]) a run leaves, the wall-clock ledger ([`ledger`]),
//! `cargo xtask measure` itself ([`measure`]) with what a Python run reads ([`observe`])
//! and imports ([`pyimports`]) and its shards from many machines
//! ([`shard`]), a chapter's committed WebAssembly demo ([`demo`]), and what is wrong with
//! any of them ([`finding`]).

pub mod cargo;
pub mod code;
pub mod compiled;
pub mod demo;
pub mod finding;
pub mod kept;
pub mod ledger;
pub mod measure;
pub mod measured;
pub mod observe;
pub mod pyimports;
pub mod shard;

//! Shards: what one `cargo xtask measure ID --records-out DIR` run measured, written
//! outside the tree; [`merge`], which checks that a set of shards agree and then writes
//! their records and ledger rows into the tree; and [`matrix`], the shards a course needs.
//!
//! A shard directory holds a manifest and one record per seed, each byte for byte the
//! `measured/seed<N>.json` it becomes:
//!
//! ```text
//! DIR/shard.json
//! DIR/<chapter-id>/seed<N>.json
//! ```
//!
//! ```json
//! {
//!   "layout": 1,
//!   "chapter": "ch4.2-corrections",
//!   "tier": "x86_64-2core",
//!   "commit": "<git commit>",
//!   "dirty": false,
//!   "fingerprint": "<the records' provenance.code.fingerprint>",
//!   "config": "<the records' provenance.code.config>",
//!   "target": "x86_64-unknown-linux-gnu",
//!   "cores": 2,
//!   "seeds": {
//!     "0": { "wall_seconds": <seconds of the run>, "sha256": "<sha256 of the record file>" }
//!   }
//! }
//! ```
//!
//! [`merge`] writes nothing unless every rule holds:
//! - every shard is whole: its manifest reads, it lists at least one seed, each listed
//!   record is there, has the manifest's sha256, is a record of the manifest's chapter and
//!   seed with its fingerprint, configuration, commit and machine, and is exactly as the
//!   tool writes records; nothing else is in the directory;
//! - its chapter exists in the tree and is measured, and its code fingerprint is the
//!   tree's code now (with the shard's configuration);
//! - all shards are of one commit, and the shards of a chapter of one configuration;
//! - each (chapter, tier, seed) comes from one shard, and each (chapter, tier) has exactly
//!   the seeds the chapter needs ([`needed_seeds`]): its rows are whole;
//! - a tier named `<arch>-<N>core` comes only from shards measured on such a machine.
//!
//! The records in `measured/` come from one tier per chapter, its *records tier*: the one
//! asked for, else the tier of the chapter's first ledger row, else the only tier its
//! shards have. Shards of any other tier (another machine class) give their tier's
//! wall-clock row and nothing else. Then every record file is written to a temporary file,
//! all are renamed into place, and the ledger is written atomically.
//!
//! Entry points: [`write()`], [`read`], [`merge`], [`matrix`].

use crate::located::LineError;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::measurement::cargo::CodeError;
use crate::measurement::code;
use crate::measurement::ledger::{self, Ledger, Row, Status};
use crate::measurement::measured::{self, Record};
use crate::tree::chapter::Chapter;
use crate::tree::chapter::ReadError;
use crate::tree::fingerprint::Fingerprint;
use crate::tree::load;

/// The manifest's file name in a shard directory.
pub const MANIFEST_FILE: &str = "shard.json";

/// The shard layout's version.
pub const LAYOUT: u64 = 1;

/// The seeds a chapter without committed records needs.
pub const DEFAULT_SEEDS: [u64; 3] = [0, 1, 2];

/// The most jobs one GitHub Actions matrix may have.
pub const MAX_JOBS: usize = 256;

/// The largest manifest a merge reads (a real one is a few hundred bytes per seed).
pub const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// The largest record a merge reads (a real one is tens of kilobytes).
pub const MAX_RECORD_BYTES: u64 = 16 << 20;

/// A shard's manifest, `DIR/shard.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`LAYOUT`].
    pub layout: u64,
    /// The chapter id.
    pub chapter: String,
    /// The ledger tier the shard's wall times are for.
    pub tier: String,
    /// The git commit measured.
    pub commit: String,
    /// Whether the measured inputs had uncommitted changes.
    pub dirty: bool,
    /// The records' code fingerprint.
    pub fingerprint: String,
    /// The records' configuration hash.
    pub config: String,
    /// The machine's target triple.
    pub target: String,
    /// The machine's logical cores.
    pub cores: u64,
    /// Seed → its run.
    pub seeds: BTreeMap<u64, SeedEntry>,
}

/// One seed of a shard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedEntry {
    /// The run's wall-clock seconds (the record's `provenance.wall_seconds`).
    pub wall_seconds: f64,
    /// sha256 of the record file's bytes.
    pub sha256: String,
}

/// A shard as read from disk, checked whole.
#[derive(Debug, Clone, PartialEq)]
pub struct Shard {
    /// The shard directory, as given.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
    /// Seed → the record and its file's bytes.
    pub records: BTreeMap<u64, (Record, Vec<u8>)>,
}

/// What to merge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MergeOptions {
    /// The repository root.
    pub root: PathBuf,
    /// The shard directories.
    pub shards: Vec<PathBuf>,
    /// The seeds every chapter needs; `None` is [`needed_seeds`]'s default.
    pub seeds: Option<Vec<u64>>,
    /// The tier whose records go to `measured/`; `None`: see the module docs.
    pub records_tier: Option<String>,
}

/// What a merge wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    /// The record files written, relative to the root.
    pub records: Vec<PathBuf>,
    /// Committed records of those chapters whose seeds were not merged.
    pub untouched: Vec<PathBuf>,
    /// The ledger rows written.
    pub rows: Vec<Row>,
    /// The chapters whose records or rows were written.
    pub chapters: Vec<String>,
}

/// Which shards to list for a matrix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MatrixOptions {
    /// The repository root.
    pub root: PathBuf,
    /// The chapters; empty is every measured chapter.
    pub chapters: Vec<String>,
    /// The seeds; `None` is [`needed_seeds`]'s default for each chapter.
    pub seeds: Option<Vec<u64>>,
    /// The tiers; empty is the tiers of each chapter's ledger rows.
    pub tiers: Vec<String>,
    /// Tier → runner label; when given, every tier needs one.
    pub runners: Option<BTreeMap<String, String>>,
}

/// One job of the matrix: one shard to measure.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Job {
    /// The chapter id.
    pub chapter: String,
    /// The seed.
    pub seed: u64,
    /// The ledger tier.
    pub tier: String,
    /// The runner label the tier runs on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runner: Option<String>,
}

/// Why shards cannot be written or merged. Nothing was written.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    /// A shard file is missing, truncated, corrupt or not what its manifest says.
    #[error("{}: {message}; measure that shard again, or download it again", path.display())]
    Corrupt {
        /// The file (or directory).
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A shard's chapter is not a measured chapter of the tree.
    #[error("shard {}: no measured chapter has id `{id}` in this tree (measured chapters: {known}); merge it into the tree it was measured in", shard.display())]
    UnknownChapter {
        /// The shard.
        shard: PathBuf,
        /// Its chapter id.
        id: String,
        /// The measured chapters.
        known: String,
    },
    /// A shard was measured on other code than the tree has.
    #[error("shard {} was measured on other code than the tree has for `{chapter}` ({changes}); merge shards measured at the tree's code, or measure again", shard.display())]
    OtherCode {
        /// The shard.
        shard: PathBuf,
        /// The chapter.
        chapter: String,
        /// What differs.
        changes: String,
    },
    /// Shards of several commits.
    #[error(
        "the shards were measured at different commits: {list}; measure every shard at one commit"
    )]
    Commits {
        /// Commit → its shards.
        list: String,
    },
    /// Shards of one chapter with several configurations.
    #[error("the shards of `{chapter}` ran with different configurations: {list}; measure every shard with the same arguments")]
    Configs {
        /// The chapter.
        chapter: String,
        /// Configuration hash → its shards.
        list: String,
    },
    /// One seed in two shards.
    #[error("seed {seed} of `{chapter}` on tier `{tier}` is in two shards, {} and {}; merge one record per chapter, tier and seed", first.display(), second.display())]
    Duplicate {
        /// The chapter.
        chapter: String,
        /// The tier.
        tier: String,
        /// The seed.
        seed: u64,
        /// The first shard.
        first: PathBuf,
        /// The second shard.
        second: PathBuf,
    },
    /// A tier's seeds are not the ones the chapter needs.
    #[error("`{chapter}` on tier `{tier}` needs seeds {needed}, and its shards ({shards}) {problem}; measure the missing seeds, or pass --seeds")]
    Seeds {
        /// The chapter.
        chapter: String,
        /// The tier.
        tier: String,
        /// The seeds needed.
        needed: String,
        /// The tier's shards.
        shards: String,
        /// `lack seed 2`, `also have seeds 5,6`.
        problem: String,
    },
    /// A shard's tier names other hardware than it ran on.
    #[error("shard {}: tier `{tier}` is for {arch} machines with {cores} cores, but it ran on {target} with {ran_cores}; run the tier on its hardware, or name the tier after the machine", shard.display())]
    Machine {
        /// The shard.
        shard: PathBuf,
        /// Its tier.
        tier: String,
        /// The tier's architecture.
        arch: String,
        /// The tier's cores.
        cores: u64,
        /// The machine's target.
        target: String,
        /// The machine's cores.
        ran_cores: u64,
    },
    /// The options make no sense.
    #[error("{0}")]
    Usage(String),
    /// The chapters could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The code fingerprint cannot be computed.
    #[error("{0}; fix it, then merge again")]
    Code(#[from] CodeError),
    /// The ledger cannot be updated.
    #[error("{}:{line}: {message}", ledger::LEDGER_FILE)]
    Ledger {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}; check that it is readable and writable", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

impl ShardError {
    /// 2 for usage and I/O problems (the tool could not run), 1 for shards that are
    /// broken or disagree.
    pub fn exit_code(&self) -> u8 {
        match self {
            ShardError::Usage(_) | ShardError::Read(_) | ShardError::Io { .. } => 2,
            _ => 1,
        }
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> ShardError + '_ {
    move |source| ShardError::Io { path: path.to_path_buf(), source }
}

fn corrupt(path: impl Into<PathBuf>, message: impl Into<String>) -> ShardError {
    ShardError::Corrupt { path: path.into(), message: message.into() }
}

/// The bytes of `path`, at most `limit` of them (a larger file, or an endless one, is an
/// error rather than a long read).
fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes).map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(format!("it is larger than {limit} bytes, more than a shard's files ever are"));
    }
    Ok(bytes)
}

fn list_seeds<'a>(seeds: impl IntoIterator<Item = &'a u64>) -> String {
    seeds.into_iter().map(u64::to_string).collect::<Vec<_>>().join(",")
}

/// `seed 2` or `seeds 1,2`.
fn seeds_phrase(seeds: &[&u64]) -> String {
    let s = if seeds.len() == 1 { "" } else { "s" };
    format!("seed{s} {}", list_seeds(seeds.iter().copied()))
}

fn list_dirs<'a>(dirs: impl IntoIterator<Item = &'a Path>) -> String {
    dirs.into_iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
}

/// Fail unless `dir` does not exist or is an empty directory.
pub fn check_empty(dir: &Path) -> Result<(), ShardError> {
    match std::fs::read_dir(dir).map(|mut entries| entries.next().is_none()) {
        Ok(true) => Ok(()),
        Ok(false) => Err(ShardError::Usage(format!(
            "{} is not empty: --records-out writes a new shard; give a new or empty directory",
            dir.display()
        ))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(ShardError::Io { path: dir.to_path_buf(), source }),
    }
}

/// Where a shard carries the files its records keep: `DIR/<id>/kept/<name>`.
pub const KEPT_DIR: &str = "kept";

/// Copy the files a record of `id` keeps (`kept`, as its provenance names them) from the
/// run's output directory `out` into the shard at `dir`.
pub fn write_kept(
    dir: &Path,
    id: &str,
    out: &Path,
    kept: &BTreeMap<String, String>,
) -> Result<(), ShardError> {
    let to = dir.join(id).join(KEPT_DIR);
    for name in kept.keys() {
        std::fs::create_dir_all(&to).map_err(io(&to))?;
        std::fs::copy(out.join(name), to.join(name)).map_err(io(&to.join(name)))?;
    }
    Ok(())
}

/// Write `records` (one chapter, one run) as the shard `dir` of `tier`: every file into a
/// temporary directory beside it, then one rename. `dir` must not exist or be empty.
pub fn write(
    dir: &Path,
    tier: &str,
    records: &BTreeMap<u64, Record>,
) -> Result<Manifest, ShardError> {
    let Some(first) = records.values().next() else {
        return Err(ShardError::Usage("a shard needs at least one record".to_string()));
    };
    let p = &first.provenance;
    for r in records.values() {
        let q = &r.provenance;
        if r.chapter != first.chapter
            || q.code != p.code
            || q.commit != p.commit
            || q.target != p.target
            || q.cores != p.cores
        {
            return Err(ShardError::Usage(format!(
                "seeds {} and {} are not of one run (chapter, code, commit or machine differ); a shard is one run",
                first.seed, r.seed
            )));
        }
    }
    check_empty(dir)?;
    let manifest = Manifest {
        layout: LAYOUT,
        chapter: first.chapter.clone(),
        tier: tier.to_string(),
        commit: p.commit.clone(),
        dirty: records.values().any(|r| r.provenance.dirty),
        fingerprint: p.code.fingerprint.clone(),
        config: p.code.config.clone(),
        target: p.target.clone(),
        cores: p.cores,
        seeds: records
            .iter()
            .map(|(seed, r)| {
                let entry = SeedEntry {
                    wall_seconds: r.provenance.wall_seconds,
                    sha256: Fingerprint::of(r.to_json()).hex(),
                };
                (*seed, entry)
            })
            .collect(),
    };
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(io(&parent))?;
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = parent.join(format!(".{name}.tmp{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let result = (|| {
        let records_dir = tmp.join(&manifest.chapter);
        std::fs::create_dir_all(&records_dir).map_err(io(&records_dir))?;
        for (seed, record) in records {
            let path = records_dir.join(format!("seed{seed}.json"));
            std::fs::write(&path, record.to_json()).map_err(io(&path))?;
        }
        let path = tmp.join(MANIFEST_FILE);
        let mut text = serde_json::to_string_pretty(&manifest).unwrap_or_default();
        text.push('\n');
        std::fs::write(&path, text).map_err(io(&path))?;
        if dir.exists() {
            // Empty (checked above): `remove_dir` refuses anything else.
            std::fs::remove_dir(dir).map_err(io(dir))?;
        }
        std::fs::rename(&tmp, dir).map_err(io(dir))
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result.map(|()| manifest)
}

/// Read the shard `dir` and check it is whole (see the module docs).
pub fn read(dir: &Path) -> Result<Shard, ShardError> {
    let manifest = read_manifest(dir)?;
    check_listing(dir, &manifest)?;
    let mut records = BTreeMap::new();
    for (&seed, entry) in &manifest.seeds {
        records.insert(seed, read_record(dir, &manifest, seed, entry)?);
    }
    Ok(Shard { dir: dir.to_path_buf(), manifest, records })
}

/// The manifest of the shard `dir`, checked: its layout, a seed at least, its chapter id
/// and its tier.
fn read_manifest(dir: &Path) -> Result<Manifest, ShardError> {
    let path = dir.join(MANIFEST_FILE);
    let bytes = read_bounded(&path, MAX_MANIFEST_BYTES).map_err(|e| {
        corrupt(
            &path,
            format!(
                "cannot be read ({e}): a shard directory holds the {MANIFEST_FILE} that `cargo xtask measure --records-out` writes"
            ),
        )
    })?;
    let manifest: Manifest = serde_json::from_slice(&bytes).map_err(|e| {
        let message = crate::located::without_location(&e.to_string()).to_string();
        corrupt(
            &path,
            format!("line {}: {message}: the manifest is truncated or corrupt", e.line()),
        )
    })?;
    if manifest.layout != LAYOUT {
        return Err(corrupt(
            &path,
            format!("layout {} is not {LAYOUT}, the one this tool reads", manifest.layout),
        ));
    }
    if manifest.seeds.is_empty() {
        return Err(corrupt(&path, "the manifest lists no seeds"));
    }
    let chapter = manifest.chapter.as_str();
    if chapter.is_empty() || chapter.contains(['/', '\\']) || chapter.starts_with('.') {
        return Err(corrupt(&path, format!("`{chapter}` is not a chapter id")));
    }
    if !ledger::is_tier(&manifest.tier) {
        return Err(corrupt(&path, format!("`{}` cannot be a tier name", manifest.tier)));
    }
    Ok(manifest)
}

/// Fail unless the shard `dir` holds only its manifest, its records and the files they
/// keep.
fn check_listing(dir: &Path, manifest: &Manifest) -> Result<(), ShardError> {
    let chapter = manifest.chapter.as_str();
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let entry = entry.map_err(io(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let is_dir = entry.file_type().map_err(io(dir))?.is_dir();
        if name != MANIFEST_FILE && !(name == chapter && is_dir) {
            return Err(corrupt(
                entry.path(),
                format!(
                    "is not part of a shard of `{chapter}` (a shard holds {MANIFEST_FILE} and {chapter}/seed<N>.json)"
                ),
            ));
        }
    }
    let records_dir = dir.join(chapter);
    let entries = std::fs::read_dir(&records_dir).map_err(|e| {
        corrupt(&records_dir, format!("cannot be read ({e}): the shard has no records"))
    })?;
    for entry in entries {
        let entry = entry.map_err(io(&records_dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        // The files the records keep, checked against them when merged.
        if name == KEPT_DIR && entry.path().is_dir() {
            continue;
        }
        if !measured::seed_of(&name).is_some_and(|s| manifest.seeds.contains_key(&s)) {
            return Err(corrupt(entry.path(), "is not a record the manifest lists"));
        }
    }
    Ok(())
}

/// The record of `seed` in the shard `dir`, checked against its manifest's `entry` and
/// the manifest, with its file's bytes.
fn read_record(
    dir: &Path,
    manifest: &Manifest,
    seed: u64,
    entry: &SeedEntry,
) -> Result<(Record, Vec<u8>), ShardError> {
    let chapter = manifest.chapter.as_str();
    let path = dir.join(chapter).join(format!("seed{seed}.json"));
    let bytes = read_bounded(&path, MAX_RECORD_BYTES)
        .map_err(|e| corrupt(&path, format!("cannot be read ({e}): the shard is incomplete")))?;
    let record =
        measured::parse(&bytes, chapter, seed).map_err(|LineError { line, message }| {
            corrupt(&path, format!("line {line}: {message}: the record is truncated or corrupt"))
        })?;
    if Fingerprint::of(&bytes).hex() != entry.sha256 {
        return Err(corrupt(
            &path,
            "its sha256 is not the manifest's: the file is truncated or was changed",
        ));
    }
    if bytes != record.to_json().as_bytes() {
        return Err(corrupt(&path, "it is not as `cargo xtask measure` writes a record"));
    }
    let p = &record.provenance;
    let mut wrong = Vec::new();
    if p.code.fingerprint != manifest.fingerprint {
        wrong.push("code fingerprint");
    }
    if p.code.config != manifest.config {
        wrong.push("configuration");
    }
    if p.commit != manifest.commit {
        wrong.push("commit");
    }
    if p.target != manifest.target || p.cores != manifest.cores {
        wrong.push("machine");
    }
    if p.wall_seconds != entry.wall_seconds {
        wrong.push("wall time");
    }
    if !wrong.is_empty() {
        return Err(corrupt(&path, format!("its {} are not the manifest's", wrong.join(", "))));
    }
    Ok((record, bytes))
}

/// The seeds `chapter` needs: `given` when it names any, else the seeds of its committed
/// records, else [`DEFAULT_SEEDS`].
pub fn needed_seeds(chapter: &Chapter, given: Option<&[u64]>) -> Result<Vec<u64>, ShardError> {
    if let Some(seeds) = given.filter(|s| !s.is_empty()) {
        return Ok(seeds.to_vec());
    }
    let dir = chapter.abs_dir().join(measured::MEASURED_DIR);
    let committed: Vec<u64> =
        measured::load(chapter).map_err(io(&dir))?.iter().map(|r| r.seed).collect();
    Ok(if committed.is_empty() { DEFAULT_SEEDS.to_vec() } else { committed })
}

/// The tree's measured chapters.
fn measured_chapters(root: &Path) -> Result<Vec<Chapter>, ShardError> {
    Ok(load::load_all(root)?
        .into_iter()
        .filter_map(Result::ok)
        .filter(code::is_measurable)
        .collect())
}

fn names(chapters: &[Chapter]) -> String {
    if chapters.is_empty() {
        "none".to_string()
    } else {
        chapters.iter().map(|c| c.id()).collect::<Vec<_>>().join(", ")
    }
}

/// Fail unless a tier named `<arch>-<N>core` ran on such a machine.
fn check_machine(shard: &Shard) -> Result<(), ShardError> {
    let m = &shard.manifest;
    let Some((arch, cores)) = ledger::tier_machine(&m.tier) else { return Ok(()) };
    if m.cores == cores && m.target.starts_with(&format!("{arch}-")) {
        return Ok(());
    }
    Err(ShardError::Machine {
        shard: shard.dir.clone(),
        tier: m.tier.clone(),
        arch: arch.to_string(),
        cores,
        target: m.target.clone(),
        ran_cores: m.cores,
    })
}

/// One seed's record in a merge: its shard and its file's bytes.
type Found<'a> = (&'a Shard, &'a Record, &'a [u8]);

/// A chapter's shards by tier.
struct Tiers<'a> {
    /// Tier → seed → where its record is.
    seeds: BTreeMap<&'a str, BTreeMap<u64, Found<'a>>>,
    /// Tier → its shards.
    shards: BTreeMap<&'a str, Vec<&'a Path>>,
}

/// Everything a merge writes, computed before anything is written.
struct Plan {
    /// (chapter, absolute record path, bytes).
    records: Vec<(Chapter, PathBuf, Vec<u8>)>,
    rows: Vec<Row>,
    ledger_text: String,
    chapters: Vec<String>,
}

fn plan(root: &Path, opts: &MergeOptions) -> Result<Plan, ShardError> {
    if opts.shards.is_empty() {
        return Err(ShardError::Usage("give at least one shard directory to merge".to_string()));
    }
    let shards = opts.shards.iter().map(|d| read(d)).collect::<Result<Vec<Shard>, _>>()?;
    check_one_commit(&shards)?;

    let chapters = measured_chapters(root)?;
    let ledger = ledger::load(root).map_err(io(Path::new(ledger::LEDGER_FILE)))?;
    if let Some(p) = ledger.problems.iter().find(|p| p.chapter.is_none()) {
        return Err(ShardError::Ledger { line: p.line, message: p.message.clone() });
    }
    let mut by_chapter: BTreeMap<&str, Vec<&Shard>> = BTreeMap::new();
    for s in &shards {
        by_chapter.entry(s.manifest.chapter.as_str()).or_default().push(s);
    }

    let mut plan = Plan {
        records: Vec::new(),
        rows: Vec::new(),
        ledger_text: String::new(),
        chapters: Vec::new(),
    };
    let mut updated: Ledger = ledger.clone();
    for (id, group) in by_chapter {
        let Some(chapter) = chapters.iter().find(|c| c.id() == id) else {
            return Err(ShardError::UnknownChapter {
                shard: group[0].dir.clone(),
                id: id.to_string(),
                known: names(&chapters),
            });
        };
        check_code(root, chapter, &group)?;
        check_one_config(id, &group)?;
        let tiers = by_tier(id, &group)?;
        check_needed_seeds(chapter, opts.seeds.as_deref(), &tiers)?;
        if let Some(tier) = records_tier(id, opts.records_tier.as_deref(), &ledger, &tiers)? {
            plan.records.extend(records_of(chapter, &tiers.seeds[tier])?);
        }
        for tier in tiers.seeds.keys() {
            let (row, next) = row_of(id, tier, &tiers, &updated)?;
            updated = next;
            plan.rows.push(row);
        }
        plan.chapters.push(id.to_string());
    }
    plan.ledger_text = updated.text.unwrap_or_default();
    Ok(plan)
}

/// Fail unless every shard was measured at one commit.
fn check_one_commit(shards: &[Shard]) -> Result<(), ShardError> {
    let mut commits: BTreeMap<&str, Vec<&Path>> = BTreeMap::new();
    for s in shards {
        commits.entry(s.manifest.commit.as_str()).or_default().push(&s.dir);
    }
    if commits.len() <= 1 {
        return Ok(());
    }
    let list = commits
        .iter()
        .map(|(c, dirs)| format!("{c} ({})", list_dirs(dirs.iter().copied())))
        .collect::<Vec<_>>()
        .join("; ");
    Err(ShardError::Commits { list })
}

/// Fail unless every shard of `chapter` was measured on the code the tree has now (as the
/// shard's build read it).
fn check_code(root: &Path, chapter: &Chapter, group: &[&Shard]) -> Result<(), ShardError> {
    let inputs = code::inputs(chapter)?;
    for s in group {
        let recorded = s.records.values().next().map(|(r, _)| &r.provenance.code);
        // What the shard's build read, as it is now.
        let seen = match recorded {
            Some(code) => inputs.clone().as_recorded(root, code)?,
            None => inputs.clone(),
        };
        let now = seen.fingerprint(&s.manifest.config);
        if now.fingerprint == s.manifest.fingerprint {
            continue;
        }
        let changes: Vec<String> = recorded
            .map(|c| c.changes(&now).iter().map(ToString::to_string).collect())
            .unwrap_or_default();
        let changes = if changes.is_empty() {
            "its fingerprint differs".to_string()
        } else {
            changes.join("; ")
        };
        return Err(ShardError::OtherCode {
            shard: s.dir.clone(),
            chapter: chapter.id().to_string(),
            changes,
        });
    }
    Ok(())
}

/// Fail unless the shards of the chapter `id` ran with one configuration.
fn check_one_config(id: &str, group: &[&Shard]) -> Result<(), ShardError> {
    let mut configs: BTreeMap<&str, Vec<&Path>> = BTreeMap::new();
    for s in group {
        configs.entry(s.manifest.config.as_str()).or_default().push(&s.dir);
    }
    if configs.len() <= 1 {
        return Ok(());
    }
    let list = configs
        .iter()
        .map(|(c, dirs)| {
            let short: String = c.chars().take(10).collect();
            format!("{short}… ({})", list_dirs(dirs.iter().copied()))
        })
        .collect::<Vec<_>>()
        .join("; ");
    Err(ShardError::Configs { chapter: id.to_string(), list })
}

/// The shards of the chapter `id` by tier, each tier's from its machine and each seed of
/// a tier from one shard.
fn by_tier<'a>(id: &str, group: &[&'a Shard]) -> Result<Tiers<'a>, ShardError> {
    let mut tiers = Tiers { seeds: BTreeMap::new(), shards: BTreeMap::new() };
    for &s in group {
        check_machine(s)?;
        let tier = s.manifest.tier.as_str();
        tiers.shards.entry(tier).or_default().push(&s.dir);
        let seeds = tiers.seeds.entry(tier).or_default();
        for (&seed, (record, bytes)) in &s.records {
            if let Some((first, _, _)) = seeds.get(&seed) {
                return Err(ShardError::Duplicate {
                    chapter: id.to_string(),
                    tier: tier.to_string(),
                    seed,
                    first: first.dir.clone(),
                    second: s.dir.clone(),
                });
            }
            seeds.insert(seed, (s, record, bytes.as_slice()));
        }
    }
    Ok(tiers)
}

/// Fail unless every tier of `chapter` has exactly the seeds it needs ([`needed_seeds`]).
fn check_needed_seeds(
    chapter: &Chapter,
    given: Option<&[u64]>,
    tiers: &Tiers,
) -> Result<(), ShardError> {
    let needed: BTreeSet<u64> = needed_seeds(chapter, given)?.into_iter().collect();
    for (tier, seeds) in &tiers.seeds {
        let have: BTreeSet<u64> = seeds.keys().copied().collect();
        let missing: Vec<&u64> = needed.difference(&have).collect();
        let extra: Vec<&u64> = have.difference(&needed).collect();
        let mut problem = Vec::new();
        if !missing.is_empty() {
            problem.push(format!("lack {}", seeds_phrase(&missing)));
        }
        if !extra.is_empty() {
            problem.push(format!("also have {}", seeds_phrase(&extra)));
        }
        if !problem.is_empty() {
            return Err(ShardError::Seeds {
                chapter: chapter.id().to_string(),
                tier: tier.to_string(),
                needed: list_seeds(&needed),
                shards: list_dirs(tiers.shards[tier].iter().copied()),
                problem: problem.join(" and "),
            });
        }
    }
    Ok(())
}

/// The tier whose records of the chapter `id` go to `measured/`: `asked` (which its shards
/// must have), else the tier of the chapter's first ledger row (`None` when its shards do
/// not have it), else the only tier its shards have.
fn records_tier<'a>(
    id: &str,
    asked: Option<&str>,
    ledger: &Ledger,
    tiers: &Tiers<'a>,
) -> Result<Option<&'a str>, ShardError> {
    let have = |t: &str| tiers.seeds.get_key_value(t).map(|(k, _)| *k);
    let all = tiers.seeds.keys().copied().collect::<Vec<_>>().join(", ");
    match asked {
        Some(t) if have(t).is_some() => Ok(have(t)),
        Some(t) => Err(ShardError::Usage(format!(
            "no shard of `{id}` is of the records tier `{t}` (its shards' tiers: {all}); pass one of those with --records-tier"
        ))),
        None => match ledger.rows_of(id).next() {
            Some(row) => Ok(have(&row.tier)),
            None if tiers.seeds.len() == 1 => Ok(tiers.seeds.keys().next().copied()),
            None => Err(ShardError::Usage(format!(
                "`{id}` has no ledger row to say which tier's records go to measured/, and its shards are of tiers {all}: pass one with --records-tier"
            ))),
        },
    }
}

/// What the records `seeds` of `chapter` write: each record, and the files it keeps,
/// which travel in its shard and must be what it says.
fn records_of(
    chapter: &Chapter,
    seeds: &BTreeMap<u64, Found>,
) -> Result<Vec<(Chapter, PathBuf, Vec<u8>)>, ShardError> {
    let id = chapter.id();
    let mut out = Vec::new();
    for (&seed, (s, record, bytes)) in seeds {
        let path = chapter.abs_dir().join(measured::key_of(seed));
        out.push((chapter.clone(), path, bytes.to_vec()));
        for (name, hash) in &record.provenance.kept {
            let from = s.dir.join(id).join(KEPT_DIR).join(name);
            let bytes = std::fs::read(&from).map_err(|_| {
                corrupt(&s.dir, format!("seed {seed}'s record keeps `{name}`, and the shard has no {id}/{KEPT_DIR}/{name}"))
            })?;
            if Fingerprint::of(&bytes).hex() != *hash {
                return Err(corrupt(
                    &from,
                    format!("it is not the `{name}` seed {seed}'s record names (sha256 {hash})"),
                ));
            }
            let to = chapter.abs_dir().join(measured::MEASURED_DIR).join(name);
            out.push((chapter.clone(), to, bytes));
        }
    }
    Ok(out)
}

/// The ledger row of the chapter `id` on `tier` (the longest seed is one reader's run, the
/// latest date the row's), and the ledger `updated` (the rows before it upserted) with it,
/// which must keep the ledger's rules.
fn row_of(
    id: &str,
    tier: &str,
    tiers: &Tiers,
    updated: &Ledger,
) -> Result<(Row, Ledger), ShardError> {
    let records: Vec<&Record> = tiers.seeds[tier].values().map(|(_, r, _)| *r).collect();
    let first_shard = tiers.shards[tier][0];
    // Every record's date, not only the one the row takes: a record is committed too.
    if let Some(r) = records.iter().find(|r| !ledger::is_date(&r.provenance.date)) {
        return Err(corrupt(
            first_shard,
            format!(
                "seed {}'s date {:?} is not a date (YYYY-MM-DD), which breaks the ledger's rules",
                r.seed, r.provenance.date
            ),
        ));
    }
    let longest = records.iter().map(|r| r.provenance.wall_seconds).fold(0.0, f64::max);
    let date = records.iter().map(|r| r.provenance.date.as_str()).max().unwrap_or_default();
    let first = &records[0].provenance;
    let row = Row {
        line: 0,
        chapter: id.to_string(),
        tier: tier.to_string(),
        wallclock_min: ledger::minutes(longest),
        config_hash: first.code.config.clone(),
        commit: first.commit.clone(),
        date: date.to_string(),
        status: Status::Measured,
    };
    let next = ledger::parse(&updated.upsert(&row));
    if let Some(p) = next.problems.iter().find(|p| !updated.problems.contains(p)) {
        return Err(corrupt(
            first_shard,
            format!(
                "its records make the ledger row `{}`, which breaks the ledger's rules: {}",
                row.to_csv(),
                p.message
            ),
        ));
    }
    Ok((row, next))
}

/// Check the shards `opts` names agree, then write their records and ledger rows into
/// the tree (see the module docs). On any error nothing is written.
pub fn merge(opts: &MergeOptions) -> Result<Merged, ShardError> {
    let root = opts.root.canonicalize().map_err(io(&opts.root))?;
    let plan = plan(&root, opts)?;

    // Every temporary file first, then the renames, then the ledger.
    let mut staged: Vec<(PathBuf, PathBuf)> = Vec::new();
    let unstage = |staged: &[(PathBuf, PathBuf)]| {
        for (tmp, _) in staged {
            let _ = std::fs::remove_file(tmp);
        }
    };
    for (_, target, bytes) in &plan.records {
        let dir = target.parent().unwrap_or(&root).to_path_buf();
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
        let result = std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&tmp, bytes));
        if let Err(source) = result {
            unstage(&staged);
            let _ = std::fs::remove_file(&tmp);
            return Err(ShardError::Io { path: tmp, source });
        }
        staged.push((tmp, target.clone()));
    }
    let mut records = Vec::new();
    for (tmp, target) in staged {
        std::fs::rename(&tmp, &target).map_err(io(&target))?;
        records.push(target.strip_prefix(&root).unwrap_or(&target).to_path_buf());
    }
    let ledger_path = root.join(ledger::LEDGER_FILE);
    crate::atomic::write(&ledger_path, plan.ledger_text.as_bytes()).map_err(io(&ledger_path))?;

    let mut untouched = Vec::new();
    let mut seen: BTreeSet<PathBuf> = BTreeSet::new();
    for (chapter, _, _) in &plan.records {
        if !seen.insert(chapter.dir.clone()) {
            continue;
        }
        let dir = chapter.abs_dir().join(measured::MEASURED_DIR);
        for file in measured::load(chapter).map_err(io(&dir))? {
            if !records.contains(&file.repo_path) {
                untouched.push(file.repo_path);
            }
        }
    }
    Ok(Merged { records, untouched, rows: plan.rows, chapters: plan.chapters })
}

/// Parse `TIER=LABEL,TIER=LABEL` (an empty text is no mapping).
pub fn parse_runners(text: &str) -> Result<BTreeMap<String, String>, String> {
    let mut out = BTreeMap::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let Some((tier, label)) = part.split_once('=') else {
            return Err(format!(
                "`{part}` is not TIER=LABEL; write runners as x86_64-4core=ubuntu-latest,..."
            ));
        };
        let (tier, label) = (tier.trim(), label.trim());
        if tier.is_empty() || label.is_empty() {
            return Err(format!("`{part}` is not TIER=LABEL"));
        }
        if out.insert(tier.to_string(), label.to_string()).is_some() {
            return Err(format!("tier `{tier}` is given two runners"));
        }
    }
    Ok(out)
}

/// Every (chapter, seed, tier) shard that `opts` asks for, in order: chapters as given
/// (or in the tree's order), then tiers, then seeds.
pub fn matrix(opts: &MatrixOptions) -> Result<Vec<Job>, ShardError> {
    let root = opts.root.canonicalize().map_err(io(&opts.root))?;
    let all = measured_chapters(&root)?;
    let chapters: Vec<&Chapter> = if opts.chapters.is_empty() {
        all.iter().collect()
    } else {
        let mut out = Vec::new();
        for id in &opts.chapters {
            let Some(c) = all.iter().find(|c| c.id() == id) else {
                return Err(ShardError::Usage(format!(
                    "no measured chapter has id `{id}` (measured chapters: {}); pass one of them",
                    names(&all)
                )));
            };
            out.push(c);
        }
        out
    };
    let ledger = ledger::load(&root).map_err(io(Path::new(ledger::LEDGER_FILE)))?;
    let mut jobs = Vec::new();
    for chapter in chapters {
        let seeds = needed_seeds(chapter, opts.seeds.as_deref())?;
        let tiers: Vec<String> = if opts.tiers.is_empty() {
            ledger.rows_of(chapter.id()).map(|r| r.tier.clone()).collect()
        } else {
            opts.tiers.clone()
        };
        if tiers.is_empty() {
            return Err(ShardError::Usage(format!(
                "`{}` has no row in {}: name the tiers to measure with --tiers",
                chapter.id(),
                ledger::LEDGER_FILE
            )));
        }
        for tier in &tiers {
            if !ledger::is_tier(tier) {
                return Err(ShardError::Usage(format!("`{tier}` cannot be a tier name")));
            }
            let runner = match &opts.runners {
                None => None,
                Some(map) => Some(map.get(tier).cloned().ok_or_else(|| {
                    ShardError::Usage(format!(
                        "tier `{tier}` has no runner: add `{tier}=LABEL` to --runners (given: {})",
                        map.keys().cloned().collect::<Vec<_>>().join(", ")
                    ))
                })?),
            };
            for &seed in &seeds {
                jobs.push(Job {
                    chapter: chapter.id().to_string(),
                    seed,
                    tier: tier.clone(),
                    runner: runner.clone(),
                });
            }
        }
    }
    if jobs.len() > MAX_JOBS {
        return Err(ShardError::Usage(format!(
            "the matrix has {} jobs, more than the {MAX_JOBS} GitHub Actions runs in one workflow: name fewer chapters, seeds or tiers",
            jobs.len()
        )));
    }
    Ok(jobs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_are_bounded() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f");
        std::fs::write(&path, b"0123456789").unwrap();
        assert_eq!(read_bounded(&path, 10).unwrap().len(), 10);
        assert!(read_bounded(&path, 9).unwrap_err().contains("larger than 9 bytes"));
        #[cfg(unix)]
        assert!(read_bounded(Path::new("/dev/zero"), 1024).is_err());
    }

    #[test]
    fn runners_parse() {
        let map = parse_runners("a=ubuntu-latest, b = big ,").unwrap();
        assert_eq!(map["a"], "ubuntu-latest");
        assert_eq!(map["b"], "big");
        assert!(parse_runners("").unwrap().is_empty());
        assert!(parse_runners("a").unwrap_err().contains("TIER=LABEL"));
        assert!(parse_runners("a=x,a=y").unwrap_err().contains("two runners"));
    }

    #[test]
    fn manifests_round_trip_with_integer_seed_keys() {
        let mut seeds = BTreeMap::new();
        seeds.insert(2, SeedEntry { wall_seconds: 1.5, sha256: "ab".into() });
        let m = Manifest {
            layout: LAYOUT,
            chapter: "ch".into(),
            tier: "t".into(),
            commit: "unknown".into(),
            dirty: true,
            fingerprint: "f".into(),
            config: "c".into(),
            target: "x86_64-unknown-linux-gnu".into(),
            cores: 2,
            seeds,
        };
        let text = serde_json::to_string_pretty(&m).unwrap();
        assert!(text.contains("\"2\": {"), "{text}");
        assert_eq!(serde_json::from_str::<Manifest>(&text).unwrap(), m);
    }
}

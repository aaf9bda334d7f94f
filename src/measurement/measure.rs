//! `cargo xtask measure`: rerun the chapter's loop and record what it measured.
//!
//! Every run of the chapter's artifact, its own ([`Which::Chapter`]) or an experiment's,
//! goes the same way:
//!
//! 1. Compute the code fingerprint's inputs ([`code::inputs`]) and check the ledger can be
//!    updated.
//! 2. Build the artifact in release mode (`cargo build --release -p PKG --bin BIN`), copy
//!    the binary into the run's directory, and read what the build read from the dep-info
//!    rustc wrote for each unit of the build ([`cargo::Message`]).
//! 3. Run it once per seed (`BIN --seed N --out DIR`), up to `jobs` at a time, each with
//!    `RAYON_NUM_THREADS` = cores / jobs so the runs share the machine's cores; a progress
//!    display on stderr.
//! 4. Check the code did not change while it ran, then make the records.
//!
//! What becomes of the records is the entry point's: [`record`] writes them as shards
//! (one per job) in the run's directory under `target/measure/` and merges those
//! ([`shard::merge`]: every `measured/seed<N>.json` and this tier's row of
//! `chapter/wallclock.csv`, atomically), the path the CI matrix's merge takes;
//! [`record_as_shard`] writes them as one shard ([`shard::write`]) and touches nothing in
//! the tree; [`experiment`] writes an experiment's into `measured/<name>/`; [`verify`]
//! compares them with the committed ones field by field, and writes nothing.
//!
//! A failed or interrupted run writes nothing: the committed records stay as they are.

use crate::located::LineError;
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::measurement::cargo::{self, CodeError, Layout};
use crate::measurement::code::{self, Inputs};
use crate::measurement::compiled;
use crate::measurement::ledger::{self, Row};
use crate::measurement::measured::{self, Provenance, Record, SCHEMA};
use crate::measurement::observe::Observer;
use crate::measurement::shard::{self, Manifest, MergeOptions, ShardError};
use crate::tree::chapter::Chapter;
use crate::tree::chapter::ReadError;
use crate::tree::fingerprint::Fingerprint;
use crate::tree::load;

/// A run of the chapter's artifact: which chapter, which seeds, how.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Options {
    /// The repository root.
    pub root: PathBuf,
    /// The chapter id; `None` measures the only measured chapter there is.
    pub chapter: Option<String>,
    /// The seeds to run; for an experiment, empty is the experiment's own.
    pub seeds: Vec<u64>,
    /// How many runs at a time.
    pub jobs: usize,
    /// Further arguments for the artifact (after `--`; after an experiment's own).
    pub args: Vec<String>,
    /// `--draft`: measure although the measured inputs have uncommitted changes; the
    /// records say so (`dirty: true`), and the gate reports them until they are measured
    /// again from committed code.
    pub draft: bool,
}

/// Which of the chapter's runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which<'a> {
    /// The chapter's own: its records are `measured/seed<N>.json`, and the default seed's
    /// record keeps the files meta.yaml's `keep:` names.
    Chapter,
    /// The experiment of meta.yaml's `experiments:` of this name: its args before the
    /// given ones, its seeds unless seeds are given; its records are
    /// `measured/<name>/seed<N>.json`, with no ledger row and no kept files.
    Experiment(&'a str),
}

/// The ledger tier of a run on this machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tier(String);

impl Tier {
    /// `given`, or [`ledger::default_tier`]; a tier named after a machine
    /// (`<arch>-<N>core`) must be this one, so a row never names hardware it was not
    /// measured on.
    pub fn here(given: Option<&str>) -> Result<Tier, MeasureError> {
        let tier = given.map_or_else(ledger::default_tier, str::to_string);
        if !ledger::is_tier(&tier) {
            return Err(MeasureError::Usage(format!("`{tier}` cannot be a tier name")));
        }
        if let Some((arch, n)) = ledger::tier_machine(&tier) {
            if arch != std::env::consts::ARCH || n != cores() as u64 {
                return Err(MeasureError::Usage(format!(
                    "tier `{tier}` is for {arch} machines with {n} cores, and this one is {} with {}: measure that tier on its hardware, or pass --tier {}",
                    std::env::consts::ARCH,
                    cores(),
                    ledger::default_tier()
                )));
            }
        }
        Ok(Tier(tier))
    }

    /// Its name.
    pub fn name(&self) -> &str {
        &self.0
    }
}

/// What a run wrote into the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The records, relative to the root.
    pub records: Vec<PathBuf>,
    /// Records of other seeds that were not rerun (the gate reports them if stale).
    pub untouched: Vec<PathBuf>,
    /// The ledger rows.
    pub rows: Vec<Row>,
    /// The chapters written.
    pub chapters: Vec<String>,
}

/// What a rerun found, compared with the committed records.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Every fresh record equals the committed one.
    Verified {
        /// How many records were compared.
        records: usize,
    },
    /// Some fields differ.
    Differs {
        /// One line per difference: `seed0: metrics.points[2].k: committed 43, now 44`.
        differences: Vec<String>,
        /// Seeds that have no committed record to compare with.
        missing: Vec<u64>,
    },
}

/// Why a measure run failed. Nothing was written.
#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    /// The chapters could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// No chapter was named and there is not exactly one measured chapter.
    #[error("name the chapter to measure: `cargo xtask measure ID` (measured chapters: {known})")]
    Ambiguous {
        /// The measured chapters.
        known: String,
    },
    /// The chapter asked for may be one whose `meta.yaml` cannot be read.
    #[error("{} chapter(s) cannot be read, so no chapter has id `{id}` here:\n{}\nfix meta.yaml, then run `cargo xtask measure` again", problems.len(), problems.join("\n"))]
    MetaInvalid {
        /// The id asked for (or `the only measured chapter`).
        id: String,
        /// Every problem of the broken `meta.yaml` files, as the gate prints them.
        problems: Vec<String>,
    },
    /// The measured inputs have uncommitted changes: the gate would reject the records.
    #[error("the measured inputs of chapter `{id}` have uncommitted changes, and the gate rejects records measured so (`dirty: true`): {}; commit them, then run `cargo xtask measure` again (or pass --draft to measure a draft, whose records the gate reports until they are measured again)", files.join(", "))]
    Dirty {
        /// The chapter.
        id: String,
        /// The changed files, as git names them.
        files: Vec<String>,
    },
    /// The named chapter does not exist.
    #[error("no chapter has id `{id}` (known: {known}); pass one of the known ids")]
    UnknownId {
        /// The id asked for.
        id: String,
        /// The ids that exist.
        known: String,
    },
    /// The chapter has no `Cargo.toml`: its artifact is not a binary to run.
    #[error("chapter `{id}` is not measured: {} has no Cargo.toml; give its artifact a package with a `[[bin]]`", dir.display())]
    NotMeasurable {
        /// The chapter id.
        id: String,
        /// Its directory.
        dir: PathBuf,
    },
    /// The seeds or jobs given make no sense.
    #[error("{0}")]
    Usage(String),
    /// The code fingerprint cannot be computed.
    #[error("{0}; fix it, then run `cargo xtask measure` again")]
    Code(#[from] CodeError),
    /// The ledger cannot be updated.
    #[error("{}:{line}: {message}", ledger::LEDGER_FILE)]
    Ledger {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// `cargo build` failed, or did not say where the binary is.
    #[error("building the artifact failed: {0}; fix the build (`cargo build --release -p PACKAGE`), then run `cargo xtask measure` again")]
    Build(String),
    /// What the build read cannot be told from the files cargo and rustc wrote (another
    /// build into the same target directory may have replaced them meanwhile).
    #[error("cannot tell what the build read: {0} (another build into the same target directory may be rewriting it); run `cargo xtask measure` again when no other build is running")]
    BuildReads(String),
    /// A program could not be started.
    #[error("cannot run `{program}`: {source}; check that it is installed and on PATH")]
    Spawn {
        /// The program.
        program: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A seed's run failed or was killed.
    #[error("seed {seed} failed ({status}); nothing was written. Its output is in {}; the last lines of its stderr:\n{tail}", logs.display())]
    Run {
        /// The seed.
        seed: u64,
        /// How it ended.
        status: String,
        /// The last lines of its stderr.
        tail: String,
        /// Where its logs are.
        logs: PathBuf,
    },
    /// A seed's output cannot be made into a record.
    #[error("seed {seed}: {message}; nothing was written: fix the artifact's output, then run `cargo xtask measure` again")]
    Output {
        /// The seed.
        seed: u64,
        /// What is wrong.
        message: String,
    },
    /// The code changed while the loop ran.
    #[error("the code changed while the loop ran ({0}); nothing was written: run `cargo xtask measure` again when the code is settled")]
    Changed(String),
    /// A file could not be read or written.
    #[error("{}: {source}; check that it is readable and writable", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Shards could not be written, or do not merge; nothing was written.
    #[error("{0}; nothing was written")]
    Shard(Box<ShardError>),
}

impl From<ShardError> for MeasureError {
    fn from(e: ShardError) -> MeasureError {
        MeasureError::Shard(Box::new(e))
    }
}

impl MeasureError {
    /// 2 for usage and I/O problems (the tool could not run), 1 for everything the chapter
    /// or its run caused.
    pub fn exit_code(&self) -> u8 {
        match self {
            MeasureError::Read(_)
            | MeasureError::Ambiguous { .. }
            | MeasureError::UnknownId { .. }
            | MeasureError::MetaInvalid { .. }
            | MeasureError::NotMeasurable { .. }
            | MeasureError::Usage(_)
            | MeasureError::Spawn { .. }
            | MeasureError::Io { .. } => 2,
            MeasureError::Shard(e) => e.exit_code(),
            _ => 1,
        }
    }
}

/// Parse `0,1,2` into seeds (each once).
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let mut seeds = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        let seed: u64 =
            part.parse().map_err(|_| format!("`{part}` is not a seed; write seeds as 0,1,2"))?;
        if seeds.contains(&seed) {
            return Err(format!("seed {seed} is given twice"));
        }
        seeds.push(seed);
    }
    Ok(seeds)
}

/// The machine's logical cores.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> MeasureError + '_ {
    move |source| MeasureError::Io { path: path.to_path_buf(), source }
}

/// Find the chapter to measure.
fn pick(root: &Path, id: Option<&str>) -> Result<Chapter, MeasureError> {
    let (mut chapters, mut broken) = (Vec::new(), Vec::new());
    for loaded in load::load_all(root)? {
        match loaded {
            Ok(chapter) => chapters.push(chapter),
            Err(findings) => broken.extend(findings.iter().map(ToString::to_string)),
        }
    }
    // A chapter that cannot be read may be the one asked for: say why it cannot be.
    let unreadable =
        |id: &str| MeasureError::MetaInvalid { id: id.to_string(), problems: broken.clone() };
    let list = |cs: &[&Chapter]| {
        if cs.is_empty() {
            "none".to_string()
        } else {
            cs.iter().map(|c| c.id()).collect::<Vec<_>>().join(", ")
        }
    };
    match id {
        Some(id) => {
            let Some(chapter) = chapters.iter().find(|c| c.id() == id) else {
                if !broken.is_empty() {
                    return Err(unreadable(id));
                }
                return Err(MeasureError::UnknownId {
                    id: id.to_string(),
                    known: list(&chapters.iter().collect::<Vec<_>>()),
                });
            };
            if !code::is_measurable(chapter) {
                return Err(MeasureError::NotMeasurable {
                    id: id.to_string(),
                    dir: chapter.dir.clone(),
                });
            }
            Ok(chapter.clone())
        }
        None => {
            let measured: Vec<&Chapter> =
                chapters.iter().filter(|c| code::is_measurable(c)).collect();
            match measured.as_slice() {
                [one] if broken.is_empty() => Ok((*one).clone()),
                _ if !broken.is_empty() => Err(unreadable("the only measured chapter")),
                _ => Err(MeasureError::Ambiguous { known: list(&measured) }),
            }
        }
    }
}

/// The progress display: lines for events; on a terminal, also a status line redrawn in
/// place.
struct Progress {
    terminal: bool,
    drawn: bool,
}

impl Progress {
    fn new() -> Progress {
        Progress { terminal: std::io::stderr().is_terminal(), drawn: false }
    }

    fn line(&mut self, text: &str) {
        let mut err = std::io::stderr().lock();
        if self.drawn {
            let _ = write!(err, "\r\x1b[2K");
            self.drawn = false;
        }
        let _ = writeln!(err, "{text}");
    }

    fn status(&mut self, text: &str) {
        if self.terminal {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[2K{text}");
            let _ = err.flush();
            self.drawn = true;
        }
    }

    fn finish(&mut self) {
        if self.drawn {
            let _ = write!(std::io::stderr().lock(), "\r\x1b[2K");
            self.drawn = false;
        }
    }
}

/// A release build of the artifact: the run's own copy of the binary, and the files under
/// the root that the build read (relative to the root).
struct Built {
    exe: PathBuf,
    reads: BTreeSet<String>,
}

/// Build the artifact in release mode and read what the build read. The binary is copied
/// into `run_dir` and run from there: where cargo puts it is shared by every checkout that
/// builds into the same target directory, and another's build may replace it while the
/// seeds run.
fn build(
    root: &Path,
    inputs: &Inputs,
    run_dir: &Path,
    progress: &mut Progress,
) -> Result<Built, MeasureError> {
    let layout = own_layout(cargo_layout(root)?);
    let mut builds = 1;
    let taken = loop {
        match cargo_build(root, &layout, inputs, progress) {
            Err(MeasureError::BuildReads(why)) if builds < BUILDS => {
                progress.line(&format!("cannot tell what the build read ({why}): building again"));
                builds += 1;
            }
            taken => break taken?,
        }
    };
    let Some((shared, mut binary)) = taken.binary else {
        return Err(MeasureError::Build(format!("cargo built no binary named `{}`", inputs.bin)));
    };
    let dir = run_dir.join("bin");
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let exe = dir.join(shared.file_name().unwrap_or(inputs.bin.as_ref()));
    let mut copy = std::fs::File::create(&exe).map_err(io(&exe))?;
    std::io::copy(&mut binary, &mut copy).map_err(io(&exe))?;
    drop(copy);
    let permissions = binary.metadata().map_err(io(&shared))?.permissions();
    std::fs::set_permissions(&exe, permissions).map_err(io(&exe))?;
    Ok(Built { exe, reads: build_reads(root, &layout, &taken.dep_infos, &taken.rerun) })
}

/// How many times the artifact is built before losing what the build wrote to another
/// build into the same target directory is an error.
const BUILDS: u32 = 3;

/// What one `cargo build` wrote that the run needs, taken as cargo reports each unit,
/// while it still holds the target directory: once it is done, another checkout's build
/// may rewrite the units the two share.
#[derive(Default)]
struct Taken {
    /// The binary, where cargo reported it, open: the file this build made, whatever
    /// replaces it there.
    binary: Option<(PathBuf, std::fs::File)>,
    /// The text of the dep-info rustc wrote for each unit.
    dep_infos: Vec<String>,
    /// The files build scripts' runs named with `rerun-if-changed`.
    rerun: Vec<PathBuf>,
}

/// `cargo build --release -p PKG --bin BIN`, its diagnostics rendered on stderr; what it
/// built, taken as it reports it.
fn cargo_build(
    root: &Path,
    layout: &Layout,
    inputs: &Inputs,
    progress: &mut Progress,
) -> Result<Taken, MeasureError> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let target_dir = layout.target_dir.to_string_lossy();
    let args = [
        "build",
        "--release",
        "-p",
        &inputs.package,
        "--bin",
        &inputs.bin,
        "--message-format=json-render-diagnostics",
        "--target-dir",
        &target_dir,
    ];
    progress.line(&format!("building `{}` (cargo {})", inputs.bin, args[..6].join(" ")));
    let mut child = Command::new(&cargo)
        .args(args)
        .current_dir(root)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|source| MeasureError::Spawn {
            program: cargo.to_string_lossy().into_owned(),
            source,
        })?;
    let mut taken = Taken::default();
    // The first problem; cargo's output is read to its end all the same.
    let mut problem = None;
    let mut messages = cargo::Messages::default();
    if let Some(stdout) = child.stdout.take() {
        for line in BufReader::new(stdout).lines() {
            let line = line.map_err(|e| MeasureError::Build(e.to_string()));
            let message = line.map(|l| messages.read_line(&l, &inputs.bin));
            let took = message.and_then(|m| m.map_or(Ok(()), |m| take(&mut taken, m, layout)));
            problem = problem.or(took.err());
        }
    }
    let status = child.wait().map_err(|e| MeasureError::Build(e.to_string()))?;
    if !status.success() {
        return Err(MeasureError::Build(format!("cargo exited with {status}")));
    }
    problem.map_or(Ok(taken), Err)
}

/// Take what `message` reports into `taken`: a unit's dep-info, a build script run's
/// `rerun-if-changed` files, the binary and its unit's dep-info.
fn take(taken: &mut Taken, message: cargo::Message, layout: &Layout) -> Result<(), MeasureError> {
    let (crate_name, outputs) = match message {
        cargo::Message::ScriptRun { package_dir, out_dir } => {
            let rerun = cargo::rerun_if_changed(&out_dir);
            taken.rerun.extend(rerun.into_iter().map(|p| package_dir.join(p)));
            return Ok(());
        }
        cargo::Message::Unit(unit) => (unit.crate_name, unit.filenames),
        cargo::Message::Binary(shared) => {
            let binary = std::fs::File::open(&shared).map_err(io(&shared))?;
            let crate_name = shared.file_stem().unwrap_or_default().to_string_lossy();
            let crate_name = crate_name.replace('-', "_");
            // TARGET/<profile>/BIN is BUILD/<profile>/deps/BIN-HASH, copied up.
            let profile = shared.parent().and_then(|d| d.strip_prefix(&layout.target_dir).ok());
            let deps = profile.map(|p| layout.build_dir.join(p).join("deps"));
            let Some(unit) = deps.and_then(|d| cargo::binary_unit(&d, &crate_name, &binary)) else {
                return Err(MeasureError::BuildReads(format!(
                    "no unit under {} is the binary cargo reported at {}",
                    layout.build_dir.display(),
                    shared.display()
                )));
            };
            taken.binary = Some((shared, binary));
            (crate_name, vec![unit])
        }
    };
    let Some(path) = outputs.iter().find_map(|f| cargo::unit_dep_info(&crate_name, f)) else {
        let outputs: Vec<String> = outputs.iter().map(|f| f.display().to_string()).collect();
        return Err(MeasureError::BuildReads(format!(
            "no dep-info of `{crate_name}` is named beside what cargo reported ({})",
            outputs.join(", ")
        )));
    };
    let text = std::fs::read_to_string(&path).map_err(|e| {
        MeasureError::BuildReads(format!("rustc wrote no dep-info at {} ({e})", path.display()))
    })?;
    if !compiled::dep_info_is_whole(&text) {
        return Err(MeasureError::BuildReads(format!("{} is cut short", path.display())));
    }
    taken.dep_infos.push(text);
    Ok(())
}

/// Where the workspace at `root` builds (`cargo metadata`).
fn cargo_layout(root: &Path) -> Result<Layout, MeasureError> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(&cargo)
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .current_dir(root)
        .stdin(Stdio::null())
        .output()
        .map_err(|source| MeasureError::Spawn {
            program: cargo.to_string_lossy().into_owned(),
            source,
        })?;
    let layout = out.status.success().then(|| cargo::layout(&String::from_utf8_lossy(&out.stdout)));
    layout.flatten().ok_or_else(|| {
        let stderr = String::from_utf8_lossy(&out.stderr);
        MeasureError::Build(format!(
            "`cargo metadata` did not say where the workspace builds ({})",
            stderr.trim()
        ))
    })
}

/// Where this checkout's artifact is built: the target directory cargo would use, unless it
/// lies outside the workspace (a `CARGO_TARGET_DIR` several checkouts share), then a
/// directory of this checkout's own inside it. Cargo names a workspace's units by their
/// path inside the workspace and judges them fresh by file times, so a checkout sharing
/// units with another of different code could be handed the other's build, and record its
/// numbers under its own code's fingerprint. (A `build.build-dir` of its own is left as
/// configured.)
fn own_layout(layout: Layout) -> Layout {
    let inside = layout.target_dir.starts_with(&layout.workspace_root);
    if inside || layout.build_dir != layout.target_dir {
        return layout;
    }
    let checkout = Fingerprint::of(layout.workspace_root.to_string_lossy().as_bytes()).hex();
    let dir = layout.target_dir.join("chapterkit-checkouts").join(&checkout[..16]);
    Layout { target_dir: dir.clone(), build_dir: dir, workspace_root: layout.workspace_root }
}

/// Environment variables that change how cargo compiles without anything in the tree
/// saying so. The fingerprint covers the tree's `.cargo/config.toml`, so flags belong
/// there.
fn refuse_build_environment() -> Result<(), MeasureError> {
    for (key, value) in std::env::vars_os() {
        let key = key.to_string_lossy();
        let changes_build = matches!(
            key.as_ref(),
            "RUSTFLAGS"
                | "CARGO_ENCODED_RUSTFLAGS"
                | "CARGO_BUILD_RUSTFLAGS"
                | "RUSTC"
                | "CARGO_BUILD_RUSTC"
        ) || key.starts_with("CARGO_PROFILE_")
            || (key.starts_with("CARGO_TARGET_") && key.ends_with("_RUSTFLAGS"));
        if changes_build && !value.is_empty() {
            return Err(MeasureError::Usage(format!(
                "{key} is set, and it changes the build without the tree saying so, so the records could not be checked; unset it (put flags in the repository's .cargo/config.toml, which the code fingerprint covers)"
            )));
        }
    }
    Ok(())
}

/// The files under `root` (outside the target and build directories) that the build read,
/// relative to the root, as cargo's own `TARGET/release/BIN.d` lists them: every file the
/// `dep_infos` rustc wrote list, and the files build scripts' runs named (`rerun`).
fn build_reads(
    root: &Path,
    layout: &Layout,
    dep_infos: &[String],
    rerun: &[PathBuf],
) -> BTreeSet<String> {
    let generated: Vec<PathBuf> = [&layout.target_dir, &layout.build_dir]
        .iter()
        .map(|d| d.canonicalize().unwrap_or_else(|_| d.to_path_buf()))
        .collect();
    // rustc runs in the workspace root, and writes the paths under it relative to it.
    let listed = dep_infos.iter().flat_map(|text| compiled::dep_info(text));
    let files = listed.map(|f| layout.workspace_root.join(f)).chain(rerun.iter().cloned());
    let mut read = BTreeSet::new();
    for file in files {
        let file = file.canonicalize().unwrap_or(file);
        if generated.iter().any(|d| file.starts_with(d)) {
            continue;
        }
        if let Ok(rel) = file.strip_prefix(root) {
            read.insert(crate::paths::slash(rel));
        }
    }
    read
}

/// One seed's finished run.
struct Ran {
    dir: PathBuf,
    wall_seconds: f64,
}

/// One seed running.
struct Running {
    seed: u64,
    child: Child,
    started: Instant,
    dir: PathBuf,
}

fn describe(status: ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(signal) = status.signal() {
            return format!("killed by signal {signal}");
        }
    }
    match status.code() {
        Some(code) => format!("exit code {code}"),
        None => status.to_string(),
    }
}

fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    let start = all.len().saturating_sub(lines);
    let out = all[start..].iter().map(|l| format!("  {l}")).collect::<Vec<_>>().join("\n");
    if out.is_empty() {
        "  (nothing)".to_string()
    } else {
        out
    }
}

/// What runs one seed.
enum Runner {
    /// A cargo binary, run as `BIN --seed N --out DIR [ARGS...]`.
    Binary(PathBuf),
    /// A `measure: command` argv, run in `dir` with `{seed}` and `{out}` replaced.
    Command {
        /// The argv as meta.yaml gives it.
        argv: Vec<String>,
        /// The chapter directory.
        dir: PathBuf,
        /// The hook that reports what its Python processes read.
        observer: Observer,
        /// The modules the sources import from outside the repository.
        imports: Vec<String>,
    },
}

impl Runner {
    fn command(&self, seed: u64, out: &Path) -> Command {
        match self {
            Runner::Binary(exe) => {
                let mut command = Command::new(exe);
                command.args(["--seed", &seed.to_string(), "--out"]).arg(out);
                command
            }
            Runner::Command { argv, dir, observer, imports } => {
                let out = out.display().to_string();
                let args: Vec<String> = argv
                    .iter()
                    .map(|a| a.replace("{seed}", &seed.to_string()).replace("{out}", &out))
                    .collect();
                let mut command = Command::new(&args[0]);
                command.args(&args[1..]).current_dir(dir);
                observer.apply(&mut command, imports);
                command
            }
        }
    }

    fn program(&self) -> String {
        match self {
            Runner::Binary(exe) => exe.display().to_string(),
            Runner::Command { argv, .. } => argv.first().cloned().unwrap_or_default(),
        }
    }
}

/// The seeds of one run, each run with the artifact's arguments `args`, `jobs` at a time.
struct Batch<'a> {
    seeds: &'a [u64],
    args: &'a [String],
    jobs: usize,
}

/// Run every seed of `batch`. Stops (killing the other runs) at the first failure.
fn run_seeds(
    runner: &Runner,
    batch: &Batch,
    run_dir: &Path,
    progress: &mut Progress,
) -> Result<BTreeMap<u64, Ran>, MeasureError> {
    let threads = (cores() / batch.jobs).max(1);
    let mut pending: VecDeque<u64> = batch.seeds.iter().copied().collect();
    let mut running: Vec<Running> = Vec::new();
    let mut done: BTreeMap<u64, Ran> = BTreeMap::new();
    let total = batch.seeds.len();
    let mut last_draw = Instant::now() - Duration::from_secs(1);
    loop {
        while running.len() < batch.jobs {
            let Some(seed) = pending.pop_front() else { break };
            let started = start_seed(runner, seed, batch.args, threads, run_dir);
            let r = started.inspect_err(|_| kill_all(&mut running))?;
            progress.line(&format!(
                "seed {seed}: started (pid {}, RAYON_NUM_THREADS={threads})",
                r.child.id()
            ));
            running.push(r);
        }
        if running.is_empty() {
            break;
        }
        if let Err(e) = reap(&mut running, &mut done, total, progress) {
            kill_all(&mut running);
            progress.finish();
            return Err(e);
        }
        if last_draw.elapsed() >= Duration::from_secs(1) && !running.is_empty() {
            let now: Vec<String> = running
                .iter()
                .map(|r| format!("seed {} ({:.0} s)", r.seed, r.started.elapsed().as_secs_f64()))
                .collect();
            progress.status(&format!(
                "[{}/{total} done] running {}; {} waiting",
                done.len(),
                now.join(", "),
                pending.len()
            ));
            last_draw = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    progress.finish();
    Ok(done)
}

/// Start the run of `seed`: its stdout and stderr logged in its directory under `run_dir`,
/// its output in `out/` there.
fn start_seed(
    runner: &Runner,
    seed: u64,
    args: &[String],
    threads: usize,
    run_dir: &Path,
) -> Result<Running, MeasureError> {
    let dir = run_dir.join(format!("seed{seed}"));
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let stdout = std::fs::File::create(dir.join("stdout.log")).map_err(io(&dir))?;
    let stderr = std::fs::File::create(dir.join("stderr.log")).map_err(io(&dir))?;
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).map_err(io(&out_dir))?;
    let mut command = runner.command(seed, &out_dir);
    command
        .args(args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr);
    let child = command
        .spawn()
        .map_err(|source| MeasureError::Spawn { program: runner.program(), source })?;
    Ok(Running { seed, child, started: Instant::now(), dir })
}

/// Move the runs that ended from `running` into `done`; a failed one is the error.
fn reap(
    running: &mut Vec<Running>,
    done: &mut BTreeMap<u64, Ran>,
    total: usize,
    progress: &mut Progress,
) -> Result<(), MeasureError> {
    let mut i = 0;
    while i < running.len() {
        let Some(status) = running[i].child.try_wait().map_err(io(&running[i].dir))? else {
            i += 1;
            continue;
        };
        let r = running.swap_remove(i);
        let wall_seconds = r.started.elapsed().as_secs_f64();
        if !status.success() {
            return Err(MeasureError::Run {
                seed: r.seed,
                status: describe(status),
                tail: tail(&r.dir.join("stderr.log"), 15),
                logs: r.dir.clone(),
            });
        }
        progress.line(&format!(
            "seed {}: done in {wall_seconds:.1} s ({}/{total})",
            r.seed,
            done.len() + 1
        ));
        done.insert(r.seed, Ran { dir: r.dir.join("out"), wall_seconds });
    }
    Ok(())
}

fn kill_all(running: &mut [Running]) {
    for r in running.iter_mut() {
        let _ = r.child.kill();
        let _ = r.child.wait();
    }
}

/// What the machine and the tree are.
struct Machine {
    rustc: String,
    target: String,
    cpu: String,
    cores: u64,
    date: String,
    commit: String,
    dirty: bool,
    /// The measured inputs git says have uncommitted changes (empty outside git).
    changed: Vec<String>,
}

fn output(program: &str, args: &[&str], dir: &Path) -> Option<String> {
    let out = Command::new(program).args(args).current_dir(dir).stdin(Stdio::null()).output();
    out.ok().filter(|o| o.status.success()).map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
}

/// Today (UTC), `YYYY-MM-DD`.
pub fn today() -> String {
    time::OffsetDateTime::now_utc().date().to_string()
}

fn machine(root: &Path, inputs: &Inputs) -> Machine {
    let rustc_bin = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".to_string());
    let version = output(&rustc_bin, &["-vV"], root).unwrap_or_default();
    let rustc = version.lines().next().unwrap_or("unknown").to_string();
    let target = version
        .lines()
        .find_map(|l| l.strip_prefix("host: "))
        .unwrap_or(std::env::consts::ARCH)
        .to_string();
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .or_else(|| output("sysctl", &["-n", "machdep.cpu.brand_string"], root))
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".to_string());
    let commit = output("git", &["rev-parse", "HEAD"], root).map(|s| s.trim().to_string());
    let (commit, dirty, changed) = match commit {
        Some(commit) if !commit.is_empty() => {
            let mut args = vec!["status", "--porcelain", "--untracked-files=all", "--"];
            args.extend(inputs.paths.iter().map(String::as_str));
            let status = output("git", &args, root);
            let dirty = status.as_ref().is_none_or(|s| !s.trim().is_empty());
            // `XY path` (or `XY old -> new`): the path git names.
            let changed = status
                .unwrap_or_default()
                .lines()
                .filter_map(|l| l.get(3..))
                .map(|p| p.rsplit(" -> ").next().unwrap_or(p).to_string())
                .collect();
            (commit, dirty, changed)
        }
        _ => ("unknown".to_string(), true, Vec::new()),
    };
    Machine { rustc, target, cpu, cores: cores() as u64, date: today(), commit, dirty, changed }
}

fn read_json(path: &Path, seed: u64) -> Result<Value, MeasureError> {
    let bytes = std::fs::read(path).map_err(|e| MeasureError::Output {
        seed,
        message: format!("the artifact did not write {} ({e})", path.display()),
    })?;
    serde_json::from_slice(&bytes).map_err(|e| MeasureError::Output {
        seed,
        message: format!("{} is not JSON ({e})", path.display()),
    })
}

/// `a` and `b` compared field by field: one line per difference.
fn diff(path: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let sub = format!("{path}.{k}");
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => diff(&sub, p, q, out),
                    (Some(p), None) => out.push(format!("{sub}: committed {p}, now absent")),
                    (None, Some(q)) => out.push(format!("{sub}: committed absent, now {q}")),
                    (None, None) => {}
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                diff(&format!("{path}[{i}]"), p, q, out);
            }
        }
        _ if a != b => out.push(format!("{path}: committed {a}, now {b}")),
        _ => {}
    }
}

/// The experiments meta.yaml declares for the chapter `chapter` names (the one a run of
/// `chapter` measures), by name.
pub fn experiments(root: &Path, chapter: Option<&str>) -> Result<Vec<String>, MeasureError> {
    let root = root.canonicalize().map_err(io(root))?;
    Ok(pick(&root, chapter)?.meta.experiments.into_keys().collect())
}

/// Measure the chapter's own run, then write its records and `tier`'s ledger row into
/// the tree the way the CI matrix does: each job's seeds become a shard in the run's
/// directory, and the shards are merged ([`shard::merge`]).
pub fn record(opts: &Options, tier: &Tier) -> Result<Written, MeasureError> {
    let mut fresh = measure(opts, Which::Chapter, "measuring")?;
    let n = opts.jobs.min(fresh.records.len()).max(1);
    let mut dirs = Vec::new();
    for k in 0..n {
        let part: BTreeMap<u64, Record> = fresh
            .records
            .iter()
            .enumerate()
            .filter(|(i, _)| i % n == k)
            .map(|(_, (seed, r))| (*seed, r.clone()))
            .collect();
        let dir = fresh.run_dir.join("shards").join(format!("shard{k}"));
        write_shard(&fresh, &dir, tier, &part)?;
        dirs.push(dir);
    }
    fresh.progress.line(&format!("merging {n} shard(s) into the tree"));
    let merged = shard::merge(&MergeOptions {
        root: fresh.root.clone(),
        shards: dirs,
        seeds: Some(fresh.seeds.clone()),
        records_tier: Some(tier.name().to_string()),
    })?;
    // (The kept files came into the tree with their record, from its shard.)
    fresh.finish();
    Ok(Written {
        records: merged.records,
        untouched: merged.untouched,
        rows: merged.rows,
        chapters: merged.chapters,
    })
}

/// Measure the chapter's own run, then write its records as the shard `dir` of `tier`
/// ([`shard::write`]); nothing in the tree.
pub fn record_as_shard(opts: &Options, tier: &Tier, dir: &Path) -> Result<Manifest, MeasureError> {
    // Refused before the run rather than after it (the write checks again).
    shard::check_empty(dir)?;
    let fresh = measure(opts, Which::Chapter, "measuring")?;
    let manifest = write_shard(&fresh, dir, tier, &fresh.records)?;
    fresh.finish();
    Ok(manifest)
}

/// `records` of `fresh` as the shard `dir` of `tier`, with the files the default seed's
/// record keeps.
fn write_shard(
    fresh: &Fresh,
    dir: &Path,
    tier: &Tier,
    records: &BTreeMap<u64, Record>,
) -> Result<Manifest, MeasureError> {
    let manifest = shard::write(dir, tier.name(), records)?;
    let default_seed = fresh.chapter.meta.default_seed.unwrap_or(0);
    if let (Some(record), Some(r)) = (records.get(&default_seed), fresh.ran.get(&default_seed)) {
        shard::write_kept(dir, fresh.chapter.id(), &r.dir, &record.provenance.kept)?;
    }
    Ok(manifest)
}

/// Measure the experiment `name`, then write its records into `measured/<name>/`, each
/// atomically once every run has succeeded; the chapter's own records and the ledger are
/// not touched.
pub fn experiment(opts: &Options, name: &str) -> Result<Written, MeasureError> {
    let fresh = measure(opts, Which::Experiment(name), "measuring")?;
    let chapter = &fresh.chapter;
    let mut written = Vec::new();
    for (seed, record) in &fresh.records {
        let rel = chapter.dir.join(measured::experiment_key_of(name, *seed));
        let path = fresh.root.join(&rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io(dir))?;
        }
        crate::atomic::write(&path, record.to_json().as_bytes()).map_err(io(&path))?;
        written.push(rel);
    }
    let untouched = measured::load_experiment(chapter, name)
        .map_err(io(&chapter.dir))?
        .into_iter()
        .filter(|r| !fresh.records.contains_key(&r.seed))
        .map(|r| r.repo_path)
        .collect();
    let chapters = vec![chapter.id().to_string()];
    fresh.finish();
    Ok(Written { records: written, untouched, rows: Vec::new(), chapters })
}

/// Rerun `which` and compare each fresh record with the committed one field by field
/// (`metrics`, the code fingerprint and the kept files; not dates or wall times). Nothing
/// is written.
pub fn verify(opts: &Options, which: Which) -> Result<Verdict, MeasureError> {
    let fresh = measure(opts, which, VERIFYING)?;
    let mut differences = Vec::new();
    let mut missing = Vec::new();
    for (&seed, record) in &fresh.records {
        let key = match which {
            Which::Chapter => measured::key_of(seed),
            Which::Experiment(name) => measured::experiment_key_of(name, seed),
        };
        let rel = fresh.chapter.dir.join(key);
        let Ok(bytes) = std::fs::read(fresh.root.join(&rel)) else {
            differences.push(format!("seed{seed}: there is no committed {}", rel.display()));
            missing.push(seed);
            continue;
        };
        differences.extend(compare(&bytes, &rel, fresh.chapter.id(), record));
    }
    let records = fresh.records.len();
    fresh.finish();
    Ok(if differences.is_empty() {
        Verdict::Verified { records }
    } else {
        Verdict::Differs { differences, missing }
    })
}

/// The committed record `bytes` (the file `rel`) compared with the `fresh` one of its
/// chapter `id`: one line per difference, each naming the seed.
fn compare(bytes: &[u8], rel: &Path, id: &str, fresh: &Record) -> Vec<String> {
    let seed = fresh.seed;
    let committed = match measured::parse(bytes, id, seed) {
        Ok(committed) => committed,
        Err(LineError { line, message }) => {
            return vec![format!("seed{seed}: {}:{line}: {message}", rel.display())]
        }
    };
    let mut out = Vec::new();
    diff("metrics", &committed.metrics, &fresh.metrics, &mut out);
    let code = |r: &Record| serde_json::to_value(&r.provenance.code).unwrap_or(Value::Null);
    diff("provenance.code", &code(&committed), &code(fresh), &mut out);
    let kept = |r: &Record| serde_json::json!(r.provenance.kept);
    diff("provenance.kept", &kept(&committed), &kept(fresh), &mut out);
    out.into_iter().map(|d| format!("seed{seed}: {d}")).collect()
}

/// What `verify` measures for, on the progress display: it writes nothing, so a tree with
/// uncommitted changes is measured too.
const VERIFYING: &str = "verifying";

/// A finished run: every seed ran, the code did not change meanwhile, and each seed's
/// record is made. Nothing is written yet.
struct Fresh {
    root: PathBuf,
    chapter: Chapter,
    /// The seeds it ran.
    seeds: Vec<u64>,
    records: BTreeMap<u64, Record>,
    /// Each seed's run (its output directory holds the files its record keeps).
    ran: BTreeMap<u64, Ran>,
    /// The run's directory under `target/measure/`: the binary, each seed's logs and
    /// output, shards.
    run_dir: PathBuf,
    progress: Progress,
}

impl Fresh {
    /// The records are written: the run's directory goes.
    fn finish(self) {
        let _ = std::fs::remove_dir_all(&self.run_dir);
    }
}

/// Run `which` of the chapter `opts` names (see the module docs): every check, the build,
/// each seed's run, and its record. `verb` says what for, on the progress display.
fn measure(opts: &Options, which: Which, verb: &str) -> Result<Fresh, MeasureError> {
    if opts.jobs == 0 {
        return Err(MeasureError::Usage("--jobs must be at least 1".to_string()));
    }
    let root = opts.root.canonicalize().map_err(io(&opts.root))?;
    let chapter = pick(&root, opts.chapter.as_deref())?;
    let (seeds, args) = seeds_and_args(&chapter, opts, which)?;
    let inputs = code::inputs(&chapter)?;
    let ledger = ledger::load(&root).map_err(io(Path::new(ledger::LEDGER_FILE)))?;
    if let Some(p) = ledger.problems.iter().find(|p| p.chapter.is_none()) {
        return Err(MeasureError::Ledger { line: p.line, message: p.message.clone() });
    }
    // Refused before the first seed runs: the gate would reject what the runs write. (A
    // rerun that writes nothing, and a tree outside git, are measured as they are.)
    let before = machine(&root, &inputs);
    if before.dirty && !before.changed.is_empty() && !opts.draft && verb != VERIFYING {
        return Err(MeasureError::Dirty { id: chapter.id().to_string(), files: before.changed });
    }

    let mut progress = Progress::new();
    progress.line(&format!(
        "{verb} {}: seeds {} on {} core(s), {} at a time",
        chapter.id(),
        seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(","),
        cores(),
        opts.jobs
    ));
    let run_dir = root.join("target").join("measure");
    let run_dir = run_dir.join(format!("{}-{}", chapter.id(), std::process::id()));
    let (runner, walked, inputs) = runner(&root, &chapter, inputs, &run_dir, &mut progress)?;
    let batch = Batch { seeds: &seeds, args: &args, jobs: opts.jobs };
    let ran = run_seeds(&runner, &batch, &run_dir, &mut progress)?;
    check_unchanged(&chapter, &walked)?;
    let inputs = match &runner {
        Runner::Command { observer, .. } => observed_inputs(&root, &chapter, inputs, observer)?,
        Runner::Binary(_) => inputs,
    };
    // Dirty or not, over every input, the run's observed reads included.
    let machine = machine(&root, &inputs);
    let default_seed = chapter.meta.default_seed.unwrap_or(0);
    let mut records = BTreeMap::new();
    for (&seed, r) in &ran {
        let mut record = record_of(&chapter, &inputs, &machine, (seed, r), &args)?;
        if seed == default_seed && which == Which::Chapter {
            record.provenance.kept = crate::measurement::kept::collect(&chapter, &r.dir)
                .map_err(|e| MeasureError::Output { seed, message: e.message })?;
        }
        measured::check_metrics(&record.metrics).map_err(|message| MeasureError::Output {
            seed,
            message: format!("metrics.json cannot be a record: {message}"),
        })?;
        records.insert(seed, record);
    }
    Ok(Fresh { root, chapter, seeds, records, ran, run_dir, progress })
}

/// The seeds and the artifact's arguments of `which`: an experiment's args before the
/// given ones, and its seeds unless seeds are given.
fn seeds_and_args(
    chapter: &Chapter,
    opts: &Options,
    which: Which,
) -> Result<(Vec<u64>, Vec<String>), MeasureError> {
    let (seeds, args) = match which {
        Which::Chapter => (opts.seeds.clone(), opts.args.clone()),
        Which::Experiment(name) => {
            let Some(experiment) = chapter.meta.experiments.get(name) else {
                let known: Vec<&str> =
                    chapter.meta.experiments.keys().map(String::as_str).collect();
                let known = if known.is_empty() { "none".to_string() } else { known.join(", ") };
                return Err(MeasureError::Usage(format!(
                    "chapter `{}` has no experiment `{name}` (its experiments: {known}); declare it under `experiments:` in {}",
                    chapter.id(),
                    chapter.meta_path().display()
                )));
            };
            let seeds =
                if opts.seeds.is_empty() { experiment.seeds.clone() } else { opts.seeds.clone() };
            (seeds, experiment.args.iter().chain(&opts.args).cloned().collect())
        }
    };
    if seeds.is_empty() {
        return Err(MeasureError::Usage("give at least one seed: --seeds 0,1,2".to_string()));
    }
    Ok((seeds, args))
}

/// What runs each seed: a `measure:` command as meta.yaml gives it, or the artifact, built
/// in release mode. With the inputs as the walk finds them (after the build, which may
/// have brought Cargo.lock up to date): the code that must not change while the seeds
/// run; and as the build read them: the records'.
fn runner(
    root: &Path,
    chapter: &Chapter,
    inputs: Inputs,
    run_dir: &Path,
    progress: &mut Progress,
) -> Result<(Runner, Inputs, Inputs), MeasureError> {
    if let Some(argv) = &inputs.command {
        refuse_bytecode(root, chapter, &inputs)?;
        let observer = Observer::new(run_dir).map_err(io(run_dir))?;
        let imports = inputs.imports.outside.keys().cloned().collect();
        let runner =
            Runner::Command { argv: argv.clone(), dir: chapter.abs_dir(), observer, imports };
        return Ok((runner, inputs.clone(), inputs));
    }
    refuse_build_environment()?;
    let built = build(root, &inputs, run_dir, progress)?;
    let walked = code::inputs(chapter)?;
    let inputs = walked.clone().with_build_reads(root, &built.reads)?;
    Ok((Runner::Binary(built.exe), walked, inputs))
}

/// Refuse to run a `measure:` command while compiled Python (`__pycache__`, `.pyc`) lies in
/// the course tree (`chapter/`) or beside a source of the measurement: a `.pyc` runs
/// instead of its source, or without one, and its hash need not be checked.
fn refuse_bytecode(root: &Path, chapter: &Chapter, inputs: &Inputs) -> Result<(), MeasureError> {
    let course = Path::new(crate::tree::chapter::CHAPTERS_DIR);
    let found = bytecode_in(root, course, inputs);
    if found.is_empty() {
        return Ok(());
    }
    Err(MeasureError::Usage(format!(
        "compiled Python lies in the course tree ({}), and a run could import it instead of the sources the records name; delete it (`find chapter -name __pycache__ -prune -exec rm -r {{}} + -o -name '*.pyc' -delete`), set PYTHONDONTWRITEBYTECODE=1 when you run Python by hand, then run `cargo xtask measure {}` again",
        crate::diagnostics::first_of(&found, 6),
        chapter.id()
    )))
}

/// Every `__pycache__` directory and `.pyc` file under `deep` (a directory relative to
/// the root, searched whole) and beside the sources of `inputs`, relative to the root.
pub fn bytecode_in(root: &Path, deep: &Path, inputs: &Inputs) -> Vec<String> {
    let mut dirs: BTreeSet<PathBuf> = BTreeSet::new();
    dirs.insert(deep.to_path_buf());
    for file in inputs.files.keys().filter(|k| !k.contains('#')) {
        if let Some(parent) = Path::new(file).parent() {
            dirs.insert(parent.to_path_buf());
        }
    }
    let mut found = BTreeSet::new();
    for dir in &dirs {
        // `deep` whole; a source's own directory only.
        let depth = if dir.as_path() == deep { usize::MAX } else { 1 };
        let walker = walkdir::WalkDir::new(root.join(dir)).max_depth(depth);
        for entry in walker.into_iter().flatten() {
            let name = entry.file_name().to_string_lossy();
            let compiled = (entry.file_type().is_dir() && name == "__pycache__")
                || (entry.file_type().is_file()
                    && (name.ends_with(".pyc") || name.ends_with(".pyo")));
            if compiled {
                if let Ok(rel) = entry.path().strip_prefix(root) {
                    found.insert(crate::paths::slash(rel));
                }
            }
        }
    }
    found.into_iter().collect()
}

/// `inputs` as the run of a `measure:` command read them: every file of the repository
/// its Python processes opened or imported is hashed too (a module the import walk found
/// but no process imported is [`code::UNREAD`]), and the interpreter's and the imported
/// packages' versions are its dependencies. A run that reported nothing is a Python run
/// only when its command names Python (then it is an error); a command of another
/// language keeps its `sources:`.
fn observed_inputs(
    root: &Path,
    chapter: &Chapter,
    inputs: Inputs,
    observer: &Observer,
) -> Result<Inputs, MeasureError> {
    let observed = observer.collect().map_err(io(&observer.own()))?;
    let argv = inputs.command.clone().unwrap_or_default();
    if observed.processes == 0 {
        if argv.first().is_some_and(|a| crate::measurement::pyimports::is_python(a)) {
            return Err(MeasureError::Usage(format!(
                "`{}` ran, but no Python process of it reported what it read: the tool observes a Python run through a `sitecustomize` module it puts on PYTHONPATH, which `-I`, `-E` and `-S` switch off; run the script as `python3 FILE ...`",
                argv.join(" ")
            )));
        }
        return Ok(inputs);
    }
    // A process that leaves with `os._exit` (a forked worker) reports what it read, not
    // its packages; the run's own must end normally.
    if observed.ended == 0 {
        return Err(MeasureError::Usage(format!(
            "none of the run's {} Python process(es) ended normally, so none reported the packages it imported (an `os._exit`, or a process killed); end the program normally, then run `cargo xtask measure` again",
            observed.processes
        )));
    }
    // The run's own directory, and the chapter's records (outputs of earlier runs), are
    // not inputs.
    let records = chapter.abs_dir().join(measured::MEASURED_DIR);
    let read = observed.in_repository(root, &[observer.own(), records]);
    let compiled: Vec<String> =
        read.iter().filter(|f| f.ends_with(".pyc") || f.ends_with(".pyo")).cloned().collect();
    if !compiled.is_empty() {
        return Err(MeasureError::Usage(format!(
            "the run imported compiled Python from the repository ({}), not a source the records could name; delete it and commit its source instead, then run `cargo xtask measure` again",
            compiled.join(", ")
        )));
    }
    let mut inputs = inputs.with_build_reads(root, &read)?;
    let versions: Vec<&String> = observed.python.iter().collect();
    if let [one] = versions.as_slice() {
        inputs.dependencies.insert("python".to_string(), (*one).clone());
    } else if versions.len() > 1 {
        return Err(MeasureError::Usage(format!(
            "the run's Python processes ran different interpreters ({}); run one",
            observed.python.iter().cloned().collect::<Vec<_>>().join(", ")
        )));
    }
    for (dist, version) in &observed.packages {
        inputs.dependencies.insert(dist.clone(), version.clone());
    }
    Ok(inputs)
}

/// Fail unless the code is what it was when the seeds started.
fn check_unchanged(chapter: &Chapter, walked: &Inputs) -> Result<(), MeasureError> {
    let after = code::inputs(chapter)?;
    if after == *walked {
        return Ok(());
    }
    let changes = walked.fingerprint("").changes(&after.fingerprint(""));
    let changes: Vec<String> = changes.iter().map(ToString::to_string).collect();
    Err(MeasureError::Changed(changes.join("; ")))
}

/// The record of the run `r` of `seed`, from what it wrote (`metrics.json`, and
/// `timings.json`, optional for a `measure:` command) and where it ran.
fn record_of(
    chapter: &Chapter,
    inputs: &Inputs,
    machine: &Machine,
    (seed, r): (u64, &Ran),
    args: &[String],
) -> Result<Record, MeasureError> {
    let metrics = read_json(&r.dir.join("metrics.json"), seed)?;
    let timings = match inputs.command {
        Some(_) if !r.dir.join("timings.json").exists() => Value::Object(Default::default()),
        _ => read_json(&r.dir.join("timings.json"), seed)?,
    };
    let Some(config) = metrics.get("config") else {
        let message = "metrics.json has no `config`".to_string();
        return Err(MeasureError::Output { seed, message });
    };
    if config.get("seed").is_some_and(|s| s.as_u64() != Some(seed)) {
        let message = format!("metrics.json says it ran seed {}", config["seed"]);
        return Err(MeasureError::Output { seed, message });
    }
    let provenance = Provenance {
        code: inputs.fingerprint(&measured::config_hash(config)),
        command: command_of(chapter, inputs, seed, args),
        rustc: machine.rustc.clone(),
        target: machine.target.clone(),
        cpu: machine.cpu.clone(),
        cores: machine.cores,
        date: machine.date.clone(),
        commit: machine.commit.clone(),
        dirty: machine.dirty,
        wall_seconds: r.wall_seconds,
        timings,
        kept: BTreeMap::new(),
    };
    Ok(Record { schema: SCHEMA, chapter: chapter.id().to_string(), seed, provenance, metrics })
}

/// The command that reruns `seed`, as a record gives it.
fn command_of(chapter: &Chapter, inputs: &Inputs, seed: u64, args: &[String]) -> String {
    let mut command = match &inputs.command {
        Some(argv) => {
            let argv: Vec<String> =
                argv.iter().map(|a| a.replace("{seed}", &seed.to_string())).collect();
            format!("cd {} && {}", chapter.dir.display(), argv.join(" "))
        }
        None => {
            let mut command = format!("cargo run --release -p {}", inputs.package);
            if inputs.bin != inputs.package {
                command.push_str(&format!(" --bin {}", inputs.bin));
            }
            format!("{command} -- --seed {seed}")
        }
    };
    for a in args {
        command.push(' ');
        command.push_str(a);
    }
    command
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse_and_repeat_is_an_error() {
        assert_eq!(parse_seeds("0,1,2").unwrap(), vec![0, 1, 2]);
        assert_eq!(parse_seeds(" 7 ").unwrap(), vec![7]);
        assert!(parse_seeds("0,0").unwrap_err().contains("twice"));
        assert!(parse_seeds("a").is_err());
    }

    #[test]
    fn today_is_a_ledger_date() {
        assert!(ledger::is_date(&today()));
    }

    #[test]
    fn diffs_name_every_field() {
        let a = serde_json::json!({"points": [{"k": 43, "rate": 0.215}], "x": 1});
        let b = serde_json::json!({"points": [{"k": 44, "rate": 0.215}], "y": 1});
        let mut out = Vec::new();
        diff("metrics", &a, &b, &mut out);
        assert_eq!(
            out,
            vec![
                "metrics.points[0].k: committed 43, now 44",
                "metrics.x: committed 1, now absent",
                "metrics.y: committed absent, now 1",
            ]
        );
    }
}

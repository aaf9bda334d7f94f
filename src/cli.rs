//! The commands, the top layer: what the two binaries share (root discovery, the gate's
//! and the renderer's command bodies, exit codes: 0 clean, 1 findings, 2 the tool could
//! not run), the gate's walk over every chapter ([`check`]), `new` ([`new`]) and `serve`
//! ([`serve`]).

/// `println!` in the words of the program that runs (see [`crate::diagnostics::spoken`]).
macro_rules! say {
    ($($t:tt)*) => { println!("{}", $crate::diagnostics::spoken(&format!($($t)*))) };
}

/// `eprintln!` in the words of the program that runs.
macro_rules! say_err {
    ($($t:tt)*) => { eprintln!("{}", $crate::diagnostics::spoken(&format!($($t)*))) };
}

pub mod app;
pub mod check;
pub mod init;
pub mod new;
pub mod serve;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::cli::check::Format;
use crate::diagnostics::Finding;
use crate::measurement::{measure, shard};
use crate::model::snapshot::{self, Shared, Snapshot};
use crate::page::render::{self, RenderContext, RenderError};
use crate::page::site;
use crate::tree::chapter::{Chapter, ReadError};

/// Why a command could not run (exit code 2), or a request for help/version output.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad command-line usage, or `--help` / `--version` (printed by clap itself).
    #[error("{0}")]
    Usage(#[from] clap::Error),
    /// The gate could not run.
    #[error(transparent)]
    Check(#[from] check::CheckError),
    /// The chapters could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Rendering failed for a reason other than the chapter's content.
    #[error(transparent)]
    Render(RenderError),
    /// `render-chapter` was given an id no chapter has.
    #[error("no chapter has id `{id}` (known: {known}); pass one of the known ids")]
    UnknownId {
        /// The id asked for.
        id: String,
        /// The ids that exist.
        known: String,
    },
    /// The current directory cannot be read.
    #[error("cannot read the current directory: {0}; pass --root DIR")]
    Cwd(std::io::Error),
    /// Standard output could not be written.
    #[error("cannot write the report: {0}")]
    Output(std::io::Error),
    /// A measure run failed; nothing was written.
    #[error(transparent)]
    Measure(#[from] crate::measurement::measure::MeasureError),
    /// The matrix cannot be listed.
    #[error(transparent)]
    Matrix(Box<crate::measurement::shard::ShardError>),
    /// git could not say what changed since a revision.
    #[error("git diff against `{rev}` failed: {message}; pass a revision this repository has (with its history fetched)")]
    Git {
        /// The revision.
        rev: String,
        /// git's explanation.
        message: String,
    },
    /// `serve` could not start or watch.
    #[error(transparent)]
    Serve(#[from] crate::cli::serve::ServeError),
    /// `build-demo` failed.
    #[error(transparent)]
    Demo(crate::measurement::demo::DemoError),
    /// `new` refused or failed; nothing was written.
    #[error(transparent)]
    New(#[from] crate::cli::new::NewError),
}

/// Print the ids of the measured chapters whose measured inputs or records differ
/// between `since` and the working tree, one per line (what CI re-verifies).
pub fn changed(root_dir: Option<PathBuf>, since: &str) -> Result<ExitCode, Error> {
    let root = root(root_dir)?;
    let (chapters, broken) = split(crate::tree::load::load_all(&root)?);
    // A chapter that cannot be read cannot be compared: say why (the gate fails on it).
    for finding in &broken {
        say_err!("{finding}");
    }
    for chapter in chapters {
        // A chapter with records is measured whatever its meta.yaml says (the gate
        // reports one that cannot be measured again).
        let has_records =
            chapter.abs_dir().join(crate::measurement::measured::MEASURED_DIR).exists();
        if !crate::measurement::code::is_measurable(&chapter) && !has_records {
            continue;
        }
        // (A chapter whose code cannot be read is its whole directory: the gate reports it,
        // and verifying it is what CI should do.)
        let paths = crate::measurement::measured::watched_paths(&chapter);
        let out = std::process::Command::new("git")
            .args(["diff", "--name-only", since, "--"])
            .args(&paths)
            .current_dir(&root)
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| Error::Git { rev: since.to_string(), message: e.to_string() })?;
        if !out.status.success() {
            let message = String::from_utf8_lossy(&out.stderr).trim().to_string();
            return Err(Error::Git { rev: since.to_string(), message });
        }
        if !out.stdout.is_empty() {
            say!("{}", chapter.id());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Build the WebAssembly demo of the chapter `id` (or of every chapter with a demo
/// crate) and write it, with its provenance, into the chapter's `demo/`.
pub fn build_demo(root_dir: Option<PathBuf>, id: Option<String>) -> Result<ExitCode, Error> {
    let root = root(root_dir)?;
    let root = root.canonicalize().map_err(|_| ReadError::Root { path: root.clone() })?;
    let (chapters, broken) = split(crate::tree::load::load_all(&root)?);
    let with_demo: Vec<_> = chapters
        .iter()
        .filter(|c| id.as_deref().is_none_or(|id| c.id() == id))
        .filter(|c| crate::measurement::demo::crate_dir(c).is_some())
        .collect();
    if with_demo.is_empty() && !broken.is_empty() {
        // The chapter asked for may be one that cannot be read: say why it cannot be.
        for finding in &broken {
            say_err!("{finding}");
        }
        return Err(Error::Demo(crate::measurement::demo::DemoError::NoDemo(format!(
            "{} chapter(s) cannot be read (above); fix them, then run `cargo xtask build-demo` again",
            broken.len()
        ))));
    }
    if with_demo.is_empty() {
        let which = id.map_or("No chapter".to_string(), |id| format!("Chapter `{id}`"));
        return Err(Error::Demo(crate::measurement::demo::DemoError::NoDemo(format!(
            "{which} has a demo crate (`{}/Cargo.toml` in the chapter directory); add one, or pass the id of a chapter that has one",
            crate::measurement::demo::DEMO_DIR
        ))));
    }
    for chapter in with_demo {
        let record = crate::measurement::demo::build(chapter).map_err(Error::Demo)?;
        let dir = chapter.dir.join(crate::measurement::demo::DEMO_DIR);
        say!(
            "{}: wrote {}/{} ({} sources); commit {}/",
            chapter.id(),
            dir.display(),
            record.wasm,
            record.files.len(),
            dir.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The chapters that loaded, and every problem of those that did not.
fn split(loaded: Vec<Result<Chapter, Vec<Finding>>>) -> (Vec<Chapter>, Vec<Finding>) {
    let (mut chapters, mut broken) = (Vec::new(), Vec::new());
    for chapter in loaded {
        match chapter {
            Ok(chapter) => chapters.push(chapter),
            Err(findings) => broken.extend(findings),
        }
    }
    (chapters, broken)
}

/// The repository root: `root` if given, otherwise found from the current directory.
pub fn root(root: Option<PathBuf>) -> Result<PathBuf, Error> {
    match root {
        Some(root) => Ok(root),
        None => Ok(crate::tree::chapter::find_root(&std::env::current_dir().map_err(Error::Cwd)?)),
    }
}

/// Run the gate and print its report to stdout: exit 0 when clean, 1 on findings.
pub fn check(root_dir: Option<PathBuf>, format: Format) -> Result<ExitCode, Error> {
    let report = check::run(&root(root_dir)?)?;
    let mut out = std::io::stdout().lock();
    report.write(format, &mut out).map_err(Error::Output)?;
    out.flush().map_err(Error::Output)?;
    Ok(if report.is_clean() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// Render the chapters named by `ids` (all when empty) into `out` (default
/// `ROOT/target/site`). Exit 0 when all rendered, 1 when a chapter has problems.
pub fn render(
    root_dir: Option<PathBuf>,
    ids: &[String],
    out: Option<PathBuf>,
) -> Result<ExitCode, Error> {
    let root = root(root_dir)?;
    let out_dir = out.unwrap_or_else(|| root.join("target").join("site"));
    let problems = match render_site(&root, ids, &out_dir)? {
        Some(problems) => problems,
        None => return Ok(ExitCode::from(1)),
    };
    for finding in &problems {
        say_err!("{finding}");
    }
    if problems.is_empty() {
        say!("rendered the course into {}", display(&out_dir));
        Ok(ExitCode::SUCCESS)
    } else {
        say_err!(
            "{} problem(s); nothing was written for the chapters that have them: fix them, then run `cargo xtask render-chapter` again",
            problems.len()
        );
        Ok(ExitCode::from(1))
    }
}

/// Render the chapters named by `ids` (all when empty) and the course's index into
/// `out_dir`, printing what was written; the problems found (None when an id is unknown
/// because a chapter could not be read, already reported).
pub fn render_site(
    root: &Path,
    ids: &[String],
    out_dir: &Path,
) -> Result<Option<Vec<Finding>>, Error> {
    let root = root.to_path_buf();
    let loaded = crate::tree::load::load_all(&root)?;
    if !ids_known(&loaded, ids)? {
        return Ok(None);
    }
    let mut problems: Vec<Finding> = Vec::new();
    // Every chapter's snapshot: the index, the links between pages and prev/next need all.
    let mut chapters = Vec::new();
    for chapter in loaded {
        match chapter {
            Ok(chapter) => chapters.push(chapter),
            // A broken meta.yaml only matters when rendering everything.
            Err(findings) if ids.is_empty() => problems.extend(findings),
            Err(_) => {}
        }
    }
    let shared = snapshot::shared(&root)?;
    let read = crate::cores::map_in_order(chapters, |chapter| read_and_check(chapter, &shared));
    let mut snaps = Vec::new();
    let mut found = Vec::new();
    for result in read {
        let (snap, findings) = result?;
        snaps.push(snap);
        found.push(findings);
    }
    let outlines: Vec<site::Outline> =
        snaps.iter().map(|s| site::outline(s, render::RESERVED_IDS)).collect();
    let course = site::survey(shared.course.as_ref(), &outlines);
    let ctx = RenderContext::new(out_dir, &root).map_err(Error::Render)?;
    // The chapters to render, in order; those with findings of the site are refused here.
    let mut todo = Vec::new();
    for ((snap, findings), outline) in snaps.iter().zip(&found).zip(&outlines) {
        if !(ids.is_empty() || ids.iter().any(|id| id == snap.id())) {
            continue;
        }
        // Warnings do not stop rendering; show them all the same.
        for warning in findings.iter().filter(|f| !f.is_error()) {
            say_err!("{warning}");
        }
        let own: Vec<Finding> = course.findings_of(&outline.prose).cloned().collect();
        if own.iter().any(Finding::is_error) {
            problems.extend(findings.iter().filter(|f| f.is_error()).cloned());
            problems.extend(own);
            continue;
        }
        todo.push((snap, findings));
    }
    // Chapters are independent (each writes its own directory and lock): render them on
    // every core, then report in course order, so the output is the same either way.
    let results = crate::cores::map_in_order((0..todo.len()).collect(), |i| {
        let (snap, findings) = todo[i];
        render::render_chapter(&ctx, snap, findings, &course.nav(snap.id()))
    });
    let mut prints: Vec<render::PrintChapter> = Vec::new();
    for (i, result) in results.into_iter().enumerate() {
        match result {
            Ok(done) => {
                prints.push(done.print.clone());
                say!(
                    "rendered {}: {} ({} panels), {} ({} regions)",
                    todo[i].0.id(),
                    display(&done.index),
                    done.panels,
                    done.lock.display(),
                    done.regions
                );
            }
            Err(RenderError::Findings { findings, .. }) => problems.extend(findings),
            Err(e) => return Err(Error::Render(e)),
        }
    }
    let course_problems: Vec<Finding> = course.course_findings().cloned().collect();
    if course_problems.is_empty() {
        let index = render::render_index(&ctx, &course).map_err(Error::Render)?;
        say!("rendered the index: {}", display(&index));
        // The course on one page, when every chapter of it was rendered now.
        let in_order: Option<Vec<render::PrintChapter>> =
            course.order().iter().map(|e| prints.iter().find(|p| p.id == e.id).cloned()).collect();
        if let Some(chapters) = in_order.filter(|c| c.len() == prints.len()) {
            let print = render::render_print(&ctx, &course, &chapters).map_err(Error::Render)?;
            say!("rendered the course on one page: {}", display(&print));
        }
    } else {
        problems.extend(course_problems);
    }
    // A problem of the whole course (its course file) is found by every chapter; say it once.
    let mut seen = std::collections::BTreeSet::new();
    problems.retain(|f| seen.insert((f.location(), f.code(), f.message())));
    Ok(Some(problems))
}

/// Whether every id of `ids` is a chapter's of `loaded`: an unknown id is an error, unless
/// a chapter could not be read (it may be that one: its findings are printed, and false
/// returned).
fn ids_known(loaded: &[Result<Chapter, Vec<Finding>>], ids: &[String]) -> Result<bool, Error> {
    let known: Vec<String> =
        loaded.iter().filter_map(|c| c.as_ref().ok()).map(|c| c.id().to_string()).collect();
    let Some(id) = ids.iter().find(|id| !known.contains(id)) else { return Ok(true) };
    // A chapter whose meta.yaml is broken has no id: show why, not "no chapter".
    let broken: Vec<&Vec<Finding>> = loaded.iter().filter_map(|c| c.as_ref().err()).collect();
    if broken.is_empty() {
        let known = if known.is_empty() { "none".to_string() } else { known.join(", ") };
        return Err(Error::UnknownId { id: id.clone(), known });
    }
    for finding in broken.iter().copied().flatten() {
        say_err!("{finding}");
    }
    say_err!(
        "no chapter has id `{id}`, and {} chapter(s) could not be read (above); fix them, then run `cargo xtask render-chapter {id}` again",
        broken.len()
    );
    Ok(false)
}

/// Read `chapter` and check it: its snapshot, with what reading and the checks found, in
/// the gate's order (rendering refuses a chapter whose findings hold an error).
pub fn read_and_check(
    chapter: Chapter,
    shared: &Shared,
) -> Result<(Snapshot, Vec<Finding>), Error> {
    let snap = snapshot::take_in(chapter, shared)?;
    let mut findings = crate::checks::chapter(&snap, shared)?;
    crate::diagnostics::sort(&mut findings);
    Ok((snap, findings))
}

/// Serve the course on 127.0.0.1 (see [`crate::cli::serve`]): render, then re-render on every
/// change until interrupted.
pub fn serve(
    root_dir: Option<PathBuf>,
    port: u16,
    out: Option<PathBuf>,
) -> Result<ExitCode, Error> {
    let root = root(root_dir)?;
    let out_dir = out.unwrap_or_else(|| root.join("target").join("site"));
    let render = |ids: &[String]| -> Vec<String> {
        match render_site(&root, ids, &out_dir) {
            Ok(Some(problems)) => problems.iter().map(ToString::to_string).collect(),
            Ok(None) => vec!["a chapter could not be read (see the terminal)".to_string()],
            Err(e) => vec![format!("error: {e}")],
        }
    };
    crate::cli::serve::run(&root, &out_dir, port, render)?;
    Ok(ExitCode::SUCCESS)
}

fn display(path: &Path) -> String {
    path.display().to_string()
}

/// Print what was written: the records, the untouched records, the ledger rows, and
/// what to do next.
fn print_written(
    records: &[PathBuf],
    untouched: &[PathBuf],
    rows: &[crate::measurement::ledger::Row],
    chapters: &[String],
) {
    for r in records {
        say!("wrote {}", r.display());
    }
    for r in untouched {
        say!("note: {} was not rerun; remove it or measure its seed too", r.display());
    }
    for row in rows {
        say!(
            "wrote {}: {} on {}: {} min (the longest seed), config {}…",
            crate::measurement::ledger::LEDGER_FILE,
            row.chapter,
            row.tier,
            row.wallclock_min,
            row.config_hash.chars().take(10).collect::<String>()
        );
    }
    say!(
        "now run `cargo xtask render-chapter {}` and commit measured/, {} and chapter.lock",
        chapters.join(" "),
        crate::measurement::ledger::LEDGER_FILE
    );
}

/// What `cargo xtask measure` does: one mode, chosen from its flags (see the README's
/// Measuring). Each run of the chapter's artifact is a [`measure::Options`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MeasureMode {
    /// Rerun the chapter's loop and write its records and ledger row into the tree.
    Record {
        /// The run.
        run: measure::Options,
        /// `--tier`.
        tier: Option<String>,
    },
    /// `--records-out DIR`: write the records as a shard in `dir` instead.
    Shard {
        /// The run.
        run: measure::Options,
        /// `--tier`.
        tier: Option<String>,
        /// The shard directory.
        dir: PathBuf,
    },
    /// `--verify`: rerun the chapter's loop, then each experiment for its own seeds, and
    /// compare with the committed records.
    Verify {
        /// The chapter's run (the experiments' are it with their own seeds).
        run: measure::Options,
        /// `--tier`, which must be this machine's even though nothing is written for it.
        tier: Option<String>,
    },
    /// `--experiment NAME`: run the experiment and write its records.
    Experiment {
        /// The run.
        run: measure::Options,
        /// The experiment.
        name: String,
    },
    /// `--experiment NAME --verify`: rerun the experiment and compare.
    VerifyExperiment {
        /// The run.
        run: measure::Options,
        /// The experiment.
        name: String,
    },
    /// `--all`: the chapter's own run (as [`MeasureMode::Record`]), then every experiment,
    /// each for its own seeds.
    All {
        /// The chapter's run.
        run: measure::Options,
        /// `--tier`.
        tier: Option<String>,
    },
    /// `--experiments`: run every experiment, one after another, each for its own seeds.
    Experiments {
        /// The run of each.
        run: measure::Options,
    },
    /// `--merge DIR...`: merge shards into the tree.
    Merge(shard::MergeOptions),
    /// `--list-matrix`: print the shards to measure as a GitHub Actions matrix.
    Matrix(shard::MatrixOptions),
}

/// `cargo xtask measure` in `mode`: exit 0 when the records (or the shard) were written or
/// verified, 1 when `--verify` found differences.
pub fn measure(mode: MeasureMode) -> Result<ExitCode, Error> {
    match mode {
        MeasureMode::Record { run, tier } => {
            let written = measure::record(&run, &measure::Tier::here(tier.as_deref())?)?;
            print_written(&written.records, &written.untouched, &written.rows, &written.chapters);
            Ok(ExitCode::SUCCESS)
        }
        MeasureMode::Shard { run, tier, dir } => {
            let manifest =
                measure::record_as_shard(&run, &measure::Tier::here(tier.as_deref())?, &dir)?;
            let seeds: Vec<String> = manifest.seeds.keys().map(u64::to_string).collect();
            say!(
                "wrote shard {}: {} seed(s) {} on tier {}; merge it with `cargo xtask measure --merge DIR...`",
                dir.display(),
                manifest.chapter,
                seeds.join(","),
                manifest.tier
            );
            Ok(ExitCode::SUCCESS)
        }
        MeasureMode::Verify { run, tier } => verify_all(&run, tier.as_deref()),
        MeasureMode::Experiment { run, name } => {
            let written = measure::experiment(&run, &name)?;
            print_written(&written.records, &written.untouched, &written.rows, &written.chapters);
            Ok(ExitCode::SUCCESS)
        }
        MeasureMode::VerifyExperiment { run, name } => {
            Ok(print_verdict(measure::verify(&run, measure::Which::Experiment(&name))?))
        }
        MeasureMode::Experiments { run } => measure_experiments(&run),
        MeasureMode::All { run, tier } => {
            let written = measure::record(&run, &measure::Tier::here(tier.as_deref())?)?;
            print_written(&written.records, &written.untouched, &written.rows, &written.chapters);
            measure_experiments(&measure::Options { seeds: Vec::new(), ..run })
        }
        MeasureMode::Merge(opts) => merge(&opts),
        MeasureMode::Matrix(opts) => list_matrix(&opts),
    }
}

/// `--verify`: everything the page's numbers come from, the chapter's records, then each
/// experiment's, for its own seeds; 1 when any differs.
fn verify_all(run: &measure::Options, tier: Option<&str>) -> Result<ExitCode, Error> {
    measure::Tier::here(tier)?;
    let names = measure::experiments(&run.root, run.chapter.as_deref())?;
    let mut code = print_verdict(measure::verify(run, measure::Which::Chapter)?);
    let own_seeds = measure::Options { seeds: Vec::new(), ..run.clone() };
    for name in names {
        say!("experiment {name}:");
        let verdict = measure::verify(&own_seeds, measure::Which::Experiment(&name))?;
        if print_verdict(verdict) != ExitCode::SUCCESS {
            code = ExitCode::from(1);
        }
    }
    Ok(code)
}

/// `--experiments`: every experiment of the chapter, one after another, each under a line
/// naming it.
fn measure_experiments(run: &measure::Options) -> Result<ExitCode, Error> {
    let names = measure::experiments(&run.root, run.chapter.as_deref())?;
    if names.is_empty() {
        say!("the chapter declares no experiments: nothing to measure");
    }
    for name in names {
        say!("experiment {name}:");
        let written = measure::experiment(run, &name)?;
        print_written(&written.records, &written.untouched, &written.rows, &written.chapters);
    }
    Ok(ExitCode::SUCCESS)
}

/// Print what a rerun found: 0 when every record is as committed, 1 otherwise.
fn print_verdict(verdict: measure::Verdict) -> ExitCode {
    let (differences, missing) = match verdict {
        measure::Verdict::Verified { records } => {
            say!("verified {records} record(s): every field equals the committed record");
            return ExitCode::SUCCESS;
        }
        measure::Verdict::Differs { differences, missing } => (differences, missing),
    };
    for d in &differences {
        say!("{d}");
    }
    if missing.len() == differences.len() {
        say!(
            "nothing to compare with: run `cargo xtask measure` without --verify to write the records first"
        );
    } else {
        say!(
            "{} difference(s) from the committed records; the loop is not reproducing them: find out why before committing new numbers",
            differences.len() - missing.len()
        );
    }
    ExitCode::from(1)
}

/// Merge shards into the tree (see [`shard::merge`]): exit 0 when written, 1 when the
/// shards are broken or disagree (nothing is written then).
fn merge(opts: &shard::MergeOptions) -> Result<ExitCode, Error> {
    let merged = shard::merge(opts).map_err(measure::MeasureError::from)?;
    say!("merged {} shard(s)", opts.shards.len());
    print_written(&merged.records, &merged.untouched, &merged.rows, &merged.chapters);
    Ok(ExitCode::SUCCESS)
}

/// Print the matrix of shards as one line of JSON, `{"include":[{"chapter": ..., "seed":
/// ..., "tier": ..., "runner": ...}, ...]}` (see [`shard::matrix`]).
fn list_matrix(opts: &shard::MatrixOptions) -> Result<ExitCode, Error> {
    let jobs = shard::matrix(opts).map_err(|e| Error::Matrix(Box::new(e)))?;
    let text = serde_json::json!({ "include": jobs }).to_string();
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}").map_err(Error::Output)?;
    out.flush().map_err(Error::Output)?;
    Ok(ExitCode::SUCCESS)
}

/// Scaffold a chapter (see [`crate::cli::new`]) and say what was written.
pub fn new_chapter(
    mut opts: crate::cli::new::NewChapter,
    root_dir: Option<PathBuf>,
) -> Result<ExitCode, Error> {
    opts.root = root(root_dir)?;
    let created = crate::cli::new::new_chapter(&opts)?;
    for file in &created.files {
        say!("wrote {}", file.display());
    }
    if let Some(part) = &created.listed {
        say!(
            "listed `{}` in the part `{part}` of {}",
            created.id,
            crate::tree::course::COURSE_FILE
        );
    }
    say!(
        "now edit the chapter's prose and main.py, then run `cargo xtask render-chapter {}` and `cargo xtask check`",
        created.id
    );
    Ok(ExitCode::SUCCESS)
}

/// Report `e` and give the exit code: 0 for `--help`/`--version` (clap prints them),
/// 2 for everything else.
pub fn fail(e: &Error) -> ExitCode {
    match e {
        Error::Usage(e) => {
            let _ = e.print();
            if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            }
        }
        Error::Measure(m) => {
            say_err!("error: {m}");
            ExitCode::from(m.exit_code())
        }
        Error::Matrix(m) => {
            say_err!("error: {m}");
            ExitCode::from(m.exit_code())
        }
        other => {
            say_err!("error: {other}");
            ExitCode::from(2)
        }
    }
}

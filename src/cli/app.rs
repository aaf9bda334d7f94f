//! The command line of the installed `chapterkit` and of this repository's `cargo xtask`
//! alias of it: `init`, `new`, `build` (also `render-chapter`), `check`, `measure`,
//! `serve`, `changed` and `build-demo`.
//!
//! Entry point: [`main`].

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::cli::check::Format;
use crate::cli::{self, MeasureMode};
use crate::diagnostics::Program;
use crate::measurement::{measure, shard};

/// Render and check the course's chapters.
#[derive(Parser)]
#[command(name = "chapterkit", version, arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Parsed once per process: the size of the largest variant costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Start a course in DIR (default: the current directory): chapter/course.yaml, one
    /// chapter that renders and passes the gate, a CI workflow that runs the gate, and a
    /// .gitignore.
    Init {
        /// The directory [default: the current one]; it must not hold a course already.
        dir: Option<PathBuf>,
        /// The course's title [default: the directory's name in words].
        #[arg(long, value_name = "TEXT")]
        title: Option<String>,
    },
    /// Render chapters to OUT/<id>/index.html and write each chapter's chapter.lock.
    #[command(name = "build", visible_alias = "render-chapter")]
    Build {
        /// Chapter ids to render [default: every chapter].
        ids: Vec<String>,
        /// Output directory [default: ROOT/target/site].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Course root [default: the course root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
    },
    /// Build a chapter's live demo for WebAssembly (adding the rustup target when it is
    /// missing) and write it, a base64 script of it and its provenance into the chapter's
    /// demo/ directory; the gate reports a build from other code (`stale-demo`).
    BuildDemo {
        /// The chapter id [default: every chapter with a demo crate].
        chapter: Option<String>,
        /// Course root [default: the course root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
    },
    /// Rerun a chapter's loop for every seed and write its measured records and its
    /// wall-clock ledger row (or, with --verify, compare with the committed records;
    /// with --records-out, write a shard; with --merge, merge shards into the tree; with
    /// --list-matrix, print the shards to measure as a GitHub Actions matrix).
    Measure(MeasureFlags),
    /// Print the measured chapters whose measured inputs or records differ from a revision
    /// (one id per line): the chapters CI re-measures with --verify.
    Changed {
        /// The revision to compare the working tree with, e.g. the main branch.
        #[arg(long, value_name = "REV")]
        since: String,
        /// Course root [default: the course root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
    },
    /// Scaffold a chapter in chapter/DIR (meta.yaml, prose, a Python artifact with one
    /// region, its chapter.lock) that renders and passes the gate at once; list it in
    /// the last part of chapter/course.yaml (or the part --part names) when the course
    /// has parts.
    New {
        /// The directory under chapter/.
        dir: String,
        /// The chapter id [default: DIR].
        #[arg(long, value_name = "ID")]
        id: Option<String>,
        /// The title [default: DIR in words].
        #[arg(long, value_name = "TEXT")]
        title: Option<String>,
        /// The part of chapter/course.yaml to list it in [default: the last]; a part of
        /// that title is added when the course has none.
        #[arg(long, value_name = "TITLE")]
        part: Option<String>,
        /// Course root [default: the course root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
    },
    /// Render the course, serve it on 127.0.0.1, and re-render and reload the open page
    /// on every change under chapter/ (findings are shown in the terminal and on the page).
    Serve {
        /// The port [default: 8000; 0 picks a free one].
        #[arg(long, value_name = "N", default_value_t = 8000)]
        port: u16,
        /// Output directory [default: ROOT/target/site].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Course root [default: the course root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
    },
    /// Check every chapter for drift (the same gate as `check_prose_code_drift`).
    Check {
        /// Course root [default: the course root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
}

// The flags of `measure`, as clap parses them; [`measure_mode`] makes them one mode. (Not
// a doc comment: clap would take it for the command's help.)
#[derive(Args)]
struct MeasureFlags {
    /// The chapter id [default: the only measured chapter].
    chapter: Option<String>,
    /// Run the experiment meta.yaml names NAME (`experiments:`) instead: the artifact
    /// with its args, for its seeds; records go to measured/NAME/, no ledger row.
    #[arg(long, value_name = "NAME",
          conflicts_with_all = ["records_out", "merge", "list_matrix", "tier"])]
    experiment: Option<String>,
    /// Run every experiment meta.yaml declares for the chapter, one after another,
    /// each for its own seeds (after a code change: measure, then this).
    #[arg(long, conflicts_with_all = ["experiment", "seeds", "records_out", "merge", "list_matrix", "tier", "verify"])]
    experiments: bool,
    /// Rerun everything the chapter's pages read: its own seeds (its records and ledger
    /// row), then every experiment meta.yaml declares, each for its own seeds (what
    /// `stale-measurement` asks for after a code change).
    #[arg(long, conflicts_with_all = ["experiment", "experiments", "records_out", "merge", "list_matrix", "verify"])]
    all: bool,
    /// The seeds to run, comma-separated [default: 0,1,2; an experiment's own]. With --merge and
    /// --list-matrix: the seeds every chapter needs [default, or when empty: the seeds
    /// of its committed records, else 0,1,2].
    #[arg(long, value_name = "N,N,...", value_parser = parse_seeds)]
    seeds: Option<Seeds>,
    /// Runs at a time [default: 1, so each run has every core and the ledger records
    /// the wall time a reader sees; more finish sooner, sharing the cores]. Each job
    /// writes a shard, and the shards are merged as with --merge.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// The hardware tier the ledger row is for [default: <arch>-<cores>core]. A tier
    /// named <arch>-<N>core must be this machine.
    #[arg(long, value_name = "NAME")]
    tier: Option<String>,
    /// Rerun and compare with the committed records field by field; write nothing.
    #[arg(long)]
    verify: bool,
    /// Measure although the measured inputs have uncommitted changes (refused otherwise,
    /// before any seed runs): the records are drafts (`dirty: true`), which the gate
    /// reports until they are measured again from committed code.
    #[arg(long, conflicts_with_all = ["verify", "merge", "list_matrix"])]
    draft: bool,
    /// Write the records and their manifest as a shard in DIR (new or empty) instead
    /// of the tree: DIR/shard.json and DIR/<chapter-id>/seed<N>.json.
    #[arg(long, value_name = "DIR", conflicts_with = "verify")]
    records_out: Option<PathBuf>,
    /// Check that these shards agree, then write their records and ledger rows into
    /// the tree; any disagreement writes nothing.
    #[arg(long, value_name = "DIR", num_args = 1..,
          conflicts_with_all = ["chapter", "jobs", "tier", "verify", "records_out", "args"])]
    merge: Vec<PathBuf>,
    /// With --merge: the tier whose records go to measured/ [default: the tier of the
    /// chapter's first ledger row, else the only tier of its shards].
    #[arg(long, value_name = "NAME", requires = "merge")]
    records_tier: Option<String>,
    /// Print the shards to measure, one (chapter, seed, tier) each, as the JSON of a
    /// GitHub Actions matrix: {"include":[{"chapter","seed","tier","runner"},...]}.
    #[arg(long, conflicts_with_all = ["chapter", "jobs", "tier", "verify", "records_out", "merge", "args"])]
    list_matrix: bool,
    /// With --list-matrix: the chapters, comma-separated [default, or when empty:
    /// every measured chapter].
    #[arg(long, value_name = "ID,ID,...", requires = "list_matrix")]
    chapters: Option<String>,
    /// With --list-matrix: the tiers, comma-separated [default, or when empty: the
    /// tiers of each chapter's ledger rows].
    #[arg(long, value_name = "NAME,NAME,...", requires = "list_matrix")]
    tiers: Option<String>,
    /// With --list-matrix: the runner label of each tier, TIER=LABEL,... (every tier
    /// listed needs one).
    #[arg(long, value_name = "TIER=LABEL,...", requires = "list_matrix")]
    runners: Option<String>,
    /// Course root [default: the course root above the current directory].
    #[arg(long, value_name = "DIR")]
    root: Option<PathBuf>,
    /// Further arguments for the artifact (after `--`).
    #[arg(last = true, value_name = "ARGS")]
    args: Vec<String>,
}

/// The seeds, parsed (empty when the text is empty).
#[derive(Clone, Debug)]
struct Seeds(Vec<u64>);

fn parse_seeds(text: &str) -> Result<Seeds, String> {
    if text.trim().is_empty() {
        return Ok(Seeds(Vec::new()));
    }
    measure::parse_seeds(text).map(Seeds)
}

/// `a,b` → `["a", "b"]`; an empty text is no list.
fn list(text: Option<String>) -> Vec<String> {
    let text = text.unwrap_or_default();
    text.split(',').map(str::trim).filter(|s| !s.is_empty()).map(str::to_string).collect()
}

fn usage(message: &str) -> cli::Error {
    cli::Error::Usage(Cli::command().error(clap::error::ErrorKind::ValueValidation, message))
}

/// The command line as `program` is called.
fn command_line(program: Program) -> clap::Command {
    match program {
        Program::Xtask => Cli::command().name("xtask").bin_name("cargo xtask"),
        Program::Chapterkit => Cli::command().name("chapterkit").bin_name("chapterkit"),
    }
}

/// Run the command line as `program` (the installed `chapterkit`, or this repository's
/// `cargo xtask` alias of it): parse it, run the command, report and give the exit code
/// (0 success, 1 a chapter has problems or drift was found, 2 usage or I/O error).
pub fn main(program: Program) -> ExitCode {
    crate::diagnostics::set_program(program);
    match run(program) {
        Ok(code) => code,
        Err(e) => cli::fail(&e),
    }
}

fn run(program: Program) -> Result<ExitCode, cli::Error> {
    let matches = command_line(program).try_get_matches()?;
    match Cli::from_arg_matches(&matches)?.command {
        Command::Init { dir, title } => cli::init::run(dir, title),
        Command::Build { ids, out, root } => cli::render(root, &ids, out),
        Command::Check { root, format } => cli::check(root, format),
        Command::BuildDemo { chapter, root } => cli::build_demo(root, chapter),
        Command::Changed { since, root } => cli::changed(root, &since),
        Command::Serve { port, out, root } => cli::serve(root, port, out),
        Command::New { dir, id, title, part, root } => cli::new_chapter(
            crate::cli::new::NewChapter { root: PathBuf::new(), dir, id, title, part },
            root,
        ),
        Command::Measure(flags) => cli::measure(measure_mode(flags)?),
    }
}

/// The one mode `measure`'s flags ask for. clap has refused every combination the README
/// does not document (each flag's `conflicts_with`), so the first mode a flag names is the
/// mode.
fn measure_mode(flags: MeasureFlags) -> Result<MeasureMode, cli::Error> {
    let root = cli::root(flags.root)?;
    // With --merge and --list-matrix, empty seeds are each chapter's default.
    let needed = flags.seeds.clone().map(|s| s.0).filter(|s| !s.is_empty());
    if flags.list_matrix {
        let runners = flags.runners.map(|text| shard::parse_runners(&text)).transpose();
        return Ok(MeasureMode::Matrix(shard::MatrixOptions {
            root,
            chapters: list(flags.chapters),
            seeds: needed,
            tiers: list(flags.tiers),
            runners: runners.map_err(|e| usage(&format!("--runners: {e}")))?,
        }));
    }
    if !flags.merge.is_empty() {
        return Ok(MeasureMode::Merge(shard::MergeOptions {
            root,
            shards: flags.merge,
            seeds: needed,
            records_tier: flags.records_tier,
        }));
    }
    let seeds = flags.seeds.map(|s| s.0);
    let run = |seeds: Vec<u64>| measure::Options {
        root,
        chapter: flags.chapter,
        seeds,
        jobs: flags.jobs.unwrap_or(1),
        args: flags.args,
        draft: flags.draft,
    };
    // An experiment's seeds are its own unless given; the chapter's are 0,1,2.
    let chapter_seeds = || seeds.clone().unwrap_or_else(|| shard::DEFAULT_SEEDS.to_vec());
    let tier = flags.tier;
    if flags.all {
        return Ok(MeasureMode::All { run: run(chapter_seeds()), tier });
    }
    Ok(match (flags.experiments, flags.experiment, flags.verify, flags.records_out) {
        (true, ..) => MeasureMode::Experiments { run: run(Vec::new()) },
        (false, Some(name), false, _) => {
            MeasureMode::Experiment { run: run(seeds.unwrap_or_default()), name }
        }
        (false, Some(name), true, _) => {
            MeasureMode::VerifyExperiment { run: run(seeds.unwrap_or_default()), name }
        }
        (false, None, true, _) => MeasureMode::Verify { run: run(chapter_seeds()), tier },
        (false, None, false, Some(dir)) => {
            MeasureMode::Shard { run: run(chapter_seeds()), tier, dir }
        }
        (false, None, false, None) => MeasureMode::Record { run: run(chapter_seeds()), tier },
    })
}

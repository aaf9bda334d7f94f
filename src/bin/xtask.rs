//! The author's entry points: `cargo xtask render-chapter`, `cargo xtask check` and
//! `cargo xtask measure`.
//!
//! Exit codes: 0 success, 1 a chapter has problems (or drift was found), 2 usage or I/O
//! error.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use chapterkit::check::Format;
use chapterkit::cli;

/// Render and check the course's chapters.
#[derive(Parser)]
#[command(name = "xtask", bin_name = "cargo xtask", version, arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render chapters to OUT/<id>/index.html and write each chapter's chapter.lock.
    RenderChapter {
        /// Chapter ids to render [default: every chapter].
        ids: Vec<String>,
        /// Output directory [default: ROOT/target/site].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Repository root [default: the workspace root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
    },
    /// Rerun a chapter's loop for every seed and write its measured records and its
    /// wall-clock ledger row (or, with --verify, compare with the committed records).
    Measure {
        /// The chapter id [default: the only measured chapter].
        chapter: Option<String>,
        /// The seeds to run, comma-separated.
        #[arg(long, value_name = "N,N,...", default_value = "0,1,2", value_parser = parse_seeds)]
        seeds: Seeds,
        /// Runs at a time [default: 1, so each run has every core and the ledger records
        /// the wall time a reader sees; more finish sooner, sharing the cores].
        #[arg(long, value_name = "N")]
        jobs: Option<usize>,
        /// The hardware tier the ledger row is for [default: <arch>-<cores>core].
        #[arg(long, value_name = "NAME")]
        tier: Option<String>,
        /// Rerun and compare with the committed records field by field; write nothing.
        #[arg(long)]
        verify: bool,
        /// Repository root [default: the workspace root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
        /// Further arguments for the artifact (after `--`).
        #[arg(last = true, value_name = "ARGS")]
        args: Vec<String>,
    },
    /// Check every chapter for drift (the same gate as `check_prose_code_drift`).
    Check {
        /// Repository root [default: the workspace root above the current directory].
        #[arg(long, value_name = "DIR")]
        root: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
}

/// The seeds, parsed.
#[derive(Clone, Debug)]
struct Seeds(Vec<u64>);

fn parse_seeds(text: &str) -> Result<Seeds, String> {
    chapterkit::measure::parse_seeds(text).map(Seeds)
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => cli::fail(&e),
    }
}

fn run() -> Result<ExitCode, cli::Error> {
    match Cli::try_parse()?.command {
        Command::RenderChapter { ids, out, root } => cli::render(root, &ids, out),
        Command::Check { root, format } => cli::check(root, format),
        Command::Measure { chapter, seeds, jobs, tier, verify, root, args } => {
            let opts = chapterkit::measure::Options {
                root: PathBuf::new(),
                chapter,
                jobs: jobs.unwrap_or(1),
                seeds: seeds.0,
                tier,
                verify,
                args,
            };
            cli::measure(opts, root)
        }
    }
}

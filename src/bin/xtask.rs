//! The author's entry points: `cargo xtask render-chapter` and `cargo xtask check`.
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
    }
}

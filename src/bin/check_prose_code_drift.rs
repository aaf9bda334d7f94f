//! The CI drift gate: fails when shown code, prose and `chapter.lock` disagree.
//!
//! Exit codes: 0 no drift, 1 drift found, 2 usage or I/O error.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

use chapterkit::cli;
use chapterkit::cli::check::Format;

/// Check every chapter for drift between shown code, prose and chapter.lock.
#[derive(Parser)]
#[command(name = "check_prose_code_drift", version)]
struct Cli {
    /// Repository root to check [default: the workspace root above the current directory].
    #[arg(long, value_name = "DIR")]
    root: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    format: Format,
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => cli::fail(&e),
    }
}

fn run() -> Result<ExitCode, cli::Error> {
    let cli = Cli::try_parse()?;
    cli::check(cli.root, cli.format)
}

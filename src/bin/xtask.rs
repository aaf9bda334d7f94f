//! `cargo xtask ...`: this repository's alias of the installed `chapterkit` (the same
//! commands, see [`chapterkit::cli::app`]), whose messages name `cargo xtask` commands.

fn main() -> std::process::ExitCode {
    chapterkit::cli::app::main(chapterkit::diagnostics::Program::Xtask)
}

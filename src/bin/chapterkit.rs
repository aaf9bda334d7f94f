//! `chapterkit`: the installed program (`cargo install --path . --bin chapterkit`), run
//! from anywhere inside a course (see [`chapterkit::cli::app`]).

fn main() -> std::process::ExitCode {
    chapterkit::cli::app::main(chapterkit::diagnostics::Program::Chapterkit)
}

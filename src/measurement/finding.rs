//! What the measured side of a chapter finds wrong: records measured on other code, files
//! kept beside them, the committed demo, the code fingerprint and the wall-clock ledger.

use std::any::Any;

use crate::diagnostics::{first_of, Kind};

/// The kinds of problem with what was measured.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MeasurementKind {
    /// Measured records were measured on other code (or another configuration) than the
    /// chapter has now.
    StaleMeasurement {
        /// The stale records, relative to the chapter directory.
        records: Vec<String>,
        /// What changed: files, regions, dependency versions, configuration.
        changes: Vec<String>,
        /// Whether records of an experiment of the chapter are stale too (this finding's or
        /// another's): the fix is then `measure ID --all`.
        experiments: bool,
    },
    /// A file the chapter keeps next to its records (`keep:` in meta.yaml) is missing or
    /// differs from the sha256 its record holds.
    KeptFileChanged {
        /// The kept file, relative to the chapter directory.
        file: String,
        /// The record that holds its sha256, relative to the chapter directory.
        record: String,
        /// What happened to it.
        what: &'static str,
    },
    /// The chapter's committed WebAssembly demo was built from other code than the tree
    /// has, or its build files are missing or were edited after the build.
    StaleDemo {
        /// What differs: changed, new or gone sources, or the build files themselves.
        changes: Vec<String>,
    },
    /// A measured record cannot be read as one.
    RecordInvalid {
        /// The record, relative to the chapter directory.
        record: String,
        /// What is wrong.
        message: String,
    },
    /// A chapter has records or a ledger row, and no way to measure them again (no
    /// `measure:` in meta.yaml and no `Cargo.toml` in its directory).
    MeasureUndeclared {
        /// What makes it measured: its record files and ledger rows, described.
        evidence: Vec<String>,
    },
    /// A Python import of a measured chapter's code resolves to no file of the
    /// repository, no module of the standard library and no installed package.
    ImportUnresolved {
        /// The module as written.
        module: String,
        /// Why it is not found (where it was looked for).
        why: String,
    },
    /// Compiled Python (`__pycache__`, `.pyc`) lies beside a measured chapter's sources:
    /// it runs instead of them, or without them.
    BytecodeInTree {
        /// The directories and files, relative to the root.
        found: Vec<String>,
    },
    /// The code fingerprint of a measured chapter cannot be computed.
    CodeUnreadable {
        /// What is wrong.
        message: String,
    },
    /// The wall-clock ledger breaks a rule, is stale, lacks the chapter, or the prose
    /// shows a wall-clock figure that does not come from it.
    Wallclock {
        /// What is wrong, ending with the fix.
        message: String,
    },
}

impl Kind for MeasurementKind {
    fn code(&self) -> &'static str {
        match self {
            MeasurementKind::StaleMeasurement { .. } => "stale-measurement",
            MeasurementKind::StaleDemo { .. } => "stale-demo",
            MeasurementKind::KeptFileChanged { .. } => "kept-file-changed",
            MeasurementKind::RecordInvalid { .. } => "record-invalid",
            MeasurementKind::CodeUnreadable { .. } => "code-unreadable",
            MeasurementKind::MeasureUndeclared { .. } => "measure-undeclared",
            MeasurementKind::ImportUnresolved { .. } => "import-unresolved",
            MeasurementKind::BytecodeInTree { .. } => "bytecode-in-tree",
            MeasurementKind::Wallclock { .. } => "wallclock",
        }
    }

    fn message(&self, chapter: &str) -> String {
        match self {
            MeasurementKind::StaleMeasurement { records, changes, experiments } => {
                let (command, what) = if *experiments {
                    (
                        format!("cargo xtask measure {chapter} --all"),
                        "the loop and every experiment",
                    )
                } else {
                    (format!("cargo xtask measure {chapter}"), "the loop")
                };
                format!(
                    "{} {} measured on other code than the chapter has now: {}; rerun {what} with \
                     `{command}`, then run `cargo xtask render-chapter {chapter}` \
                     and commit measured/, chapter/wallclock.csv and chapter.lock",
                    records.join(", "),
                    if records.len() == 1 { "was" } else { "were" },
                    first_of(changes, 12)
                )
            }
            MeasurementKind::KeptFileChanged { file, record, what } => format!(
                "{file} {what} {record}; files a run keeps are \
                 written only by `cargo xtask measure {chapter}`: rerun it and commit measured/, \
                 or restore the file with git"
            ),
            MeasurementKind::StaleDemo { changes } => format!(
                "the committed demo build does not match the tree: {}; rebuild it with \
                 `cargo xtask build-demo {chapter}` and commit the chapter's demo/",
                first_of(changes, 12)
            ),
            MeasurementKind::RecordInvalid { record, message } => format!(
                "{record} is not a usable measured record: {message}; records are written only \
                 by the tool: run `cargo xtask measure {chapter}`"
            ),
            MeasurementKind::CodeUnreadable { message } => format!(
                "the code fingerprint of chapter `{chapter}` cannot be computed: {message}; fix \
                 it, then run `cargo xtask check`"
            ),
            MeasurementKind::MeasureUndeclared { evidence } => format!(
                "chapter `{chapter}` is measured ({}) but says no way to measure it again: \
                 meta.yaml has no `measure:` and the chapter directory no Cargo.toml, so its \
                 records cannot be checked against its code nor re-measured; declare how it is \
                 run (`measure:` with `command` and `sources`), or delete the records and its \
                 rows of chapter/wallclock.csv; then run `cargo xtask measure {chapter}`",
                first_of(evidence, 6)
            ),
            MeasurementKind::ImportUnresolved { module, why } => format!(
                "`{module}` is imported by the measured code, and {why}; so what the run \
                 imports cannot be known: add the file, install the package, or remove the \
                 import, then run `cargo xtask check`"
            ),
            MeasurementKind::BytecodeInTree { found } => format!(
                "compiled Python lies beside the measured sources ({}): a `.pyc` runs instead \
                 of its source or without one, unseen by the records; delete it (and run \
                 Python with PYTHONDONTWRITEBYTECODE=1), then run `cargo xtask check`",
                first_of(found, 6)
            ),
            MeasurementKind::Wallclock { message } => message.clone(),
        }
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

//! The chapter page's data model: what the built-in page shows besides the prose and the
//! code panels, handed to `templates/chapter.html` as `page`.
//!
//! | part of the page | read from |
//! |---|---|
//! | the measured records' provenance (colophon) | `measured/seed<N>.json` |
//! | wall-clock table (only when the chapter has ledger rows) | `chapter/wallclock.csv` |
//! | "read the real thing" | the artifact and its regions |
//!
//! Everything about one chapter's subject (its charts, tables, pictures, practice) is the
//! chapter's own: templates in `chapter/<dir>/templates/` that its prose places with
//! `section(...)`. The records and the ledger rows come from the [`Snapshot`], which has
//! already reported any that break their rules.
//!
//! Entry point: [`build`].

use serde::Serialize;

use crate::measurement::ledger::{Status, LEDGER_FILE};
use crate::measurement::measured;
use crate::model::snapshot::{Snapshot, MEASURE_COMMAND};

/// The page's data, serialised into the template context as `page`.
#[derive(Debug, Clone, Serialize)]
pub struct Page {
    /// The seed shown first (meta.yaml's `default_seed`), when there are records.
    pub default_seed: Option<u64>,
    /// One entry per measured record, in seed order.
    pub records: Vec<RecordView>,
    /// Each experiment's records (meta.yaml's `experiments:`), by name.
    pub experiments: Vec<ExperimentView>,
    /// The command that writes the records.
    pub measure_command: &'static str,
    /// The wall-clock ledger's rows for this chapter.
    pub wallclock: Wallclock,
    /// The artifact: its path and length, for "read the real thing".
    pub artifact: ArtifactView,
}

/// One measured record.
#[derive(Debug, Clone, Serialize)]
pub struct RecordView {
    /// The seed.
    pub seed: u64,
    /// Whether this is the default seed.
    pub is_default: bool,
    /// The record, relative to the chapter directory.
    pub file: String,
    /// Where and how it was measured.
    pub provenance: ProvenanceView,
}

/// The records of one experiment.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentView {
    /// Its name in meta.yaml.
    pub name: String,
    /// Its records, in seed order (`is_default` is false).
    pub records: Vec<RecordView>,
}

/// Where a record came from.
#[derive(Debug, Clone, Serialize)]
pub struct ProvenanceView {
    /// `YYYY-MM-DD`.
    pub date: String,
    /// The full commit hash.
    pub commit: String,
    /// Its first 10 digits.
    pub commit_short: String,
    /// Whether the tree had uncommitted changes.
    pub dirty: bool,
    /// CPU model.
    pub cpu: String,
    /// Cores.
    pub cores: u64,
    /// `rustc --version`.
    pub rustc: String,
    /// Target triple.
    pub target: String,
    /// The code fingerprint the numbers belong to.
    pub code_fingerprint: String,
    /// The command that ran.
    pub command: String,
    /// Wall time, e.g. `31.2 min`.
    pub wall: String,
}

/// The wall-clock ledger as the page shows it.
#[derive(Debug, Clone, Serialize)]
pub struct Wallclock {
    /// The ledger, relative to the repository root.
    pub file: &'static str,
    /// This chapter's rows, in ledger order.
    pub rows: Vec<WallRow>,
}

/// One tier of the ledger.
#[derive(Debug, Clone, Serialize)]
pub struct WallRow {
    /// The hardware tier.
    pub tier: String,
    /// Whether the row is MEASURED (else PENDING: shown as not yet measured).
    pub measured: bool,
    /// Minutes, as written in the ledger.
    pub minutes: String,
    /// The configuration hash, first 10 digits.
    pub config: String,
    /// The commit, first 10 digits.
    pub commit: String,
    /// The date.
    pub date: String,
}

/// The artifact, for "read the real thing".
#[derive(Debug, Clone, Serialize)]
pub struct ArtifactView {
    /// Relative to the chapter directory.
    pub file: String,
    /// Relative to the repository root.
    pub repo_path: String,
    /// Lines in the file.
    pub lines: usize,
    /// Its regions, in file order.
    pub regions: Vec<String>,
}

/// Build the page model for `snapshot`'s chapter.
/// (The snapshot has checked that its default seed is one that was measured.)
pub fn build(snapshot: &Snapshot) -> Page {
    let chapter = &snapshot.chapter;
    let records: Vec<(&measured::RecordFile, &measured::Record)> =
        snapshot.records.iter().filter_map(|f| f.record.as_ref().ok().map(|r| (f, r))).collect();
    let default_seed = snapshot.default_seed;
    let view = |f: &measured::RecordFile, r: &measured::Record, is_default: bool| {
        let p = &r.provenance;
        RecordView {
            seed: f.seed,
            is_default,
            file: f.key.clone(),
            provenance: ProvenanceView {
                date: p.date.clone(),
                commit: p.commit.clone(),
                commit_short: p.commit.chars().take(10).collect(),
                dirty: p.dirty,
                cpu: p.cpu.clone(),
                cores: p.cores,
                rustc: p.rustc.clone(),
                target: p.target.clone(),
                code_fingerprint: p.code.fingerprint.clone(),
                command: p.command.clone(),
                wall: format!("{:.1} min", p.wall_seconds / 60.0),
            },
        }
    };
    let records =
        records.into_iter().map(|(f, r)| view(f, r, default_seed == Some(f.seed))).collect();
    let mut experiments: Vec<ExperimentView> = snapshot
        .experiments
        .iter()
        .map(|(name, files)| ExperimentView {
            name: name.clone(),
            records: files
                .iter()
                .filter_map(|f| f.record.as_ref().ok().map(|r| view(f, r, false)))
                .collect(),
        })
        .filter(|e| !e.records.is_empty())
        .collect();
    // Numbers in names in their numeric order: ceiling50 before ceiling200.
    experiments.sort_by_key(|e| {
        let digits = e.name.len() - e.name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        let (stem, number) = e.name.split_at(e.name.len() - digits);
        (stem.to_string(), number.parse::<u64>().ok(), e.name.clone())
    });
    let wallclock = wall_rows(snapshot);
    let artifact_file = snapshot.artifact.as_ref().and_then(|k| Some((k, snapshot.files.get(k)?)));
    let artifact = match artifact_file {
        Some((key, file)) => ArtifactView {
            file: key.clone(),
            repo_path: file.resolved.repo_path.display().to_string(),
            lines: file.text.bytes().filter(|&b| b == b'\n').count(),
            regions: file.regions.names().iter().map(|s| s.to_string()).collect(),
        },
        None => ArtifactView {
            file: chapter.meta.artifact.clone(),
            repo_path: chapter.dir.join(&chapter.meta.artifact).display().to_string(),
            lines: 0,
            regions: Vec::new(),
        },
    };
    Page {
        default_seed,
        records,
        experiments,
        measure_command: MEASURE_COMMAND,
        wallclock,
        artifact,
    }
}

/// The chapter's rows of `chapter/wallclock.csv`, as the snapshot read them (it reports
/// the rows that break the ledger's rules).
fn wall_rows(snapshot: &Snapshot) -> Wallclock {
    let rows = snapshot
        .rows
        .iter()
        .map(|row| WallRow {
            tier: row.tier.clone(),
            measured: row.status == Status::Measured,
            minutes: row.wallclock_min.clone(),
            config: row.config_hash.chars().take(10).collect(),
            commit: row.commit.chars().take(10).collect(),
            date: row.date.clone(),
        })
        .collect();
    Wallclock { file: LEDGER_FILE, rows }
}

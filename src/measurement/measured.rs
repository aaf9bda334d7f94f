//! Measured records: `chapter/<ch>/measured/seed<N>.json`, one per seed, written only by
//! `cargo xtask measure`.
//!
//! ```json
//! {
//!   "schema": 1,
//!   "chapter": "ch-walk",
//!   "seed": 0,
//!   "metrics": { "config": {...}, ... whatever the artifact wrote },
//!   "provenance": {
//!     "code": { "fingerprint": "…", "files": {...}, "regions": {...},
//!               "dependencies": {...}, "config": "…" },
//!     "command": "cargo run --release -p walk -- --seed 0",
//!     "rustc": "rustc 1.85.0 (…)", "target": "x86_64-unknown-linux-gnu",
//!     "cpu": "…", "cores": 2, "date": "YYYY-MM-DD", "commit": "…", "dirty": false,
//!     "wall_seconds": 61.2, "timings": {...}
//!   }
//! }
//! ```
//!
//! `metrics` is the artifact's `metrics.json` verbatim. Keys are written in a stable order
//! (the order above; maps sorted), pretty-printed, with a trailing newline.
//!
//! Entry points: [`load`] reads a chapter's records; [`Record::to_json`] writes one;
//! [`config_hash`] is the configuration's part of the code fingerprint.

use crate::located::LineError;
use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::measurement::code::CodeFingerprint;
use crate::tree::chapter::Chapter;
use crate::tree::fingerprint::Fingerprint;
use crate::tree::symbols::{Symbol, SymbolKind};

/// The directory of measured records, in a chapter directory.
pub const MEASURED_DIR: &str = "measured";

/// The record format's version.
pub const SCHEMA: u64 = 1;

/// One measured record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// Always [`SCHEMA`].
    pub schema: u64,
    /// The chapter id.
    pub chapter: String,
    /// The seed the artifact ran with.
    pub seed: u64,
    /// The artifact's `metrics.json`, verbatim.
    pub metrics: Value,
    /// Where the numbers came from.
    pub provenance: Provenance,
}

/// How, on what and from which code a record was measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// The code fingerprint of the run.
    pub code: CodeFingerprint,
    /// The command that reproduces the run.
    pub command: String,
    /// `rustc -vV`'s first line.
    pub rustc: String,
    /// The target triple.
    pub target: String,
    /// The CPU model.
    pub cpu: String,
    /// Logical cores of the machine.
    pub cores: u64,
    /// The day of the run (UTC), `YYYY-MM-DD`.
    pub date: String,
    /// The git commit the tree was at (`unknown` outside a git repository).
    pub commit: String,
    /// Whether the measured inputs had uncommitted changes (always true outside git).
    pub dirty: bool,
    /// Wall-clock seconds of the artifact's run.
    pub wall_seconds: f64,
    /// The artifact's `timings.json` (seconds per phase), verbatim.
    pub timings: Value,
    /// Files of the run the chapter keeps next to its records (`keep:` in meta.yaml; the
    /// default seed's record only): file name → sha256 of its bytes.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub kept: BTreeMap<String, String>,
}

/// A record file of a chapter, as read from the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordFile {
    /// Relative to the chapter directory, e.g. `measured/seed0.json` (the lock's key).
    pub key: String,
    /// Relative to the repository root.
    pub repo_path: PathBuf,
    /// The seed its file name gives.
    pub seed: u64,
    /// sha256 of the file's bytes.
    pub hash: Fingerprint,
    /// The record, or the line and reason it cannot be used.
    pub record: Result<Record, LineError>,
}

impl Record {
    /// The record as file text: pretty JSON, stable key order, trailing newline.
    pub fn to_json(&self) -> String {
        // Serialising plain data with string keys cannot fail.
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }

    /// The configuration the artifact ran with (`metrics.config`).
    pub fn config(&self) -> Option<&Value> {
        self.metrics.get("config")
    }
}

/// `value` with every object's keys sorted (serde_json keeps insertion order when its
/// `preserve_order` feature is on somewhere in the build).
fn sort_keys(value: &Value) -> Value {
    match value {
        Value::Object(map) => {
            let sorted: BTreeMap<&String, Value> =
                map.iter().map(|(k, v)| (k, sort_keys(v))).collect();
            Value::Object(sorted.into_iter().map(|(k, v)| (k.clone(), v)).collect())
        }
        Value::Array(items) => Value::Array(items.iter().map(sort_keys).collect()),
        other => other.clone(),
    }
}

/// The configuration's hash: sha256 of the canonical JSON (sorted keys, no whitespace) of
/// the artifact's `config` without its `seed`, so every seed of one configuration shares
/// it. This is the `config` of the code fingerprint and the ledger's `config_hash`.
pub fn config_hash(config: &Value) -> String {
    let mut config = sort_keys(config);
    if let Value::Object(map) = &mut config {
        map.remove("seed");
    }
    Fingerprint::of(serde_json::to_string(&config).unwrap_or_default()).hex()
}

/// The seed a record file name gives: `seed12.json` → 12.
pub fn seed_of(file_name: &str) -> Option<u64> {
    let digits = file_name.strip_prefix("seed")?.strip_suffix(".json")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    if digits.len() > 1 && digits.starts_with('0') {
        return None;
    }
    digits.parse().ok()
}

/// The key of seed `seed`'s record (relative to the chapter directory).
pub fn key_of(seed: u64) -> String {
    format!("{MEASURED_DIR}/seed{seed}.json")
}

/// Every record file of a chapter, as one read of `measured/` finds them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Measured {
    /// The chapter's own records (`measured/seed<N>.json`), sorted by seed.
    pub records: Vec<RecordFile>,
    /// The records of each experiment meta.yaml declares (`measured/<name>/`), by name,
    /// each sorted by seed (empty when it has none yet).
    pub experiments: BTreeMap<String, Vec<RecordFile>>,
    /// Directories of `measured/` that hold records but are no experiment meta.yaml
    /// declares (left behind by a renamed or removed one), sorted.
    pub undeclared: Vec<String>,
}

/// Read every `measured/seed<N>.json` of `chapter`, sorted by seed. Other files in
/// `measured/` are ignored. A record that cannot be used is returned with its problem.
pub fn load(chapter: &Chapter) -> io::Result<Vec<RecordFile>> {
    records_in(chapter, None, &entries(&chapter.abs_dir().join(MEASURED_DIR))?)
}

/// The key of experiment `name`'s record of seed `seed`: `measured/<name>/seed<N>.json`.
pub fn experiment_key_of(name: &str, seed: u64) -> String {
    format!("{MEASURED_DIR}/{name}/seed{seed}.json")
}

/// Read experiment `name`'s records (`measured/<name>/seed<N>.json`), as [`load`] does.
pub fn load_experiment(chapter: &Chapter, name: &str) -> io::Result<Vec<RecordFile>> {
    let dir = chapter.abs_dir().join(MEASURED_DIR).join(name);
    if dir.exists() && !dir.is_dir() {
        return Ok(Vec::new()); // a file of that name (a kept file) holds no records
    }
    records_in(chapter, Some(name), &entries(&dir)?)
}

/// Read the chapter's records, its experiments' and the names of undeclared record
/// directories, reading `measured/` once.
pub fn load_all(chapter: &Chapter) -> io::Result<Measured> {
    let top = entries(&chapter.abs_dir().join(MEASURED_DIR))?;
    let mut measured =
        Measured { records: records_in(chapter, None, &top)?, ..Measured::default() };
    for name in chapter.meta.experiments.keys() {
        measured.experiments.insert(name.clone(), load_experiment(chapter, name)?);
    }
    for entry in &top {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !entry.file_type()?.is_dir() || chapter.meta.experiments.contains_key(&name) {
            continue;
        }
        let inner = entries(&entry.path())?;
        if inner.iter().any(|f| seed_of(&f.file_name().to_string_lossy()).is_some()) {
            measured.undeclared.push(name);
        }
    }
    measured.undeclared.sort();
    Ok(measured)
}

/// What makes a chapter measured, whatever its meta.yaml says: its record files (its
/// own, its experiments' and undeclared directories of records) and its `rows` ledger
/// rows, each described; empty when there is none.
pub fn evidence(measured: &Measured, rows: usize) -> Vec<String> {
    let mut out: Vec<String> = measured.records.iter().map(|r| r.key.clone()).collect();
    out.extend(measured.experiments.values().flatten().map(|r| r.key.clone()));
    out.extend(measured.undeclared.iter().map(|d| format!("{MEASURED_DIR}/{d}/")));
    if rows > 0 {
        out.push(format!("{rows} row(s) of the wall-clock ledger"));
    }
    out
}

/// The files whose change means `chapter`'s records must be verified again (what
/// `cargo xtask changed` asks git about): every input of its code now, every file its
/// records say their run read (a Python run's observed reads), and `measured/`. A chapter
/// whose code cannot be read is its whole directory.
pub fn watched_paths(chapter: &Chapter) -> Vec<String> {
    let mut paths = match crate::measurement::code::inputs(chapter) {
        Ok(inputs) => inputs.paths,
        Err(_) => vec![crate::paths::slash(&chapter.dir)],
    };
    if let Ok(measured) = load_all(chapter) {
        let records = measured.records.iter().chain(measured.experiments.values().flatten());
        for record in records.filter_map(|r| r.record.as_ref().ok()) {
            for (file, hash) in &record.provenance.code.files {
                if hash != crate::measurement::code::UNREAD && !file.contains('#') {
                    paths.push(file.clone());
                }
            }
        }
    }
    paths.push(crate::paths::slash(&chapter.dir.join(MEASURED_DIR)));
    paths.sort();
    paths.dedup();
    paths
}

/// The entries of `dir`; none when it does not exist.
fn entries(dir: &Path) -> io::Result<Vec<std::fs::DirEntry>> {
    match std::fs::read_dir(dir) {
        Ok(entries) => entries.collect(),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(e),
    }
}

/// The record files among `entries` (files named `seed<N>.json`) of the chapter's records
/// or of `experiment`'s, read and parsed, sorted by seed.
fn records_in(
    chapter: &Chapter,
    experiment: Option<&str>,
    entries: &[std::fs::DirEntry],
) -> io::Result<Vec<RecordFile>> {
    let mut out = Vec::new();
    for entry in entries {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(seed) = seed_of(&name) else { continue };
        if !entry.file_type()?.is_file() {
            continue;
        }
        let bytes = std::fs::read(entry.path())?;
        let key = match experiment {
            Some(experiment) => experiment_key_of(experiment, seed),
            None => key_of(seed),
        };
        out.push(RecordFile {
            repo_path: chapter.dir.join(&key),
            key,
            seed,
            hash: Fingerprint::of(&bytes),
            record: parse(&bytes, chapter.id(), seed),
        });
    }
    out.sort_by_key(|r| r.seed);
    Ok(out)
}

/// Parse record bytes and check they belong to `chapter` and `seed`.
pub fn parse(bytes: &[u8], chapter: &str, seed: u64) -> Result<Record, LineError> {
    let record: Record = serde_json::from_slice(bytes).map_err(|e| {
        LineError::at(e.line().max(1), crate::located::without_location(&e.to_string()))
    })?;
    let line_of = |key: &str| {
        let needle = format!("\"{key}\":");
        String::from_utf8_lossy(bytes)
            .lines()
            .position(|l| l.contains(&needle))
            .map_or(1, |i| i + 1)
    };
    if record.schema != SCHEMA {
        return Err(LineError::at(
            line_of("schema"),
            format!("schema {} is not {SCHEMA}, the one this tool reads", record.schema),
        ));
    }
    if record.chapter != chapter {
        return Err(LineError::at(
            line_of("chapter"),
            format!("it is for chapter `{}`", record.chapter),
        ));
    }
    if record.seed != seed {
        return Err(LineError::at(
            line_of("seed"),
            format!("it is the record of seed {}", record.seed),
        ));
    }
    check_metrics(&record.metrics).map_err(|m| LineError::at(line_of("metrics"), m))?;
    // A record is consistent with its own name and configuration: a copy of seed 0's
    // saved as seed 9's, its `seed` edited, still says seed 0 in its config.
    if let Some(said) = record.config().and_then(|c| c.get("seed")) {
        if said.as_u64() != Some(seed) {
            return Err(LineError::at(
                line_of("seed"),
                format!(
                    "it is named for seed {seed}, but its metrics' config says it ran seed {said}"
                ),
            ));
        }
    }
    Ok(record)
}

/// Whether `metrics` can be a record's: an object with a `config` object. Anything else
/// in it is the artifact's own. `measure` and the gate both ask this, so whatever
/// `measure` writes, `render` can show.
pub fn check_metrics(metrics: &Value) -> Result<(), String> {
    let Value::Object(fields) = metrics else {
        return Err("its metrics are not a JSON object".to_string());
    };
    match fields.get("config") {
        Some(Value::Object(_)) => Ok(()),
        Some(_) => Err("its metrics' `config` is not an object".to_string()),
        None => Err("its metrics have no `config`".to_string()),
    }
}

/// How a record's configuration differs from the artifact's clap defaults (`flags`, as
/// indexed from the artifact) with an experiment's `settings` in their place:
/// `epochs = 3 (default 300)`. The seed, flags without a default or setting, and defaults
/// that are not literals are not compared.
pub fn config_mismatches(
    config: &Value,
    flags: &[Symbol],
    settings: &[(String, String)],
) -> Vec<String> {
    let mut out = Vec::new();
    for flag in flags.iter().filter(|s| s.kind == SymbolKind::Flag) {
        let key = crate::tree::chapter::config_key(&flag.name);
        let set = settings.iter().rev().find(|(k, _)| *k == key).map(|(_, v)| v);
        let (default, what) = match (set, &flag.default) {
            (Some(value), _) => (value, "the experiment sets"),
            (None, Some(default)) => (default, "default"),
            (None, None) => continue,
        };
        if key == "seed" {
            continue;
        }
        let Some(value) = config.get(&key) else { continue };
        let same = match value {
            Value::Number(n) => match (n.as_f64(), default.parse::<f64>()) {
                // The artifact may hold the value as f32: compare at that precision too.
                (Some(a), Ok(b)) => a == b || (a as f32) == (b as f32),
                _ => continue,
            },
            Value::Bool(b) => match default.as_str() {
                "true" => *b,
                "false" => !*b,
                _ => continue,
            },
            // `default_value_t = Mode::Fast` is an expression, not the serialised value.
            Value::String(_) if default.contains("::") || default.contains('(') => continue,
            Value::String(s) => s == default,
            _ => continue,
        };
        if !same {
            out.push(format!("{key} = {value} ({what} {default})"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_come_from_file_names() {
        assert_eq!(seed_of("seed0.json"), Some(0));
        assert_eq!(seed_of("seed12.json"), Some(12));
        assert_eq!(seed_of("seed01.json"), None);
        assert_eq!(seed_of("seed.json"), None);
        assert_eq!(seed_of(".seed0.json.tmp1"), None);
        assert_eq!(key_of(3), "measured/seed3.json");
    }

    #[test]
    fn config_hash_ignores_the_seed_and_key_order() {
        let a = serde_json::json!({"seed": 0, "epochs": 300, "r_max": 0.13});
        let b = serde_json::json!({"r_max": 0.13, "epochs": 300, "seed": 7});
        let c = serde_json::json!({"r_max": 0.13, "epochs": 30, "seed": 0});
        assert_eq!(config_hash(&a), config_hash(&b));
        assert_ne!(config_hash(&a), config_hash(&c));
    }

    #[test]
    fn config_is_compared_with_literal_defaults() {
        let flag = |name: &str, default: Option<&str>| Symbol {
            kind: SymbolKind::Flag,
            name: name.to_string(),
            parent: Some("Args".into()),
            line: 1,
            default: default.map(str::to_string),
        };
        let flags = vec![
            flag("--seed", Some("0")),
            flag("--epochs", Some("300")),
            flag("--r-max", Some("0.13")),
            flag("--out", Some("outputs/x")),
            flag("--smoke", None),
            flag("--mode", Some("Mode::Fast")),
        ];
        let config = serde_json::json!({"seed": 2, "epochs": 300, "r_max": 0.13, "smoke": true, "mode": "fast"});
        assert!(config_mismatches(&config, &flags, &[]).is_empty());
        let config = serde_json::json!({"seed": 2, "epochs": 3, "r_max": 0.13});
        assert_eq!(config_mismatches(&config, &flags, &[]), vec!["epochs = 3 (default 300)"]);
        // An experiment's settings take the defaults' place.
        let settings = [("epochs".to_string(), "3".to_string())];
        assert!(config_mismatches(&config, &flags, &settings).is_empty());
        let config = serde_json::json!({"seed": 2, "epochs": 300, "r_max": 0.13});
        assert_eq!(
            config_mismatches(&config, &flags, &settings),
            vec!["epochs = 300 (the experiment sets 3)"]
        );
    }
}

//! The gate's checks of a chapter's measured side, on its [`Snapshot`]: each record against
//! the code now (`stale-measurement`), the records among themselves and against the
//! history (`record-invalid`), and the ledger's rows against the records.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use serde_json::Value;

use crate::diagnostics::Finding;
use crate::measurement::code;
use crate::measurement::finding::MeasurementKind;
use crate::measurement::ledger::{self, Ledger, Row, Status};
use crate::measurement::measure;
use crate::measurement::measured::{self, RecordFile};
use crate::model::snapshot::Snapshot;
use crate::paths::slash;

/// The measured side of `snap`'s chapter, against `ledger`.
pub fn check(snap: &Snapshot, ledger: &Ledger) -> Vec<Finding> {
    let mut findings = Vec::new();
    if snap.measurable {
        findings.extend(staleness(snap));
        findings.extend(record_groups(snap));
        findings.extend(bytecode(snap));
    }
    findings.extend(ledger_rows(snap, ledger));
    if snap.measurable {
        findings.extend(rows_against_records(snap));
    }
    findings
}

/// bytecode-in-tree: compiled Python in a `measure:` chapter's directory or beside one of
/// its sources (`measure` refuses to run with it).
fn bytecode(snap: &Snapshot) -> Vec<Finding> {
    let Some(inputs) = snap.inputs.as_ref().filter(|i| i.command.is_some()) else {
        return Vec::new();
    };
    let found = measure::bytecode_in(&snap.chapter.root, &snap.chapter.dir, inputs);
    let Some(first) = found.first() else { return Vec::new() };
    let kind = MeasurementKind::BytecodeInTree { found: found.clone() };
    vec![Finding::in_chapter(snap.id(), first, 1, kind)]
}

/// What a record of a `measure:` chapter says about the versions it ran with, against
/// what meta.yaml's `measure.versions` declares: one line per difference. A Python
/// chapter's record that names no interpreter was measured before runs were observed.
fn version_changes(snap: &Snapshot, record: &measured::Record) -> Vec<String> {
    let Some(spec) = &snap.chapter.meta.measure else { return Vec::new() };
    let had = &record.provenance.code.dependencies;
    let mut out = Vec::new();
    let python = snap.chapter.meta.artifact.ends_with(".py")
        || spec.command.first().is_some_and(|a| crate::measurement::pyimports::is_python(a));
    if python && !had.contains_key("python") {
        out.push("it does not say which Python ran it, nor what the run read (it was measured before runs were observed)".to_string());
    }
    for (name, want) in &spec.versions {
        match had.get(name) {
            Some(version) if version_matches(version, want) => {}
            Some(version) => out.push(format!(
                "it was measured with {name} {version}, and meta.yaml's `measure.versions` declares {name} {want}"
            )),
            None => out.push(format!(
                "meta.yaml's `measure.versions` declares {name} {want}, and the run did not import it"
            )),
        }
    }
    out
}

/// Whether `version` is `want` or starts with it component by component (`3.11.7` is
/// `3.11`; `3.1` is not `3.11.7`).
fn version_matches(version: &str, want: &str) -> bool {
    let (have, want): (Vec<&str>, Vec<&str>) =
        (version.split('.').collect(), want.split('.').collect());
    want.len() <= have.len() && have.iter().zip(&want).all(|(a, b)| a == b)
}

/// stale-measurement: each record's fingerprint against the code now, and its
/// configuration against the artifact's defaults.
fn staleness(snap: &Snapshot) -> Vec<Finding> {
    let mut findings = Vec::new();
    let index = snap.index.as_ref();
    let Some(inputs) = &snap.inputs else { return findings };
    // Records with the same changes are reported together.
    let mut groups: BTreeMap<Vec<String>, (Vec<String>, PathBuf, usize)> = BTreeMap::new();
    let mut unreadable = None;
    let git = snap.git.clone();
    // The chapter's records with no settings, then each experiment's with its own.
    let experiments = &snap.chapter.meta.experiments;
    let mut all: Vec<(&RecordFile, Vec<(String, String)>)> =
        snap.records.iter().map(|r| (r, Vec::new())).collect();
    for (name, records) in &snap.experiments {
        let settings = experiments.get(name).map(|e| e.settings()).unwrap_or_default();
        all.extend(records.iter().map(|r| (r, settings.clone())));
    }
    for (r, settings) in all {
        let Ok(record) = &r.record else { continue };
        let recorded = &record.provenance.code;
        // What that build read, as it is now.
        let seen = match inputs.clone().as_recorded(&snap.chapter.root, recorded) {
            Ok(seen) => seen,
            Err(e) => {
                unreadable = Some(e);
                break;
            }
        };
        let now = seen.fingerprint(&recorded.config);
        let changes = recorded.changes(&now);
        let mut text: Vec<String> = changes.iter().map(ToString::to_string).collect();
        text.extend(version_changes(snap, record));
        let mut at = changes.first().map(|c| seen.location(c));
        // A changed source: the line of its first changed token, from the recorded
        // commit's copy of it when the history has one.
        if let Some(code::Change::File { path, what: "changed" }) = changes.first() {
            let now_text = std::fs::read_to_string(snap.chapter.root.join(path)).ok();
            let was_text = git.as_ref().and_then(|g| g.show(&record.provenance.commit, path));
            if let (Some(was_text), Some(now_text)) = (was_text, now_text) {
                if let Some(line) = code::first_changed_line(path, &was_text, &now_text) {
                    at = Some((path.clone(), line));
                }
            }
        }
        let config = record.config().cloned().unwrap_or(Value::Null);
        if measured::config_hash(&config) != recorded.config {
            text.push("its configuration hash is not the hash of its metrics' config".to_string());
        } else if now.fingerprint != recorded.fingerprint && changes.is_empty() {
            text.push("its fingerprint does not match its own parts".to_string());
        }
        let flags = index.map(|i| i.flags.as_slice()).unwrap_or_default();
        let mismatches = measured::config_mismatches(&config, flags, &settings);
        if !mismatches.is_empty() {
            if at.is_none() {
                let first = mismatches[0].split(' ').next().unwrap_or("").replace('_', "-");
                let line =
                    flags.iter().find(|f| f.name == format!("--{first}")).map_or(1, |f| f.line);
                at = Some((inputs.artifact.clone(), line));
            }
            let expected = if settings.is_empty() {
                "the artifact's defaults"
            } else {
                "its experiment's (the artifact's defaults with the experiment's args)"
            };
            text.push(format!(
                "it ran with another configuration than {expected} ({})",
                mismatches.join(", ")
            ));
        }
        if text.is_empty() {
            continue;
        }
        let (path, line) = at.unwrap_or_else(|| (slash(&r.repo_path), 1));
        let entry = groups.entry(text).or_insert((Vec::new(), PathBuf::from(path), line));
        entry.0.push(r.key.clone());
    }
    let id = snap.id();
    if let Some(e) = unreadable {
        let kind = MeasurementKind::CodeUnreadable { message: e.message };
        findings.push(Finding::in_chapter(id, e.path, e.line, kind));
    }
    // An experiment's record (`measured/NAME/seed0.json`) among them: every finding names
    // the one command that reruns the chapter and its experiments.
    let experiments =
        groups.values().flat_map(|g| &g.0).any(|r: &String| r.matches('/').count() > 1);
    for (changes, (records, path, line)) in groups {
        let kind = MeasurementKind::StaleMeasurement { records, changes, experiments };
        findings.push(Finding::in_chapter(id, path, line, kind));
    }
    findings
}

/// record-invalid: what a record says must hold together. Its counts and rates agree
/// (`k <= n`, a sibling `rate` is `k / n`), its intervals are ordered, every record of
/// the chapter comes from one commit and one code fingerprint, and, in a git work tree
/// with its full history, each is clean (`dirty: false`) and its commit is in the
/// history.
fn record_groups(snap: &Snapshot) -> Vec<Finding> {
    let mut findings = check_record_group(snap, &snap.records, "a chapter");
    for (name, records) in &snap.experiments {
        findings.extend(check_record_group(snap, records, &format!("experiment `{name}`")));
    }
    findings
}

/// record-invalid for one set of records measured together: the chapter's, or one
/// experiment's (`what`).
fn check_record_group(snap: &Snapshot, records: &[RecordFile], what: &str) -> Vec<Finding> {
    let id = snap.id().to_string();
    let git = snap.git.clone();
    let mut findings = Vec::new();
    let usable: Vec<(&RecordFile, &measured::Record)> =
        records.iter().filter_map(|r| r.record.as_ref().ok().map(|rec| (r, rec))).collect();
    let first = usable.first().map(|(_, r)| r);
    for (file, record) in &usable {
        let text =
            std::fs::read_to_string(snap.chapter.root.join(&file.repo_path)).unwrap_or_default();
        let line_of =
            |needle: &str| text.lines().position(|l| l.contains(needle)).map_or(1, |i| i + 1);
        let mut problems: Vec<(usize, String)> = Vec::new();
        let mut inconsistent = Vec::new();
        consistency(&record.metrics, "metrics", &mut inconsistent);
        problems.extend(inconsistent.into_iter().map(|m| (line_of("\"metrics\":"), m)));
        let p = &record.provenance;
        if !ledger::is_date(&p.date) {
            problems.push((
                line_of("\"date\":"),
                format!("its date {:?} is not a date (YYYY-MM-DD); measure again", p.date),
            ));
        }
        if let Some(first) = first {
            if p.commit != first.provenance.commit {
                problems.push((line_of("\"commit\":"), format!("it was measured at commit {} and {} at {}: every seed of {what} comes from one run of one commit", short(&p.commit), first_key(&usable), short(&first.provenance.commit))));
            }
            if p.code.fingerprint != first.provenance.code.fingerprint {
                problems.push((line_of("\"fingerprint\":"), format!("its code fingerprint differs from {}'s: every seed of {what} is measured on the same code", first_key(&usable))));
            }
        }
        if let Some(git) = &git {
            if p.dirty {
                problems.push((line_of("\"dirty\":"), "it was measured with uncommitted changes to the measured inputs (`dirty: true`); commit them, then measure again".to_string()));
            }
            if !git.has_commit(&p.commit) {
                problems.push((
                    line_of("\"commit\":"),
                    format!("its commit {} is not in this repository's history", short(&p.commit)),
                ));
            }
        }
        for (line, message) in problems {
            let kind = MeasurementKind::RecordInvalid { record: file.key.clone(), message };
            findings.push(Finding::in_chapter(&id, &file.repo_path, line, kind));
        }
    }
    findings
}

/// wallclock: the records were written with a MEASURED row (`cargo xtask measure`
/// writes both), so one MEASURED row says what they say: their commit, their date and
/// the longest seed's wall time in minutes. Rows of other tiers come from other runs.
fn rows_against_records(snap: &Snapshot) -> Vec<Finding> {
    let id = snap.id().to_string();
    let records: Vec<&measured::Record> =
        snap.records.iter().filter_map(|r| r.record.as_ref().ok()).collect();
    let Some(first) = records.first() else { return Vec::new() };
    let longest = records.iter().map(|r| r.provenance.wall_seconds).fold(0.0, f64::max);
    let minutes = ledger::minutes(longest);
    let p = &first.provenance;
    let measured: Vec<&Row> = snap.rows.iter().filter(|r| r.status == Status::Measured).collect();
    let agrees = |r: &&Row| r.commit == p.commit && r.date == p.date && r.wallclock_min == minutes;
    if measured.is_empty() || measured.iter().any(agrees) {
        return Vec::new();
    }
    let row = measured[0];
    let message = format!(
        "no MEASURED row of `{id}` says what its records say (commit {}, date {}, the longest seed {minutes} min; the row of tier `{}` says {}, {}, {} min); the ledger is written by `cargo xtask measure {id}`, never by hand",
        short(&p.commit),
        p.date,
        row.tier,
        short(&row.commit),
        row.date,
        row.wallclock_min
    );
    let kind = MeasurementKind::Wallclock { message };
    vec![Finding::in_chapter(&id, ledger::LEDGER_FILE, row.line, kind)]
}

/// wallclock: the chapter's rows follow the rules and, for a measured chapter, match
/// its records (and a measured chapter has at least one).
fn ledger_rows(snap: &Snapshot, ledger: &Ledger) -> Vec<Finding> {
    let id = snap.id().to_string();
    let index = snap.index.as_ref();
    let file = PathBuf::from(ledger::LEDGER_FILE);
    let wallclock = |line: usize, message: String| {
        Finding::in_chapter(&id, &file, line, MeasurementKind::Wallclock { message })
    };
    let mut findings = Vec::new();
    for p in &ledger.problems {
        match &p.chapter {
            Some(c) if *c == id => findings.push(wallclock(p.line, p.message.clone())),
            None => findings.push(Finding::new(
                &file,
                p.line,
                MeasurementKind::Wallclock { message: p.message.clone() },
            )),
            Some(_) => {}
        }
    }
    if !snap.measurable {
        return findings;
    }
    let has_problem_row = ledger.problems.iter().any(|p| p.chapter.as_deref() == Some(id.as_str()));
    if snap.rows.is_empty() && !has_problem_row && ledger.problems.iter().all(|p| p.line != 1) {
        let (line, what) = match &ledger.text {
            None => (1, format!("{} does not exist", ledger::LEDGER_FILE)),
            Some(text) => {
                (text.lines().count().max(1), format!("{} has no row for it", ledger::LEDGER_FILE))
            }
        };
        findings.push(wallclock(
            line,
            format!(
                "chapter `{id}` is measured, but {what}; run `cargo xtask measure {id}` (it writes the row), or add `{id},{},,,,,PENDING` to record that it is still to be measured",
                ledger::default_tier()
            ),
        ));
    }
    // The configuration the records ran with.
    let hashes: BTreeSet<&str> = snap
        .records
        .iter()
        .filter_map(|r| r.record.as_ref().ok())
        .map(|r| r.provenance.code.config.as_str())
        .collect();
    let flags = index.map(|i| i.flags.as_slice()).unwrap_or_default();
    let off_default = snap.records.iter().filter_map(|r| r.record.as_ref().ok()).any(|r| {
        !measured::config_mismatches(r.config().unwrap_or(&Value::Null), flags, &[]).is_empty()
    });
    for row in snap.rows.iter().filter(|r| r.status == Status::Measured) {
        let problem = if hashes.is_empty() {
            Some("the chapter has no measured records".to_string())
        } else if !hashes.contains(row.config_hash.as_str()) {
            Some(format!(
                "its config_hash {}… is not the configuration of the measured records ({})",
                &row.config_hash[..row.config_hash.len().min(10)],
                hashes
                    .iter()
                    .map(|h| format!("{}…", &h[..h.len().min(10)]))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        } else if off_default {
            Some("the records it comes from ran with another configuration than the artifact's defaults".to_string())
        } else {
            None
        };
        if let Some(problem) = problem {
            findings.push(wallclock(
                row.line,
                format!(
                    "the MEASURED row of `{id}` on tier `{}` no longer matches the artifact: {problem}; rerun `cargo xtask measure {id} --tier {}` and commit chapter/wallclock.csv",
                    row.tier, row.tier
                ),
            ));
        }
    }
    findings
}
/// The first 10 digits of a commit.
fn short(commit: &str) -> &str {
    &commit[..commit.len().min(10)]
}

/// The key of the first usable record, for messages.
fn first_key(usable: &[(&RecordFile, &measured::Record)]) -> String {
    usable.first().map_or_else(String::new, |(f, _)| f.key.clone())
}

/// Problems inside a record's metrics that no run could write: a count's `k` above its
/// `n`, a `rate` beside them that is not `k / n`, an interval whose bounds are reversed.
fn consistency(value: &Value, path: &str, out: &mut Vec<String>) {
    match value {
        Value::Object(fields) => {
            let k = fields.get("k").and_then(Value::as_u64);
            let n = fields.get("n").and_then(Value::as_u64);
            if let (Some(k), Some(n)) = (k, n) {
                if k > n {
                    out.push(format!("{path} has k = {k} above n = {n}"));
                }
                let rate = fields.get("rate").and_then(Value::as_f64);
                if let Some(rate) = rate.filter(|_| n > 0) {
                    if (rate - k as f64 / n as f64).abs() > 1e-9 {
                        out.push(format!("{path}.rate is {rate}, but k / n is {k}/{n}"));
                    }
                }
            }
            for (key, item) in fields {
                consistency(item, &format!("{path}.{key}"), out);
            }
        }
        Value::Array(items) => {
            if let [Some(lo), Some(hi)] =
                [items.first(), items.get(1)].map(|v| v.and_then(Value::as_f64))
            {
                if items.len() == 2 && lo > hi {
                    out.push(format!(
                        "{path} is an interval [{lo}, {hi}] with its bounds reversed"
                    ));
                }
            }
            for (i, item) in items.iter().enumerate() {
                consistency(item, &format!("{path}[{i}]"), out);
            }
        }
        _ => {}
    }
}

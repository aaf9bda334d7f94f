//! The wall-clock ledger: `chapter/wallclock.csv`, every chapter on every hardware tier.
//!
//! ```text
//! chapter,tier,wallclock_min,config_hash,commit,date,status
//! ch4.2-corrections,x86_64-2core,2.35,9f2c…(64 hex),4be1…,2026-12-12,MEASURED
//! ch4.2-corrections,aarch64-8core,,,,,PENDING
//! ```
//!
//! One row per (chapter, tier). A `MEASURED` row has every field: `wallclock_min` is the
//! longest single seed's wall-clock run in minutes (each seed is one reader's run of the
//! artifact), `config_hash` the configuration's hash from the records' code fingerprint,
//! the commit and the day it was measured. A `PENDING` row names a tier still to be
//! measured and carries no numbers. `cargo xtask measure` updates its tier's row, and
//! `cargo xtask measure --merge` the row of every tier its shards have; neither ever
//! duplicates a row.
//!
//! Entry points: [`load`] / [`parse`] read and check it; [`Ledger::upsert`] gives the text
//! with one row replaced or added.

use std::collections::BTreeMap;
use std::io;
use std::path::Path;

/// The ledger's path, relative to the repository root.
pub const LEDGER_FILE: &str = "chapter/wallclock.csv";

/// The ledger's header line, exactly.
pub const HEADER: &str = "chapter,tier,wallclock_min,config_hash,commit,date,status";

/// A row's status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Status {
    /// Measured: every field is filled in.
    #[serde(rename = "MEASURED")]
    Measured,
    /// Still to be measured on this tier: no numbers.
    #[serde(rename = "PENDING")]
    Pending,
}

/// One row of the ledger.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Row {
    /// 1-based line in the file.
    pub line: usize,
    /// The chapter id.
    pub chapter: String,
    /// The hardware tier, e.g. `x86_64-2core`.
    pub tier: String,
    /// Minutes, as written (empty for PENDING).
    pub wallclock_min: String,
    /// The configuration's hash (empty for PENDING).
    pub config_hash: String,
    /// The commit measured (empty for PENDING).
    pub commit: String,
    /// The day measured, `YYYY-MM-DD` (empty for PENDING).
    pub date: String,
    /// MEASURED or PENDING.
    pub status: Status,
}

/// A row (or the header) that breaks the ledger's rules.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// 1-based line.
    pub line: usize,
    /// The row's chapter, when it could be read (None for the file as a whole).
    pub chapter: Option<String>,
    /// What is wrong and how to fix it.
    pub message: String,
}

/// The ledger as read from the tree.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Ledger {
    /// The file's text; `None` when it does not exist.
    pub text: Option<String>,
    /// Every row that follows the rules, in file order.
    pub rows: Vec<Row>,
    /// Every rule broken.
    pub problems: Vec<Problem>,
}

/// Read `ROOT/chapter/wallclock.csv` (a missing file is an empty ledger).
pub fn load(root: &Path) -> io::Result<Ledger> {
    match std::fs::read(root.join(LEDGER_FILE)) {
        Ok(bytes) => Ok(parse(&String::from_utf8_lossy(&bytes))),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Ledger::default()),
        Err(e) => Err(e),
    }
}

fn is_decimal(s: &str) -> bool {
    let Some((int, frac)) = s.split_once('.') else { return false };
    !int.is_empty()
        && !frac.is_empty()
        && int.bytes().all(|b| b.is_ascii_digit())
        && frac.bytes().all(|b| b.is_ascii_digit())
}

/// Whether `s` is a real calendar day written `YYYY-MM-DD`.
pub fn is_date(s: &str) -> bool {
    // Ten bytes: time's `[year]` also reads a leading sign (`+2026-12-12`).
    let format = time::macros::format_description!("[year]-[month]-[day]");
    s.len() == 10 && time::Date::parse(s, format).is_ok()
}

fn is_name(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'))
}

/// Parse ledger text and check every rule.
pub fn parse(text: &str) -> Ledger {
    let mut ledger = Ledger { text: Some(text.to_string()), ..Ledger::default() };
    let fix = "fix the row, or rerun `cargo xtask measure` for its chapter";
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, header)) if header.trim_end_matches('\r') == HEADER => {}
        other => {
            let found = other.map(|(_, h)| h.to_string()).unwrap_or_default();
            ledger.problems.push(Problem {
                line: 1,
                chapter: None,
                message: format!(
                    "the header is `{found}`, not `{HEADER}`; write that header as the first line, then run `cargo xtask check`"
                ),
            });
            return ledger;
        }
    }
    let mut seen: BTreeMap<(String, String), usize> = BTreeMap::new();
    for (i, raw) in lines {
        let line = i + 1;
        let raw = raw.trim_end_matches('\r');
        if raw.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = raw.split(',').collect();
        let chapter = fields.first().map(|s| s.to_string()).filter(|s| is_name(s));
        let mut problem = |message: String| {
            ledger.problems.push(Problem { line, chapter: chapter.clone(), message });
        };
        if fields.len() != 7 {
            problem(format!("the row has {} fields, not the 7 of `{HEADER}`; {fix}", fields.len()));
            continue;
        }
        let [ch, tier, minutes, config, commit, date, status] =
            [0, 1, 2, 3, 4, 5, 6].map(|i| fields[i].trim());
        if !is_name(ch) {
            problem(format!("`{ch}` is not a chapter id; {fix}"));
            continue;
        }
        if tier.is_empty() {
            problem(format!(
                "the tier is empty; name the hardware, e.g. `{}`; {fix}",
                default_tier()
            ));
            continue;
        }
        let status = match status {
            "MEASURED" => Status::Measured,
            "PENDING" => Status::Pending,
            other => {
                problem(format!("the status `{other}` is neither MEASURED nor PENDING; {fix}"));
                continue;
            }
        };
        let mut wrong = Vec::new();
        match status {
            Status::Measured => {
                if !is_decimal(minutes) || minutes.parse::<f64>().map_or(true, |m| m <= 0.0) {
                    wrong.push(format!(
                        "wallclock_min `{minutes}` is not a decimal number of minutes above 0"
                    ));
                }
                if crate::tree::fingerprint::Fingerprint::from_hex(config).is_none() {
                    wrong.push(format!("config_hash `{config}` is not a 64-digit sha256"));
                }
                let hex_commit = (7..=40).contains(&commit.len())
                    && commit.bytes().all(|b| b.is_ascii_hexdigit());
                if !(hex_commit || commit == "unknown") {
                    wrong.push(format!("commit `{commit}` is not a git commit"));
                }
                if !is_date(date) {
                    wrong.push(format!("date `{date}` is not a YYYY-MM-DD day"));
                }
            }
            Status::Pending => {
                if [minutes, config, commit, date].iter().any(|f| !f.is_empty()) {
                    wrong.push(
                        "a PENDING row carries no numbers: leave wallclock_min, config_hash, commit and date empty"
                            .to_string(),
                    );
                }
            }
        }
        if !wrong.is_empty() {
            problem(format!("{}; {fix}", wrong.join("; ")));
            continue;
        }
        let key = (ch.to_string(), tier.to_string());
        if let Some(first) = seen.get(&key) {
            problem(format!(
                "a second row for chapter `{ch}` on tier `{tier}` (the first is on line {first}); keep one row per chapter and tier, then run `cargo xtask check`"
            ));
            continue;
        }
        seen.insert(key, line);
        ledger.rows.push(Row {
            line,
            chapter: ch.to_string(),
            tier: tier.to_string(),
            wallclock_min: minutes.to_string(),
            config_hash: config.to_string(),
            commit: commit.to_string(),
            date: date.to_string(),
            status,
        });
    }
    ledger
}

impl Row {
    /// The row as a CSV line (no line ending).
    pub fn to_csv(&self) -> String {
        let status = match self.status {
            Status::Measured => "MEASURED",
            Status::Pending => "PENDING",
        };
        [
            self.chapter.as_str(),
            &self.tier,
            &self.wallclock_min,
            &self.config_hash,
            &self.commit,
            &self.date,
            status,
        ]
        .join(",")
    }
}

impl Ledger {
    /// The rows of `chapter`.
    pub fn rows_of<'a>(&'a self, chapter: &'a str) -> impl Iterator<Item = &'a Row> + 'a {
        self.rows.iter().filter(move |r| r.chapter == chapter)
    }

    /// The ledger text with `row` in place of the row of its (chapter, tier), or added at
    /// the end. Every other line is kept as it is; a missing file gets its header.
    pub fn upsert(&self, row: &Row) -> String {
        let text = self.text.clone().unwrap_or_else(|| format!("{HEADER}\n"));
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let existing = lines.iter().position(|l| {
            let mut f = l.split(',');
            f.next().map(str::trim) == Some(row.chapter.as_str())
                && f.next().map(str::trim) == Some(row.tier.as_str())
        });
        match existing {
            Some(i) if i > 0 => lines[i] = row.to_csv(),
            _ => lines.push(row.to_csv()),
        }
        let mut out = lines.join("\n");
        out.push('\n');
        out
    }
}

/// The tier name of this machine: `<arch>-<cores>core`, e.g. `x86_64-2core`.
pub fn default_tier() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{}-{cores}core", std::env::consts::ARCH)
}

/// Whether `tier` can be a tier name in the ledger: not empty, no comma, no line break.
pub fn is_tier(tier: &str) -> bool {
    !tier.trim().is_empty() && !tier.contains([',', '\n', '\r'])
}

/// The machine a tier named `<arch>-<N>core` names: (`arch`, N). Other names (`ci-big`)
/// name no particular machine.
pub fn tier_machine(tier: &str) -> Option<(&str, u64)> {
    let (arch, cores) = tier.rsplit_once('-')?;
    let digits = cores.strip_suffix("core")?;
    if arch.is_empty() || digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((arch, digits.parse().ok().filter(|&n| n > 0)?))
}

/// A wall time as the ledger writes it: minutes, rounded up to the hundredth (never 0,
/// never an understatement).
pub fn minutes(seconds: f64) -> String {
    format!("{:.2}", (seconds / 60.0 * 100.0).ceil().max(1.0) / 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HASH: &str = "9f2c4b1e6a7d8c9b0a1f2e3d4c5b6a7988776655443322110011223344556677";

    fn good() -> String {
        format!(
            "{HEADER}\nch-a,x86_64-2core,2.35,{HASH},4be1a2c,2026-12-12,MEASURED\nch-a,aarch64-8core,,,,,PENDING\n"
        )
    }

    #[test]
    fn good_rows_are_read() {
        let ledger = parse(&good());
        assert!(ledger.problems.is_empty(), "{:?}", ledger.problems);
        assert_eq!(ledger.rows.len(), 2);
        assert_eq!(ledger.rows[0].wallclock_min, "2.35");
        assert_eq!(ledger.rows[1].status, Status::Pending);
        assert_eq!(ledger.rows[1].line, 3);
    }

    #[test]
    fn every_rule_is_checked_with_its_line() {
        let cases = [
            ("ch-a,t,2.35,HASH,4be1a2c,2026-12-12,DONE\n", "neither MEASURED"),
            ("ch-a,t,,HASH,4be1a2c,2026-12-12,MEASURED\n", "wallclock_min"),
            ("ch-a,t,2,HASH,4be1a2c,2026-12-12,MEASURED\n", "wallclock_min"),
            ("ch-a,t,2.5,abc,4be1a2c,2026-12-12,MEASURED\n", "config_hash"),
            ("ch-a,t,2.5,HASH,,2026-12-12,MEASURED\n", "commit"),
            ("ch-a,t,2.5,HASH,4be1a2c,2026-02-30,MEASURED\n", "date"),
            ("ch-a,t,2.5,,,,PENDING\n", "PENDING row carries no numbers"),
            ("ch-a,t,2.5,HASH\n", "4 fields"),
            ("ch-a,x86_64-2core,,,,,PENDING\n", "second row"),
        ];
        for (row, expected) in cases {
            let text = good() + &row.replace("HASH", HASH);
            let ledger = parse(&text);
            assert_eq!(ledger.problems.len(), 1, "{row}: {:?}", ledger.problems);
            let p = &ledger.problems[0];
            assert_eq!(p.line, 4, "{row}");
            assert_eq!(p.chapter.as_deref(), Some("ch-a"));
            assert!(p.message.contains(expected), "{row}: {}", p.message);
        }
        let bad_header = parse("chapter,tier\n");
        assert_eq!(bad_header.problems[0].line, 1);
        assert!(bad_header.problems[0].message.contains(HEADER));
    }

    #[test]
    fn dates_are_real_days_written_yyyy_mm_dd() {
        for day in ["2026-12-12", "2024-02-29", "2000-02-29", "0001-01-01", "9999-12-31"] {
            assert!(is_date(day), "{day}");
        }
        for not in [
            "2023-02-29",
            "1900-02-29",
            "2026-04-31",
            "2026-13-01",
            "2026-00-10",
            "2026-01-00",
            "2026-1-01",
            "26-01-01",
            "+2026-01-01",
            "-2026-01-01",
            "2026-+1-01",
            "2026/01/01",
            "2026-01-01 ",
            "",
        ] {
            assert!(!is_date(not), "{not}");
        }
    }

    #[test]
    fn upsert_replaces_the_row_of_its_tier_and_never_duplicates() {
        let ledger = parse(&good());
        let mut row = ledger.rows[1].clone();
        row.status = Status::Measured;
        row.wallclock_min = "9.00".into();
        row.config_hash = HASH.into();
        row.commit = "abcdef1".into();
        row.date = "2026-12-13".into();
        let text = ledger.upsert(&row);
        let again = parse(&text);
        assert!(again.problems.is_empty(), "{:?}", again.problems);
        assert_eq!(again.rows.len(), 2);
        assert_eq!(again.rows[1].wallclock_min, "9.00");
        assert_eq!(parse(&again.upsert(&row)).rows.len(), 2);
        row.tier = "new-tier".into();
        assert_eq!(parse(&again.upsert(&row)).rows.len(), 3);
        let empty = Ledger::default().upsert(&row);
        assert!(empty.starts_with(HEADER), "{empty}");
    }

    #[test]
    fn tier_names_the_machine() {
        let tier = default_tier();
        assert!(tier.starts_with(std::env::consts::ARCH) && tier.ends_with("core"), "{tier}");
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
        assert_eq!(tier_machine(&tier), Some((std::env::consts::ARCH, cores)));
        assert_eq!(tier_machine("x86_64-8core"), Some(("x86_64", 8)));
        assert_eq!(tier_machine("aarch64-4core"), Some(("aarch64", 4)));
        assert_eq!(tier_machine("test-tier"), None);
        assert_eq!(tier_machine("x86_64-0core"), None);
        assert_eq!(tier_machine("-2core"), None);
        assert!(is_tier("x86_64-2core") && !is_tier("") && !is_tier("a,b"));
    }

    #[test]
    fn minutes_round_up_to_the_hundredth() {
        assert_eq!(minutes(0.001), "0.01");
        assert_eq!(minutes(46.0), "0.77");
        assert_eq!(minutes(60.0), "1.00");
        assert_eq!(minutes(60.1), "1.01");
    }
}

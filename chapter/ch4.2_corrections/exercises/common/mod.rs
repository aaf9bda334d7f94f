//! What the exercise checks share: the thresholds in `meta.yaml`, the chapter's run (made
//! once, then reused by every check), and how to read its `metrics.json`.
//!
//! The run is the real `dagger` binary with the chapter's configuration. Its output is kept
//! in `target/tmp/exercise-runs/<key>/`, where the key is the sha256 of the binary and of
//! its arguments: the second check (and every later run of either) reads the same
//! `metrics.json` instead of training again, and a rebuilt binary or other arguments get a
//! fresh run. Delete the directory to force one.

#![allow(dead_code)] // each check uses its own part of this module

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;
use sha2::{Digest, Sha256};

/// The chapter's run: seed 0, every other flag at its default.
pub const CHAPTER_RUN: &[&str] = &["--seed", "0"];

/// One round of `metrics.json` (the fields the checks read).
#[derive(Debug, Clone, Deserialize)]
pub struct Round {
    pub label: String,
    pub k: usize,
    pub n: usize,
    pub rate: f64,
    pub wilson: [f64; 2],
    pub diff: Option<f64>,
    pub diff_ci: Option<[f64; 2]>,
    pub significant: Option<bool>,
}

/// `metrics.json` as the artifact writes it (the fields the checks read).
#[derive(Debug, Clone, Deserialize)]
pub struct Metrics {
    pub rounds: Vec<Round>,
    pub best_on_test: usize,
    pub best_on_val: usize,
}

/// A measured record, `measured/seed<N>.json`: the metrics of one seed.
#[derive(Debug, Clone, Deserialize)]
pub struct Record {
    pub seed: u64,
    pub metrics: Metrics,
}

/// The chapter directory.
pub fn chapter_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `exercise_checks.<exercise>.<key>` from meta.yaml, as a number.
pub fn threshold(exercise: &str, key: &str) -> Result<f64, String> {
    let path = chapter_dir().join("meta.yaml");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("{}: {e}; run the check from the repository", path.display()))?;
    let meta: serde_yaml::Value = serde_yaml::from_str(&text)
        .map_err(|e| format!("{}: {e}; fix meta.yaml", path.display()))?;
    let value = &meta["extra"]["exercise_checks"][exercise][key];
    value.as_f64().ok_or_else(|| {
        format!(
            "{}: `extra.exercise_checks.{exercise}.{key}` is {}; set it to a number (a rate in [0, 1])",
            path.display(),
            if value.is_null() {
                "not set".to_string()
            } else {
                format!("`{value:?}`")
            }
        )
    })
}

/// Run the `dagger` binary with `args`, or reuse the output of an earlier identical run.
/// Returns the directory holding `metrics.json`.
pub fn run_cached(args: &[&str]) -> Result<PathBuf, String> {
    let binary = env!("CARGO_BIN_EXE_dagger");
    let bytes = std::fs::read(binary).map_err(|e| format!("{binary}: {e}; build the crate"))?;
    let mut hash = Sha256::new();
    hash.update(&bytes);
    for arg in args {
        hash.update(arg.as_bytes());
        hash.update([0]);
    }
    let key: String = hash
        .finalize()
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect();
    let runs = Path::new(env!("CARGO_TARGET_TMPDIR")).join("exercise-runs");
    let done = runs.join(&key);
    if done.join("metrics.json").is_file() {
        eprintln!(
            "reusing the run in {} (delete it to run again)",
            done.display()
        );
        return Ok(done);
    }
    let scratch = runs.join(format!("{key}.partial{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
    eprintln!(
        "running dagger {} (this trains the chapter's loop; minutes in a release build)",
        args.join(" ")
    );
    let status = Command::new(binary)
        .args(args)
        .arg("--out")
        .arg(&scratch)
        .status()
        .map_err(|e| format!("cannot start {binary}: {e}"))?;
    if !status.success() {
        return Err(format!(
            "dagger {} failed ({status}); its error is printed above",
            args.join(" ")
        ));
    }
    // Publish the finished run in one step; if another check published it meanwhile, use theirs.
    if std::fs::rename(&scratch, &done).is_err() && done.join("metrics.json").is_file() {
        let _ = std::fs::remove_dir_all(&scratch);
    }
    if !done.join("metrics.json").is_file() {
        return Err(format!(
            "the run finished but {} has no metrics.json",
            done.display()
        ));
    }
    Ok(done)
}

/// Read `metrics.json` from a run directory.
pub fn metrics(dir: &Path) -> Result<Metrics, String> {
    let path = dir.join("metrics.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let metrics: Metrics = serde_json::from_str(&text).map_err(|e| {
        format!(
            "{}: {e}; delete the directory and run again",
            path.display()
        )
    })?;
    if metrics.rounds.len() < 2 || metrics.best_on_val >= metrics.rounds.len() {
        return Err(format!(
            "{}: fewer than two rounds, or no selected round",
            path.display()
        ));
    }
    Ok(metrics)
}

/// The chapter's run (seed 0), made once and shared by every check.
pub fn chapter_run() -> Result<Metrics, String> {
    metrics(&run_cached(CHAPTER_RUN)?)
}

/// Every `measured/seed<N>.json` of the chapter, in seed order (none before the chapter is
/// measured).
pub fn measured_records() -> Result<Vec<Record>, String> {
    let dir = chapter_dir().join("measured");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Ok(Vec::new());
    };
    let mut records = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !(name.starts_with("seed") && name.ends_with(".json")) {
            continue;
        }
        let text = std::fs::read_to_string(entry.path()).map_err(|e| format!("{name}: {e}"))?;
        let record: Record = serde_json::from_str(&text)
            .map_err(|e| format!("measured/{name}: {e}; rerun `cargo xtask measure`"))?;
        records.push(record);
    }
    records.sort_by_key(|r| r.seed);
    Ok(records)
}

/// The round with the highest test rate, BC included; ties go to the earliest.
pub fn peak(rounds: &[Round]) -> usize {
    let mut best = 0;
    for (i, r) in rounds.iter().enumerate() {
        if r.rate > rounds[best].rate {
            best = i;
        }
    }
    best
}

/// Whether no round's test rate is below the one before it.
pub fn monotonic(rounds: &[Round]) -> bool {
    rounds.windows(2).all(|w| w[1].rate >= w[0].rate)
}

/// A rate as a percentage with one decimal.
pub fn pct(rate: f64) -> String {
    format!("{:.1}%", 100.0 * rate)
}

/// The curve, one line per round, for the check's output.
pub fn curve(rounds: &[Round]) -> String {
    rounds
        .iter()
        .map(|r| {
            format!(
                "  {:<9} {:>4}/{:<4} {:>6}  [{}, {}]\n",
                r.label,
                r.k,
                r.n,
                pct(r.rate),
                pct(r.wilson[0]),
                pct(r.wilson[1])
            )
        })
        .collect()
}

/// Rounds for the checks' own tests: test rates out of 200.
pub fn rounds_of(ks: &[usize]) -> Vec<Round> {
    ks.iter()
        .enumerate()
        .map(|(i, &k)| Round {
            label: if i == 0 {
                "BC".to_string()
            } else {
                format!("DAgger {i}")
            },
            k,
            n: 200,
            rate: k as f64 / 200.0,
            wilson: [0.0, 1.0],
            diff: (i > 0).then(|| (k as f64 - ks[0] as f64) / 200.0),
            diff_ci: (i > 0).then_some([-0.05, 0.05]),
            significant: (i > 0).then_some(false),
        })
        .collect()
}

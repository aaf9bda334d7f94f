//! What a chapter's experiment binary needs besides its algorithm: checks for its
//! command-line values, progress reporting, JSON files written atomically, and the
//! statistics of its results ([`stats`]). It lives here so that the file a learner reads
//! holds the algorithm only.

use std::io::IsTerminal;
use std::path::Path;

pub use indicatif::{ParallelProgressIterator, ProgressBar};
use indicatif::{ProgressFinish, ProgressStyle};
use serde::Serialize;

pub mod stats;

/// A `clap` value parser for a count that must be at least 1 (episodes, rounds, units):
/// zero would make an experiment empty.
pub fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        parsed => parsed.map_err(|e| e.to_string()),
    }
}

/// A `clap` value parser for a count in [1, `end`): zero would make an experiment empty,
/// and `end` is where the count would reach numbers kept for something else.
pub fn count_below(
    end: usize,
) -> impl Fn(&str) -> Result<usize, String> + Clone + Send + Sync + 'static {
    move |text| match at_least_one(text)? {
        n if n < end => Ok(n),
        _ => Err(format!("must be below {end}")),
    }
}

/// A `clap` value parser for a probability that is never 0: a number in (0, 1].
pub fn in_unit_interval(text: &str) -> Result<f32, String> {
    in_range(0.0, 1.0, "")(text)
}

/// A `clap` value parser for a number in the half-open range (`lo`, `hi`]; `what` (which
/// may be empty) is appended to the error, saying what the range is.
pub fn in_range(
    lo: f32,
    hi: f32,
    what: &'static str,
) -> impl Fn(&str) -> Result<f32, String> + Clone + Send + Sync + 'static {
    move |text| {
        let x: f32 = text.parse().map_err(|e| format!("{e}"))?;
        if x > lo && x <= hi {
            Ok(x)
        } else {
            Err(format!("must be in ({lo}, {hi}]{what}"))
        }
    }
}

/// A progress bar over `len` items labelled `what` on a terminal, cleared when it is
/// dropped, and one plain line on stderr otherwise (CI logs), where the bar is hidden.
/// With [`ParallelProgressIterator::progress_with`] it counts a rayon iterator's items.
pub fn progress(what: &str, len: usize) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        eprintln!("{what}: {len} episodes");
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template("{msg:>20} [{bar:30}] {pos}/{len}").expect("valid");
    let bar = ProgressBar::new(len as u64).with_style(style).with_message(what.to_string());
    bar.with_finish(ProgressFinish::AndClear)
}

/// Writes `value` as pretty JSON (with a final newline) to `path`, atomically: into a
/// temporary file beside it, then renamed into place, so a failed run leaves the old file.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<(), String> {
    let text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())? + "\n";
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_must_be_positive_integers() {
        assert_eq!(at_least_one("3"), Ok(3));
        assert_eq!(at_least_one("0"), Err("must be at least 1".into()));
        assert!(at_least_one("-1").is_err());
        assert!(at_least_one("two").is_err());
    }

    #[test]
    fn counts_below_a_bound_stop_before_it() {
        assert_eq!(count_below(99)("98"), Ok(98));
        assert_eq!(count_below(99)("99"), Err("must be below 99".into()));
        assert_eq!(count_below(99)("0"), Err("must be at least 1".into()));
    }

    #[test]
    fn ranges_are_half_open() {
        assert_eq!(in_unit_interval("1"), Ok(1.0));
        assert_eq!(in_unit_interval("0.5"), Ok(0.5));
        assert_eq!(in_unit_interval("0"), Err("must be in (0, 1]".into()));
        assert_eq!(
            in_range(0.1, 0.24, ", the spawn annulus")("0.3"),
            Err("must be in (0.1, 0.24], the spawn annulus".into())
        );
        assert!(in_unit_interval("NaN").is_err());
        assert!(in_unit_interval("x").is_err());
    }

    #[test]
    fn json_is_written_whole_and_a_bad_path_is_named() {
        let dir = std::env::temp_dir().join(format!("plumbing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.json");
        write_json(&path, &serde_json::json!({"k": 1})).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "{\n  \"k\": 1\n}\n");
        assert!(!dir.join("out.json.tmp").exists());
        let missing = dir.join("no/such/dir/out.json");
        let err = write_json(&missing, &1).unwrap_err();
        assert!(err.contains("cannot write") && err.contains("out.json"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

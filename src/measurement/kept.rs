//! Files a measured run writes besides its metrics that the chapter keeps: `keep:` in
//! `meta.yaml` names them (e.g. trained weights a page loads); `cargo xtask measure`
//! carries them, for the default seed, from the run's `--out` in the run's shard
//! (`DIR/<id>/kept/`, [`crate::measurement::shard::write_kept`]) into `measured/` next to the records,
//! and the default seed's record holds their sha256 (`provenance.kept`). So the
//! record's code fingerprint covers them (kept files from other code are as stale as the
//! record), and the gate reports a kept file that is missing or was edited
//! (`kept-file-changed`).
//!
//! Entry points: [`collect`] (the measure command) and [`check`] (the gate).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::diagnostics::Finding;
use crate::measurement::finding::MeasurementKind;
use crate::measurement::measured::{RecordFile, MEASURED_DIR};
use crate::tree::chapter::Chapter;
use crate::tree::fingerprint::Fingerprint;

/// Where a kept file lives, relative to the chapter directory.
pub fn key_of(name: &str) -> String {
    format!("{MEASURED_DIR}/{name}")
}

/// Why a kept file cannot be kept.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct KeepError {
    /// What is wrong, ending with what to do.
    pub message: String,
}

/// Whether `name` is a plain file name that cannot clash with a record.
fn valid_name(name: &str) -> bool {
    let plain = !name.is_empty() && !name.starts_with('.') && !name.contains(['/', '\\']);
    plain && !name.ends_with(".json")
}

/// The kept files of a run that wrote into `out`: name → sha256. Errors when a name is not
/// a plain file name or the run did not write the file.
pub fn collect(chapter: &Chapter, out: &Path) -> Result<BTreeMap<String, String>, KeepError> {
    let mut kept = BTreeMap::new();
    for name in &chapter.meta.keep {
        if !valid_name(name) {
            return Err(KeepError {
                message: format!(
                    "{}: `keep: {name}` is not a plain file name (no `/`, no leading `.`, not \
                     `.json`); name a file the artifact writes into --out",
                    chapter.meta_path().display()
                ),
            });
        }
        let bytes = std::fs::read(out.join(name)).map_err(|e| KeepError {
            message: format!(
                "the run wrote no `{name}` into --out ({e}), which meta.yaml's `keep:` names; \
                 write it from the artifact or remove it from `keep:`"
            ),
        })?;
        kept.insert(name.clone(), Fingerprint::of(&bytes).hex());
    }
    Ok(kept)
}

/// The gate's findings: every file a record says it kept must be in `measured/` with the
/// bytes it had.
pub fn check(chapter: &Chapter, records: &[RecordFile]) -> Vec<Finding> {
    let mut out = Vec::new();
    let default_seed = chapter.meta.default_seed.unwrap_or(0);
    for file in records {
        let Ok(record) = &file.record else { continue };
        let finding = |name: &str, what| {
            let key = key_of(name);
            let kind = MeasurementKind::KeptFileChanged {
                file: key.clone(),
                record: file.key.clone(),
                what,
            };
            Finding::in_chapter(chapter.id(), chapter.dir.join(key), 1, kind)
        };
        if file.seed == default_seed {
            let unrecorded =
                chapter.meta.keep.iter().filter(|n| !record.provenance.kept.contains_key(*n));
            out.extend(unrecorded.map(|n| finding(n, "is not kept yet (measured before `keep:` named it): there is no sha256 for it in")));
        }
        for (name, sha) in &record.provenance.kept {
            let path: PathBuf = chapter.dir.join(key_of(name));
            let what = match std::fs::read(chapter.root.join(&path)) {
                Ok(bytes) if Fingerprint::of(&bytes).hex() == *sha => continue,
                Ok(_) => "was edited after the run: its sha256 is not the one in",
                Err(_) => "is missing, though its sha256 is in",
            };
            out.push(finding(name, what));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::measurement::measured;

    /// The gate's `what` for each finding on a chapter that keeps `w.bin`.
    fn whats(chapter: &Chapter, record: &measured::Record) -> Vec<&'static str> {
        let file = RecordFile {
            key: "measured/seed0.json".into(),
            repo_path: chapter.dir.join("measured/seed0.json"),
            seed: 0,
            hash: Fingerprint::of(b""),
            record: Ok(record.clone()),
        };
        check(chapter, &[file])
            .into_iter()
            .map(|f| match f.kind_of::<MeasurementKind>() {
                Some(MeasurementKind::KeptFileChanged { what, .. }) => *what,
                other => panic!("{other:?}"),
            })
            .collect()
    }

    #[test]
    fn the_gate_reports_kept_files_missing_edited_or_unrecorded() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().canonicalize().unwrap();
        let here = Path::new(env!("CARGO_MANIFEST_DIR"));
        let bytes =
            std::fs::read(here.join("chapter/ch4.2_corrections/measured/seed0.json")).unwrap();
        let mut record = measured::parse(&bytes, "ch4.2-corrections", 0).unwrap();
        // The real record keeps the chapter's own files: this chapter keeps only w.bin.
        record.provenance.kept.clear();
        let meta_text =
            "id: ch4.2-corrections\ntitle: T\nartifact: a.rs\nobjectives: [o]\nkeep: [w.bin]\n";
        let meta =
            crate::tree::chapter::parse_meta(Path::new("meta.yaml"), meta_text.as_bytes()).unwrap();
        let meta_text = meta_text.to_string();
        let chapter = Chapter { root: root.clone(), dir: PathBuf::from("ch"), meta, meta_text };
        std::fs::create_dir_all(root.join("ch/measured")).unwrap();
        assert_eq!(
            whats(&chapter, &record),
            ["is not kept yet (measured before `keep:` named it): there is no sha256 for it in"]
        );
        std::fs::write(root.join("ch/measured/w.bin"), b"weights").unwrap();
        let kept = collect(&chapter, &root.join("ch/measured")).unwrap();
        assert_eq!(kept["w.bin"], Fingerprint::of(b"weights").hex());
        record.provenance.kept = kept;
        assert_eq!(whats(&chapter, &record), Vec::<&str>::new());
        std::fs::write(root.join("ch/measured/w.bin"), b"edited").unwrap();
        assert_eq!(
            whats(&chapter, &record),
            ["was edited after the run: its sha256 is not the one in"]
        );
        std::fs::remove_file(root.join("ch/measured/w.bin")).unwrap();
        assert_eq!(whats(&chapter, &record), ["is missing, though its sha256 is in"]);
        let err = collect(&chapter, &root.join("ch/measured")).unwrap_err();
        assert!(err.message.contains("the run wrote no `w.bin`"), "{err}");
    }

    #[test]
    fn kept_names_are_plain_files_that_are_not_records() {
        assert!(valid_name("policy.safetensors"));
        for bad in ["", ".hidden", "a/b", "..", "seed0.json", "a\\b"] {
            assert!(!valid_name(bad), "{bad:?}");
        }
    }
}

//! Every chapter of a tree, loaded in discovery order: a chapter whose `meta.yaml` cannot
//! be used, or whose id another chapter already has, comes back as a finding.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::diagnostics::Finding;
use crate::tree::chapter::{
    discover, load, Chapter, ChapterError, PathError, ReadError, META_FILE,
};
use crate::tree::finding::TreeKind;

/// Load every chapter under `root`, in discovery order. A chapter whose `meta.yaml` cannot
/// be used comes back as its findings (every problem of the file), and so does a second chapter with an id already taken.
pub fn load_all(root: &Path) -> Result<Vec<Result<Chapter, Vec<Finding>>>, ReadError> {
    let root = root.canonicalize().map_err(|_| ReadError::Root { path: root.to_path_buf() })?;
    if !root.is_dir() {
        return Err(ReadError::Root { path: root });
    }
    let dirs = discover(&root)?;
    let mut seen: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut out = Vec::with_capacity(dirs.len());
    for dir in dirs {
        let meta_path = dir.join(META_FILE);
        match load(&root, &dir) {
            Ok(ch) => {
                if let Some(first) = seen.get(ch.id()) {
                    let message = format!(
                        "id `{}` is already used by {}; give each chapter its own id",
                        ch.id(),
                        first.display()
                    );
                    let line = ch.meta_line("id");
                    out.push(Err(vec![Finding::new(
                        meta_path,
                        line,
                        TreeKind::MetaInvalid { message },
                    )]));
                } else {
                    seen.insert(ch.id().to_string(), meta_path);
                    out.push(Ok(ch));
                }
            }
            Err(ChapterError::Meta { path, problems }) => {
                let findings = problems.into_iter().map(|p| {
                    let kind = TreeKind::MetaInvalid { message: p.message };
                    Finding::new(&path, p.line, kind).at_column(Some(p.column))
                });
                out.push(Err(findings.collect()));
            }
            Err(ChapterError::OutsideRoot { path, target }) => {
                let chapter = path.display().to_string();
                let error = PathError::SymlinkEscape { path: chapter.clone(), target };
                let kind = TreeKind::PathEscape { error };
                out.push(Err(vec![Finding::in_chapter(&chapter, meta_path, 1, kind)]));
            }
            Err(ChapterError::Io { path, source }) => return Err(ReadError::Io { path, source }),
        }
    }
    Ok(out)
}

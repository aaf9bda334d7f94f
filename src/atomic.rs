//! Files written whole or not at all: what the tool generates (pages, locks, records,
//! builds) never lies half-written on disk, and a failed write leaves the old file.

use std::fs::File;
use std::io::{self, Write};
use std::path::Path;

/// Write `bytes` to `path` atomically: a temporary file in the same directory (a rename
/// does not cross file systems), synced to disk, then renamed over the target. A failed
/// write removes the temporary file. The errors are the system's own; the caller names
/// `path`.
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // `.NAME.tmp…`, which `cargo xtask serve` knows for a file rendering writes. Created
    // by `File::create_new`, the file gets a new file's usual permissions (0666 under the
    // umask), not the owner-only 0600 of tempfile's own files, and tempfile adds no
    // temporary path to the errors.
    let prefix = format!(".{name}.tmp");
    let mut tmp = tempfile::Builder::new().prefix(&prefix).make_in(dir, |p| File::create_new(p))?;
    tmp.as_file_mut().write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_replaces_the_file() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("f.lock");
        write(&path, b"one").unwrap();
        write(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn written_files_get_the_permissions_of_a_created_file() {
        use std::os::unix::fs::PermissionsExt;
        let tmp = tempfile::tempdir().unwrap();
        let created = tmp.path().join("created");
        File::create(&created).unwrap();
        let written = tmp.path().join("written");
        write(&written, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode();
        assert_eq!(mode(&written), mode(&created));
    }

    #[test]
    fn a_failed_write_gives_the_system_error_and_leaves_no_temporary_file() {
        let tmp = tempfile::tempdir().unwrap();
        let missing = tmp.path().join("missing/f.lock");
        let err = write(&missing, b"x").unwrap_err();
        assert_eq!(err.to_string(), File::create(&missing).unwrap_err().to_string());
        // A directory in the way: the rename fails after the temporary file is written.
        let dir = tmp.path().join("d");
        std::fs::create_dir_all(dir.join("inner")).unwrap();
        assert!(write(&dir, b"x").is_err());
        let names: Vec<_> =
            std::fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, ["d"]);
    }
}

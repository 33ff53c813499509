//! Atomic file replacement.
//!
//! [`write_atomic`] writes to a hidden temporary file in the destination's
//! directory, flushes it to disk, and renames it over the destination. On
//! POSIX file systems the rename is atomic, so the destination is always
//! either the old complete file or the new complete file.

use std::ffi::OsString;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::IoError;

/// Distinguishes temporary files of concurrent writes from one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Write `bytes` to `path` atomically.
///
/// The data is first written to a temporary sibling file (same directory,
/// named `.<file>.tmp-<pid>-<n>`), fsynced, and then renamed over `path`.
/// A crash never leaves a half-written `path`; on error the temporary file
/// is removed (best effort) and `path` is left untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = temp_sibling(path)?;
    let result = write_and_sync(&tmp, bytes)
        .and_then(|()| fs::rename(&tmp, path))
        .map_err(|e| IoError::write(path, e));
    if result.is_err() {
        // The temporary may or may not exist; nothing useful to do if this fails.
        let _ = fs::remove_file(&tmp);
        return result;
    }
    sync_parent_dir(path);
    Ok(())
}

/// The temporary file name used for writing `path`.
fn temp_sibling(path: &Path) -> Result<PathBuf, IoError> {
    let Some(file_name) = path.file_name() else {
        return Err(IoError::write(
            path,
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "path does not name a file",
            ),
        ));
    };
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut name = OsString::from(".");
    name.push(file_name);
    name.push(format!(".tmp-{}-{n}", std::process::id()));
    Ok(path.with_file_name(name))
}

fn write_and_sync(tmp: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut file = File::create(tmp)?;
    file.write_all(bytes)?;
    file.sync_all()
}

/// Makes the rename durable by syncing the directory entry (POSIX only).
///
/// Best effort: the file content is already complete and in place, so a
/// failure here is not reported.
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

#[cfg(test)]
pub(crate) mod test_dir {
    //! Scratch directories for the crate's tests.

    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicU64, Ordering};

    static N: AtomicU64 = AtomicU64::new(0);

    /// A fresh empty directory, removed when dropped.
    pub(crate) struct TestDir(PathBuf);

    impl TestDir {
        pub(crate) fn new(tag: &str) -> Self {
            let n = N.fetch_add(1, Ordering::Relaxed);
            let p = std::env::temp_dir()
                .join(format!("houle-io-test-{}-{tag}-{n}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).expect("create test dir");
            TestDir(p)
        }

        pub(crate) fn path(&self) -> &Path {
            &self.0
        }

        /// Names of all entries in the directory, sorted.
        pub(crate) fn entries(&self) -> Vec<String> {
            let mut v: Vec<String> = std::fs::read_dir(&self.0)
                .expect("read test dir")
                .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        }
    }

    impl Drop for TestDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_dir::TestDir;
    use super::*;

    #[test]
    fn atomic_write_creates_file_without_leftovers() {
        let dir = TestDir::new("atomic-create");
        let p = dir.path().join("out.txt");
        write_atomic(&p, b"hello\n").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"hello\n");
        assert_eq!(dir.entries(), vec!["out.txt".to_string()]);
    }

    #[test]
    fn atomic_write_overwrites_existing_file() {
        let dir = TestDir::new("atomic-overwrite");
        let p = dir.path().join("out.bin");
        write_atomic(&p, &[1u8; 1000]).unwrap();
        write_atomic(&p, b"short").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"short");
        write_atomic(&p, b"").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"");
        assert_eq!(dir.entries(), vec!["out.bin".to_string()]);
    }

    #[test]
    fn atomic_write_into_missing_directory_is_an_error() {
        let dir = TestDir::new("atomic-missing");
        let p = dir.path().join("no").join("such").join("dir.txt");
        let err = write_atomic(&p, b"x").unwrap_err();
        match &err {
            IoError::Write { path, .. } => assert_eq!(path, &p),
            other => panic!("unexpected error {other:?}"),
        }
        assert!(err.to_string().starts_with("cannot write "));
        assert!(dir.entries().is_empty());
    }

    #[test]
    fn atomic_write_over_a_directory_fails_and_cleans_up() {
        let dir = TestDir::new("atomic-dir");
        let target = dir.path().join("sub");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("keep"), b"k").unwrap();
        assert!(write_atomic(&target, b"x").is_err());
        // Only the directory remains, with its content; no temporary file.
        assert_eq!(dir.entries(), vec!["sub".to_string()]);
        assert_eq!(fs::read(target.join("keep")).unwrap(), b"k");
    }

    #[test]
    fn temp_name_is_hidden_sibling() {
        let t = temp_sibling(Path::new("/a/b/frame.vtp")).unwrap();
        assert_eq!(t.parent().unwrap(), Path::new("/a/b"));
        let name = t.file_name().unwrap().to_string_lossy().into_owned();
        let prefix = format!(".frame.vtp.tmp-{}-", std::process::id());
        assert!(name.starts_with(&prefix), "{name}");
        assert!(temp_sibling(Path::new("/")).is_err());
    }
}

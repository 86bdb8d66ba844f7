//! Writing output files so that a failure, a kill or a second writer never leaves a damaged or
//! half-written one: everything goes to a uniquely named temporary file beside the target, then
//! is renamed over it; a target that exists but is not a regular file (a device node, a folder,
//! a pipe) is refused rather than replaced.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("shadel-atomic-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("out.txt");
//! shadel_engine::atomic_file::write(&path, b"hello").unwrap();
//! assert_eq!(std::fs::read(&path).unwrap(), b"hello");
//! assert!(shadel_engine::atomic_file::write(&dir, b"x").is_err(), "a folder is not replaced");
//! ```

use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Refuses a target that exists and is not a regular file.
fn check_target(path: &Path) -> io::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Err(io::Error::new(io::ErrorKind::AlreadyExists, format!("{} exists and is not a regular file; not replacing it", path.display()))),
        _ => Ok(()),
    }
}

/// A temporary path beside `path`, unique to this process and call.
fn temporary(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "output".into());
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    // The target's extension stays last: some writers (EXR) choose their format by it.
    path.with_file_name(format!(".{name}.{}.{}.tmp{ext}", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed)))
}

/// Lets `write` fill a temporary file, then renames it over `path`; the temporary file is
/// removed on any failure.
pub fn write_with<E: From<io::Error>>(path: &Path, write: impl FnOnce(&Path) -> Result<(), E>) -> Result<(), E> {
    check_target(path)?;
    let tmp = temporary(path);
    let result = write(&tmp).and_then(|()| std::fs::rename(&tmp, path).map_err(E::from));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_with(path, |tmp| std::fs::write(tmp, bytes))
}

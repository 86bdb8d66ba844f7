//! Writing output files so that a failure, a kill or a second writer never leaves a damaged or
//! half-written one: everything goes to a uniquely named temporary file beside the target, then
//! is renamed over it; a target that exists but is not a regular file (a device node, a folder,
//! a pipe) is refused rather than replaced.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("shadel-atomic-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("out.txt");
//! shadel_scene::atomic_file::write(&path, b"hello").unwrap();
//! assert_eq!(std::fs::read(&path).unwrap(), b"hello");
//! assert!(shadel_scene::atomic_file::write(&dir, b"x").is_err(), "a folder is not replaced");
//! ```

use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Refuses a target that exists and is not a regular file.
fn check_target(path: &Path) -> io::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!("{} exists and is not a regular file; not replacing it", path.display()),
        )),
        _ => Ok(()),
    }
}

/// A temporary path beside `path`, unique to this process and call.
fn temporary(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    // The target's extension stays last: some writers (EXR) choose their format by it.
    path.with_file_name(format!(
        ".{name}.{}.{}.tmp{ext}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ))
}

/// Lets `write` fill a temporary file, then renames it over `path`; the temporary file is
/// removed on any failure.
pub fn write_with<E: From<io::Error>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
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
    write_with(path, |tmp| write_all_chunked(&mut std::fs::File::create(tmp)?, bytes))
}

/// Writes `bytes` in 1 MiB pieces. One `write` call of a whole 118 MB layout ran 20× slower than
/// the same bytes in pieces on the development VM's ext4 (2.2 s against 0.11 s): the kernel
/// copies a huge single write into the page cache page by page under one lock.
pub fn write_all_chunked(file: &mut impl io::Write, bytes: &[u8]) -> io::Result<()> {
    for piece in bytes.chunks(1 << 20) {
        file.write_all(piece)?;
    }
    Ok(())
}

/// An output folder written as a unit: every file goes into a hidden staging folder beside the
/// target, and [`OutputDir::commit`] moves them in together once all are written — a render that
/// fails or is killed half-way leaves the previous outputs as they were, never a mix. Files of
/// the previous run with names in `known` that this run did not write are removed on commit, so
/// the folder describes one run. Other files in the folder are left alone.
///
/// ```
/// use shadel_scene::atomic_file::OutputDir;
/// let target = std::env::temp_dir().join(format!("shadel-outdir-doc-{}", std::process::id()));
/// let out = OutputDir::new(&target).unwrap();
/// std::fs::write(out.file("a.txt"), b"new").unwrap();
/// assert!(!target.join("a.txt").exists(), "nothing is visible before the commit");
/// out.commit(&["a.txt", "b.txt"]).unwrap();
/// assert_eq!(std::fs::read(target.join("a.txt")).unwrap(), b"new");
/// ```
pub struct OutputDir {
    target: PathBuf,
    staging: PathBuf,
}

impl OutputDir {
    /// Prepares a staging folder for `target` (whose parent is created if missing). Staging
    /// folders that killed processes left beside it are removed.
    pub fn new(target: &Path) -> io::Result<Self> {
        if let Ok(m) = std::fs::metadata(target) {
            if !m.is_dir() {
                return Err(io::Error::new(
                    io::ErrorKind::AlreadyExists,
                    format!("{} exists and is not a folder", target.display()),
                ));
            }
        }
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)?;
        let prefix = format!(".{name}.staging.");
        if let Ok(entries) = std::fs::read_dir(&parent) {
            for e in entries.flatten() {
                let file = e.file_name().to_string_lossy().into_owned();
                let pid = file
                    .strip_prefix(&prefix)
                    .and_then(|rest| rest.split('.').next())
                    .and_then(|p| p.parse::<u32>().ok());
                // Only folders of processes that no longer run (Linux: no /proc entry).
                if pid.is_some_and(|p| {
                    p != std::process::id()
                        && Path::new("/proc/self").exists()
                        && !Path::new(&format!("/proc/{p}")).exists()
                }) {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let staging = parent.join(format!(
            "{prefix}{}.{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir(&staging)?;
        Ok(OutputDir { target: target.to_path_buf(), staging })
    }

    /// Where to write the output file `name` (in the staging folder).
    pub fn file(&self, name: &str) -> PathBuf {
        self.staging.join(name)
    }

    /// Moves the staged files into the target: one rename of the whole folder when the target
    /// does not exist, else one rename per file (each atomic), then removes the previous run's
    /// files named in `known` that were not written this time.
    pub fn commit(self, known: &[&str]) -> io::Result<()> {
        if std::fs::rename(&self.staging, &self.target).is_ok() {
            return Ok(());
        }
        let mut written = Vec::new();
        for e in std::fs::read_dir(&self.staging)? {
            let e = e?;
            let dest = self.target.join(e.file_name());
            check_target(&dest)?;
            std::fs::rename(e.path(), &dest)?;
            written.push(e.file_name().to_string_lossy().into_owned());
        }
        for name in known.iter().filter(|n| !written.iter().any(|w| w == *n)) {
            let old = self.target.join(name);
            if std::fs::symlink_metadata(&old).is_ok_and(|m| m.is_file()) {
                std::fs::remove_file(&old)?;
            }
        }
        std::fs::remove_dir_all(&self.staging)
    }
}

impl Drop for OutputDir {
    /// Whatever is still staged (a failed or abandoned run, a commit cut short) goes.
    fn drop(&mut self) {
        if self.staging.exists() {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

//! Claiming an output file before anything is written to it.
//!
//! A run claims each of its outputs before its first step: the folder is created,
//! the file opened for writing (so an unwritable path is found at once, not after
//! the run), and an exclusive advisory lock taken (`flock`), which a second writer
//! of the same file is refused while the first holds it. An existing file is
//! emptied only when the caller says it may be replaced, and only once the lock is
//! held, so a run cannot empty a file another run is writing.

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

use crate::OutputError;

/// What to do when the output already exists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// Refuse: the file is someone's data.
    Refuse,
    /// Empty it and write it anew (the user asked for that).
    Replace,
}

/// An output file opened for writing, locked, and empty.
#[derive(Debug)]
pub struct Claim {
    pub file: File,
    pub path: PathBuf,
    /// Whether this claim created the file (it did not exist before).
    pub created: bool,
}

/// Claims `path` for writing: creates its folder, creates or (with
/// [`Existing::Replace`]) reopens the file, locks it, and empties it.
pub fn claim(path: &Path, existing: Existing) -> Result<Claim, OutputError> {
    let io = |cause| OutputError::Write { path: path.display().to_string(), cause };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    // create_new first: atomic, so two runs choosing the same new name cannot both get it.
    let (file, created) = match OpenOptions::new().write(true).create_new(true).open(path) {
        Ok(file) => (file, true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => match existing {
            Existing::Refuse => return Err(OutputError::Exists { path: path.display().to_string() }),
            // Not truncated on opening: only once the lock says no one else writes it.
            Existing::Replace => (OpenOptions::new().write(true).open(path).map_err(io)?, false),
        },
        Err(e) => return Err(io(e)),
    };
    lock(&file, path)?;
    if file.metadata().map_err(io)?.is_file() {
        file.set_len(0).map_err(io)?;
    }
    Ok(Claim { file, path: path.to_path_buf(), created })
}

/// Takes the exclusive advisory lock on an open output file.
fn lock(file: &File, path: &Path) -> Result<(), OutputError> {
    match file.try_lock() {
        Ok(()) => Ok(()),
        Err(std::fs::TryLockError::WouldBlock) => Err(OutputError::Locked { path: path.display().to_string() }),
        Err(std::fs::TryLockError::Error(cause)) => Err(OutputError::Write { path: path.display().to_string(), cause }),
    }
}

/// Opens `path` for reading and holds a lock on it for as long as the file is kept:
/// exclusive when the caller will replace it (a run continuing into the file it
/// resumes from), shared otherwise; either is refused while a run writes the file.
pub fn hold(path: &Path, exclusive: bool) -> Result<File, OutputError> {
    let io = |cause| OutputError::Read { path: path.display().to_string(), cause };
    let file = File::open(path).map_err(io)?;
    let locked = if exclusive { file.try_lock() } else { file.try_lock_shared() };
    match locked {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(OutputError::Locked { path: path.display().to_string() }),
        Err(std::fs::TryLockError::Error(cause)) => Err(io(cause)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sph-io-claim-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn an_existing_file_is_refused_unless_replaced_and_a_held_one_always() {
        let dir = scratch("rules");
        let path = dir.join("nested").join("run.mcap");
        let first = claim(&path, Existing::Refuse).expect("a new file is claimed, its folder made");
        assert!(first.created);
        std::fs::write(&path, b"data").unwrap();
        // Exists, not held: refused, or replaced only when asked, and only then emptied.
        drop(first);
        assert!(matches!(claim(&path, Existing::Refuse), Err(OutputError::Exists { .. })));
        assert_eq!(std::fs::read(&path).unwrap(), b"data", "a refused claim leaves the file alone");
        let second = claim(&path, Existing::Replace).expect("replace when asked");
        assert!(!second.created);
        assert_eq!(std::fs::metadata(&path).unwrap().len(), 0);
        // Held by a writer: refused even when replacing is allowed, and left alone.
        std::fs::write(&path, b"more data").unwrap();
        assert!(matches!(claim(&path, Existing::Replace), Err(OutputError::Locked { .. })));
        assert!(matches!(hold(&path, false), Err(OutputError::Locked { .. })));
        assert_eq!(std::fs::read(&path).unwrap(), b"more data");
        drop(second);
        let reader = hold(&path, false).expect("a shared hold once the writer is gone");
        assert!(matches!(claim(&path, Existing::Replace), Err(OutputError::Locked { .. })));
        drop(reader);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

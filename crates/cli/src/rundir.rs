//! One process writes a run directory: an advisory lock on `<dir>/lock`.
//!
//! `vts train` (new or `--resume`) holds the lock exclusively and writes its pid into the file.
//! Readers take no lock: the checkpoint is only ever replaced by a rename, so `vts eval --run`
//! reads the newest complete checkpoint, whole, beside a training that goes on undisturbed
//! ([`writer`] tells it that one is running). The lock is the kernel's (`flock`), tied to the
//! open file: it goes when the process ends, however it ends, so a run killed with SIGKILL leaves
//! no stale lock, and the file itself means nothing while nobody holds it. A lock on a file
//! that was removed protects nothing, so a training checks before every step that `<dir>/lock`
//! is still the file it locked ([`RunLock::keep`]): one removed is made and locked again, one
//! replaced by another process's stops this one before it writes anything more.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, anyhow};

use crate::Failure;

/// A held lock on a run directory, released when dropped or when the process ends.
#[derive(Debug)]
pub struct RunLock {
    /// Held open: the lock belongs to it.
    _file: File,
    path: PathBuf,
    /// Which file it is, taken once when locked ([`file_id`]), for [`RunLock::keep`] to compare.
    id: Option<FileId>,
}

/// The lock file of a run was replaced while `vts train` held the old one, so another process
/// may write the run now: this one must not write to it again.
#[derive(Debug, thiserror::Error)]
#[error(
    "{}: the run's lock file was replaced while this training ran{holder}; this process stops \
     without writing to the run again, so that it overwrites nothing of the other's (resume with \
     `vts train --resume {}` once no other process writes it)",
    path.display(),
    dir.display()
)]
pub struct LockLost {
    path: PathBuf,
    dir: PathBuf,
    /// ", and pid N holds the new one", or empty.
    holder: String,
}

impl RunLock {
    /// Checks that `<dir>/lock` is still the file this process locked. A removed lock file is
    /// made again and locked (no other writer can have started: every `vts train` makes the
    /// file and none removes it), and `Ok(true)` says so; a lock file that is another file now
    /// (someone removed it and another `vts train` made its own) is a [`LockLost`], whether or
    /// not that process still runs, since it may have written the run in the meantime.
    pub fn keep(&mut self) -> Result<bool, LockLost> {
        let lost = |holder: String| LockLost {
            path: self.path.clone(),
            dir: self.path.parent().map(Path::to_owned).unwrap_or_default(),
            holder,
        };
        match std::fs::metadata(&self.path) {
            Ok(now) if file_id(&now) == self.id => Ok(false),
            Ok(_) => Err(lost(pid_in(&self.path).map_or_else(String::new, |p| {
                format!(", and pid {p} holds the new one")
            }))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let dir = self.path.parent().unwrap_or(Path::new("."));
                *self = lock(dir).map_err(|f| lost(format!(" ({:#})", f.error)))?;
                Ok(true)
            }
            Err(e) => Err(lost(format!(" (it cannot be read: {e})"))),
        }
    }
}

/// A file's identity: its device and inode.
type FileId = (u64, u64);

/// The identity of the file `meta` describes.
#[cfg(unix)]
fn file_id(meta: &std::fs::Metadata) -> Option<FileId> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

/// Without inode numbers, every file is alike: a lock file that is there counts as the one held.
#[cfg(not(unix))]
fn file_id(_meta: &std::fs::Metadata) -> Option<FileId> {
    None
}

/// How often, and how far apart, a writer tries a lock it finds held before it gives up: 2 s in
/// all, long enough to outlast a [`writer`] probe (which holds a shared lock for a few
/// microseconds, but may be descheduled while it does on a loaded machine), never long enough
/// to wait for a real holder (a training holds it for as long as it trains).
const TRIES: u32 = 100;
const BETWEEN_TRIES: Duration = Duration::from_millis(20);

/// Locks `dir` (which must exist) for writing, or fails with an input error (exit code 2)
/// naming the directory and the holder's pid.
pub fn lock(dir: &Path) -> Result<RunLock, Failure> {
    let path = dir.join(vts_run::files::LOCK);
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false) // the holder's pid is in it
        .open(&path)
        .with_context(|| format!("opening the lock file {}", path.display()))?;
    match with_retries(|| file.try_lock()) {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => return Err(Failure::input(held(dir, &path))),
        Err(TryLockError::Error(e)) => {
            return Err(Failure::run(
                anyhow!(e).context(format!("locking {}", path.display())),
            ));
        }
    }
    let pid = std::process::id();
    file.set_len(0)
        .and_then(|()| file.rewind())
        .and_then(|()| writeln!(file, "{pid}"))
        .and_then(|()| file.flush())
        .with_context(|| format!("writing {}", path.display()))?;
    let meta = file
        .metadata()
        .with_context(|| format!("reading {}", path.display()))?;
    Ok(RunLock {
        id: file_id(&meta),
        _file: file,
        path,
    })
}

/// `attempt()` until it does not find the lock held, at most [`TRIES`] times.
fn with_retries(mut attempt: impl FnMut() -> Result<(), TryLockError>) -> Result<(), TryLockError> {
    let mut tries = 1;
    loop {
        match attempt() {
            Err(TryLockError::WouldBlock) if tries < TRIES => {
                tries += 1;
                std::thread::sleep(BETWEEN_TRIES);
            }
            done => return done,
        }
    }
}

/// A process writing a run directory, as [`writer`] finds it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Writer {
    /// Its pid, as it wrote it into the lock file (`None` if the file holds none; in the instant
    /// after a writer takes the lock and before it writes its pid, the previous writer's).
    pub pid: Option<u32>,
}

/// The `vts train` writing `dir` now, if any. It asks the kernel with a shared lock held for an
/// instant and released at once (a writer starting in that instant retries, see [`lock`]).
pub fn writer(dir: &Path) -> Option<Writer> {
    let path = dir.join(vts_run::files::LOCK);
    let file = File::open(&path).ok()?;
    match file.try_lock_shared() {
        Ok(()) => None, // released when `file` closes, now
        Err(TryLockError::WouldBlock) => Some(Writer { pid: pid_in(&path) }),
        // The lock cannot be asked about (a file system without locks): no writer is known.
        Err(TryLockError::Error(_)) => None,
    }
}

/// The pid in a lock file.
fn pid_in(path: &Path) -> Option<u32> {
    let mut text = String::new();
    File::open(path)
        .and_then(|mut f| f.read_to_string(&mut text))
        .ok()
        .and_then(|_| text.trim().parse::<u32>().ok())
}

/// The error for a directory another writer holds.
fn held(dir: &Path, path: &Path) -> anyhow::Error {
    let dir = dir.display();
    match pid_in(path) {
        Some(pid) => anyhow!(
            "{dir} is in use: `vts train` (pid {pid}) is writing it; wait for it to end, or stop \
             it with Ctrl-C (kill -INT {pid}), which checkpoints it"
        ),
        None => anyhow!("{dir} is in use: a `vts train` is writing it"),
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("vts-lock-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn refusal(dir: &Path) -> String {
        let f = lock(dir).unwrap_err();
        assert_eq!(f.code, 2);
        format!("{:#}", f.error)
    }

    // Each `lock` opens the file anew, and flock locks belong to the open file, so two locks
    // taken in one process exclude each other exactly as two processes' do.

    #[test]
    fn a_writer_excludes_writers_naming_its_pid_and_readers_see_it() {
        let dir = scratch("writer");
        assert_eq!(writer(&dir), None, "no lock file: no writer");
        let held = lock(&dir).unwrap();
        let pid = std::process::id();
        let err = refusal(&dir);
        assert!(
            err.contains(&pid.to_string()) && err.contains(&dir.display().to_string()),
            "{err}"
        );
        assert_eq!(writer(&dir), Some(Writer { pid: Some(pid) }));
        drop(held);
        assert_eq!(writer(&dir), None, "the file stays, the lock is gone");
        // A probe releases what it took: a writer locks right after it.
        drop(lock(&dir).unwrap());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn sac_keeps_the_previous_checkpoint_under_the_name_vts_run_gives_it() {
        // `vts train` names files through `sac::previous_checkpoint`; xtask, which links no
        // libtorch, through `vts_run::files`: they must agree.
        use vts_run::files::{CHECKPOINT, PREVIOUS_CHECKPOINT};
        let dir = Path::new("run");
        assert_eq!(
            sac::previous_checkpoint(&dir.join(CHECKPOINT)),
            dir.join(PREVIOUS_CHECKPOINT)
        );
    }

    #[test]
    fn a_writer_retries_a_held_lock_a_bounded_number_of_times() {
        // Held for the first three tries (as by a probe), then free: the fourth takes it.
        let mut calls = 0;
        let got = with_retries(|| {
            calls += 1;
            if calls <= 3 {
                Err(TryLockError::WouldBlock)
            } else {
                Ok(())
            }
        });
        assert!(got.is_ok());
        assert_eq!(calls, 4);
        // Held for good: refused after exactly TRIES tries.
        let mut calls = 0;
        let got = with_retries(|| {
            calls += 1;
            Err(TryLockError::WouldBlock)
        });
        assert!(matches!(got, Err(TryLockError::WouldBlock)));
        assert_eq!(calls, TRIES);
    }
}

//! One process writes a run directory: an advisory lock on `<dir>/lock`.
//!
//! `vts train` (new or `--resume`) holds the lock exclusively and writes its pid into the file;
//! `vts eval --run` holds it shared, so evaluations may run side by side but never beside a
//! training that is replacing the checkpoint they read. The lock is the kernel's (`flock`), tied
//! to the open file: it goes when the process ends, however it ends, so a run killed with
//! SIGKILL leaves no stale lock, and the file itself means nothing while nobody holds it.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::Path;

use anyhow::{Context, anyhow};

use crate::Failure;

/// What the holder does with the directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Trains: writes the checkpoint, metrics and status. Excludes everyone else.
    Write,
    /// Evaluates: reads the checkpoint. Shares with other readers.
    Read,
}

/// A held lock on a run directory, released when dropped or when the process ends.
#[derive(Debug)]
pub struct RunLock {
    _file: File,
}

/// Locks `dir` (which must exist) for `access`, or fails at once, without waiting, with an
/// input error (exit code 2) naming the directory and, for a training holder, its pid.
pub fn lock(dir: &Path, access: Access) -> Result<RunLock, Failure> {
    let path = dir.join(vts_run::files::LOCK);
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false) // the holder's pid is in it
        .open(&path)
        .with_context(|| format!("opening the lock file {}", path.display()))?;
    let locked = match access {
        Access::Write => file.try_lock(),
        Access::Read => file.try_lock_shared(),
    };
    match locked {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => return Err(Failure::input(held(dir, &path, access))),
        Err(TryLockError::Error(e)) => {
            return Err(Failure::run(
                anyhow!(e).context(format!("locking {}", path.display())),
            ));
        }
    }
    if access == Access::Write {
        let pid = std::process::id();
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| writeln!(file, "{pid}"))
            .and_then(|()| file.flush())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(RunLock { _file: file })
}

/// The error for a directory someone else holds.
fn held(dir: &Path, path: &Path, wanted: Access) -> anyhow::Error {
    // A shared lock is refused only beside a writer; readers write no pid, and the file keeps
    // the pid of the last writer after it ends, so ask the kernel who holds it before reading.
    let writer_holds =
        wanted == Access::Read || File::open(path).is_ok_and(|f| f.try_lock_shared().is_err());
    let dir = dir.display();
    if !writer_holds {
        return anyhow!(
            "{dir} is in use by another process (a `vts eval` reading it); try again when it ends"
        );
    }
    let mut text = String::new();
    let pid = File::open(path)
        .and_then(|mut f| f.read_to_string(&mut text))
        .ok()
        .and_then(|_| text.trim().parse::<u32>().ok());
    match pid {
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

    fn refusal(dir: &Path, access: Access) -> String {
        let f = lock(dir, access).unwrap_err();
        assert_eq!(f.code, 2);
        format!("{:#}", f.error)
    }

    // Each `lock` opens the file anew, and flock locks belong to the open file, so two locks
    // taken in one process exclude each other exactly as two processes' do.

    #[test]
    fn a_writer_excludes_writers_and_readers_naming_its_pid() {
        let dir = scratch("writer");
        let held = lock(&dir, Access::Write).unwrap();
        let pid = std::process::id().to_string();
        for access in [Access::Write, Access::Read] {
            let err = refusal(&dir, access);
            assert!(
                err.contains(&pid) && err.contains(&dir.display().to_string()),
                "{err}"
            );
        }
        drop(held);
        drop(lock(&dir, Access::Write).unwrap());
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
    fn readers_share_and_exclude_writers() {
        let dir = scratch("readers");
        let first = lock(&dir, Access::Read).unwrap();
        let second = lock(&dir, Access::Read).unwrap();
        assert!(refusal(&dir, Access::Write).contains("vts eval"));
        drop((first, second));
        drop(lock(&dir, Access::Write).unwrap());
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! Output paths that never destroy inputs: [`check_output`] refuses an `--out` that would
//! replace a run's own file, the lock, an input of the same command or a directory, and
//! [`write_bytes`] writes a regular file through a temporary one (removed if the write fails)
//! and a device in place.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::files;

/// The files of a run directory that only `vts train` writes: an output given the name of one
/// of them, in a directory that is a run's, is refused.
const RUN_OWN: &[&str] = &[
    files::CONFIG,
    files::METRICS,
    files::STATUS,
    files::CHECKPOINT,
    files::PREVIOUS_CHECKPOINT,
    files::DAMAGED_CHECKPOINT,
    files::LOCK,
    files::TRAIN_LOG,
    files::STDOUT_LOG,
    files::EVENTS,
];

/// What an output path names, once [`check_output`] has accepted it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// A regular file, or none yet: written through a temporary file and a rename.
    File,
    /// A device, a FIFO or a socket (`/dev/null`, `/dev/stdout`): written in place, since a
    /// rename would replace the node with a regular file.
    Device,
}

/// Why an output path was refused.
#[derive(Debug, thiserror::Error)]
#[error("{flag} {}: {why}", path.display())]
pub struct OutputError {
    /// The flag that gave the path (`--out`, `--svg`).
    pub flag: String,
    /// The path given.
    pub path: PathBuf,
    /// Why it cannot be written.
    pub why: String,
}

/// Checks the output path `out`, given as `flag`, against the `inputs` of the same command:
/// refused (each with the reason) when it is a directory, when it is one of the files of a run
/// directory that `vts train` owns (`config.toml`, `metrics.csv`, `checkpoint.ckpt`, `lock`,
/// ...) in a directory that holds a run, or when it is one of `inputs` (the same file under
/// any name: hard links and `..` included). A path that does not exist yet is a [`Target::File`].
///
/// ```
/// use std::path::Path;
/// use vts_run::output::{Target, check_output};
/// let dir = std::env::temp_dir();
/// assert!(check_output("--out", &dir, &[]).is_err());
/// assert_eq!(check_output("--out", Path::new("/dev/null"), &[]).unwrap(), Target::Device);
/// ```
pub fn check_output(flag: &str, out: &Path, inputs: &[&Path]) -> Result<Target, OutputError> {
    let refuse = |why: String| OutputError {
        flag: flag.to_owned(),
        path: out.to_owned(),
        why,
    };
    let meta = std::fs::metadata(out).ok();
    if meta.as_ref().is_some_and(|m| m.is_dir()) {
        return Err(refuse("is a directory; name a file".to_owned()));
    }
    if let Some(name) = out.file_name().and_then(|n| n.to_str())
        && RUN_OWN.contains(&name)
    {
        let dir = out
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let is_run = [files::CONFIG, files::LOCK, files::CHECKPOINT]
            .iter()
            .any(|f| dir.join(f).exists());
        if is_run {
            return Err(refuse(format!(
                "is the run's own {name}, which only `vts train` writes; name another file"
            )));
        }
    }
    if let Some(meta) = &meta {
        for input in inputs {
            if std::fs::metadata(input).is_ok_and(|m| same_file(&m, meta)) {
                return Err(refuse(format!(
                    "is the input {} itself; name another file",
                    input.display()
                )));
            }
        }
        if !meta.is_file() {
            return Ok(Target::Device);
        }
    }
    Ok(Target::File)
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    false
}

/// Writes `bytes` to `path`: a device in place; any other path through a temporary file beside
/// it (`tmp`, its extension replaced by `tmp_ext`), on the disk before it is renamed into place,
/// so that a reader or a crash sees the old file or the new one. A failed write (a full disk)
/// removes the temporary file and leaves `path` as it was. The error is the I/O error of the
/// write, its kind kept (`StorageFull` for a full disk).
pub fn write_bytes(path: &Path, bytes: &[u8], tmp_ext: &str) -> std::io::Result<()> {
    let device = std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir());
    if device {
        let mut f = std::fs::OpenOptions::new().write(true).open(path)?;
        f.write_all(bytes)?;
        return f.flush();
    }
    let tmp = path.with_extension(tmp_ext);
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_data()
        })
        .and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written?;
    crate::sync_parent(path);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("vts-run-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_runs_own_files_the_input_and_a_directory_are_refused() {
        let run = scratch("refused");
        std::fs::write(run.join(files::CONFIG), "algo = \"moseac\"").unwrap();
        std::fs::write(run.join(files::CHECKPOINT), "ckpt").unwrap();
        for name in RUN_OWN {
            let err = check_output("--out", &run.join(name), &[]).unwrap_err();
            assert!(err.to_string().contains("the run's own"), "{err}");
        }
        // Files a run's readers write are fine.
        for name in [files::EVAL, files::POLICY, "notes.csv"] {
            assert_eq!(
                check_output("--out", &run.join(name), &[]).unwrap(),
                Target::File
            );
        }
        // The same names outside a run are anyone's.
        let other = scratch("not-a-run");
        assert_eq!(
            check_output("--out", &other.join(files::METRICS), &[]).unwrap(),
            Target::File
        );
        let input = run.join("policy.safetensors");
        std::fs::write(&input, "x").unwrap();
        let err = check_output("--out", &input, &[&input]).unwrap_err();
        assert!(err.to_string().contains("is the input"), "{err}");
        // Under another name: a hard link and a path through `..`.
        let link = other.join("link");
        std::fs::hard_link(&input, &link).unwrap();
        assert!(check_output("--out", &link, &[&input]).is_err());
        let dotted = other
            .join("..")
            .join(run.file_name().unwrap())
            .join("policy.safetensors");
        assert!(check_output("--out", &dotted, &[&input]).is_err());
        let err = check_output("--svg", &run, &[]).unwrap_err();
        assert!(err.to_string().starts_with("--svg "), "{err}");
        assert!(err.to_string().contains("is a directory"), "{err}");
        std::fs::remove_dir_all(&run).unwrap();
        std::fs::remove_dir_all(&other).unwrap();
    }

    #[test]
    fn a_device_is_written_in_place() {
        let null = Path::new("/dev/null");
        assert_eq!(check_output("--out", null, &[]).unwrap(), Target::Device);
        write_bytes(null, b"rows", "tmp").unwrap();
        assert!(
            std::fs::metadata(null).is_ok_and(|m| !m.is_file()),
            "still a device"
        );
        // A full device's error keeps its kind, and no temporary file is left beside it.
        let full = Path::new("/dev/full");
        if full.exists() {
            let err = write_bytes(full, b"rows", "tmp").unwrap_err();
            assert_eq!(err.kind(), std::io::ErrorKind::StorageFull, "{err}");
            assert!(!Path::new("/dev/full.tmp").exists());
        }
    }

    #[test]
    fn a_failed_write_removes_its_temporary_file_and_keeps_the_old_one() {
        let dir = scratch("failed");
        let path = dir.join("eval.csv");
        std::fs::write(&path, "old").unwrap();
        // A rename onto a non-empty directory fails after the temporary file is written.
        let blocked = dir.join("blocked");
        std::fs::create_dir_all(blocked.join("inside")).unwrap();
        let err = write_bytes(&blocked, b"new", "tmp").unwrap_err();
        assert_ne!(err.kind(), std::io::ErrorKind::NotFound, "{err}");
        assert!(
            !dir.join("blocked.tmp").exists(),
            "the temporary file is gone"
        );
        write_bytes(&path, b"new", "tmp").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert!(!dir.join("eval.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

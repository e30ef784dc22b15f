//! The `status` file: what a run is doing or how it ended, in words a person and a script read.

use std::path::Path;

use crate::{Error, files};

/// A run's state as its `status` file records it: the first line is the word, the lines after
/// it the detail (the command that continues a stopped run, the error of a failed one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Status {
    /// No `status` file: the run never started.
    Missing,
    /// `running`: training is under way, or the process died without a word (a kill, a crash).
    Running,
    /// `finished`: training completed its steps.
    Finished,
    /// `stopped`: interrupted (Ctrl-C, SIGTERM) after writing a checkpoint; it resumes.
    Stopped,
    /// `failed`, with the error that follows it.
    Failed(String),
    /// Any other first line (a file not written by `vts`).
    Unknown(String),
}

impl Status {
    /// Reads `<dir>/status`: [`Status::Missing`] when there is none, [`Status::Unknown`] with the
    /// reason when it cannot be read (permissions, not UTF-8), so that neither passes for a run
    /// not yet started.
    pub fn read(dir: &Path) -> Status {
        let text = match std::fs::read_to_string(dir.join(files::STATUS)) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Status::Missing,
            Err(e) => return Status::Unknown(format!("(unreadable: {e})")),
        };
        let mut lines = text.lines();
        match lines.next().map(str::trim) {
            Some("running") => Status::Running,
            Some("finished") => Status::Finished,
            Some("stopped") => Status::Stopped,
            Some("failed") => {
                let rest: Vec<&str> = lines.map(str::trim).filter(|l| !l.is_empty()).collect();
                Status::Failed(rest.join(" "))
            }
            Some(other) => Status::Unknown(other.to_owned()),
            None => Status::Unknown(String::new()),
        }
    }

    /// Writes `<dir>/status` through a temporary file renamed into place. A stopped run's file
    /// says how to continue it. `Missing` and `Unknown` are not written (an error).
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        let text = match self {
            Status::Running => "running\n".to_owned(),
            Status::Finished => "finished\n".to_owned(),
            Status::Stopped => format!(
                "stopped\ncontinue with: vts train --resume {}\n",
                dir.display()
            ),
            Status::Failed(why) => format!("failed\n{why}\n"),
            Status::Missing | Status::Unknown(_) => {
                return Err(Error::Io {
                    path: dir.join(files::STATUS),
                    source: std::io::Error::new(
                        std::io::ErrorKind::InvalidInput,
                        format!("{self:?} is read from a status file, never written"),
                    ),
                });
            }
        };
        crate::write_atomically(&dir.join(files::STATUS), &text)
    }

    /// The words a report shows.
    pub fn label(&self) -> String {
        match self {
            Status::Missing => "not started".into(),
            Status::Running => "running or interrupted".into(),
            Status::Finished => "finished".into(),
            Status::Stopped => "stopped".into(),
            Status::Failed(why) if why.is_empty() => "failed".into(),
            Status::Failed(why) => format!("failed: {why}"),
            Status::Unknown(word) => format!("unknown status {word:?}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_written_status_reads_back() {
        let dir = std::env::temp_dir().join(format!("vts-run-status-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(Status::read(&dir), Status::Missing);
        for s in [
            Status::Running,
            Status::Finished,
            Status::Stopped,
            Status::Failed("the critic loss became NaN at update 7".into()),
        ] {
            s.write(&dir).unwrap();
            assert_eq!(Status::read(&dir), s);
        }
        Status::Stopped.write(&dir).unwrap();
        let text = std::fs::read_to_string(dir.join("status")).unwrap();
        assert_eq!(
            text,
            format!(
                "stopped\ncontinue with: vts train --resume {}\n",
                dir.display()
            )
        );
        assert!(Status::Missing.write(&dir).is_err());
        std::fs::write(dir.join("status"), "paused\n").unwrap();
        assert_eq!(Status::read(&dir), Status::Unknown("paused".into()));
        // A file there that cannot be read is no missing status.
        std::fs::write(dir.join("status"), b"\xff\xfe\n").unwrap();
        assert!(
            matches!(Status::read(&dir), Status::Unknown(why) if why.starts_with("(unreadable: ")),
            "{:?}",
            Status::read(&dir)
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! TensorBoard event files: scalars written as TensorBoard reads them, read back, and cut at a
//! step when a run resumes.
//!
//! An event file is a sequence of TFRecords (`record`), each holding one protobuf `Event`
//! (`proto`); the first names the format, every other holds the scalars logged at one step.
//! [`EventWriter::create`] starts a file, [`EventWriter::resume`] reopens one after a crash or a
//! stop and drops everything logged after the step the run resumes from, so the resumed run
//! continues the same curves without a step twice. [`read_scalars`] reads a file back; a torn
//! last record (a crash in the middle of a write) ends the file.
//!
//! Nothing here is specific to reinforcement learning or needs libtorch: `vts train` logs
//! through it, and any program that wants a curve in TensorBoard can.
//!
//! ```
//! use vts_tensorboard::{EventWriter, read_scalars};
//! let dir = std::env::temp_dir().join(format!("vts-tb-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("events.out.tfevents.doc");
//! let mut w = EventWriter::create(&path).unwrap();
//! w.scalars(10, &[("train/critic_loss", 0.5), ("train/actor_loss", -1.0)]).unwrap();
//! w.scalars(20, &[("train/critic_loss", 0.25)]).unwrap();
//! w.flush().unwrap();
//! drop(w);
//! // Resume from step 10: step 20 is dropped, to be logged again.
//! EventWriter::resume(&path, 10).unwrap().flush().unwrap();
//! let read = read_scalars(&path).unwrap();
//! assert_eq!(read.len(), 2);
//! assert_eq!((read[0].tag.as_str(), read[0].step, read[0].value), ("train/critic_loss", 10, 0.5));
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod proto;
mod record;

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use prost::Message;

pub use proto::{Event, Summary, Value};

/// The format an event file declares in its first record, as TensorFlow's writers do.
pub const FILE_VERSION: &str = "brain.Event:2";

/// One scalar of an event file.
#[derive(Debug, Clone, PartialEq)]
pub struct Scalar {
    /// The curve's name.
    pub tag: String,
    /// The step it was logged at.
    pub step: i64,
    /// The value (TensorBoard keeps scalars as `f32`).
    pub value: f32,
    /// Seconds since the Unix epoch when it was written.
    pub wall_time: f64,
}

/// What can go wrong with an event file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing the file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A record's checksums hold but its data is not an `Event`.
    #[error("{}: the record at byte {offset} is not a TensorBoard event: {source}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// Where the record starts.
        offset: usize,
        /// The cause.
        source: prost::DecodeError,
    },
    /// The file does not start with an event file's first record, whole and intact.
    #[error("{}: not a TensorBoard event file, or one whose first record is damaged (it does not begin with {FILE_VERSION:?})", path.display())]
    NotEvents {
        /// The file.
        path: PathBuf,
    },
}

/// Writes scalars to one event file. Writes are buffered; [`flush`](Self::flush) makes them
/// durable, and the writer flushes when dropped.
#[derive(Debug)]
pub struct EventWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl EventWriter {
    /// Creates (or empties) the file at `path` and writes its first record.
    pub fn create(path: &Path) -> Result<Self, Error> {
        let file = File::create(path).map_err(|source| io(path, source))?;
        let mut w = Self {
            path: path.to_owned(),
            out: BufWriter::new(file),
        };
        w.write(&Event {
            wall_time: now(),
            step: 0,
            file_version: Some(FILE_VERSION.to_owned()),
            summary: None,
        })?;
        Ok(w)
    }

    /// Reopens the file at `path` to go on from step `through`: the records logged after it
    /// are dropped (they will be logged again), as is a torn or damaged tail, and new scalars are
    /// appended. A file that does not exist yet, or holds not even its first record whole (its
    /// write died), is created. A file whose first record is damaged, or not an event file's, is
    /// refused ([`Error::NotEvents`]) and left as it is. Returns the writer; [`read_scalars`]
    /// shows what was kept.
    pub fn resume(path: &Path, through: i64) -> Result<Self, Error> {
        let Some(records) = existing(path)? else {
            return Self::create(path);
        };
        let keep = records
            .iter()
            .skip(1)
            .find(|r| r.event.step > through)
            .map_or(records.last().map_or(0, |r| r.end), |r| r.start);
        let file = OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(|source| io(path, source))?;
        file.set_len(keep as u64)
            .map_err(|source| io(path, source))?;
        let mut file = file;
        std::io::Seek::seek(&mut file, std::io::SeekFrom::End(0))
            .map_err(|source| io(path, source))?;
        Ok(Self {
            path: path.to_owned(),
            out: BufWriter::new(file),
        })
    }

    /// Whether [`resume`](Self::resume) would take the file at `path` (missing, torn in its
    /// first record, or an intact event file), without changing it: for a caller that must know
    /// before it changes anything else.
    pub fn check_resumable(path: &Path) -> Result<(), Error> {
        existing(path).map(drop)
    }

    /// Logs `values` (tag, value) at `step`, as one event. Non-finite values are written as
    /// they are; TensorBoard shows them as gaps.
    pub fn scalars(&mut self, step: u64, values: &[(&str, f64)]) -> Result<(), Error> {
        if values.is_empty() {
            return Ok(());
        }
        let value = values
            .iter()
            .map(|&(tag, v)| Value {
                tag: tag.to_owned(),
                simple_value: Some(v as f32),
            })
            .collect();
        self.write(&Event {
            wall_time: now(),
            step: i64::try_from(step).unwrap_or(i64::MAX),
            file_version: None,
            summary: Some(Summary { value }),
        })
    }

    /// Pushes what is buffered to the file and the file to the disk.
    pub fn flush(&mut self) -> Result<(), Error> {
        self.out
            .flush()
            .and_then(|()| self.out.get_ref().sync_data())
            .map_err(|source| io(&self.path, source))
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write(&mut self, event: &Event) -> Result<(), Error> {
        self.out
            .write_all(&record::frame(&event.encode_to_vec()))
            .map_err(|source| io(&self.path, source))
    }
}

/// Every scalar of the event file at `path`, in the order written. A torn or damaged tail ends
/// the file, as it ends it for TensorBoard.
pub fn read_scalars(path: &Path) -> Result<Vec<Scalar>, Error> {
    let bytes = std::fs::read(path).map_err(|source| io(path, source))?;
    let records = parse(path, &bytes)?;
    Ok(records
        .into_iter()
        .filter_map(|r| {
            let (step, wall_time) = (r.event.step, r.event.wall_time);
            r.event.summary.map(move |s| {
                s.value.into_iter().filter_map(move |v| {
                    Some(Scalar {
                        tag: v.tag,
                        step,
                        value: v.simple_value?,
                        wall_time,
                    })
                })
            })
        })
        .flatten()
        .collect())
}

struct Parsed {
    start: usize,
    end: usize,
    event: Event,
}

/// The records of the event file at `path` for a resume: `None` when it is to be made anew
/// (missing, or its first record cut short), an error when its first record is damaged or not
/// an event file's.
fn existing(path: &Path) -> Result<Option<Vec<Parsed>>, Error> {
    let bytes = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(io(path, source)),
    };
    let records = parse(path, &bytes)?;
    let intact = match records.first() {
        None => {
            if record::torn(&bytes) {
                return Ok(None);
            }
            false
        }
        Some(first) => first.event.file_version.as_deref() == Some(FILE_VERSION),
    };
    if !intact {
        return Err(Error::NotEvents {
            path: path.to_owned(),
        });
    }
    Ok(Some(records))
}

/// The intact records at the start of `bytes`.
fn parse(path: &Path, bytes: &[u8]) -> Result<Vec<Parsed>, Error> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some((data, len)) = record::unframe(&bytes[at..]) {
        let event = Event::decode(data).map_err(|source| Error::Decode {
            path: path.to_owned(),
            offset: at,
            source,
        })?;
        out.push(Parsed {
            start: at,
            end: at + len,
            event,
        });
        at += len;
    }
    Ok(out)
}

fn io(path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        path: path.to_owned(),
        source,
    }
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

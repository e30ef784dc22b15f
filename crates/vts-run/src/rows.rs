//! `metrics.csv` and `eval.csv`: their rows as serde structs, written and read with `csv`.
//!
//! The struct is the format: its fields are the columns, in order, and [`METRICS_COLUMNS`] and
//! [`EVAL_COLUMNS`] are checked against it in the tests. Floats are written as the shortest
//! text that reads back to the same bits, so a row read back equals the row written (but for
//! `metrics.csv`'s wall time, which [`MetricsWriter`] rounds to the millisecond).

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::Error;

/// The columns of `metrics.csv`, in order.
pub const METRICS_COLUMNS: [&str; 13] = [
    "step",
    "wall_time_s",
    "avg_return",
    "avg_task_return",
    "avg_energy",
    "avg_time_s",
    "success_rate",
    "crash_rate",
    "alpha_m",
    "alpha_eps",
    "temperature",
    "critic_loss",
    "actor_loss",
];

/// The columns of `eval.csv`, in order.
pub const EVAL_COLUMNS: [&str; 7] = [
    "task_id",
    "success",
    "crash",
    "energy",
    "time_s",
    "return",
    "task_return",
];

/// One row of `metrics.csv`: an evaluation during training, on the run's own seeded tasks.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// Environment steps (decisions) taken so far.
    pub step: u64,
    /// Seconds of training so far, across resumes, to the millisecond.
    pub wall_time_s: f64,
    /// The average episode return, the algorithm's own reward (penalties included).
    pub avg_return: f64,
    /// The average episode return of the task reward alone.
    pub avg_task_return: f64,
    /// The average number of actions per episode (the paper's energy).
    pub avg_energy: f64,
    /// The average episode duration in seconds.
    pub avg_time_s: f64,
    /// The fraction of episodes that reached the goal.
    pub success_rate: f64,
    /// The fraction of episodes that hit the obstacle.
    pub crash_rate: f64,
    /// MOSEAC's task-reward gain; empty for the other algorithms.
    pub alpha_m: Option<f64>,
    /// MOSEAC's energy penalty; empty for the other algorithms.
    pub alpha_eps: Option<f64>,
    /// SAC's entropy temperature.
    pub temperature: f64,
    /// The critic loss of the last gradient step; empty before the first.
    pub critic_loss: Option<f64>,
    /// The actor loss of the last gradient step; empty before the first.
    pub actor_loss: Option<f64>,
}

/// The averages of one evaluation over its episodes: the six evaluation columns of a
/// `metrics.csv` row ([`MetricsRow::averages`], [`MetricsRow::with_averages`]), computed from the
/// episodes' `eval.csv` rows ([`EvalAverages::of`]).
///
/// ```
/// use vts_run::{EvalAverages, EvalRow};
/// let rows = [
///     EvalRow { success: true, energy: 3.0, time_s: 0.9, ..EvalRow::default() },
///     EvalRow { crash: true, energy: 5.0, time_s: 1.1, ..EvalRow::default() },
/// ];
/// let a = EvalAverages::of(&rows);
/// assert_eq!((a.success_rate, a.crash_rate, a.avg_energy), (0.5, 0.5, 4.0));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalAverages {
    /// The average episode return, the algorithm's own reward (penalties included).
    pub avg_return: f64,
    /// The average episode return of the task reward alone.
    pub avg_task_return: f64,
    /// The average number of actions per episode (the paper's energy).
    pub avg_energy: f64,
    /// The average episode duration in seconds.
    pub avg_time_s: f64,
    /// The fraction of episodes that reached the goal.
    pub success_rate: f64,
    /// The fraction of episodes that hit the obstacle.
    pub crash_rate: f64,
}

impl EvalAverages {
    /// The means over `rows`, each summed in order and divided by their number (by 1 for no
    /// rows, which gives zeros).
    pub fn of(rows: &[EvalRow]) -> Self {
        let n = rows.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EvalRow) -> f64| rows.iter().map(f).sum::<f64>() / n;
        Self {
            avg_return: mean(&|r| r.episode_return),
            avg_task_return: mean(&|r| r.task_return),
            avg_energy: mean(&|r| r.energy),
            avg_time_s: mean(&|r| r.time_s),
            success_rate: mean(&|r| f64::from(u8::from(r.success))),
            crash_rate: mean(&|r| f64::from(u8::from(r.crash))),
        }
    }
}

impl MetricsRow {
    /// The row's six evaluation averages.
    pub fn averages(&self) -> EvalAverages {
        EvalAverages {
            avg_return: self.avg_return,
            avg_task_return: self.avg_task_return,
            avg_energy: self.avg_energy,
            avg_time_s: self.avg_time_s,
            success_rate: self.success_rate,
            crash_rate: self.crash_rate,
        }
    }

    /// The row with its six evaluation averages set to `a`.
    pub fn with_averages(self, a: EvalAverages) -> Self {
        Self {
            avg_return: a.avg_return,
            avg_task_return: a.avg_task_return,
            avg_energy: a.avg_energy,
            avg_time_s: a.avg_time_s,
            success_rate: a.success_rate,
            crash_rate: a.crash_rate,
            ..self
        }
    }
}

/// One row of `eval.csv`: one evaluation task, the policy acting deterministically.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// The task's index in the seeded evaluation set.
    pub task_id: u64,
    /// Whether the agent reached the goal (written 0 or 1).
    #[serde(serialize_with = "write_flag", deserialize_with = "read_flag")]
    pub success: bool,
    /// Whether the agent hit the obstacle (written 0 or 1).
    #[serde(serialize_with = "write_flag", deserialize_with = "read_flag")]
    pub crash: bool,
    /// The number of actions taken (the paper's energy); written as an integer when whole.
    #[serde(serialize_with = "write_count")]
    pub energy: f64,
    /// The episode's duration in seconds.
    pub time_s: f64,
    /// The episode return, the algorithm's own reward (the column `return`).
    #[serde(rename = "return")]
    pub episode_return: f64,
    /// The episode return of the task reward alone.
    pub task_return: f64,
}

fn write_flag<S: Serializer>(v: &bool, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_u8(u8::from(*v))
}

/// Reads a 0/1 (or true/false) cell as a flag.
fn read_flag<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    let s = String::deserialize(d)?;
    match s.trim() {
        "1" | "1.0" | "true" | "True" | "TRUE" => Ok(true),
        "0" | "0.0" | "false" | "False" | "FALSE" => Ok(false),
        other => Err(serde::de::Error::custom(format!(
            "expected 0 or 1 for a flag, found {other:?}"
        ))),
    }
}

fn write_count<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.fract() == 0.0 && v.abs() < 2f64.powi(53) {
        s.serialize_i64(*v as i64)
    } else {
        s.serialize_f64(*v)
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_owned(),
        source,
    }
}

fn format_error(path: &Path, e: &csv::Error) -> Error {
    Error::Format {
        path: path.to_owned(),
        line: e.position().map_or(0, csv::Position::line),
        why: match e.kind() {
            csv::ErrorKind::Deserialize { err, .. } => err.to_string(),
            _ => e.to_string(),
        },
    }
}

fn csv_error(path: &Path) -> impl Fn(csv::Error) -> Error + '_ {
    move |e| match e.into_kind() {
        csv::ErrorKind::Io(source) => Error::Io {
            path: path.to_owned(),
            source,
        },
        kind => Error::Format {
            path: path.to_owned(),
            line: 0,
            why: format!("{kind:?}"),
        },
    }
}

/// Appends rows to a run's `metrics.csv`, each flushed as it is written, so a crash loses at most
/// the row being written.
#[derive(Debug)]
pub struct MetricsWriter {
    inner: csv::Writer<File>,
    path: std::path::PathBuf,
}

impl MetricsWriter {
    /// Creates (or empties) `path` and writes the header.
    pub fn create(path: &Path) -> Result<Self, Error> {
        let mut file = File::create(path).map_err(io(path))?;
        writeln!(file, "{}", METRICS_COLUMNS.join(",")).map_err(io(path))?;
        Self::append(path)
    }

    /// Opens `path`, which has its header, to append rows.
    pub fn append(path: &Path) -> Result<Self, Error> {
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io(path))?;
        let inner = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file);
        Ok(Self {
            inner,
            path: path.to_owned(),
        })
    }

    /// Writes one row and flushes it to the file (the operating system's, not yet the disk's:
    /// [`sync`](Self::sync)), its wall time rounded to the millisecond.
    pub fn write(&mut self, row: &MetricsRow) -> Result<(), Error> {
        let mut row = row.clone();
        row.wall_time_s = (row.wall_time_s * 1000.0).round() / 1000.0;
        self.inner.serialize(&row).map_err(csv_error(&self.path))?;
        self.inner.flush().map_err(io(&self.path))
    }

    /// Makes every row written so far durable: on the disk, so that a power loss or a crash of
    /// the machine keeps them (a checkpoint written after this cannot outlive them).
    pub fn sync(&mut self) -> Result<(), Error> {
        self.inner.flush().map_err(io(&self.path))?;
        self.inner.get_ref().sync_data().map_err(io(&self.path))
    }
}

/// Opens a CSV file with a header, cells trimmed; `flexible` allows rows of other lengths.
fn open_csv(path: &Path, flexible: bool) -> Result<(csv::Reader<File>, csv::StringRecord), Error> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(flexible)
        .from_path(path)
        .map_err(csv_error(path))?;
    let header = reader
        .headers()
        .map_err(|e| format_error(path, &e))?
        .clone();
    Ok((reader, header))
}

/// Reads every row of a CSV file whose header has `columns`, naming the file and the line of
/// anything that cannot be read.
fn read_rows<T: DeserializeOwned>(path: &Path, columns: &[&str]) -> Result<Vec<T>, Error> {
    let (mut reader, header) = open_csv(path, false)?;
    let missing: Vec<&str> = columns
        .iter()
        .copied()
        .filter(|c| !header.iter().any(|h| h == *c))
        .collect();
    if !missing.is_empty() {
        return Err(Error::Format {
            path: path.to_owned(),
            line: 1,
            why: format!(
                "the header lacks column(s) {}; expected {}",
                missing.join(", "),
                columns.join(",")
            ),
        });
    }
    reader
        .deserialize()
        .map(|row| row.map_err(|e| format_error(path, &e)))
        .collect()
}

/// Reads a run's `metrics.csv`.
pub fn read_metrics(path: &Path) -> Result<Vec<MetricsRow>, Error> {
    read_rows(path, &METRICS_COLUMNS)
}

/// The `step` of the last row of a run's `metrics.csv`, reading only the end of the file (a
/// progress display asks every few seconds while the file grows); `None` for a missing file or
/// one without rows.
pub fn last_metrics_step(path: &Path) -> Option<u64> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(4096))).ok()?;
    let mut tail = Vec::new();
    f.read_to_end(&mut tail).ok()?;
    let step = METRICS_COLUMNS.iter().position(|&c| c == "step")?;
    let mut rows = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(tail.as_slice());
    // The first line of the tail may be cut, the header parses as no number: the last record
    // whose step reads as one is the last row.
    rows.records()
        .filter_map(|r| r.ok()?.get(step)?.trim().parse().ok())
        .last()
}

/// Reads a run's `eval.csv`.
pub fn read_eval(path: &Path) -> Result<Vec<EvalRow>, Error> {
    read_rows(path, &EVAL_COLUMNS)
}

/// Writes `rows` to `path` as `eval.csv`, through a temporary file renamed into place, so a
/// reader never sees half of it.
pub fn write_eval(path: &Path, rows: &[EvalRow]) -> Result<(), Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in rows {
        w.serialize(row).map_err(csv_error(path))?;
    }
    if rows.is_empty() {
        w.write_record(EVAL_COLUMNS).map_err(csv_error(path))?;
    }
    let bytes = w.into_inner().map_err(|e| io(path)(e.into_error()))?;
    crate::output::write_bytes(path, &bytes, "csv.tmp").map_err(io(path))
}

/// Reads `metrics.csv` for a resume: like [`read_metrics`], except that a last row that cannot
/// be read (a write torn by a crash: rows are written before the checkpoint of their step, so a
/// torn row is always after the last checkpoint) is dropped instead of refused.
fn read_metrics_for_resume(path: &Path) -> Result<Vec<MetricsRow>, Error> {
    let (mut reader, header) = open_csv(path, true)?;
    let records: Vec<Result<csv::StringRecord, csv::Error>> = reader.records().collect();
    let mut rows = Vec::with_capacity(records.len());
    let last = records.len().saturating_sub(1);
    for (i, record) in records.into_iter().enumerate() {
        let row = record.and_then(|r| r.deserialize::<MetricsRow>(Some(&header)));
        match row {
            Ok(row) => rows.push(row),
            Err(_) if i == last => {}
            Err(e) => return Err(format_error(path, &e)),
        }
    }
    Ok(rows)
}

/// Keeps the rows of `metrics.csv` up to `step` (a run resumed from that step's checkpoint
/// writes the later ones again) and returns the last kept row's wall time, or 0. A missing file
/// is made anew with its header; a torn last row is dropped.
pub fn truncate_metrics(path: &Path, step: u64) -> Result<f64, Error> {
    let rows = if path.exists() {
        read_metrics_for_resume(path)?
    } else {
        Vec::new()
    };
    let kept: Vec<&MetricsRow> = rows.iter().filter(|r| r.step <= step).collect();
    let tmp = path.with_extension("csv.tmp");
    {
        let mut w = MetricsWriter::create(&tmp)?;
        for row in &kept {
            w.write(row)?;
        }
        // On the disk before the rename, so that a crash of the machine cannot leave an empty
        // file in place of the curve.
        w.sync()?;
    }
    fs::rename(&tmp, path).map_err(io(path))?;
    crate::sync_parent(path);
    Ok(kept.last().map_or(0.0, |r| r.wall_time_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn last_metrics_step_reads_the_last_row() {
        let dir = std::env::temp_dir().join(format!("vts-run-last-step-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("metrics.csv");
        assert_eq!(last_metrics_step(&f), None);
        std::fs::write(&f, "step,wall_time_s\n").unwrap();
        assert_eq!(last_metrics_step(&f), None);
        let mut text = "step,wall_time_s\n".to_owned();
        for i in 1..=500 {
            text.push_str(&format!("{},{}.5\n", i * 1000, i));
        }
        std::fs::write(&f, text).unwrap();
        assert_eq!(last_metrics_step(&f), Some(500_000));
        std::fs::remove_dir_all(&dir).ok();
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("vts-run-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn header_of<T: Serialize>(row: &T) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(row).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        text.lines().next().unwrap().to_owned()
    }

    #[test]
    fn the_column_lists_are_the_structs_fields() {
        assert_eq!(header_of(&MetricsRow::default()), METRICS_COLUMNS.join(","));
        assert_eq!(header_of(&EvalRow::default()), EVAL_COLUMNS.join(","));
    }

    #[test]
    fn rows_read_back_bit_for_bit_and_empty_cells_are_none() {
        let dir = scratch("round");
        let path = dir.join("metrics.csv");
        let rows = [
            MetricsRow {
                step: 5000,
                wall_time_s: 12.345,
                avg_return: -0.1 / 3.0,
                avg_energy: 1e-7,
                temperature: f64::MIN_POSITIVE,
                ..MetricsRow::default()
            },
            MetricsRow {
                step: 10_000,
                alpha_m: Some(1.0001),
                alpha_eps: Some(0.099_950_024_987_506_24),
                critic_loss: Some(3.5e10),
                actor_loss: Some(-380.656_097_412_109_4),
                ..MetricsRow::default()
            },
        ];
        let mut w = MetricsWriter::create(&path).unwrap();
        for r in &rows {
            w.write(r).unwrap();
        }
        assert_eq!(read_metrics(&path).unwrap(), rows);
        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(
            text.lines().nth(1).unwrap(),
            "5000,12.345,-0.03333333333333333,0.0,1e-7,0.0,0.0,0.0,,,2.2250738585072014e-308,,"
        );

        let eval = dir.join("eval.csv");
        let tasks = [EvalRow {
            task_id: 3,
            success: true,
            crash: false,
            energy: 4.0,
            time_s: 0.905,
            episode_return: 499.5,
            task_return: 2.25,
        }];
        write_eval(&eval, &tasks).unwrap();
        assert_eq!(
            fs::read_to_string(&eval).unwrap(),
            "task_id,success,crash,energy,time_s,return,task_return\n3,1,0,4,0.905,499.5,2.25\n"
        );
        assert_eq!(read_eval(&eval).unwrap(), tasks);
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn truncation_keeps_the_rows_up_to_the_checkpoint() {
        let dir = scratch("truncate");
        let path = dir.join("metrics.csv");
        let mut w = MetricsWriter::create(&path).unwrap();
        for step in [1000, 2000, 3000] {
            w.write(&MetricsRow {
                step,
                wall_time_s: step as f64 / 100.0,
                ..MetricsRow::default()
            })
            .unwrap();
        }
        drop(w);
        assert_eq!(truncate_metrics(&path, 2500).unwrap(), 20.0);
        let steps: Vec<u64> = read_metrics(&path)
            .unwrap()
            .iter()
            .map(|r| r.step)
            .collect();
        assert_eq!(steps, [1000, 2000]);
        // A crash in the middle of writing a row leaves it torn: it is dropped, the rest kept.
        let mut text = fs::read_to_string(&path).unwrap();
        text.push_str("3000,30.0,0.5");
        fs::write(&path, &text).unwrap();
        assert!(read_metrics(&path).is_err(), "a plain read refuses it");
        assert_eq!(truncate_metrics(&path, 5000).unwrap(), 20.0);
        assert_eq!(read_metrics(&path).unwrap().len(), 2);
        // Damage before the last row is not a torn write: it is refused, naming the line.
        fs::write(&path, text.replace("2000,", "2000,x")).unwrap();
        let err = truncate_metrics(&path, 5000).unwrap_err().to_string();
        assert!(err.contains("line 3"), "{err}");
        fs::remove_file(&path).unwrap();
        assert_eq!(truncate_metrics(&path, 0).unwrap(), 0.0);
        assert!(read_metrics(&path).unwrap().is_empty());
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_files_name_the_file_the_line_and_the_fault() {
        let dir = scratch("bad");
        let path = dir.join("eval.csv");
        fs::write(&path, "task_id,success,energy\n0,1,3\n").unwrap();
        let err = read_eval(&path).unwrap_err().to_string();
        assert!(
            err.contains("eval.csv") && err.contains("line 1") && err.contains("crash"),
            "{err}"
        );
        fs::write(
            &path,
            "task_id,success,crash,energy,time_s,return,task_return\n0,1,0,3,1,1,1\n1,maybe,0,3,1,1,1\n",
        )
        .unwrap();
        let err = read_eval(&path).unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("maybe"), "{err}");
        let err = read_metrics(&dir.join("missing.csv"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing.csv"), "{err}");
        let _ = fs::remove_dir_all(&dir);
    }
}

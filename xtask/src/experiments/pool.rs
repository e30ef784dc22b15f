//! Runs the planned `vts` processes, `jobs` at a time, with a progress display.
//!
//! Each worker thread takes the next run, trains it (fresh or resumed) and evaluates it, with
//! the child's stdout and stderr appended to `<run>/stdout.log`. A monitor thread polls every
//! run's `metrics.csv` once a second for its last `step`: on a terminal it draws one indicatif
//! bar per run, otherwise it prints a line per run every [`PLAIN_EVERY`].

use std::fs::OpenOptions;
use std::io::{IsTerminal as _, Write as _};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use vts_run::Status as RunStatus;
use vts_run::files::{self, EVAL_PARTIAL};

use super::plan::{self, PlannedRun, Start};
use super::profile::Budget;

/// How often plain (non-terminal) progress lines are printed.
const PLAIN_EVERY: Duration = Duration::from_secs(30);

/// Where a run is.
#[derive(Debug, Clone, PartialEq)]
enum Phase {
    Queued,
    Training,
    Evaluating,
    Done,
    Failed(String),
}

/// A run's progress as the monitor sees it.
struct Track {
    phase: Phase,
    /// The first `(time, step)` seen while training in this session, for the rate.
    first: Option<(Instant, u64)>,
    /// The last step read from `metrics.csv`.
    step: u64,
    /// When the current phase began.
    since: Instant,
}

/// Runs every planned run, `jobs` at a time, and returns each one's outcome in order.
pub(super) fn run_all(
    vts: &Path,
    runs: &[PlannedRun],
    budget: &Budget,
    jobs: usize,
) -> Vec<Result<()>> {
    let now = Instant::now();
    let tracks: Vec<Mutex<Track>> = runs
        .iter()
        .map(|r| {
            Mutex::new(Track {
                phase: if r.start == Start::Done {
                    Phase::Done
                } else {
                    Phase::Queued
                },
                first: None,
                step: vts_run::last_metrics_step(&r.dir.join(vts_run::files::METRICS)).unwrap_or(0),
                since: now,
            })
        })
        .collect();
    for r in runs {
        let what = match r.start {
            Start::Done => "finished and evaluated: skipped",
            Start::EvalOnly => "finished: evaluation only",
            Start::Resume => "interrupted: resumed from its checkpoint",
            Start::Fresh => "new",
        };
        eprintln!("  {:<20} {what}", r.name());
    }
    let outcomes: Vec<Mutex<Option<Result<()>>>> = runs.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let todo: Vec<usize> = (0..runs.len())
        .filter(|&i| runs[i].start != Start::Done)
        .collect();
    for i in (0..runs.len()).filter(|&i| runs[i].start == Start::Done) {
        *outcomes[i].lock().expect("no worker panics") = Some(Ok(()));
    }

    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, todo.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&i) = todo.get(k) else { break };
                    let set = |phase: Phase| {
                        let mut t = tracks[i].lock().expect("no worker panics");
                        t.phase = phase;
                        t.since = Instant::now();
                    };
                    let result = execute(vts, &runs[i], budget, &set);
                    set(match &result {
                        Ok(()) => Phase::Done,
                        Err(e) => Phase::Failed(format!("{e:#}")),
                    });
                    *outcomes[i].lock().expect("no worker panics") = Some(result);
                    finished.fetch_add(1, Ordering::SeqCst);
                }
            });
        }
        scope.spawn(|| monitor(runs, budget, &tracks, &finished, todo.len()));
    });

    outcomes
        .into_iter()
        .map(|o| {
            o.into_inner()
                .expect("no worker panics")
                .unwrap_or_else(|| Err(anyhow!("never ran")))
        })
        .collect()
}

/// The pid written in `dir`'s lock file ("unknown" if none) when a process holds the lock, as
/// `vts train` does for as long as it trains; `None` when nobody holds it, there is none, or
/// the file system has no locks (as `vts train` itself then runs unlocked).
fn writer(dir: &Path) -> Option<String> {
    let path = dir.join(files::LOCK);
    let file = std::fs::File::open(&path).ok()?;
    match file.try_lock_shared() {
        Ok(()) => None, // released when `file` drops
        Err(std::fs::TryLockError::WouldBlock) => Some(
            std::fs::read_to_string(&path)
                .ok()
                .map(|t| t.trim().to_owned())
                .filter(|t| !t.is_empty())
                .unwrap_or_else(|| "unknown".to_owned()),
        ),
        Err(std::fs::TryLockError::Error(_)) => None,
    }
}

/// Trains (unless training finished) and evaluates one run.
fn execute(vts: &Path, run: &PlannedRun, budget: &Budget, set: &dyn Fn(Phase)) -> Result<()> {
    let log_path = run.dir.join(files::STDOUT_LOG);
    match run.start {
        Start::Done | Start::EvalOnly => {}
        Start::Fresh | Start::Resume => {
            if run.start == Start::Fresh && run.dir.exists() {
                // Nothing to resume (no checkpoint): start from an empty folder, unless a
                // `vts train` still writes it (one left running by an xtask that was killed):
                // deleting the folder would unlink its lock, and the two would write one folder.
                if let Some(pid) = writer(&run.dir) {
                    bail!(
                        "{} is being written by a running vts train (pid {pid}, from its lock \
                         file): stop it, or let it finish, and run again",
                        run.dir.display()
                    );
                }
                std::fs::remove_dir_all(&run.dir)
                    .with_context(|| format!("cannot clear {}", run.dir.display()))?;
            }
            std::fs::create_dir_all(&run.dir)?;
            set(Phase::Training);
            let args = if run.start == Start::Fresh {
                plan::train_args(run, budget)
            } else {
                plan::resume_args(&run.dir)
            };
            let code = spawn(vts, &args, &log_path)?;
            match (code, RunStatus::read(&run.dir)) {
                (Some(0), RunStatus::Finished) => {}
                (code, status) => bail!(
                    "vts train {} (status: {}; see {})",
                    exit_text(code),
                    status.label(),
                    log_path.display()
                ),
            }
        }
    }
    set(Phase::Evaluating);
    let partial = run.dir.join(EVAL_PARTIAL);
    let code = spawn(vts, &plan::eval_args(&run.dir, budget), &log_path)?;
    if code != Some(0) {
        bail!("vts eval {} (see {})", exit_text(code), log_path.display());
    }
    std::fs::rename(&partial, run.dir.join(vts_run::files::EVAL)).with_context(|| {
        format!(
            "vts eval exited 0 but {} cannot be moved to eval.csv",
            partial.display()
        )
    })?;
    Ok(())
}

/// Describes an exit code.
fn exit_text(code: Option<i32>) -> String {
    match code {
        Some(0) => "exited 0".into(),
        Some(2) => "rejected its input (exit code 2)".into(),
        Some(c) => format!("failed (exit code {c})"),
        None => "was killed by a signal".into(),
    }
}

/// Runs `vts args...` with stdout and stderr appended to `log`, returning its exit code.
fn spawn(vts: &Path, args: &[String], log: &Path) -> Result<Option<i32>> {
    let mut file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .with_context(|| format!("cannot open {}", log.display()))?;
    writeln!(file, "$ {} {}", vts.display(), args.join(" "))?;
    let status = Command::new(vts)
        .args(args)
        .stdin(Stdio::null())
        .stdout(file.try_clone()?)
        .stderr(file)
        .status()
        .with_context(|| format!("cannot start {}", vts.display()))?;
    Ok(status.code())
}

/// Formats a duration as `1h02m`, `3m05s` or `12s`.
fn hms(d: Duration) -> String {
    let s = d.as_secs();
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, s % 3600 / 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

/// The message shown for a run: its phase, rate and ETA.
fn message(t: &Track, total: u64) -> String {
    match &t.phase {
        Phase::Queued => "queued".into(),
        Phase::Training => {
            let rate = t.first.and_then(|(t0, s0)| {
                let dt = t0.elapsed().as_secs_f64();
                (dt > 1.0 && t.step > s0).then(|| (t.step - s0) as f64 / dt)
            });
            match rate {
                Some(r) => {
                    let eta = Duration::from_secs_f64(total.saturating_sub(t.step) as f64 / r);
                    format!("training, {r:.0} steps/s, ETA {}", hms(eta))
                }
                None => format!("training for {}, ETA --", hms(t.since.elapsed())),
            }
        }
        Phase::Evaluating => format!("evaluating for {}", hms(t.since.elapsed())),
        Phase::Done => "done".into(),
        Phase::Failed(e) => format!("FAILED: {}", e.lines().next().unwrap_or("")),
    }
}

/// Polls the runs' progress once a second until every run to do has ended.
fn monitor(
    runs: &[PlannedRun],
    budget: &Budget,
    tracks: &[Mutex<Track>],
    finished: &AtomicUsize,
    todo: usize,
) {
    let tty = std::io::stderr().is_terminal();
    let mp = MultiProgress::with_draw_target(if tty {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let style = ProgressStyle::with_template(
        "{prefix:<20} [{bar:30.cyan/blue}] {pos:>9}/{len:<9} {elapsed_precise} {msg}",
    )
    .expect("the template is valid")
    .progress_chars("=> ");
    let bars: Vec<ProgressBar> = runs
        .iter()
        .map(|r| {
            let b = mp.add(ProgressBar::new(budget.steps));
            b.set_style(style.clone());
            b.set_prefix(r.name());
            b
        })
        .collect();
    let started = Instant::now();
    let mut last_plain = Instant::now();
    let mut last_phase: Vec<Phase> = tracks
        .iter()
        .map(|t| t.lock().expect("no worker panics").phase.clone())
        .collect();
    loop {
        let all_done = finished.load(Ordering::SeqCst) >= todo;
        let mut lines = Vec::new();
        for (i, r) in runs.iter().enumerate() {
            let mut t = tracks[i].lock().expect("no worker panics");
            if let Some(step) = vts_run::last_metrics_step(&r.dir.join(vts_run::files::METRICS)) {
                t.step = step;
            }
            if t.phase == Phase::Training && t.first.is_none() {
                t.first = Some((Instant::now(), t.step));
            }
            let msg = message(&t, budget.steps);
            bars[i].set_position(t.step.min(budget.steps));
            bars[i].set_message(msg.clone());
            if t.phase != last_phase[i] {
                let line = format!("{} {}: {msg}", hms(started.elapsed()), r.name());
                if tty {
                    mp.println(line).ok();
                } else {
                    eprintln!("{line}");
                }
                if t.phase == Phase::Training {
                    bars[i].reset_elapsed();
                }
                if matches!(t.phase, Phase::Done | Phase::Failed(_)) {
                    bars[i].finish();
                }
                last_phase[i] = t.phase.clone();
            }
            lines.push(format!(
                "  {:<20} {:>9}/{} steps  {msg}",
                r.name(),
                t.step,
                budget.steps
            ));
        }
        if !tty && (last_plain.elapsed() >= PLAIN_EVERY) && !all_done {
            eprintln!(
                "{} progress, {}/{todo} run(s) ended:\n{}",
                hms(started.elapsed()),
                finished.load(Ordering::SeqCst),
                lines.join("\n")
            );
            last_plain = Instant::now();
        }
        if all_done {
            break;
        }
        std::thread::sleep(Duration::from_secs(1));
    }
    mp.clear().ok();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_are_compact() {
        assert_eq!(hms(Duration::from_secs(12)), "12s");
        assert_eq!(hms(Duration::from_secs(185)), "3m05s");
        assert_eq!(hms(Duration::from_secs(3720)), "1h02m");
    }

    #[test]
    fn a_run_folder_held_by_a_writer_is_told_apart_from_one_nobody_holds() {
        let dir = std::env::temp_dir().join(format!("xtask-writer-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(writer(&dir), None, "no lock file");
        let path = dir.join(files::LOCK);
        std::fs::write(&path, "4242\n").unwrap();
        assert_eq!(writer(&dir), None, "a lock file nobody holds");
        // Held as `vts train` holds it: exclusively, on another open file.
        let held = std::fs::File::open(&path).unwrap();
        held.try_lock().unwrap();
        assert_eq!(writer(&dir).as_deref(), Some("4242"));
        drop(held);
        assert_eq!(writer(&dir), None, "released when the writer ends");
        std::fs::remove_dir_all(&dir).ok();
    }
}

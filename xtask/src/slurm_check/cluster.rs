//! The local Slurm cluster as `cargo xtask slurm-check` drives it: its commands with the
//! cluster's `SLURM_CONF` ([`Slurm`]), job states, submitting the script, waiting, and cleaning
//! up what an early end leaves running ([`Cleanup`]).

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

/// How often the check looks at squeue and the run folders.
const POLL: Duration = Duration::from_millis(200);

/// The job states after which a job does nothing more (`man squeue`, JOB STATE CODES).
const ENDED: [&str; 10] = [
    "BOOT_FAIL",
    "CANCELLED",
    "COMPLETED",
    "DEADLINE",
    "FAILED",
    "NODE_FAIL",
    "OUT_OF_MEMORY",
    "PREEMPTED",
    "REVOKED",
    "TIMEOUT",
];

/// The local cluster's client side: every Slurm command is given its `SLURM_CONF`.
pub struct Slurm {
    pub conf: PathBuf,
}

impl Slurm {
    pub fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// Runs a Slurm command and returns its standard output, failing with its error output.
    pub fn output(&self, program: &str, args: &[&str]) -> Result<String> {
        let out = self
            .command(program)
            .args(args)
            .output()
            .with_context(|| format!("starting {program}"))?;
        if !out.status.success() {
            bail!(
                "{program} {} failed ({}): {}",
                args.join(" "),
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    }

    /// The live tasks of an array job, as `(task, state)`.
    pub fn tasks(&self, job: &str) -> Result<Vec<(String, String)>> {
        let text = self.output("squeue", &["-h", "-r", "-o", "%i %T"])?;
        Ok(text
            .lines()
            .filter_map(|l| l.split_once(' '))
            .filter(|(id, _)| id.split('_').next() == Some(job))
            .map(|(id, state)| (id.to_owned(), state.trim().to_owned()))
            .collect())
    }

    /// Sends SIGKILL to every process of a running array task (`scontrol listpids`), which no
    /// program can catch, unlike `scancel`'s SIGTERM; returns how many there were.
    pub fn kill_all(&self, task: &str) -> Result<usize> {
        let id = self
            .output("squeue", &["-h", "-r", "-o", "%i %A"])?
            .lines()
            .find_map(|l| {
                let (t, id) = l.split_once(' ')?;
                (t == task).then(|| id.trim().to_owned())
            })
            .with_context(|| format!("squeue does not list {task}"))?;
        let pids: Vec<String> = self
            .output("scontrol", &["listpids", &id])?
            .lines()
            .skip(1)
            .filter_map(|l| l.split_whitespace().next())
            .filter(|p| p.parse::<u32>().is_ok())
            .map(str::to_owned)
            .collect();
        if pids.is_empty() {
            bail!("scontrol listpids {id} ({task}) lists no process");
        }
        let ok = Command::new("kill")
            .arg("-KILL")
            .args(&pids)
            .status()
            .context("starting kill")?;
        if !ok.success() {
            bail!("kill -KILL {} failed ({ok})", pids.join(" "));
        }
        Ok(pids.len())
    }

    /// Whether every task of an array job has ended.
    pub fn ended(&self, job: &str) -> Result<bool> {
        Ok(self
            .tasks(job)?
            .iter()
            .all(|(_, state)| ENDED.contains(&state.as_str())))
    }
}

/// Jobs and processes to stop if the check ends early.
pub struct Cleanup<'a> {
    pub slurm: &'a Slurm,
    pub jobs: Vec<String>,
    pub children: Vec<Child>,
}

impl Drop for Cleanup<'_> {
    fn drop(&mut self) {
        for job in &self.jobs {
            if !self.slurm.ended(job).unwrap_or(true) {
                eprintln!("slurm-check: cancelling job {job}");
                let _ = self.slurm.output("scancel", &[job]);
            }
        }
        for child in &mut self.children {
            if child.try_wait().ok().flatten().is_none() {
                // The whole process group: bash, and the vts it started.
                let _ = Command::new("kill")
                    .args(["-KILL", "--", &format!("-{}", child.id())])
                    .status();
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}

/// Appends the state of one array task to `states` when it changed.
pub fn note_states(slurm: &Slurm, job: &str, task: &str, states: &mut Vec<String>) -> Result<()> {
    for (id, state) in slurm.tasks(job)? {
        if id == task && states.last() != Some(&state) {
            states.push(state);
        }
    }
    Ok(())
}

/// Polls `done` until it holds, failing after `timeout` with what was awaited.
pub fn wait_for(
    what: &str,
    timeout: Duration,
    mut done: impl FnMut() -> Result<bool>,
) -> Result<()> {
    let start = Instant::now();
    while !done()? {
        if start.elapsed() > timeout {
            bail!(
                "timed out after {} s waiting for {what} (raise --timeout on a loaded machine)",
                timeout.as_secs()
            );
        }
        std::thread::sleep(POLL);
    }
    Ok(())
}

/// Submits the script with `VTS` set to the wrapper and returns the array's job id.
pub fn submit(slurm: &Slurm, out: &Path, tiny: &Path) -> Result<String> {
    let output = slurm
        .command("sbatch")
        .args(["--parsable", "slurm.sh"])
        .env("VTS", tiny)
        .current_dir(out)
        .output()
        .context("starting sbatch")?;
    if !output.status.success() {
        bail!(
            "sbatch failed: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let job = text.trim().split(';').next().unwrap_or_default().to_owned();
    if job.is_empty() {
        bail!("sbatch printed no job id");
    }
    Ok(job)
}

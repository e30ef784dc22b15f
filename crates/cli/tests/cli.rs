//! The `vts` binary as a researcher uses it: train, kill, resume, evaluate, export a policy and
//! evaluate that, roll out, and the errors for bad input.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStderr, Command, Output, Stdio};

fn vts() -> Command {
    // The tests read `vts train`'s log lines: a VTS_LOG filter in the user's shell must not
    // hide them.
    let mut c = Command::new(env!("CARGO_BIN_EXE_vts"));
    c.env_remove("VTS_LOG");
    c
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vts-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A run small enough for a test: tiny networks, updates from step 300.
const TINY: &[&str] = &[
    "--set",
    "sac.hidden=[32, 32]",
    "--set",
    "sac.batch_size=32",
    "--set",
    "sac.buffer_capacity=5000",
    "--set",
    "train.random_steps=300",
    "--set",
    "train.learning_starts=300",
    "--eval-every",
    "200",
    "--checkpoint-every",
    "400",
];

fn run_ok(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{:?}\nstderr: {}",
        cmd,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// metrics.csv without its wall-time column, which differs between runs by nature.
fn metrics_without_wall_time(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(1);
            cells.join(",")
        })
        .collect()
}

/// The run's TensorBoard scalars as (tag, step, value), sorted; every (tag, step) at most once.
fn board(dir: &Path) -> Vec<(String, i64, f32)> {
    let mut scalars: Vec<_> = vts_tensorboard::read_scalars(&dir.join("events.out.tfevents.vts"))
        .unwrap()
        .into_iter()
        .map(|s| (s.tag, s.step, s.value))
        .collect();
    scalars.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    for pair in scalars.windows(2) {
        assert!(
            (&pair[0].0, pair[0].1) != (&pair[1].0, pair[1].1),
            "{} logged twice at step {}",
            pair[0].0,
            pair[0].1
        );
    }
    scalars
}

/// `vts train` of `algo` for `steps` steps from `seed` into `dir`, at the [`TINY`] size.
fn tiny_train(algo: &str, steps: u64, seed: u64, dir: &Path) -> Command {
    let mut c = vts();
    c.args(["train", "--algo", algo, "--steps", &steps.to_string()])
        .args(["--seed", &seed.to_string(), "--run-dir"])
        .arg(dir)
        .args(TINY);
    c
}

/// Starts `cmd` (a `vts train`) with `--pause-at step` and returns once it has reached that step
/// and stopped there, waiting on a signal: the test then kills or interrupts it at a step of its
/// own choosing, whatever the machine's load. The reader holds the rest of its stderr.
#[expect(
    clippy::zombie_processes,
    reason = "the caller kills or interrupts the child and waits for it"
)]
fn spawn_paused_at(cmd: &mut Command, step: u64) -> (Child, BufReader<ChildStderr>) {
    let mut child = cmd
        .args(["--pause-at", &step.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mark = format!("paused at step {step}");
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        if stderr.read_line(&mut line).unwrap() == 0 {
            let exit = child.wait().unwrap();
            panic!("the run ended ({exit}) before step {step}:\n{seen}");
        }
        if line.trim() == mark {
            return (child, stderr);
        }
        seen.push_str(&line);
    }
}

/// Sends SIGINT to `child` with the shell's built-in kill (a minimal system may lack the kill
/// binary).
fn interrupt(child: &Child) {
    let sent = Command::new("sh")
        .args(["-c", &format!("kill -INT {}", child.id())])
        .status()
        .unwrap();
    assert!(sent.success());
}

#[test]
fn a_run_killed_with_sigkill_resumes_to_the_same_metrics() {
    let base = scratch("resume");
    let (straight, killed) = (base.join("straight"), base.join("killed"));
    let train = |dir: &Path| tiny_train("moseac", 2000, 3, dir);
    run_ok(&mut train(&straight));
    assert_eq!(
        std::fs::read_to_string(straight.join("status"))
            .unwrap()
            .trim(),
        "finished"
    );

    // Killed at step 1000: its last checkpoint is step 800's, and the rows after it are lost.
    let (mut child, _stderr) = spawn_paused_at(&mut train(&killed), 1000);
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let status = std::fs::read_to_string(killed.join("status")).unwrap();
    assert_eq!(status.trim(), "running");
    assert_eq!(
        metrics_without_wall_time(&killed).len(),
        6,
        "header and 5 evaluations"
    );

    // A copy resumed with TensorBoard off still cuts the event file at the checkpoint (step
    // 800): the first life's records after it are gone, those before it kept.
    let quiet = base.join("quiet");
    std::fs::create_dir_all(&quiet).unwrap();
    for entry in std::fs::read_dir(&killed).unwrap() {
        let path = entry.unwrap().path();
        assert!(
            path.is_file(),
            "a run folder holds files only: {}",
            path.display()
        );
        std::fs::copy(&path, quiet.join(path.file_name().unwrap())).unwrap();
    }
    // What the killed life had logged past its checkpoint may still have been in its buffer:
    // a record at step 900 stands for it.
    let mut w =
        vts_tensorboard::EventWriter::resume(&quiet.join("events.out.tfevents.vts"), i64::MAX)
            .unwrap();
    w.scalars(900, &[("train/critic_loss", 1.0)]).unwrap();
    w.flush().unwrap();
    drop(w);
    assert!(board(&quiet).iter().any(|s| s.1 == 900));
    run_ok(
        vts()
            .args(["train", "--resume"])
            .arg(&quiet)
            .args(["--tensorboard-every", "0"]),
    );
    let before: Vec<_> = board(&straight)
        .into_iter()
        .filter(|s| s.1 <= 800)
        .collect();
    assert_eq!(board(&quiet), before);

    run_ok(vts().args(["train", "--resume"]).arg(&killed));
    assert_eq!(
        std::fs::read_to_string(killed.join("status"))
            .unwrap()
            .trim(),
        "finished"
    );
    assert_eq!(
        metrics_without_wall_time(&straight),
        metrics_without_wall_time(&killed)
    );
    assert_eq!(
        metrics_without_wall_time(&straight).len(),
        11,
        "header and 10 evaluations"
    );
    // The TensorBoard curves continue across the kill as if it had not happened.
    assert_eq!(board(&straight), board(&killed));

    // Evaluate both on the same seeded tasks: the same policy gives the same rows.
    for dir in [&straight, &killed] {
        run_ok(
            vts()
                .args(["eval", "--tasks", "20", "--seed", "9", "--run"])
                .arg(dir),
        );
    }
    let a = std::fs::read_to_string(straight.join("eval.csv")).unwrap();
    assert_eq!(a, std::fs::read_to_string(killed.join("eval.csv")).unwrap());
    assert_eq!(
        a.lines().next().unwrap(),
        "task_id,success,crash,energy,time_s,return,task_return"
    );
    assert_eq!(a.lines().count(), 21);

    // A rollout of the trained policy draws its trajectory.
    let svg = base.join("traj.svg");
    let out = run_ok(
        vts()
            .args(["rollout", "--task", "-0.5,-0.5,0.5,0.5,0,0.4", "--svg"])
            .arg(&svg)
            .arg("--run")
            .arg(&straight),
    );
    assert!(String::from_utf8(out.stdout).unwrap().lines().count() >= 1);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn ctrl_c_checkpoints_stops_and_resumes_to_the_same_metrics() {
    let base = scratch("interrupt");
    let (straight, stopped) = (base.join("straight"), base.join("stopped"));
    let train = |dir: &Path| tiny_train("seac", 1500, 5, dir);
    run_ok(&mut train(&straight));

    // Interrupted at step 700, between checkpoints: it writes one there and stops.
    let (mut child, _stderr) = spawn_paused_at(&mut train(&stopped), 700);
    interrupt(&child);
    let exit = child.wait().unwrap();
    assert!(exit.success(), "Ctrl-C is a clean stop: {exit:?}");
    let status = std::fs::read_to_string(stopped.join("status")).unwrap();
    assert!(
        status.starts_with("stopped\ncontinue with: vts train --resume"),
        "{status}"
    );
    assert_eq!(
        metrics_without_wall_time(&stopped).len(),
        4,
        "header and 3 evaluations"
    );

    run_ok(vts().args(["train", "--resume"]).arg(&stopped));
    assert_eq!(
        metrics_without_wall_time(&straight),
        metrics_without_wall_time(&stopped)
    );
    assert_eq!(board(&straight), board(&stopped));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn the_tensorboard_file_holds_every_tag_and_the_evaluations_of_metrics_csv() {
    let dir = scratch("board");
    run_ok(tiny_train("moseac", 1000, 4, &dir).args(["--tensorboard-every", "50"]));
    let scalars = board(&dir);
    let steps_of =
        |tag: &str| -> Vec<i64> { scalars.iter().filter(|s| s.0 == tag).map(|s| s.1).collect() };
    let value_at = |tag: &str, step: i64| -> f32 {
        scalars
            .iter()
            .find(|s| s.0 == tag && s.1 == step)
            .unwrap()
            .2
    };
    // 50 gradient steps every 50 environment steps from step 300 to 1000: 15 batches of 50, so
    // a train/ row after each.
    assert_eq!(steps_of("train/critic_loss").len(), 15);
    assert_eq!(
        value_at("train/n_updates", steps_of("train/n_updates")[0]),
        50.0
    );
    for tag in [
        "train/actor_loss",
        "train/ent_coef",
        "train/log_prob",
        "train/alpha_m",
        "train/alpha_eps",
    ] {
        assert_eq!(steps_of(tag), steps_of("train/critic_loss"), "{tag}");
    }
    let episodes = steps_of("rollout/ep_len");
    assert!(!episodes.is_empty());
    for tag in ["rollout/ep_rew", "rollout/ep_task_rew", "rollout/ep_time_s"] {
        assert_eq!(steps_of(tag), episodes, "{tag}");
    }
    // Every evaluation of metrics.csv, as TensorBoard's f32.
    let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let header: Vec<&str> = metrics.lines().next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = metrics
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 5);
    for (column, tag) in [
        ("avg_return", "eval/mean_reward"),
        ("avg_task_return", "eval/mean_task_reward"),
        ("avg_energy", "eval/mean_ep_length"),
        ("avg_time_s", "eval/mean_time_s"),
        ("success_rate", "eval/success_rate"),
        ("crash_rate", "eval/crash_rate"),
    ] {
        let i = header.iter().position(|h| *h == column).unwrap();
        let from_csv: Vec<(i64, f32)> = rows
            .iter()
            .map(|r| (r[0].parse().unwrap(), r[i].parse::<f64>().unwrap() as f32))
            .collect();
        let from_board: Vec<(i64, f32)> = steps_of(tag)
            .into_iter()
            .map(|s| (s, value_at(tag, s)))
            .collect();
        assert_eq!(from_board, from_csv, "{tag}");
    }

    // An event file whose first record is damaged is not continued, nor emptied: the resume
    // fails before it changes anything in the folder (config.toml, metrics.csv, status), saying
    // what to do.
    let events = dir.join("events.out.tfevents.vts");
    let mut bytes = std::fs::read(&events).unwrap();
    bytes[14] ^= 0x10;
    std::fs::write(&events, &bytes).unwrap();
    let folder = |dir: &Path| -> Vec<(String, Vec<u8>)> {
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            // The log and the lock (which names the last process to take it) say a resume ran.
            .filter(|p| !["train.log", "lock"].contains(&p.file_name().unwrap().to_str().unwrap()))
            .map(|p| {
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                (name, std::fs::read(&p).unwrap())
            })
            .collect();
        files.sort();
        files
    };
    let before = folder(&dir);
    let out = vts()
        .args(["train", "--resume"])
        .arg(&dir)
        .args(["--steps", "1100", "--tensorboard-every", "50"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("cannot be continued: move") && stderr.contains("first record is damaged"),
        "{stderr}"
    );
    let after = folder(&dir);
    let changed: Vec<&String> = after
        .iter()
        .filter(|f| !before.contains(f))
        .map(|f| &f.0)
        .collect();
    assert!(
        changed.is_empty() && after.len() == before.len(),
        "changed: {changed:?}"
    );

    // --tensorboard-every 0 writes no file.
    let off = scratch("board-off");
    run_ok(tiny_train("seac", 400, 4, &off).args(["--tensorboard-every", "0"]));
    assert!(!off.join("events.out.tfevents.vts").exists());
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&off);
}

#[test]
fn config_prints_what_train_would_run_or_its_error() {
    let out = run_ok(vts().args(["config", "--algo", "moseac", "--set", "reward.psi=0.001"]));
    let text = String::from_utf8(out.stdout).unwrap();
    let table: toml::Table = text.parse().unwrap();
    assert_eq!(table["algo"].as_str(), Some("moseac"));
    assert_eq!(table["reward"]["psi"].as_float(), Some(0.001));
    for (set, says) in [
        ("reward.pssi=1", "valid keys in [reward]"),
        ("reward.psi=-1", "reward.psi must be"),
    ] {
        let out = vts()
            .args(["config", "--algo", "moseac", "--set", set])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{set}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{set}: {err}");
    }
}

#[test]
fn two_threads_split_the_batch_on_a_second_thread() {
    let base = scratch("threads");
    let train = |dir: &Path, threads: &str| {
        let out = run_ok(tiny_train("moseac", 800, 4, dir).args(["--threads", threads]));
        // The jobs of the second thread, as `vts train` counts them (the numbers cannot tell:
        // on some CPUs the split's other grouping of the sums rounds to the same bits).
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        let jobs: u64 = stderr
            .lines()
            .find_map(|l| l.strip_prefix("update jobs run on the second thread: "))
            .unwrap_or_else(|| panic!("no count of the second thread's jobs in:\n{stderr}"))
            .parse()
            .unwrap();
        (metrics_without_wall_time(dir), jobs)
    };
    let ((two, two_jobs), (one, one_jobs)) =
        (train(&base.join("two"), "2"), train(&base.join("one"), "1"));
    assert_eq!(two.len(), 5, "header and 4 evaluations");
    // Every update joins the threads four times, one job on the second each time.
    assert!(two_jobs >= 4 * 400 && two_jobs % 4 == 0, "{two_jobs} jobs");
    assert_eq!(one_jobs, 0);
    // The split sums the gradients in another grouping, so over hundreds of closed-loop steps
    // the runs may part ways (other actions, other replay): agreement is checked on fixed
    // batches by sac's `two_threads_agree_with_one`, not here. Both runs learned:
    let losses = |row: &str| -> Vec<f64> {
        row.rsplit(',')
            .take(2)
            .filter_map(|v| v.parse().ok())
            .collect()
    };
    assert_eq!(losses(&one[4]).len(), 2, "updates ran: {}", one[4]);
    assert_eq!(losses(&two[4]).len(), 2, "updates ran: {}", two[4]);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn bad_configuration_is_refused_before_any_work_naming_the_key() {
    let base = scratch("badcfg");
    let dir = base.join("run");
    for (args, key) in [
        (vec!["--set", "sac.learning_rate=0.1"], "sac.learning_rate"),
        (vec!["--set", "reward.psi=-1"], "psi"),
        (vec!["--set", "sac.batch_size=\"many\""], "batch_size"),
        (vec!["--set", "env.t_min=0"], "t_min"),
    ] {
        let out = vts()
            .args(["train", "--algo", "moseac", "--run-dir"])
            .arg(&dir)
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{args:?}: {err}");
        assert!(
            !dir.exists(),
            "no directory is made for a bad configuration"
        );
    }
    let out = vts().args(["train", "--algo", "sac"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("sac-20hz"));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn out_of_range_flags_exit_2_naming_the_flag_and_the_range() {
    for (args, flag, range) in [
        (
            vec!["train", "--algo", "moseac", "--threads", "3"],
            "--threads",
            "1..=2",
        ),
        (
            vec!["train", "--algo", "moseac", "--threads", "0"],
            "--threads",
            "1..=2",
        ),
        (
            vec!["train", "--algo", "moseac", "--steps", "0"],
            "--steps",
            "1..",
        ),
        (
            vec!["train", "--algo", "moseac", "--eval-every", "0"],
            "--eval-every",
            "1..",
        ),
        (
            vec!["train", "--algo", "moseac", "--checkpoint-every", "0"],
            "--checkpoint-every",
            "1..",
        ),
        (vec!["eval", "--run", ".", "--tasks", "0"], "--tasks", "1.."),
        (
            vec!["eval", "--run", ".", "--threads", "65"],
            "--threads",
            "1..=64",
        ),
        (
            vec![
                "rollout",
                "--task",
                "0,0,1,1,0.5,0.5",
                "--actions",
                "a.csv",
                "--max-steps",
                "0",
            ],
            "--max-steps",
            "1..",
        ),
        (vec!["bench", "--seconds", "0"], "--seconds", "[0.1, 600]"),
        (vec!["bench", "--seconds", "NaN"], "--seconds", "[0.1, 600]"),
    ] {
        let out = vts().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag) && err.contains(range), "{args:?}: {err}");
    }
}

#[test]
fn one_process_writes_a_run_directory_and_a_kill_releases_it() {
    let base = scratch("lock");
    let dir = base.join("run");
    let (mut holder, _stderr) = spawn_paused_at(&mut tiny_train("moseac", 2000, 1, &dir), 500);
    let pid = holder.id().to_string();
    let shown = dir.display().to_string();
    let refused = |cmd: &mut Command| {
        let out = cmd.output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{cmd:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    // A second writer, on the same run or as a new run in the same directory. (Readers are
    // welcome: `eval_reads_a_run_while_it_trains_and_leaves_the_training_undisturbed`.)
    for err in [
        refused(vts().args(["train", "--resume"]).arg(&dir)),
        refused(&mut tiny_train("seac", 400, 2, &dir)),
    ] {
        assert!(err.contains(&shown) && err.contains(&pid), "{err}");
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("status")).unwrap().trim(),
        "running",
        "the refused processes wrote nothing"
    );

    // SIGKILL gives no chance to clean up: the kernel releases the lock all the same.
    holder.kill().unwrap();
    holder.wait().unwrap();
    run_ok(vts().args(["eval", "--tasks", "2", "--run"]).arg(&dir));
    run_ok(
        vts()
            .args(["train", "--steps", "600", "--resume"])
            .arg(&dir),
    );
    let _ = std::fs::remove_dir_all(&base);
}

/// A `vts train` of 800 steps into `dir`, paused at step 500 (its checkpoint of step 400
/// written) with its stdin open for "continue", and the reader of its stderr.
fn paused_writer(dir: &Path) -> (Child, BufReader<ChildStderr>) {
    let mut cmd = tiny_train("moseac", 800, 1, dir);
    cmd.stdin(Stdio::piped());
    spawn_paused_at(&mut cmd, 500)
}

/// Lets a paused `vts train` go on, and returns its exit code and the rest of its stderr.
fn go_on(mut child: Child, mut stderr: BufReader<ChildStderr>) -> (Option<i32>, String) {
    use std::io::{Read, Write};
    writeln!(child.stdin.take().unwrap(), "continue").unwrap();
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    (child.wait().unwrap().code(), rest)
}

#[test]
fn a_training_whose_lock_file_was_replaced_stops_and_writes_nothing() {
    let base = scratch("lock-replaced");
    let dir = base.join("run");
    let (first, stderr) = paused_writer(&dir);
    // Someone removes the lock file, and a second training takes the run and finishes it.
    std::fs::remove_file(dir.join("lock")).unwrap();
    run_ok(vts().args(["train", "--resume"]).arg(&dir));
    let files = || -> Vec<Vec<u8>> {
        ["metrics.csv", "checkpoint.ckpt", "events.out.tfevents.vts"]
            .iter()
            .map(|f| std::fs::read(dir.join(f)).unwrap())
            .collect()
    };
    let finished = files();

    let (code, said) = go_on(first, stderr);
    assert_eq!(code, Some(1), "{said}");
    assert!(said.contains("lock file was replaced"), "{said}");
    assert!(
        files() == finished,
        "the first training wrote into the second's run"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("status")).unwrap().trim(),
        "finished"
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_training_whose_lock_file_was_removed_makes_it_again_and_goes_on() {
    let base = scratch("lock-removed");
    let dir = base.join("run");
    let (first, stderr) = paused_writer(&dir);
    std::fs::remove_file(dir.join("lock")).unwrap();
    let (code, said) = go_on(first, stderr);
    assert_eq!(code, Some(0), "{said}");
    assert!(said.contains("lock file was removed"), "{said}");
    assert!(dir.join("lock").exists());
    assert_eq!(
        std::fs::read_to_string(dir.join("status")).unwrap().trim(),
        "finished"
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn eval_reads_a_run_while_it_trains_and_leaves_the_training_undisturbed() {
    let base = scratch("live-eval");
    let (watched, quiet, snap) = (base.join("watched"), base.join("quiet"), base.join("snap"));
    // The writer stops at step 600, mid-run and holding the run's lock; its newest checkpoint is
    // that of step 400.
    let mut cmd = tiny_train("moseac", 1200, 6, &watched);
    cmd.stdin(Stdio::piped());
    let (mut writer, mut stderr) = spawn_paused_at(&mut cmd, 600);
    std::fs::create_dir_all(&snap).unwrap();
    std::fs::copy(
        watched.join("checkpoint.ckpt"),
        snap.join("checkpoint.ckpt"),
    )
    .unwrap();

    let out = run_ok(vts().args(["eval", "--tasks", "3", "--run"]).arg(&watched));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains(&format!("(pid {}) is writing", writer.id()))
            && said.contains("checkpoint, of step 400"),
        "{said}"
    );
    // Beside a writer the evaluation goes to its own file: the run's final eval.csv stays the
    // final checkpoint's.
    let live = std::fs::read_to_string(watched.join("eval_step400.csv")).unwrap();
    assert!(!watched.join("eval.csv").exists());
    // `vts export` reads the run as `vts eval` does: the newest complete checkpoint's policy,
    // which evaluates as that checkpoint did.
    let exported = base.join("live.safetensors");
    let out = run_ok(
        vts()
            .args(["export", "--run"])
            .arg(&watched)
            .arg("--out")
            .arg(&exported),
    );
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("of step 400")
            && said.contains(&format!("(pid {}) writes the run", writer.id())),
        "{said}"
    );
    run_ok(
        vts()
            .args(["eval", "--tasks", "3", "--policy"])
            .arg(&exported),
    );
    assert_eq!(
        std::fs::read_to_string(base.join("live.eval.csv")).unwrap(),
        live
    );

    // The writer goes on and finishes as if never watched.
    use std::io::Write;
    writeln!(writer.stdin.take().unwrap(), "continue").unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    assert!(writer.wait().unwrap().success(), "{rest}");
    run_ok(&mut tiny_train("moseac", 1200, 6, &quiet));
    assert_eq!(
        metrics_without_wall_time(&watched).len(),
        7,
        "header, 6 evaluations"
    );
    assert_eq!(
        metrics_without_wall_time(&watched),
        metrics_without_wall_time(&quiet)
    );
    let eval = |run: &Path, out: &Path| {
        run_ok(
            vts()
                .args(["eval", "--tasks", "3", "--run"])
                .arg(run)
                .arg("--out")
                .arg(out),
        );
        std::fs::read_to_string(out).unwrap()
    };
    // The final checkpoints act alike, and what the reader evaluated was the whole checkpoint
    // of step 400: the copy taken then evaluates the same with no writer about.
    assert_eq!(
        eval(&watched, &base.join("watched.csv")),
        eval(&quiet, &base.join("quiet.csv"))
    );
    assert_eq!(eval(&snap, &base.join("snap.csv")), live);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn export_writes_the_policy_and_eval_policy_gives_the_runs_eval_csv() {
    let base = scratch("export");
    let dir = base.join("run");
    run_ok(&mut tiny_train("moseac", 800, 5, &dir));
    let out = run_ok(vts().args(["export", "--run"]).arg(&dir));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("moseac policy of step 800 (11 -> 32 -> 32 -> 3)"),
        "{said}"
    );
    let policy = dir.join("policy.safetensors");
    assert!(policy.exists());

    // The checkpoint and the policy file exported from it, evaluated on the same 300 tasks: the
    // same file, byte for byte. The two act through different code (the learner's host copy of
    // the actor, vts-policy's loops) doing the same f32 operations in the same order, which
    // rounds alike on any CPU (Rust neither reorders float sums nor fuses a multiply and an add),
    // and the evaluation loop is one.
    let eval = ["eval", "--tasks", "300", "--seed", "2024"];
    run_ok(vts().args(eval).arg("--run").arg(&dir));
    run_ok(vts().args(eval).arg("--policy").arg(&policy));
    let from_run = std::fs::read_to_string(dir.join("eval.csv")).unwrap();
    let from_policy = std::fs::read_to_string(dir.join("policy.eval.csv")).unwrap();
    assert_eq!(from_run.lines().count(), 301);
    assert_eq!(from_run, from_policy);
    // And one task step by step: `vts rollout --policy` prints `vts rollout --run`'s lines.
    let task = "--task=-0.6,-0.6,0.6,0.5,0,0";
    let by_run = run_ok(vts().args(["rollout", task, "--run"]).arg(&dir));
    let by_policy = run_ok(vts().args(["rollout", task, "--policy"]).arg(&policy));
    assert!(!by_run.stdout.is_empty());
    assert_eq!(
        String::from_utf8_lossy(&by_run.stdout),
        String::from_utf8_lossy(&by_policy.stdout)
    );

    // --checkpoint: the previous checkpoint's policy, which acts as that checkpoint does.
    let prev = base.join("prev.safetensors");
    let out = run_ok(
        vts()
            .args(["export", "--run"])
            .arg(&dir)
            .arg("--checkpoint")
            .arg(dir.join("checkpoint.prev.ckpt"))
            .arg("--out")
            .arg(&prev),
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("of step 400"));
    let small = ["eval", "--tasks", "20", "--seed", "3", "--out"];
    run_ok(
        vts()
            .args(small)
            .arg(base.join("a.csv"))
            .arg("--run")
            .arg(&dir)
            .arg("--checkpoint")
            .arg(dir.join("checkpoint.prev.ckpt")),
    );
    run_ok(
        vts()
            .args(small)
            .arg(base.join("b.csv"))
            .arg("--policy")
            .arg(&prev),
    );
    let read = |name: &str| std::fs::read_to_string(base.join(name)).unwrap();
    assert_eq!(read("a.csv"), read("b.csv"));

    // Bad input: exit code 2, naming the flag and the problem.
    let bytes = std::fs::read(&policy).unwrap();
    std::fs::write(base.join("cut.safetensors"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(base.join("text.safetensors"), "not a policy at all").unwrap();
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0x40;
    std::fs::write(base.join("flipped.safetensors"), &flipped).unwrap();
    let policy_arg = |name: &str| base.join(name).display().to_string();
    for (args, words) in [
        (
            vec![
                "eval".into(),
                "--policy".into(),
                policy_arg("cut.safetensors"),
            ],
            vec!["--policy", "truncated"],
        ),
        (
            vec![
                "eval".into(),
                "--policy".into(),
                policy_arg("text.safetensors"),
            ],
            vec!["--policy", "not a safetensors file"],
        ),
        (
            vec![
                "eval".into(),
                "--policy".into(),
                policy_arg("flipped.safetensors"),
            ],
            vec!["--policy", "corrupted", "checksum"],
        ),
        (
            vec![
                "eval".into(),
                "--policy".into(),
                policy_arg("missing.safetensors"),
            ],
            vec!["--policy", "missing.safetensors"],
        ),
        (
            vec![
                "eval".into(),
                "--policy".into(),
                policy_arg("prev.safetensors"),
                "--run".into(),
                ".".into(),
            ],
            vec!["--policy", "--run"],
        ),
        (vec!["eval".into()], vec!["--run"]),
        (
            vec!["export".into(), "--run".into(), policy_arg("nowhere")],
            vec!["--run", "no checkpoint"],
        ),
        (
            vec![
                "export".into(),
                "--run".into(),
                dir.display().to_string(),
                "--out".into(),
                policy_arg("no/such/dir/p.safetensors"),
            ],
            vec!["--out", "no/such/dir"],
        ),
    ] {
        let out = vts().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(words.iter().all(|w| err.contains(w)), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn env_flags_change_the_environment_eval_and_rollout_run_in_and_name_bad_keys() {
    let base = scratch("eval-env");
    let dir = base.join("run");
    run_ok(&mut tiny_train("seac", 400, 2, &dir));
    run_ok(vts().args(["export", "--run"]).arg(&dir));
    let eval = ["eval", "--tasks", "12", "--seed", "4"];
    // The run's own environment first: a policy of 400 steps runs far past 2 actions.
    run_ok(vts().args(eval).arg("--run").arg(&dir));
    let own = std::fs::read_to_string(dir.join("eval.csv")).unwrap();
    let actions = |csv: &str| -> Vec<f64> {
        csv.lines()
            .skip(1)
            .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
            .collect()
    };
    assert!(actions(&own).iter().any(|&a| a > 2.0), "{own}");
    // Episodes of at most 2 decisions, from the checkpoint and from the policy file alike.
    // max_steps second, so that a flag after the first counts too.
    let changed = [
        "--env",
        "collision=endpoint",
        "--env",
        "max_steps=2",
        "--out",
    ];
    let out = run_ok(
        vts()
            .args(eval)
            .args(changed)
            .arg(base.join("run.csv"))
            .arg("--run")
            .arg(&dir),
    );
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("changed by --env collision=endpoint --env max_steps=2"),
        "{said}"
    );
    run_ok(
        vts()
            .args(eval)
            .args(changed)
            .arg(base.join("policy.csv"))
            .arg("--policy")
            .arg(dir.join("policy.safetensors")),
    );
    let by_run = std::fs::read_to_string(base.join("run.csv")).unwrap();
    let by_policy = std::fs::read_to_string(base.join("policy.csv")).unwrap();
    assert_eq!(by_run, by_policy);
    let short = actions(&by_run);
    assert_eq!(short.len(), 12);
    assert!(short.iter().all(|&a| (1.0..=2.0).contains(&a)), "{by_run}");
    // The run's own evaluation is left as it was.
    assert_eq!(std::fs::read_to_string(dir.join("eval.csv")).unwrap(), own);

    let (run, x) = (
        dir.display().to_string(),
        base.join("x.csv").display().to_string(),
    );
    for (args, words) in [
        (
            vec!["--env", "nope=1", "--out", &x, "--run", &run],
            vec![
                "--env nope=1",
                "unknown key `env.nope`",
                "collision",
                "max_steps",
            ],
        ),
        (
            vec!["--env", "max_steps=0", "--out", &x, "--run", &run],
            vec!["--env max_steps=0", "env.max_steps"],
        ),
        (
            vec!["--env", "collision", "--out", &x, "--run", &run],
            vec!["--env collision", "key=value"],
        ),
        (
            vec!["--env", "=1", "--out", &x, "--run", &run],
            vec!["--env =1", "[env]", "collision", "max_steps"],
        ),
        // The run's tasks in a world too small for them: which task, and why.
        (
            vec!["--env", "world_half_extent=0.1", "--out", &x, "--run", &run],
            vec![
                "--env world_half_extent=0.1",
                "task 0 of the run's evaluation set",
            ],
        ),
        (
            vec!["--env", "collision=endpoint", "--run", &run],
            vec!["--out"],
        ),
    ] {
        let out = vts().arg("eval").args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(words.iter().all(|w| err.contains(w)), "{args:?}: {err}");
        assert!(!base.join("x.csv").exists(), "{args:?}");
    }

    // `vts rollout --env`. From (-0.9, -0.9), touching the goal at (0.9, 0.9) or the obstacle at
    // (0.9, -0.9) needs 1.75 m along an axis (1.8 m less the 0.05 m contact radius), and one
    // action from rest, a constant acceleration held at most t_max = 1 s to at most 2 m/s an
    // axis, covers at most 1 m (docs/env.md, step 5; docs/optimum.md, "The number of
    // actions"); a wall ends no episode. So in the run's environment every policy takes at least
    // two decisions here, and one line under `max_steps=1` is the flag's doing.
    let task = "--task=-0.9,-0.9,0.9,0.9,0.9,-0.9";
    let lines = |out: &std::process::Output| -> Vec<String> {
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(str::to_owned)
            .collect()
    };
    let own = run_ok(vts().args(["rollout", task, "--run"]).arg(&dir));
    assert!(lines(&own).len() >= 2, "{:?}", lines(&own));
    let one = ["--env", "max_steps=1"];
    let svg = base.join("one.svg");
    let by_run = run_ok(
        vts()
            .args(["rollout", task])
            .args(one)
            .arg("--run")
            .arg(&dir)
            .arg("--svg")
            .arg(&svg),
    );
    let said = String::from_utf8_lossy(&by_run.stderr);
    assert!(said.contains("changed by --env max_steps=1"), "{said}");
    // The figure says which environment it shows.
    let drawn = std::fs::read_to_string(&svg).unwrap();
    assert!(
        drawn.contains("policy of run, --env max_steps=1"),
        "{drawn}"
    );
    let by_run = lines(&by_run);
    assert_eq!(by_run.len(), 1, "{by_run:?}");
    assert!(by_run[0].contains("\"truncated\":true"), "{by_run:?}");
    // The first decision is the run's own: only the episode's length changed.
    assert_eq!(
        by_run[0],
        lines(&own)[0].replace("\"truncated\":false", "\"truncated\":true")
    );
    let by_policy = run_ok(
        vts()
            .args(["rollout", task])
            .args(one)
            .arg("--policy")
            .arg(dir.join("policy.safetensors")),
    );
    assert_eq!(lines(&by_policy), by_run);
    for (args, words) in [
        (
            vec!["--env", "nope=1", "--run", &run],
            vec!["--env nope=1", "unknown key `env.nope`", "collision"],
        ),
        (
            vec!["--env", "world_half_extent=0.5", "--run", &run],
            vec!["--task does not fit", "--env world_half_extent=0.5"],
        ),
        (
            vec!["--env", "max_steps=1", "--actions", &x],
            vec!["--env", "--actions"],
        ),
    ] {
        let out = vts().args(["rollout", task]).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(words.iter().all(|w| err.contains(w)), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_damaged_newest_checkpoint_resumes_from_the_previous_one_to_the_same_metrics() {
    let base = scratch("fallback");
    let dir = base.join("run");
    run_ok(&mut tiny_train("sac-20hz", 1200, 6, &dir));
    let straight = metrics_without_wall_time(&dir);
    let ckpt = dir.join("checkpoint.ckpt");
    assert!(
        dir.join("checkpoint.prev.ckpt").exists(),
        "step 800's checkpoint is kept"
    );
    let mut bytes = std::fs::read(&ckpt).unwrap();
    let n = bytes.len();
    bytes[n / 3] ^= 0x10;
    std::fs::write(&ckpt, bytes).unwrap();

    let out = run_ok(vts().args(["train", "--resume"]).arg(&dir));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("checksum")
            && err.contains("checkpoint.prev.ckpt")
            && err.contains("step 800"),
        "{err}"
    );
    assert!(
        dir.join("checkpoint.damaged.ckpt").exists(),
        "kept aside for a look"
    );
    assert_eq!(metrics_without_wall_time(&dir), straight);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_checkpoint_write_that_fails_midway_stops_the_run_and_loses_nothing() {
    let base = scratch("fullfs");
    let (straight, failing) = (base.join("straight"), base.join("failing"));
    run_ok(&mut tiny_train("moseac", 1200, 8, &straight));
    run_ok(&mut tiny_train("moseac", 400, 8, &failing));
    let good = std::fs::read(failing.join("checkpoint.ckpt")).unwrap();

    // The next checkpoint's temporary file is a device that is always full: the write fails
    // midway with ENOSPC, as on a full disk.
    let tmp = failing.join("checkpoint.tmp");
    std::os::unix::fs::symlink("/dev/full", &tmp).unwrap();
    let resume = || {
        let mut c = vts();
        c.args(["train", "--steps", "1200", "--resume"])
            .arg(&failing);
        c
    };
    let out = resume().output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("step 800")
            && err.contains("No space left")
            && err.contains("last good one is kept"),
        "{err}"
    );
    let status = std::fs::read_to_string(failing.join("status")).unwrap();
    assert!(status.starts_with("failed\n"), "{status}");
    assert_eq!(
        std::fs::read(failing.join("checkpoint.ckpt")).unwrap(),
        good
    );
    assert!(
        std::fs::symlink_metadata(&tmp).is_err(),
        "the partial file is removed"
    );
    let cfg = std::fs::read_to_string(failing.join("config.toml")).unwrap();
    assert!(
        cfg.contains("total_steps = 1200"),
        "--steps is written down:\n{cfg}"
    );

    run_ok(&mut resume());
    assert_eq!(
        metrics_without_wall_time(&failing),
        metrics_without_wall_time(&straight)
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn preset_published_writes_the_published_switches_and_set_still_wins() {
    let base = scratch("preset");
    let dir = base.join("run");
    run_ok(tiny_train("moseac", 400, 0, &dir).args([
        "--preset",
        "published",
        "--set",
        "reward.psi=0.01",
    ]));
    let cfg = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    for line in [
        "collision = \"endpoint\"",
        "actor_lr = 0.0002",
        "truncation = \"terminal\"",
        "warmup = \"published\"",
        "form = \"gain_on_penalty\"",
        "psi = 0.01",
        "padded = 50",
        "per_slots = 500",
    ] {
        assert!(cfg.contains(line), "{line} missing from\n{cfg}");
    }
    // The default preset is the paper's.
    let paper = base.join("paper");
    run_ok(&mut tiny_train("moseac", 1, 0, &paper));
    let cfg = std::fs::read_to_string(paper.join("config.toml")).unwrap();
    assert!(cfg.contains("collision = \"swept\"") && cfg.contains("form = \"definition1\""));

    let out = vts()
        .args(["train", "--algo", "moseac", "--preset", "code"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("paper") && err.contains("published"), "{err}");
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_corrupt_checkpoint_is_refused_with_a_clear_error() {
    let base = scratch("corrupt");
    let dir = base.join("run");
    run_ok(
        vts()
            .args(["train", "--algo", "sac-20hz", "--steps", "400", "--run-dir"])
            .arg(&dir)
            .args(TINY),
    );
    let ckpt = dir.join("checkpoint.ckpt");
    let mut bytes = std::fs::read(&ckpt).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 0xff;
    std::fs::write(&ckpt, bytes).unwrap();
    for args in [vec!["eval", "--run"], vec!["train", "--resume"]] {
        let out = vts().args(&args).arg(&dir).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("checksum") && err.contains("checkpoint.ckpt"),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn rollout_reads_actions_and_names_bad_lines() {
    let base = scratch("rollout");
    let actions = base.join("a.csv");
    std::fs::write(&actions, "duration,fx,fy\n0.5,100,100\n0.5,100,100\n").unwrap();
    let out = run_ok(
        vts()
            .args([
                "rollout",
                "--task",
                "-0.5,-0.5,0.5,0.5,0.9,-0.9",
                "--actions",
            ])
            .arg(&actions),
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    for key in [
        "step",
        "x",
        "y",
        "vx",
        "vy",
        "task_reward",
        "elapsed",
        "event",
        "terminated",
        "truncated",
    ] {
        assert!(lines[0].get(key).is_some(), "missing {key}");
    }
    assert!(
        lines[1]["x"].as_f64().unwrap() > lines[0]["x"].as_f64().unwrap(),
        "pushed towards +x"
    );

    std::fs::write(&actions, "0.5,100,100\n0.2,NaN,3\n").unwrap();
    let out = vts()
        .args(["rollout", "--task", "0,0,0.5,0.5,-0.5,-0.5", "--actions"])
        .arg(&actions)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 2"));
    std::fs::write(&actions, "0.5,100\n").unwrap();
    let out = vts()
        .args(["rollout", "--task", "0,0,0.5,0.5,-0.5,-0.5", "--actions"])
        .arg(&actions)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 1"));
    let out = vts()
        .args(["rollout", "--task", "0,0,0.5", "--actions"])
        .arg(&actions)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = vts()
        .args(["rollout", "--task", "0,0,0.5,0.5,-0.5,-0.5", "--actions"])
        .arg(base.join("missing.csv"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.csv"));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_step_log_has_one_row_per_decision_and_a_bad_path_is_refused_first() {
    let base = scratch("steplog");
    let (dir, log) = (base.join("run"), base.join("steps.csv"));
    // SEAC's reward has no alpha_m; 60 warm-up decisions of at most 20 per episode.
    let mut cmd = vts();
    cmd.args([
        "train",
        "--algo",
        "seac",
        "--steps",
        "60",
        "--seed",
        "2",
        "--run-dir",
    ])
    .arg(&dir)
    .args(TINY)
    .args(["--set", "env.max_steps=20", "--step-log"])
    .arg(&log);
    run_ok(&mut cmd);
    let text = std::fs::read_to_string(&log).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 17);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 60);
    let mut episode = 0;
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), 17, "{row:?}");
        assert_eq!(row[0], (i + 1).to_string());
        let e: u64 = row[1].parse().unwrap();
        assert!(e == episode || e == episode + 1, "{row:?}");
        episode = e;
        let duration: f64 = row[8].parse().unwrap();
        assert!((0.01..=1.0).contains(&duration), "{row:?}");
        assert!(row[9].parse::<f64>().unwrap().abs() <= 100.0, "{row:?}");
        assert_eq!((row[15], row[16]), ("", ""), "no alpha_m for SEAC");
    }
    assert!(episode >= 2, "episodes of at most 20 decisions ended");

    let bad = base.join("no-such-folder").join("steps.csv");
    let other = base.join("other");
    let out = vts()
        .args(["train", "--algo", "moseac", "--steps", "10", "--run-dir"])
        .arg(&other)
        .arg("--step-log")
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--step-log"));
    assert!(!other.exists(), "nothing is made when the log cannot be");
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_resume_under_other_arithmetic_says_so_and_one_under_the_same_does_not() {
    let base = scratch("arithmetic");
    let dir = base.join("run");
    run_ok(&mut tiny_train("moseac", 400, 3, &dir));
    let resume = |steps: u64| {
        let mut c = vts();
        c.args(["train", "--steps", &steps.to_string(), "--resume"])
            .arg(&dir);
        run_ok(&mut c)
    };
    let said = |out: &std::process::Output| {
        String::from_utf8_lossy(&out.stderr).contains("written under other arithmetic")
    };
    assert!(!said(&resume(800)), "the same machine and build");
    // As if written on another machine: its record names another rule for the products.
    let ckpt = dir.join("checkpoint.ckpt");
    let loaded = sac::load_checkpoint(&ckpt).unwrap();
    let mut extra = loaded.extra.clone();
    extra["arithmetic"]["products"] = "MKL's sgemm on a machine far away".into();
    sac::save_checkpoint(&ckpt, &loaded.agent, &loaded.buffer, &extra).unwrap();
    let out = resume(1200);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        said(&out) && err.contains("MKL's sgemm on a machine far away"),
        "{err}"
    );
    let status = std::fs::read_to_string(dir.join("status")).unwrap();
    assert!(status.starts_with("finished"), "it trains on: {status}");
    let _ = std::fs::remove_dir_all(&base);
}

/// A shipped policy file copied into `dir`, for the tests that need one and no training.
fn shipped_policy(dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let to = dir.join("moseac.safetensors");
    std::fs::copy(
        root.join("docs/results/paper-budget/policies/moseac.safetensors"),
        &to,
    )
    .unwrap();
    to
}

/// Runs `vts` with `args`, expecting exit 2 and a message holding every one of `says`, once.
fn refused(args: &[&str], says: &[&str]) -> String {
    let out = vts().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}\nstderr: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for s in says {
        assert!(err.contains(s), "{args:?} should say {s:?}: {err}");
    }
    assert_eq!(err.matches("error:").count(), 1, "said once: {err}");
    err
}

#[test]
fn sizes_past_their_limits_exit_2_naming_the_key_value_and_limit_before_any_work() {
    let dir = scratch("limits");
    let policy = shipped_policy(&dir);
    let p = policy.to_str().unwrap();
    let run = dir.join("run");
    let r = run.to_str().unwrap();
    refused(
        &["eval", "--policy", p, "--tasks", "1000000000000"],
        &["--tasks", "1000000000000", "1..=100000"],
    );
    refused(
        &["eval", "--policy", p, "--tasks", "9223372036854775807"],
        &["--tasks", "1..=100000"],
    );
    refused(
        &["eval", "--policy", p, "--seed", "18446744073709551615"],
        &["--seed", "18446744073709551615", "9223372036854775807"],
    );
    fn train<'a>(r: &'a str, set: &'a str) -> [&'a str; 7] {
        ["train", "--algo", "moseac", "--run-dir", r, "--set", set]
    }
    refused(
        &[
            "train",
            "--algo",
            "moseac",
            "--run-dir",
            r,
            "--seed",
            "18446744073709551615",
        ],
        &["--seed", "9223372036854775807"],
    );
    refused(
        &train(r, "train.eval_episodes=9223372036854775807"),
        &["train.eval_episodes", "9223372036854775807", "100000"],
    );
    refused(
        &train(r, "env.world_half_extent=1e308"),
        &["env.world_half_extent must be > 0 metres and <= 1000000, got 1e308"],
    );
    refused(&train(r, "env.t_max=1e308"), &["env.t_max", "got 1e308"]);
    refused(
        &train(r, "sac.hidden=[100000000]"),
        &["sac.hidden", "[100000000]", "4096"],
    );
    let err = refused(
        &train(r, "sac.buffer_capacity=18446744073709551615"),
        &[
            "sac.buffer_capacity",
            "18446744073709551615",
            "9223372036854775807",
        ],
    );
    assert!(!err.contains("invalid type: string"), "{err}");
    refused(
        &train(r, "sac.buffer_capacity=1000000000000"),
        &["sac.buffer_capacity", "10000000"],
    );
    // Refused before the run directory exists: no status says "running".
    assert!(
        !run.exists(),
        "a refused configuration made {}",
        run.display()
    );
    // The policy file's environment and the rollout's and evaluation's --env are checked alike.
    refused(
        &[
            "rollout",
            "--policy",
            p,
            "--task",
            "0,0,0.5,0.5,-0.5,0.5",
            "--env",
            "world_half_extent=9e307",
        ],
        &["env.world_half_extent", "9e307", "1000000"],
    );
    refused(
        &[
            "eval",
            "--policy",
            p,
            "--tasks",
            "3",
            "--env",
            "world_half_extent=9e307",
            "--out",
            dir.join("o.csv").to_str().unwrap(),
        ],
        &["env.world_half_extent", "9e307"],
    );
    // A device without end is not read to its end.
    refused(&["eval", "--policy", "/dev/zero"], &["--policy"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn outputs_that_would_replace_an_input_are_refused_and_devices_written_in_place() {
    let dir = scratch("outputs");
    let policy = shipped_policy(&dir);
    let p = policy.to_str().unwrap();
    let before = std::fs::read(&policy).unwrap();
    // A run directory's own files: refused before its checkpoint is even read.
    let run = dir.join("run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("config.toml"), "algo = \"moseac\"\n").unwrap();
    std::fs::write(run.join("checkpoint.ckpt"), "a checkpoint").unwrap();
    std::fs::write(run.join("metrics.csv"), "step\n").unwrap();
    let r = run.to_str().unwrap();
    for own in ["checkpoint.ckpt", "lock", "config.toml", "status"] {
        let out = run.join(own);
        refused(
            &["export", "--run", r, "--out", out.to_str().unwrap()],
            &["--out", "the run's own"],
        );
    }
    refused(
        &[
            "eval",
            "--run",
            r,
            "--out",
            run.join("metrics.csv").to_str().unwrap(),
        ],
        &["--out", "the run's own metrics.csv"],
    );
    assert_eq!(
        std::fs::read(run.join("checkpoint.ckpt")).unwrap(),
        b"a checkpoint"
    );
    assert!(!run.join("lock").exists());
    // The input itself, and a directory.
    refused(&["eval", "--policy", p, "--out", p], &["is the input"]);
    refused(
        &["eval", "--policy", p, "--out", dir.to_str().unwrap()],
        &["is a directory"],
    );
    refused(
        &[
            "rollout",
            "--policy",
            p,
            "--task",
            "0,0,0.5,0.5,-0.5,0.5",
            "--svg",
            p,
        ],
        &["--svg", "is the input"],
    );
    assert_eq!(std::fs::read(&policy).unwrap(), before);
    // A device is written in place: /dev/null stays a device.
    run_ok(vts().args(["eval", "--policy", p, "--tasks", "2", "--out", "/dev/null"]));
    assert!(std::fs::metadata("/dev/null").is_ok_and(|m| !m.is_file()));
    // A full disk: exit 1, said, and nothing left behind.
    if Path::new("/dev/full").exists() {
        let out = vts()
            .args(["eval", "--policy", p, "--tasks", "2", "--out", "/dev/full"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains("/dev/full") && !err.contains("panicked"),
            "{err}"
        );
        assert!(std::fs::metadata("/dev/full").is_ok_and(|m| !m.is_file()));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rollout_ends_quietly_when_its_reader_goes_and_says_so_on_a_full_disk() {
    use std::io::Read;
    let dir = scratch("pipe");
    // A thousand steps standing still (no force, so no event ends the episode): far more
    // output than a pipe holds.
    let actions = dir.join("still.csv");
    std::fs::write(&actions, "0.01,0,0\n".repeat(1000)).unwrap();
    let a = actions.to_str().unwrap();
    let args = [
        "rollout",
        "--task",
        "0,0,0.5,0.5,-0.5,0.5",
        "--actions",
        a,
        "--max-steps",
        "100000",
    ];
    // The whole output is more than Linux's pipe buffer (64 KiB) holds, so the run below must
    // meet the closed pipe: it cannot have written everything before the reader went.
    let whole = run_ok(vts().args(args)).stdout.len();
    assert!(whole > 2 * 65_536, "{whole} bytes");
    let mut child = vts()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    // The read end is closed here, as `head -1` closes it.
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "quiet: {err}");
    if let Ok(full) = std::fs::File::create("/dev/full") {
        let out = vts().args(args).stdout(full).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains("writing standard output") && !err.contains("panicked"),
            "{err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn env_kind_pendulum_trains_resumes_and_evaluates_and_a_wrong_kind_or_key_exits_2() {
    let dir = scratch("pendulum");
    let run = dir.join("run");
    let train = |steps: &str| {
        let mut c = vts();
        c.args(["train", "--env-kind", "pendulum", "--algo", "moseac"])
            .args([
                "--steps",
                steps,
                "--eval-every",
                "150",
                "--tensorboard-every",
                "0",
            ])
            .arg("--run-dir")
            .arg(&run);
        c
    };
    run_ok(&mut train("150"));
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("kind = \"pendulum\""), "{config}");
    // The resume reads its environment from the run's config.toml.
    run_ok(vts().args(["train", "--resume"]).arg(&run).args([
        "--steps",
        "300",
        "--tensorboard-every",
        "0",
    ]));
    let metrics = metrics_without_wall_time(&run);
    assert_eq!(metrics.len(), 3, "{metrics:?}");
    let eval = dir.join("eval.csv");
    run_ok(
        vts()
            .args(["eval", "--tasks", "3", "--run"])
            .arg(&run)
            .arg("--out")
            .arg(&eval),
    );
    let rows: Vec<String> = std::fs::read_to_string(&eval)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect();
    assert_eq!(rows.len(), 4, "{rows:?}");
    // No goal and no hazard: success and crash are 0; at most 200 decisions in 10 s.
    for row in &rows[1..] {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!((f[1], f[2]), ("0", "0"), "{row}");
        let energy: u64 = f[3].parse().unwrap();
        assert!((1..=200).contains(&energy), "{row}");
        assert!(f[5].parse::<f64>().unwrap().is_finite(), "{row}");
    }
    // The exported policy acts as the checkpoint does, without libtorch: the same eval.csv.
    let policy = dir.join("policy.safetensors");
    run_ok(
        vts()
            .args(["export", "--run"])
            .arg(&run)
            .arg("--out")
            .arg(&policy),
    );
    let from_policy = dir.join("policy.eval.csv");
    run_ok(
        vts()
            .args(["eval", "--tasks", "3", "--policy"])
            .arg(&policy)
            .arg("--out")
            .arg(&from_policy),
    );
    assert_eq!(
        std::fs::read_to_string(&from_policy).unwrap(),
        std::fs::read_to_string(&eval).unwrap()
    );
    // A rollout from a start state, a line of JSON per decision: the same from the run and from
    // its policy file, cut at the 200 base steps of 10 s.
    let lines = |source: &str, path: &Path| {
        let out = run_ok(
            vts()
                .args(["rollout", "--task", "3.0,0.5", source])
                .arg(path),
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let from_run = lines("--run", &run);
    assert_eq!(from_run, lines("--policy", &policy));
    let decisions: Vec<serde_json::Value> = from_run
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!((1..=200).contains(&decisions.len()), "{from_run}");
    let elapsed: f64 = decisions
        .iter()
        .map(|d| d["elapsed"].as_f64().unwrap())
        .sum();
    assert!((elapsed - 10.0).abs() < 1e-9, "{elapsed}");
    assert_eq!(decisions.last().unwrap()["truncated"], true);
    let out = vts()
        .args(["rollout", "--task", "3.0,9.0", "--run"])
        .arg(&run)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--task 3.0,9.0: theta must be finite and thetadot in [-8, 8]"),
        "{err}"
    );
    for (args, named) in [
        (vec!["--env-kind", "cartpole"], "cartpole"),
        (
            vec!["--env-kind", "pendulum", "--set", "env.surface=ice"],
            "env.surface",
        ),
        (
            vec!["--env-kind", "pendulum", "--preset", "published"],
            "--preset",
        ),
    ] {
        let out = vts()
            .args(["train", "--algo", "moseac", "--steps", "10"])
            .args(&args)
            .arg("--run-dir")
            .arg(dir.join("refused"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(named), "{args:?}: {err}");
        assert!(!dir.join("refused").exists(), "{args:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

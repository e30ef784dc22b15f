//! The `vts` binary as a researcher uses it: train, kill, resume, evaluate, roll out, and the
//! errors for bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn vts() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vts"))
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

/// `vts train` of `algo` for `steps` steps from `seed` into `dir`, at the [`TINY`] size.
fn tiny_train(algo: &str, steps: u64, seed: u64, dir: &Path) -> Command {
    let mut c = vts();
    c.args(["train", "--algo", algo, "--steps", &steps.to_string()])
        .args(["--seed", &seed.to_string(), "--run-dir"])
        .arg(dir)
        .args(TINY);
    c
}

/// Starts `cmd` (a `vts train` into `dir`) and returns once its `metrics.csv` has `rows` lines,
/// or after two minutes.
fn spawn_until_rows(cmd: &mut Command, dir: &Path, rows: usize) -> std::process::Child {
    let child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while std::fs::read_to_string(dir.join("metrics.csv")).map_or(0, |t| t.lines().count()) < rows
        && start.elapsed() < Duration::from_secs(120)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    child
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

    // Kill it once it has checkpointed at least once and is still short of the end.
    let mut child = spawn_until_rows(&mut train(&killed), &killed, 5);
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let status = std::fs::read_to_string(killed.join("status")).unwrap();
    assert!(killed.join("checkpoint.ckpt").exists());
    assert_eq!(
        status.trim(),
        "running",
        "the kill must land mid-run for this test to mean anything"
    );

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

    // Interrupt it once it is training (the handler is installed) and short of the end.
    let mut child = spawn_until_rows(&mut train(&stopped), &stopped, 3);
    // The shell's built-in kill: a minimal system may lack the kill binary.
    let sent = Command::new("sh")
        .args(["-c", &format!("kill -INT {}", child.id())])
        .status()
        .unwrap();
    assert!(sent.success());
    let exit = child.wait().unwrap();
    assert!(exit.success(), "Ctrl-C is a clean stop: {exit:?}");
    let status = std::fs::read_to_string(stopped.join("status")).unwrap();
    assert!(
        status.starts_with("stopped\ncontinue with: vts train --resume"),
        "{status}"
    );
    assert!(
        metrics_without_wall_time(&stopped).len() < metrics_without_wall_time(&straight).len(),
        "the interrupt must land mid-run for this test to mean anything"
    );

    run_ok(vts().args(["train", "--resume"]).arg(&stopped));
    assert_eq!(
        metrics_without_wall_time(&straight),
        metrics_without_wall_time(&stopped)
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn two_threads_split_the_batch_and_agree_with_one() {
    let base = scratch("threads");
    let train = |dir: &Path, threads: &str| {
        run_ok(tiny_train("moseac", 800, 4, dir).args(["--threads", threads]));
        metrics_without_wall_time(dir)
    };
    let (two, one) = (train(&base.join("two"), "2"), train(&base.join("one"), "1"));
    assert_eq!(two.len(), 5, "header and 4 evaluations");
    // The split sums the gradients in another grouping: not the same bits (so the second
    // thread really ran), but the same learning to float rounding.
    assert_ne!(two, one);
    let losses = |row: &str| -> Vec<f64> {
        row.rsplit(',')
            .take(2)
            .filter_map(|v| v.parse().ok())
            .collect()
    };
    for (a, b) in two.iter().zip(&one).skip(1) {
        for (x, y) in losses(a).iter().zip(losses(b)) {
            assert!((x - y).abs() <= 1e-4 * y.abs(), "{a} against {b}");
        }
    }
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

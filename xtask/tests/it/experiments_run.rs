//! `cargo xtask experiments` end to end against a fake `vts` (a bash script that writes the
//! files the real one writes, instantly): the arguments it passes, the report it writes, and
//! that a rerun skips finished runs, resumes interrupted ones, and survives a failed one.
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The fake `vts`: `train` writes config.toml, metrics.csv (a row per 1000 steps), a checkpoint
/// and the status; `train --resume` continues from the last row; `eval` writes one row per task,
/// MOSEAC lower in energy and time (with `--policy FILE`, the algorithm is FILE's stem); `config` refuses the key `no.such`; `rollout` writes an
/// empty SVG. `FAKE_VTS_FAIL=<algo>` makes
/// training of that algorithm fail.
const FAKE_VTS: &str = r#"#!/usr/bin/env bash
set -eu
cmd="$1"; shift
echo "fake-vts $cmd $*"
get() { sed -n "s/^$1 = \"\{0,1\}\([^\"]*\)\"\{0,1\}$/\1/p" "$2/config.toml"; }
case "$cmd" in
train)
  algo=""; seed=0; steps=0; dir=""; resume=""
  while [ $# -gt 0 ]; do
    case "$1" in
      --algo) algo="$2"; shift 2;;
      --seed) seed="$2"; shift 2;;
      --steps) steps="$2"; shift 2;;
      --run-dir) dir="$2"; shift 2;;
      --resume) resume=1; dir="$2"; shift 2;;
      *) shift;;
    esac
  done
  if [ -n "$resume" ]; then
    algo=$(get algo "$dir"); seed=$(get seed "$dir"); steps=$(get total_steps "$dir")
  else
    mkdir -p "$dir"
    printf 'algo = "%s"\nseed = %s\ntotal_steps = %s\n\n[sac]\nhidden = [256, 256]\n' "$algo" "$seed" "$steps" > "$dir/config.toml"
    echo "step,wall_time_s,avg_return,avg_task_return,avg_energy,avg_time_s,success_rate,crash_rate,alpha_m,alpha_eps,temperature,critic_loss,actor_loss" > "$dir/metrics.csv"
  fi
  echo running > "$dir/status"
  if [ "${FAKE_VTS_FAIL:-}" = "$algo" ]; then
    printf 'failed\nfake failure of %s\n' "$algo" > "$dir/status"
    echo "error: fake failure" >&2
    exit 1
  fi
  last=$(tail -n 1 "$dir/metrics.csv" | cut -d, -f1)
  case "$last" in step) last=-1000;; esac
  s=$((last + 1000))
  while [ "$s" -le "$steps" ]; do
    if [ "$algo" = moseac ]; then alpha="1.0,0.0$((s % 7 + 1))"; else alpha=","; fi
    echo "$s,$((s / 1000)).5,$((s / 100 - 50)),$((s / 100 - 40)),$((20 - s / 1000)),1.5,0.5,0.1,$alpha,0.2,0.5,-1.0" >> "$dir/metrics.csv"
    s=$((s + 1000))
  done
  touch "$dir/checkpoint.ckpt"
  echo finished > "$dir/status"
  ;;
eval)
  dir=""; tasks=300; seed=0; out=""; policy=""
  while [ $# -gt 0 ]; do
    case "$1" in
      --run) dir="$2"; shift 2;;
      --policy) policy="$2"; shift 2;;
      --tasks) tasks="$2"; shift 2;;
      --seed) seed="$2"; shift 2;;
      --out) out="$2"; shift 2;;
      *) shift;;
    esac
  done
  if [ -n "$policy" ]; then algo=$(basename "$policy" .safetensors); else algo=$(get algo "$dir"); fi
  off=0; [ "$algo" = moseac ] || off=1
  awk -v n="$tasks" -v seed="$seed" -v off="$off" -v salt="${#algo}" 'BEGIN {
    print "task_id,success,crash,energy,time_s,return,task_return"
    for (i = 0; i < n; i++) {
      u = ((i * 7919 + seed) % 1000) / 1000; v = ((i * 104729 + salt * 31337) % 997) / 997
      e = int(2 + 3 * u + off * 0.6 + 0.5 * v); t = 0.8 + 0.3 * u + off * 0.05 + 0.02 * v
      printf "%d,1,0,%d,%.4f,%.3f,45\n", i, e, t, 45 - e
    }
  }' > "$out"
  ;;
config)
  for a in "$@"; do
    case "$a" in no.such=*) echo "error: --set no.such: no such key" >&2; exit 2;; esac
  done
  echo 'algo = "fake"'
  ;;
rollout)
  svg=""
  while [ $# -gt 0 ]; do
    case "$1" in --svg) svg="$2"; shift 2;; *) shift;; esac
  done
  echo '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"></svg>' > "$svg"
  echo '{"step":0}'
  ;;
*) echo "unknown command $cmd" >&2; exit 2;;
esac
"#;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xtask-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Writes the fake `vts` into `dir` and returns its path.
fn fake_vts(dir: &Path) -> PathBuf {
    use std::os::unix::fs::PermissionsExt as _;
    let path = dir.join("vts");
    std::fs::write(&path, FAKE_VTS).unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
    path
}

fn experiments(out: &Path, vts: &Path, algos: &str, fail: Option<&str>) -> Output {
    experiments_with(out, vts, algos, fail, &[])
}

fn experiments_with(
    out: &Path,
    vts: &Path,
    algos: &str,
    fail: Option<&str>,
    extra: &[&str],
) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_xtask"));
    cmd.args(["experiments", "--algos", algos, "--jobs", "2", "--out"])
        .arg(out)
        .arg("--vts")
        .arg(vts)
        .args(extra)
        // The repository's own shipped policies are not this test's subject.
        .args(if extra.iter().any(|a| a.ends_with("shipped")) {
            &[][..]
        } else {
            &["--no-shipped"][..]
        })
        .env_remove("FAKE_VTS_FAIL");
    if let Some(a) = fail {
        cmd.env("FAKE_VTS_FAIL", a);
    }
    cmd.output().expect("the xtask binary runs")
}

/// Puts the optimum of the evaluation tasks every report here is about (the 300 tasks of seed
/// 2024 in the default environment, as the fake `vts` evaluates) into each of `folders` as its
/// `bounds.csv`, which the report reads instead of searching again: `cargo xtask bounds` runs
/// once per test process. The search itself is the subject of vts-optimum's tests, and the
/// report's own search of experiments_report's.
fn with_bounds(folders: &[PathBuf]) {
    static BOUNDS: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    let file = BOUNDS.get_or_init(|| {
        let path = temp_dir("experiments-bounds").join("bounds.csv");
        let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
            .args(["bounds", "--out"])
            .arg(&path)
            .output()
            .expect("the xtask binary runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        path
    });
    for folder in folders {
        std::fs::create_dir_all(folder).unwrap();
        std::fs::copy(file, folder.join("bounds.csv")).unwrap();
    }
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn quick_matrix_trains_evaluates_reports_and_reruns_idempotently() {
    let root = temp_dir("experiments-run");
    let vts = fake_vts(&root);
    let out = root.join("results");
    with_bounds(std::slice::from_ref(&out));

    let o = experiments(&out, &vts, "moseac,seac", None);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "stderr: {stderr}");
    // Every value the profile sets is printed.
    for needle in [
        "profile quick",
        "12000",
        "train.learning_starts",
        "2500",
        "2024",
    ] {
        assert!(stderr.contains(needle), "{needle:?} not printed:\n{stderr}");
    }
    let log = read(&out.join("runs/moseac__seed0/stdout.log"));
    for needle in [
        "fake-vts train --algo moseac --seed 0 --steps 12000 --run-dir",
        "--threads 1",
        "--set train.learning_starts=2500",
        "--set train.eval_every=1000",
        "fake-vts eval --run",
        "--tasks 300 --seed 2024",
    ] {
        assert!(log.contains(needle), "{needle:?} not in stdout.log:\n{log}");
    }
    for run in ["moseac__seed0", "seac__seed0"] {
        assert!(out.join("runs").join(run).join("eval.csv").exists());
        assert!(!out.join("runs").join(run).join("eval.partial.csv").exists());
    }
    let report = read(&out.join("report.md"));
    assert!(report.contains("| profile | `quick` |"), "{report}");
    assert!(report.contains("`--set train.learning_starts`"), "{report}");
    assert!(report.contains("This run supports both"), "{report}");
    assert!(out.join("figures/trajectory_moseac.svg").exists());
    assert!(out.join("figures/trajectory_seac.svg").exists());
    assert!(!report.contains("trajectory not drawn"), "{report}");
    let manifest = read(&out.join("experiments.json"));
    assert!(manifest.contains("\"wall_time_s\""), "{manifest}");

    // A rerun skips both runs: no new train or eval.
    let o = experiments(&out, &vts, "moseac,seac", None);
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(read(&out.join("runs/moseac__seed0/stdout.log")), log);

    // An interrupted run is resumed; a finished run without eval.csv is only evaluated.
    let seac = out.join("runs/seac__seed0");
    std::fs::write(seac.join("status"), "running\n").unwrap();
    let metrics = read(&seac.join("metrics.csv"));
    let cut: Vec<&str> = metrics.lines().take(6).collect();
    std::fs::write(seac.join("metrics.csv"), cut.join("\n") + "\n").unwrap();
    std::fs::remove_file(seac.join("eval.csv")).unwrap();
    std::fs::remove_file(out.join("runs/moseac__seed0/eval.csv")).unwrap();
    let o = experiments(&out, &vts, "moseac,seac", None);
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let seac_log = read(&seac.join("stdout.log"));
    assert!(seac_log.contains("fake-vts train --resume"), "{seac_log}");
    assert_eq!(read(&seac.join("metrics.csv")).lines().count(), 14);
    let moseac_log = read(&out.join("runs/moseac__seed0/stdout.log"));
    assert_eq!(
        moseac_log.matches("fake-vts train").count(),
        1,
        "{moseac_log}"
    );
    assert_eq!(
        moseac_log.matches("fake-vts eval").count(),
        2,
        "{moseac_log}"
    );

    // A failed run is reported, the others finish, the report is written, the exit is non-zero.
    let o = experiments(&out, &vts, "moseac,seac,ctco", Some("ctco"));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a failed run must fail the matrix");
    assert!(
        stderr.contains("1 of 3 run(s) failed") && stderr.contains("ctco__seed0"),
        "{stderr}"
    );
    let report = read(&out.join("report.md"));
    assert!(report.contains("failed: fake failure of ctco"), "{report}");
    assert!(report.contains("This run supports both"), "{report}");
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn a_sweep_runs_every_point_reports_its_sensitivity_and_refuses_a_bad_key_before_any_run() {
    let root = temp_dir("experiments-sweep");
    let vts = fake_vts(&root);
    let out = root.join("results");
    with_bounds(&[
        out.clone(),
        out.join("sweep/reward.psi=1e-3"),
        out.join("sweep/reward.psi=1e-2"),
    ]);
    let sweep = ["--seeds", "2", "--sweep", "reward.psi=1e-3,1e-2"];

    let o = experiments_with(&out, &vts, "moseac,seac", None, &sweep);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "stderr: {stderr}");
    assert!(stderr.contains("x 2 sweep point(s) = 8 run(s)"), "{stderr}");
    for (psi, algo, seed) in [("1e-3", "moseac", 0), ("1e-2", "seac", 1)] {
        let run = out.join(format!("sweep/reward.psi={psi}/runs/{algo}__seed{seed}"));
        let log = read(&run.join("stdout.log"));
        // The point's value comes after the profile's own --set values.
        let profile_at = log.find("--set train.eval_every=1000").expect(&log);
        let point_at = log.find(&format!("--set reward.psi={psi}")).expect(&log);
        assert!(profile_at < point_at, "{log}");
        assert!(run.join("eval.csv").exists(), "{}", run.display());
        assert!(
            out.join(format!("sweep/reward.psi={psi}/report.md"))
                .exists(),
            "{psi}: the point's own report"
        );
    }
    let report = read(&out.join("report.md"));
    assert!(report.contains("## Sensitivity to reward.psi"), "{report}");
    assert!(
        report.contains("| reward.psi=1e-2 | seac | 2 | 100.0% [100.0%, 100.0%] |"),
        "{report}"
    );
    for stem in ["sweep_success", "sweep_energy", "sweep_time"] {
        assert!(out.join(format!("figures/{stem}.png")).exists(), "{stem}");
    }
    let summary = read(&out.join("summary.json"));
    assert!(
        summary.contains("\"point\": \"reward.psi=1e-3\""),
        "{summary}"
    );

    // A rerun skips every finished run of every point.
    let log = read(&out.join("sweep/reward.psi=1e-2/runs/moseac__seed1/stdout.log"));
    let o = experiments_with(&out, &vts, "moseac,seac", None, &sweep);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        read(&out.join("sweep/reward.psi=1e-2/runs/moseac__seed1/stdout.log")),
        log
    );

    // A key `vts config` refuses stops the sweep before anything runs.
    let bad = root.join("bad");
    let o = experiments_with(&bad, &vts, "moseac", None, &["--sweep", "no.such=1,2"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        stderr.contains("--sweep: the point no.such=1 is not a valid moseac configuration")
            && stderr.contains("no such key"),
        "{stderr}"
    );
    assert!(!bad.join("sweep/no.such=1/runs/moseac__seed0").exists());

    // --emit slurm writes one array task per point and seed.
    let emitted = root.join("emitted");
    let o = experiments_with(
        &emitted,
        &vts,
        "moseac",
        None,
        &["--emit", "slurm", "--sweep", "reward.psi=1e-3,1e-2"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = read(&emitted.join("slurm.sh"));
    assert!(script.contains("--array=0-1"), "{script}");
    assert!(
        script.contains("reward.psi=1e-3") && script.contains("reward.psi=1e-2"),
        "{script}"
    );
    std::fs::remove_dir_all(&root).ok();
}

/// A valid policy file of `algo` at `env_step` (a tiny network: what is read of it here is its
/// metadata; the fake `vts` evaluates it by its name).
fn write_policy(path: &Path, algo: &str, env_step: u64) {
    use vts_policy::{ActionMapping, Dense, PolicyFile, PolicyInfo};
    let dense = |inputs: usize, outputs: usize| Dense {
        inputs,
        outputs,
        weight: vec![0.01; inputs * outputs],
        bias: vec![0.0; outputs],
    };
    PolicyFile {
        hidden: vec![dense(11, 4)],
        mean: dense(4, 3),
        obs_divisor: vec![1.0; 11],
        mapping: ActionMapping::Variable {
            t_min: 0.01,
            t_max: 1.0,
            max_force: 6.0,
        },
        info: PolicyInfo {
            algorithm: algo.to_owned(),
            env_step,
            config_toml: format!("algo = \"{algo}\"\nseed = 0\n"),
            commit: Some("abc1234".into()),
            reward_state: None,
        },
    }
    .write(path)
    .unwrap();
}

/// `cargo xtask report OUT`, which must succeed, and the `report.md` it wrote.
fn xtask_report(out: &Path) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .arg("report")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    read(&out.join("report.md"))
}

#[test]
fn the_main_job_opens_with_the_shipped_policies_and_says_loudly_when_they_do_not_reproduce() {
    let root = temp_dir("experiments-shipped");
    let vts = fake_vts(&root);
    let shipped = root.join("policies");
    std::fs::create_dir_all(&shipped).unwrap();
    for (algo, step) in [("moseac", 3_000_000), ("seac", 2_000_000)] {
        let file = shipped.join(format!("{algo}.safetensors"));
        write_policy(&file, algo, step);
        // The committed evaluation is what `vts eval --policy` wrote when the file shipped.
        let ok = Command::new(&vts)
            .args(["eval", "--policy"])
            .arg(&file)
            .args(["--tasks", "300", "--seed", "2024", "--out"])
            .arg(shipped.join(format!("{algo}.eval.csv")))
            .status()
            .unwrap();
        assert!(ok.success());
    }
    let out = root.join("results");
    with_bounds(std::slice::from_ref(&out));
    let with = ["--shipped", shipped.to_str().unwrap()];

    let o = experiments_with(&out, &vts, "moseac,seac", None, &with);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "stderr: {stderr}");
    for needle in [
        "shipped policies: evaluating 2 file(s)",
        "MOSEAC at 3,000,000 steps, SEAC at 2,000,000 steps",
        "  MOSEAC: success 100.0%",
        "Over the 300 tasks both solved (the paper's basis), energy is MOSEAC",
        "the paper (3e6 steps): MOSEAC 3.120 actions and 0.905 s",
        "moseac.safetensors: reproduced, the same result as the committed evaluation on all 300 tasks.",
        "seac.safetensors: reproduced",
    ] {
        assert!(stderr.contains(needle), "{needle:?} not printed:\n{stderr}");
    }
    // The shipped step runs before any training: before the pool lists its runs.
    let (shipped_at, pool_at) = (
        stderr.find("shipped policies: evaluating").unwrap(),
        stderr.find("  moseac__seed0 ").expect(&stderr),
    );
    assert!(shipped_at < pool_at, "{stderr}");
    assert!(!stderr.contains("NOT reproduced"), "{stderr}");
    let report = read(&out.join("report.md"));
    let opening = report
        .find("## The paper's result, from the shipped policies")
        .expect(&report);
    assert!(
        opening < report.find("## This matrix's runs").expect(&report),
        "{report}"
    );
    assert!(opening < report.find("## What ran").unwrap(), "{report}");
    assert!(
        report.contains("- `moseac.safetensors`: reproduced"),
        "{report}"
    );
    assert!(
        report.contains("| | shipped, the 300 tasks both solved |"),
        "{report}"
    );

    // A committed evaluation that this machine does not reproduce, and a shipped file that is
    // not a policy, are said at once and in the report; the finished runs are not trained again.
    std::fs::write(shipped.join("broken.safetensors"), b"not a policy").unwrap();
    let committed = shipped.join("seac.eval.csv");
    let text = read(&committed);
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[5] = lines[5].replacen(",1,0,", ",0,0,", 1);
    std::fs::write(&committed, lines.join("\n") + "\n").unwrap();
    let o = experiments_with(&out, &vts, "moseac,seac", None, &with);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "stderr: {stderr}");
    assert!(
        stderr.contains("seac.safetensors: NOT REPRODUCED: 299 of the committed evaluation's 300 tasks came out the same; first difference: task 4: success 1")
            && stderr.contains("the shipped result was NOT reproduced on this machine:")
            && stderr.contains("warning:   1 file(s) could not be evaluated")
            && stderr.contains("warning:   1 evaluation(s) differ from the committed one"),
        "{stderr}"
    );
    assert!(
        stderr.contains("error: shipped policy ")
            && stderr.contains("broken.safetensors: NOT EVALUATED: "),
        "{stderr}"
    );
    let report = read(&out.join("report.md"));
    assert!(report.contains("> **Not reproduced.**"), "{report}");
    assert!(
        report.contains("- `broken.safetensors`: NOT EVALUATED: "),
        "{report}"
    );

    // `cargo xtask report` rebuilds the section from the results folder alone.
    std::fs::remove_file(out.join("report.md")).unwrap();
    assert!(xtask_report(&out).contains("> **Not reproduced.**"));

    // Whenever the step does not run, no record of an earlier one is left for the report: a
    // folder with no policies (said and skipped), --emit slurm, and --no-shipped, each right
    // after a run that evaluated shipped policies.
    let empty = root.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let none = ["--shipped", empty.to_str().unwrap()];
    let emit = ["--emit", "slurm"];
    for (skip, says) in [
        (&none[..], "shipped policies: none in "),
        (&emit[..], ""),
        (&["--no-shipped"][..], ""),
    ] {
        let o = experiments_with(&out, &vts, "moseac,seac", None, &with);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(out.join("shipped").join("shipped.json").exists());
        let o = experiments_with(&out, &vts, "moseac,seac", None, skip);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{skip:?}: {stderr}");
        assert!(stderr.contains(says), "{skip:?}: {stderr}");
        assert!(!out.join("shipped").exists(), "{skip:?} left shipped/");
        let report = xtask_report(&out);
        assert!(!report.contains("shipped policies"), "{skip:?}: {report}");
    }
    std::fs::remove_dir_all(&root).ok();
}

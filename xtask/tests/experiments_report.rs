//! `cargo xtask report DIR` on synthetic results, `--emit slurm`, and the errors for bad
//! choices: what a user sees, without libtorch or a real `vts`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// A fresh temporary folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xtask-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn xtask(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .output()
        .expect("the xtask binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A deterministic number in [0, 1) from two indices.
fn noise(i: u64, salt: u64) -> f64 {
    let mut z = i
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(salt.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Writes one finished, evaluated run in the layout `vts` leaves, with MOSEAC's per-task energy
/// and time lower than the others'.
fn write_run(runs: &Path, algo: &str, seed: u64, tasks: u64) {
    let dir = runs.join(format!("{algo}__seed{seed}"));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("config.toml"),
        format!(
            "algo = \"{algo}\"\nseed = {seed}\ntotal_steps = 5000\n\n[sac]\nhidden = [256, 256]\n\
             actor_lr = 3e-5\n\n[train]\nlearning_starts = 1000\n"
        ),
    )
    .unwrap();
    std::fs::write(dir.join("status"), "finished\n").unwrap();
    let mut m = String::from(
        "step,wall_time_s,avg_return,avg_task_return,avg_energy,avg_time_s,success_rate,\
         crash_rate,alpha_m,alpha_eps,temperature,critic_loss,actor_loss\n",
    );
    for k in 0..=5u64 {
        let step = k * 1000;
        let alpha = if algo == "moseac" {
            format!("{},{}", 1.0 + 0.1 * k as f64, 0.1 - 0.01 * k as f64)
        } else {
            ",".to_owned()
        };
        let loss = if k == 0 {
            ",".to_owned()
        } else {
            "0.5,-2.0".to_owned()
        };
        writeln!(
            m,
            "{step},{}.5,{},{},{},{},{},0.1,{alpha},0.2,{loss}",
            k * 10,
            -50.0 + 10.0 * k as f64 + seed as f64,
            -40.0 + 10.0 * k as f64,
            10.0 - k as f64,
            2.0 - 0.2 * k as f64,
            0.15 * k as f64
        )
        .unwrap();
    }
    std::fs::write(dir.join("metrics.csv"), m).unwrap();
    let offset = if algo == "moseac" { 0.0 } else { 0.4 };
    let salt = seed * 31 + algo.len() as u64;
    let mut e = String::from("task_id,success,crash,energy,time_s,return,task_return\n");
    for t in 0..tasks {
        let energy = (2.0 + 3.0 * noise(t, 0) + offset + 0.8 * noise(t, salt)).floor();
        let time = 0.8 + 0.3 * noise(t, 1) + 0.1 * offset + 0.05 * noise(t, salt + 7);
        writeln!(e, "{t},1,0,{energy},{time:.4},{:.3},45", 45.0 - energy).unwrap();
    }
    std::fs::write(dir.join("eval.csv"), e).unwrap();
}

#[test]
fn report_of_synthetic_runs_has_the_statistics_and_figures() {
    let dir = temp_dir("report");
    let runs = dir.join("runs");
    for seed in 0..2 {
        write_run(&runs, "moseac", seed, 300);
        write_run(&runs, "seac", seed, 300);
    }
    write_run(&runs, "ctco", 0, 300);
    // An unfinished run is listed but left out of the figures and statistics.
    std::fs::create_dir_all(runs.join("sac-20hz__seed0")).unwrap();
    std::fs::write(
        runs.join("sac-20hz__seed0/status"),
        "failed\nout of memory\n",
    )
    .unwrap();

    let missing_vts = dir.join("no-such-vts");
    let out = xtask(&[
        "report",
        dir.to_str().unwrap(),
        "--vts",
        missing_vts.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));

    let report = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    for needle in [
        "## What ran",
        "## Hyperparameters",
        "`sac.hidden`",
        "[256, 256]",
        "Wilcoxon signed-rank test: MOSEAC - SEAC",
        "Shapiro-Wilk test of MOSEAC - SEAC",
        "Descriptive statistics",
        "per-task means over seeds",
        "| energy (actions per task) | paper | 3.120 (0.424) | 3.193 (0.451) | -1.823 | 0.020 |",
        "| time (s per task) | paper | 0.905 (0.125) | 0.935 (0.127) | -2.669 | 0.004 |",
        "This run supports both of the paper's claims",
        "Budget warning",
        "failed: out of memory",
        "trajectory not drawn",
        "![",
    ] {
        assert!(
            report.contains(needle),
            "report.md lacks {needle:?}:\n{report}"
        );
    }
    for stem in [
        "training_return",
        "training_energy",
        "alpha_schedule",
        "energy_raincloud",
        "time_raincloud",
    ] {
        for ext in ["svg", "png"] {
            let f = dir.join("figures").join(format!("{stem}.{ext}"));
            assert!(f.exists(), "{} was not drawn", f.display());
        }
    }

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["supports_paper_energy"], true);
    assert_eq!(summary["supports_paper_time"], true);
    let energy = &summary["moseac_vs_seac_energy"];
    assert_eq!(energy["tasks"], 300);
    assert!(energy["wilcoxon"]["p_less"].as_f64().unwrap() < 0.05);
    assert!(energy["wilcoxon"]["z"].as_f64().unwrap() < 0.0);
    assert_eq!(summary["evaluation"]["moseac"]["seeds"], 2);
    assert_eq!(summary["runs"].as_array().unwrap().len(), 6);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn report_without_seac_says_why_there_are_no_statistics() {
    let dir = temp_dir("report-no-seac");
    write_run(&dir.join("runs"), "moseac", 0, 50);
    let out = xtask(&["report", dir.to_str().unwrap(), "--vts", "/nonexistent/vts"]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("No statistics: no finished and evaluated run of SEAC"),
        "{report}"
    );
    assert!(
        report.contains("cannot test the paper's claims"),
        "{report}"
    );
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["supports_paper_energy"], Value::Null);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn report_with_identical_policies_says_the_statistics_are_undefined() {
    let dir = temp_dir("report-identical");
    let runs = dir.join("runs");
    write_run(&runs, "moseac", 0, 40);
    write_run(&runs, "seac", 0, 40);
    // SEAC's evaluation is MOSEAC's: every difference is zero.
    std::fs::copy(
        runs.join("moseac__seed0/eval.csv"),
        runs.join("seac__seed0/eval.csv"),
    )
    .unwrap();
    let out = xtask(&["report", dir.to_str().unwrap(), "--vts", "/nonexistent/vts"]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("No statistics: the statistics are undefined on 40 tasks"),
        "{report}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn emit_slurm_writes_one_array_task_per_run() {
    let dir = temp_dir("slurm");
    let out = xtask(&[
        "experiments",
        "--emit",
        "slurm",
        "--algos",
        "moseac,seac,ctco",
        "--seeds",
        "2",
        "--profile",
        "short",
        "--out",
        dir.to_str().unwrap(),
        "--vts",
        "/opt/vts/bin/vts",
    ]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("sbatch"), "{stdout}");
    assert!(stdout.contains("cargo xtask report"), "{stdout}");
    let script = std::fs::read_to_string(dir.join("slurm.sh")).expect("slurm.sh");
    assert!(script.contains("#SBATCH --array=0-5"), "{script}");
    let train_lines: Vec<&str> = script
        .lines()
        .filter(|l| l.trim_start().starts_with("'train --algo"))
        .collect();
    assert_eq!(train_lines.len(), 6, "{script}");
    for algo in ["moseac", "seac", "ctco"] {
        for seed in 0..2 {
            assert!(
                script.contains(&format!("{algo}__seed{seed}")),
                "{algo} seed {seed} missing:\n{script}"
            );
        }
    }
    assert!(script.contains("--steps 300000"), "{script}");
    assert!(script.contains("/opt/vts/bin/vts"), "{script}");
    assert!(script.contains("eval --run"), "{script}");
    // Nothing ran: no run folder was made.
    assert!(!dir.join("runs/moseac__seed0").exists());
    // The profile's values are printed at the start.
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("--steps") && stderr.contains("300000"),
        "{stderr}"
    );
    // The script is valid bash.
    if let Ok(o) = Command::new("bash")
        .arg("-n")
        .arg(dir.join("slurm.sh"))
        .output()
    {
        assert!(o.status.success(), "bash -n: {}", text(&o.stderr));
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_choices_name_the_valid_ones() {
    let out = xtask(&["experiments", "--profile", "huge"]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    for p in ["quick", "short", "paper"] {
        assert!(err.contains(p), "{err}");
    }
    let out = xtask(&["experiments", "--algos", "moseac,dqn"]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(err.contains("dqn"), "{err}");
    for a in ["moseac", "seac", "ctco", "sac-20hz", "sac-60hz"] {
        assert!(err.contains(a), "{err}");
    }
    let out = xtask(&["experiments", "--seeds", "0"]);
    assert!(!out.status.success());
}

//! `cargo xtask report DIR` on synthetic results, `--emit slurm`, and the errors for bad
//! choices: what a user sees, without libtorch or a real `vts`.

use std::collections::BTreeSet;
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

/// One evaluation row as the fixture wrote it.
#[derive(Debug, Clone, Copy)]
struct Row {
    task: u64,
    success: bool,
    energy: f64,
    time: f64,
}

/// The energy and time of a task that ran into the episode's time limit.
const TIMEOUT: (f64, f64) = (500.0, 25.0);

/// Writes one finished, evaluated run in the layout `vts` leaves, with MOSEAC's per-task energy
/// and time lower than the others' and every task solved.
fn write_run(runs: &Path, algo: &str, seed: u64, tasks: u64) {
    write_run_with(runs, algo, seed, tasks, 5000, |_| false);
}

/// [`write_run`] with a budget of `steps` and the tasks for which `timed_out` holds failed at
/// the time limit; returns the evaluation rows it wrote.
fn write_run_with(
    runs: &Path,
    algo: &str,
    seed: u64,
    tasks: u64,
    steps: u64,
    timed_out: impl Fn(u64) -> bool,
) -> Vec<Row> {
    let dir = runs.join(format!("{algo}__seed{seed}"));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("config.toml"),
        format!(
            "algo = \"{algo}\"\nseed = {seed}\ntotal_steps = {steps}\n\n[sac]\nhidden = [256, 256]\n\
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
    let mut rows = Vec::new();
    for t in 0..tasks {
        let success = !timed_out(t);
        let (energy, time) = if success {
            let energy = (2.0 + 3.0 * noise(t, 0) + offset + 0.8 * noise(t, salt)).floor();
            let time = 0.8 + 0.3 * noise(t, 1) + 0.1 * offset + 0.05 * noise(t, salt + 7);
            // What the CSV holds, so that the expected numbers are the report's inputs.
            (energy, format!("{time:.4}").parse().unwrap())
        } else {
            TIMEOUT
        };
        let task_return = if success { 45.0 } else { 0.0 };
        writeln!(
            e,
            "{t},{},0,{energy},{time:.4},{:.3},{task_return}",
            u8::from(success),
            task_return - energy
        )
        .unwrap();
        rows.push(Row {
            task: t,
            success,
            energy,
            time,
        });
    }
    std::fs::write(dir.join("eval.csv"), e).unwrap();
    rows
}

/// Runs `cargo xtask report` on `dir` and returns its report.md and summary.json.
fn report(dir: &Path) -> (String, Value) {
    let out = xtask(&["report", dir.to_str().unwrap(), "--vts", "/nonexistent/vts"]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    let md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    let summary = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
        .expect("summary.json");
    (md, summary)
}

/// The tasks every seed solved, from the fixture's rows of one algorithm's seeds.
fn solved_by_every_seed(seeds: &[Vec<Row>]) -> BTreeSet<u64> {
    seeds[0]
        .iter()
        .map(|r| r.task)
        .filter(|&t| seeds.iter().all(|rows| rows[t as usize].success))
        .collect()
}

/// The share of successful rows over all seeds.
fn success_rate(seeds: &[Vec<Row>]) -> f64 {
    let rows: Vec<&Row> = seeds.iter().flatten().collect();
    rows.iter().filter(|r| r.success).count() as f64 / rows.len() as f64
}

/// The mean and sample SD over `tasks` of the per-task mean over seeds of `value`.
fn mean_sd_over(seeds: &[Vec<Row>], tasks: &BTreeSet<u64>, value: fn(&Row) -> f64) -> (f64, f64) {
    let xs: Vec<f64> = tasks
        .iter()
        .map(|&t| {
            seeds
                .iter()
                .map(|rows| value(&rows[t as usize]))
                .sum::<f64>()
                / seeds.len() as f64
        })
        .collect();
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean, sd)
}

fn close(actual: &Value, expected: f64) -> bool {
    actual
        .as_f64()
        .is_some_and(|a| (a - expected).abs() <= 1e-9 * expected.abs().max(1.0))
}

/// A percentage as the report writes it.
fn pct(rate: f64) -> String {
    format!("{:.1}%", 100.0 * rate)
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
        "| energy (actions per task) | paper | 3.120 (0.424) | 3.193 (0.451) | | -1.823 | 0.020 |",
        "| time (s per task) | paper | 0.905 (0.125) | 0.935 (0.127) | | -2.669 | 0.004 |",
        "This run supports both of the paper's claims",
        // Every task solved by both: the small budget is a plain note, not a warning.
        "> **Budget.**",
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
    assert_eq!(summary["verdict_basis"], "all_tasks");
    assert_eq!(summary["budget_warning"], false);
    let energy = &summary["moseac_vs_seac_energy"];
    assert_eq!(energy["tasks"], 300);
    assert!(energy["wilcoxon"]["p_less"].as_f64().unwrap() < 0.05);
    assert!(energy["wilcoxon"]["z"].as_f64().unwrap() < 0.0);
    assert_eq!(summary["evaluation"]["moseac"]["seeds"], 2);
    assert_eq!(summary["runs"].as_array().unwrap().len(), 6);
    std::fs::remove_dir_all(&dir).ok();
}

/// Two seeds each of MOSEAC and SEAC on 300 tasks, some timed out: a task that one seed of an
/// algorithm failed is not solved by that algorithm, and the two algorithms fail different
/// tasks. Returns MOSEAC's and SEAC's rows, seed by seed.
fn write_runs_with_timeouts(runs: &Path) -> (Vec<Vec<Row>>, Vec<Vec<Row>>) {
    let moseac = vec![
        write_run_with(runs, "moseac", 0, 300, 5000, |t| t % 10 == 3),
        write_run_with(runs, "moseac", 1, 300, 5000, |t| t % 10 == 3 || t % 25 == 0),
    ];
    let seac = vec![
        write_run_with(runs, "seac", 0, 300, 5000, |t| t % 7 == 1),
        write_run_with(runs, "seac", 1, 300, 5000, |_| false),
    ];
    (moseac, seac)
}

#[test]
fn solved_pairs_comparison_runs_on_exactly_the_tasks_both_solved() {
    let dir = temp_dir("report-solved");
    let (moseac, seac) = write_runs_with_timeouts(&dir.join("runs"));
    let (md, summary) = report(&dir);

    let (solved_m, solved_s) = (solved_by_every_seed(&moseac), solved_by_every_seed(&seac));
    let both: BTreeSet<u64> = solved_m.intersection(&solved_s).copied().collect();
    // The fixture is only a test of the rule if every-seed, per-algorithm and both differ.
    assert!(both.len() < solved_m.len().min(solved_s.len()));
    assert!(solved_m.len() < moseac[0].iter().filter(|r| r.success).count());

    let all: BTreeSet<u64> = (0..300).collect();
    for (key, value) in [
        ("energy", (|r: &Row| r.energy) as fn(&Row) -> f64),
        ("time", |r: &Row| r.time),
    ] {
        let solved = &summary[format!("moseac_vs_seac_{key}_solved")];
        assert_eq!(solved["tasks"], both.len(), "{key}: {solved}");
        let d = &solved["descriptives"];
        let (m, s) = (
            mean_sd_over(&moseac, &both, value),
            mean_sd_over(&seac, &both, value),
        );
        assert!(
            close(&d["a"]["mean"], m.0),
            "{key}: MOSEAC {} != {}",
            d["a"]["mean"],
            m.0
        );
        assert!(
            close(&d["a"]["sd"], m.1),
            "{key}: MOSEAC SD {} != {}",
            d["a"]["sd"],
            m.1
        );
        assert!(
            close(&d["b"]["mean"], s.0),
            "{key}: SEAC {} != {}",
            d["b"]["mean"],
            s.0
        );
        assert!(
            close(&d["b"]["sd"], s.1),
            "{key}: SEAC SD {} != {}",
            d["b"]["sd"],
            s.1
        );
        // The all-task comparison is today's: every task, timeouts at their full cost.
        let every = &summary[format!("moseac_vs_seac_{key}")];
        assert_eq!(every["tasks"], 300, "{key}: {every}");
        let m_all = mean_sd_over(&moseac, &all, value);
        assert!(
            close(&every["descriptives"]["a"]["mean"], m_all.0),
            "{key}: {every}"
        );
        // Beside the paper's numbers, under its own label.
        let row = format!(
            "| | this run, the {} tasks both solved | {:.3} ({:.3}) | {:.3} ({:.3}) |",
            both.len(),
            m.0,
            m.1,
            s.0,
            s.1
        );
        assert!(md.contains(&row), "report.md lacks {row:?}:\n{md}");
    }
    assert_eq!(summary["tasks_solved_by_both"], both.len());
    assert_eq!(
        summary["evaluation"]["moseac"]["tasks_solved"],
        solved_m.len()
    );
    assert_eq!(
        summary["evaluation"]["seac"]["tasks_solved"],
        solved_s.len()
    );
    for needle in [
        "## MOSEAC against SEAC on all 300 tasks (the paper's Tables 3-5)".to_owned(),
        format!(
            "## MOSEAC against SEAC on the {} tasks both solved (the paper's basis)",
            both.len()
        ),
        "### Energy (actions per task), tasks both solved".to_owned(),
        "only if every seed solved it".to_owned(),
    ] {
        assert!(md.contains(&needle), "report.md lacks {needle:?}:\n{md}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn headline_names_both_success_rates_and_what_the_verdict_rests_on() {
    let dir = temp_dir("report-headline");
    let (moseac, seac) = write_runs_with_timeouts(&dir.join("runs"));
    let (md, summary) = report(&dir);

    let both = solved_by_every_seed(&moseac)
        .intersection(&solved_by_every_seed(&seac))
        .count();
    let headline = md
        .lines()
        .find(|l| l.starts_with("**Result:**"))
        .expect("a **Result:** line");
    for needle in [
        format!(
            "MOSEAC {} of 300, SEAC {} of 300",
            pct(success_rate(&moseac)),
            pct(success_rate(&seac))
        ),
        format!("both solved {both} tasks on every seed"),
        "The verdict rests on the comparison over all 300 tasks".to_owned(),
        format!("Over the {both} tasks both solved (the paper's basis)"),
    ] {
        assert!(
            headline.contains(&needle),
            "headline lacks {needle:?}:\n{headline}"
        );
    }
    assert!(close(
        &summary["moseac_success_rate"],
        success_rate(&moseac)
    ));
    assert!(close(&summary["seac_success_rate"], success_rate(&seac)));
    assert_eq!(summary["verdict_basis"], "all_tasks");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn small_budget_warning_gives_way_to_a_note_once_both_solve_95_percent() {
    // MOSEAC fails 15 of 300 tasks (exactly 95%); SEAC its first 10 in one case (96.7%), its
    // first 16 in the other (94.7%).
    for (name, seac_failures, warns) in [("enough", 10, false), ("short", 16, true)] {
        let dir = temp_dir(&format!("report-budget-{name}"));
        let runs = dir.join("runs");
        let moseac = vec![write_run_with(&runs, "moseac", 0, 300, 5000, |t| {
            t % 20 == 0
        })];
        let seac = vec![write_run_with(&runs, "seac", 0, 300, 5000, |t| {
            t < seac_failures
        })];
        let (md, summary) = report(&dir);
        let rates = format!(
            "MOSEAC {}, SEAC {}",
            pct(success_rate(&moseac)),
            pct(success_rate(&seac))
        );
        assert_eq!(summary["budget_warning"], warns, "{name}");
        assert_eq!(md.contains("**Budget warning.**"), warns, "{name}:\n{md}");
        assert_eq!(md.contains("> **Budget.**"), !warns, "{name}:\n{md}");
        assert_eq!(
            md.contains("no evidence for or against the paper"),
            warns,
            "{name}:\n{md}"
        );
        let block = md
            .lines()
            .find(|l| l.starts_with("> **Budget"))
            .expect("a budget line");
        assert!(block.contains("0.2% of the paper's"), "{name}: {block}");
        assert!(block.contains(&rates), "{name}: {block} lacks {rates}");
        std::fs::remove_dir_all(&dir).ok();
    }

    // At the paper's budget there is nothing to say about it, however low the success.
    let dir = temp_dir("report-budget-paper");
    let runs = dir.join("runs");
    write_run_with(&runs, "moseac", 0, 60, 3_000_000, |t| t % 2 == 0);
    write_run_with(&runs, "seac", 0, 60, 3_000_000, |t| t % 3 == 0);
    let (md, summary) = report(&dir);
    assert!(!md.contains("> **Budget"), "{md}");
    assert_eq!(summary["budget_warning"], false);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn what_ran_names_the_preset_and_old_manifests_read_as_the_papers() {
    for (preset, shown) in [(Some("published"), "published"), (None, "paper")] {
        let dir = temp_dir(&format!("report-preset-{shown}"));
        write_run(&dir.join("runs"), "moseac", 0, 20);
        let preset_field = preset.map_or(String::new(), |p| format!("\"preset\": \"{p}\","));
        std::fs::write(
            dir.join("experiments.json"),
            format!(
                "{{\"profile\": \"quick\", {preset_field} \"settings\": [], \"algos\": [\"moseac\"], \
                 \"seeds\": 1, \"jobs\": 1, \"commit\": \"abc\", \"machine\": \"m\", \
                 \"started_unix_s\": 0, \"wall_time_s\": null, \"emitted\": false}}"
            ),
        )
        .unwrap();
        let (md, _) = report(&dir);
        let row = format!("| preset | `{shown}` |");
        assert!(md.contains(&row), "report.md lacks {row:?}:\n{md}");
        // Only MOSEAC was in the matrix: the report names the four it left out.
        assert!(
            md.contains("**Not run in this matrix:** seac, ctco, sac-20hz, sac-60hz."),
            "{md}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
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
    // Refused by its argument, before anything runs.
    let err = text(&out.stderr);
    assert!(
        err.contains("--seeds") && err.contains("not in 1.."),
        "{err}"
    );
}

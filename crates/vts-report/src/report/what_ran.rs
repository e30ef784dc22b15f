//! `## What ran`: the matrix (profile, preset, algorithms, seeds, commit, machine), every value
//! its profile sets, the algorithms it left out, and one row per run.

use std::fmt::Write as _;

use vts_run::Algo;

use super::context::Report;
use crate::manifest::{EVAL_SEED, MANIFEST};
use crate::markdown::{cell, f3};
use crate::paper::{EVAL_TASKS, PAPER_STEPS};

/// The matrix, its settings, what it left out, and the runs table.
pub fn write(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "## What ran\n");
    matrix(r, w);
    settings(r, w);
    runs(r, w);
}

/// The seeds of the run folders, by algorithm in the paper's order (`moseac 0, 1; seac 0, 1`):
/// what the folder holds, which a campaign's milestones may have added to the matrix's own.
fn seeds_of(runs: &[crate::runs::Run]) -> String {
    let mut by_algo: Vec<(&str, Vec<i64>)> = Vec::new();
    for run in runs {
        let Some(seed) = run.seed else { continue };
        match by_algo.iter_mut().find(|(a, _)| *a == run.algo) {
            Some((_, seeds)) => seeds.push(seed),
            None => by_algo.push((&run.algo, vec![seed])),
        }
    }
    let parts: Vec<String> = by_algo
        .into_iter()
        .map(|(algo, mut seeds)| {
            seeds.sort_unstable();
            seeds.dedup();
            let list: Vec<String> = seeds.iter().map(i64::to_string).collect();
            format!("{algo} {}", list.join(", "))
        })
        .collect();
    if parts.is_empty() {
        "none found".to_owned()
    } else {
        parts.join("; ")
    }
}

/// The table of what the matrix was and where it ran.
fn matrix(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "| | |\n| --- | --- |");
    match r.manifest {
        Some(m) => {
            let _ = writeln!(w, "| profile | `{}` |", m.profile);
            // Manifests written before presets existed read as the paper's (serde default).
            // A profile may override some of the preset's values: say so where the preset is.
            let overridden = m
                .settings
                .iter()
                .any(|s| s.key.starts_with("--set ") && !s.key.starts_with("--set train."));
            let _ = writeln!(
                w,
                "| preset | `{}`{} |",
                m.preset,
                if overridden {
                    ", with the profile's `--set` overrides below"
                } else {
                    ""
                }
            );
            let _ = writeln!(w, "| algorithms | {} |", m.algos.join(", "));
            let _ = writeln!(w, "| seeds | {} |", seeds_of(r.runs));
            let _ = writeln!(w, "| runs at a time | {} |", m.jobs);
            if let Some(t) = m.wall_time_s {
                let _ = writeln!(w, "| wall time of the matrix | {:.0} s |", t);
            }
            if m.emitted {
                let _ = writeln!(w, "| where | prepared for Slurm (`--emit slurm`) |");
            }
        }
        None => {
            let _ = writeln!(w, "| profile | unknown (no {MANIFEST}) |");
        }
    }
    let p = &r.provenance;
    let _ = writeln!(w, "| commit | `{}` ({}) |", cell(&p.commit), p.when);
    let _ = writeln!(w, "| machine | {} ({}) |", cell(&p.machine), p.when);
    let _ = writeln!(
        w,
        "| evaluation | {EVAL_TASKS} tasks, `vts eval --seed {EVAL_SEED}`, the same for every algorithm |\n"
    );
}

/// Every value the profile sets, and the algorithms the matrix did not run.
fn settings(r: &Report<'_>, w: &mut String) {
    let Some(m) = r.manifest else {
        return;
    };
    let _ = writeln!(w, "Every value the `{}` profile sets:\n", m.profile);
    let _ = writeln!(w, "| Setting | Value | Why |\n| --- | --- | --- |");
    for s in &m.settings {
        let _ = writeln!(
            w,
            "| `{}` | `{}` | {} |",
            cell(&s.key),
            cell(&s.value),
            cell(&s.note)
        );
    }
    let _ = writeln!(w);
    let left_out: Vec<&str> = Algo::ALL
        .iter()
        .map(|a| a.name())
        .filter(|a| !m.algos.iter().any(|x| x == a))
        .collect();
    if !left_out.is_empty() {
        let _ = writeln!(
            w,
            "**Not run in this matrix:** {}. The paper trains every algorithm for \
             {PAPER_STEPS} steps, and the published code's curves of CTCO and the fixed-rate \
             SAC baselines need about that many to level off; this matrix says nothing about \
             them.\n",
            left_out.join(", ")
        );
    }
}

/// `### Runs`: every run folder, finished or not, with its last training evaluation.
fn runs(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "### Runs\n");
    let _ = writeln!(
        w,
        "| Run | Status | Steps | Budget | Wall time (s) | Last eval: return | success | temperature | critic loss | actor loss | Evaluated tasks |"
    );
    let _ = writeln!(
        w,
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    let opt = |x: Option<f64>| x.map_or("".to_owned(), f3);
    for run in r.runs {
        let last = run.metrics.last();
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            cell(&run.name),
            cell(&run.status.label()),
            last.map_or(String::new(), |l| l.step.to_string()),
            run.total_steps().map_or(String::new(), |s| s.to_string()),
            last.map_or(String::new(), |l| format!("{:.0}", l.wall_time_s)),
            opt(last.map(|l| l.avg_return)),
            opt(last.map(|l| l.success_rate)),
            opt(last.map(|l| l.temperature)),
            opt(last.and_then(|l| l.critic_loss)),
            opt(last.and_then(|l| l.actor_loss)),
            run.eval
                .as_ref()
                .map_or("not evaluated".to_owned(), |e| e.len().to_string()),
        );
    }
    if r.runs.is_empty() {
        let _ = writeln!(
            w,
            "| (no runs under {}) | | | | | | | | | | |",
            r.dir.join("runs").display()
        );
    }
    let _ = writeln!(w);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifest::Preset;
    use crate::report::context::tests::{self, manifest, report, runs};

    fn section(r: &Report<'_>) -> String {
        tests::section(write, r)
    }

    #[test]
    fn the_matrix_its_settings_and_its_runs_are_listed() {
        let (runs, m) = (runs(12_000), manifest());
        let md = section(&report(&runs, &m));
        for line in [
            "| profile | `quick` |",
            "| preset | `paper` |",
            "| algorithms | moseac, seac |",
            "| seeds | moseac 0; seac 0 |",
            "| wall time of the matrix | 61 s |",
            "| commit | `0123abc` (when the matrix started) |",
            "| evaluation | 300 tasks, `vts eval --seed 2024`, the same for every algorithm |",
            "| `--set train.eval_every` | `1000` | between evaluations |",
            "**Not run in this matrix:** ctco, sac-20hz, sac-60hz.",
            "| moseac__seed0 | finished | 12000 | 12000 | 42 | 12.500 | 0.750 | 0.200 | 0.500 |  | 8 |",
        ] {
            assert!(md.contains(line), "{line:?} missing:\n{md}");
        }
        assert!(!md.contains("where | prepared for Slurm"), "{md}");
    }

    #[test]
    fn the_seeds_are_those_of_the_folders_runs() {
        // A campaign's milestone adds seed 1 of MOSEAC to a matrix of one seed.
        let mut runs = runs(12_000);
        let mut extra = runs[0].clone();
        extra.name = "moseac__seed1".into();
        extra.seed = Some(1);
        runs.insert(1, extra);
        assert_eq!(seeds_of(&runs), "moseac 0, 1; seac 0");
        assert_eq!(seeds_of(&[]), "none found");
    }

    #[test]
    fn overrides_of_the_preset_are_named_and_a_missing_manifest_is_said() {
        let runs = runs(12_000);
        let mut m = manifest();
        m.preset = Preset::Published;
        m.settings[1].key = "--set sac.actor_lr".into();
        m.emitted = true;
        let md = section(&report(&runs, &m));
        assert!(
            md.contains("| preset | `published`, with the profile's `--set` overrides below |"),
            "{md}"
        );
        assert!(
            md.contains("| where | prepared for Slurm (`--emit slurm`) |"),
            "{md}"
        );

        let mut r = report(&runs, &m);
        r.manifest = None;
        r.runs = &[];
        let md = section(&r);
        assert!(
            md.contains("| profile | unknown (no experiments.json) |"),
            "{md}"
        );
        assert!(!md.contains("Every value the"), "{md}");
        assert!(md.contains("| (no runs under results/runs) |"), "{md}");
    }
}

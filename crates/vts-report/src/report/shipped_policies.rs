//! `## The paper's result, from the shipped policies`: the converged policies that ship with
//! the repository, evaluated again on this machine before the matrix trained ([`crate::shipped`]):
//! their success, MOSEAC against SEAC beside the paper's numbers, and whether each evaluation
//! reproduced the committed one. Nothing when the matrix evaluated no shipped policies.

use std::fmt::Write as _;

use super::context::Report;
use super::evaluation_table::solved_by_all_table;
use crate::comparison::Comparison;
use crate::markdown::rate;
use crate::paper::{PAPER_STEPS, claim_sentence_of, solved_sentence, table_beside_paper};
use crate::shipped::{Check, Shipped, display_name, thousands};

/// The section, when the matrix evaluated shipped policies.
pub fn write(r: &Report<'_>, w: &mut String) {
    let Some(s) = &r.shipped else {
        return;
    };
    let _ = writeln!(w, "## The paper's result, from the shipped policies\n");
    let steps = if s.policies.is_empty() {
        String::new()
    } else {
        format!("{}; ", s.steps())
    };
    let _ = writeln!(
        w,
        "The trained policies shipped in `{}` ({steps}the paper trains {}), evaluated on the \
         machine of this matrix, before it trained, on the {} tasks of `vts eval --seed {}`.\n",
        s.manifest.source,
        thousands(PAPER_STEPS),
        s.manifest.tasks,
        s.manifest.seed
    );
    reproduction(s, w);
    if s.policies.is_empty() {
        return;
    }
    let success: Vec<String> = s
        .evaluations()
        .into_iter()
        .map(|(algo, e)| {
            format!(
                "{} {} ({} of {} tasks)",
                display_name(algo),
                rate(Some(e.success_rate)),
                e.tasks_solved,
                e.tasks
            )
        })
        .collect();
    let _ = writeln!(w, "Success: {}.\n", success.join(", "));
    let c = &s.comparisons;
    let Some(solved) = c.both_solved else {
        let _ = writeln!(
            w,
            "The paper's comparison needs both a MOSEAC and a SEAC policy; the folder has not \
             both.\n"
        );
        return;
    };
    let all = match &c.energy {
        Comparison::Done { tasks, .. } => format!("all {tasks} tasks"),
        Comparison::Missing { .. } => "all tasks".to_owned(),
    };
    table_beside_paper(
        w,
        [(&c.energy_solved, &c.energy), (&c.time_solved, &c.time)],
        &format!("shipped, the {solved} tasks both solved"),
        &format!("shipped, {all}"),
    );
    let _ = writeln!(w);
    let _ = writeln!(w, "- {}", solved_sentence(&c.energy_solved, &c.time_solved));
    let _ = writeln!(
        w,
        "- {}",
        claim_sentence_of("their evaluation", "energy", &c.energy)
    );
    let _ = writeln!(
        w,
        "- {}\n",
        claim_sentence_of("their evaluation", "time", &c.time)
    );
    for common in [&s.solved_by_all, &s.solved_by_most].into_iter().flatten() {
        solved_by_all_table(common, "every shipped policy", w);
    }
}

/// Whether each policy's evaluation here is the committed one, loudly when it is not.
fn reproduction(s: &Shipped, w: &mut String) {
    for f in &s.manifest.failed {
        let _ = writeln!(w, "- `{}`: NOT EVALUATED: {}", f.file, f.error);
    }
    if s.policies.is_empty() {
        let _ = writeln!(w, "\nNo shipped policy could be evaluated.\n");
        return;
    }
    let why = s.not_reproduced();
    if !why.is_empty() {
        let _ = write!(
            w,
            "> **Not reproduced.** On the machine of this matrix the shipped result was not \
             reproduced: {}.",
            why.join("; ")
        );
        if s.policies
            .iter()
            .any(|p| matches!(&p.reproduction, Check::Compared(r) if !r.holds()))
        {
            let _ = write!(
                w,
                " The same file, tasks and seed should give the same episodes on any machine; \
                 an evaluation that differs means that this build acts differently from the one \
                 that shipped it (a changed environment, policy file reader or action mapping), \
                 or that floating-point sums came out differently on this CPU and a decision \
                 near a boundary flipped."
            );
        }
        let _ = writeln!(w, "\n");
    }
    for p in &s.policies {
        let name = format!("`{}`", p.policy.file);
        let _ = writeln!(w, "- {}", p.reproduction.sentence(&name));
    }
    let _ = writeln!(w);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::context::tests::{self, manifest, report, runs};
    use crate::shipped::{ShippedManifest, ShippedPolicy};
    use vts_run::EvalRow;

    fn rows(energy: impl Fn(u64) -> f64) -> Vec<EvalRow> {
        (0..12)
            .map(|t| EvalRow {
                task_id: t,
                success: t != 11,
                crash: false,
                energy: energy(t),
                time_s: 0.5 + energy(t) / 10.0,
                episode_return: 40.0,
                task_return: 45.0,
            })
            .collect()
    }

    /// Shipped MOSEAC and SEAC policies whose evaluation here is `fresh_moseac` for MOSEAC (the
    /// committed one is always the first fixture's).
    fn shipped(name: &str, fresh_moseac: Vec<EvalRow>) -> Shipped {
        let (s, notes) = shipped_with(name, fresh_moseac, |_, _| {});
        assert!(notes.is_empty(), "{notes:?}");
        s
    }

    /// As [`shipped`], with `tamper` applied to the folder and its record before they are read
    /// back; also returns the notes of reading them.
    fn shipped_with(
        name: &str,
        fresh_moseac: Vec<EvalRow>,
        tamper: impl FnOnce(&std::path::Path, &mut ShippedManifest),
    ) -> (Shipped, Vec<String>) {
        let committed = rows(|t| 3.0 + (t % 3) as f64);
        let seac = rows(|t| 4.0 + (t % 4) as f64);
        let policy = |algo: &str, step| ShippedPolicy {
            file: format!("{algo}.safetensors"),
            algorithm: algo.to_owned(),
            env_step: step,
            seed: 0,
            commit: Some("abc1234".into()),
            eval: format!("{algo}.eval.csv"),
            committed_eval: Some(format!("{algo}.committed.eval.csv")),
        };
        let dir = std::env::temp_dir().join(format!("vts-shipped-{name}-{}", std::process::id()));
        let folder = dir.join(crate::shipped::SHIPPED);
        std::fs::create_dir_all(&folder).unwrap();
        let mut m = ShippedManifest {
            source: "docs/results/paper-budget/policies".into(),
            tasks: 12,
            seed: 2024,
            policies: vec![policy("moseac", 3_000_000), policy("seac", 2_000_000)],
            failed: Vec::new(),
        };
        m.save(&dir).unwrap();
        for (name, r) in [
            ("moseac.eval.csv", &fresh_moseac),
            ("moseac.committed.eval.csv", &committed),
            ("seac.eval.csv", &seac),
            ("seac.committed.eval.csv", &seac),
        ] {
            vts_run::write_eval(&folder.join(name), r).unwrap();
        }
        tamper(&folder, &mut m);
        m.save(&dir).unwrap();
        let mut notes = Vec::new();
        let s = crate::shipped::load(&dir, &mut notes).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        (s, notes)
    }

    /// `f` on a report of the fixture's matrix that evaluated the shipped policies `s`.
    fn with_report<T>(s: Shipped, f: impl FnOnce(&Report<'_>) -> T) -> T {
        let (runs, m) = (runs(12_000), manifest());
        let mut r = report(&runs, &m);
        r.shipped = Some(s);
        f(&r)
    }

    /// The section of `s`, with `summary.json`'s record of it checked against `s`.
    fn section_of(s: Shipped) -> String {
        with_report(s, checked_section)
    }

    fn checked_section(r: &Report<'_>) -> String {
        let md = tests::section(write, r);
        let v: serde_json::Value =
            serde_json::from_str(&crate::report::summary::json(r).unwrap()).unwrap();
        let holds = r.shipped.as_ref().unwrap().reproduced();
        assert_eq!(v["shipped"]["reproduced"], holds, "{v}");
        for (i, p) in r.shipped.as_ref().unwrap().policies.iter().enumerate() {
            let want = match &p.reproduction {
                Check::Compared(c) => serde_json::Value::Bool(c.holds()),
                Check::NoCommitted | Check::Unreadable(_) => serde_json::Value::Null,
            };
            assert_eq!(v["shipped"]["policies"][i]["reproduced"], want, "{v}");
        }
        assert_eq!(v["shipped"]["policies"][0]["env_step"], 3_000_000, "{v}");
        assert_eq!(v["shipped"]["tasks_solved_by_both"], 11, "{v}");
        let common = r.shipped.as_ref().unwrap().solved_by_all.as_ref();
        assert_eq!(
            v["shipped"]["solved_by_all"]["tasks"],
            common.map_or(serde_json::Value::Null, |c| c.tasks.into()),
            "{v}"
        );
        let mut result = String::new();
        crate::report::title::result(r, &mut result);
        assert!(result.starts_with("## This matrix's runs\n\n"), "{result}");
        md
    }

    #[test]
    fn the_algorithms_are_listed_in_the_papers_order() {
        let (s, notes) = shipped_with("order", rows(|t| 3.0 + (t % 3) as f64), |folder, m| {
            let sac = rows(|_| 20.0);
            vts_run::write_eval(&folder.join("sac-20hz.eval.csv"), &sac).unwrap();
            vts_run::write_eval(&folder.join("sac-20hz.committed.eval.csv"), &sac).unwrap();
            m.policies.push(ShippedPolicy {
                file: "sac-20hz.safetensors".into(),
                algorithm: "sac-20hz".into(),
                env_step: 1_000_000,
                seed: 0,
                commit: None,
                eval: "sac-20hz.eval.csv".into(),
                committed_eval: Some("sac-20hz.committed.eval.csv".into()),
            });
        });
        assert!(notes.is_empty(), "{notes:?}");
        // By name SAC 20 Hz would come between MOSEAC and SEAC.
        let lines = crate::shipped::summary_lines(&s);
        let named: Vec<&str> = lines[1..4]
            .iter()
            .map(|l| l.split(':').next().unwrap().trim())
            .collect();
        assert_eq!(named, ["MOSEAC", "SEAC", "SAC 20 Hz"], "{lines:?}");
        // All three solve tasks 0 to 10: MOSEAC's energies 3, 4, 5, ... (mean 43 / 11), SAC
        // 20 Hz's 20, each time 0.5 s and a tenth of the energy.
        assert!(
            lines.iter().any(|l| l.starts_with(
                "  over the 11 tasks every policy solved: MOSEAC 3.91 actions and 0.89 s, SEAC "
            ) && l.ends_with(", SAC 20 Hz 20.00 actions and 2.50 s")),
            "{lines:?}"
        );
        let md = section_of(s);
        assert!(
            md.contains("The 11 tasks that every shipped policy solved:"),
            "{md}"
        );
        assert!(md.contains("| moseac | 3.909 ("), "{md}");
        assert!(
            md.contains("| sac-20hz | 20.000 (0.000) | 2.500 (0.000) |"),
            "{md}"
        );
        assert!(
            md.contains(
                "Success: MOSEAC 91.7% (11 of 12 tasks), SEAC 91.7% (11 of 12 tasks), SAC 20 Hz \
                 91.7% (11 of 12 tasks)."
            ),
            "{md}"
        );
    }

    #[test]
    fn reproduced_policies_open_the_report_with_the_paper_beside_them() {
        let md = section_of(shipped("same", rows(|t| 3.0 + (t % 3) as f64)));
        assert!(
            md.starts_with("## The paper's result, from the shipped policies\n\n"),
            "{md}"
        );
        assert!(
            md.contains("`docs/results/paper-budget/policies` (MOSEAC at 3,000,000 steps, SEAC at 2,000,000 steps; the paper trains 3,000,000)"),
            "{md}"
        );
        assert!(
            md.contains("- `moseac.safetensors`: reproduced, the same result as the committed evaluation on all 12 tasks."),
            "{md}"
        );
        assert!(!md.contains("Not reproduced"), "{md}");
        // MOSEAC and SEAC alone are compared by the paper's statistics, not a common table.
        assert!(!md.contains("every shipped policy solved"), "{md}");
        assert!(
            md.contains("Success: MOSEAC 91.7% (11 of 12 tasks), SEAC 91.7% (11 of 12 tasks)."),
            "{md}"
        );
        assert!(
            md.contains("| | shipped, the 11 tasks both solved | 3.909 "),
            "{md}"
        );
        assert!(md.contains("| | shipped, all 12 tasks | 4.000 "), "{md}");
        assert!(
            md.contains("| energy (actions per task) | paper | 3.120 (0.424)"),
            "{md}"
        );
        assert!(
            md.contains("- On energy their evaluation **supports** the paper"),
            "{md}"
        );
    }

    #[test]
    fn a_policy_that_acts_differently_here_is_said_loudly() {
        let mut fresh = rows(|t| 3.0 + (t % 3) as f64);
        fresh[4].energy = 9.0;
        let md = section_of(shipped("changed", fresh));
        assert!(md.contains("> **Not reproduced.**"), "{md}");
        assert!(
            md.contains("- `moseac.safetensors`: NOT REPRODUCED: 11 of the committed evaluation's 12 tasks came out the same; first difference: task 4: success 1 energy 9"),
            "{md}"
        );
        assert!(md.contains("- `seac.safetensors`: reproduced"), "{md}");
    }

    #[test]
    fn a_missing_or_unreadable_committed_evaluation_is_not_a_reproduction() {
        let same = || rows(|t| 3.0 + (t % 3) as f64);
        // MOSEAC shipped without its committed evaluation, SEAC's committed copy garbled.
        let (s, notes) = shipped_with("unchecked", same(), |folder, m| {
            m.policies[0].committed_eval = None;
            std::fs::write(
                folder.join("seac.committed.eval.csv"),
                "not,an\nevaluation\n",
            )
            .unwrap();
        });
        assert!(notes.is_empty(), "{notes:?}");
        assert!(!s.reproduced());
        assert_eq!(
            s.not_reproduced(),
            ["2 evaluation(s) had no readable committed one to compare with"]
        );
        let md = section_of(s);
        assert!(md.contains("> **Not reproduced.** On the machine of this matrix the shipped result was not reproduced: 2 evaluation(s) had no readable committed one"), "{md}");
        // Nothing differed, so nothing blames the arithmetic.
        assert!(!md.contains("floating-point"), "{md}");
        assert!(
            md.contains("- `moseac.safetensors`: NOT CHECKED: no committed evaluation beside it"),
            "{md}"
        );
        assert!(
            md.contains("- `seac.safetensors`: NOT CHECKED: its committed evaluation cannot be read: shipped/seac.committed.eval.csv"),
            "{md}"
        );
    }

    #[test]
    fn an_unreadable_fresh_evaluation_counts_as_not_evaluated() {
        let (s, notes) = shipped_with("unreadable", rows(|t| 3.0 + (t % 3) as f64), |folder, _| {
            std::fs::remove_file(folder.join("moseac.eval.csv")).unwrap();
        });
        assert!(notes.is_empty(), "{notes:?}");
        assert_eq!(s.policies.len(), 1);
        assert_eq!(s.manifest.failed.len(), 1);
        assert_eq!(s.manifest.failed[0].file, "moseac.safetensors");
        assert_eq!(s.not_reproduced(), ["1 file(s) could not be evaluated"]);
    }

    #[test]
    fn when_nothing_could_be_evaluated_the_opening_names_no_steps() {
        let (s, _) = shipped_with("none", rows(|t| 3.0 + (t % 3) as f64), |folder, m| {
            for f in ["moseac.eval.csv", "seac.eval.csv"] {
                std::fs::remove_file(folder.join(f)).unwrap();
            }
            m.failed.clear();
        });
        assert!(s.policies.is_empty());
        let md = with_report(s, |r| tests::section(write, r));
        assert!(
            md.contains("`docs/results/paper-budget/policies` (the paper trains 3,000,000)"),
            "{md}"
        );
        assert!(md.contains("No shipped policy could be evaluated."), "{md}");
        assert!(
            md.contains("- `moseac.safetensors`: NOT EVALUATED: its evaluation"),
            "{md}"
        );
    }

    #[test]
    fn no_shipped_policies_no_section_and_no_extra_heading() {
        let (runs, m) = (runs(12_000), manifest());
        let r = report(&runs, &m);
        assert_eq!(tests::section(write, &r), "");
        let mut result = String::new();
        crate::report::title::result(&r, &mut result);
        assert!(result.starts_with("> **Budget warning.**"), "{result}");
    }
}

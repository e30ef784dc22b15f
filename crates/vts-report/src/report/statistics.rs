//! The paired statistics of MOSEAC against SEAC (the paper's Tables 3-5), once over all tasks,
//! the verdict's basis, and once over the tasks both solved, the paper's.

use std::fmt::Write as _;

use super::context::Report;
use crate::comparison::{Basis, Comparison};
use crate::stats;

/// Both comparisons, each with its energy and time tables.
pub fn write(r: &Report<'_>, w: &mut String) {
    let seeds_note = if r.groups.iter().any(|(_, rs)| rs.len() > 1) {
        "per-task means over seeds"
    } else {
        "one seed each"
    };
    for (basis, title, intro, energy, time) in [
        (
            Basis::AllTasks,
            format!(
                "MOSEAC against SEAC on {} (the paper's Tables 3-5)",
                r.all_tasks()
            ),
            "Every task both were evaluated on, crashed and timed-out ones at their full cost. \
             **The verdict rests on this comparison.**",
            &r.energy,
            &r.time,
        ),
        (
            Basis::SolvedByBoth,
            format!(
                "MOSEAC against SEAC on {} (the paper's basis)",
                r.solved_tasks()
            ),
            "Only the tasks that every seed of MOSEAC and every seed of SEAC solved: the basis of \
             the paper's means. These tables are beside the verdict, not its basis: keeping the \
             solved tasks drops the ones a policy failed, which are its most expensive.",
            &r.energy_solved,
            &r.time_solved,
        ),
    ] {
        let _ = writeln!(w, "## {title}\n");
        let _ = writeln!(
            w,
            "{intro} Paired by task ({seeds_note}); differences are MOSEAC - SEAC, so a negative \
             z and a small one-sided p favour MOSEAC.\n"
        );
        let on = match basis {
            Basis::AllTasks => "all tasks",
            Basis::SolvedByBoth => "tasks both solved",
        };
        for (quantity, c) in [
            ("Energy (actions per task)", energy),
            ("Time (s per task)", time),
        ] {
            let _ = writeln!(w, "### {quantity}, {on}\n");
            tables(c, w);
        }
    }
}

/// The Wilcoxon, Shapiro-Wilk and descriptives tables of one comparison, or why there are none.
fn tables(c: &Comparison, w: &mut String) {
    match c {
        Comparison::Done { stats: s, .. } => {
            // The tables' own headings are one level down.
            let _ = writeln!(
                w,
                "{}",
                stats::paired_markdown(s, "MOSEAC", "SEAC").replace("### ", "#### ")
            );
        }
        Comparison::Missing { missing } => {
            let _ = writeln!(w, "No statistics: {missing}.\n");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::context::tests::{manifest, report, runs};

    #[test]
    fn both_bases_get_energy_and_time_tables() {
        let (runs, m) = (runs(12_000), manifest());
        let mut md = String::new();
        write(&report(&runs, &m), &mut md);
        assert!(
            md.starts_with("## MOSEAC against SEAC on all 8 tasks (the paper's Tables 3-5)\n\n")
        );
        assert!(md.contains("Paired by task (one seed each)"), "{md}");
        for heading in [
            "### Energy (actions per task), all tasks\n\n#### Wilcoxon signed-rank test: MOSEAC - SEAC",
            "### Time (s per task), all tasks\n\n#### Wilcoxon",
            "## MOSEAC against SEAC on the 7 tasks both solved (the paper's basis)",
            "### Energy (actions per task), tasks both solved\n\n#### Wilcoxon",
            "### Time (s per task), tasks both solved\n\n#### Wilcoxon",
        ] {
            assert!(md.contains(heading), "{heading:?} missing:\n{md}");
        }
        // Every task favours MOSEAC: the one-sided exact p of 8 pairs is 1/256; SEAC's time
        // over all 8 tasks includes its 25 s timeout.
        assert!(md.contains("| one-sided, MOSEAC lower | 0 | "), "{md}");
        assert!(md.contains("| 0.0039 |"), "{md}");
        assert!(md.contains("| SEAC | 8 | 4.0525 |"), "{md}");
    }

    #[test]
    fn a_missing_comparison_says_why() {
        let (runs, m) = (runs(12_000), manifest());
        let mut r = report(&runs, &m);
        r.time_solved = Comparison::Missing {
            missing: "no finished and evaluated run of SEAC".into(),
        };
        let mut md = String::new();
        write(&r, &mut md);
        assert!(
            md.ends_with(
                "### Time (s per task), tasks both solved\n\nNo statistics: no finished and \
                 evaluated run of SEAC.\n\n"
            ),
            "{md}"
        );
    }
}

//! `## The paper beside this run`: the paper's means, z and p next to this run's over the tasks
//! both solved and over all tasks, then the verdict on each claim.

use std::fmt::Write as _;

use super::context::Report;
use crate::paper::{
    SOLVED_RATE, budget_fraction, claim_sentence, solved_sentence, table_beside_paper,
};

/// The side-by-side table, why its rows differ, and the verdict in bullets.
pub fn write(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "## The paper beside this run\n");
    table(r, w);
    let _ = writeln!(
        w,
        "\nThe paper's means are over the tasks its policies solved (3.12 actions with SD 0.42 \
         cannot include a single 500-action timeout), so the row to hold beside them is this \
         run's tasks both solved; the all-task row counts every failure at its full cost, and the \
         verdict below rests on it. The paper's z is the normal approximation with the variance \
         that ignores ties (its energy W = 2080.5 and z = -1.823 fit 102 non-zero differences \
         only so, its time W = 18561 and z = -2.669 fit 300), so the column to hold it against \
         is this run's z with ties ignored; ours, tie-corrected, is SciPy's. The paper's \
         p-values are one-sided, quoted as published (for energy, the normal tail of its z = \
         -1.823 would give 0.034); ours are the one-sided p of the Wilcoxon test above, SciPy's \
         method.\n"
    );
    verdict(r, w);
}

/// The paper's rows, each followed by this run's over the tasks both solved and over all tasks.
fn table(r: &Report<'_>, w: &mut String) {
    table_beside_paper(
        w,
        [(&r.energy_solved, &r.energy), (&r.time_solved, &r.time)],
        &format!("this run, {}", r.solved_tasks()),
        &format!("this run, {}", r.all_tasks()),
    );
}

/// The overall verdict in bold, then one bullet per claim, the solved-pairs comparison, and
/// what the budget means.
fn verdict(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "**{}**\n", r.overall());
    let _ = writeln!(w, "- {}", claim_sentence("energy", &r.energy));
    let _ = writeln!(w, "- {}", claim_sentence("time", &r.time));
    if r.comparable {
        let _ = writeln!(w, "- {}", solved_sentence(&r.energy_solved, &r.time_solved));
    }
    match r.short_budget {
        Some(b) if r.both_solve => {
            let _ = writeln!(
                w,
                "- The budget was {:.1}% of the paper's; both policies solve at least {:.0}% of the \
                 tasks ({}).",
                budget_fraction(b),
                100.0 * SOLVED_RATE,
                r.rates()
            );
        }
        Some(_) => {
            let _ = writeln!(
                w,
                "- The budget was smaller than the paper's and the policies do not both solve \
                 {:.0}% of the tasks ({}), so neither outcome says much about the paper itself.",
                100.0 * SOLVED_RATE,
                r.rates()
            );
        }
        None => {}
    }
    let _ = writeln!(w);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::context::tests::{self, manifest, report, runs};

    fn section(r: &Report<'_>) -> String {
        tests::section(write, r)
    }

    #[test]
    fn the_papers_rows_stand_beside_this_runs_and_the_verdict_follows() {
        let (runs, m) = (runs(12_000), manifest());
        let md = section(&report(&runs, &m));
        for line in [
            // The paper's z stands in the column with ties ignored, as it was computed.
            "| energy (actions per task) | paper | 3.120 (0.424) | 3.193 (0.451) | | -1.823 | \
             0.020 |\n\
             | | this run, the 7 tasks both solved | 3.857 (0.900) | 5.286 (1.113) | -2.428 | \
             -2.366 | 0.008 |",
            "| | this run, all 8 tasks | 3.875 (0.835) | 67.125 (",
            "| time (s per task) | paper | 0.905 (0.125) | 0.935 (0.127) | | -2.669 | 0.004 |",
            "**This run supports both of the paper's claims: MOSEAC uses significantly less energy \
             and time than SEAC. The verdict rests on the comparison over all 8 tasks",
            "- On energy this run **supports** the paper: MOSEAC is significantly lower (MOSEAC \
             3.875 against SEAC 67.125 over 8 tasks, one-sided Wilcoxon p = 0.004).",
            "- Over the 7 tasks both solved (the paper's basis), energy is MOSEAC 3.857 actions",
            "- The budget was smaller than the paper's and the policies do not both solve 95% of \
             the tasks (MOSEAC 100.0%, SEAC 87.5%), so neither outcome says much",
        ] {
            assert!(md.contains(line), "{line:?} missing:\n{md}");
        }
    }

    #[test]
    fn without_seac_the_rows_are_not_available_and_the_verdict_says_so() {
        let runs = vec![runs(3_000_000).remove(0)];
        let m = manifest();
        let md = section(&report(&runs, &m));
        assert!(
            md.contains("| | this run, the tasks both solved | n/a | n/a | n/a | n/a | n/a |"),
            "{md}"
        );
        assert!(
            md.contains("| | this run, all tasks | n/a | n/a | n/a | n/a | n/a |"),
            "{md}"
        );
        assert!(
            md.contains(
                "**This run cannot test the paper's claims: MOSEAC and SEAC were not both trained \
                 and evaluated.**"
            ),
            "{md}"
        );
        assert!(!md.contains("- Over the"), "{md}");
        assert!(!md.contains("- The budget"), "{md}");
    }
}

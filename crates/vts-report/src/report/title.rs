//! The top of the report: its title and what it reproduces ([`write`]), then, after the shipped
//! policies' section when there is one, the budget box and the one-paragraph result of the
//! matrix's own runs ([`result`]).

use std::fmt::Write as _;

use super::context::Report;
use crate::markdown::rate;
use crate::paper::{EVAL_TASKS, PAPER_STEPS, SOLVED_RATE, budget_fraction, solved_sentence};

/// The title and what the report reproduces.
pub fn write(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "# MOSEAC reproduction report\n");
    let _ = writeln!(
        w,
        "The paper's Section 5: MOSEAC, SEAC, CTCO and SAC at 20 Hz and 60 Hz trained on the \
         navigation task, then the paired evaluation of MOSEAC against SEAC on the same {EVAL_TASKS} \
         tasks (Appendix D). Rebuild this file with `cargo xtask report {}`.\n",
        r.dir.display()
    );
}

/// The budget box (when the budget is below the paper's) and the result of the matrix's runs,
/// under a heading of their own when the shipped policies' section comes before them.
pub fn result(r: &Report<'_>, w: &mut String) {
    if r.shipped.is_some() {
        let _ = writeln!(w, "## This matrix's runs\n");
    }
    let rates = r.rates();
    match r.short_budget {
        Some(b) if r.both_solve => {
            let _ = writeln!(
                w,
                "> **Budget.** These runs trained for at most {b} environment steps each, \
                 {:.1}% of the paper's {PAPER_STEPS}. Both policies solve at least {:.0}% of \
                 the evaluation tasks ({rates}, pooled over seeds).\n",
                budget_fraction(b),
                100.0 * SOLVED_RATE
            );
        }
        Some(b) => {
            let _ = writeln!(
                w,
                "> **Budget warning.** These runs trained for at most {b} environment steps each, \
                 {:.1}% of the paper's {PAPER_STEPS}, and their success rates on the evaluation \
                 tasks are {rates} (pooled over seeds), not both at least {:.0}%. Policies that do not \
                 both solve the task reliably cannot reproduce the paper's numbers, so the figures \
                 and tests below check the pipeline end to end, not the paper's claims.\n",
                budget_fraction(b),
                100.0 * SOLVED_RATE
            );
        }
        None => {}
    }
    let _ = writeln!(
        w,
        "**Result:** {} See [the paper beside this run](#the-paper-beside-this-run).\n",
        headline(r)
    );
}

/// The result in a few sentences: both success rates, the verdict and what it rests on, the
/// comparison over the tasks both solved, and what the budget means.
fn headline(r: &Report<'_>) -> String {
    let success_of = |algo: &str| match r.evaluation.get(algo) {
        Some(e) => format!("{} of {}", rate(Some(e.success_rate)), e.tasks),
        None => "not evaluated".to_owned(),
    };
    let mut headline = vec![
        format!(
            "Success on the evaluation tasks (pooled over seeds): MOSEAC {}, SEAC {}{}.",
            success_of("moseac"),
            success_of("seac"),
            r.both_solved.map_or(String::new(), |k| format!(
                "; both solved {k} tasks on every seed"
            )),
        ),
        r.overall(),
    ];
    if r.comparable {
        headline.push(solved_sentence(&r.energy_solved, &r.time_solved));
    }
    match r.short_budget {
        Some(b) if r.both_solve => headline.push(format!(
            "These policies trained for {b} steps ({:.1}% of the paper's budget), and both \
             solve at least {:.0}% of the evaluation tasks.",
            budget_fraction(b),
            100.0 * SOLVED_RATE
        )),
        Some(b) => headline.push(format!(
            "But these policies trained for {b} steps ({:.1}% of the paper's budget) and \
             do not both solve {:.0}% of the evaluation tasks ({}), so this checks the \
             pipeline; it is no evidence for or against the paper.",
            budget_fraction(b),
            100.0 * SOLVED_RATE,
            r.rates()
        )),
        None => {}
    }
    headline.join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::context::tests::{manifest, report, runs};

    fn title(steps: i64) -> String {
        let (runs, m) = (runs(steps), manifest());
        let mut md = String::new();
        let r = report(&runs, &m);
        write(&r, &mut md);
        result(&r, &mut md);
        md
    }

    #[test]
    fn a_small_budget_that_is_not_solved_is_a_warning_in_the_box_and_the_headline() {
        let md = title(12_000);
        assert!(md.starts_with("# MOSEAC reproduction report\n\n"), "{md}");
        assert!(md.contains("`cargo xtask report results`"), "{md}");
        assert!(
            md.contains(
                "> **Budget warning.** These runs trained for at most 12000 environment steps \
                 each, 0.4% of the paper's 3000000"
            ) && md
                .contains("MOSEAC 100.0%, SEAC 87.5% (pooled over seeds), not both at least 95%"),
            "{md}"
        );
        assert!(
            md.contains(
                "**Result:** Success on the evaluation tasks (pooled over seeds): MOSEAC 100.0% \
                 of 8, SEAC 87.5% of 8; both solved 7 tasks on every seed. This run supports both"
            ),
            "{md}"
        );
        assert!(
            md.contains("Over the 7 tasks both solved (the paper's basis)"),
            "{md}"
        );
        assert!(
            md.contains("it is no evidence for or against the paper."),
            "{md}"
        );
    }

    #[test]
    fn the_papers_budget_needs_no_box() {
        let md = title(3_000_000);
        assert!(!md.contains("> **Budget"), "{md}");
        assert!(!md.contains("no evidence"), "{md}");
        assert!(md.ends_with("See [the paper beside this run](#the-paper-beside-this-run).\n\n"));
    }

    #[test]
    fn a_small_budget_that_both_solve_is_a_plain_note() {
        let (mut runs, m) = (runs(12_000), manifest());
        let seac = runs[1].eval.as_mut().unwrap();
        seac[7].success = true;
        let mut md = String::new();
        let r = report(&runs, &m);
        write(&r, &mut md);
        result(&r, &mut md);
        assert!(
            md.contains(
                "> **Budget.** These runs trained for at most 12000 environment steps each, 0.4% \
                 of the paper's 3000000. Both policies solve at least 95% of the evaluation tasks \
                 (MOSEAC 100.0%, SEAC 100.0%, pooled over seeds).\n"
            ),
            "{md}"
        );
        assert!(
            md.contains(
                "These policies trained for 12000 steps (0.4% of the paper's budget), and both \
                 solve at least 95% of the evaluation tasks. See"
            ),
            "{md}"
        );
        assert!(!md.contains("warning"), "{md}");
    }
}
